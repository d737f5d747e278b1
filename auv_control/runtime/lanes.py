"""The rows of a lane array, as a 2-D view: how the lane kernels of both packages index lanes.

The batch core keeps L vehicles side by side: component c of vehicle j is element c * L + j of
a flat, contiguous "lane array" (structure of arrays). ``lane_rows(a, n, L)[c, j]`` is that
element, with no index arithmetic at the call site.

The view costs what flat indexing costs: its shape and strides are set in the generated code,
where LLVM sees them (C-contiguous, unit stride along j: SIMD loads and stores). numba's own
``a.reshape(n, L)`` calls a C helper on every use, 0.1-0.3 us a call where the lane loop takes
a few ns (bench/lanes.py, docs/performance.md); ``as_strided`` is cheap too but gives a
layout-'A' array. The intrinsic builds the view with numba's array model (`make_array`,
`populate_array`, as numba's reshape does; numba is pinned, test_lanes checks the view).
Imports only `runtime.jit`, so any module may use it.
"""
from __future__ import annotations

from numba import njit
from numba.core import types
from numba.core.imputils import impl_ret_borrowed
from numba.extending import intrinsic
from numba.np.arrayobj import make_array, populate_array

from auv_control.runtime.jit import JIT_CALLED  # numba set-up first


@intrinsic
def _rows_view(typingctx, a, n, L):
    """(n, L) C-contiguous view of the data of the C-contiguous 1-D array a (no size check)."""
    if not (isinstance(a, types.Array) and a.ndim == 1 and a.layout == 'C'
            and isinstance(n, types.Integer) and isinstance(L, types.Integer)):
        return None
    view = a.copy(ndim=2, layout='C')

    def codegen(context, builder, sig, args):
        ary = make_array(sig.args[0])(context, builder, args[0])
        rows = context.cast(builder, args[1], sig.args[1], types.intp)
        lanes = context.cast(builder, args[2], sig.args[2], types.intp)
        out = make_array(view)(context, builder)
        strides = [builder.mul(lanes, ary.itemsize), ary.itemsize]
        populate_array(out, data=ary.data, shape=[rows, lanes], strides=strides, itemsize=ary.itemsize,
                       meminfo=ary.meminfo, parent=ary.parent)
        return impl_ret_borrowed(context, builder, view, out._getvalue())

    return view(a, n, L), codegen


@njit(**JIT_CALLED)
def lane_rows(a, n, L):
    """The first n L elements of the C-contiguous 1-D lane array a as its n rows (n, L), a view:
    ``lane_rows(a, n, L)[c, j]`` is a[c * L + j]."""
    if n * L > a.shape[0]:
        raise ValueError('lane_rows: the lane array has fewer than n L elements')
    return _rows_view(a, n, L)  # type: ignore[call-arg]  # numba passes the typing context
