"""Kinematics in Fossen's notation: Rzyx, Tzyx, J(eta), J_dot, quaternions, yaw wrap.

eta = [x y z phi theta psi] in odom_ned, nu = [u v w p q r] in base_link_fsd.
Quaternions are [w, x, y, z] (scalar first) here; ROS messages use x, y, z, w.
"""
from __future__ import annotations

import math

import numpy as np

from auv_control.errors import SingularityError

GIMBAL_TOL = 1e-6  # |cos(theta)| below this is treated as theta = +-pi/2


def wrap_angle(a):
    """Wrap angle(s) to (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(a, dtype=float), 2.0 * np.pi)


def skew(a: np.ndarray) -> np.ndarray:
    """Skew-symmetric S(a) with S(a) b = a x b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def Rzyx(phi: float, theta: float, psi: float) -> np.ndarray:
    """Rotation body -> NED for zyx Euler angles."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return np.array([
        [cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st],
        [sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf],
        [-st, ct * sf, ct * cf],
    ])


def _cos_theta(theta: float) -> float:
    ct = math.cos(theta)
    if abs(ct) < GIMBAL_TOL:
        msg = f'Tzyx singular: theta={theta:.6f} rad within {GIMBAL_TOL} of +-pi/2 (Assumption 1)'
        raise SingularityError(msg)
    return ct


def Tzyx(phi: float, theta: float) -> np.ndarray:
    """Euler-rate map Theta_dot = T(Theta) omega."""
    ct = _cos_theta(theta)
    cf, sf, tt = math.cos(phi), math.sin(phi), math.tan(theta)
    return np.array([[1.0, sf * tt, cf * tt], [0.0, cf, -sf], [0.0, sf / ct, cf / ct]])


T = Tzyx


def J(eta: np.ndarray) -> np.ndarray:
    """Kinematic map eta_dot = J(eta) nu  [P eq. 2]."""
    out = np.zeros((6, 6))
    out[:3, :3] = Rzyx(eta[3], eta[4], eta[5])
    out[3:, 3:] = Tzyx(eta[3], eta[4])
    return out


def J_inv(eta: np.ndarray) -> np.ndarray:
    """Inverse of J(eta): R^T and T^-1 blocks (closed form)."""
    phi, theta = eta[3], eta[4]
    ct = _cos_theta(theta)
    cf, sf, st = math.cos(phi), math.sin(phi), math.sin(theta)
    out = np.zeros((6, 6))
    out[:3, :3] = Rzyx(phi, theta, eta[5]).T
    out[3:, 3:] = np.array([[1.0, 0.0, -st], [0.0, cf, ct * sf], [0.0, -sf, ct * cf]])
    return out


def J_dot(eta: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """Time derivative of J(eta) along eta_dot = J(eta) nu."""
    phi, theta = eta[3], eta[4]
    ct = _cos_theta(theta)
    cf, sf, st, tt = math.cos(phi), math.sin(phi), math.sin(theta), math.tan(theta)
    omega = nu[3:]
    Tm = Tzyx(phi, theta)
    phi_dot, theta_dot, _ = Tm @ omega
    dT_dphi = np.array([[0.0, cf * tt, -sf * tt], [0.0, -sf, -cf], [0.0, cf / ct, -sf / ct]])
    dT_dtheta = np.array([[0.0, sf / ct**2, cf / ct**2], [0.0, 0.0, 0.0],
                          [0.0, sf * st / ct**2, cf * st / ct**2]])
    out = np.zeros((6, 6))
    out[:3, :3] = Rzyx(phi, theta, eta[5]) @ skew(omega)  # R_dot = R S(omega)
    out[3:, 3:] = dT_dphi * phi_dot + dT_dtheta * theta_dot
    return out


def quat_from_euler(phi: float, theta: float, psi: float) -> np.ndarray:
    """Unit quaternion [w x y z] of the zyx Euler angles."""
    cf, sf = math.cos(phi / 2), math.sin(phi / 2)
    ct, st = math.cos(theta / 2), math.sin(theta / 2)
    cp, sp = math.cos(psi / 2), math.sin(psi / 2)
    return np.array([
        cf * ct * cp + sf * st * sp,
        sf * ct * cp - cf * st * sp,
        cf * st * cp + sf * ct * sp,
        cf * ct * sp - sf * st * cp,
    ])


def euler_from_quat(q: np.ndarray) -> np.ndarray:
    """Zyx Euler angles [phi theta psi] of a unit quaternion [w x y z]."""
    w, x, y, z = q
    phi = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    theta = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    psi = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.array([phi, theta, psi])


def rotation_from_quat(q: np.ndarray) -> np.ndarray:
    """Rotation matrix body -> NED of a unit quaternion [w x y z]."""
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a (x) b of quaternions [w x y z]."""
    w0, x0, y0, z0 = a
    w1, x1, y1, z1 = b
    return np.array([w0 * w1 - x0 * x1 - y0 * y1 - z0 * z1, w0 * x1 + x0 * w1 + y0 * z1 - z0 * y1,
                     w0 * y1 - x0 * z1 + y0 * w1 + z0 * x1, w0 * z1 + x0 * y1 - y0 * x1 + z0 * w1])


def quat_rate(q: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """q_dot = 1/2 q (x) [0, omega] for body rates omega."""
    w, x, y, z = q
    p, qq, r = omega
    return 0.5 * np.array([
        -x * p - y * qq - z * r,
        w * p + y * r - z * qq,
        w * qq + z * p - x * r,
        w * r + x * qq - y * p,
    ])
