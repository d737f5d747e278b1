"""SIGINT/SIGTERM handled by the process (standard library only: imported first).

rclpy's own handlers shut the context down from the signal, so callbacks still running
fail ("context is not valid", "publisher's context is invalid") with tracebacks. Here a
signal sets :attr:`Stop.requested`. While the executor spins, that is all it does (the spin
loop ends, nodes close while the context is valid, then the context is shut down). Before
(imports, node construction, kernel compilation) it also raises ``SystemExit(0)``; where
that cannot propagate (numba's compiler calls back into Python through ctypes, which
swallows it) the flag is still set and the spin loop never starts.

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
    from typing import Any


class Stop:
    """The process's stop request; one instance, :data:`STOP`."""

    def __init__(self) -> None:
        self.requested = False
        self.spinning = False
        self.defer = False  # True: before the spin a signal only sets the flag (the recorder)
        self.interrupted = False  # a signal raised SystemExit into the start-up
        self.executor: Any = None

    def install(self) -> None:
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._on_signal)
        sys.unraisablehook = _quiet_unraisable
        faulthandler.register(signal.SIGUSR1, all_threads=True)  # `kill -USR1`: where is it stuck?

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

    def leave(self, code: int) -> None:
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

    def _on_signal(self, _signum: int, _frame: Any) -> None:
        self.requested = True
        if not (self.spinning or self.defer):
            self.interrupted = True
            raise SystemExit(0)  # nothing to close yet
        if self.executor is not None:
            self.executor.wake()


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
