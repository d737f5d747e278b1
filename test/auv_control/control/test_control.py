"""Control law: GSTA convergence, gain-law behaviour, eq. 11 on the nominal model, schema."""
import numpy as np
import pytest

from auv_control.config.params import AxisGains, ControllerParams, params_from_flat, params_to_flat
from auv_control.control import gsta
from auv_control.control.law import GainTable, control_step, initial_state, tracking_error
from auv_control.errors import ConfigError
from auv_control.model.vehicle import load_vehicle

MU1, MU2 = 1.0, 1.0


def run_double_integrator(law, k1=2.0, dt=1e-3, t_end=10.0, eps=0.5, beta=0.5, mu=0.01):
    """x_ddot = u + w, w = 0.8 sin(2t) (Lipschitz), u = x_d_ddot + Lambda e_dot - v, x_d = 0."""
    x, xd, lambda_, Lambda = 1.0, 0.0, 0.0, 1.0
    log = []
    for k in range(int(t_end / dt)):
        t = k * dt
        e, e_dot = -x, -xd
        s = e_dot + Lambda * e
        k2 = gsta.k2_of_k1(k1, eps, beta)
        v = gsta.gsta_output(s, k1, lambda_, MU1, MU2)
        u = Lambda * e_dot - v
        w = 0.8 * np.sin(2 * t)
        lambda_ += dt * gsta.lambda_rate(s, k2, MU1, MU2)
        if law == 'iagsta':
            k1 += dt * gsta.k1_rate_iagsta(s, k1, 1.0, 0.5, mu, 0.2, 0.5)
        elif law == 'agsta':
            k1 += dt * gsta.k1_rate_agsta(s, 1.0, 0.5, mu)
        x, xd = x + dt * xd, xd + dt * (u + w)
        log.append((t, s, k1, k2))
    return np.array(log)


@pytest.mark.parametrize('law, band', [('gsta', 5e-3), ('agsta', 5e-3), ('iagsta', 0.03)])
def test_gsta_family_drives_sigma_to_zero_in_finite_time(law, band):
    """GSTA and AGSTA hold sigma in a discretisation-sized band; IAGSTA lowers its gain while
    |sigma| < mu, so it holds sigma in a band of the order of mu (here mu = 0.003)."""
    log = run_double_integrator(law, mu=0.003)
    t, s = log[:, 0], np.abs(log[:, 1])
    reached = t[np.argmax(s < 1e-3)]
    assert s[0] > 0.5
    assert reached < 5.0
    assert np.all(s[t > reached + 0.5] < band)


def test_agsta_gain_never_decreases():
    k1 = run_double_integrator('agsta')[:, 2]
    assert np.all(np.diff(k1) >= 0)
    assert k1[-1] > k1[0]


def test_iagsta_gain_follows_the_sign_of_abs_sigma_minus_mu():
    s = np.array([0.001, 0.5, -0.5, -0.001])
    rate = gsta.k1_rate_iagsta(s, k1=np.full(4, 2.0), omega=1.0, varsigma=0.5, mu=0.01, k_min=0.2, eta_bar=0.3)
    assert np.allclose(rate, [-0.5, 0.5, 0.5, -0.5])  # omega sqrt(varsigma/2) = 0.5


def test_iagsta_gain_rises_at_eta_bar_below_k_min():
    rate = gsta.k1_rate_iagsta(np.array([0.0, 0.5]), k1=np.array([0.1, 0.2]), omega=1.0, varsigma=0.5,
                               mu=0.01, k_min=0.2, eta_bar=0.3)
    assert np.allclose(rate, [0.3, 0.3])


def test_iagsta_gain_decreases_inside_the_boundary_and_settles():
    log = run_double_integrator('iagsta', k1=5.0, t_end=20.0)
    k1 = log[:, 2]
    assert k1[-1] < 5.0
    assert k1.min() >= 0.2 - 1e-3  # the k_min floor (one step of overshoot)


@pytest.mark.parametrize('ctype', ['iagsta', 'agsta', 'gsta'])
def test_k2_is_tied_to_k1_at_every_step(ctype):
    v = load_vehicle('leonard')
    p = params_from_flat({'controller_type': ctype})
    table, st = GainTable(p), initial_state(p)
    rng = np.random.default_rng(0)
    g = p.gains[2]
    for _ in range(200):
        eta = np.array([0, 0, 0.5, 0, 0, 0]) + 0.05 * rng.normal(size=6)
        ref = (np.array([0, 0, 0.6, 0, 0, 0.3]), np.zeros(6), np.zeros(6))
        _, st, inner = control_step(table, v, ref, eta, 0.1 * rng.normal(size=6), st, 0.01)
        assert np.allclose(inner.k2, 2 * g.eps * inner.k1 + g.beta + 4 * g.eps**2)


def test_uncontrolled_axes_get_zero_wrench_and_limits_hold():
    v = load_vehicle('leonard')
    p = params_from_flat({'wrench_limit': [5.0] * 6})
    ref = (np.array([3, 3, 5.0, 0.5, 0.5, 2.0]), np.ones(6), np.ones(6))
    tau, _, _ = control_step(GainTable(p), v, ref, np.zeros(6), np.zeros(6), initial_state(p), 0.01)
    assert np.all(tau[[0, 1, 3, 4]] == 0)
    assert np.all(np.abs(tau) <= 5.0)


def test_yaw_error_wraps():
    e = tracking_error(np.array([0, 0, 0, 0, 0, np.pi - 0.1]), np.array([0, 0, 0, 0, 0, -np.pi + 0.1]))
    assert np.isclose(e[5], -0.2)


def test_k1_is_clamped_at_k_max():
    v = load_vehicle('leonard')
    p = params_from_flat({'controller_type': 'agsta', 'z.k_max': 1.05, 'z.k1_init': 1.0})
    table, st = GainTable(p), initial_state(p)
    ref = (np.array([0, 0, 2.0, 0, 0, 0]), np.zeros(6), np.zeros(6))
    for _ in range(500):
        _, st, _ = control_step(table, v, ref, np.zeros(6), np.zeros(6), st, 0.01)
    assert np.isclose(st.k1[2], 1.05)


def test_default_schema_is_valid_and_flat_round_trips():
    p = ControllerParams()
    assert params_from_flat(params_to_flat(p)) == p


@pytest.mark.parametrize('flat, match', [
    ({'z.k_min': 60.0}, 'k_min'),
    ({'psi.mu': -1.0}, 'psi.mu'),
    ({'z.Lambda': float('nan')}, 'Lambda'),
    ({'controller_type': 'lqr'}, 'controller_type'),
    ({'z.gain': 1.0}, 'unknown'),
    ({'axes': ['z', 'z']}, 'axes'),
])
def test_invalid_parameters_are_rejected_with_a_reason(flat, match):
    with pytest.raises(ConfigError, match=match):
        params_from_flat(flat)


def test_negative_lambda_is_rejected():
    with pytest.raises(ConfigError, match='Lambda'):
        AxisGains(Lambda=-1.0)
