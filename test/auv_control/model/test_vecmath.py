"""The branch-free elementary functions of the lane kernels against the C library (CPython's
`math` calls libm) over the whole range: random values across every binade, the boundaries of
each argument reduction, and the special values the module's docstring states (what each
function does at 0, subnormals, Inf and NaN); and the sensor-noise normals they feed against
scipy."""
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
    """Ours, (2, n): 0 sin and cos of a, 1 atan2(a, b), 2 asin a, 3 log a."""
    ours = np.zeros((2, a.size))
    for i in range(a.size):
        x, y = a[i], b[i]
        if code == 0:
            ours[0, i], ours[1, i] = V.sincos_s(x)
        elif code == 1:
            ours[0, i] = V.atan2_s(x, y)
        elif code == 2:
            ours[0, i] = V.asin_s(x)
        else:
            ours[0, i] = V.log_s(x)
    return ours


def _c(f, *args):
    """The C library's f elementwise; NaN where CPython raises a domain error (C99 returns NaN
    there for sin, cos and asin)."""
    def one(*a):
        try:
            return f(*a)
        except ValueError:
            return math.nan
    return np.array([one(*a) for a in zip(*args, strict=True)], dtype=float)


def _ulps(got, want):
    """Largest distance in units of the last place; NaN exactly where libm gives NaN, and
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
PIO2 = np.pi / 2


def _signed(lo, hi, n=N):
    """n values 2^u, u uniform in [lo, hi), of random sign: every binade alike."""
    return 2.0 ** RNG.uniform(lo, hi, n) * RNG.choice([-1.0, 1.0], n)


def _around(x, k=2):
    """x and its k neighbouring doubles on each side."""
    out, lo, hi = [x], x, x
    for _ in range(k):
        lo, hi = np.nextafter(lo, -np.inf), np.nextafter(hi, np.inf)
        out += [lo, hi]
    return np.concatenate(out)


SUBNORMALS = [5e-324, -5e-324, 2.0 ** -1050, -(2.0 ** -1030), np.nextafter(2.0 ** -1022, 0.0)]


def _sincos(x):
    got = _eval(0, x, x)
    return got, _c(math.sin, x), _c(math.cos, x)


def test_sincos_within_1_ulp_where_the_reduction_is_exact():
    lim = 2.0 ** 20 * PIO2
    n = np.concatenate([np.arange(-300, 300), RNG.integers(-2 ** 20, 2 ** 20, 20_000)]).astype(float)
    x = np.concatenate([RNG.uniform(-4, 4, N), RNG.uniform(-1e5, 1e5, N), _signed(-1074, 20),
                        _around(n * PIO2),           # the zeros of sin or cos, where the reduction cancels
                        _around((n + 0.5) * PIO2),   # the quadrant switches
                        _around(np.array([np.pi / 4, lim, -lim]))])
    x = x[np.abs(x) < lim]
    got, sin, cos = _sincos(x)
    assert _ulps(got[0], sin) <= 1.0
    assert _ulps(got[1], cos) <= 1.0


def test_sincos_up_to_2_52_pi_2_keeps_the_rounding_of_the_angle():
    x = np.concatenate([_signed(20, 52), RNG.uniform(-1e9, 1e9, N)]) * PIO2
    got, sin, cos = _sincos(x)
    assert (np.abs(got[0] - sin) <= np.abs(x) * 2.0 ** -53).all()
    assert (np.abs(got[1] - cos) <= np.abs(x) * 2.0 ** -53).all()


def test_sincos_special_values():
    x = np.array([0.0, -0.0, *SUBNORMALS, np.inf, -np.inf, np.nan])
    got, sin, cos = _sincos(x)
    assert np.array_equal(got[0][:7], x[:7]) and np.array_equal(np.signbit(got[0][:7]), np.signbit(x[:7]))
    assert (got[1][:7] == 1.0).all() and np.isnan(got[:, 7:]).all()
    assert _ulps(got[0], sin) == 0.0 and _ulps(got[1], cos) == 0.0


def test_atan2_within_2_ulp_with_the_special_values():
    y = np.concatenate([RNG.normal(size=N), _signed(-1074, 1024), RNG.uniform(-1, 1, N)])
    x = np.concatenate([RNG.normal(size=N), _signed(-1074, 1024), RNG.uniform(-1, 1, N)])
    # the boundaries of the reduction of |y| / |x| (or |x| / |y|): 7/16, 11/16 and 1 (the swap)
    t = _around(np.array([7 / 16, 11 / 16, 1.0]), 3)
    scale = _signed(-300, 300, t.size)
    sign = RNG.choice([-1.0, 1.0], (2, t.size))
    y = np.concatenate([y, sign[0] * t * scale, sign[0] * scale])
    x = np.concatenate([x, sign[1] * scale, sign[1] * t * scale])
    special_ = [0.0, -0.0, *SUBNORMALS, 1.0, -1.0, 1.7976931348623157e308, np.inf, -np.inf, np.nan]
    ys, xs = (np.array(v, dtype=float) for v in zip(*[(a, b) for a in special_ for b in special_], strict=True))
    y, x = np.concatenate([y, ys]), np.concatenate([x, xs])
    assert _ulps(_eval(1, y, x)[0], _c(math.atan2, y, x)) <= 2.0


def test_asin_within_1_ulp_with_the_special_values():
    edges = _around(np.array([0.5, -0.5, 0.975, -0.975, 1.0, -1.0]), 3)   # the reduction's boundaries
    x = np.concatenate([RNG.uniform(-1, 1, N), 1 - 2.0 ** RNG.uniform(-53, -1, N), _signed(-1074, -1), edges,
                        [0.0, -0.0, *SUBNORMALS, 2.0, -2.0, np.inf, -np.inf, np.nan]])
    got = _eval(2, x, x)[0]
    assert _ulps(got, _c(math.asin, x)) <= 1.0
    assert np.isnan(got[np.abs(x) > 1.0]).all() and np.isnan(got[-1])
    tiny = np.array([0.0, -0.0, *SUBNORMALS])
    assert np.array_equal(_eval(2, tiny, tiny)[0], tiny)


def test_log_within_1_ulp_on_positive_normals():
    k = np.arange(-1022, 1024, dtype=float)
    x = np.concatenate([2.0 ** RNG.uniform(-1022, 1024, N), RNG.uniform(0.5, 2.0, N),
                        _around(np.sqrt(2.0) * 2.0 ** k[:-1]),   # the mantissa's switch at sqrt(2)
                        _around(2.0 ** k[1:-1]), _around(np.array([1.0]), 20),
                        [2.0 ** -1022, 1.7976931348623157e308],
                        2.0 ** -54 + RNG.uniform(0.0, 0.5, N), [2.0 ** -54, 0.5]])   # what ndtri_s passes
    assert _ulps(_eval(3, x, x)[0], _c(math.log, x)) <= 1.0


def test_log_has_no_checks_outside_the_positive_normals():
    """The domain stated in the module: 0, subnormals, Inf, NaN and negatives give finite
    numbers that are not the log, so a caller outside the domain would not notice; hence the
    caller's argument range ([2^-54, 1/2], tested above) is the guarantee."""
    x = np.array([0.0, -0.0, *SUBNORMALS, np.inf, -np.inf, np.nan, -1.0, -(2.0 ** -1022)])
    got = _eval(3, x, x)[0]
    assert np.isfinite(got).all()
    assert got[0] == pytest.approx(-1023 * math.log(2.0), rel=1e-15)   # the exponent field 0 read as 2^-1023
    assert got[7] == pytest.approx(1024 * math.log(2.0), rel=1e-15)    # Inf: the field 2047 read as 2^1024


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
