"""Property-based tests of the core, through the public functions only:
finite bounded inputs give finite outputs (model, plant, every control law, estimation),
allocation never exceeds the thruster limits, and the gain laws keep k1 within
[k_min - tiny, k_max] over random sliding-variable sequences."""
from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from auv_control.allocation.allocator import Allocator
from auv_control.config.params import CONTROLLER_TYPES, params_from_flat
from auv_control.control import gsta
from auv_control.control.law import ControllerState, GainTable, control_step, initial_state
from auv_control.estimation import estimator as estimation
from auv_control.model import dynamics as model
from auv_control.model.kinematics import rotation_from_quat
from auv_control.model.vehicle import load_vehicle
from auv_sim.plant import plant

VEHICLES = {name: load_vehicle(name) for name in ('leonard', 'bluerov2_heavy')}
SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def vec(n, bound):
    return st.lists(st.floats(-bound, bound), min_size=n, max_size=n).map(np.array)


def quaternion():
    return vec(4, 1.0).filter(lambda q: np.linalg.norm(q) > 0.1).map(lambda q: q / np.linalg.norm(q))


vehicle = st.sampled_from(sorted(VEHICLES)).map(VEHICLES.get)
# a plant as the parametric scenarios and the simulator's parameters may change it
plant_params = st.builds(
    lambda v, b, d, a: v.with_changes(buoyancy_offset=b, damping_scale=d, added_mass_scale=a),
    vehicle, st.floats(-1e3, 1e3), vec(6, 1.0).map(lambda x: 0.05 + 9.95 * np.abs(x)), st.floats(0.01, 100.0))


# --------------------------------------------------------------------------- model / plant

@SETTINGS
@given(p=plant_params, q=quaternion(), nu=vec(6, 5.0), tau=vec(6, 1e3), current=st.none() | vec(3, 2.0),
       current_dot=st.none() | vec(3, 1.0))
def test_nu_dot_is_finite_for_bounded_inputs(p, q, nu, tau, current, current_dot):
    out = model.nu_dot(p, rotation_from_quat(q), nu, tau, current, current_dot if current is not None else None)
    assert out.shape == (6,) and np.all(np.isfinite(out))


@SETTINGS
@given(p=plant_params, pos=vec(3, 100.0), q=quaternion(), nu=vec(6, 3.0), tau=vec(6, 500.0),
       dt=st.floats(1e-4, 0.02), current=st.none() | vec(3, 1.0))
def test_plant_step_is_finite_and_keeps_a_unit_quaternion(p, pos, q, nu, tau, dt, current):
    x = np.concatenate([pos, q, nu])
    x1 = plant.plant_step(x, p, tau, dt, current)
    assert x1.shape == x.shape and np.all(np.isfinite(x1))
    assert abs(np.linalg.norm(x1[plant.Q]) - 1.0) < 1e-9


# --------------------------------------------------------------------------- control laws

def reference():
    return st.tuples(vec(6, 10.0), vec(6, 2.0), vec(6, 2.0))


def pose():
    """eta with |theta| < 80 deg (Assumption 1: away from the Euler singularity)."""
    return st.tuples(vec(3, 50.0), st.floats(-3.1, 3.1), st.floats(-1.4, 1.4), st.floats(-3.2, 3.2)).map(
        lambda t: np.array([*t[0], t[1], t[2], t[3]]))


@SETTINGS
@given(ctype=st.sampled_from(CONTROLLER_TYPES), m=vehicle, ref=reference(), eta=pose(), eta_dot=vec(6, 3.0),
       k1=vec(6, 1.0), lambda_=vec(6, 100.0), integral=vec(6, 1.0), dt=st.floats(1e-4, 0.05),
       axes=st.sampled_from([('z', 'psi'), ('x', 'y', 'z', 'phi', 'theta', 'psi'), ('z',)]), adapt=st.booleans())
