"""The controller's equations, written once as numba kernels on plain float64 arrays.

`auv_control.gsta`, `auv_control.law`, `auv_control.estimation` delegate here (keeping their
signatures); the batch core (`auv_control.batch`) runs the same kernels per vehicle.
Conventions as in `auv_sim.kernels`: ``*_into`` kernels write into their output arguments.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, vectorize

from auv_sim.kernels import (JIT, JIT_INLINE, PV_M, coriolis_force_o, damping_k, euler_from_quat_into, j_dot_into,
                             j_inv_into, j_into, restoring_o, rotation_from_quat_into, rzyx_into, sgn,
                             tzyx_into, wrap_s)

# controller_type codes and the row of each gain in the (16, 6) gain array G
CONTROLLER_CODES = {'iagsta': 0, 'agsta': 1, 'gsta': 2, 'pid': 3}
GAIN_ROWS = ('Lambda', 'mu1', 'mu2', 'k1_init', 'k_min', 'k_max', 'omega', 'varsigma', 'mu',
             'eta_bar', 'eps', 'beta', 'kp', 'ki', 'kd', 'i_max')
(G_LAMBDA, G_MU1, G_MU2, G_K1_INIT, G_K_MIN, G_K_MAX, G_OMEGA, G_VARSIGMA, G_MU, G_ETA_BAR,
 G_EPS, G_BETA, G_KP, G_KI, G_KD, G_I_MAX) = range(16)


# --- GSTA and its gain laws [P eqs. 12-14, 43] (scalar ufuncs: work on arrays and in kernels)

@njit(**JIT_INLINE)
def phi1_s(s, mu1, mu2):
    """phi1 = mu1 |s|^(1/2) sgn(s) + mu2 s  [P eq. 12]."""
    return mu1 * math.sqrt(abs(s)) * sgn(s) + mu2 * s


@vectorize(['float64(float64, float64, float64)'], cache=True)
def phi1_k(s, mu1, mu2):
    """`phi1_s` as a numpy ufunc."""
    return phi1_s(s, mu1, mu2)


@njit(**JIT_INLINE)
def phi2_s(s, mu1, mu2):
    """phi2 = 1/2 mu1^2 sgn(s) + 3/2 mu1 mu2 |s|^(1/2) sgn(s) + mu2^2 s  [P eq. 12]."""
    return 0.5 * mu1 ** 2 * sgn(s) + 1.5 * mu1 * mu2 * math.sqrt(abs(s)) * sgn(s) + mu2 ** 2 * s


@vectorize(['float64(float64, float64, float64)'], cache=True)
def phi2_k(s, mu1, mu2):
    """`phi2_s` as a numpy ufunc."""
    return phi2_s(s, mu1, mu2)


@njit(**JIT_INLINE)
def k1_rate_iagsta_s(s, k1, omega, varsigma, mu, k_min, eta_bar):
    """IAGSTA k1_dot: omega sqrt(varsigma/2) sgn(|s| - mu) if k1 > k_min else eta_bar  [P eq. 13]."""
    return omega * math.sqrt(varsigma / 2.0) * sgn(abs(s) - mu) if k1 > k_min else eta_bar


@vectorize(['float64(float64, float64, float64, float64, float64, float64, float64)'], cache=True)
def k1_rate_iagsta_k(s, k1, omega, varsigma, mu, k_min, eta_bar):
    """`k1_rate_iagsta_s` as a numpy ufunc."""
    return k1_rate_iagsta_s(s, k1, omega, varsigma, mu, k_min, eta_bar)


@njit(**JIT_INLINE)
def k1_rate_agsta_s(s, omega, varsigma, mu):
    """AGSTA k1_dot: omega sqrt(varsigma/2) while |s| > mu, else 0  [P eq. 43]."""
    return omega * math.sqrt(varsigma / 2.0) if abs(s) > mu else 0.0


@vectorize(['float64(float64, float64, float64, float64)'], cache=True)
def k1_rate_agsta_k(s, omega, varsigma, mu):
    """`k1_rate_agsta_s` as a numpy ufunc."""
    return k1_rate_agsta_s(s, omega, varsigma, mu)


@njit(**JIT_INLINE)
def k2_of_k1_s(k1, eps, beta):
    """k2 = 2 eps k1 + beta + 4 eps^2  [P eq. 14]."""
    return 2.0 * eps * k1 + beta + 4.0 * eps ** 2


@vectorize(['float64(float64, float64, float64)'], cache=True)
def k2_of_k1_k(k1, eps, beta):
    """`k2_of_k1_s` as a numpy ufunc."""
    return k2_of_k1_s(k1, eps, beta)


@njit(**JIT_INLINE)
def gsta_output_s(s, k1, lam, mu1, mu2):
    """v = -k1 phi1(s) + lambda  [P eq. 12]."""
    return -k1 * phi1_s(s, mu1, mu2) + lam


@vectorize(['float64(float64, float64, float64, float64, float64)'], cache=True)
def gsta_output_k(s, k1, lam, mu1, mu2):
    """`gsta_output_s` as a numpy ufunc."""
    return gsta_output_s(s, k1, lam, mu1, mu2)


@njit(**JIT_INLINE)
def lambda_rate_s(s, k2, mu1, mu2):
    """lambda_dot = -k2 phi2(s)  [P eq. 12]."""
    return -k2 * phi2_s(s, mu1, mu2)


@vectorize(['float64(float64, float64, float64, float64)'], cache=True)
def lambda_rate_k(s, k2, mu1, mu2):
    """`lambda_rate_s` as a numpy ufunc."""
    return lambda_rate_s(s, k2, mu1, mu2)


# --- model-based wrench [P eq. 11] and one control step -------------------------------------

@njit(**JIT_INLINE)
def model_wrench_into(pv, eta, eta_dot, a, out, S, w):
    """tau = M J^-1 (a - J_dot nu) + C(nu) nu + D(nu) nu + g(eta), nu = J^-1 eta_dot  [P eq. 11].

    S (3, 6, 6) and w (>= 48) are scratch.
    """
    Ji, Jd, R = S[0], S[1], S[2, :3, :3]
    j_inv_into(eta, Ji)
    for i in range(6):          # nu = J^-1 eta_dot  at w[0:6]
        s = 0.0
        for j in range(6):
            s += Ji[i, j] * eta_dot[j]
        w[i] = s
    j_dot_into(eta, w[0:6], Jd)
    for i in range(6):          # y = a - J_dot nu  at w[6:12]
        s = 0.0
        for j in range(6):
            s += Jd[i, j] * w[j]
        w[6 + i] = a[i] - s
    for i in range(6):          # z = J^-1 y  at w[12:18]
        s = 0.0
        for j in range(6):
            s += Ji[i, j] * w[6 + j]
        w[12 + i] = s
    coriolis_force_o(pv, w, 0, w, 18)
    rzyx_into(eta[3], eta[4], eta[5], R)
    restoring_o(pv, R, w, 30)
    for i in range(6):
        s = 0.0
        for j in range(6):
            s += pv[PV_M + 6 * i + j] * w[12 + j]
        out[i] = s + w[18 + i] + damping_k(pv, i, w[i]) * w[i] + w[30 + i]


@njit(**JIT)
def control_step_into(G, mask, limit, ctype, pv, eta_d, eta_d_dot, eta_d_ddot, eta, eta_dot,
                      k1, lam, integral, dt, adapt, tau, k1_next, lam_next, integral_next, inner, S, w):
    """One control step (sliding surface [P eq. 15], GSTA [P eqs. 12-14], IAGSTA [P eq. 13],
    AGSTA [P eq. 43], fixed-gain GSTA or PID; wrench [P eq. 11]), per axis masked.

    Writes tau (6,), the next k1, lambda, PID integral, and inner (6, 6) rows
    [e, sigma, k1, k2, lambda, v]. S (3, 6, 6), w (>= 64) scratch; a = w[54:60].
    """
    E_DOT, A = 48, 54
    for i in range(6):
        if mask[i]:
            ei = eta_d[i] - eta[i]
            inner[0, i] = wrap_s(ei) if i >= 3 else ei
            w[E_DOT + i] = eta_d_dot[i] - eta_dot[i]
        else:
            inner[0, i] = 0.0
            w[E_DOT + i] = 0.0
        inner[1, i] = w[E_DOT + i] + G[G_LAMBDA, i] * inner[0, i]                  # [P eq. 15]
        k1_next[i] = k1[i]
        lam_next[i] = lam[i]
        integral_next[i] = integral[i]
    if ctype == 3:  # PID on eta, mapped by J^T  [P eq. 3]
        Jm = S[0]
        for i in range(6):
            e = inner[0, i]
            if adapt:
                integral_next[i] = min(max(integral[i] + dt * e, -G[G_I_MAX, i]), G[G_I_MAX, i])
            te = G[G_KP, i] * e + G[G_KI, i] * integral_next[i] + G[G_KD, i] * w[E_DOT + i]
            w[A + i] = te if mask[i] else 0.0
            for r in range(2, 6):
                inner[r, i] = 0.0
        j_into(eta, Jm)
        for i in range(6):
            s = 0.0
            for j in range(6):
                s += Jm[j, i] * w[A + j]
            tau[i] = s
    else:
        for i in range(6):
            sig = inner[1, i]
            k2 = k2_of_k1_s(k1[i], G[G_EPS, i], G[G_BETA, i])                        # [P eq. 14]
            v = gsta_output_s(sig, k1[i], lam[i], G[G_MU1, i], G[G_MU2, i])          # [P eq. 12]
            w[A + i] = eta_d_ddot[i] + G[G_LAMBDA, i] * w[E_DOT + i] - v if mask[i] else 0.0
            inner[2, i] = k1[i]
            inner[3, i] = k2
            inner[4, i] = lam[i]
            inner[5, i] = v
            if adapt:
                ln = lam[i] + dt * lambda_rate_s(sig, k2, G[G_MU1, i], G[G_MU2, i])
                if ctype == 0:
                    rate = k1_rate_iagsta_s(sig, k1[i], G[G_OMEGA, i], G[G_VARSIGMA, i],
                                            G[G_MU, i], G[G_K_MIN, i], G[G_ETA_BAR, i])  # [P eq. 13]
                elif ctype == 1:
                    rate = k1_rate_agsta_s(sig, G[G_OMEGA, i], G[G_VARSIGMA, i], G[G_MU, i])  # [P eq. 43]
                else:
                    rate = 0.0
                if mask[i]:
                    k1_next[i] = min(max(k1[i] + dt * rate, 0.0), G[G_K_MAX, i])
                    lam_next[i] = ln
                else:
                    lam_next[i] = 0.0
        model_wrench_into(pv, eta, eta_dot, w[A:A + 6], tau, S, w)                  # [P eq. 11]
    for i in range(6):
        t = tau[i] if mask[i] else 0.0
        tau[i] = min(max(t, -limit[i]), limit[i])


# --- estimation ---------------------------------------------------------------------------

@njit(**JIT_INLINE)
def eta_from_sensors_into(depth, depth_rate, orientation, angular_velocity, eta, eta_dot, T):
    """eta = [0, 0, z, phi, theta, psi] and eta_dot = [0, 0, z_dot, T(Theta) omega]  [P eq. 2]."""
    eta[0] = 0.0
    eta[1] = 0.0
    eta[2] = depth
    euler_from_quat_into(orientation, eta[3:6])
    tzyx_into(eta[3], eta[4], T)
    eta_dot[0] = 0.0
    eta_dot[1] = 0.0
    eta_dot[2] = depth_rate
    for i in range(3):
        eta_dot[3 + i] = (T[i, 0] * angular_velocity[0] + T[i, 1] * angular_velocity[1]
                          + T[i, 2] * angular_velocity[2])


@njit(**JIT_INLINE)
def vertical_acceleration_k(orientation, f, gravity, R):
    """NED vertical acceleration z_ddot = (R f)_z + g from the IMU."""
    rotation_from_quat_into(orientation, R)
    return R[2, 0] * f[0] + R[2, 1] * f[1] + R[2, 2] * f[2] + gravity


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
    l2, l1, l0 = 2.0, 2.12, 1.1
    e = z0 - f
    s = sgn(e)
    a = abs(e)
    d0 = -l2 * L ** (1 / 3) * a ** (2 / 3) * s + z1
    d1 = -l1 * L ** (2 / 3) * a ** (1 / 3) * s + z2
    d2 = -l0 * L * s
    return z0 + dt * d0, z1 + dt * d1, z2 + dt * d2


# --- constrained allocation (DESIGN section 6; see auv_control.allocation) -----------------

@njit(**JIT)
def _lstsq_cols(A, cols, ncols, b):
    """Least-norm least-squares solution over the columns cols[:ncols] of A."""
    Af = np.empty((A.shape[0], ncols))
    for k in range(ncols):
        Af[:, k] = A[:, cols[k]]
    return np.linalg.lstsq(Af, b, 1e-12)[0]


@njit(**JIT)
def bvls_k(A, b, lo, hi, max_iter):
    """min ||A x - b|| s.t. lo <= x <= hi (lo <= 0 <= hi): primal active-set method started
    at x = 0 (the bounded-variable least squares of Stark & Parker, 1995).

    Each inner pass solves the free variables by least-norm least squares with the others
    held at their bounds and steps back to the first bound crossed; a held variable whose
    gradient points inside is freed (largest first) until the KKT conditions hold.
    """
    n = A.shape[1]
    x = np.zeros(n)
    state = np.zeros(n, np.int64)  # 0 free, -1 at lo, +1 at hi
    cols = np.empty(n, np.int64)
    scale = 1.0 + np.max(np.abs(A.T @ b))
    tol = 1e-12 * scale
    for _ in range(max_iter):
        for _inner in range(n + 1):
            nf = 0
            r = b.copy()
            for i in range(n):
                if state[i] == 0:
                    cols[nf] = i
                    nf += 1
                else:
                    r -= A[:, i] * x[i]
            if nf == 0:
                break
            z = _lstsq_cols(A, cols, nf, r)
            alpha = 1.0
            for k in range(nf):
                i = cols[k]
                if z[k] > hi[i]:
                    alpha = min(alpha, (hi[i] - x[i]) / (z[k] - x[i]))
                elif z[k] < lo[i]:
                    alpha = min(alpha, (lo[i] - x[i]) / (z[k] - x[i]))
            alpha = max(alpha, 0.0)
            for k in range(nf):
                i = cols[k]
                x[i] += alpha * (z[k] - x[i])
                if alpha < 1.0 and x[i] >= hi[i] - 1e-14 * (1.0 + abs(hi[i])) and z[k] > hi[i]:
                    x[i] = hi[i]
                    state[i] = 1
                elif alpha < 1.0 and x[i] <= lo[i] + 1e-14 * (1.0 + abs(lo[i])) and z[k] < lo[i]:
                    x[i] = lo[i]
                    state[i] = -1
            if alpha >= 1.0:
                break
        g = A.T @ (b - A @ x)  # -gradient of ||A x - b||^2 / 2
        best, j = tol, -1
        for i in range(n):
            if state[i] == -1 and g[i] > best:
                best, j = g[i], i
            elif state[i] == 1 and -g[i] > best:
                best, j = -g[i], i
        if j < 0:
            break
        state[j] = 0
    return x


@njit(**JIT)
def nnls_k(E, f, max_iter):
    """min ||E x - f|| s.t. x >= 0 (Lawson & Hanson, Solving Least Squares Problems, ch. 23)."""
    n = E.shape[1]
    x = np.zeros(n)
    passive = np.zeros(n, np.bool_)
    cols = np.empty(n, np.int64)
    tol = 1e-12 * (1.0 + np.max(np.abs(E)))
    for _ in range(max_iter):
        w = E.T @ (f - E @ x)
        best, j = tol, -1
        for i in range(n):
            if not passive[i] and w[i] > best:
                best, j = w[i], i
        if j < 0:
            break
        passive[j] = True
        for _inner in range(n + 1):
            nf = 0
            for i in range(n):
                if passive[i]:
                    cols[nf] = i
                    nf += 1
            z = _lstsq_cols(E, cols, nf, f)
            if np.all(z > 0.0):
                x[:] = 0.0
                for k in range(nf):
                    x[cols[k]] = z[k]
                break
            alpha = 1.0
            for k in range(nf):
                i = cols[k]
                if z[k] <= 0.0:
                    alpha = min(alpha, x[i] / (x[i] - z[k]))
            for k in range(nf):
                i = cols[k]
                x[i] += alpha * (z[k] - x[i])
                if x[i] <= tol * 1e-3 or (z[k] <= 0.0 and x[i] <= 1e-15):
                    x[i] = 0.0
                    passive[i] = False
    return x


@njit(**JIT)
def least_norm_k(u0, N, lo, hi):
    """Least-norm u in u0 + range(N) with lo <= u <= hi (so B u = B u0); else u0.

    The least-distance program min ||z|| s.t. G z >= h, G = [N; -N], h = [lo - u_p; u_p - hi],
    u = u_p + N z, solved by NNLS on E = [G^T; h^T], f = e_last (Lawson & Hanson ch. 23).
    """
    m, k = N.shape
    u_p = u0 - N @ (N.T @ u0)
    h0 = np.concatenate((lo - u_p, u_p - hi))
    scale = 1.0 + np.max(np.abs(h0))
    f = np.zeros(k + 1)
    f[k] = 1.0
    E = np.empty((k + 1, 2 * m))
    E[:k, :m] = N.T
    E[:k, m:] = -N.T
    for margin in (0.0, 1e-13):
        E[k, :] = h0 / scale - margin
        w = nnls_k(E, f, 3 * (2 * m + k + 1))
        r = E @ w - f
        if r[k] < -1e-12:
            u = u_p + N @ (-scale * r[:k] / r[k])
            tol = (1e-13 + margin) * scale
            if u @ u <= (u0 @ u0) * (1.0 + 1e-12) and np.all(u >= lo - tol) and np.all(u <= hi + tol):
                return np.minimum(np.maximum(u, lo), hi)
    return u0


@njit(**JIT)
def allocate_into(P, WB, w, lo, hi, active, N, tau, u, sat_tol):
    """Thrusts u (n,) for wrench tau: least-norm minimiser of ||W (B u - tau)|| within limits.

    Fast path u = pinv(W B_a) W tau when within limits; otherwise bounded least squares over
    the active thrusters, then the least-norm thrust along the null space N (m, k; k = 0: none).
    """
    n = P.shape[0]
    need = False
    for i in range(n):
        s = 0.0
        for j in range(6):
            s += P[i, j] * tau[j]
        u[i] = s
    for i in range(n):
        if (u[i] <= lo[i] + sat_tol) or (u[i] >= hi[i] - sat_tol):
            if u[i] < lo[i] or u[i] > hi[i]:
                need = True
    if not need:
        return
    m = active.shape[0]
    u[:] = 0.0
    if m == 0:
        return
    lo_a = np.empty(m)
    hi_a = np.empty(m)
    for k in range(m):
        lo_a[k] = lo[active[k]]
        hi_a[k] = hi[active[k]]
    ua = bvls_k(WB, w * tau, lo_a, hi_a, 10 * m)
    ua = np.minimum(np.maximum(ua, lo_a), hi_a)
    if N.shape[1] > 0:
        ua = least_norm_k(ua, N, lo_a, hi_a)
    for k in range(m):
        u[active[k]] = ua[k]
