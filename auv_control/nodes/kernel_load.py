"""Kernels of a node loaded while it is built (issue 12.3), not at its first message.

A numba kernel is loaded from the on-disk cache (or compiled, after an install or a kernel
edit) at its first call. The first one a process loads also builds numba's CPU target
(0.4-0.5 s of CPU). Called from a message callback, that time lies between the
simulator's first step and the node's first answer. A node calls `load_kernels` at the end
of its constructor instead, with a function that calls its per-message kernels once on
made-up inputs (results discarded, no state changed). Its endpoints are created by then, so
discovery and the simulator's start-up handshake run in the middleware's threads while the
kernels load.

A node that compiles says so: at its first compile it prints one line naming the group
(instead of `auv_control.jit.CompileReporter`'s line), and when the group is ready it logs
one line with the number of kernels compiled, the seconds taken and the compile seconds
per kernel group (`auv_control.warmup.kernel_group`). A node loading from a
warm cache prints nothing.
"""
from __future__ import annotations

import sys
import time
from typing import Callable

from rclpy.node import Node


def load_kernels(node: Node, group: str, warm: Callable[[], object]) -> float:
    """Run ``warm()`` (calls of the node's kernels) now; wall seconds taken. ``group`` names
    the kernels in the compile lines (e.g. 'the controller step')."""
    from numba.core import event  # numba: only nodes that run kernels call this

    from auv_control.jit import compile_log

    class Announce(event.Listener):
        said = False

        def on_start(self, ev) -> None:
            if announce and not self.said:
                self.said = True
                f = ev.data['dispatcher'].py_func
                print(f'[{node.get_name()}] compiling numba kernels of {group} ({f.__module__}.{f.__qualname__} '
                      'first; once per install or kernel edit, cached after) ...', file=sys.stderr, flush=True)

        def on_end(self, ev) -> None:
            pass

    n0 = len(compile_log.log)
    announce = compile_log.announce
    t0 = time.perf_counter()
    compile_log.announce = False  # this group's line instead
    try:
        with event.install_listener('numba:compile', Announce()):
            warm()
    finally:
        compile_log.announce = announce
    took = time.perf_counter() - t0
    compiled = compile_log.log[n0:]
    if compiled:
        from auv_control.warmup import kernel_group
        per: dict[str, float] = {}
        for name, sec in compiled:
            per[kernel_group(name)] = per.get(kernel_group(name), 0.0) + sec
        parts = ', '.join(f'{g} {sec:.1f} s' for g, sec in sorted(per.items(), key=lambda kv: -kv[1]))
        node.get_logger().info(f'compiled {len(compiled)} numba kernel(s) of {group} in {took:.1f} s ({parts}; '
                               'once per install or kernel edit, cached for the next start)')
    return took
