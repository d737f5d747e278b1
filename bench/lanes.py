"""Lane indexing: ns per call of a lane kernel that reads two rows of a lane array (13 L) and
writes one (L), for four ways to index a lane: flat (x[c * L + j]), numba's reshape, as_strided
(a layout-'A' view) and `auv_control.runtime.lanes.lane_rows`, at L = 1 (the nodes) and 16 (a
batch tile). Usage: .venv/bin/python bench/lanes.py [--json out.json]
"""
from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np
from numba import njit

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import parser, report  # noqa: E402

from auv_control.runtime.lanes import lane_rows  # noqa: E402


@njit(inline='always')
def _flat(x, out, L):
    for j in range(L):
        out[j] = x[3 * L + j] + x[5 * L + j]


@njit(inline='always')
def _reshape(x, out, L):
    X, Y = x.reshape(13, L), out.reshape(1, L)
    for j in range(L):
        Y[0, j] = X[3, j] + X[5, j]


@njit(inline='always')
def _as_strided(x, out, L):
    X = np.lib.stride_tricks.as_strided(x, (13, L), (8 * L, 8))
    Y = np.lib.stride_tricks.as_strided(out, (1, L), (8 * L, 8))
    for j in range(L):
        Y[0, j] = X[3, j] + X[5, j]


@njit(inline='always')
def _lane_rows(x, out, L):
    X, Y = lane_rows(x, 13, L), lane_rows(out, 1, L)
    for j in range(L):
        Y[0, j] = X[3, j] + X[5, j]


def _loop(kernel):
    @njit  # not cached: a cache here would not see edits of the kernels it calls
    def loop(n, x, out, L):
        s = 0.0
        for _ in range(n):
            kernel(x, out, L)
            s += out[0]
            x[0] = s   # a dependence between calls: the loop cannot be hoisted
        return s
    return loop


def main() -> None:
    args = parser(__doc__).parse_args()
    loops = {name: _loop(k) for name, k in
             (('flat', _flat), ('reshape', _reshape), ('as_strided', _as_strided), ('lane_rows', _lane_rows))}
    n, repeat = 200_000, 30
    figs = {}
    for L in (1, 16):
        x, out = np.ones(13 * L), np.zeros(L)
        for f in loops.values():
            f(10, x, out, L)
        ns = {name: np.empty(repeat) for name in loops}
        for i in range(repeat):  # interleaved
            for name, f in loops.items():
                t0 = time.perf_counter()
                f(n, x, out, L)
                ns[name][i] = (time.perf_counter() - t0) / n * 1e9
        for name, v in ns.items():
            figs[f'lane kernel L={L}, {name} (ns)'] = {'median': float(np.median(v)), 'min': float(v.min())}
    print(f'load average {" ".join(f"{x:.2f}" for x in os.getloadavg())}')
    report(figs, args.json)


if __name__ == '__main__':
    main()
