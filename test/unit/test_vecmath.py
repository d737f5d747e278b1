"""The branch-free elementary functions of the lane kernels against glibc (through numba's
math module), and the sensor-noise normals they feed against scipy."""
from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit
from scipy import special, stats

from auv_sim import kernels as K
from auv_sim import vecmath as V


@njit(**dict(K.JIT, cache=False))
def _apply(code, a, b):
    out = np.empty((2, a.size))
    for i in range(a.size):
        if code == 0:
            out[0, i], out[1, i] = V.sincos_s(a[i])
        elif code == 1:
            out[0, i], out[1, i] = V.atan2_s(a[i], b[i]), 0.0
        elif code == 2:
            out[0, i], out[1, i] = V.asin_s(a[i]), 0.0
        else:
            out[0, i], out[1, i] = V.log_s(a[i]), 0.0
    return out


@njit(**dict(K.JIT, cache=False))
def _libm(code, a, b):
    out = np.empty((2, a.size))
    for i in range(a.size):
        if code == 0:
            out[0, i], out[1, i] = math.sin(a[i]), math.cos(a[i])
        elif code == 1:
            out[0, i], out[1, i] = math.atan2(a[i], b[i]), 0.0
        elif code == 2:
            out[0, i], out[1, i] = math.asin(a[i]), 0.0
        else:
            out[0, i], out[1, i] = math.log(a[i]), 0.0
    return out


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
    got, want = _apply(0, x, x), _libm(0, x, x)
    assert _ulps(got[0], want[0]) <= 1.0
    assert _ulps(got[1], want[1]) <= 1.0


def test_sincos_of_huge_angles_keeps_the_rounding_of_the_angle():
    x = RNG.uniform(-1e9, 1e9, N)
    assert np.abs(_apply(0, x, x) - _libm(0, x, x)).max() < 1e-15


def test_atan2_within_2_ulp_with_the_special_values():
    y = np.concatenate([RNG.normal(size=N), _signed(-60, 60), RNG.uniform(-1, 1, N)])
    x = np.concatenate([RNG.normal(size=N), _signed(-60, 60), RNG.uniform(-1, 1, N)])
    special_ = [0.0, -0.0, 1.0, -1.0, np.inf, -np.inf, np.nan]
    ys, xs = (np.array(v, dtype=float) for v in zip(*[(a, b) for a in special_ for b in special_]))
    y, x = np.concatenate([y, ys]), np.concatenate([x, xs])
    assert _ulps(_apply(1, y, x)[0], _libm(1, y, x)[0]) <= 2.0


def test_asin_within_1_ulp():
    x = np.concatenate([RNG.uniform(-1, 1, N), 1 - 2.0 ** RNG.uniform(-53, -1, N), _signed(-60, -1),
                        [1.0, -1.0, 0.0, -0.0, 0.5, -0.5, 0.975, 1.0 + 1e-15, -2.0, np.nan]])
    assert _ulps(_apply(2, x, x)[0], _libm(2, x, x)[0]) <= 1.0


def test_log_within_1_ulp_on_positive_normals():
    x = np.concatenate([2.0 ** RNG.uniform(-1022, 1023, N), RNG.uniform(0.5, 2.0, N), [1.0, 2.0 ** -1022, 2.0 ** -54]])
    assert _ulps(_apply(3, x, x)[0], _libm(3, x, x)[0]) <= 1.0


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
