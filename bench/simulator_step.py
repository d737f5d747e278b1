"""The simulator node's cost per lockstep step, in-process (no other node, no DDS partner):
`SimulatorNode._advance` with a constant thrust command, i.e. the profile's thruster chain,
the plant period (thruster lag, B u + d, RK4 substeps), the bookkeeping and `_publish_step`
(sensor samples with noise, the messages, published to no subscriber); and the same step
with `_publish_step` left out (the plant period and the thruster chain alone). Microseconds
per step, medians over rounds of --steps steps.

--baseline CHECKOUT [CHECKOUT ...] measures those checkouts too (their own code and kernel
cache, which should be warm), each round alternating with this one, in the same run.

Usage: .venv/bin/python bench/simulator_step.py [--steps 2000] [--rounds 5] [--profile pool]
                                                [--baseline CHECKOUT ...] [--json out.json]
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import parser, report, ros_env  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DOMAIN = 97  # the child's own ROS domain (nothing listens)


def child(steps: int, profile: str) -> dict:
    """One round in this process: us per step with and without publishing."""
    import rclpy
    from rclpy.parameter import Parameter

    from auv_sim.nodes.simulator import SimulatorNode
    rclpy.init()
    try:
        node = SimulatorNode(parameter_overrides=[Parameter('duration', value=0.0),
                                                  Parameter('plant_profile', value=profile)])
        node.cmd = np.full(node.nominal.thrusters.n, 5.0)
        out = {}
        for tag in ('step', 'step without publishing'):
            if tag != 'step':
                node._publish_step = lambda: None  # type: ignore[method-assign]
            for _ in range(100):
                node._advance()
            t0, c0 = time.perf_counter(), time.process_time()
            for _ in range(steps):
                node._advance()
            out[f'{tag} wall us'] = (time.perf_counter() - t0) / steps * 1e6
            out[f'{tag} cpu us'] = (time.process_time() - c0) / steps * 1e6
        assert node.exit_code == 0 and np.all(np.isfinite(node.x))
        node.destroy_node()
        return out
    finally:
        rclpy.shutdown()


def main() -> None:
    ap = parser(__doc__)
    ap.add_argument('--steps', type=int, default=2000)
    ap.add_argument('--rounds', type=int, default=5)
    ap.add_argument('--profile', default='ideal')
    ap.add_argument('--baseline', nargs='+', default=[])
    ap.add_argument('--child', action='store_true', help=argparse_hidden())
    args = ap.parse_args()
    if args.child:
        print(json.dumps(child(args.steps, args.profile)))
        return
    roots = [('', ROOT)] + [(f' [{Path(b).resolve()}]', Path(b).resolve()) for b in args.baseline]
    print(f'load average {" ".join(f"{x:.2f}" for x in os.getloadavg())}, plant profile {args.profile}', flush=True)
    runs: dict[str, list[float]] = {}
    for _ in range(args.rounds):
        for tag, root in roots:
            env = ros_env(DOMAIN)
            env['PYTHONPATH'] = str(root) + os.pathsep + os.environ.get('PYTHONPATH', '')
            out = subprocess.run([sys.executable, __file__, '--child', '--steps', str(args.steps),
                                  '--profile', args.profile], check=True, capture_output=True, text=True,
                                 env=env, cwd=root).stdout
            for k, v in json.loads(out.strip().splitlines()[-1]).items():
                runs.setdefault(f'simulator {k}{tag}', []).append(v)
                print(f'  simulator {k}{tag}: {v:.1f}', flush=True)
    print(f'load average {" ".join(f"{x:.2f}" for x in os.getloadavg())}')
    report({k: {'median': float(np.median(v)), 'min': float(np.min(v)), 'rounds': len(v)} for k, v in runs.items()},
           args.json)


def argparse_hidden() -> str:
    import argparse
    return argparse.SUPPRESS


if __name__ == '__main__':
    main()
