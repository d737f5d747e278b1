"""Plant state and its RK4 step; attitude integrated as a unit quaternion.

State x (13,) = [p (3, odom_ned), q (4, [w x y z] body -> NED), nu (6, base_link_fsd)].
"""
from __future__ import annotations

import numpy as np

from auv_sim.integrate import rk4_step
from auv_sim.kinematics import euler_from_quat, quat_from_euler, quat_rate, rotation_from_quat
from auv_sim.model import nu_dot
from auv_sim.vehicle import VehicleParams

P, Q, NU = slice(0, 3), slice(3, 7), slice(7, 13)


def initial_state(eta: np.ndarray, nu: np.ndarray | None = None) -> np.ndarray:
    """Plant state from eta = [x y z phi theta psi] and nu."""
    x = np.zeros(13)
    x[P] = eta[:3]
    x[Q] = quat_from_euler(eta[3], eta[4], eta[5])
    x[NU] = np.zeros(6) if nu is None else nu
    return x


def eta_of(x: np.ndarray) -> np.ndarray:
    """eta = [x y z phi theta psi] of a plant state."""
    return np.concatenate([x[P], euler_from_quat(x[Q])])


def plant_dynamics(t: float, x: np.ndarray, p: VehicleParams, tau: np.ndarray,
                   v_c: np.ndarray | None = None, v_c_dot: np.ndarray | None = None) -> np.ndarray:
    """x_dot for total body wrench tau (thrust + disturbance) and NED current v_c."""
    q = x[Q]
    R = rotation_from_quat(q / np.linalg.norm(q))
    nu = x[NU]
    out = np.empty(13)
    out[P] = R @ nu[:3]                       # [P eq. 2], linear part
    out[Q] = quat_rate(q, nu[3:])             # [P eq. 2], angular part as quaternion
    out[NU] = nu_dot(p, R, nu, tau, v_c, v_c_dot)  # [P eq. 1]
    return out


def plant_step(x: np.ndarray, p: VehicleParams, tau: np.ndarray, dt: float,
               v_c: np.ndarray | None = None, v_c_dot: np.ndarray | None = None) -> np.ndarray:
    """One RK4 step of the plant (wrench held over the step); quaternion renormalised."""
    x_new = rk4_step(plant_dynamics, 0.0, x, dt, p, tau, v_c, v_c_dot)
    x_new[Q] /= np.linalg.norm(x_new[Q])
    return x_new


def specific_force(p: VehicleParams, x: np.ndarray, x_dot: np.ndarray) -> np.ndarray:
    """What an accelerometer at the body origin measures: a_body - R^T g (m/s^2)."""
    R = rotation_from_quat(x[Q])
    nu = x[NU]
    a = x_dot[NU][:3] + np.cross(nu[3:], nu[:3])
    return a - R.T @ np.array([0.0, 0.0, p.gravity])
