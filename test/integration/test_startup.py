"""A node's first moments and its compile, under SIGINT and SIGTERM.

* The node executables (scripts/, what `ros2 run` and `ros2 launch` start) block both signals
  before the interpreter imports anything, and `auv_control.runtime.stop` unblocks them once its
  handlers are in: a signal at any moment of the start-up ends the process with no traceback
  (a Python console-script wrapper printed `Fatal Python error: init_import_site` or a
  KeyboardInterrupt from its imports). The moments count from the launcher's first line
  (`_blocked`): before it, CPython's own SIGINT handler is already in and a SIGINT raises
  KeyboardInterrupt at the first instruction, a window no Python launcher can close.
* A signal while numba compiles ends the node at once (the compile would run on for tens of
  seconds), and every kernel finished by then stays in the cache: the next start loads it.
  numba's own cache log (NUMBA_DEBUG_CACHE) names the entries saved and loaded.
"""
from __future__ import annotations

import os
import selectors
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from harness import ROOT, ros_env

DOMAIN = 66
BAD = ('Traceback', 'Fatal Python error', 'KeyboardInterrupt')
MOMENTS = (0.0, 0.005, 0.01, 0.02, 0.04, 0.07, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.7, 1.0)  # s after the start
LIMIT = 60.0  # s: safety net only; the measured figures are printed


def _blocked(pid: int, limit: float = 10.0) -> None:
    """Wait until process ``pid`` has SIGINT blocked (the launcher's first line has run), it has
    ended, or ``limit`` s passed."""
    deadline = time.monotonic() + limit
    while time.monotonic() < deadline:
        try:
            status = Path(f'/proc/{pid}/status').read_text()
        except OSError:
            return
        mask = next((int(line.split()[1], 16) for line in status.splitlines() if line.startswith('SigBlk:')), 0)
        if mask & (1 << (signal.SIGINT - 1)):
            return
        time.sleep(0.0005)


def _launcher(exe: str) -> list[str]:
    """scripts/EXE as an install runs it (its `#!python -S` line names the install's Python)."""
    return [sys.executable, '-S', str(ROOT / 'scripts' / exe)]


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_signal_in_the_first_second_is_clean(sig, tmp_path):
    env = ros_env(DOMAIN)
    for moment in MOMENTS:
        for exe in ('controller', 'simulator'):
            log = tmp_path / f'{exe}-{moment}.log'
            with log.open('w') as out:
                proc = subprocess.Popen([*_launcher(exe), '--ros-args', '-p', 'scenario:=nominal'], env=env,
                                        cwd=tmp_path, stdout=out, stderr=subprocess.STDOUT)
                _blocked(proc.pid)
                time.sleep(moment)
                proc.send_signal(sig)
                code = proc.wait(timeout=LIMIT)
            text = log.read_text()
            assert not any(b in text for b in BAD), (exe, moment, text)
            assert code == 0 or (code == -sig and not text), (exe, moment, code, text)


def _lines(proc: subprocess.Popen, until, limit: float) -> list[str]:
    """Lines of ``proc``'s output until ``until(line)`` holds (that line included), the
    process ends, or ``limit`` wall s."""
    assert proc.stdout is not None
    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    out, deadline = [], time.monotonic() + limit
    while time.monotonic() < deadline:
        if not sel.select(timeout=0.2):
            if proc.poll() is not None:
                break
            continue
        line = proc.stdout.readline()
        if not line:
            break
        out.append(line)
        if until(line):
            break
    return out


def _entries(lines: list[str], what: str) -> set[str]:
    """The cache data files of numba's "[cache] data WHAT to|from 'PATH'" lines."""
    tag = f'[cache] data {what} '
    return {line.split(tag, 1)[1].split(' ', 1)[1].strip().strip("'") for line in lines if tag in line}


def _allocator(cache: Path, cwd: Path) -> subprocess.Popen:
    env = dict(ros_env(DOMAIN + 1), NUMBA_CACHE_DIR=str(cache), NUMBA_DEBUG_CACHE='1', PYTHONUNBUFFERED='1')
    return subprocess.Popen(_launcher('allocator'), env=env, cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)


def _stop(proc: subprocess.Popen, sig: int) -> tuple[float, str]:
    t0 = time.monotonic()
    proc.send_signal(sig)
    rest, _ = proc.communicate(timeout=LIMIT)
    return time.monotonic() - t0, rest


