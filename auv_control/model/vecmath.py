"""Elementary functions as straight-line numba code, so LLVM can run them in SIMD lanes.

Why not numba's own `math.sin`, `math.log`, ...: numba lowers them to calls of the C library
(libm). The node path (one vehicle) and the batch core's lanes would then get the same bits
(the same libm), but in a lane loop each call stays scalar (the PyPI llvmlite has no vector
math library), and one call costs the whole vectorised loop its SIMD width: the batch core's
"no libm call in the hot loop" (docs/performance.md). The versions here are branch-free
(integer bit operations on the IEEE 754 representation, polynomials, selects), after fdlibm
(Sun Microsystems, 1993), so LLVM vectorises them with the loop; both paths run these same
instructions, whose bits depend on this code alone, not on the machine's libm version. They
agree with glibc to 1 ulp (atan2: 2), not bit for bit, so going back to libm would change
every recorded run (test_ideal_unchanged). Also the sign function `sgn` of the sliding-mode
laws.

Domains (test_vecmath checks each claim against the C library, CPython's `math`):
* `sincos_s`: every double. +-0 and subnormals give (x, 1) exactly, Inf and NaN give NaN (as
  libm). 1 ulp for |x| < 2^20 pi/2, where the reduction by pi/2 is exact; up to 2^52 pi/2 the
  error is below |x| 2^-53 (the rounding of x itself); beyond (no integer multiple of pi/2
  to reduce by) the result is wrong. Unreachable there: the callers pass Euler angles (and
  halves of them) of a pose, within a few turns of 0.
* `atan2_s`: every pair, with C99's signed zeros, infinities and NaN.
* `asin_s`: every double: NaN for |x| > 1 and NaN, x itself for +-0 and subnormals.
* `log_s`: positive normals only; 0, subnormals, Inf, NaN and negatives give finite wrong
  numbers (the exponent field read as is). Unreachable: its one caller,
  `auv_sim.plant.kernels.ndtri_s`, takes the log of u or 1 - u for a uniform u = (h + 1/2) 2^-53
  (integer h < 2^53), so of a number in [2^-54, 1/2].
"""
from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

from auv_control.runtime.jit import JIT_CALLED, JIT_INLINE, node_called  # numba's set-up first


@intrinsic
def f64_bits(typingctx, x):
    """The IEEE 754 bits of a float64, as an int64."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))
    return types.int64(types.float64), codegen


@intrinsic
def bits_f64(typingctx, b):
    """The float64 whose IEEE 754 bits are the int64 b."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())
    return types.float64(types.int64), codegen


# fdlibm e_log.c: log(1 + f) = f - f^2 / 2 + s (f^2 / 2 + R(s^2)), s = f / (2 + f)
_LG = (6.666666666666735130e-01, 3.999999999940941908e-01, 2.857142874366239149e-01, 2.222219843214978396e-01,
       1.818357216161805012e-01, 1.531383769920937332e-01, 1.479819860511658591e-01)
_LN2_HI, _LN2_LO = 6.93147180369123816490e-01, 1.90821492927058770002e-10
_MANT = np.int64(0x000fffffffffffff)
_ONE_BITS = np.int64(0x3ff0000000000000)
_HIDDEN = np.int64(0x0010000000000000)
_SQRT2_ROUND = np.int64(0x00095f6400000000)  # mantissa + this carries into bit 52 iff mantissa >= sqrt(2)


@node_called
@njit(**JIT_INLINE)
def log_s(x):
    """Natural log of a positive normal float64 x (no checks: 0, subnormals, Inf, NaN and
    negatives are the caller's to avoid, see the module's domains). Within 1 ulp of glibc's log."""
    bits = f64_bits(x)
    mant = bits & _MANT
    i = (mant + _SQRT2_ROUND) & _HIDDEN
    k = np.float64(((bits >> 52) - 1023) + (i >> 52))      # x = m 2^k, m in [sqrt(2)/2, sqrt(2))
    f = bits_f64(mant | (i ^ _ONE_BITS)) - 1.0
    hfsq = 0.5 * f * f
    s = f / (2.0 + f)
    z = s * s
    w = z * z
    r = w * (_LG[1] + w * (_LG[3] + w * _LG[5])) + z * (_LG[0] + w * (_LG[2] + w * (_LG[4] + w * _LG[6])))
    return k * _LN2_HI - ((hfsq - (s * (hfsq + r) + k * _LN2_LO)) - f)


# fdlibm k_sin.c / k_cos.c on [-pi/4, pi/4], e_rem_pio2.c (two rounds) for the reduction
_S = (-1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04,
      2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10)
_C = (4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05,
      -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11)
_INV_PIO2 = 6.36619772367581382433e-01
_PIO2_1, _PIO2_2, _PIO2_2T = 1.57079632673412561417e+00, 6.07710050630396597660e-11, 2.02226624879595063154e-21


