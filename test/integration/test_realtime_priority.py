"""Real-time priority over the real graph: `bringup --mode realtime --rt-priority P` puts every
thread of the simulator, controller and allocator processes on SCHED_FIFO at P (where the
process may: root or an rtprio limit), each says so in its log, and no other node changes its
scheduler (auv_control.nodes.priority). Without the right, the same three say so and every
thread keeps the normal scheduler. A composed real-time run puts its one process on the chain's
priority.

Domain 79. One real-time run, stopped once its nodes run; one composed run of 3 s.
"""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from harness import start_bringup, stop_bringup

CHAIN = ('simulator', 'controller', 'allocator')
pytestmark = pytest.mark.skipif(not sys.platform.startswith('linux'), reason='SCHED_FIFO: Linux')


def _permitted(prio: int) -> bool:
    probe = f'import os; os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param({prio}))'
    return subprocess.run([sys.executable, '-c', probe], capture_output=True).returncode == 0


def _nodes(bringup_pid: int) -> dict[str, int]:
    """executable -> pid of bringup's node processes (`python -m auv_sim.entry EXE`)."""
    out = {}
    for pid in Path(f'/proc/{bringup_pid}/task/{bringup_pid}/children').read_text().split():
        argv = Path(f'/proc/{pid}/cmdline').read_bytes().split(b'\0')
        if b'auv_sim.entry' in argv:
            out[argv[argv.index(b'auv_sim.entry') + 1].decode()] = int(pid)
    return out


def _policies(pid: int) -> set[tuple[int, int]]:
    """(policy, priority) of every thread of `pid`."""
    return {(os.sched_getscheduler(int(t)), os.sched_getparam(int(t)).sched_priority)
            for t in os.listdir(f'/proc/{pid}/task')}


def test_realtime_bringup_puts_the_chain_alone_on_sched_fifo(tmp_path):
    prio = 17
    proc = start_bringup('--scenario', 'nominal', '--mode', 'realtime', '--duration', '600.0', '--rt-priority',
                         str(prio), domain_id=79, log_dir=tmp_path)
    lines: dict[str, str] = {}
    try:
        deadline = time.monotonic() + 240.0  # wall: node start-up (a cold cache compiles)
        while len(lines) < len(CHAIN) and time.monotonic() < deadline and proc.poll() is None:
            for exe in CHAIN:
                log = tmp_path / f'{exe}.log'
                text = log.read_text() if log.exists() else ''
                found = [ln for ln in text.splitlines() if 'SCHED_FIFO' in ln or 'thread_priority' in ln]
                if found:
                    lines[exe] = found[0]
            time.sleep(0.2)
        assert proc.poll() is None, proc.communicate()
        assert set(lines) == set(CHAIN), lines
        nodes = _nodes(proc.pid)
        assert set(CHAIN) | {'trajectory'} <= set(nodes), nodes
        policies = {exe: _policies(pid) for exe, pid in nodes.items()}
    finally:
        stop_bringup(proc)
    if _permitted(prio):
        for exe in CHAIN:
            assert f'threads on SCHED_FIFO, priority {prio}' in lines[exe]
            assert policies[exe] == {(os.SCHED_FIFO, prio)}, exe
    else:
        for exe in CHAIN:
            assert 'not permitted' in lines[exe] and 'normal scheduler' in lines[exe]
            assert policies[exe] == {(os.SCHED_OTHER, 0)}, exe
    for exe in set(nodes) - set(CHAIN):
        assert {p for p, _ in policies[exe]} == {os.SCHED_OTHER}, exe


def test_a_composed_realtime_run_puts_its_process_on_the_chains_priority(tmp_path):
    prio = 17
    proc = start_bringup('--compose', '--scenario', 'nominal', '--mode', 'realtime', '--duration', '3.0',
                         '--rt-priority', str(prio), domain_id=79, log_dir=tmp_path)
    samples = []
    try:
        while proc.poll() is None:
            try:
                samples.append(_policies(proc.pid))
            except (FileNotFoundError, ProcessLookupError):  # a thread (or the process) ended meanwhile
                pass
            time.sleep(0.1)
        _out, err = proc.communicate(timeout=60)
    finally:
        stop_bringup(proc)
    assert proc.returncode == 0, err[-2000:]
    if _permitted(prio):
        assert err.count(f'threads on SCHED_FIFO, priority {prio}') == len(CHAIN), err[-2000:]
        assert {(os.SCHED_FIFO, prio)} in samples
    else:
        assert err.count('not permitted') == len(CHAIN), err[-2000:]
        assert all({p for p, _ in s} == {os.SCHED_OTHER} for s in samples)
