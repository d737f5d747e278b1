"""A campaign SIGKILLed mid-way and started again with the same file and --out runs only the
missing cases, and its cases.csv equals that of an uninterrupted run, byte for byte."""
import os
import re
import signal
import subprocess
import sys
import time

import yaml

from auv_sim.campaigns import runner as campaign

# 12 cases, 2 per task on one worker: 6 tasks of 2 x 3000 steps, one after the other
CFG = {'duration': 30.0, 'scenarios': ['nominal'], 'seeds': [1, 2, 3, 4, 5, 6],
       'controllers': {'iagsta': {}, 'pid': {}}, 'plant_profile': {'added_mass_band': 0.2}}
N = 12


def _complete_rows(path) -> int:
    text = path.read_text() if path.is_file() else ''
    return max(0, text.count('\n') - 1)  # the header; a torn last line has no newline yet


def test_a_campaign_killed_mid_way_runs_only_the_missing_cases_and_writes_the_same_rows(tmp_path):
    spec = tmp_path / 'c.yaml'
    spec.write_text(yaml.safe_dump(CFG))
    whole = campaign.run(CFG, tmp_path / 'whole', 'local', workers=1, batch=5, progress=False)
    assert len(whole.rows) == N
    out = tmp_path / 'killed'
    cmd = [sys.executable, '-m', 'auv_sim.cli.campaign', str(spec), '--out', str(out), '--workers', '1',
           '--batch', '2']
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 600  # a safety net only: the kill follows the first task's rows
        while _complete_rows(out / 'cases.csv') < 1 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.01)
        os.killpg(proc.pid, signal.SIGKILL)  # the campaign and its pool's processes
    finally:
        proc.wait()
    done = _complete_rows(out / 'cases.csv')
    assert proc.returncode == -signal.SIGKILL and 1 <= done < N
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=600, check=True).stdout
    resumed, ran = map(int, re.search(r'\((\d+) found done in .*, (\d+) run, 0 failed\)', again).groups())
    assert (resumed, ran) == (done, N - done)
    assert (out / 'cases.csv').read_text() == (tmp_path / 'whole' / 'cases.csv').read_text()