@node_called
@njit(**JIT_CALLED)
def sincos_s(x):
    """(sin x, cos x), within 1 ulp of glibc for |x| < 2^20 pi/2 (the reduction by pi/2 is
    exact there); up to 2^52 pi/2 the error is below |x| 2^-53, the rounding of x itself;
    wrong beyond (see the module's domains)."""
    fn = math.floor(x * _INV_PIO2 + 0.5)                  # x = fn pi/2 + y, |y| <= pi/4
    r0 = x - fn * _PIO2_1
    w = fn * _PIO2_2
    r = r0 - w
    w = fn * _PIO2_2T - ((r0 - r) - w)
    y = r - w
    yl = (r - y) - w                                       # y + yl: y to 118 bits
    z = y * y
    v = z * y
    sin_y = y - ((z * (0.5 * yl - v * (_S[1] + z * (_S[2] + z * (_S[3] + z * (_S[4] + z * _S[5]))))) - yl)
                 - v * _S[0])
    hz = 0.5 * z
    w = 1.0 - hz
    cos_y = w + (((1.0 - w) - hz) + (z * (z * (_C[0] + z * (_C[1] + z * (_C[2] + z * (_C[3] + z * (_C[4]
                                                                                   + z * _C[5])))))) - y * yl))
    m = fn - 4.0 * math.floor(0.25 * fn)                   # quadrant 0..3
    odd = m == 1.0 or m == 3.0
    s = cos_y if odd else sin_y
    c = sin_y if odd else cos_y
    return (-s if m >= 2.0 else s), (-c if m == 1.0 or m == 2.0 else c)


# fdlibm s_atan.c on [0, 1]: atan(t) = atan(c) + atan((t - c) / (1 + c t)), c in {0, 1/2, 1}
_AT = (3.33333333333329318027e-01, -1.99999999998764832476e-01, 1.42857142725034663711e-01,
       -1.11111104054623557880e-01, 9.09088713343650656196e-02, -7.69187620504482999495e-02,
       6.66107313738753120669e-02, -5.83357013379057348645e-02, 4.97687799461593236017e-02,
       -3.65315727442169155270e-02, 1.62858201153657823623e-02)
_ATAN_HALF, _ATAN_HALF_LO = 4.63647609000806093515e-01, 2.26987774529616870924e-17
_PIO4, _PIO4_LO = 7.85398163397448278999e-01, 3.06161699786838301793e-17
_PIO2, _PIO2_LO = 1.57079632679489655800e+00, 6.12323399573676603587e-17
_PI, _PI_LO = 3.14159265358979311600e+00, 1.22464679914735317720e-16


@njit(**JIT_CALLED)
def _atan01_s(t):
    """atan t for t in [0, 1]."""
    mid = t >= 0.4375                                      # 7/16
    one = t >= 0.6875                                      # 11/16
    num = (t - 1.0 if one else 2.0 * t - 1.0) if mid else t
    den = (t + 1.0 if one else 2.0 + t) if mid else 1.0
    hi = (_PIO4 if one else _ATAN_HALF) if mid else 0.0
    lo = (_PIO4_LO if one else _ATAN_HALF_LO) if mid else 0.0
    x = num / den
    z = x * x
    w = z * z
    s1 = z * (_AT[0] + w * (_AT[2] + w * (_AT[4] + w * (_AT[6] + w * (_AT[8] + w * _AT[10])))))
    s2 = w * (_AT[1] + w * (_AT[3] + w * (_AT[5] + w * (_AT[7] + w * _AT[9]))))
    return hi - ((x * (s1 + s2) - lo) - x)


@node_called
@njit(**JIT_CALLED)
def atan2_s(y, x):
    """atan2(y, x), within 2 ulp of glibc, with its signed zeros and infinities."""
    ax, ay = abs(x), abs(y)
    swap = ay > ax
    num = ax if swap else ay
    den = ay if swap else ax
    t = num / den
    t = 1.0 if num == den else t                           # inf / inf
    t = 0.0 if den == 0.0 else t                           # 0 / 0
    a = _atan01_s(t)
    left = math.copysign(1.0, x) < 0.0
    base = _PIO2 if swap else (_PI if left else 0.0)       # atan2(|y|, x) = base +- a
    base_lo = _PIO2_LO if swap else (_PI_LO if left else 0.0)
    a = (base + (-a if swap != left else a)) + base_lo
    return x + y if x != x or y != y else math.copysign(a, y)


# fdlibm e_asin.c: asin x = x + x R(x^2) for |x| < 1/2, else pi/2 - 2 asin(sqrt((1 - |x|) / 2))
_PS = (1.66666666666666657415e-01, -3.25565818622400915405e-01, 2.01212532134862925881e-01,
       -4.00555345006794114027e-02, 7.91534994289814532176e-04, 3.47933107596021167570e-05)
_QS = (-2.40339491173441421878e+00, 2.02094576023350569471e+00, -6.88283971605453293030e-01,
       7.70381505559019352791e-02)
_LOW32 = np.int64(-4294967296)                             # ~0xffffffff: clears the low 32 bits


@node_called
@njit(**JIT_CALLED)
def asin_s(x):
    """asin x for |x| <= 1 (NaN beyond), within 1 ulp of glibc."""
    ax = abs(x)
    small = ax < 0.5
    t = x * x if small else 0.5 * (1.0 - ax)
    p = t * (_PS[0] + t * (_PS[1] + t * (_PS[2] + t * (_PS[3] + t * (_PS[4] + t * _PS[5])))))
    q = 1.0 + t * (_QS[0] + t * (_QS[1] + t * (_QS[2] + t * _QS[3])))
    r = p / q
    s = math.sqrt(t)
    near_one = _PIO2 - (2.0 * (s + s * r) - _PIO2_LO)    # |x| >= 0.975
    wh = bits_f64(f64_bits(s) & _LOW32)                    # s = wh + c exactly, wh of 21 bits
    c = (t - wh * wh) / (s + wh)
    mid = _PIO4 - ((2.0 * s * r - (_PIO2_LO - 2.0 * c)) - (_PIO4 - 2.0 * wh))
    big = near_one if ax >= 0.975 else mid
    return x + x * r if small else math.copysign(big, x)


@njit(**JIT_INLINE)
def sgn(s):
    """sgn(s) in {-1, 0, 1} (numpy's sign)."""
    return 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)
