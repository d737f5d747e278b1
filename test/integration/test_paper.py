"""The main job (README command 1) end to end at a short duration."""
import json
import os
import subprocess
import sys

from harness import ROOT, ros_env


def test_paper_job_runs_end_to_end_and_writes_the_report(tmp_path):
    env = ros_env(30)
    out = tmp_path / 'paper'
    res = subprocess.run([sys.executable, '-m', 'auv_control.cli.paper', '--out', str(out), '--duration', '4.0'],
                         env=env, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    assert '[6/6]' in res.stderr
    report = (out / 'report.md').read_text()
    assert "## The paper's claims" in report and 'RMSE' in report
    for sc in ('nominal', 'parametric', 'pushes'):
        for ctrl in ('iagsta', 'agsta'):
            assert (out / 'bags' / f'{sc}_{ctrl}' / 'metadata.yaml').is_file()
    pngs = list((out / 'figures').rglob('*.png'))
    assert len(pngs) >= 12 and all(p.stat().st_size > 1000 for p in pngs)
    results = json.loads((out / 'results.json').read_text())
    assert results
    assert os.path.getsize(out / 'table_rmse.csv') > 0
