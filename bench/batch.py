"""Batch core throughput: closed-loop vehicle-steps per second for N = 1, 100, 10,000 vehicles
(plant RK4 x 2 substeps + sensors + depth observer + IAGSTA + constrained allocation + thruster
lag per step), each N in a fresh process so its peak RSS is its own.

`cpu_us_per_vehicle_step` is the process CPU time (all threads) per vehicle-step: on a shared
machine the wall figures move with the load of others, the CPU figure much less.

--profile NAME runs the batch under that plant profile (`auv_sim.plant.realism.load_profile`: ideal,
pool, ...; default ideal).

--baseline CHECKOUT [CHECKOUT ...] measures those checkouts' batch cores too, each N
alternately with this one's (rounds of --repeat), in the same run; figures are medians. A
checkout is measured with its own kernel cache (warm it first, or its first run compiles).

--lanes W [W ...] runs this checkout's batches at each tile width W (1 or 16; default the
width `auv_sim.batch.core.lane_count` chooses for N), to find the batch size below which one lane
per vehicle costs less than a padded 16-lane tile on this CPU.

Usage: .venv/bin/python bench/batch.py [--n 1 100 10000] [--steps 2000] [--threads 2] [--profile ideal]
                                       [--baseline CHECKOUT ...] [--lanes W ...] [--repeat 1] [--json out.json]
"""
from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import parser, report  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def one(n: int, steps: int, threads: int, profile: str = 'ideal', lanes: int = 0) -> dict:
    from auv_sim.scenario import load_scenario
    try:
        from auv_control.config.params import params_from_flat
        from auv_control.model.vehicle import load_vehicle
        from auv_sim.batch.core import BatchCase, simulate_batch
        from auv_sim.batch.loop import LoopConfig
    except ImportError:  # a --baseline checkout from before the subpackages
        from auv_control.params import params_from_flat  # type: ignore[no-redef]
        try:
            from auv_control.vehicle import load_vehicle  # type: ignore[no-redef]
            from auv_sim.batch import BatchCase, simulate_batch  # type: ignore[no-redef]
            from auv_sim.closed_loop import LoopConfig  # type: ignore[no-redef]
        except ImportError:  # from before the batch core moved to auv_sim
            from auv_control.batch import BatchCase, simulate_batch  # type: ignore[no-redef]
            from auv_control.closed_loop import LoopConfig  # type: ignore[no-redef]
            from auv_sim.vehicle import load_vehicle  # type: ignore[no-redef]
    sc = load_scenario('nominal')
    v = load_vehicle(sc.vehicle)
    p = params_from_flat({})
    cases = [BatchCase(model=v, params=p, seed=i) for i in range(n)]
    try:  # the width for N, compiled if missing (a small batch would run at 16 lanes where only they are)
        from auv_sim.batch.core import lane_count
        width = {'lanes': lanes or lane_count(n)}
    except ImportError:  # a checkout from before the tile width was chosen
        width = {}
    simulate_batch(cases[:16], sc.reference(), LoopConfig(duration=0.05), record=False, threads=threads, **width)  # JIT
    if profile == 'ideal':
        cfg = LoopConfig(duration=steps * 0.01)
    else:
        from auv_sim.plant.realism import load_profile
        cfg = LoopConfig(duration=steps * 0.01, plant_profile=load_profile(profile))
    t0, c0 = time.perf_counter(), time.process_time()
    simulate_batch(cases, sc.reference(), cfg, record=False, threads=threads, **width)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return {'vehicle_steps_per_s': n * steps / wall, 'us_per_vehicle_step': wall / (n * steps) * 1e6,
            'cpu_us_per_vehicle_step': cpu / (n * steps) * 1e6, 'wall_s': wall, 'steps': steps, 'threads': threads,
            'peak_rss_MB': resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def main() -> None:
    ap = parser(__doc__)
    ap.add_argument('--n', type=int, nargs='+', default=[1, 100, 10000])
    ap.add_argument('--steps', type=int, default=0,
                    help='control steps per run (default: 6000 for N < 1000, else 2000)')
    ap.add_argument('--threads', type=int, default=2)
    ap.add_argument('--profile', default='ideal', help='plant profile of the batch (default: ideal)')
    ap.add_argument('--baseline', nargs='+', default=[], help='other checkouts measured alternately')
    ap.add_argument('--lanes', type=int, nargs='+', default=[0],
                    help='tile widths of this checkout (default: chosen by N)')
    ap.add_argument('--repeat', type=int, default=1, help='runs per N and checkout (median)')
    ap.add_argument('--child', type=int, default=0, help=argparse_hidden())
    args = ap.parse_args()
    if args.child:
        print(json.dumps(one(args.child, args.steps, args.threads, args.profile, args.lanes[0])))
        return
    roots = [(f' lanes={w}' if w else '', ROOT, w) for w in args.lanes]
    roots += [(f' [{Path(b).resolve()}]', Path(b).resolve(), 0) for b in args.baseline]
    print(f'load average {" ".join(f"{x:.2f}" for x in os.getloadavg())}, plant profile {args.profile}', flush=True)
    runs: dict[str, list[dict]] = {}
    for n in args.n:
        steps = args.steps or (6000 if n < 1000 else 2000)
        for _ in range(args.repeat):
            for tag, root, w in roots:
                env = dict(os.environ, PYTHONPATH=str(root) + os.pathsep + os.environ.get('PYTHONPATH', ''))
                out = subprocess.run([sys.executable, __file__, '--child', str(n), '--steps', str(steps),
                                      '--threads', str(args.threads), '--profile', args.profile, '--lanes', str(w)],
                                     check=True, capture_output=True, text=True, env=env, cwd=root).stdout
                runs.setdefault(f'batch N={n}{tag}', []).append(json.loads(out.strip().splitlines()[-1]))
    figs = {k: {f: (float(np.median([r[f] for r in rs])) if isinstance(rs[0][f], float) else rs[0][f])
                for f in rs[0]} for k, rs in runs.items()}
    print(f'load average {" ".join(f"{x:.2f}" for x in os.getloadavg())}')
    report(figs, args.json)


def argparse_hidden() -> str:
    import argparse
    return argparse.SUPPRESS


if __name__ == '__main__':
    main()