def test_every_control_law_gives_a_finite_wrench_within_limits(ctype, m, ref, eta, eta_dot, k1, lambda_, integral,
                                                               dt, axes, adapt):
    p = params_from_flat({'controller_type': ctype, 'axes': list(axes)})
    table = GainTable(p)
    k_min = np.array([g.k_min for g in p.gains])
    k_max = np.array([g.k_max for g in p.gains])
    st0 = ControllerState(k1=k_min + np.abs(k1) * (k_max - k_min), lambda_=lambda_, integral=integral)
    tau, nxt, inner = control_step(table, m, ref, eta, eta_dot, st0, dt, adapt=adapt)
    assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= table.limit)
    for a in (nxt.k1, nxt.lambda_, nxt.integral, inner.e, inner.sigma, inner.k1, inner.k2, inner.lambda_, inner.v):
        assert np.all(np.isfinite(a))
    mask = table.mask
    assert np.all(tau[~mask] == 0.0) or ctype == 'pid'  # PID maps through J^T (coupled axes)


def sigma_sequence():
    return st.lists(st.floats(-5.0, 5.0) | st.sampled_from([0.0, 1e-9, -1e-9]), min_size=1, max_size=300)


@settings(max_examples=100, deadline=None)
@given(sigmas=sigma_sequence(), dt=st.floats(1e-3, 0.05), omega=st.floats(0.0, 100.0),
       varsigma=st.floats(0.0, 100.0), mu=st.floats(0.0, 1.0), eta_bar=st.floats(0.0, 100.0),
       k_min=st.floats(0.0, 50.0), span=st.floats(1e-3, 100.0), frac=st.floats(0.0, 1.0),
       ctype=st.sampled_from(['iagsta', 'agsta', 'gsta']))
def test_gain_laws_keep_k1_between_k_min_and_k_max(sigmas, dt, omega, varsigma, mu, eta_bar, k_min, span, frac,
                                                   ctype):
    """Drive control_step with sigma_z = the given sequence (e = 0, e_dot = sigma)."""
    k_max = min(k_min + span, 1000.0)
    assume(k_max > k_min)
    k1_init = k_min + frac * (k_max - k_min)
    p = params_from_flat({'controller_type': ctype, 'axes': ['z'], 'z.k_min': k_min, 'z.k_max': k_max,
                          'z.k1_init': k1_init, 'z.omega': omega, 'z.varsigma': varsigma, 'z.mu': mu,
                          'z.eta_bar': eta_bar})
    table, state = GainTable(p), initial_state(p)
    m = VEHICLES['leonard']
    tiny = dt * omega * np.sqrt(varsigma / 2.0) + 1e-9 * max(1.0, k_max)
    eta, eta_dot = np.zeros(6), np.zeros(6)
    k_prev = k1_init
    for s in sigmas:
        ref = (np.zeros(6), np.array([0, 0, s, 0, 0, 0], dtype=float), np.zeros(6))
        _tau, state, inner = control_step(table, m, ref, eta, eta_dot, state, dt)
        assert abs(inner.sigma[2] - s) <= 1e-12
        k1 = state.k1[2]
        assert k_min - tiny <= k1 <= k_max, (k1, k_min, k_max)
        if ctype == 'agsta':
            assert k1 >= k_prev  # AGSTA never lowers k1 [P eq. 43]
        if ctype == 'gsta':
            assert k1 == k1_init
        k_prev = k1


@settings(max_examples=200, deadline=None)
@given(s=vec(6, 10.0), k1=vec(6, 100.0).map(np.abs), mu1=vec(6, 10.0).map(np.abs), mu2=vec(6, 10.0).map(np.abs),
       eps=vec(6, 10.0).map(lambda x: np.abs(x) + 1e-6), beta=vec(6, 10.0).map(lambda x: np.abs(x) + 1e-6))
def test_gsta_terms_are_finite_and_k2_positive(s, k1, mu1, mu2, eps, beta):
    k2 = gsta.k2_of_k1(k1, eps, beta)
    assert np.all(k2 > 0)
    for out in (gsta.phi1(s, mu1, mu2), gsta.phi2(s, mu1, mu2), gsta.gsta_output(s, k1, s, mu1, mu2),
                gsta.lambda_rate(s, k2, mu1, mu2), gsta.k1_rate_agsta(s, mu1, mu2, eps),
                gsta.k1_rate_iagsta(s, k1, mu1, mu2, eps, beta, mu2)):
        assert np.all(np.isfinite(out))


# --------------------------------------------------------------------------- estimation

