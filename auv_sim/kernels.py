"""The plant's equations, written once as numba kernels on plain float64 arrays.

`auv_sim.kinematics`, `auv_sim.model`, `auv_sim.plant`, `auv_sim.sensors`,
`auv_sim.thrusters` and `auv_sim.disturbance` delegate here (keeping their own signatures),
and the batch core (`auv_control.batch`) calls the same kernels per vehicle, so the
single-vehicle and the batch path share one copy of the maths.

Conventions: ``*_into`` kernels write their result into the last array argument(s) and
allocate nothing (the batch inner loop runs them millions of times); scratch arrays are
passed in. A vehicle is a flat vector ``pv`` (layout below, built by `vehicle_vector`).
Fossen (2011) notation; [P eq. N] is the paper's equation N.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, vectorize

JIT = dict(cache=True, error_model='numpy')
JIT_INLINE = dict(JIT, inline='always')  # small helpers of the hot loop: numba IR-level inlining

# --- vehicle vector layout (VehicleParams -> pv) ----------------------------------------
PV_M, PV_MI, PV_DL, PV_DQ, PV_DS = 0, 36, 72, 78, 84
PV_W, PV_B, PV_RG, PV_RB, PV_RHO, PV_G = 90, 91, 92, 95, 98, 99
PV_LEN = 100


def vehicle_vector(p) -> np.ndarray:
    """Flat float64 vector of a VehicleParams: M, M^-1, D_L, D_NL, damping scale, W, B, r_g, r_b, rho, g."""
    pv = np.empty(PV_LEN)
    pv[PV_M:PV_M + 36] = np.asarray(p.M, dtype=float).ravel()
    pv[PV_MI:PV_MI + 36] = np.asarray(p.M_inv, dtype=float).ravel()
    pv[PV_DL:PV_DL + 6] = p.linear_damping
    pv[PV_DQ:PV_DQ + 6] = p.quadratic_damping
    pv[PV_DS:PV_DS + 6] = np.broadcast_to(np.asarray(p.damping_scale, dtype=float), (6,))
    pv[PV_W] = p.W
    pv[PV_B] = p.B
    pv[PV_RG:PV_RG + 3] = p.r_g
    pv[PV_RB:PV_RB + 3] = p.r_b
    pv[PV_RHO] = p.rho
    pv[PV_G] = p.gravity
    return pv


# --- kinematics ---------------------------------------------------------------------------

@njit(**JIT_INLINE)
def wrap_s(a):
    """Wrap an angle to (-pi, pi]."""
    return math.pi - (math.pi - a) % (2.0 * math.pi)


@vectorize(['float64(float64)'], cache=True)
def wrap_angle_k(a):
    """`wrap_s` as a numpy ufunc."""
    return wrap_s(a)


@njit(**JIT_INLINE)
def sgn(s):
    """sgn(s) in {-1, 0, 1} (numpy's sign)."""
    return 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)


