"""Visualisation cost: lockstep real-time factor of the suite (nodes as separate processes,
bringup) at 100 Hz in three set-ups, interleaved so machine load hits them alike:

* baseline: no visual output (simulator visual_period 0, trajectory path_horizon 0);
* default: the simulator's thrust markers (and /tf where tf2_msgs imports) at 10 Hz, the
  trajectory's reference/path;
* default + viewer: the same with `--viewer` serving it all (no client connected; a client
  adds its socket writes on the viewer's side only).

Every run records a bag; the ground truth of each set-up's runs must equal the baseline's
(a lockstep run is a function of scenario, seed and parameters: the visual output must not
change it), printed as `identical`.

Usage: .venv/bin/python bench/viewer.py [--duration 20] [--repeat 3] [--domain 112] [--json out.json]
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import parser, report, ros_env  # noqa: E402
from graph import FINISHED, free_port  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
NO_VISUALS = """/**/simulator:
  ros__parameters:
    visual_period: 0.0
/**/trajectory_generator:
  ros__parameters:
    path_horizon: 0.0
"""


def ground_truth(bag: Path) -> np.ndarray:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    rows = []
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        conns = [c for c in r.connections if c.topic == '/odometry/ground_truth']
        for c, _t, raw in r.messages(connections=conns):
            m = r.deserialize(raw, c.msgtype)
            p, q = m.pose.pose.position, m.pose.pose.orientation
            rows.append((m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, p.x, p.y, p.z, q.w, q.x, q.y, q.z))
    return np.array(sorted(rows))


def run(setup: str, duration: float, domain: int) -> dict:
    with tempfile.TemporaryDirectory(prefix='bench_viewer_') as tmp:
        extra = []
        if setup == 'baseline':
            (Path(tmp) / 'off.yaml').write_text(NO_VISUALS)
            extra = ['--params-file', str(Path(tmp) / 'off.yaml')]
        elif setup == 'viewer':
            extra = ['--viewer', str(free_port())]
        cmd = [sys.executable, '-m', 'auv_sim.cli.bringup', '--scenario', 'nominal', '--duration', str(duration),
               '--log-dir', tmp, '--record', str(Path(tmp) / 'bag'), *extra]
        res = subprocess.run(cmd, env=ros_env(domain), cwd=ROOT, capture_output=True, text=True, timeout=900)
        text = res.stdout + res.stderr + (Path(tmp) / 'simulator.log').read_text()
        m = FINISHED.search(text)
        if m is None:
            raise RuntimeError(f'{setup}: bringup failed (exit {res.returncode}):\n{text[-3000:]}')
        return {'rtf': float(m.group(2)), 'watchdog_fired': int(m.group(3)), 'truth': ground_truth(Path(tmp) / 'bag')}


def main() -> None:
    ap = parser(__doc__)
    ap.add_argument('--duration', type=float, default=20.0, help='simulated seconds per run')
    ap.add_argument('--repeat', type=int, default=3)
    ap.add_argument('--domain', type=int, default=100 + os.getpid() % 20, help='ROS_DOMAIN_ID (100-119)')
    args = ap.parse_args()
    setups = ('baseline', 'default', 'viewer')
    runs: dict[str, list[dict]] = {s: [] for s in setups}
    for _ in range(args.repeat):
        for s in setups:
            runs[s].append(run(s, args.duration, args.domain))
    reference = runs['baseline'][0]['truth']
    figs = {}
    for s, name in zip(setups, ('baseline: no visual output', 'default: markers + reference/path (+ /tf with tf2_msgs)',
                                'default + viewer (no client)'), strict=True):
        rtf = [r['rtf'] for r in runs[s]]
        figs[f'lockstep RTF 100 Hz, {name}'] = {
            'median_rtf': float(np.median(rtf)), 'runs': rtf,
            'vs_baseline': float(np.median(rtf) / np.median([r['rtf'] for r in runs['baseline']])),
            'watchdog_fired': sum(r['watchdog_fired'] for r in runs[s]),
            'identical': all(r['truth'].shape == reference.shape and np.array_equal(r['truth'], reference)
                             for r in runs[s]),
            'samples': int(reference.shape[0]), 'sim_s': args.duration}
    report(figs, args.json)


if __name__ == '__main__':
    main()
