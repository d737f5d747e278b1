"""auv_control.nodes.priority: every thread of a process on SCHED_FIFO, or none of them."""
from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys

import pytest

from auv_control.nodes import priority

#: a process with a second thread that sets SCHED_FIFO 11 and prints (result, [(policy, prio) per thread])
CHILD = """
import os, threading
from auv_control.nodes.priority import process_threads, set_fifo
ready, done = threading.Event(), threading.Event()
t = threading.Thread(target=lambda: (ready.set(), done.wait())); t.start(); ready.wait()
why = set_fifo(11)
print(repr((why, [(os.sched_getscheduler(i), os.sched_getparam(i).sched_priority) for i in process_threads()])))
done.set(); t.join()
"""


def _permitted() -> bool:
    probe = 'import os; os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(11))'
    return subprocess.run([sys.executable, '-c', probe], capture_output=True).returncode == 0


@pytest.mark.skipif(not sys.platform.startswith('linux'), reason='SCHED_FIFO: Linux')
def test_set_fifo_puts_every_thread_on_sched_fifo_or_says_why_and_changes_none():
    out = subprocess.run([sys.executable, '-c', CHILD], capture_output=True, text=True, check=True,
                         env=dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path)))
    why, threads = ast.literal_eval(out.stdout)
    assert len(threads) >= 2
    if _permitted():
        assert why == '' and threads == [(os.SCHED_FIFO, 11)] * len(threads)
    else:
        assert 'not permitted' in why and all(p == os.SCHED_OTHER for p, _ in threads)


ROOT_WITHOUT_SETPRIV = os.geteuid() == 0 and shutil.which('setpriv') is None


@pytest.mark.skipif(not sys.platform.startswith('linux') or ROOT_WITHOUT_SETPRIV,
                    reason="SCHED_FIFO: Linux; as root, util-linux's setpriv drops CAP_SYS_NICE")
def test_without_the_right_set_fifo_says_why_and_every_thread_keeps_the_normal_scheduler():
    no_rtprio = 'import resource; resource.setrlimit(resource.RLIMIT_RTPRIO, (0, 0))\n'
    drop = ['setpriv', '--bounding-set=-sys_nice'] if os.geteuid() == 0 else []  # root: no CAP_SYS_NICE
    cmd = [*drop, sys.executable, '-c', no_rtprio + CHILD]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True,
                         env=dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path)))
    why, threads = ast.literal_eval(out.stdout)
    assert 'not permitted' in why and threads == [(os.SCHED_OTHER, 0)] * len(threads)


@pytest.mark.parametrize('value', [0, 100, -5])
def test_a_priority_outside_1_99_is_an_error(value):
    with pytest.raises(ValueError, match='outside 1..99'):
        priority.set_fifo(value)


#: three fake nodes (priorities 7, 0 and 13, and one without the parameter) given to `apply`
#: at once, as a composed suite does; prints ([(policy, prio) per thread], log lines)
COMPOSED = """
import os
from auv_control.nodes.priority import apply, process_threads
lines = []
class Log:
    def info(self, text): lines.append(text)
class Node:
    def __init__(self, prio): self.prio = prio
    def has_parameter(self, name): return self.prio is not None
    def get_parameter(self, name): return type('P', (), {'value': self.prio})()
    def get_logger(self): return Log()
apply(Node(7), Node(0), Node(None), Node(13))
print(repr(([(os.sched_getscheduler(i), os.sched_getparam(i).sched_priority) for i in process_threads()], lines)))
"""


@pytest.mark.skipif(not sys.platform.startswith('linux'), reason='SCHED_FIFO: Linux')
def test_nodes_of_one_process_get_their_highest_priority_and_each_asking_node_logs_once():
    out = subprocess.run([sys.executable, '-c', COMPOSED], capture_output=True, text=True, check=True,
                         env=dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path)))
    threads, lines = ast.literal_eval(out.stdout)
    assert len(lines) == 2  # the nodes asking for a priority > 0
    if _permitted():
        assert threads == [(os.SCHED_FIFO, 13)] * len(threads)
        assert lines == ['threads on SCHED_FIFO, priority 13 (thread_priority)'] * 2
    else:
        assert all(p == os.SCHED_OTHER for p, _ in threads)
        assert all('not permitted' in ln for ln in lines)
