"""The plant period (`auv_sim.plant.period_kernels`): the simulator node's call (`plant_period`)
is the substeps of the public thruster, wrench and RK4 functions, bit for bit, and the lane
kernel the batch core inlines gives each lane what the node's call gives that vehicle."""
from __future__ import annotations

import numpy as np
import pytest

from auv_control.allocation.allocator import allocation_matrix
from auv_control.model.vehicle import load_vehicle
from auv_sim.plant.kernels import lag_gain_k
from auv_sim.plant.period_kernels import plant_substeps_t
from auv_sim.plant.plant import plant_period, plant_step
from auv_sim.plant.thrusters import thrust_wrench, thruster_step

DT, SUBSTEPS = 0.01, 2


def _case(rng, n):
    """A plant state, thrusts, thrust targets (some beyond the limits), a wrench and a current."""
    x = np.concatenate([rng.normal(size=3), rng.normal(size=4), rng.normal(size=6) * 0.5])
    x[3:7] /= np.linalg.norm(x[3:7])
    return x, rng.normal(size=n) * 20.0, rng.normal(size=n) * 80.0, rng.normal(size=6) * 10.0, rng.normal(size=3) * 0.3


@pytest.mark.parametrize('vehicle', ['leonard', 'bluerov2_heavy'])
def test_plant_period_is_the_substeps_of_the_public_functions(vehicle):
    v = load_vehicle(vehicle)
    th = v.thrusters
    B = allocation_matrix(th.positions, th.directions)
    rng = np.random.default_rng(3)
    failed = np.zeros(th.n, dtype=bool)
    failed[1] = True
    for _ in range(50):
        x, thrust, target, dist, v_c = _case(rng, th.n)
        got = plant_period(x, thrust, v, B, th, failed, target, dist, v_c, DT, SUBSTEPS)
        want_x, want_u = x, thrust
        for _ in range(SUBSTEPS):
            want_u = thruster_step(want_u, target, th, DT / SUBSTEPS, failed)
            want_tau = thrust_wrench(B, want_u) + dist
            want_x = plant_step(want_x, v, want_tau, DT / SUBSTEPS, v_c)
        for a, b in zip(got, (want_x, want_u, want_tau), strict=True):
            assert a.tobytes() == b.tobytes()
        assert got[1][1] == 0.0  # failed
    x, thrust, target, dist, _ = _case(rng, th.n)  # no current: the zero current
    assert all(a.tobytes() == b.tobytes() for a, b in zip(
        plant_period(x, thrust, v, B, th, failed, target, dist, None, DT, SUBSTEPS),
        plant_period(x, thrust, v, B, th, failed, target, dist, np.zeros(3), DT, SUBSTEPS), strict=True))


def _lanes(rows: list[np.ndarray]) -> np.ndarray:
    """The lane array (component c of lane j at c L + j) of one vector per lane."""
    return np.ascontiguousarray(np.stack(rows, axis=1)).reshape(-1)


def test_each_lane_of_the_lane_kernel_is_the_node_call_of_its_vehicle():
    v = load_vehicle('leonard')
    th = v.thrusters
    B = allocation_matrix(th.positions, th.directions)
    rng = np.random.default_rng(4)
    L, n = 5, th.n
    cases = [_case(rng, n) for _ in range(L)]
    has = np.array([True, False, True, True, False])     # lanes without disturbances add no wrench
    alive = np.array([True, True, False, True, True])    # a stopped lane keeps its state
    failed = np.zeros(n, dtype=bool)
    failed[0] = True
    f_min, f_max = (np.array(np.broadcast_to(a, (n,)), dtype=float) for a in (th.f_min, th.f_max))
    tc = np.array(np.broadcast_to(th.time_constant, (n,)), dtype=float)
    gain = np.array([lag_gain_k(t, DT / SUBSTEPS) for t in tc])
    X, TH = _lanes([c[0] for c in cases]), _lanes([c[1] for c in cases])
    TGT, DW, VC = (_lanes([c[i] for c in cases]) for i in (2, 3, 4))
    TT = np.empty(6 * L)
    scratch = (np.empty(n * L), np.zeros(3 * L), np.empty(13 * L), np.empty(52 * L))
    plant_substeps_t(DT, SUBSTEPS, X, TH, TT, np.tile(v.pv[:, None], (1, L)).reshape(-1), B, f_min, f_max, gain,
                     failed, TGT, has, DW, VC, alive, scratch, L)
    for j, (x, thrust, target, dist, v_c) in enumerate(cases):
        want = plant_period(x, thrust, v, B, th, failed, target, dist if has[j] else np.zeros(6), v_c, DT, SUBSTEPS)
        got = (X.reshape(13, L)[:, j], TH.reshape(n, L)[:, j], TT.reshape(6, L)[:, j])
        assert got[0].tobytes() == (want[0] if alive[j] else x).tobytes(), j
        assert got[1].tobytes() == want[1].tobytes() and got[2].tobytes() == want[2].tobytes(), j
