"""Thruster-lag limit cycle of the super-twisting loop: describing-function (harmonic-balance)
prediction, and the reduced loop it is checked against (ROS-free, numpy only).

Reduced loop of one axis (docs/chattering.md): regulation to a constant reference on the
nominal model (model = plant, so M cancels in eq. 11), e = -x, sigma = e_dot + Lambda e
[P eq. 15], the GSTA v = -k1 phi1(sigma) + lambda, lambda_dot = -k2 phi2(sigma) [P eq. 12],
the commanded acceleration a = Lambda e_dot - v, held over each sample period dt, a first-
order thruster lag T (f_dot = (a - f) / T) and x_ddot = f. The estimator is left out: the
complementary depth observer is exact on noise-free sensors, and the yaw rate is the gyro's.

In the frequency domain sigma = -G(s) a with G(s) = (s + Lambda) e^(-s dt / 2) / (s^2 (T s + 1))
(the hold is a delay of dt / 2). With sigma = A sin(w t) the GSTA is replaced by its
describing function N(A, w) (v = -N sigma on the fundamental); the commanded acceleration
is then a = -(N + Lambda jw / (jw + Lambda)) sigma, and the harmonic balance
1 + G(jw) (N(A, w) + Lambda jw / (jw + Lambda)) = 0 gives the cycle's frequency w and its
amplitude A.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Describing function of |s|^(1/2) sgn(s) is C_SQRT A^(-1/2):
#: 2 Gamma(5/4) / (sqrt(pi) Gamma(7/4)).
C_SQRT = 2.0 * math.gamma(1.25) / (math.sqrt(math.pi) * math.gamma(1.75))


@dataclass(frozen=True)
class ReducedLoop:
    """One axis of the closed loop (units of the axis: m or rad, s)."""

    mu1: float
    mu2: float
    k1: float
    k2: float
    Lambda: float = 1.0
    T: float = 0.1          # thruster time constant (s)
    dt: float = 0.01        # control period (s)

    def __post_init__(self) -> None:
        for name in ('mu1', 'k1', 'k2', 'Lambda', 'T', 'dt'):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f'{name}={v!r} must be finite and > 0')
        if not (math.isfinite(self.mu2) and self.mu2 >= 0):
            raise ValueError(f'mu2={self.mu2!r} must be finite and >= 0')


def k2_of_k1(k1: float, eps: float, beta: float) -> float:
    """k2 = 2 eps k1 + beta + 4 eps^2  [P eq. 14]."""
    return 2.0 * eps * k1 + beta + 4.0 * eps ** 2


def gsta_describing_function(A: float, w: float, k1: float, k2: float, mu1: float, mu2: float) -> complex:
    """N(A, w) of the GSTA: for sigma = A sin(w t) the fundamental of v is -N sigma.

    phi1 gives k1 (mu1 C A^-1/2 + mu2); the integral of phi2 gives k2 (2 mu1^2 / (pi A)
    + 3/2 mu1 mu2 C A^-1/2 + mu2^2) / (j w).
    """
    p = k1 * (mu1 * C_SQRT / math.sqrt(A) + mu2)
    i = k2 * (2.0 * mu1 ** 2 / (math.pi * A) + 1.5 * mu1 * mu2 * C_SQRT / math.sqrt(A) + mu2 ** 2)
    return complex(p, -i / w)


def plant_response(w: float, loop: ReducedLoop) -> complex:
    """G(jw): sigma = -G a, with the thruster lag and the half-period delay of the hold."""
    s = 1j * w
    return (s + loop.Lambda) * np.exp(-s * loop.dt / 2) / (s * s * (loop.T * s + 1.0))


def _loop_gain(A: float, w: float, loop: ReducedLoop) -> complex:
    s = 1j * w
    n = gsta_describing_function(A, w, loop.k1, loop.k2, loop.mu1, loop.mu2)
    return complex(plant_response(w, loop) * (n + loop.Lambda * s / (s + loop.Lambda)))


@dataclass(frozen=True)
class Cycle:
    """A limit cycle: angular frequency w (rad/s), sigma amplitude A, and the amplitude of
    the commanded acceleration a (force / M on the axis)."""

    w: float
    A: float
    accel: float


def _amplitude_at(w: float, loop: ReducedLoop) -> float:
    """A with |loop gain| = 1 at w (|loop gain| falls monotonically with A); nan if none."""
    lo, hi = 1e-12, 1e3
    if abs(_loop_gain(hi, w, loop)) > 1 or abs(_loop_gain(lo, w, loop)) < 1:
        return math.nan
    for _ in range(200):
        mid = math.sqrt(lo * hi)
        if abs(_loop_gain(mid, w, loop)) > 1:
            lo = mid
        else:
            hi = mid
    return math.sqrt(lo * hi)


def predict_cycle(loop: ReducedLoop, w_min: float = 0.5) -> Cycle:
    """Harmonic balance 1 + G(jw) (N(A, w) + Lambda jw / (jw + Lambda)) = 0 for a fixed-gain
    GSTA: on a log grid of w up to the Nyquist rate, A(w) from the magnitude condition, then the
    highest w where the phase crosses -180 deg (refined by bisection). Raises ValueError when
    the balance has no solution (no cycle predicted)."""
    w_max = math.pi / loop.dt
    grid = np.geomspace(w_min, w_max, 400)

    def phase_residual(w: float) -> float:
        A = _amplitude_at(w, loop)
        if not math.isfinite(A):
            return math.nan
        g = _loop_gain(A, w, loop)
        return math.remainder(math.atan2(g.imag, g.real) - math.pi, 2 * math.pi)

    r = [phase_residual(float(w)) for w in grid]
    roots = []
    for i in range(len(grid) - 1):
        a, b = r[i], r[i + 1]
        if math.isfinite(a) and math.isfinite(b) and a * b < 0 and abs(a - b) < math.pi:
            lo, hi = float(grid[i]), float(grid[i + 1])
            for _ in range(80):
                mid = 0.5 * (lo + hi)
                if phase_residual(mid) * a > 0:
                    lo = mid
                else:
                    hi = mid
            roots.append(0.5 * (lo + hi))
    if not roots:
        raise ValueError(f'no harmonic-balance solution for {loop}')
    w = roots[-1]
    A = _amplitude_at(w, loop)
    return Cycle(w=w, A=A, accel=A / abs(plant_response(w, loop)))


@dataclass(frozen=True)
class ReducedRun:
    """Samples of the reduced loop at the control instants."""

    t: np.ndarray
    sigma: np.ndarray
    accel: np.ndarray   # commanded acceleration a (force / M)


def _sgn(s: float) -> float:
    return (s > 0) - (s < 0)


def simulate_reduced_loop(loop: ReducedLoop, duration: float, x0: float = 0.05) -> ReducedRun:
    """Run the fixed-gain reduced loop from x = x0 at rest; the held command and the lag are
    integrated exactly over each period."""
    n = int(round(duration / loop.dt))
    h, T, Lambda = loop.dt, loop.T, loop.Lambda
    decay = math.exp(-h / T)
    x, xd, f, lambda_ = x0, 0.0, 0.0, 0.0
    t_log, s_log, a_log = (np.empty(n) for _ in range(3))
    for k in range(n):
        sig = -xd - Lambda * x                                     # e = -x  [P eq. 15]
        root = math.sqrt(abs(sig)) * _sgn(sig)
        v = -loop.k1 * (loop.mu1 * root + loop.mu2 * sig) + lambda_  # [P eq. 12]
        a = -Lambda * xd - v
        t_log[k], s_log[k], a_log[k] = k * h, sig, a
        lambda_ += h * -loop.k2 * (0.5 * loop.mu1 ** 2 * _sgn(sig) + 1.5 * loop.mu1 * loop.mu2 * root
                                   + loop.mu2 ** 2 * sig)
        # exact solution of f' = (a - f) / T, x'' = f over the period
        c = (f - a) * T * (1.0 - decay)
        x, xd, f = x + xd * h + 0.5 * a * h * h + (f - a) * T * h - c * T, xd + a * h + c, a + (f - a) * decay
    return ReducedRun(t=t_log, sigma=s_log, accel=a_log)


def measured_cycle(t: np.ndarray, x: np.ndarray) -> tuple[float, float]:
    """(w, amplitude) of the fundamental of a periodic series: w from the mean period between
    its upward zero crossings, the amplitude by a least-squares sine fit at that w."""
    x = np.asarray(x, dtype=float) - np.mean(x)
    up = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    if len(up) < 3:
        raise ValueError('fewer than 3 upward zero crossings: no cycle')
    tc = t[up] - x[up] * (t[up + 1] - t[up]) / (x[up + 1] - x[up])
    w = 2 * math.pi / float(np.mean(np.diff(tc)))
    basis = np.column_stack([np.sin(w * t), np.cos(w * t)])
    coef, *_ = np.linalg.lstsq(basis, x, rcond=None)
    return w, float(np.hypot(*coef))
