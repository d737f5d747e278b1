"""The main job (README command 1) end to end at a short duration.

One job without burners serves both tests (module fixture `idle`): the end-to-end checks of
its output, and the baseline the job beside two CPU burners must reproduce bit for bit."""
import json
import os
import subprocess
import sys
import time

import pytest
from harness import ROOT, ros_env

#: s of sim time per run; $AUV_PAPER_LOAD_DURATION (the issue's 20 s took 9.5 min for both jobs
#: on a loaded 2-core machine and gave 18 identical sequences of 2001)
DURATION = float(os.environ.get('AUV_PAPER_LOAD_DURATION', '6.0'))


def _paper(out, burners: int, *extra: str) -> tuple[subprocess.CompletedProcess, float]:
    """`paper --duration DURATION [extra]` into ``out`` with ``burners`` CPU-burning processes
    beside it; the result and its wall seconds."""
    procs = [subprocess.Popen([sys.executable, '-c', 'while 1: pass']) for _ in range(burners)]
    t0 = time.monotonic()
    try:
        res = subprocess.run([sys.executable, '-m', 'auv_sim.cli.paper', '--out', str(out),
                              '--duration', str(DURATION), *extra], env=ros_env(30, span=7), cwd=ROOT,
                             capture_output=True, text=True, timeout=1800)
    finally:
        for b in procs:
            b.kill()
            b.wait()
    return res, time.monotonic() - t0


@pytest.fixture(scope='module')
def idle(tmp_path_factory):
    """The job without burners: (its output directory, its result, its wall seconds)."""
    out = tmp_path_factory.mktemp('idle')
    res, wall = _paper(out, 0)
    return out, res, wall


def test_paper_job_runs_end_to_end_and_writes_the_report(idle):
    """Stays: the only run of the main job (node-suite runs, Monte Carlo, analysis, report)."""
    out, res, _ = idle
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


def _bag_sequences(bag) -> dict[str, list[tuple[int, tuple]]]:
    """Per topic (stamp, values) of the real (not failsafe) messages, stamp order; a stamp
    answered twice with different values fails."""
    import importlib

    from rclpy.serialization import deserialize_message

    def get_message(msgtype: str):  # 'pkg/msg/Type' -> the class
        pkg, _, name = msgtype.split('/')
        return getattr(importlib.import_module(f'{pkg}.msg'), name)

    from auv_control.analysis.bag import read_messages
    from auv_control.nodes.common import stamp_to_ns
    from auv_control.nodes.convert import wrench_to_array
    out: dict[str, dict[int, tuple]] = {'controller/wrench': {}, 'thrusters/command': {}, 'thrusters/state': {}}
    msgs, _ = read_messages(bag)
    for m in msgs:
        topic = m.topic.lstrip('/')
        if topic not in out:
            continue
        msg = deserialize_message(m.data, get_message(m.msgtype))
        if msg.header.frame_id == 'failsafe':
            continue
        vals = tuple(wrench_to_array(msg.wrench)) if topic == 'controller/wrench' else tuple(msg.effort)
        assert out[topic].setdefault(stamp_to_ns(msg.header.stamp), vals) == vals, f'{bag} {topic}: answered twice'
    return {k: sorted(v.items()) for k, v in out.items()}


def test_paper_runs_beside_two_cpu_burners_are_bit_identical_to_runs_without(idle, tmp_path):
    """Lockstep does not depend on the machine's load: `paper --duration D` (two runs at a time)
    with two CPU-burning processes beside it records the same wrench and thrust sequences, bit
    for bit, as without them (D = DURATION, default 6 s). Its Monte Carlo (the batch core, no bags) is left out
    (``--mc-seeds 0``): the burners would only burn longer."""
    idle_out, idle_res, idle_wall = idle
    assert idle_res.returncode == 0, idle_res.stderr
    res, wall = _paper(tmp_path / 'burners', 2, '--mc-seeds', '0')
    assert res.returncode == 0, res.stderr
    print(f'\n  paper --duration {DURATION:g}: {idle_wall:.0f} s without, {wall:.0f} s beside two burners')
    for sc in ('nominal', 'parametric', 'pushes'):
        for ctrl in ('iagsta', 'agsta'):
            a, b = (_bag_sequences(d / 'bags' / f'{sc}_{ctrl}') for d in (idle_out, tmp_path / 'burners'))
            for topic in a:
                assert len(a[topic]) >= DURATION * 100, f'{sc}_{ctrl} {topic}'
                assert a[topic] == b[topic], f'{sc}_{ctrl} {topic} differs under load'
