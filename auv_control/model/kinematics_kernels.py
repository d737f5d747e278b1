"""Kinematics as numba kernels on plain float64 arrays: the zyx Euler rotation R(Theta), the
Euler-rate map T(Theta), J(eta) = diag(R, T), its inverse and its time derivative J_dot, unit
quaternions (rotation, Hamilton product, q_dot) and angle wrapping. Fossen (2011) notation;
[P eq. N] is the paper's equation N.

`auv_control.model.kinematics` delegates here (keeping its own signatures); the controller's
kernels (`auv_control.control.law_kernels`, `auv_control.estimation.estimator_kernels`), the plant's
(`auv_sim.plant.kernels`) and the batch core build on these. Conventions (``*_into``,
``*_s``, lane arrays) as in `auv_control.model.dynamics_kernels`, which holds the dynamics.
"""
from __future__ import annotations

import math

from numba import njit

from auv_control.model.vecmath import asin_s, atan2_s, sincos_s
from auv_control.runtime.jit import JIT, JIT_CALLED, JIT_INLINE, node_called, node_entries  # numba set-up first


@njit(**JIT_INLINE)
def wrap_s(a):
    """Wrap an angle to (-pi, pi]."""
    return math.pi - (math.pi - a) % (2.0 * math.pi)


@njit(**JIT_INLINE)
def wrap_in_range_s(a):
    """`wrap_s(a)` where `wraps_plainly_s(a)`: the modulo is then the identity, so no fmod
    call (which keeps a lane loop scalar) and the same bits."""
    return math.pi - (math.pi - a)


@njit(**JIT_INLINE)
def wraps_plainly_s(a):
    """True where `wrap_in_range_s(a) == wrap_s(a)`: a in (-pi, pi] up to rounding."""
    return 0.0 <= math.pi - a < 2.0 * math.pi


@njit(**JIT)
def wrap_angles_into(a, out):
    """out[i] = `wrap_s(a[i])` (1-D arrays; no product in wrap_s, so no FMA: the bits of
    `wrap_s` anywhere)."""
    for i in range(a.shape[0]):
        out[i] = wrap_s(a[i])



@njit(**JIT_INLINE)
def euler_trig_s(phi, theta, psi):
    """(cos phi, sin phi, cos theta, sin theta, cos psi, sin psi, 1 / cos theta): the one
    division the Euler-rate maps need (`tzyx_s`, `j_dot_s`)."""
    sf, cf = sincos_s(phi)
    st, ct = sincos_s(theta)
    sp, cp = sincos_s(psi)
    return cf, sf, ct, st, cp, sp, 1.0 / ct


@njit(**JIT_INLINE)
def rzyx_s(cf, sf, ct, st, cp, sp):
    """Rotation body -> NED (row-major 9-tuple) for zyx Euler angles given by their cos/sin  [P eq. 2]."""
    return (cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st,
            sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf,
            -st, ct * sf, ct * cf)


@njit(**JIT_INLINE)
def tzyx_s(cf, sf, st, ict):
    """Euler-rate map T(Theta) (row-major 9-tuple): Theta_dot = T omega; ict = 1 / cos theta."""
    tt = st * ict
    return (1.0, sf * tt, cf * tt, 0.0, cf, -sf, 0.0, sf * ict, cf * ict)


@njit(**JIT_INLINE)
def _put9(M, t):
    """Write a row-major 9-tuple into the 3x3 array M."""
    M[0, 0], M[0, 1], M[0, 2] = t[0], t[1], t[2]
    M[1, 0], M[1, 1], M[1, 2] = t[3], t[4], t[5]
    M[2, 0], M[2, 1], M[2, 2] = t[6], t[7], t[8]


@njit(**JIT_INLINE)
def rzyx_into(phi, theta, psi, R):
    """Rotation body -> NED for zyx Euler angles [P eq. 2]."""
    cf, sf, ct, st, cp, sp, _ = euler_trig_s(phi, theta, psi)
    _put9(R, rzyx_s(cf, sf, ct, st, cp, sp))