def test_signal_during_a_compile_ends_the_node_and_keeps_what_is_compiled(tmp_path):
    """SIGINT (Ctrl-C, and what `ros2 launch` sends first). SIGTERM takes the same handler and
    the same watcher thread (auv_control.runtime.stop), and test_signals sends it in every
    other trial; a second cold compile for it took 12-35 s of the suite."""
    sig = signal.SIGINT
    cache = tmp_path / 'numba'  # empty: the allocator compiles its kernels while it is built
    first = _allocator(cache, tmp_path)
    lines = _lines(first, lambda line: '[cache] data saved' in line, 600.0)
    saved = _entries(lines, 'saved')
    assert saved, ''.join(lines)  # one kernel is compiled and cached ...
    lines += _lines(first, lambda line: False, 1.0)  # ... and the next one is compiling
    assert first.poll() is None, ''.join(lines)
    took, rest = _stop(first, sig)
    lines.append(rest)
    saved |= _entries(lines, 'saved')
    print(f'{signal.Signals(sig).name} during the compile: exit after {took:.2f} s, {len(saved)} kernel(s) cached')
    text = ''.join(lines)
    assert first.returncode == 0, text
    assert not any(b in text for b in BAD), text
    assert 'stopped while compiling numba kernels' in text, text

    second = _allocator(cache, tmp_path)  # loads those, then compiles on from where the first stopped
    lines = _lines(second, lambda line: '[cache] data saved' in line or 'compiled' in line and 'kernel' in line,
                   600.0)
    _took, rest = _stop(second, sig)
    lines.append(rest)
    loaded = _entries(lines, 'loaded')
    assert saved <= loaded, (sorted(saved - loaded), ''.join(lines))
    assert not saved & _entries(lines, 'saved'), ''.join(lines)
    assert second.returncode == 0, ''.join(lines)


# a node whose construction takes a second, with a publisher and a subscription made before
# the signal lands; an atexit hook shows whether the interpreter's finalisation ran
BUILDING = """
import atexit, sys, time
from auv_control.runtime.stop import STOP
STOP.install()
from rclpy.node import Node
from std_msgs.msg import String
from auv_control.nodes.common import exit_node, run_node


class Probe(Node):
    def __init__(self):
        super().__init__('probe_building')
        self.create_publisher(String, 'probe', 10)
        self.create_subscription(String, 'probe', lambda m: None, 10)
        print('building', flush=True)
        time.sleep(1.0)
        print('built', flush=True)

    def close(self):
        print('closed', flush=True)


atexit.register(print, 'finalised', flush=True)
exit_node(run_node(Probe, [sys.argv[0]]))
"""


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_a_signal_while_the_node_is_built_closes_it_once_built_and_skips_the_finalisation(sig, tmp_path):
    """A SystemExit raised into the construction left half-built rclpy handles to the
    interpreter's finalisation, beside Fast DDS's threads: once in a few hundred signals of
    test_signals a node aborted there (`free(): double free detected`, exit -6)."""
    proc = subprocess.Popen([sys.executable, '-c', BUILDING], env=ros_env(DOMAIN), cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines = _lines(proc, lambda line: 'building' in line, LIMIT)
    _took, rest = _stop(proc, sig)
    out = ''.join(lines) + rest
    assert proc.returncode == 0, out
    assert 'built' in out.split() and 'closed' in out.split(), out  # built to the end, then closed
    assert 'finalised' not in out and not any(b in out for b in BAD), out


def test_a_signal_while_the_composed_nodes_are_built_ends_the_run_as_a_signal_does(tmp_path):
    """`bringup --compose` signalled after its first node is built, before the others are:
    the nodes are built, closed, and the run ends with the signal's exit code (130), as in its
    spin; a SystemExit into the construction had ended it with 0 through the interpreter's
    finalisation."""
    proc = subprocess.Popen([sys.executable, '-m', 'auv_sim.cli.bringup', '--scenario', 'nominal', '--duration', '2',
                             '--compose'], env=dict(ros_env(DOMAIN), PYTHONUNBUFFERED='1'), cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines = _lines(proc, lambda line: '[trajectory_generator]' in line, LIMIT)  # its constructor's last line
    _took, rest = _stop(proc, signal.SIGINT)
    out = ''.join(lines) + rest
    assert proc.returncode == 130, out
    assert 'finished:' not in out and not any(b in out for b in BAD), out


def test_launchers_are_the_installed_node_executables():
    """scripts/ holds one launcher per node executable setup.py installs, each the same text
    but for its name and entry module."""
    import ast
    tree = ast.parse((ROOT / 'setup.py').read_text())
    names = next(ast.literal_eval(n.value) for n in ast.walk(tree) if isinstance(n, ast.Assign)
                 and any(getattr(t, 'id', '') == 'NODE_EXECUTABLES' for t in n.targets))
    assert sorted(p.name for p in (ROOT / 'scripts').iterdir()) == sorted(names)
    template = (ROOT / 'scripts' / 'controller').read_text()
    for exe in names:
        text = (ROOT / 'scripts' / exe).read_text()
        module = 'auv_sim.entry' if exe in ('simulator', 'disturbance') else 'auv_control.runtime.entry'
        assert text.startswith('#!python -S\n') and os.access(ROOT / 'scripts' / exe, os.X_OK)
        assert text == template.replace('controller', exe).replace('auv_control.runtime.entry', module), exe
