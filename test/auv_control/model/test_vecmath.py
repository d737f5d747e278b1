"""The branch-free elementary functions of the lane kernels against glibc (through numba's
math module), and the sensor-noise normals they feed against scipy."""
from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit
from scipy import special, stats

from auv_control.model import vecmath as V
from auv_sim.plant import kernels as K


@njit(**dict(K.JIT, cache=False))
def _eval(code, a, b):
    """(ours, glibc's), each (2, n): 0 sin and cos of a, 1 atan2(a, b), 2 asin a, 3 log a."""
    ours, libm = np.zeros((2, a.size)), np.zeros((2, a.size))
    for i in range(a.size):
        x, y = a[i], b[i]
        if code == 0:
            ours[0, i], ours[1, i] = V.sincos_s(x)
            libm[0, i], libm[1, i] = math.sin(x), math.cos(x)
        elif code == 1:
            ours[0, i], libm[0, i] = V.atan2_s(x, y), math.atan2(x, y)
        elif code == 2:
            ours[0, i], libm[0, i] = V.asin_s(x), math.asin(x)
        else:
            ours[0, i], libm[0, i] = V.log_s(x), math.log(x)
    return ours, libm


def _ulps(got, want):
    """Largest distance in units of the last place; NaN exactly where glibc gives NaN, and
    the same signed zeros and infinities."""
    assert np.array_equal(np.isnan(got), np.isnan(want))
    ok = ~np.isnan(want)
    g, w = got[ok], want[ok]
    assert np.array_equal(np.signbit(g[w == 0]), np.signbit(w[w == 0]))
    assert np.array_equal(g[np.isinf(w)], w[np.isinf(w)])
    fin = np.isfinite(w)
    return float((np.abs(g[fin] - w[fin]) / np.spacing(np.abs(w[fin]))).max())


RNG = np.random.default_rng(7)
N = 200_000


def _signed(lo, hi):
    return 2.0 ** RNG.uniform(lo, hi, N) * RNG.choice([-1.0, 1.0], N)


def test_sincos_within_1_ulp():
    x = np.concatenate([RNG.uniform(-4, 4, N), RNG.uniform(-1e5, 1e5, N), _signed(-60, 20),
                        np.arange(-200, 200) * (np.pi / 4), [0.0, -0.0, 5e-324, np.nan, np.inf, -np.inf]])
    got, want = _eval(0, x, x)
    assert _ulps(got[0], want[0]) <= 1.0
    assert _ulps(got[1], want[1]) <= 1.0


def test_sincos_of_huge_angles_keeps_the_rounding_of_the_angle():
    x = RNG.uniform(-1e9, 1e9, N)
    got, want = _eval(0, x, x)
    assert np.abs(got - want).max() < 1e-15


def test_atan2_within_2_ulp_with_the_special_values():
    y = np.concatenate([RNG.normal(size=N), _signed(-60, 60), RNG.uniform(-1, 1, N)])
    x = np.concatenate([RNG.normal(size=N), _signed(-60, 60), RNG.uniform(-1, 1, N)])
    special_ = [0.0, -0.0, 1.0, -1.0, np.inf, -np.inf, np.nan]
    ys, xs = (np.array(v, dtype=float) for v in zip(*[(a, b) for a in special_ for b in special_], strict=True))
    y, x = np.concatenate([y, ys]), np.concatenate([x, xs])
    got, want = _eval(1, y, x)
    assert _ulps(got[0], want[0]) <= 2.0


def test_asin_within_1_ulp():
    x = np.concatenate([RNG.uniform(-1, 1, N), 1 - 2.0 ** RNG.uniform(-53, -1, N), _signed(-60, -1),
                        [1.0, -1.0, 0.0, -0.0, 0.5, -0.5, 0.975, 1.0 + 1e-15, -2.0, np.nan]])
    got, want = _eval(2, x, x)
    assert _ulps(got[0], want[0]) <= 1.0


def test_log_within_1_ulp_on_positive_normals():
    x = np.concatenate([2.0 ** RNG.uniform(-1022, 1023, N), RNG.uniform(0.5, 2.0, N), [1.0, 2.0 ** -1022, 2.0 ** -54]])
    got, want = _eval(3, x, x)
    assert _ulps(got[0], want[0]) <= 1.0


@njit(**dict(K.JIT, cache=False))
def _draws(key, n):
    z, u = np.empty(n), np.empty(n)
    K.normals_into(key, 0, z)
    for i in range(n):
        u[i] = K.uniform_k(key, i)
    return z, u


def test_normals_are_the_inverse_normal_cdf_of_the_uniforms():
    z, u = _draws(np.uint64(K.stream_key_k(3)), 1_000_000)
    want = special.ndtri(u)
    assert np.abs(z - want).max() <= 4 * np.finfo(float).eps * np.abs(want).max()


@njit(**dict(K.JIT, cache=False))
def _ndtri(u):
    return K.ndtri_s(u)


@pytest.mark.parametrize('u', [2.0 ** -54, 1e-300 + 2.0 ** -53, 1.3e-11, 0.075, 0.0750001, 0.5, 0.925, 1 - 2.0 ** -53])
def test_normals_at_the_region_boundaries(u):
    assert _ndtri(u) == pytest.approx(special.ndtri(u), rel=1e-15, abs=1e-300)


def test_normals_are_standard_normal_over_seeds():
    p = [stats.kstest(_draws(np.uint64(K.stream_key_k(s)), 100_000)[0], 'norm').pvalue for s in range(20)]
    assert stats.kstest(p, 'uniform').pvalue > 1e-3
