"""Estimation from pressure and IMU as numba kernels: the depth observer, Levant's
differentiator, eta and eta_dot from the sensors (`estimate_t`, which the controller step of
`auv_control.control.step_kernels` runs first). `auv_control.estimation.estimator` delegates here.
"""
from __future__ import annotations

from collections import namedtuple

from numba import njit

from auv_control.model.dynamics_kernels import PV_G, lane3_s, lane_s
from auv_control.model.kinematics_kernels import euler_s, euler_trig_s, rotation_wxyz_s, tzyx_s
from auv_control.model.vecmath import sgn
from auv_control.runtime.jit import JIT_INLINE, node_entries
from auv_control.runtime.lanes import lane_rows

# Levant (2003) second-order differentiator constants (non-recursive form): lambda_2, lambda_1, lambda_0
LEVANT_LAMBDA = (2.0, 2.12, 1.1)


# --- estimation ---------------------------------------------------------------------------

@njit(**JIT_INLINE)
def eta_from_sensors_l(depth, depth_rate, q, omega, E, ED, TR, j, L):
    """Vehicle j: eta = [0, 0, z, phi, theta, psi] into E and eta_dot = [0, 0, z_dot,
    T(Theta) omega] into ED (rows (6, L) of lane arrays)  [P eq. 2] from depth, depth rate,
    orientation q (4 L) and rates omega (3 L); TR (7, L) gets `euler_trig_s` of the angles (for
    `control_step_t`)."""
    phi, theta, psi = euler_s(lane_s(q, 0, j, L), lane_s(q, 1, j, L), lane_s(q, 2, j, L), lane_s(q, 3, j, L))
    E[0, j], E[1, j], E[2, j], E[3, j], E[4, j], E[5, j] = 0.0, 0.0, depth, phi, theta, psi
    cf, sf, ct, st, cp, sp, ict = euler_trig_s(phi, theta, psi)
    TR[0, j], TR[1, j], TR[2, j], TR[3, j], TR[4, j], TR[5, j], TR[6, j] = cf, sf, ct, st, cp, sp, ict
    T = tzyx_s(cf, sf, st, ict)
    p, qq, r = lane3_s(omega, 0, j, L)
    ED[0, j], ED[1, j], ED[2, j] = 0.0, 0.0, depth_rate
    ED[3, j] = T[0] * p + T[1] * qq + T[2] * r
    ED[4, j] = T[3] * p + T[4] * qq + T[5] * r
    ED[5, j] = T[6] * p + T[7] * qq + T[8] * r


@njit(**JIT_INLINE)
def eta_from_sensors_into(depth, depth_rate, orientation, angular_velocity, eta, eta_dot, T):
    """`eta_from_sensors_l` of one vehicle; T (3, 3) scratch."""
    eta_from_sensors_l(depth, depth_rate, orientation, angular_velocity, lane_rows(eta, 6, 1), lane_rows(eta_dot, 6, 1),
                       lane_rows(T.reshape(-1), 7, 1), 0, 1)


@njit(**JIT_INLINE)
def vertical_acceleration_s(w, x, y, z, f0, f1, f2, gravity):
    """NED vertical acceleration z_ddot = (R f)_z + g from the IMU's orientation and specific force."""
    R = rotation_wxyz_s(w, x, y, z)
    return R[6] * f0 + R[7] * f1 + R[8] * f2 + gravity


@njit(**JIT_INLINE)
def vertical_acceleration_k(orientation, f, gravity, R):
    """`vertical_acceleration_s` of arrays; R unused."""
    return vertical_acceleration_s(orientation[0], orientation[1], orientation[2], orientation[3],
                                   f[0], f[1], f[2], gravity)


@njit(**JIT_INLINE)
def depth_observer_k(z, w, depth, accel_z, dt, bandwidth):
    """Complementary observer step (l1 = 2 w0, l2 = w0^2); returns (z_hat, w_hat)."""
    zp = z + dt * w + 0.5 * dt * dt * accel_z
    wp = w + dt * accel_z
    r = depth - zp
    return zp + dt * 2.0 * bandwidth * r, wp + dt * bandwidth ** 2 * r


