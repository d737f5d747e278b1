"""Tune the four laws fairly (issue 14.2): `python -m auv_sim.cli.tune --out DIR [--write-params]`.

The same budget, seeds, scenarios and objective for every law (auv_sim.cli.tuning; docs/tuning.md),
each round one campaign on the batch core (DIR/<round>/cases.csv; started again on the same
DIR, a killed tune resumes). Writes DIR/summary.json and DIR/summary.md (training and held-out
J per law, tuned and default) and, with --write-params, config/params/controller_<law>_tuned.yaml.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from auv_control.errors import ConfigError
from auv_sim.cli.tuning import Budget, TuneSpec
from auv_sim.cli.tuning_files import tune_and_write


def _seeds(text: str) -> tuple[int, ...]:
    """'1-8' or '1,2,5' -> seeds."""
    out: list[int] = []
    for part in text.split(','):
        lo, _, hi = part.partition('-')
        out += list(range(int(lo), int(hi) + 1)) if hi else [int(lo)]
    return tuple(out)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    d, b = TuneSpec(), Budget()
    ap.add_argument('--out', required=True, help='output directory (the campaigns of each round, the summary)')
    ap.add_argument('--laws', default=','.join(d.laws), help='comma-separated laws')
    ap.add_argument('--scenarios', default=','.join(d.scenarios))
    ap.add_argument('--train-seeds', default=f'{d.train_seeds[0]}-{d.train_seeds[-1]}')
    ap.add_argument('--test-seeds', default=f'{d.test_seeds[0]}-{d.test_seeds[-1]}')
    ap.add_argument('--duration', type=float, default=d.duration, help='s per training case')
    ap.add_argument('--held-out-duration', type=float, default=d.held_out_duration, help='s per held-out case')
    ap.add_argument('--profile', default=d.profile, help='plant profile: pool | ideal | path')
    ap.add_argument('--sobol', type=int, default=b.sobol, help='Sobol candidates per law (the defaults first)')
    ap.add_argument('--rounds', type=int, default=b.rounds, help='local refinement rounds')
    ap.add_argument('--per-round', type=int, default=b.per_round, help='candidates per law and local round')
    ap.add_argument('--seed', type=int, default=b.seed, help='Sobol scrambling and local steps')
    ap.add_argument('--workers', type=int, default=None, help='campaign processes (default: CPU count)')
    ap.add_argument('--write-params', nargs='?', const='config/params', default=None, metavar='DIR',
                    help='write controller_<law>_tuned.yaml into DIR (default config/params)')
    args = ap.parse_args(argv)
    try:
        spec = TuneSpec(laws=tuple(args.laws.split(',')), scenarios=tuple(args.scenarios.split(',')),
                        train_seeds=_seeds(args.train_seeds), test_seeds=_seeds(args.test_seeds),
                        duration=args.duration, held_out_duration=args.held_out_duration, profile=args.profile,
                        budget=Budget(sobol=args.sobol, rounds=args.rounds, per_round=args.per_round, seed=args.seed))
        tune_and_write(args.out, spec, args.write_params, workers=args.workers, progress=True)
    except (ConfigError, ValueError) as err:
        sys.exit(f'tune: error: {err}')
    print(Path(args.out, 'summary.md').read_text())


if __name__ == '__main__':
    main()