@njit(**JIT_INLINE)
def rzyx_into(phi, theta, psi, R):
    """Rotation body -> NED for zyx Euler angles [P eq. 2]."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    R[0, 0] = cp * ct
    R[0, 1] = -sp * cf + cp * st * sf
    R[0, 2] = sp * sf + cp * cf * st
    R[1, 0] = sp * ct
    R[1, 1] = cp * cf + sf * st * sp
    R[1, 2] = -cp * sf + st * sp * cf
    R[2, 0] = -st
    R[2, 1] = ct * sf
    R[2, 2] = ct * cf


@njit(**JIT_INLINE)
def tzyx_into(phi, theta, T):
    """Euler-rate map Theta_dot = T(Theta) omega (caller checks cos(theta) != 0)."""
    ct = math.cos(theta)
    cf, sf, tt = math.cos(phi), math.sin(phi), math.tan(theta)
    T[0, 0] = 1.0
    T[0, 1] = sf * tt
    T[0, 2] = cf * tt
    T[1, 0] = 0.0
    T[1, 1] = cf
    T[1, 2] = -sf
    T[2, 0] = 0.0
    T[2, 1] = sf / ct
    T[2, 2] = cf / ct


@njit(**JIT_INLINE)
def j_into(eta, out):
    """Kinematic map J(eta) = diag(R, T)  [P eq. 2]."""
    out[:, :] = 0.0
    rzyx_into(eta[3], eta[4], eta[5], out[:3, :3])
    tzyx_into(eta[3], eta[4], out[3:, 3:])


@njit(**JIT_INLINE)
def j_inv_into(eta, out):
    """J(eta)^-1: R^T and the closed-form T^-1."""
    phi, theta = eta[3], eta[4]
    ct = math.cos(theta)
    cf, sf, st = math.cos(phi), math.sin(phi), math.sin(theta)
    out[:, :] = 0.0
    rzyx_into(phi, theta, eta[5], out[3:, :3])  # scratch: the lower-left block, zeroed below
    for i in range(3):
        for j in range(3):
            out[i, j] = out[3 + j, i]
    out[3:, :3] = 0.0
    out[3, 3] = 1.0
    out[3, 5] = -st
    out[4, 4] = cf
    out[4, 5] = ct * sf
    out[5, 4] = -sf
    out[5, 5] = ct * cf


@njit(**JIT_INLINE)
def j_dot_into(eta, nu, out):
    """dJ/dt along eta_dot = J(eta) nu: R S(omega) and dT/dphi phi_dot + dT/dtheta theta_dot."""
    phi, theta = eta[3], eta[4]
    ct = math.cos(theta)
    cf, sf, st, tt = math.cos(phi), math.sin(phi), math.sin(theta), math.tan(theta)
    p, q, r = nu[3], nu[4], nu[5]
    phi_dot = p + sf * tt * q + cf * tt * r
    theta_dot = cf * q - sf * r
    out[:, :] = 0.0
    R = out[3:, :3]  # scratch
    rzyx_into(phi, theta, eta[5], R)
    for i in range(3):  # R S(omega), S(omega) = [[0,-r,q],[r,0,-p],[-q,p,0]]
        a0, a1, a2 = R[i, 0], R[i, 1], R[i, 2]
        out[i, 0] = a1 * r - a2 * q
        out[i, 1] = -a0 * r + a2 * p
        out[i, 2] = a0 * q - a1 * p
    out[3:, :3] = 0.0
    ct2 = ct * ct
    out[3, 3] = 0.0
    out[3, 4] = cf * tt * phi_dot + sf / ct2 * theta_dot
    out[3, 5] = -sf * tt * phi_dot + cf / ct2 * theta_dot
    out[4, 4] = -sf * phi_dot
    out[4, 5] = -cf * phi_dot
    out[5, 4] = cf / ct * phi_dot + sf * st / ct2 * theta_dot
    out[5, 5] = -sf / ct * phi_dot + cf * st / ct2 * theta_dot


@njit(**JIT_INLINE)
def quat_from_euler_into(phi, theta, psi, out):
    """Unit quaternion [w x y z] of zyx Euler angles."""
    cf, sf = math.cos(phi / 2), math.sin(phi / 2)
    ct, st = math.cos(theta / 2), math.sin(theta / 2)
    cp, sp = math.cos(psi / 2), math.sin(psi / 2)
    out[0] = cf * ct * cp + sf * st * sp
    out[1] = sf * ct * cp - cf * st * sp
    out[2] = cf * st * cp + sf * ct * sp
    out[3] = cf * ct * sp - sf * st * cp


@njit(**JIT_INLINE)
def euler_from_quat_into(q, out):
    """Zyx Euler angles [phi theta psi] of a unit quaternion [w x y z]."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    out[0] = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    out[1] = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    out[2] = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


@njit(**JIT_INLINE)
def rotation_from_wxyz_into(w, x, y, z, R):
    """Rotation matrix body -> NED of the unit quaternion w + xi + yj + zk."""
    R[0, 0] = 1 - 2 * (y * y + z * z)
    R[0, 1] = 2 * (x * y - z * w)
    R[0, 2] = 2 * (x * z + y * w)
    R[1, 0] = 2 * (x * y + z * w)
    R[1, 1] = 1 - 2 * (x * x + z * z)
    R[1, 2] = 2 * (y * z - x * w)
    R[2, 0] = 2 * (x * z - y * w)
    R[2, 1] = 2 * (y * z + x * w)
    R[2, 2] = 1 - 2 * (x * x + y * y)


