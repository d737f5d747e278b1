"""Real time under load: with two CPU burners beside the suite the depth RMSE stays within
3x that of a run without them (the controller steps on the newest sample and pauses
adaptation on late ones, so load degrades tracking instead of winding up the gains). The chain
runs on the normal scheduler here (`--rt-priority 0`), where the burners do delay its samples:
on SCHED_FIFO (bringup's real-time default where permitted) they delay it far less.

Domain 89. Two 12 s real-time runs; the figures are printed (-s).
"""
from __future__ import annotations

import subprocess
import sys
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from harness import Listener, bringup, use_domain
from test_reliability import _last_status
from test_suite import TOPICS, errors

from auv_control.analysis.metrics import rmse

BURN = 'while 1: pass'
DURATION = 12.0  # s of real time per run: RMSE over 7 s of it (the two runs' ratio was 1.00 at 20 s, idle machine)
pytestmark = pytest.mark.alone  # the run "without burners" must not have another test's load beside it


def _run(tmp_path, name: str) -> tuple[float, float, dict, list[float]]:
    use_domain(89)
    lis = Listener({**TOPICS, 'diagnostics': DiagnosticArray})
    try:
        t0 = time.monotonic()
        res = bringup('--scenario', 'nominal', '--mode', 'realtime', '--rt-priority', '0', '--duration', str(DURATION),
                      domain_id=89,
                      log_dir=tmp_path / name)
        wall = time.monotonic() - t0
        time.sleep(0.5)
    finally:
        lis.close()
    assert res.returncode == 0, res.stderr
    # paced to the wall clock: every step made, and the run no shorter than its sim time
    log = (tmp_path / name / 'simulator.log').read_text()
    assert wall >= DURATION and f'finished: {round(DURATION * 100)} steps' in log
    t, e = errors(lis)
    m = t >= 5.0
    k1 = [dict(zip(x.name, x.position, strict=True))['k1.z'] for x in lis.get('controller/internals')]
    return rmse(e[m, 2]), float(np.rad2deg(rmse(e[m, 5]))), _last_status(lis, 'controller'), k1


def test_two_cpu_burners_degrade_depth_tracking_by_at_most_3x(tmp_path):
    """Stays: the only test of real-time tracking under load; its idle run also checks the pacing."""
    z_idle, psi_idle, ctl_idle, k1_idle = _run(tmp_path, 'idle')
    burners = [subprocess.Popen([sys.executable, '-c', BURN]) for _ in range(2)]
    try:
        z_load, psi_load, ctl_load, k1_load = _run(tmp_path, 'load')
    finally:
        for b in burners:
            b.kill()
            b.wait()
    keys = ('stale_dropped', 'late_steps', 'failsafe_entries', 'unpaired')
    print(f'\n--- real time, nominal, {DURATION:g} s, RMSE from t = 5 s')
    print(f'  without burners: depth {z_idle * 1e3:.2f} mm, yaw {psi_idle:.3f} deg, max k1.z {max(k1_idle):.2f}, '
          + ', '.join(f'{k} {ctl_idle.get(k)}' for k in keys))
    print(f'  two CPU burners: depth {z_load * 1e3:.2f} mm, yaw {psi_load:.3f} deg, max k1.z {max(k1_load):.2f}, '
          + ', '.join(f'{k} {ctl_load.get(k)}' for k in keys))
    assert z_load <= 3.0 * z_idle
