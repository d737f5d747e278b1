"""Kinematics in Fossen's notation: Rzyx, Tzyx, J(eta), J_dot, quaternions, yaw wrap.

eta = [x y z phi theta psi] in odom_ned, nu = [u v w p q r] in base_link_fsd.
Quaternions are [w, x, y, z] (scalar first) here; ROS messages use x, y, z, w.
"""
from __future__ import annotations

import math

import numpy as np

from auv_control.errors import SingularityError
from auv_control.model import kinematics_kernels as K

GIMBAL_TOL = 1e-6  # |cos(theta)| below this is treated as theta = +-pi/2


def wrap_angle(a):
    """Wrap angle(s) to (-pi, pi]."""
    a = np.asarray(a, dtype=float)
    out = np.empty(a.shape)
    K.wrap_angles_into(np.ascontiguousarray(a).reshape(-1), out.reshape(-1))
    return out if out.ndim else out[()]


def skew(a: np.ndarray) -> np.ndarray:
    """Skew-symmetric S(a) with S(a) b = a x b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def Rzyx(phi: float, theta: float, psi: float) -> np.ndarray:
    """Rotation body -> NED for zyx Euler angles."""
    out = np.empty((3, 3))
    K.rzyx_into(float(phi), float(theta), float(psi), out)
    return out


def cos_theta_checked(theta: float) -> float:
    """cos(theta); SingularityError within GIMBAL_TOL of theta = +-pi/2, where Tzyx and J(eta)
    are singular (Assumption 1)."""
    ct = math.cos(theta)
    if abs(ct) < GIMBAL_TOL:
        msg = f'Tzyx singular: theta={theta:.6f} rad within {GIMBAL_TOL} of +-pi/2 (Assumption 1)'
        raise SingularityError(msg)
    return ct


def Tzyx(phi: float, theta: float) -> np.ndarray:
    """Euler-rate map Theta_dot = T(Theta) omega."""
    cos_theta_checked(theta)
    out = np.empty((3, 3))
    K.tzyx_into(float(phi), float(theta), out)
    return out


T = Tzyx


def _vec(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=float)


def J(eta: np.ndarray) -> np.ndarray:
    """Kinematic map eta_dot = J(eta) nu  [P eq. 2]."""
    cos_theta_checked(eta[4])
    out = np.empty((6, 6))
    K.j_into(_vec(eta), out)
    return out


def J_dot(eta: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """Time derivative of J(eta) along eta_dot = J(eta) nu."""
    cos_theta_checked(eta[4])
    out = np.empty((6, 6))
    K.j_dot_into(_vec(eta), _vec(nu), out)
    return out


def quat_from_euler(phi: float, theta: float, psi: float) -> np.ndarray:
    """Unit quaternion [w x y z] of the zyx Euler angles."""
    out = np.empty(4)
    K.quat_from_euler_into(float(phi), float(theta), float(psi), out)
    return out


def euler_from_quat(q: np.ndarray) -> np.ndarray:
    """Zyx Euler angles [phi theta psi] of a unit quaternion [w x y z]."""
    out = np.empty(3)
    K.euler_from_quat_into(_vec(q), out)
    return out


def rotation_from_quat(q: np.ndarray) -> np.ndarray:
    """Rotation matrix body -> NED of a unit quaternion [w x y z]."""
    out = np.empty((3, 3))
    K.rotation_from_quat_into(_vec(q), out)
    return out


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a (x) b of quaternions [w x y z]."""
    out = np.empty(4)
    K.quat_multiply_into(_vec(a), _vec(b), out)
    return out


def quat_rate(q: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """q_dot = 1/2 q (x) [0, omega] for body rates omega."""
    out = np.empty(4)
    K.quat_rate_into(_vec(q), _vec(omega), out)
    return out