@njit(**JIT_INLINE)
def rotation_from_quat_into(q, R):
    """Rotation matrix body -> NED of a unit quaternion [w x y z]."""
    rotation_from_wxyz_into(q[0], q[1], q[2], q[3], R)


@njit(**JIT_INLINE)
def quat_multiply_into(a, b, out):
    """Hamilton product a (x) b of quaternions [w x y z]."""
    w0, x0, y0, z0 = a[0], a[1], a[2], a[3]
    w1, x1, y1, z1 = b[0], b[1], b[2], b[3]
    out[0] = w0 * w1 - x0 * x1 - y0 * y1 - z0 * z1
    out[1] = w0 * x1 + x0 * w1 + y0 * z1 - z0 * y1
    out[2] = w0 * y1 - x0 * z1 + y0 * w1 + z0 * x1
    out[3] = w0 * z1 + x0 * y1 - y0 * x1 + z0 * w1


@njit(**JIT_INLINE)
def quat_rate_into(q, omega, out):
    """q_dot = 1/2 q (x) [0, omega] for body rates omega  [P eq. 2], angular part."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    p, qq, r = omega[0], omega[1], omega[2]
    out[0] = 0.5 * (-x * p - y * qq - z * r)
    out[1] = 0.5 * (w * p + y * r - z * qq)
    out[2] = 0.5 * (w * qq + z * p - x * r)
    out[3] = 0.5 * (w * r + x * qq - y * p)


# --- dynamics [P eq. 1] -------------------------------------------------------------------

@njit(**JIT_INLINE)
def _ms_nu(M, nu, i):
    """Row i of Ms nu with Ms = (M + M^T) / 2."""
    s = 0.0
    for j in range(6):
        s += 0.5 * (M[i, j] + M[j, i]) * nu[j]
    return s


@njit(**JIT_INLINE)
def coriolis_into(M, nu, C):
    """C(nu) derived from M  [Fossen 2011 eq. 6.43]: [[0, -S(a)], [-S(a), -S(b)]], [a; b] = Ms nu."""
    a0, a1, a2 = _ms_nu(M, nu, 0), _ms_nu(M, nu, 1), _ms_nu(M, nu, 2)
    b0, b1, b2 = _ms_nu(M, nu, 3), _ms_nu(M, nu, 4), _ms_nu(M, nu, 5)
    C[:, :] = 0.0
    for off_r, off_c, x0, x1, x2 in ((0, 3, a0, a1, a2), (3, 0, a0, a1, a2), (3, 3, b0, b1, b2)):
        C[off_r + 0, off_c + 1] = x2      # -S(x)
        C[off_r + 0, off_c + 2] = -x1
        C[off_r + 1, off_c + 0] = -x2
        C[off_r + 1, off_c + 2] = x0
        C[off_r + 2, off_c + 0] = x1
        C[off_r + 2, off_c + 1] = -x0


# The hot kernels below address sub-vectors as (array, offset) pairs instead of slices:
# a numba array view costs about as much as the arithmetic of a whole kernel.

@njit(**JIT_INLINE)
def coriolis_force_o(pv, v, i, out, o):
    """C(nu) nu = [-a x omega; -a x v - b x omega], [a; b] = Ms nu  [Fossen 2011 eq. 6.43],
    for nu = v[i:i+6] and M from pv, into out[o:o+6] (C itself is `coriolis_into`)."""
    ab0 = ab1 = ab2 = ab3 = ab4 = ab5 = 0.0
    for j in range(6):
        vj = v[i + j]
        ab0 += 0.5 * (pv[PV_M + j] + pv[PV_M + 6 * j]) * vj
        ab1 += 0.5 * (pv[PV_M + 6 + j] + pv[PV_M + 6 * j + 1]) * vj
        ab2 += 0.5 * (pv[PV_M + 12 + j] + pv[PV_M + 6 * j + 2]) * vj
        ab3 += 0.5 * (pv[PV_M + 18 + j] + pv[PV_M + 6 * j + 3]) * vj
        ab4 += 0.5 * (pv[PV_M + 24 + j] + pv[PV_M + 6 * j + 4]) * vj
        ab5 += 0.5 * (pv[PV_M + 30 + j] + pv[PV_M + 6 * j + 5]) * vj
    u, vv, w, p, q, r = v[i], v[i + 1], v[i + 2], v[i + 3], v[i + 4], v[i + 5]
    out[o] = -(ab1 * r - ab2 * q)
    out[o + 1] = -(ab2 * p - ab0 * r)
    out[o + 2] = -(ab0 * q - ab1 * p)
    out[o + 3] = -(ab1 * w - ab2 * vv) - (ab4 * r - ab5 * q)
    out[o + 4] = -(ab2 * u - ab0 * w) - (ab5 * p - ab3 * r)
    out[o + 5] = -(ab0 * vv - ab1 * u) - (ab3 * q - ab4 * p)


@njit(**JIT_INLINE)
def damping_k(pv, i, nu_i):
    """Diagonal entry i of D(nu) = damping scale * (D_L + D_NL |nu|)."""
    return pv[PV_DS + i] * (pv[PV_DL + i] + pv[PV_DQ + i] * abs(nu_i))


@njit(**JIT_INLINE)
def damping_diag_into(pv, nu, d):
    """diag of D(nu)."""
    for i in range(6):
        d[i] = damping_k(pv, i, nu[i])


@njit(**JIT_INLINE)
def restoring_o(pv, R, out, o):
    """g(eta) for rotation R body -> NED: weight W at r_g, buoyancy B at r_b  [P eq. 1]."""
    W, B = pv[PV_W], pv[PV_B]
    fg0, fg1, fg2 = R[2, 0] * W, R[2, 1] * W, R[2, 2] * W      # R^T (W e_z)
    fb0, fb1, fb2 = -R[2, 0] * B, -R[2, 1] * B, -R[2, 2] * B   # -R^T (B e_z)
    gx, gy, gz = pv[PV_RG], pv[PV_RG + 1], pv[PV_RG + 2]
    bx, by, bz = pv[PV_RB], pv[PV_RB + 1], pv[PV_RB + 2]
    out[o] = -(fg0 + fb0)
    out[o + 1] = -(fg1 + fb1)
    out[o + 2] = -(fg2 + fb2)
    out[o + 3] = -((gy * fg2 - gz * fg1) + (by * fb2 - bz * fb1))
    out[o + 4] = -((gz * fg0 - gx * fg2) + (bz * fb0 - bx * fb2))
    out[o + 5] = -((gx * fg1 - gy * fg0) + (bx * fb1 - by * fb0))


@njit(**JIT_INLINE)
def restoring_into(pv, R, g):
    """g(eta) into g (6,)."""
    restoring_o(pv, R, g, 0)


@njit(**JIT_INLINE)
def nu_dot_o(pv, R, x, i, tau, v_c, v_c_dot, out, o, w):
    """Body acceleration from M nu_r_dot + C(nu_r) nu_r + D(nu_r) nu_r + g = tau  [P eq. 1],
    nu = x[i:i+6], nu_r = nu - nu_c for the NED current v_c (zeros: none), into out[o:o+6];
    w is scratch (>= 24)."""
    c0 = R[0, 0] * v_c[0] + R[1, 0] * v_c[1] + R[2, 0] * v_c[2]   # nu_c = [R^T v_c; 0]
    c1 = R[0, 1] * v_c[0] + R[1, 1] * v_c[1] + R[2, 1] * v_c[2]
    c2 = R[0, 2] * v_c[0] + R[1, 2] * v_c[1] + R[2, 2] * v_c[2]
    for k in range(6):
        w[k] = x[i + k]
    w[0] -= c0
    w[1] -= c1
    w[2] -= c2
    coriolis_force_o(pv, w, 0, w, 6)
    restoring_o(pv, R, w, 12)
    for k in range(6):
        w[18 + k] = tau[k] - w[6 + k] - damping_k(pv, k, w[k]) * w[k] - w[12 + k]
    for k in range(6):  # M^-1 rhs
        s = 0.0
        for j in range(6):
            s += pv[PV_MI + 6 * k + j] * w[18 + j]
        out[o + k] = s
    # nu_c_dot = [-omega x nu_c + R^T v_c_dot; 0]
    p, q, r = x[i + 3], x[i + 4], x[i + 5]
    out[o] += -(q * c2 - r * c1) + R[0, 0] * v_c_dot[0] + R[1, 0] * v_c_dot[1] + R[2, 0] * v_c_dot[2]
    out[o + 1] += -(r * c0 - p * c2) + R[0, 1] * v_c_dot[0] + R[1, 1] * v_c_dot[1] + R[2, 1] * v_c_dot[2]
    out[o + 2] += -(p * c1 - q * c0) + R[0, 2] * v_c_dot[0] + R[1, 2] * v_c_dot[1] + R[2, 2] * v_c_dot[2]


@njit(**JIT_INLINE)
def nu_dot_into(pv, R, nu, tau, v_c, v_c_dot, out, w):
    """nu_dot (6,) of `nu_dot_o`."""
    nu_dot_o(pv, R, nu, 0, tau, v_c, v_c_dot, out, 0, w)


@njit(**JIT_INLINE)
def quat_to_R_o(x, i, R):
    """R of the normalised quaternion x[i:i+4]."""
    n = math.sqrt(x[i] * x[i] + x[i + 1] * x[i + 1] + x[i + 2] * x[i + 2] + x[i + 3] * x[i + 3])
    rotation_from_wxyz_into(x[i] / n, x[i + 1] / n, x[i + 2] / n, x[i + 3] / n, R)


@njit(**JIT_INLINE)
def plant_dynamics_o(x, i, pv, tau, v_c, v_c_dot, out, o, R, w):
    """x_dot of the plant state x[i:i+13] = [p, q, nu]  [P eqs. 1-2] into out[o:o+13]."""
    quat_to_R_o(x, i + 3, R)
    u, v, ww = x[i + 7], x[i + 8], x[i + 9]
    for k in range(3):                           # [P eq. 2], linear part: p_dot = R v
        out[o + k] = R[k, 0] * u + R[k, 1] * v + R[k, 2] * ww
    qw, qx, qy, qz = x[i + 3], x[i + 4], x[i + 5], x[i + 6]
    p, q, r = x[i + 10], x[i + 11], x[i + 12]     # [P eq. 2], angular part: q_dot = 1/2 q (x) [0, omega]
    out[o + 3] = 0.5 * (-qx * p - qy * q - qz * r)
    out[o + 4] = 0.5 * (qw * p + qy * r - qz * q)
    out[o + 5] = 0.5 * (qw * q + qz * p - qx * r)
    out[o + 6] = 0.5 * (qw * r + qx * q - qy * p)
    nu_dot_o(pv, R, x, i + 7, tau, v_c, v_c_dot, out, o + 7, w)  # [P eq. 1]


@njit(**JIT_INLINE)
def plant_dynamics_into(x, pv, tau, v_c, v_c_dot, out, R, w):
    """x_dot (13,) of `plant_dynamics_o`; R (3,3) and w (>= 28) scratch."""
    plant_dynamics_o(x, 0, pv, tau, v_c, v_c_dot, out, 0, R, w)


@njit(**JIT)
def plant_step_into(x, pv, tau, h, v_c, v_c_dot, out, K, R, w):
    """One classical RK4 step of the plant (wrench and current held); quaternion renormalised.

    K (>= 65 floats, any shape) and R (3, 3), w (>= 28) are scratch; out may not alias x.
    """
    k = K.reshape(-1)  # stages at 0, 13, 26, 39; trial state at 52
    plant_dynamics_o(x, 0, pv, tau, v_c, v_c_dot, k, 0, R, w)
    for i in range(13):
        k[52 + i] = x[i] + 0.5 * h * k[i]
    plant_dynamics_o(k, 52, pv, tau, v_c, v_c_dot, k, 13, R, w)
    for i in range(13):
        k[52 + i] = x[i] + 0.5 * h * k[13 + i]
    plant_dynamics_o(k, 52, pv, tau, v_c, v_c_dot, k, 26, R, w)
    for i in range(13):
        k[52 + i] = x[i] + h * k[26 + i]
    plant_dynamics_o(k, 52, pv, tau, v_c, v_c_dot, k, 39, R, w)
    for i in range(13):
        out[i] = x[i] + (h / 6.0) * (k[i] + 2.0 * k[13 + i] + 2.0 * k[26 + i] + k[39 + i])
    n = math.sqrt(out[3] * out[3] + out[4] * out[4] + out[5] * out[5] + out[6] * out[6])
    for i in range(3, 7):
        out[i] /= n


@njit(**JIT_INLINE)
def specific_force_into(pv, x, x_dot, out, R):
    """Accelerometer at the body origin: a_body - R^T g, a_body = nu_dot[:3] + omega x v."""
    rotation_from_quat_into(x[3:7], R)
    u, v, w, p, q, r = x[7], x[8], x[9], x[10], x[11], x[12]
    g = pv[PV_G]
    out[0] = x_dot[7] + (q * w - r * v) - R[2, 0] * g
    out[1] = x_dot[8] + (r * u - p * w) - R[2, 1] * g
    out[2] = x_dot[9] + (p * v - q * u) - R[2, 2] * g


# --- thrusters and sensors ----------------------------------------------------------------

@njit(**JIT_INLINE)
def lag_gain_k(time_constant, dt):
    """Gain 1 - exp(-dt / T) of the exact first-order lag over dt."""
    return 1.0 - math.exp(-dt / time_constant)


@njit(**JIT_INLINE)
def thruster_lag_into(thrust, command, f_min, f_max, gain, failed, out):
    """`thruster_step_into` with the gains lag_gain_k(time_constant, dt) given (gain may be out)."""
    for i in range(thrust.shape[0]):
        target = min(max(command[i], f_min[i]), f_max[i])
        out[i] = 0.0 if failed[i] else thrust[i] + gain[i] * (target - thrust[i])


@njit(**JIT_INLINE)
def thruster_step_into(thrust, command, f_min, f_max, time_constant, dt, failed, out):
    """Exact first-order lag towards the saturated command over dt; failed thrusters give 0."""
    for i in range(thrust.shape[0]):
        out[i] = lag_gain_k(time_constant[i], dt)
    thruster_lag_into(thrust, command, f_min, f_max, out, failed, out)


@njit(**JIT_INLINE)
def thrust_wrench_into(B, u, out):
    """Body wrench tau = B u of thrusts u."""
    for i in range(6):
        s = 0.0
        for j in range(u.shape[0]):
            s += B[i, j] * u[j]
        out[i] = s


@njit(**JIT_INLINE)
def imu_into(x, f_specific, sd_att, sd_gyro, sd_accel, n, q_out, omega_out, acc_out, w):
    """IMU sample: attitude (x) noise quaternion, rates and specific force plus white noise.

    n (9,) are standard normals [attitude (3), gyro (3), accel (3)]; w (>= 8) scratch.
    """
    if sd_att > 0:
        dq = w[0:4]
        quat_from_euler_into(sd_att * n[0], sd_att * n[1], sd_att * n[2], dq)
        quat_multiply_into(x[3:7], dq, q_out)
    else:
        q_out[:] = x[3:7]
    for i in range(3):
        omega_out[i] = x[10 + i] + sd_gyro * n[3 + i]
        acc_out[i] = f_specific[i] + sd_accel * n[6 + i]


# Sensor noise: counter-based standard normals. Draw i of the stream with key `key` is a pure
# function of (key, i): splitmix64 outputs 2j+1 and 2j+2 of the state `key` give two uniforms,
# Box-Muller turns them into draws 2j (cosine half) and 2j+1 (sine half). No state but a
# counter, so a vehicle of the batch core and the single-vehicle loop draw the same numbers
# whatever the threads and chunks (Steele, Lea, Flood 2014, "Fast splittable PRNGs").
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_TWO_M53 = 2.0 ** -53


@njit(**JIT_INLINE)
def mix64_k(z):
    """splitmix64 finaliser of a uint64."""
    z = (z ^ (z >> np.uint64(30))) * _MIX1
    z = (z ^ (z >> np.uint64(27))) * _MIX2
    return z ^ (z >> np.uint64(31))


@njit(**JIT)
def stream_key_k(seed):
    """Stream key (uint64) of an integer seed >= 0."""
    return mix64_k(np.uint64(seed) * _GOLDEN + _MIX2)


@njit(**JIT_INLINE)
def normal_pair_k(key, j):
    """Draws 2j and 2j+1 of stream `key` (standard normals)."""
    c = np.uint64(j) * np.uint64(2)
    h1 = mix64_k(key + (c + np.uint64(1)) * _GOLDEN)
    h2 = mix64_k(key + (c + np.uint64(2)) * _GOLDEN)
    u1 = (np.float64(h1 >> np.uint64(11)) + 1.0) * _TWO_M53  # (0, 1]
    u2 = np.float64(h2 >> np.uint64(11)) * _TWO_M53
    r = math.sqrt(-2.0 * math.log(u1))
    a = 2.0 * math.pi * u2
    return r * math.cos(a), r * math.sin(a)


@njit(**JIT_INLINE)
def normals_into(key, start, out):
    """out[j] = draw start + j of stream `key` (start >= 0)."""
    n = out.shape[0]
    j = 0
    i = start
    while j < n:
        c, s = normal_pair_k(key, i >> 1)
        if i & 1:
            out[j] = s
            j += 1
            i += 1
        else:
            out[j] = c
            if j + 1 < n:
                out[j + 1] = s
            j += 2
            i += 2


@njit(**JIT_INLINE)
def pressure_k(z, rho, gravity, sd, n):
    """Absolute pressure p_atm + rho g z + sd n (Pa)."""
    return 101325.0 + rho * gravity * z + (sd * n if sd > 0 else 0.0)


@njit(**JIT_INLINE)
def depth_from_pressure_k(pressure, rho, gravity):
    """Depth z (m, down) from absolute pressure."""
    return (pressure - 101325.0) / (rho * gravity)


# --- disturbances -------------------------------------------------------------------------

@njit(**JIT_INLINE)
def ou_step_k(x, mean, mu, sigma, dt, noise):
    """Exact step of x_dot = -mu (x - mean) + w, w white of intensity sigma (Ornstein-Uhlenbeck)."""
    if mu == 0.0:
        return x + sigma * math.sqrt(dt) * noise
    decay = math.exp(-mu * dt)
    return mean + (x - mean) * decay + sigma * math.sqrt((1.0 - decay * decay) / (2.0 * mu)) * noise


@njit(**JIT_INLINE)
def push_shape_k(t, start, duration, ramp_fraction):
    """Raised-cosine-edged pulse envelope in [0, 1] at time t."""
    u = (t - start) / duration
    if u <= 0.0 or u >= 1.0:
        return 0.0
    edge = min(u, 1.0 - u) / ramp_fraction
    return 1.0 if edge >= 1.0 else 0.5 * (1.0 - math.cos(math.pi * edge))


@njit(**JIT_INLINE)
def push_wrench_add(pushes, t, R, out):
    """Add the body wrench of pushes (rows [start, duration, ramp, world?, X Y Z K M N]) at t."""
    for k in range(pushes.shape[0]):
        s = push_shape_k(t, pushes[k, 0], pushes[k, 1], pushes[k, 2])
        if s == 0.0:
            continue
        w = pushes[k, 4:10]
        if pushes[k, 3] != 0.0:  # world frame: rotate by R^T
            for i in range(3):
                out[i] += s * (R[0, i] * w[0] + R[1, i] * w[1] + R[2, i] * w[2])
                out[3 + i] += s * (R[0, i] * w[3] + R[1, i] * w[4] + R[2, i] * w[5])
        else:
            for i in range(6):
                out[i] += s * w[i]


@njit(**JIT_INLINE)
def wave_wrench_add(waves, t, R, depth, out):
    """Add the first-order wave force: waves = [amplitude, surge_amplitude, direction, gravity,
    T_1, phase_1, T_2, phase_2, ...]; each component decays as exp(-k_j z)."""
    if waves.shape[0] == 0:
        return
    amp, surge, direction, grav = waves[0], waves[1], waves[2], waves[3]
    n = (waves.shape[0] - 4) // 2
    heave = 0.0
    horiz = 0.0
    z = max(depth, 0.0)
    for j in range(n):
        wj = 2.0 * math.pi / waves[4 + 2 * j]
        ph = waves[5 + 2 * j]
        atten = math.exp(-(wj * wj / grav) * z) / n
        heave += atten * math.cos(wj * t + ph)
        horiz += atten * math.sin(wj * t + ph)
    f0 = surge * horiz * math.cos(direction)
    f1 = surge * horiz * math.sin(direction)
    f2 = amp * heave
    for i in range(3):
        out[i] += R[0, i] * f0 + R[1, i] * f1 + R[2, i] * f2
