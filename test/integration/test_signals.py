"""SIGINT / SIGTERM at random moments: every node of the suite exits 0
with no traceback, whatever it was doing (importing, compiling, waiting for the graph,
stepping, finished), and the recorder leaves a complete bag.

The nodes are started as `ros2 launch` starts them: one process per node, all in one
process group, and the signal goes to the whole group at once. The moments are drawn from
the time a first, unsignalled run takes to finish on this machine, so a slow machine moves
them, not the phases they cover. A moment that falls before every process has reached its
entry point (the interpreter's own start-up, runpy importing the package: under heavy load
up to a second, and no program can handle a signal there) is held until they have.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
import yaml
from harness import ROOT, ros_env

DOMAINS = (92, 93)  # two trials at a time (test_viewer owns 90-91)
BRINGUP_DOMAIN = 97
#: the first, unsignalled run, then one trial in each tenth of 0 .. 1.1 times its length
#: (STRATA), at a random moment within it: every phase is hit at a tenth's resolution. The 19
#: uniform draws over the whole window this replaced left each tenth empty with a chance of
#: (10/11)^19 = 16 %, about 2 of the 11 on a run, in 8 more runs
STRATA = 11
TRIALS = 1 + STRATA
DURATION = '4.0'  # s of sim time: the run ends inside the window of moments
BAD = ('Traceback', 'context is not valid', "publisher's context is invalid", 'Failed to publish')
SHUTDOWN_LIMIT = 20.0  # s: safety net only; the measured figures are printed


def _plan(bag: Path) -> dict[str, list[str]]:
    from auv_sim.cli.bringup import parser, plan
    args = parser().parse_args(['--scenario', 'pushes', '--duration', DURATION, '--record', str(bag)])
    return plan(args).ros_args


def _start(ros_args: dict[str, list[str]], domain: int, log_dir: Path) -> dict[str, subprocess.Popen]:
    env = ros_env(domain)
    procs: dict[str, subprocess.Popen] = {}
    pgid = 0
    for exe in ('recorder', 'trajectory', 'disturbance', 'controller', 'allocator', 'simulator'):
        if exe not in ros_args:
            continue
        out = (log_dir / f'{exe}.log').open('w')
        group = pgid
        procs[exe] = subprocess.Popen(
            [sys.executable, '-m', 'auv_sim.entry', exe, '--ros-args', *ros_args[exe]],
            env=env, cwd=ROOT, stdout=out, stderr=subprocess.STDOUT,
            preexec_fn=lambda g=group: os.setpgid(0, g))
        pgid = pgid or procs[exe].pid
        out.close()
    return procs


def _handles_sigterm(pid: int) -> bool:
    """True once the process catches SIGTERM (auv_control.runtime.stop's handler: Python's own start-up
    installs none) or has ended."""
    try:
        status = Path(f'/proc/{pid}/status').read_text()
    except OSError:
        return True
    caught = int(next(line.split()[1] for line in status.splitlines() if line.startswith('SigCgt:')), 16)
    return bool(caught >> (signal.SIGTERM - 1) & 1)


def _entered(procs: dict[str, subprocess.Popen], limit: float = 60.0) -> float:
    """Wait until every process runs its entry point (the first instruction of `auv_control.runtime.entry`
    installs the handlers); the wall seconds waited. A signal before that lands in the
    interpreter's own start-up (runpy importing the package), which no program can handle."""
    t0 = time.monotonic()
    while not all(_handles_sigterm(p.pid) for p in procs.values()) and time.monotonic() - t0 < limit:
        time.sleep(0.005)
    return time.monotonic() - t0


def _trial(i: int, moment: float | None, sig: int, tmp: Path) -> dict:
    """Start the suite, signal its process group after ``moment`` s (None: when the simulator
    has finished), wait for every process; what happened."""
    log_dir = tmp / f'trial{i}'
    log_dir.mkdir()
    bag = log_dir / 'bag'
    procs = _start(_plan(bag), DOMAINS[i % 2], log_dir)
    t0 = time.monotonic()
    if moment is None:
        procs['simulator'].wait(timeout=300)
    else:
        time.sleep(moment)
    held = _entered(procs)
    finished = procs['simulator'].poll() is not None
    os.killpg(procs['recorder'].pid, sig)
    t_sig = time.monotonic()
    codes, exit_s = {}, {}
    while len(codes) < len(procs) and time.monotonic() - t_sig < SHUTDOWN_LIMIT:
        for exe, p in procs.items():
            if exe not in codes and p.poll() is not None:
                codes[exe], exit_s[exe] = p.returncode, time.monotonic() - t_sig
        time.sleep(0.02)
    for exe, p in procs.items():
        if exe not in codes:  # hung: its Python stacks into its log (faulthandler), then kill
            p.send_signal(signal.SIGUSR1)
            time.sleep(1.0)
            p.kill()
            p.wait()
            codes[exe], exit_s[exe] = 'hung', SHUTDOWN_LIMIT
    logs = {exe: (log_dir / f'{exe}.log').read_text(errors='replace') for exe in procs}
    return {'i': i, 'signal': signal.Signals(sig).name, 'at': t_sig - t0, 'held': held, 'sim_finished': finished,
            'codes': codes, 'exit_s': exit_s, 'bad': {e: [b for b in BAD if b in text] for e, text in logs.items()},
            'bag': bag, 'logs': logs}


