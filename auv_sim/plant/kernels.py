"""The plant's equations, written once as numba kernels on plain float64 arrays: rigid-body
state integration (RK4), thrusters, sensors and disturbances.

`auv_sim.plant.plant`, `auv_sim.plant.sensors`, `auv_sim.plant.thrusters` and `auv_sim.disturbance.schedule`
delegate here (keeping their own signatures), and the batch core (`auv_sim.batch.core`) runs the same kernels
over many vehicles at once, so the single-vehicle and the batch path share one copy of the maths. The vehicle
model they integrate is the controller's: M, C, D, g in `auv_control.model.dynamics_kernels`, kinematics in
`auv_control.model.kinematics_kernels`. Conventions (``*_into``, ``*_t``, ``*_s``, lane arrays, the vehicle
vector ``pv``) are described in the former. [P eq. N] is the paper's equation N.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from auv_control.model.dynamics_kernels import P_ATM, PV_G, lane_s, nu_dot_s
from auv_control.model.kinematics_kernels import (
    quat_from_euler_s,
    quat_multiply_s,
    quat_rate_s,
    rotation_scaled_s,
    rotation_wxyz_s,
)
from auv_control.model.vecmath import log_s
from auv_control.runtime.jit import JIT, JIT_CALLED, JIT_INLINE, node_called, node_entries  # numba set-up first
from auv_control.runtime.lanes import lane_rows

# --- rigid-body state [p, q, nu] and its integration [P eqs. 1-2] ---------------------------

@node_called
@njit(**JIT_CALLED)
def dynamics_s(pv, tau, v_c, v_c_dot, j, L, x):
    """x_dot (13-tuple) of the plant state x = [p, q, nu] (13-tuple) of vehicle j  [P eqs. 1-2];
    tau (6 L), v_c, v_c_dot (3 L) lane arrays."""
    px, py, pz, qw, qx, qy, qz, u, v, w, p, q, r = x
    R = rotation_scaled_s(qw, qx, qy, qz, 2.0 / (qw * qw + qx * qx + qy * qy + qz * qz))
    qd = quat_rate_s(qw, qx, qy, qz, p, q, r)                               # [P eq. 2], angular part
    nd = nu_dot_s(pv, tau, v_c, v_c_dot, j, L, R, u, v, w, p, q, r)         # [P eq. 1]
    return (R[0] * u + R[1] * v + R[2] * w, R[3] * u + R[4] * v + R[5] * w,  # [P eq. 2]: p_dot = R v
            R[6] * u + R[7] * v + R[8] * w, qd[0], qd[1], qd[2], qd[3], nd[0], nd[1], nd[2], nd[3], nd[4], nd[5])


# The plant's lane kernels view a lane array of plant states (13 L) as its rows, X (13, L):
# X[c, j] is component c of vehicle j (`lane_rows`); RK4's stages likewise, k1 .. k4 (13, L).

@njit(**JIT_CALLED)
def _state_s(X, j):
    """The plant state [p, q, nu] (13-tuple) of vehicle j of X (13, L)."""
    return (X[0, j], X[1, j], X[2, j], X[3, j], X[4, j], X[5, j], X[6, j],
            X[7, j], X[8, j], X[9, j], X[10, j], X[11, j], X[12, j])


@njit(**JIT_CALLED)
def _stage_state_s(X, a, Kd, j):
    """x + a k (13-tuple) of vehicle j: X its plant states, Kd an RK4 stage (13, L)."""
    return (X[0, j] + a * Kd[0, j], X[1, j] + a * Kd[1, j], X[2, j] + a * Kd[2, j], X[3, j] + a * Kd[3, j],
            X[4, j] + a * Kd[4, j], X[5, j] + a * Kd[5, j], X[6, j] + a * Kd[6, j], X[7, j] + a * Kd[7, j],
            X[8, j] + a * Kd[8, j], X[9, j] + a * Kd[9, j], X[10, j] + a * Kd[10, j],
            X[11, j] + a * Kd[11, j], X[12, j] + a * Kd[12, j])


@njit(**JIT_CALLED)
def _put13(Y, j, d):
    """Vehicle j of Y (13, L) = the 13-tuple d."""
    Y[0, j], Y[1, j], Y[2, j], Y[3, j], Y[4, j], Y[5, j], Y[6, j] = d[0], d[1], d[2], d[3], d[4], d[5], d[6]
    Y[7, j], Y[8, j], Y[9, j], Y[10, j], Y[11, j], Y[12, j] = d[7], d[8], d[9], d[10], d[11], d[12]


@njit(**JIT_INLINE)
def plant_dynamics_t(x, pv, tau, v_c, v_c_dot, out, L):
    """x_dot of the plant states [p, q, nu] of lane array x (13 L) into out (13 L)  [P eqs. 1-2];
    tau (6 L), v_c, v_c_dot (3 L)."""
    X, XD = lane_rows(x, 13, L), lane_rows(out, 13, L)
    for j in range(L):
        _put13(XD, j, dynamics_s(pv, tau, v_c, v_c_dot, j, L, _state_s(X, j)))


@njit(**JIT_INLINE)
def plant_dynamics_into(x, pv, tau, v_c, v_c_dot, out):
    """x_dot (13,) of `plant_dynamics_t` for one vehicle."""
    plant_dynamics_t(x, pv, tau, v_c, v_c_dot, out, 1)


@njit(**JIT_INLINE)
def _rk4_stage_t(X, k_prev, a, pv, tau, v_c, v_c_dot, k, L):
    """RK4 stage: k = x_dot at x + a k_prev; X, k_prev, k (13, L)."""
    for j in range(L):
        _put13(k, j, dynamics_s(pv, tau, v_c, v_c_dot, j, L, _stage_state_s(X, a, k_prev, j)))


@njit(**JIT_INLINE)
def plant_step_t(x, pv, tau, h, v_c, v_c_dot, out, K, L):
    """One classical RK4 step of the plant states of lane array x (13 L), wrench and current
    held; quaternion renormalised. K (>= 52 L) is scratch; out may not alias x."""
    X, Y = lane_rows(x, 13, L), lane_rows(out, 13, L)
    k1, k2 = lane_rows(K, 13, L), lane_rows(K[13 * L:], 13, L)
    k3, k4 = lane_rows(K[26 * L:], 13, L), lane_rows(K[39 * L:], 13, L)
    plant_dynamics_t(x, pv, tau, v_c, v_c_dot, K, L)   # k1
    _rk4_stage_t(X, k1, 0.5 * h, pv, tau, v_c, v_c_dot, k2, L)
    _rk4_stage_t(X, k2, 0.5 * h, pv, tau, v_c, v_c_dot, k3, L)
    _rk4_stage_t(X, k3, h, pv, tau, v_c, v_c_dot, k4, L)
    for c in range(13):
        for j in range(L):
            Y[c, j] = X[c, j] + (h / 6.0) * (k1[c, j] + 2.0 * k2[c, j] + 2.0 * k3[c, j] + k4[c, j])
    for j in range(L):
        q0, q1, q2, q3 = Y[3, j], Y[4, j], Y[5, j], Y[6, j]
        g = 1.0 / math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
        Y[3, j], Y[4, j], Y[5, j], Y[6, j] = q0 * g, q1 * g, q2 * g, q3 * g


@njit(**JIT)
def plant_step_into(x, pv, tau, h, v_c, v_c_dot, out, K):
    """`plant_step_t` for one vehicle; K (>= 52 floats, any shape) scratch."""
    plant_step_t(x, pv, tau, h, v_c, v_c_dot, out, K.reshape(-1), 1)


@njit(**JIT_INLINE)
def specific_force_t(pv, x, x_dot, out, L):
    """Accelerometer at the body origin: a_body - R^T g, a_body = nu_dot[:3] + omega x v (lane arrays
    x, x_dot (13 L), out (3 L))."""
    X, XD, F = lane_rows(x, 13, L), lane_rows(x_dot, 13, L), lane_rows(out, 3, L)
    for j in range(L):
        R = rotation_wxyz_s(X[3, j], X[4, j], X[5, j], X[6, j])
        u, v, w = X[7, j], X[8, j], X[9, j]
        p, q, r = X[10, j], X[11, j], X[12, j]
        g = lane_s(pv, PV_G, j, L)
        F[0, j] = XD[7, j] + (q * w - r * v) - R[6] * g
        F[1, j] = XD[8, j] + (r * u - p * w) - R[7] * g
        F[2, j] = XD[9, j] + (p * v - q * u) - R[8] * g


@njit(**JIT_INLINE)
def specific_force_into(pv, x, x_dot, out):
    """`specific_force_t` for one vehicle."""
    specific_force_t(pv, x, x_dot, out, 1)


# --- thrusters and sensors ----------------------------------------------------------------

@njit(**JIT_INLINE)
def lag_gain_k(time_constant, dt):
    """Gain 1 - exp(-dt / T) of the exact first-order lag over dt."""
    return 1.0 - math.exp(-dt / time_constant)


@njit(**JIT_INLINE)
def thruster_lag_t(thrust, command, f_min, f_max, gain, failed, out, L):
    """Exact first-order lag towards the saturated command (lane arrays n L) with the gains
    lag_gain_k(time_constant, dt) given per thruster (gain may be out when L = 1); failed give 0."""
    n = f_min.shape[0]
    F, U, Y = lane_rows(thrust, n, L), lane_rows(command, n, L), lane_rows(out, n, L)
    for i in range(n):
        for j in range(L):
            target = min(max(U[i, j], f_min[i]), f_max[i])
            Y[i, j] = 0.0 if failed[i] else F[i, j] + gain[i] * (target - F[i, j])


@njit(**JIT_INLINE)
def thruster_lag_into(thrust, command, f_min, f_max, gain, failed, out):
    """`thruster_lag_t` for one vehicle."""
    thruster_lag_t(thrust, command, f_min, f_max, gain, failed, out, 1)


@njit(**JIT_INLINE)
def thruster_step_into(thrust, command, f_min, f_max, time_constant, dt, failed, out):
    """Exact first-order lag towards the saturated command over dt; failed thrusters give 0."""
    for i in range(thrust.shape[0]):
        out[i] = lag_gain_k(time_constant[i], dt)
    thruster_lag_into(thrust, command, f_min, f_max, out, failed, out)


@njit(**JIT_INLINE)
def thrust_wrench_t(B, u, out, L):
    """Body wrenches tau = B u of thrust lane arrays u (n L) into out (6 L)."""
    n = B.shape[1]
    U, T = lane_rows(u, n, L), lane_rows(out, 6, L)
    for i in range(6):
        for j in range(L):
            T[i, j] = 0.0
        for k in range(n):
            b = B[i, k]
            for j in range(L):
                T[i, j] += b * U[k, j]


@njit(**JIT_INLINE)
def thrust_wrench_into(B, u, out):
    """Body wrench tau = B u of thrusts u."""
    thrust_wrench_t(B, u, out, 1)


@njit(**JIT_INLINE)
def imu_t(x, f_specific, sd_att, sd_head, sd_gyro, sd_accel, n, q_out, omega_out, acc_out, L):
    """IMU samples (lane arrays): attitude (x) noise quaternion (roll and pitch std sd_att, yaw
    std sd_head), rates and specific force plus white noise; n (>= 9 L) standard normals
    [attitude (3), gyro (3), accel (3)]."""
    X, N, FS = lane_rows(x, 13, L), lane_rows(n, 9, L), lane_rows(f_specific, 3, L)
    Q, W, A = lane_rows(q_out, 4, L), lane_rows(omega_out, 3, L), lane_rows(acc_out, 3, L)
    for j in range(L):
        qw, qx, qy, qz = X[3, j], X[4, j], X[5, j], X[6, j]
        if sd_att > 0 or sd_head > 0:
            dq = quat_from_euler_s(sd_att * N[0, j], sd_att * N[1, j], sd_head * N[2, j])
            qw, qx, qy, qz = quat_multiply_s(qw, qx, qy, qz, dq[0], dq[1], dq[2], dq[3])
        Q[0, j], Q[1, j], Q[2, j], Q[3, j] = qw, qx, qy, qz
    for i in range(3):
        for j in range(L):
            W[i, j] = X[10 + i, j] + sd_gyro * N[3 + i, j]
            A[i, j] = FS[i, j] + sd_accel * N[6 + i, j]


@njit(**JIT_INLINE)
def imu_into(x, f_specific, sd_att, sd_head, sd_gyro, sd_accel, n, q_out, omega_out, acc_out):
    """`imu_t` for one vehicle; n (9,) standard normals."""
    imu_t(x, f_specific, sd_att, sd_head, sd_gyro, sd_accel, n, q_out, omega_out, acc_out, 1)


# Sensor noise: counter-based standard normals. Draw i of the stream with key `key` is a pure function of (key, i):
# output i + 1 of splitmix64 from state `key` gives a uniform u in (0, 1), and Wichura's inverse normal CDF (AS241
# PPND16, Applied Statistics 37, 1988, accurate to about 1e-16) maps it to the draw. No state but a counter, so a
# vehicle of the batch core and the single-vehicle loop draw the same numbers whatever the threads and chunks
# (Steele, Lea, Flood 2014, "Fast splittable PRNGs"); and a draw is straight-line arithmetic (`vecmath.log_s` for
# the tails), which the batch core computes for 16 vehicles at once in SIMD.
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_TWO_M53 = 2.0 ** -53
# AS241 coefficients, lowest order first: central region (A/B), tails (C/D), far tails (E/F)
_AS_A = (3.3871328727963666080e0, 1.3314166789178437745e+2, 1.9715909503065514427e+3, 1.3731693765509461125e+4,
         4.5921953931549871457e+4, 6.7265770927008700853e+4, 3.3430575583588128105e+4, 2.5090809287301226727e+3)
_AS_B = (1.0, 4.2313330701600911252e+1, 6.8718700749205790830e+2, 5.3941960214247511077e+3,
         2.1213794301586595867e+4, 3.9307895800092710610e+4, 2.8729085735721942674e+4, 5.2264952788528545610e+3)
_AS_C = (1.42343711074968357734e0, 4.63033784615654529590e0, 5.76949722146069140550e0, 3.64784832476320460504e0,
         1.27045825245236838258e0, 2.41780725177450611770e-1, 2.27238449892691845833e-2, 7.74545014278341407640e-4)
_AS_D = (1.0, 2.05319162663775882187e0, 1.67638483018380384940e0, 6.89767334985100004550e-1,
         1.48103976427480074590e-1, 1.51986665636164571966e-2, 5.47593808499534494600e-4, 1.05075007164441684324e-9)
_AS_E = (6.65790464350110377720e0, 5.46378491116411436990e0, 1.78482653991729133580e0, 2.96560571828504891230e-1,
         2.65321895265761230930e-2, 1.24266094738807843860e-3, 2.71155556874348757815e-5, 2.01033439929228813265e-7)
_AS_F = (1.0, 5.99832206555887937690e-1, 1.36929880922735805310e-1, 1.48753612908506148525e-2,
         7.86869131145613259100e-4, 1.84631831751005468180e-5, 1.42151175831644588870e-7, 2.04426310338993978564e-15)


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
def uniform_k(key, i):
    """Uniform i of stream `key`, in (0, 1) (53 bits)."""
    h = mix64_k(key + (np.uint64(i) + np.uint64(1)) * _GOLDEN)
    return (np.float64(h >> np.uint64(11)) + 0.5) * _TWO_M53


@njit(**JIT_CALLED)
def _horner8(c, r):
    """c[0] + c[1] r + ... + c[7] r^7."""
    return ((((((c[7] * r + c[6]) * r + c[5]) * r + c[4]) * r + c[3]) * r + c[2]) * r + c[1]) * r + c[0]


@njit(**JIT_INLINE)
def ndtri_s(u):
    """Inverse normal CDF at u in (0, 1) (AS241), branch-free: both the central and the tail
    formulas are computed and one is selected, so a loop over lanes runs in SIMD."""
    q = u - 0.5
    rc = 0.180625 - q * q                                    # central region, |q| <= 0.425
    r = math.sqrt(-log_s(u if q < 0.0 else 1.0 - u))         # tails
    near = r <= 5.0
    rt = r - 1.6 if near else r - 5.0
    num_c, den_c = q * _horner8(_AS_A, rc), _horner8(_AS_B, rc)
    num_t = _horner8(_AS_C, rt) if near else _horner8(_AS_E, rt)
    den_t = _horner8(_AS_D, rt) if near else _horner8(_AS_F, rt)
    if q < 0.0:
        num_t = -num_t
    central = abs(q) <= 0.425
    return (num_c if central else num_t) / (den_c if central else den_t)


@njit(**JIT_INLINE)
def normal_k(key, i):
    """Draw i of stream `key` (a standard normal)."""
    return ndtri_s(uniform_k(key, i))


@njit(**JIT_INLINE)
def normals_into(key, start, out):
    """out[j] = draw start + j of stream `key` (start >= 0)."""
    for j in range(out.shape[0]):
        out[j] = normal_k(key, start + j)


@njit(**JIT_INLINE)
def normals_t(keys, start, rows, out, L):
    """Lane array out: row rows[i] of vehicle j = draw start + i of stream keys[j] (`normal_k`)."""
    Y = lane_rows(out, out.shape[0] // L, L)
    for i in range(rows.shape[0]):
        row = rows[i]
        for j in range(L):
            Y[row, j] = normal_k(keys[j], start + i)


@njit(**JIT_INLINE)
def pressure_k(z, rho, gravity, sd, n):
    """Absolute pressure p_atm + rho g z + sd n (Pa)."""
    return P_ATM + rho * gravity * z + (sd * n if sd > 0 else 0.0)


# --- disturbances -------------------------------------------------------------------------

@njit(**JIT_INLINE)
def ou_step_k(x, mean, mu, sigma, dt, noise):
    """Exact step of x_dot = -mu (x - mean) + w, w white of intensity sigma (Ornstein-Uhlenbeck)."""
    if mu == 0.0:
        return x + sigma * math.sqrt(dt) * noise
    decay = math.exp(-mu * dt)
    return mean + (x - mean) * decay + sigma * math.sqrt((1.0 - decay * decay) / (2.0 * mu)) * noise


@njit(**JIT_INLINE)
def gauss_markov_current_s(V, beta, mean_speed, mean_direction, mu, sigma, v_min, v_max, direction_mu,
                           direction_sigma, h, n_v, n_b):
    """Current speed V and direction beta after h: first-order Gauss-Markov processes about
    their means (exact `ou_step_k`), V clamped to [v_min, v_max]  [Fossen 2011 section 8.3];
    n_v, n_b standard normals."""
    V = min(max(ou_step_k(V, mean_speed, mu, sigma, h, n_v), v_min), v_max)
    return V, ou_step_k(beta, mean_direction, direction_mu, direction_sigma, h, n_b)


@njit(**JIT_INLINE)
def current_velocity_s(V, beta, vertical):
    """NED current velocity (m/s) of horizontal speed V towards direction beta (from north to
    east) and the vertical component."""
    return V * math.cos(beta), V * math.sin(beta), vertical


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


# --- node entry points (`auv_control.runtime.jit.node_entries`); the batch core inlines the lane kernels above
node_entries(globals(), (
    'plant_dynamics_into', 'plant_step_into', 'specific_force_into', 'normals_into', 'imu_into',
    'thruster_step_into', 'thrust_wrench_into'))
