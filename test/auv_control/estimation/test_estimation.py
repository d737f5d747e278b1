"""Depth-rate estimation: Levant's differentiator and the pressure + accelerometer observer."""
import numpy as np

from auv_control.estimation.estimator import (
    DepthObserverState,
    depth_observer_step,
    differentiator_init,
    eta_from_sensors,
    levant_step,
)
from auv_control.model.kinematics import quat_from_euler


def test_levant_differentiator_recovers_the_derivative_of_a_smooth_signal():
    st, dt, errs = differentiator_init(), 0.01, []
    for k in range(3000):
        t = k * dt
        st = levant_step(st, 0.5 + 0.2 * np.sin(0.5 * t), dt, L=0.5)
        if t > 10:
            errs.append(st.z[1] - 0.1 * np.cos(0.5 * t))
    assert np.max(np.abs(errs)) < 2e-3


def test_depth_observer_tracks_depth_rate_with_noisy_pressure():
    rng = np.random.default_rng(0)
    st, dt, errs = DepthObserverState(), 0.01, []
    for k in range(3000):
        t = k * dt
        z, w, a = 0.5 + 0.2 * np.sin(0.5 * t), 0.1 * np.cos(0.5 * t), -0.05 * np.sin(0.5 * t)
        st = depth_observer_step(st, z + 0.002 * rng.standard_normal(), a + 0.02 * rng.standard_normal(), dt, 2.0)
        if t > 5:
            errs.append(st.w - w)
    assert np.std(errs) < 0.01


def test_eta_from_sensors_maps_body_rates_to_euler_rates():
    q = quat_from_euler(0.0, 0.0, 1.0)
    eta, eta_dot = eta_from_sensors(0.4, 0.1, q, np.array([0.0, 0.0, 0.2]))
    assert np.allclose(eta, [0, 0, 0.4, 0, 0, 1.0])
    assert np.allclose(eta_dot, [0, 0, 0.1, 0, 0, 0.2])