@njit(**JIT_INLINE)
def tzyx_into(phi, theta, T):
    """Euler-rate map Theta_dot = T(Theta) omega (caller checks cos(theta) != 0)."""
    sf, cf = sincos_s(phi)
    st, ct = sincos_s(theta)
    _put9(T, tzyx_s(cf, sf, st, 1.0 / ct))


@njit(**JIT_INLINE)
def j_into(eta, out):
    """Kinematic map J(eta) = diag(R, T)  [P eq. 2]."""
    out[:, :] = 0.0
    rzyx_into(eta[3], eta[4], eta[5], out[:3, :3])
    tzyx_into(eta[3], eta[4], out[3:, 3:])


@njit(**JIT_INLINE)
def t_inv_s(cf, sf, ct, st):
    """Closed-form T(Theta)^-1 (row-major 9-tuple)."""
    return (1.0, 0.0, -st, 0.0, cf, ct * sf, 0.0, -sf, ct * cf)


@njit(**JIT_CALLED)
def j_inv_s(R, Ti, y0, y1, y2, y3, y4, y5):
    """J(eta)^-1 y = [R^T y[:3]; T^-1 y[3:]] for R, T^-1 row-major 9-tuples (`rzyx_s`, `t_inv_s`)  [P eq. 2]."""
    return (0.0 + R[0] * y0 + R[3] * y1 + R[6] * y2, 0.0 + R[1] * y0 + R[4] * y1 + R[7] * y2,
            0.0 + R[2] * y0 + R[5] * y1 + R[8] * y2,
            y3 + Ti[2] * y5, Ti[4] * y4 + Ti[5] * y5, Ti[7] * y4 + Ti[8] * y5)


@njit(**JIT_INLINE)
def j_dot_s(cf, sf, st, ict, R, p, q, r):
    """dJ/dt along eta_dot = J(eta) nu for body rates (p, q, r): R S(omega) (9-tuple) and the
    nonzero entries of dT/dphi phi_dot + dT/dtheta theta_dot (T33 = 0, 6-tuple: T34 T35 T44 T45 T54 T55)."""
    tt = st * ict
    phi_dot = p + sf * tt * q + cf * tt * r
    theta_dot = cf * q - sf * r
    ict2 = ict * ict
    rs = (R[1] * r - R[2] * q, -R[0] * r + R[2] * p, R[0] * q - R[1] * p,   # S(omega) = [[0,-r,q],[r,0,-p],[-q,p,0]]
          R[4] * r - R[5] * q, -R[3] * r + R[5] * p, R[3] * q - R[4] * p,
          R[7] * r - R[8] * q, -R[6] * r + R[8] * p, R[6] * q - R[7] * p)
    td = (cf * tt * phi_dot + sf * ict2 * theta_dot, -sf * tt * phi_dot + cf * ict2 * theta_dot,
          -sf * phi_dot, -cf * phi_dot,
          cf * ict * phi_dot + sf * st * ict2 * theta_dot, -sf * ict * phi_dot + cf * st * ict2 * theta_dot)
    return rs, td


@njit(**JIT_INLINE)
def j_dot_into(eta, nu, out):
    """dJ/dt along eta_dot = J(eta) nu: R S(omega) and dT/dphi phi_dot + dT/dtheta theta_dot."""
    cf, sf, ct, st, cp, sp, ict = euler_trig_s(eta[3], eta[4], eta[5])
    rs, td = j_dot_s(cf, sf, st, ict, rzyx_s(cf, sf, ct, st, cp, sp), nu[3], nu[4], nu[5])
    out[:, :] = 0.0
    for i in range(3):
        for j in range(3):
            out[i, j] = rs[3 * i + j]
    out[3, 4], out[3, 5] = td[0], td[1]
    out[4, 4], out[4, 5] = td[2], td[3]
    out[5, 4], out[5, 5] = td[4], td[5]


@njit(**JIT_INLINE)
def quat_from_euler_s(phi, theta, psi):
    """Unit quaternion (w, x, y, z) of zyx Euler angles."""
    sf, cf = sincos_s(phi / 2)
    st, ct = sincos_s(theta / 2)
    sp, cp = sincos_s(psi / 2)
    return (cf * ct * cp + sf * st * sp, sf * ct * cp - cf * st * sp,
            cf * st * cp + sf * ct * sp, cf * ct * sp - sf * st * cp)


