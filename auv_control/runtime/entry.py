"""Console entry points of the nodes: quiet SIGINT/SIGTERM from the first instruction.

A node module imports rclpy, numpy and numba before its ``main`` runs, which takes seconds;
a signal in that time would end the process with a KeyboardInterrupt traceback (SIGINT) or
without closing anything (SIGTERM). The entry points here install :mod:`auv_control.runtime.stop`'s
handlers first, with nothing but the standard library imported, then import the node and
run it.

    python -m auv_control.runtime.entry controller --ros-args -p controller_type:=iagsta

The lab's executables (simulator, disturbance) have theirs in `auv_sim.entry`, built with
`make_entry`.
"""
from __future__ import annotations

import importlib
import sys

from auv_control.runtime.stop import STOP

#: the vehicle's executable -> module whose ``main(args)`` runs it
EXECUTABLES = {
    'trajectory': 'auv_control.nodes.trajectory',
    'controller': 'auv_control.nodes.controller',
    'allocator': 'auv_control.nodes.allocator',
    'recorder': 'auv_control.nodes.recorder',
    'replay': 'auv_control.nodes.replay',
    'viewer': 'auv_control.nodes.viewer',
}


def hide_unused_coverage() -> None:
    """In a process that does not measure coverage (the package not imported yet: coverage's
    own start-up, its .pth with COVERAGE_PROCESS_START, imports it first), make ``import
    coverage`` fail. numba imports coverage, when it is installed, only to report the lines
    it compiles to a running measurement (numba.misc.coverage_support); that import was
    0.04 CPU s of every node process (the controller module's import, 5 runs alternating,
    medians 0.83 and 0.87 CPU s). test_entry checks that numba then sees no coverage."""
    if 'coverage' not in sys.modules:
        sys.modules['coverage'] = None  # type: ignore[assignment]  # Python's mark of a blocked import


def run_module(module_name: str, args: list[str] | None = None) -> int:
    """Install the signal handlers, import the node module and run its ``main(args)``
    (``args`` default: sys.argv)."""
    STOP.install()
    hide_unused_coverage()
    try:
        module = importlib.import_module(module_name)
    except BaseException:
        if STOP.requested:  # the signal's SystemExit, wrapped by an extension module's init
            return 0
        raise
    try:
        code = module.main(args)
    except SystemExit:
        if not STOP.requested:  # the program's own exit
            raise
        # the signal's, out of a main that is not run_node's (replay): its finally blocks have
        # closed what it opened; no finalisation beside the middleware's threads (stop)
        STOP.leave(0)
    return STOP.finish(code)  # the node ran and closed: no interpreter finalisation


def run(executable: str, args: list[str] | None = None) -> int:
    """Run one node executable (see EXECUTABLES) with ``args`` (default: sys.argv)."""
    return run_module(EXECUTABLES[executable], args)


def make_entry(executable: str, module_name: str):
    """The console entry point ``executable`` running ``module_name``'s main."""
    def main() -> int:
        return run_module(module_name)
    main.__name__ = main.__qualname__ = executable
    main.__doc__ = f'Entry point ``{executable}`` ({module_name}.main).'
    return main


def command_line(executables: dict[str, str], prog: str) -> int:
    """``python -m PROG EXECUTABLE [args]``: run one of ``executables`` with the rest of argv."""
    if len(sys.argv) < 2 or sys.argv[1] not in executables:
        print(f'usage: python -m {prog} {{{",".join(executables)}}} [args]', file=sys.stderr)
        return 2
    name = sys.argv.pop(1)
    return run_module(executables[name])


trajectory = make_entry('trajectory', EXECUTABLES['trajectory'])
controller = make_entry('controller', EXECUTABLES['controller'])
allocator = make_entry('allocator', EXECUTABLES['allocator'])
recorder = make_entry('recorder', EXECUTABLES['recorder'])
replay = make_entry('replay', EXECUTABLES['replay'])
viewer = make_entry('viewer', EXECUTABLES['viewer'])


if __name__ == '__main__':
    sys.exit(command_line(EXECUTABLES, 'auv_control.runtime.entry'))
