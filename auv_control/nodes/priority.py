"""Real-time scheduling of a node process: every thread on SCHED_FIFO.

On two shared cores the sensor-to-thrust chain (simulator, controller, allocator) waits behind
the other processes that wake at every tick; on the first-in-first-out policy a woken chain
thread runs at once (docs/runtime.md, "Real-time priority"; docs/performance.md, real-time latency).
As ros2_control's controller manager does, the nodes of the chain take a ``thread_priority``
parameter (0: the normal scheduler); `bringup --mode realtime` sets it (``--rt-priority``).

The policy is set on every thread of the process, the middleware's receive and event threads
included (they exist once the node is built), so threads created later inherit it. It needs
CAP_SYS_NICE or an rtprio limit (``ulimit -r``); without them the node logs so and runs on the
normal scheduler. Linux only: elsewhere the same log line.
"""
from __future__ import annotations

import os
from pathlib import Path

PARAMETER = 'thread_priority'


def process_threads() -> list[int]:
    """The thread ids of this process."""
    return sorted(int(t) for t in os.listdir('/proc/self/task'))


def set_fifo(priority: int, tids: list[int] | None = None) -> str:
    """Every thread of this process (or those of `tids`) on SCHED_FIFO at `priority` (1-99);
    '' when done, else why not (the threads then keep their policy)."""
    if not 1 <= priority <= 99:
        raise ValueError(f'SCHED_FIFO priority {priority} outside 1..99')
    if not hasattr(os, 'sched_setscheduler') or not Path('/proc/self/task').is_dir():
        return 'SCHED_FIFO needs Linux'
    param = os.sched_param(priority)
    done: list[int] = []
    for tid in process_threads() if tids is None else tids:
        try:
            os.sched_setscheduler(tid, os.SCHED_FIFO, param)
            done.append(tid)
        except ProcessLookupError:  # the thread has ended meanwhile
            continue
        except PermissionError:
            for t in done:  # all or none: no half real-time process
                try:
                    os.sched_setscheduler(t, os.SCHED_OTHER, os.sched_param(0))
                except OSError:
                    pass
            return 'not permitted (needs CAP_SYS_NICE or an rtprio limit, ulimit -r)'
    return ''


def apply(*nodes) -> None:
    """The highest ``thread_priority`` of `nodes` (those that declare one and set it > 0) on
    every thread of their process: one node per process, or a composed suite's (`bringup
    --compose`), which the chain's priority covers as a whole. One log line per such node."""
    asking = [(int(n.get_parameter(PARAMETER).value), n) for n in nodes if n.has_parameter(PARAMETER)]
    asking = [(p, n) for p, n in asking if p > 0]
    if not asking:
        return
    priority = max(p for p, _ in asking)
    why = set_fifo(priority)
    for p, node in asking:
        log = node.get_logger()
        if why:
            log.info(f'{PARAMETER} {p}: {why}; running on the normal scheduler')
        else:
            log.info(f'threads on SCHED_FIFO, priority {priority} ({PARAMETER})')
