"""Factor screening throughput: the wall time and cases/s of the screening (auv_sim.cli.screen,
the default factor file unless told) against the plain Monte Carlo at the same case count in
the same run (auv_sim.experiment.montecarlo.run_montecarlo: the pool profile, the same scenarios, both
laws, in this process on the numba threads), and the load average (`uptime`) before, between
and after.

The screening's extra work over the Monte Carlo: a plant profile per design point (tasks of
one profile each: fewer cases per batch-core call when points differ in a profile field), the
campaign's process pool and CSV, and the analysis (effects, SALib, figures). The machine is
shared: wall figures move with its load.

Usage: .venv/bin/python bench/screening.py [--trajectories R] [--seeds K] [--duration S]
                                          [--out DIR] [--skip-baseline] [--json out.json]
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import parser, report  # noqa: E402


def uptime() -> str:
    return subprocess.run(['uptime'], capture_output=True, text=True).stdout.strip()


def load1() -> float:
    return os.getloadavg()[0]


def main() -> None:
    ap = parser(__doc__.splitlines()[0])
    ap.add_argument('--factors', default='paper_gap')
    ap.add_argument('--trajectories', type=int, default=None)
    ap.add_argument('--seeds', type=int, default=None)
    ap.add_argument('--duration', type=float, default=None)
    ap.add_argument('--out', default='', help='screening output directory (default: a temporary one)')
    ap.add_argument('--skip-baseline', action='store_true')
    args = ap.parse_args()
    from auv_sim.cli.screen import run_screening, write_outputs
    from auv_sim.experiment.screen_design import load_screening
    s = load_screening(args.factors, trajectories=args.trajectories, seeds=args.seeds, duration=args.duration)
    figures: dict[str, dict] = {}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args.out or tmp)
        print('before:', uptime(), flush=True)
        l0 = load1()
        t0 = time.perf_counter()
        run = run_screening(s, out, restart=not args.out, progress=False)
        t_run = time.perf_counter() - t0
        write_outputs(run, out, 'bench/screening.py')
        wall = time.perf_counter() - t0
        print('after the screening:', uptime(), flush=True)
        figures['screening'] = {'points': len(run.points), 'cases': run.cases, 'ran': run.ran, 'wall_s': wall,
                                'analysis_s': wall - t_run,
                                'cases_per_s': run.ran / t_run if run.ran else float('nan'),
                                'load_before': l0, 'load_after': load1()}
    if not args.skip_baseline:
        from auv_sim.experiment.montecarlo import run_montecarlo
        per = len(s.scenarios) * 2
        n = max(1, run.cases // per)
        l0 = load1()
        t0 = time.perf_counter()
        mc = run_montecarlo(n, profile=s.base_profile, duration=s.duration, scenarios=s.scenarios)
        wall = time.perf_counter() - t0
        print('after the Monte Carlo:', uptime(), flush=True)
        figures['montecarlo'] = {'cases': len(mc.rows), 'wall_s': wall, 'cases_per_s': len(mc.rows) / wall,
                                 'load_before': l0, 'load_after': load1()}
        figures['ratio'] = {'screening_over_montecarlo_cases_per_s':
                            figures['screening']['cases_per_s'] / figures['montecarlo']['cases_per_s']}
    report(figures, args.json)


if __name__ == '__main__':
    main()
