"""Thrust allocation: wrench tau (6,) to thruster forces u (n,) with limits (DESIGN section 6).

Thruster i sits at r_i with unit direction d_i in ``base_link_fsd``; its column of the
allocation matrix is [d_i; r_i x d_i], so the wrench is ``tau = B @ u``.

`Allocator.allocate` never clips a pseudo-inverse solution (the uuv_simulator recipe,
which distorts the wrench direction). It solves, over the working thrusters,

    min ||W (B u - tau)||  s.t.  f_min <= u <= f_max,

and among the minimisers picks the one of least ||u||:

1. Fast path: u = pinv(W B) W tau, cached per failed set. It is the least-norm
   unconstrained minimiser (exactly B u = tau when tau is in the range of B), so when it
   is within the limits it is also the answer of the bounded problem.
2. Otherwise bounded-variable least squares (BVLS, Stark & Parker 1995).
   The achieved wrench of the bounded problem is unique (a projection onto a convex
   set); the thrust is not when B has more columns than rank. A second small problem
   then moves u along the null space of B, keeping B u fixed, to the least-norm thrust
   within limits: a least-distance program solved by NNLS (Lawson & Hanson, Solving
   Least Squares Problems, ch. 23). This keeps the map tau -> u continuous across the
   two paths, so the thrusters do not jump between equivalent solutions.

Both paths run in `auv_control.allocation.allocator_kernels.allocate_into` (numba), the one implementation the
allocator node, the headless loop and the batch core share; the tests check it against
scipy's ``lsq_linear`` + ``nnls`` (test/oracles/alloc_oracle.py).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from auv_control.allocation import allocator_kernels as K
from auv_control.errors import ConfigError

__all__ = ['AllocationPlan', 'AllocationResult', 'Allocator', 'allocation_matrix']

Vec = NDArray[np.float64]
Mat = NDArray[np.float64]

SAT_TOL = 1e-9  # N; a thrust this close to a limit counts as saturated
_MIN_DIR_NORM = 1e-9  # a direction shorter than this is treated as zero-length
_RANK_RCOND = 1e-10  # singular values below this fraction of the largest count as zero


def allocation_matrix(positions: ArrayLike, directions: ArrayLike) -> Mat:
    """Allocation matrix B with column i = [d_i; r_i x d_i].

    Args:
        positions: (n, 3) thruster positions r_i in ``base_link_fsd`` (m).
        directions: (n, 3) thrust directions d_i in ``base_link_fsd``; any non-zero
            length, normalised here.

    Returns:
        (6, n) matrix mapping thrusts (N) to the wrench [X, Y, Z, K, M, N] (N, N m).

    Raises:
        ConfigError: the shapes are not both (n, 3) with n >= 1, a value is not
            finite, or a direction has zero length.

    Examples:
        >>> allocation_matrix([[0.0, 0.5, 0.0]], [[2.0, 0.0, 0.0]]).ravel().tolist()
        [1.0, 0.0, 0.0, 0.0, 0.0, -0.5]
    """
    r = np.array(positions, dtype=np.float64)
    d = np.array(directions, dtype=np.float64)
    if r.ndim != 2 or r.shape[1:] != (3,) or r.shape[0] < 1:
        msg = f'thruster positions must have shape (n, 3) with n >= 1, got {r.shape}'
        raise ConfigError(msg)
    if d.shape != r.shape:
        msg = f'thruster directions shape {d.shape} does not match positions shape {r.shape}'
        raise ConfigError(msg)
    for name, a in (('positions', r), ('directions', d)):
        bad = np.flatnonzero(~np.isfinite(a).all(axis=1))
        if bad.size:
            i = int(bad[0])
            msg = f'thruster {i}: {name} must be finite, got {a[i].tolist()}'
            raise ConfigError(msg)
    norms = np.linalg.norm(d, axis=1)
    short = np.flatnonzero(norms < _MIN_DIR_NORM)
    if short.size:
        i = int(short[0])
        msg = f'thruster {i}: direction must have non-zero length, got {d[i].tolist()}'
        raise ConfigError(msg)
    d /= norms[:, None]
    return np.vstack((d.T, np.cross(r, d).T))


@dataclass(frozen=True)
class AllocationResult:
    """Thrusts chosen for one wrench and what they achieve.

    Attributes:
        thrust: (n,) thrust per thruster (N), within limits; exactly 0 for failed ones.
        achieved: (6,) wrench B @ thrust (N, N m).
        unmet: (6,) tau - achieved (N, N m); zero (to rounding) when tau is feasible.
        saturated: (n,) bool, thrust within `SAT_TOL` of a limit (False for failed ones).
    """

    thrust: Vec
    achieved: Vec
    unmet: Vec
    saturated: NDArray[np.bool_]


@dataclass(frozen=True)
class AllocationPlan:
    """What `allocate_into` needs for one failed set, computed once (read-only arrays)."""

    active: NDArray[np.int64]  # (m,) thrusters that can produce thrust
    mask: NDArray[np.bool_]  # (n,) True for active thrusters
    P: Mat  # (n, 6) pinv(W B_a) W, zero rows for inactive thrusters
    WB: Mat  # (6, m) W B_a
    w: Vec  # (6,) wrench weights W
    lo: Vec  # (n,) f_min
    hi: Vec  # (n,) f_max
    N: Mat  # (m, k) orthonormal null-space basis of B_a (k = 0: none)

    def thrust(self, tau: Vec) -> Vec:
        """Thrusts (n,) for the wrench tau (6,), finite: `auv_control.allocation.allocator_kernels.allocate_into`."""
        u = np.empty(self.P.shape[0])
        K.allocate_into(self.P, self.WB, self.w, self.lo, self.hi, self.active, self.N,
                        np.ascontiguousarray(tau, dtype=float), u, SAT_TOL)
        return u


def _frozen(a: ArrayLike) -> Vec:
    out = np.array(a, dtype=np.float64)
    out.flags.writeable = False
    return out


def _vector(name: str, value: ArrayLike, n: int) -> Vec:
    a = np.array(value, dtype=np.float64)
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,):
        msg = f'{name} must be a scalar or have shape ({n},), got {a.shape}'
        raise ConfigError(msg)
    return a


class Allocator:
    """Bounded weighted least-squares thrust allocation with failed-thruster support.

    Args:
        positions: (n, 3) thruster positions in ``base_link_fsd`` (m).
        directions: (n, 3) thrust directions in ``base_link_fsd`` (normalised).
        f_min: (n,) or scalar lower thrust limits (N), each <= 0.
        f_max: (n,) or scalar upper thrust limits (N), each >= 0. A thruster with
            f_min = f_max = 0 is treated as failed.
        weights: (6,) positive weights of the wrench components [X, Y, Z, K, M, N] in
            the error ||W (B u - tau)|| minimised when tau is infeasible; default ones.

    Raises:
        ConfigError: a layout error (see `allocation_matrix`), a limit that is not
            finite or breaks f_min <= 0 <= f_max, or weights that are not (6,),
            finite and > 0.

    Examples:
        >>> import numpy as np
        >>> alloc = Allocator([[0, -0.2, 0], [0, 0.2, 0]], [[1, 0, 0], [1, 0, 0]], -10, 10)
        >>> res = alloc.allocate(np.array([8.0, 0, 0, 0, 0, 0.4]))
        >>> res.thrust.round(9).tolist()
        [5.0, 3.0]
        >>> res = alloc.allocate(np.array([30.0, 0, 0, 0, 0, 0]))
        >>> res.thrust.tolist(), res.unmet[0].item(), res.saturated.tolist()
        ([10.0, 10.0], 10.0, [True, True])
    """

    def __init__(
        self,
        positions: ArrayLike,
        directions: ArrayLike,
        f_min: ArrayLike,
        f_max: ArrayLike,
        weights: ArrayLike | None = None,
    ) -> None:
        B = allocation_matrix(positions, directions)
        n = B.shape[1]
        lo = _vector('f_min', f_min, n)
        hi = _vector('f_max', f_max, n)
        for i in range(n):
            if not (np.isfinite(lo[i]) and np.isfinite(hi[i]) and lo[i] <= 0.0 <= hi[i]):
                msg = (
                    f'thruster {i}: limits must be finite with f_min <= 0 <= f_max, '
                    f'got f_min={float(lo[i])!r}, f_max={float(hi[i])!r}'
                )
                raise ConfigError(msg)
        w = np.ones(6) if weights is None else np.array(weights, dtype=np.float64)
        if w.shape != (6,) or not np.all(np.isfinite(w)) or not np.all(w > 0.0):
            msg = f'weights must be 6 finite values > 0, got {w.tolist()}'
            raise ConfigError(msg)
        self._B = _frozen(B)
        self._lo = _frozen(lo)
        self._hi = _frozen(hi)
        self._w = _frozen(w)
        self._lo_sat = _frozen(lo + SAT_TOL)
        self._hi_sat = _frozen(hi - SAT_TOL)
        self._plans: dict[tuple[int, ...], AllocationPlan] = {}
        self._plan0 = self._plan(())

    @property
    def B(self) -> Mat:  # noqa: N802 (Fossen name)
        """(6, n) allocation matrix, read-only."""
        return self._B

    @property
    def n(self) -> int:
        """Number of thrusters."""
        return int(self._B.shape[1])

    def allocate(
        self,
        tau: ArrayLike,
        failed: Sequence[int] | NDArray[np.integer] = (),
    ) -> AllocationResult:
        """Thrusts that best achieve the wrench tau within limits.

        Solves min ||W (B u - tau)|| s.t. f_min <= u <= f_max over the working
        thrusters, taking the least-norm u among the minimisers (module docstring).

        Args:
            tau: (6,) demanded wrench [X, Y, Z, K, M, N] in ``base_link_fsd`` (N, N m).
            failed: indices of failed thrusters; they are removed from B and get 0 N.

        Returns:
            The thrusts, achieved and unmet wrench and saturation flags.

        Raises:
            ValueError: tau is not 6 finite values, or a failed index is not an
                integer in [0, n).
        """
        t = np.ascontiguousarray(tau, dtype=np.float64)
        if t.shape != (6,):
            msg = f'tau must have shape (6,), got {t.shape}'
            raise ValueError(msg)
        if not np.isfinite(t).all():
            msg = f'tau must be finite, got {t.tolist()}'
            raise ValueError(msg)
        plan = self.plan(failed)
        u = plan.thrust(t)
        saturated = (u <= self._lo_sat) | (u >= self._hi_sat)
        if len(plan.active) < len(u):
            saturated &= plan.mask
        achieved = self._B @ u
        return AllocationResult(thrust=u, achieved=achieved, unmet=t - achieved, saturated=saturated)

    def plan(self, failed: Sequence[int] | NDArray[np.integer] = ()) -> AllocationPlan:
        """The allocation plan of a failed set (cached; `failed` as in `allocate`)."""
        return self._plan0 if len(failed) == 0 else self._plan(self._failed_key(failed))

    def _failed_key(self, failed: Sequence[int] | NDArray[np.integer]) -> tuple[int, ...]:
        f = np.asarray(failed)
        if f.ndim != 1 or not (np.issubdtype(f.dtype, np.integer) or f.dtype == object):
            msg = f'failed must be a 1-D sequence of thruster indices, got {failed!r}'
            raise ValueError(msg)
        key: set[int] = set()
        for i in f.tolist():
            if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or not 0 <= i < self.n:
                msg = f'failed thruster index must be an integer in [0, {self.n}), got {i!r}'
                raise ValueError(msg)
            key.add(int(i))
        return tuple(sorted(key))

    def _plan(self, key: tuple[int, ...]) -> AllocationPlan:
        plan = self._plans.get(key)
        if plan is not None:
            return plan
        n = self.n
        mask = np.ones(n, dtype=bool)
        mask[list(key)] = False
        mask &= self._lo < self._hi  # a thruster with f_min = f_max = 0 cannot act
        active = np.flatnonzero(mask)
        WB = self._w[:, None] * self._B[:, active]
        P = np.zeros((n, 6))
        N = np.zeros((active.size, 0))
        if active.size:
            U, s, Vt = np.linalg.svd(WB, full_matrices=True)
            rank = int(np.sum(s > _RANK_RCOND * s[0])) if s[0] > 0.0 else 0
            # pinv(W B_a) W: least-norm minimiser of ||W (B_a u - tau)||
            P[active] = (Vt[:rank].T / s[:rank]) @ U[:, :rank].T * self._w
            if active.size > rank:
                N = np.ascontiguousarray(Vt[rank:].T)
        active = active.astype(np.int64)
        for a in (mask, active, P, WB, N):
            a.flags.writeable = False
        plan = AllocationPlan(active, mask, P, WB, self._w, self._lo, self._hi, N)
        self._plans[key] = plan
        return plan
