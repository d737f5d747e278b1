"""Graph benchmarks: the full node suite through `auv_control.cli.bringup`.

Figures (each run `--repeat` times, median reported with every run's value):
* lockstep real-time factor at 100 Hz, every node a separate process (from the simulator's
  "finished: ... real-time factor X, watchdog fired N times" line in DIR/simulator.log);
* the same with `--compose` (all nodes in one process; the line is on its stdout/stderr);
* sensor-to-thrust latency p50/p99 in real-time mode: a listener node here records the wall
  receive time of each sensors/imu sample and of the thrusters/command with the same header
  stamp (both carry the sensor time); latency = command receive - sample receive.

Runs on its own ROS domain (100-119) with localhost discovery.
Usage: .venv/bin/python bench/graph.py [--duration 20] [--repeat 3] [--domain 107] [--json out.json]
"""
from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import parser, report  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
FINISHED = re.compile(r'finished: (\d+) steps.*real-time factor ([0-9.]+)\), watchdog fired (\d+) times')
LISTENER = 'bench_latency'


def ros_env(domain_id: int) -> dict[str, str]:
    """Own domain, localhost discovery, this tree importable (as test/integration/harness.py)."""
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONPATH=str(ROOT) + os.pathsep + env.get('PYTHONPATH', ''))
    env.setdefault('AMENT_PREFIX_PATH', str(Path(sys.executable).resolve().parent.parent))
    return env


def bringup_cmd(duration: str, *extra: str, log_dir: Path, compose: bool) -> list[str]:
    return [sys.executable, '-m', 'auv_control.cli.bringup', '--scenario', 'nominal', '--duration', duration,
            '--log-dir', str(log_dir), *extra, *(['--compose'] if compose else [])]


def _bringup(args: list[str], domain: int, compose: bool = False) -> dict:
    """Run the bringup; the simulator's 'finished' figures (its log, or stdout when composed).

    A run whose simulator finished counts even if bringup then had to kill a slow node
    (reported as `unclean_exits`); a run without the 'finished' line raises."""
    with tempfile.TemporaryDirectory(prefix='bench_graph_') as tmp:
        log_dir = Path(tmp)
        t0 = time.perf_counter()
        res = subprocess.run(bringup_cmd(*args, log_dir=log_dir, compose=compose), env=ros_env(domain), cwd=ROOT,
                             capture_output=True, text=True, timeout=600)
        wall = time.perf_counter() - t0
        text = res.stdout + res.stderr
        if (log_dir / 'simulator.log').exists():
            text += (log_dir / 'simulator.log').read_text()
    m = FINISHED.search(text)
    if m is None:
        raise RuntimeError(f'bringup failed (exit {res.returncode}):\n{text[-3000:]}')
    return {'rtf': float(m.group(2)), 'steps': int(m.group(1)), 'watchdog_fired': int(m.group(3)),
            'process_wall_s': wall, 'unclean_exit': int(res.returncode != 0)}


def lockstep_rtf(duration: float, domain: int, compose: bool) -> dict:
    """One lockstep run; the simulator's own figures."""
    return _bringup([str(duration)], domain, compose)


def realtime_latency(duration: float, domain: int) -> dict:
    """One real-time run with a listener node in this process; latencies in ms."""
    os.environ.update(ros_env(domain))
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from sensor_msgs.msg import Imu, JointState

    from auv_control.nodes.common import QOS_DATA_IN, stamp_to_ns

    rclpy.init()
    node = Node(LISTENER)
    sample_t: dict[int, float] = {}
    cmd_t: dict[int, float] = {}
    node.create_subscription(Imu, 'sensors/imu', lambda m: sample_t.setdefault(stamp_to_ns(m.header.stamp),
                                                                              time.perf_counter()), QOS_DATA_IN)
    node.create_subscription(JointState, 'thrusters/command',
                             lambda m: cmd_t.setdefault(stamp_to_ns(m.header.stamp), time.perf_counter()), QOS_DATA_IN)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set():
            ex.spin_once(timeout_sec=0.05)

    th = threading.Thread(target=spin, daemon=True)
    th.start()
    try:
        run = _bringup([str(duration), '--mode', 'realtime', '--wait-for', LISTENER], domain)
        time.sleep(0.3)
    finally:
        stop.set()
        th.join()
        node.destroy_node()
        rclpy.try_shutdown()
    lat = np.array([cmd_t[s] - sample_t[s] for s in cmd_t if s in sample_t]) * 1e3
    if lat.size == 0:
        raise RuntimeError('no sensor sample/command pair with the same stamp was received')
    return {'p50_ms': float(np.percentile(lat, 50)), 'p99_ms': float(np.percentile(lat, 99)),
            'max_ms': float(lat.max()), 'pairs': int(lat.size), 'samples': len(sample_t),
            'achieved_rtf': run['rtf'], 'unclean_exit': run['unclean_exit']}


def main() -> None:
    ap = parser(__doc__)
    ap.add_argument('--duration', type=float, default=20.0, help='simulated seconds per run')
    ap.add_argument('--repeat', type=int, default=3)
    ap.add_argument('--domain', type=int, default=100 + os.getpid() % 20, help='ROS_DOMAIN_ID (100-119)')
    args = ap.parse_args()
    runs: dict[str, list[dict]] = {'separate': [], 'compose': [], 'latency': []}
    for _ in range(args.repeat):  # interleaved, so machine load hits the figures alike
        runs['separate'].append(lockstep_rtf(args.duration, args.domain, compose=False))
        runs['compose'].append(lockstep_rtf(args.duration, args.domain, compose=True))
        runs['latency'].append(realtime_latency(args.duration, args.domain))
    figs = {}
    for key, name in (('separate', 'lockstep RTF 100 Hz, nodes as separate processes'),
                      ('compose', 'lockstep RTF 100 Hz, composed in one process')):
        rtf = [r['rtf'] for r in runs[key]]
        figs[name] = {'median_rtf': float(np.median(rtf)), 'runs': rtf,
                      'watchdog_fired': sum(r['watchdog_fired'] for r in runs[key]),
                      'unclean_exits': sum(r['unclean_exit'] for r in runs[key]), 'sim_s': args.duration}
    lat = runs['latency']
    figs['sensor-to-thrust latency, realtime mode'] = {
        'median_p50_ms': float(np.median([r['p50_ms'] for r in lat])),
        'median_p99_ms': float(np.median([r['p99_ms'] for r in lat])),
        'p50_runs': [round(r['p50_ms'], 3) for r in lat], 'p99_runs': [round(r['p99_ms'], 3) for r in lat],
        'pairs': sum(r['pairs'] for r in lat), 'samples': sum(r['samples'] for r in lat),
        'achieved_rtf_runs': [r['achieved_rtf'] for r in lat], 'unclean_exits': sum(r['unclean_exit'] for r in lat)}
    report(figs, args.json)


if __name__ == '__main__':
    main()