@njit(**JIT_INLINE)
def levant_k(z0, z1, z2, f, dt, L):
    """Explicit-Euler step of Levant's 2nd-order robust exact differentiator."""
    l2, l1, l0 = LEVANT_LAMBDA
    e = z0 - f
    s = sgn(e)
    a = abs(e)
    d0 = -l2 * L ** (1 / 3) * a ** (2 / 3) * s + z1
    d1 = -l1 * L ** (2 / 3) * a ** (1 / 3) * s + z2
    d2 = -l0 * L * s
    return z0 + dt * d0, z1 + dt * d1, z2 + dt * d2


# --- one controller step: estimation, then the law --------------------------------------
Estimator = namedtuple('Estimator', ('mode', 'levant_L', 'bandwidth'))
"""Depth-rate estimator: mode `DEPTH_OBSERVER` or `DEPTH_LEVANT`, Levant's bound on the third
derivative of depth (m/s^3), the observer's bandwidth (rad/s)."""
Sensors = namedtuple('Sensors', ('depth', 'q', 'omega', 'f'))
"""One sample per lane: depth (L), IMU orientation [w x y z] (4 L), rates (3 L), specific force (3 L)."""

DEPTH_OBSERVER, DEPTH_LEVANT = 0, 1
# estimator state (EST_LEN L): observer z_hat, w_hat; Levant z0, z1, z2; initialised flag
E_Z, E_W, E_L0, E_L1, E_L2, E_INIT = range(6)
EST_LEN = 6


@njit(**JIT_INLINE)
def estimate_t(est, x, sensors, pv, dt, eta, eta_dot, trig, L):
    """Depth and depth rate from pressure depth and accelerometer (complementary observer) or
    from pressure depth alone (Levant's differentiator), then eta, eta_dot  [P eq. 2] of L
    vehicles. x (EST_LEN L) is the estimator state, advanced in place; the first sample
    initialises it (rate 0). sensors.depth is the held reading of a pressure sensor slower than
    the loop: every step corrects with it, no prediction between readings
    (`auv_control.estimation.estimator`, docs/realism.md S7)."""
    q, f = sensors.q, sensors.f
    X, E, ED = lane_rows(x, EST_LEN, L), lane_rows(eta, 6, L), lane_rows(eta_dot, 6, L)
    for j in range(L):
        depth = sensors.depth[j]
        first = X[E_INIT, j] == 0.0
        if est.mode == DEPTH_LEVANT:
            if first:
                z0, z1, z2 = depth, 0.0, 0.0
            else:
                z0, z1, z2 = levant_k(X[E_L0, j], X[E_L1, j], X[E_L2, j], depth, dt, est.levant_L)
            X[E_L0, j], X[E_L1, j], X[E_L2, j] = z0, z1, z2
            z_hat, w_hat = z0, z1
        else:
            qw, qx, qy, qz = lane_s(q, 0, j, L), lane_s(q, 1, j, L), lane_s(q, 2, j, L), lane_s(q, 3, j, L)
            f0, f1, f2 = lane3_s(f, 0, j, L)
            a_z = vertical_acceleration_s(qw, qx, qy, qz, f0, f1, f2, lane_s(pv, PV_G, j, L))
            if first:
                z_hat, w_hat = depth, 0.0
            else:
                z_hat, w_hat = depth_observer_k(X[E_Z, j], X[E_W, j], depth, a_z, dt, est.bandwidth)
            X[E_Z, j], X[E_W, j] = z_hat, w_hat
        X[E_INIT, j] = 1.0
        E[2, j], ED[2, j] = z_hat, w_hat
    TR = lane_rows(trig, 7, L)
    for j in range(L):  # a loop of its own, straight-line code: SIMD
        eta_from_sensors_l(E[2, j], ED[2, j], q, sensors.omega, E, ED, TR, j, L)


# --- node entry points (`auv_control.runtime.jit.node_entries`) ------------------------------------------
node_entries(globals(), ('eta_from_sensors_into', 'vertical_acceleration_k'))