@SETTINGS
@given(samples=st.lists(st.tuples(st.floats(-10.0, 200.0), st.floats(-50.0, 50.0)), min_size=1, max_size=100),
       dt=st.floats(1e-4, 0.05), bandwidth=st.floats(0.01, 20.0), L=st.floats(1e-3, 1e4))
def test_depth_estimators_stay_finite(samples, dt, bandwidth, L):
    obs, diff = estimation.DepthObserverState(), estimation.differentiator_init()
    for depth, a_z in samples:
        obs = estimation.depth_observer_step(obs, depth, a_z, dt, bandwidth)
        diff = estimation.levant_step(diff, depth, dt, L)
        assert np.isfinite(obs.z) and np.isfinite(obs.w) and np.all(np.isfinite(diff.z))


@SETTINGS
@given(depth=st.floats(-10.0, 200.0), rate=st.floats(-10.0, 10.0), q=quaternion(), omega=vec(3, 20.0),
       f=vec(3, 200.0), g=st.floats(1.0, 20.0))
def test_eta_from_sensors_is_finite_away_from_the_singularity(depth, rate, q, omega, f, g):
    R = rotation_from_quat(q)
    assume(abs(R[2, 0]) < 0.99)  # |sin theta| < 0.99
    eta, eta_dot = estimation.eta_from_sensors(depth, rate, q, omega)
    assert np.all(np.isfinite(eta)) and np.all(np.isfinite(eta_dot))
    assert np.isfinite(estimation.vertical_acceleration(q, f, g))


# --------------------------------------------------------------------------- allocation

def layout(n_min=6, n_max=10):
    """A random layout with full rank 6 (random positions and unit directions)."""
    def build(n):
        return st.tuples(st.lists(vec(3, 0.5), min_size=n, max_size=n),
                         st.lists(vec(3, 1.0).filter(lambda d: np.linalg.norm(d) > 0.2), min_size=n, max_size=n))
    return st.integers(n_min, n_max).flatmap(build).map(lambda t: (np.array(t[0]), np.array(t[1])))


@settings(max_examples=150, deadline=None)
@given(lay=layout(), data=st.data())
def test_random_layouts_limits_weights_and_failures_never_exceed_the_limits(lay, data):
    pos, dirs = lay
    n = len(pos)
    B = np.column_stack([np.concatenate([d / np.linalg.norm(d), np.cross(r, d / np.linalg.norm(d))])
                         for r, d in zip(pos, dirs, strict=True)])
    assume(np.linalg.matrix_rank(B, tol=1e-3) == 6)
    lo = -np.array(data.draw(st.lists(st.floats(0.0, 100.0), min_size=n, max_size=n)))
    hi = np.array(data.draw(st.lists(st.floats(0.0, 100.0), min_size=n, max_size=n)))
    assume(np.all(hi - lo > 1e-3))
    weights = data.draw(st.none() | st.lists(st.floats(1e-3, 1e3), min_size=6, max_size=6))
    alloc = Allocator(pos, dirs, lo, hi, weights=weights)
    failed = data.draw(st.lists(st.integers(0, n - 1), max_size=3, unique=True))
    for _ in range(5):
        tau = data.draw(vec(6, 1e3) | vec(6, 1e6))
        res = alloc.allocate(tau, failed=failed)
        u = res.thrust
        assert np.all(np.isfinite(u)) and np.all(np.isfinite(res.unmet))
        assert np.all(u >= lo - 1e-9) and np.all(u <= hi + 1e-9), (u, lo, hi)
        assert np.all(u[failed] == 0.0)
        assert np.allclose(res.unmet, tau - alloc.B @ u, atol=1e-6 * max(1.0, np.abs(tau).max()))


@settings(max_examples=100, deadline=None)
@given(name=st.sampled_from(sorted(VEHICLES)), tau=vec(6, 1e4), failed=st.lists(st.integers(0, 5), max_size=2,
                                                                               unique=True))
def test_vehicle_presets_never_get_a_command_beyond_their_limits(name, tau, failed):
    th = VEHICLES[name].thrusters
    failed = [i for i in failed if i < th.n]
    res = Allocator(th.positions, th.directions, th.f_min, th.f_max).allocate(tau, failed=failed)
    assert np.all(res.thrust >= th.f_min - 1e-9) and np.all(res.thrust <= th.f_max + 1e-9)
    assert np.all(res.thrust[failed] == 0.0)