@njit(**JIT_INLINE)
def quat_from_euler_into(phi, theta, psi, out):
    """Unit quaternion [w x y z] of zyx Euler angles."""
    out[0], out[1], out[2], out[3] = quat_from_euler_s(phi, theta, psi)


@node_called
@njit(**JIT_INLINE)
def euler_s(w, x, y, z):
    """Zyx Euler angles (phi, theta, psi) of a unit quaternion w + xi + yj + zk."""
    return (atan2_s(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)),
            asin_s(max(-1.0, min(1.0, 2 * (w * y - z * x)))),
            atan2_s(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


@njit(**JIT_INLINE)
def euler_from_quat_into(q, out):
    """Zyx Euler angles [phi theta psi] of a unit quaternion [w x y z]."""
    out[0], out[1], out[2] = euler_s(q[0], q[1], q[2], q[3])


@njit(**JIT_CALLED)
def rotation_scaled_s(w, x, y, z, s):
    """Rotation matrix body -> NED (row-major 9-tuple) of the quaternion w + xi + yj + zk of
    any norm, given s = 2 / |q|^2 (one division, no square root, for the RK4 stages)."""
    return (1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w),
            s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w),
            s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y))


@njit(**JIT_INLINE)
def rotation_wxyz_s(w, x, y, z):
    """Rotation matrix body -> NED (row-major 9-tuple) of the unit quaternion w + xi + yj + zk."""
    return rotation_scaled_s(w, x, y, z, 2.0)


@njit(**JIT_INLINE)
def rotation_from_wxyz_into(w, x, y, z, R):
    """Rotation matrix body -> NED of the unit quaternion w + xi + yj + zk."""
    _put9(R, rotation_wxyz_s(w, x, y, z))


@njit(**JIT_INLINE)
def rotation_from_quat_into(q, R):
    """Rotation matrix body -> NED of a unit quaternion [w x y z]."""
    _put9(R, rotation_wxyz_s(q[0], q[1], q[2], q[3]))


@njit(**JIT_INLINE)
def quat_multiply_s(w0, x0, y0, z0, w1, x1, y1, z1):
    """Hamilton product (w0 + x0 i + ...) (x) (w1 + x1 i + ...)."""
    return (w0 * w1 - x0 * x1 - y0 * y1 - z0 * z1, w0 * x1 + x0 * w1 + y0 * z1 - z0 * y1,
            w0 * y1 - x0 * z1 + y0 * w1 + z0 * x1, w0 * z1 + x0 * y1 - y0 * x1 + z0 * w1)


@njit(**JIT_INLINE)
def quat_multiply_into(a, b, out):
    """Hamilton product a (x) b of quaternions [w x y z]."""
    out[0], out[1], out[2], out[3] = quat_multiply_s(a[0], a[1], a[2], a[3], b[0], b[1], b[2], b[3])


@njit(**JIT_CALLED)
def quat_rate_s(w, x, y, z, p, q, r):
    """q_dot = 1/2 q (x) [0, omega] for body rates omega  [P eq. 2], angular part."""
    return (0.5 * (-x * p - y * q - z * r), 0.5 * (w * p + y * r - z * q),
            0.5 * (w * q + z * p - x * r), 0.5 * (w * r + x * q - y * p))


@njit(**JIT_INLINE)
def quat_rate_into(q, omega, out):
    """q_dot = 1/2 q (x) [0, omega] for body rates omega  [P eq. 2], angular part."""
    out[0], out[1], out[2], out[3] = quat_rate_s(q[0], q[1], q[2], q[3], omega[0], omega[1], omega[2])



# --- node entry points: what the public core functions call from Python ------------------
# (see `auv_control.runtime.jit.node_entries`; the batch core calls the kernels above, inlined)
node_entries(globals(), (
    'rzyx_into', 'tzyx_into', 'j_into', 'j_dot_into', 'quat_from_euler_into', 'euler_from_quat_into',
    'rotation_from_quat_into', 'quat_multiply_into', 'quat_rate_into'))
