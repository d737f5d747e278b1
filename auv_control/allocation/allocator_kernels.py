"""Constrained thrust allocation as numba kernels (DESIGN section 6; `auv_control.allocation.allocator`
holds the plan and the public API): the fast path u = pinv(W B_a) W tau, bounded-variable
least squares (Stark & Parker 1995) and the least-norm thrust along the null space by NNLS
(Lawson & Hanson ch. 23). The one implementation of the allocator node, the batch core and
the headless loop; scipy's solvers are the tests' oracle (test/oracles/alloc_oracle.py).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from auv_control.runtime.jit import JIT, JIT_INLINE
from auv_control.runtime.lanes import lane_rows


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


@njit(**JIT_INLINE)
def allocate_fast_t(P, tau, u, lo, hi, sat_tol, need, L):
    """Fast path of `allocate_into` for lane arrays tau (6 L), u (n L): u = pinv(W B_a) W tau;
    need[j] is set where a thrust of vehicle j leaves its limits (the bounded path must run there)."""
    T, U = lane_rows(tau, 6, L), lane_rows(u, P.shape[0], L)  # rows: wrench components, thrusters
    for j in range(L):
        need[j] = False
    for i in range(P.shape[0]):
        p0, p1, p2, p3, p4, p5 = P[i, 0], P[i, 1], P[i, 2], P[i, 3], P[i, 4], P[i, 5]
        lo_i, hi_i = lo[i], hi[i]
        for j in range(L):
            s = 0.0 + p0 * T[0, j] + p1 * T[1, j] + p2 * T[2, j] + p3 * T[3, j] + p4 * T[4, j] + p5 * T[5, j]
            U[i, j] = s
            if ((s <= lo_i + sat_tol) or (s >= hi_i - sat_tol)) and (s < lo_i or s > hi_i):
                need[j] = True


@njit(**JIT)
def allocate_bounded_into(WB, w, lo, hi, active, N, tau, u):
    """Bounded path of `allocate_into`: bounded least squares over the active thrusters, then
    the least-norm thrust along the null space N (m, k; k = 0: none)."""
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


@njit(**JIT)
def allocate_into(P, WB, w, lo, hi, active, N, tau, u, sat_tol):
    """Thrusts u (n,) for wrench tau: least-norm minimiser of ||W (B u - tau)|| within limits.

    Fast path u = pinv(W B_a) W tau when within limits; otherwise bounded least squares over
    the active thrusters, then the least-norm thrust along the null space N (m, k; k = 0: none).
    """
    need = np.empty(1, np.bool_)
    allocate_fast_t(P, tau, u, lo, hi, sat_tol, need, 1)
    if need[0]:
        allocate_bounded_into(WB, w, lo, hi, active, N, tau, u)
