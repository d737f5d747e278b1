"""The main job (README command 1) end to end at a short duration.

One job without burners serves both tests (module fixture `idle`): the end-to-end checks of
its output, and the baseline that three of its runs, made again beside two CPU burners, must
reproduce bit for bit."""
import json
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from harness import ROOT, domain, ros_env

#: s of sim time per run; $AUV_PAPER_LOAD_DURATION (the issue's 20 s took 9.5 min for both jobs
#: on a loaded 2-core machine and gave 18 identical sequences of 2001)
DURATION = float(os.environ.get('AUV_PAPER_LOAD_DURATION', '6.0'))
#: the job's runs made again beside the burners: one per scenario. The scenarios differ in what
#: happens at a sim time (nothing, a plant change, the disturbance node's pushes), the two laws
#: only in their gains; the job beside the burners made all six and analysed them again
BURNER_RUNS = (('nominal', 'iagsta'), ('parametric', 'agsta'), ('pushes', 'iagsta'))


def _paper(out) -> tuple[subprocess.CompletedProcess, float]:
    """`paper --duration DURATION` into ``out``; the result and its wall seconds."""
    t0 = time.monotonic()
    res = subprocess.run([sys.executable, '-m', 'auv_sim.cli.paper', '--out', str(out), '--duration', str(DURATION)],
                         env=ros_env(30, span=7), cwd=ROOT, capture_output=True, text=True, timeout=1800)
    return res, time.monotonic() - t0


def _job_run(scenario: str, controller: str, out: Path) -> list[str]:
    """bringup's arguments for the job's run of (scenario, controller) (auv_sim.cli.paper: its plant
    profile and gains, composed), recorded into out/<scenario>_<controller>."""
    from auv_sim.cli import paper
    run = f'{scenario}_{controller}'
    args = ['--scenario', scenario, '--controller', controller, '--record', str(out / run),
            '--log-dir', str(out / 'logs' / run), '--plant-profile', paper.DEFAULT_PROFILE,
            '--duration', str(DURATION), '--compose']
    params = paper.tuned_files()
    return args + (['--params-file', str(params[controller])] if params else [])


def _beside_burners(out: Path) -> tuple[list[subprocess.CompletedProcess], float]:
    """BURNER_RUNS two at a time, as the job runs them, with two CPU-burning processes beside
    them; on the domains of the job's own runs (it has ended); the results and the wall seconds."""
    env = ros_env(30, span=7)
    first = domain(30, span=7) + 1

    def run(job: tuple[int, tuple[str, str]]) -> subprocess.CompletedProcess:
        i, (scenario, controller) = job
        return subprocess.run([sys.executable, '-m', 'auv_sim.cli.bringup', *_job_run(scenario, controller, out)],
                              env=dict(env, ROS_DOMAIN_ID=str(first + i % 2)), cwd=ROOT, capture_output=True,
                              text=True, timeout=600)
    burners = [subprocess.Popen([sys.executable, '-c', 'while 1: pass']) for _ in range(2)]
    t0 = time.monotonic()
    try:
        with ThreadPoolExecutor(max_workers=2) as pool:
            return list(pool.map(run, enumerate(BURNER_RUNS))), time.monotonic() - t0
    finally:
        for b in burners:
            b.kill()
            b.wait()


@pytest.fixture(scope='module')
def idle(tmp_path_factory):
    """The job without burners: (its output directory, its result, its wall seconds)."""
    out = tmp_path_factory.mktemp('idle')
    res, wall = _paper(out)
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
    answered twice with different values fails. The answers to the samples of t = DURATION
    (wrench, command) come after the run's end, never applied: recorded or not, as the
    processes happen to stop (test_compose_bags.py), so they are left out."""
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
        if msg.header.frame_id == 'failsafe' or (topic != 'thrusters/state' and
                                                 stamp_to_ns(msg.header.stamp) >= round(DURATION * 1e9)):
            continue
        vals = tuple(wrench_to_array(msg.wrench)) if topic == 'controller/wrench' else tuple(msg.effort)
        assert out[topic].setdefault(stamp_to_ns(msg.header.stamp), vals) == vals, f'{bag} {topic}: answered twice'
    return {k: sorted(v.items()) for k, v in out.items()}


def test_paper_runs_beside_two_cpu_burners_are_bit_identical_to_runs_without(idle, tmp_path):
    """Lockstep does not depend on the machine's load: the job's runs (two at a time, composed)
    made again with two CPU-burning processes beside them record the same wrench and thrust
    sequences, bit for bit, as the job's own (D = DURATION, default 6 s). Stays: the only test
    of whole recorded runs under CPU load (every scenario's timed events, the recorder);
    test_lockstep.py holds one node of a separate-process run past every timeout instead."""
    idle_out, idle_res, idle_wall = idle
    assert idle_res.returncode == 0, idle_res.stderr
    results, wall = _beside_burners(tmp_path)
    for res in results:
        assert res.returncode == 0, res.stderr[-3000:]
    print(f'\n  paper --duration {DURATION:g}: {idle_wall:.0f} s; {len(BURNER_RUNS)} of its runs beside two '
          f'burners: {wall:.0f} s')
    for sc, ctrl in BURNER_RUNS:
        a, b = _bag_sequences(idle_out / 'bags' / f'{sc}_{ctrl}'), _bag_sequences(tmp_path / f'{sc}_{ctrl}')
        for topic in a:
            assert len(a[topic]) >= DURATION * 100, f'{sc}_{ctrl} {topic}'
            assert a[topic] == b[topic], f'{sc}_{ctrl} {topic} differs under load'
