"""SIGINT/SIGTERM handled by the process (standard library only: imported first).

rclpy's own handlers shut the context down from the signal, so callbacks still running
fail ("context is not valid", "publisher's context is invalid") with tracebacks. Here a
signal sets :attr:`Stop.requested`. While the executor spins, that is all it does (the spin
loop ends, nodes close while the context is valid, then the context is shut down). Before
(the imports) it also raises ``SystemExit(0)``; inside :meth:`Stop.hold` (rcl's start and the
node's construction: `auv_control.nodes.common.run_node`) the SystemExit comes at the hold's
end, so the node is built and then closed; where it cannot propagate (numba's compiler calls
back into Python through ctypes, which swallows it) the flag is still set and the spin loop
never starts.

A signal while numba compiles ends the process at once (``os._exit(0)``): a compile runs
for seconds in LLVM (C, where no Python handler runs) and in numba's compiler (which may
swallow the SystemExit), and each kernel it has finished is already in the on-disk cache
(written to a temporary file, then renamed), so the next start compiles only the rest.
`auv_control.nodes.kernel_load.track_compiles` counts the compiles in :attr:`Stop.compiling`;
the C-level handler also writes the signal to a pipe that a watcher thread reads, so the
exit does not wait for the main thread to leave LLVM. The recorder (``defer``) is exempt.

Signals blocked by the process that started this one (the node executables' launchers,
``scripts/``; `bringup`) are unblocked once the handlers are installed: one that came in the
meantime is handled then.

Once the nodes are closed (files written), the rest of the teardown (executor, rcl context,
the middleware's destructors in the interpreter's finalisation) is bounded: a watchdog
thread in C (faulthandler) dumps the stacks and ends the process with exit code 1 if it
takes longer than :data:`TEARDOWN_LIMIT`, and the entry points leave with ``os._exit``
instead of running the finalisation, where a Fast DDS participant can block.
"""
from __future__ import annotations

import faulthandler
import os
import signal
import sys

TEARDOWN_LIMIT = 10.0  # s (wall) from the nodes' clean close to the process's exit
TYPE_CHECKING = False  # typing is not imported at run time: a signal may come during the imports
if TYPE_CHECKING:
    from typing import Any, NoReturn


class Stop:
    """The process's stop request; one instance, :data:`STOP`."""

    def __init__(self) -> None:
        self.requested = False
        self.spinning = False
        self.defer = False  # True: before the spin a signal only sets the flag (the recorder)
        self.interrupted = False  # a signal raised SystemExit into the start-up
        self.executor: Any = None
        self.compiling = 0  # numba compiles in progress (kernel_load.track_compiles)
        self.holding = 0  # inside `hold`: a signal sets the flag, SystemExit at the hold's end
        self._watching = False

    def install(self) -> None:
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._on_signal)
        sys.unraisablehook = _quiet_unraisable
        faulthandler.register(signal.SIGUSR1, all_threads=True)  # `kill -USR1`: where is it stuck?
        self._watch_signals()
        signal.pthread_sigmask(signal.SIG_UNBLOCK, (signal.SIGINT, signal.SIGTERM))  # a pending one: now

    def _watch_signals(self) -> None:
        """The watcher thread of a signal during a compile (module docstring)."""
        if self._watching:
            return
        import threading
        r, w = os.pipe()
        os.set_blocking(w, False)
        signal.set_wakeup_fd(w, warn_on_full_buffer=False)
        self._watching = True

        def watch() -> None:
            while os.read(r, 64):
                self._exit_if_compiling()
        threading.Thread(target=watch, name='stop-watch', daemon=True).start()

    def _exit_if_compiling(self) -> None:
        if self.compiling and not self.defer:
            print(f'[{os.path.basename(sys.argv[0]) or "python"}] stopped while compiling numba kernels '
                  '(those finished are cached)', file=sys.stderr)
            self.leave(0)

    def closing(self) -> None:
        """The process is past its clean stop and about to exit: further signals are ignored.
        Python's finalisation resets a signal with a Python handler to its default action
        (SIGTERM: die, exit -15) but keeps an ignored one ignored, so a signal during the
        interpreter's last milliseconds cannot turn a clean exit into a kill."""
        self.requested = True
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)

    def teardown(self) -> None:
        """The nodes are closed; what is left must finish within TEARDOWN_LIMIT or the
        process ends with its stacks on stderr and exit code 1."""
        faulthandler.dump_traceback_later(TEARDOWN_LIMIT, exit=True)

    def leave(self, code: int) -> NoReturn:
        """Exit with ``code`` at once (the nodes are closed, the context is shut down):
        stdio flushed, the interpreter's finalisation skipped."""
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):
                pass
        os._exit(code)

    def finish(self, code: int) -> int:
        """A node process's end: `leave` at once if its node ran and closed (run_node), else
        return ``code`` (a configuration error, a signal before the spin)."""
        if self.spinning:
            self.leave(code)
        return code

    def hold(self) -> Hold:
        """Context manager around what a SystemExit must not interrupt before the spin: rcl's
        start and the node's construction (`run_node`), calls of compiled kernels
        (`load_kernels`). A signal there sets the flag (a compile still ends at once) and the
        ``SystemExit(0)`` comes at the end of the outermost block. numba's BLAS and LAPACK
        helpers import scipy's wrappers from C at their first call, and a SystemExit raised
        into that import aborted the process ("Fatal Python error: BLAS wrapper returned with
        an error")."""
        return Hold(self)

    def _on_signal(self, _signum: int, _frame: Any) -> None:
        self.requested = True
        self._exit_if_compiling()
        if self.holding:
            return
        if not (self.spinning or self.defer):
            self.interrupted = True
            raise SystemExit(0)  # nothing to close yet
        if self.executor is not None:
            self.executor.wake()


class Hold:
    """`Stop.hold`'s context manager."""

    def __init__(self, stop: Stop) -> None:
        self.stop = stop

    def __enter__(self) -> None:
        self.stop.holding += 1

    def __exit__(self, *exc: Any) -> None:
        self.stop.holding -= 1
        if not self.stop.holding and self.stop.requested and not (self.stop.spinning or self.stop.defer):
            self.stop.interrupted = True
            raise SystemExit(0)


def _quiet_unraisable(info: Any) -> None:
    """Expected, so not reported: a SystemExit from the handler above inside a ctypes
    callback; and, once that SystemExit has interrupted the start-up, the AttributeError of a
    `__del__` whose object it interrupted in `__init__` (rclpy's RcutilsLogger, for one)."""
    if isinstance(info.exc_value, SystemExit):
        return
    if STOP.interrupted and isinstance(info.exc_value, AttributeError) \
            and getattr(info.object, '__name__', '') == '__del__':
        return
    sys.__unraisablehook__(info)


STOP = Stop()