def _bag_complete(bag: Path) -> str:
    """'' when the bag is complete (or was never created: the signal came first), else why not."""
    if not bag.exists():
        return ''
    meta = bag / 'metadata.yaml'
    if not meta.is_file():
        return 'no metadata.yaml'
    info = yaml.safe_load(meta.read_text())['rosbag2_bagfile_information']
    from rosbags.rosbag2 import Reader
    with Reader(bag) as reader:
        n = sum(1 for _ in reader.messages())
    if n != info['message_count']:
        return f'{n} messages read, metadata says {info["message_count"]}'
    return ''


def test_sigint_and_sigterm_at_random_moments_end_every_node_cleanly(tmp_path, capsys):
    """Stays, with its 12 trials (STRATA): each trial is one moment of the run's phases; no other
    test signals a whole process group (what `ros2 launch` and a terminal's Ctrl-C do)."""
    first = _trial(0, None, signal.SIGINT, tmp_path)  # end of run, and the time scale
    assert first['sim_finished'] and first['codes']['simulator'] == 0, first['logs']['simulator'][-2000:]
    t_end = first['at']
    rng = np.random.default_rng(20261216)
    moments = (np.arange(STRATA) + rng.uniform(0.0, 1.0, STRATA)) * (1.1 * t_end / STRATA)
    # alternating: one handler takes both (auv_control.runtime.stop), the bringup-alone test each
    sigs = [signal.SIGINT if k % 2 else signal.SIGTERM for k in range(TRIALS - 1)]
    with ThreadPoolExecutor(max_workers=len(DOMAINS)) as pool:
        rest = list(pool.map(lambda a: _trial(*a, tmp_path), zip(range(1, TRIALS), moments, sigs, strict=True)))
    trials = [first, *rest]
    with capsys.disabled():
        print(f'\nsignals: first run finished after {t_end:.1f} s; {TRIALS} trials')
        print('| trial | signal | at (s) | held for the entry points (s) | sim finished | slowest exit (s) '
              '| exit codes |')
        print('|---|---|---|---|---|---|---|')
        for t in trials:
            slow = max(t['exit_s'], key=t['exit_s'].get)
            print(f"| {t['i']} | {t['signal']} | {t['at']:.2f} | {t['held']:.2f} | {t['sim_finished']} | "
                  f"{t['exit_s'][slow]:.2f} ({slow}) | {sorted(set(t['codes'].values()), key=str)} |")
    for t in trials:
        where = f"trial {t['i']} ({t['signal']} at {t['at']:.2f} s)"
        for exe, code in t['codes'].items():
            assert code == 0, f"{where}: {exe} exited {code}:\n{t['logs'][exe][-3000:]}"
            assert not t['bad'][exe], f"{where}: {exe} printed {t['bad'][exe]}:\n{t['logs'][exe][-3000:]}"
        assert _bag_complete(t['bag']) == '', f"{where}: bag {_bag_complete(t['bag'])}"


def _children(pid: int) -> list[int]:
    try:
        return [int(c) for c in Path(f'/proc/{pid}/task/{pid}/children').read_text().split()]
    except OSError:
        return []


def _running(pid: int) -> bool:
    try:
        return Path(f'/proc/{pid}/stat').read_text().split()[2] != 'Z'
    except OSError:
        return False


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_a_signal_to_bringup_alone_stops_its_nodes_and_leaves_a_complete_bag(tmp_path, sig):
    """`kill` of the runner only (not its process group): it stops every node it started,
    none is left running, and the bag is complete."""
    bag = tmp_path / 'bag'
    env = ros_env(BRINGUP_DOMAIN)
    proc = subprocess.Popen([sys.executable, '-m', 'auv_sim.cli.bringup', '--scenario', 'nominal', '--duration',
                             '600.0', '--record', str(bag), '--log-dir', str(tmp_path)], env=env, cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    sim_log = tmp_path / 'simulator.log'
    deadline = time.monotonic() + 120.0
    while 'lockstep simulation' not in (sim_log.read_text() if sim_log.exists() else ''):
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.1)
    children = _children(proc.pid)
    try:
        assert len(children) >= 5, children  # recorder, trajectory, controller, allocator, simulator (+ disturbance)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 130, err
        assert 'Traceback' not in err, err
        left = [c for c in children if _running(c)]
        assert not left, f'still running after bringup exited: {left}'
    finally:
        for c in children:
            if _running(c):
                os.kill(c, signal.SIGKILL)
    assert _bag_complete(bag) == ''
