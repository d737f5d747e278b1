"""Kernels of a node loaded while it is built, not at its first message.

A numba kernel is loaded from the on-disk cache (or compiled, after an install or a kernel
edit) at its first call. The first one a process loads also builds numba's CPU target
(0.4-0.5 s of CPU). Called from a message callback, that time lies between the
simulator's first step and the node's first answer. Every node calls `load_kernels` at the
end of its constructor instead,
with a function that calls its per-message kernels once on made-up inputs (results
discarded, no state changed): the controller, the disturbance node, the allocator, and the
simulator both step 0's kernels and a step's. Its endpoints are created by then, so discovery
runs in the middleware's threads while the kernels load, and the node reports on the start-up
handshake only after its kernels are loaded (`auv_control.nodes.match_report`): a node that
compiles (after a kernel edit, or into an install whose cache `colcon build` could not fill)
holds step 0 until it is done, and no watchdog downstream sees a compile as a partner gone
silent. `track_compiles` lets a signal during a compile end the process at once
(`auv_control.runtime.stop`).

A node that compiles says so (`CompileReport`, around the node's construction in
`auv_control.nodes.common.run_node` and around each `load_kernels` outside it): at the first
compile one stderr line naming the node and the kernel group (instead of
`auv_control.runtime.jit.CompileReporter`'s line), and when done one log line with the number of
kernels compiled, the seconds taken and the compile seconds per kernel group
(`auv_control.runtime.warmup.kernel_group`). A node loading from a warm cache prints nothing.
"""
from __future__ import annotations

import sys
import time
from typing import Any, Callable

_ACTIVE: list[CompileReport] = []  # the report open in this process, if any


class CompileReport:
    """Context manager: the compile lines of what runs inside it (see the module docstring).
    ``name`` is the node's name in the first line (its logger is given to `done`), ``group``
    the kernels (a `load_kernels` inside names its own). Nothing happens in a process without
    numba, or inside another report."""

    def __init__(self, name: str, group: str) -> None:
        self.name, self.group = name, group
        self.compiled: list[tuple[str, float]] = []
        self.said = False  # the first line is out
        self.took = 0.0
        self._listener: Any = None

    def __enter__(self) -> CompileReport:
        if _ACTIVE or 'numba' not in sys.modules:  # nested, or nothing here can compile
            return self
        from numba.core import event

        from auv_control.runtime.jit import compile_log
        report = self

        class Announce(event.Listener):
            def on_start(self, ev) -> None:
                if report.announce and not report.said:
                    report.said = True
                    f = ev.data['dispatcher'].py_func
                    print(f'[{report.name}] compiling numba kernels of {report.group} ({f.__module__}.'
                          f'{f.__qualname__} first; once per install or kernel edit, cached after) ...',
                          file=sys.stderr, flush=True)

            def on_end(self, ev) -> None:
                pass

        self.announce, compile_log.announce = compile_log.announce, False  # this report's line instead
        self._n0, self._t0 = len(compile_log.log), time.perf_counter()
        self._listener = event.install_listener('numba:compile', Announce())
        self._listener.__enter__()
        _ACTIVE.append(self)
        return self

    def __exit__(self, *exc) -> None:
        if self._listener is None:
            return
        from auv_control.runtime.jit import compile_log
        self._listener.__exit__(*exc)
        _ACTIVE.remove(self)
        compile_log.announce = self.announce
        self.took = time.perf_counter() - self._t0
        self.compiled = compile_log.log[self._n0:]

    def done(self, logger) -> None:
        """One log line when something compiled."""
        if not self.compiled:
            return
        from auv_control.runtime.warmup import kernel_group
        per: dict[str, float] = {}
        for name, sec in self.compiled:
            per[kernel_group(name)] = per.get(kernel_group(name), 0.0) + sec
        parts = ', '.join(f'{g} {sec:.1f} s' for g, sec in sorted(per.items(), key=lambda kv: -kv[1]))
        logger.info(f'compiled {len(self.compiled)} numba kernel(s) of {self.group} in {self.took:.1f} s '
                    f'({parts}; once per install or kernel edit, cached for the next start)')


def track_compiles() -> None:
    """Count the numba compiles in progress in `auv_control.runtime.stop.STOP.compiling` (once per
    process; nothing without numba)."""
    if 'numba' not in sys.modules or getattr(track_compiles, 'done', False):
        return
    from numba.core import event

    from auv_control.runtime.stop import STOP

    class Count(event.Listener):
        def on_start(self, ev) -> None:
            STOP.compiling += 1
            if STOP.requested:  # signalled inside `STOP.hold` before this compile began
                STOP._exit_if_compiling()

        def on_end(self, ev) -> None:
            STOP.compiling -= 1

    event.register('numba:compile', Count())
    track_compiles.done = True  # type: ignore[attr-defined]


def load_kernels(node, group: str, warm: Callable[[], object]) -> None:
    """Run ``warm()`` (calls of the node's kernels) now. ``group`` names the kernels in the
    compile lines (e.g. 'the controller step'); inside the construction's report it names
    them there."""
    from auv_control.runtime.stop import STOP
    if _ACTIVE:
        if not _ACTIVE[-1].said:
            _ACTIVE[-1].name, _ACTIVE[-1].group = node.get_name(), group
        with STOP.hold():  # a signal: SystemExit after the calls, not inside numba's C helpers
            warm()
        return
    with CompileReport(node.get_name(), group) as report, STOP.hold():
        warm()
    report.done(node.get_logger())
