"""Vehicle dynamics M nu_dot + C(nu) nu + D(nu) nu + g(eta) = tau + w  [P eq. 1].

Fossen (2011) notation; all functions are pure (numpy in, numpy out).
"""
from __future__ import annotations

import numpy as np

from auv_sim.kinematics import Rzyx, skew
from auv_sim.vehicle import VehicleParams

GRAVITY_NED = np.array([0.0, 0.0, 1.0])  # unit 'down' in odom_ned


def mass_matrix(p: VehicleParams) -> np.ndarray:
    """M = M_RB + M_A (6x6, symmetric positive definite)."""
    return p.M


def coriolis(M: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """C(nu) derived from M (C_RB + C_A when M = M_RB + M_A)  [Fossen 2011 eq. 6.43].

    Skew-symmetric by construction, so nu^T C(nu) nu = 0.
    """
    Ms = 0.5 * (M + M.T)
    a = Ms[:3, :3] @ nu[:3] + Ms[:3, 3:] @ nu[3:]
    b = Ms[3:, :3] @ nu[:3] + Ms[3:, 3:] @ nu[3:]
    C = np.zeros((6, 6))
    Sa = skew(a)
    C[:3, 3:] = -Sa
    C[3:, :3] = -Sa
    C[3:, 3:] = -skew(b)
    return C


def damping(p: VehicleParams, nu: np.ndarray) -> np.ndarray:
    """D(nu) = D_L + D_NL |nu| (diagonal, positive), times the plant's damping scale."""
    return np.diag(p.damping_scale * (p.linear_damping + p.quadratic_damping * np.abs(nu)))


def restoring_R(p: VehicleParams, R: np.ndarray) -> np.ndarray:
    """g for rotation body -> NED R: weight at r_g, buoyancy at r_b."""
    f_g = R.T @ (p.W * GRAVITY_NED)
    f_b = -R.T @ (p.B * GRAVITY_NED)
    return -np.concatenate([f_g + f_b, np.cross(p.r_g, f_g) + np.cross(p.r_b, f_b)])


def restoring(p: VehicleParams, eta: np.ndarray) -> np.ndarray:
    """Gravity and buoyancy vector g(eta)  [P eq. 1]."""
    return restoring_R(p, Rzyx(eta[3], eta[4], eta[5]))


def nu_dot(p: VehicleParams, R: np.ndarray, nu: np.ndarray, tau: np.ndarray,
           v_c: np.ndarray | None = None, v_c_dot: np.ndarray | None = None) -> np.ndarray:
    """Body acceleration for total wrench tau (control + disturbance) and NED current v_c.

    With a current the hydrodynamic terms act on nu_r = nu - nu_c (Fossen 2011, relative-velocity
    form M nu_r_dot + C(nu_r) nu_r + D(nu_r) nu_r + g = tau); nu_c_dot follows from the
    current's NED velocity and rate.
    """
    if v_c is None:
        rhs = tau - coriolis(p.M, nu) @ nu - damping(p, nu) @ nu - restoring_R(p, R)
        return p.M_inv @ rhs
    nu_c = np.concatenate([R.T @ v_c, np.zeros(3)])
    nu_r = nu - nu_c
    rhs = tau - coriolis(p.M, nu_r) @ nu_r - damping(p, nu_r) @ nu_r - restoring_R(p, R)
    dvc = np.zeros(3) if v_c_dot is None else v_c_dot
    nu_c_dot = np.concatenate([-skew(nu[3:]) @ nu_c[:3] + R.T @ dvc, np.zeros(3)])
    return p.M_inv @ rhs + nu_c_dot


def kinetic_energy(p: VehicleParams, nu: np.ndarray) -> float:
    """1/2 nu^T M nu (J)."""
    return 0.5 * float(nu @ p.M @ nu)
