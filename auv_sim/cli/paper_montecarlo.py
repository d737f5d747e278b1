"""The Monte Carlo of the paper job (`auv_sim.cli.paper`): started beside the bag analysis, one
process per gain set (`auv_sim.experiment.montecarlo.MonteCarloProcess`), waited for after it,
and its cases written as CSV."""
from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from auv_control.config.paths import config_dir

__all__ = ['BESIDE', 'gain_files', 'monte_carlo', 'start_monte_carlo', 'write_cases']


def gain_files(params: dict[str, Path]) -> str:
    root = config_dir().parent
    return ', '.join(str(p.relative_to(root)) if p.is_relative_to(root) else str(p) for p in params.values())


#: the suffix of a wall time spent beside the job's other work, not counted in its total
BESIDE = ', beside the bag analysis'


def start_monte_carlo(args, params: dict[str, Path] | None) -> list[tuple[str, str, Any]]:
    """The Monte Carlo with the tuned gains when there are, and with the defaults, each
    started in a process of its own (`MonteCarloProcess`), so that they run beside the bag
    analysis and beside each other: (label, wall-time key, process) per gain set, none
    without seeds. Two processes take one numba thread each (a core each on 2 cores); one
    takes the default threads."""
    from auv_sim.experiment.montecarlo import MonteCarloProcess, gains_from_params_file
    if not args.mc_seeds:
        return []
    gain_sets: list[tuple[str, dict[str, Any] | None]] = [('defaults', None)]
    if params:
        tuned = {law: gains_from_params_file(p, law) for law, p in params.items()}
        gain_sets.insert(0, (f'tuned ({gain_files(params)})', tuned))
    threads = 1 if len(gain_sets) > 1 else None
    started = []
    for label, gains in gain_sets:
        suffix = {'tuned': ' (tuned gains)', 'defaults': ' (default gains)'}[label.split(' ')[0]] if params else ''
        started.append((label, 'Monte Carlo' + suffix, MonteCarloProcess(
            n_seeds=args.mc_seeds, profile=args.plant_profile, gains=gains, gains_label=label,
            duration=args.duration, threads=threads)))
    return started


def monte_carlo(args, params: dict[str, Path] | None, walls: dict[str, float], core: subprocess.Popen | None = None,
                 started: list[tuple[str, str, Any]] | None = None):
    """The Monte Carlo (tuned gains when there are, then the defaults too), or (None, None):
    the processes `started` by `start_monte_carlo` (else started here) waited for; first the
    batch core's compile beside the runs, if one was started, is waited for."""
    if core is not None:
        t0 = time.monotonic()
        if core.wait() != 0:  # the Monte Carlo then compiles it (auv_sim.batch.cache)
            print(f'paper: the batch core\'s compile beside the runs exited {core.returncode}', file=sys.stderr)
        walls['batch core compile, waited for after the runs and the bag analysis'] = time.monotonic() - t0
    if not args.mc_seeds:
        return None, None
    started = start_monte_carlo(args, params) if started is None else started
    t0 = time.monotonic()
    runs = {}
    for label, key, proc in started:
        runs[label] = mc = proc.result()
        walls[key + BESIDE] = mc.wall
        n = sum(len(r) for r in mc.seeds.values()) * 2
        print(f'paper: {key}: {n} batch-core runs in {mc.wall:.1f} s (beside the bag analysis)', file=sys.stderr)
    walls['Monte Carlo, waited for after the bag analysis'] = time.monotonic() - t0
    labels = [g[0] for g in started]
    return runs[labels[0]], (runs[labels[1]] if len(labels) > 1 else None)


def write_cases(mc, path: Path) -> None:
    import csv
    import json
    path.parent.mkdir(parents=True, exist_ok=True)
    cols = list(dict.fromkeys(k for r in mc.rows for k in r))
    with path.open('w', newline='') as f:
        w = csv.DictWriter(f, fieldnames=cols, lineterminator='\n')
        w.writeheader()
        for r in mc.rows:
            w.writerow({k: json.dumps(v) if isinstance(v, list) else v for k, v in r.items()})
