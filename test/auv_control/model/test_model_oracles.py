"""The model's kernels against oracles written apart from them: J_dot against finite
differences of J, C(nu) nu of the plant (`coriolis_force_s`) against the matrix form
C(nu) @ nu built here from Fossen's eq. 6.43, and the nominal model's eq. 11 against an
acceleration computed with a finite-difference J_dot."""
import numpy as np
import pytest

from auv_control.control.law import model_wrench
from auv_control.model.dynamics import nu_dot
from auv_control.model.dynamics_kernels import coriolis_force_s
from auv_control.model.kinematics import J, J_dot, Rzyx
from auv_control.model.vehicle import load_vehicle

VEHICLES = ['leonard', 'bluerov2_heavy']


def _skew(a):
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _coriolis_matrix(M, nu):
    """C(nu) = [[0, -S(M11 v + M12 w)], [-S(M11 v + M12 w), -S(M21 v + M22 w)]] with M
    symmetrised, nu = [v; w]  [Fossen 2011 eq. 6.43]."""
    Ms = 0.5 * (M + M.T)
    a = Ms[:3, :3] @ nu[:3] + Ms[:3, 3:] @ nu[3:]
    b = Ms[3:, :3] @ nu[:3] + Ms[3:, 3:] @ nu[3:]
    C = np.zeros((6, 6))
    C[:3, 3:] = -_skew(a)
    C[3:, :3] = -_skew(a)
    C[3:, 3:] = -_skew(b)
    return C


def _j_dot_fd(eta, nu, h=1e-6):
    """dJ/dt along eta_dot = J(eta) nu by central differences (error O(h^2))."""
    eta_dot = J(eta) @ nu
    return (J(eta + h * eta_dot) - J(eta - h * eta_dot)) / (2.0 * h)


def _random_pose(rng):
    return np.concatenate([rng.normal(size=3), rng.uniform(-1.2, 1.2, 3)]), rng.normal(size=6) * 0.5


def test_j_dot_equals_finite_differences_of_j():
    rng = np.random.default_rng(11)
    for _ in range(200):
        eta, nu = _random_pose(rng)
        np.testing.assert_allclose(J_dot(eta, nu), _j_dot_fd(eta, nu), rtol=0, atol=1e-7)


@pytest.mark.parametrize('name', VEHICLES)
def test_plant_coriolis_force_equals_the_matrix_form(name):
    v = load_vehicle(name)
    rng = np.random.default_rng(12)
    for _ in range(200):
        nu = rng.normal(size=6) * rng.choice([0.1, 1.0, 3.0])
        want = _coriolis_matrix(v.M, nu) @ nu
        got = np.array(coriolis_force_s(v.pv, 0, 1, tuple(float(x) for x in nu)))
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())


@pytest.mark.parametrize('name', VEHICLES)
def test_model_wrench_gives_the_requested_acceleration_with_a_finite_difference_j_dot(name):
    # eta_ddot = J nu_dot + J_dot nu  [P eq. 2 differentiated]; J_dot here is not the kernel's
    v = load_vehicle(name)
    rng = np.random.default_rng(13)
    for _ in range(50):
        eta, nu = _random_pose(rng)
        eta[3:] *= 0.5
        a = rng.normal(size=6)
        tau = model_wrench(v, eta, J(eta) @ nu, a)
        eta_ddot = J(eta) @ nu_dot(v, Rzyx(*eta[3:]), nu, tau) + _j_dot_fd(eta, nu) @ nu
        np.testing.assert_allclose(eta_ddot, a, rtol=0, atol=1e-6)
