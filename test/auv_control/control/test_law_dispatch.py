"""The lane dispatch of the control law: on a tile of mixed GSTA and PID lanes each law writes
a, the internals and the next state of its own lanes only (the others keep what was there),
the two calls commute, and each lane of the tile is bit for bit that lane's step alone."""
import numpy as np
import pytest

from auv_control.config.params import params_from_flat
from auv_control.control import law_kernels as K
from auv_control.control.law import GainTable
from auv_control.model.vehicle import load_vehicle

CONTROLLERS = ('iagsta', 'pid', 'agsta', 'pid', 'gsta', 'iagsta', 'pid', 'agsta')
L = len(CONTROLLERS)


def lanes(rows):
    """Per-lane arrays (L of shape (n,) or (r, n)) as one lane array: component c of lane j at c L + j."""
    A = np.stack(rows, axis=-1)
    return np.ascontiguousarray(A.reshape(*A.shape[:-2], -1))


def lane(A, j):
    """Lane j of a lane array of L lanes (the inverse of `lanes`)."""
    return np.ascontiguousarray(A.reshape(*A.shape[:-1], -1, L)[..., j])


@pytest.fixture(scope='module')
def tile():
    """Per lane: a law (its controller, gains scaled per lane), a reference, a pose and a state."""
    v = load_vehicle('leonard')
    rng = np.random.default_rng(7)
    laws, refs, poses, states = [], [], [], []
    for ct in CONTROLLERS:
        law = GainTable(params_from_flat({'controller_type': ct})).law(v)
        G = np.array(law.gains) * rng.uniform(0.5, 1.5, (16, 1))
        laws.append(K.ControlLaw(K.Gains(*G), law.mask, law.limit, law.code, v.pv))
        refs.append(K.ReferenceSample(*rng.normal(0.0, 0.5, (3, 6))))
        poses.append(K.Pose(rng.normal(0.0, 0.3, 6) * [1, 1, 1, 1, 1, 4], rng.normal(0.0, 0.2, 6)))
        states.append(K.LawState(rng.uniform(0.5, 3.0, 6), rng.normal(0.0, 0.5, 6), rng.normal(0.0, 0.5, 6)))
    law = K.ControlLaw(K.Gains(*lanes([np.array(w.gains) for w in laws])), laws[0].mask,
                       lanes([w.limit for w in laws]), np.concatenate([w.code for w in laws]),
                       lanes([w.pv for w in laws]))
    ref = K.ReferenceSample(*(lanes([r[f] for r in refs]) for f in range(3)))
    pose = K.Pose(*(lanes([p[f] for p in poses]) for f in range(2)))
    state = K.LawState(*(lanes([s[f] for s in states]) for f in range(3)))
    return law, ref, pose, state, laws, refs, poses, states


def blank(n):
    """A record's worth of lane arrays (6 n each), NaN so that an unwritten entry shows."""
    return np.full((n, 6 * L), np.nan)


def test_each_law_writes_its_own_lanes_only_and_the_calls_commute(tile):
    law, ref, pose, state = tile[:4]
    pid = np.tile(law.code == K.PID, 6)  # the PID lanes, in lane-array order
    runs = []
    for order in ((K.gsta_step_t, K.pid_step_t), (K.pid_step_t, K.gsta_step_t)):
        inner, nxt, a = K.LawInternals(*blank(6)), K.LawState(*blank(3)), blank(1)[0]
        K.tracking_error_t(law.mask, ref.eta_d, pose.eta, inner.e, L)
        first, second = order
        first(law, ref, pose.eta_dot, state, nxt, inner, a, 0.01, True, L)
        written = np.array([a, *inner[1:], *nxt])
        mine = pid if first is K.pid_step_t else ~pid
        assert np.all(np.isfinite(written[:, mine])), first.__name__
        assert np.all(np.isnan(written[:, ~mine])), f'{first.__name__} wrote lanes of the other law'
        second(law, ref, pose.eta_dot, state, nxt, inner, a, 0.01, True, L)
        runs.append(np.array([a, *inner, *nxt]))
    assert np.all(np.isfinite(runs[0]))
    assert runs[0].tobytes() == runs[1].tobytes()


def test_pid_lanes_zero_the_gsta_internals_and_keep_k1_and_lambda(tile):
    law, ref, pose, state = tile[:4]
    inner, nxt, a = K.LawInternals(*blank(6)), K.LawState(*blank(3)), blank(1)[0]
    K.tracking_error_t(law.mask, ref.eta_d, pose.eta, inner.e, L)
    K.pid_step_t(law, ref, pose.eta_dot, state, nxt, inner, a, 0.01, True, L)
    pid = np.tile(law.code == K.PID, 6)
    assert np.all(np.array([inner.k1, inner.k2, inner.lambda_, inner.v])[:, pid] == 0.0)
    assert np.array_equal(nxt.k1[pid], state.k1[pid]) and np.array_equal(nxt.lambda_[pid], state.lambda_[pid])
    assert not np.array_equal(nxt.integral[pid], state.integral[pid])  # advanced: adapt


@pytest.mark.parametrize('adapt', [True, False])
def test_a_mixed_tile_is_each_lane_alone_bit_for_bit(tile, adapt):
    law, ref, pose, state, laws, refs, poses, states = tile
    nxt, out = K.LawState(*blank(3)), K.LawOut(blank(1)[0], K.LawInternals(*blank(6)), blank(1)[0],
                                               np.full(7 * L, np.nan))
    K.control_step_t(law, ref, pose.eta, pose.eta_dot, state, nxt, out, 0.01, adapt, False, L)
    for j in range(L):
        n1 = K.LawState(*np.full((3, 6), np.nan))
        o1 = K.LawOut(np.full(6, np.nan), K.LawInternals(*np.full((6, 6), np.nan)), np.full(6, np.nan),
                      np.full(7, np.nan))
        K.control_step_into(laws[j], refs[j], *poses[j], states[j], n1, o1, 0.01, adapt)
        for name, tiled, alone in (('tau', out.tau, o1.tau), ('a', out.a, o1.a), ('trig', out.trig, o1.trig),
                                   *((f'inner.{f}', out.inner[i], o1.inner[i]) for i, f in
                                     enumerate(K.LawInternals._fields)),
                                   *((f'nxt.{f}', nxt[i], n1[i]) for i, f in enumerate(K.LawState._fields))):
            assert np.all(np.isfinite(alone)), (CONTROLLERS[j], name)
            assert lane(tiled, j).tobytes() == alone.tobytes(), (j, CONTROLLERS[j], name)
