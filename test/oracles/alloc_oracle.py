"""Test oracle of the allocation: the bounded problem solved by scipy (``lsq_linear`` BVLS,
then the least-norm thrust by ``nnls``), written apart from `auv_control.control.law_kernels`' own
BVLS / NNLS, which production runs."""
from __future__ import annotations

import numpy as np
from scipy.optimize import lsq_linear, nnls

from auv_control.allocation.allocator import AllocationPlan


def thrust(plan: AllocationPlan, tau: np.ndarray) -> np.ndarray:
    """min ||W (B u - tau)|| s.t. f_min <= u <= f_max, least ||u|| among the minimisers."""
    u = plan.P @ tau  # least-norm unconstrained minimiser
    lo, hi = plan.lo, plan.hi
    if np.all(u >= lo) and np.all(u <= hi):
        return u
    u = np.zeros(plan.P.shape[0])
    a = plan.active
    if a.size == 0:
        return u
    lo_a, hi_a = lo[a], hi[a]
    res = lsq_linear(plan.WB, plan.w * tau, bounds=(lo_a, hi_a), method='bvls', tol=1e-12, max_iter=10 * a.size)
    ua = np.clip(res.x, lo_a, hi_a)
    if plan.N.shape[1]:
        ua = least_norm(ua, plan.N, lo_a, hi_a)
    u[a] = ua
    return u


def least_norm(u0: np.ndarray, N: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Least-norm u in u0 + range(N) within [lo, hi]: the least-distance program
    min ||z|| s.t. G z >= h, G = [N; -N], h = [lo - u_p; u_p - hi], u = u_p + N z, by NNLS on
    E = [G^T; h^T], f = e_last (Lawson & Hanson, Solving Least Squares Problems, ch. 23)."""
    k = N.shape[1]
    u_p = u0 - N @ (N.T @ u0)
    h0 = np.concatenate((lo - u_p, u_p - hi))
    scale = 1.0 + float(np.max(np.abs(h0)))
    f = np.zeros(k + 1)
    f[k] = 1.0
    for margin in (0.0, 1e-13):
        E = np.vstack((np.hstack((N.T, -N.T)), h0 / scale - margin))
        w, _ = nnls(E, f)
        r = E @ w - f
        if r[k] < -1e-12:
            u = u_p + N @ (-scale * r[:k] / r[k])
            tol = (1e-13 + margin) * scale
            if u @ u <= u0 @ u0 * (1.0 + 1e-12) and np.all(u >= lo - tol) and np.all(u <= hi + tol):
                return np.clip(u, lo, hi)
    return u0
