"""Tune the four laws fairly: `python -m auv_sim.cli.tune --out DIR [--widen-rounds N] [--write-params]`.

The same budget, seeds, scenarios and objective for every law (auv_sim.experiment.tuning; docs/tuning.md),
each round one campaign on the batch core (DIR/<round>/cases.csv; started again on the same
DIR, a killed tune resumes). Writes DIR/summary.json and DIR/summary.md (training and held-out
J per law, tuned and default, and each tuned gain's position in its box) and, with
--write-params, config/params/controller_<law>_tuned.yaml. --widen-rounds N widens each box
edge a winner sits on and tunes again, up to N times (auv_sim.experiment.tuning_boxes.tune_widening).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from auv_control.errors import ConfigError
from auv_sim.experiment.tuning import Budget, TuneSpec
from auv_sim.experiment.tuning_boxes import EDGE, WIDEN_FACTOR
from auv_sim.experiment.tuning_files import tune_and_write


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
    ap.add_argument('--train-seeds', default=f'{d.train_seeds[0]}-{d.train_seeds[-1]}',
                    help='inside the tuning_train set of config/experiment/seeds.yaml')
    ap.add_argument('--test-seeds', default=f'{d.test_seeds[0]}-{d.test_seeds[-1]}',
                    help='held-out seeds, inside the tuning_held_out set of config/experiment/seeds.yaml')
    ap.add_argument('--duration', type=float, default=d.duration, help='s per training case')
    ap.add_argument('--held-out-duration', type=float, default=d.held_out_duration, help='s per held-out case')
    ap.add_argument('--profile', default=d.profile, help='plant profile: pool | ideal | path')
    ap.add_argument('--sobol', type=int, default=b.sobol, help='Sobol candidates per law (the defaults first)')
    ap.add_argument('--rounds', type=int, default=b.rounds, help='local refinement rounds')
    ap.add_argument('--per-round', type=int, default=b.per_round, help='candidates per law and local round')
    ap.add_argument('--seed', type=int, default=b.seed, help='Sobol scrambling and local steps')
    ap.add_argument('--boxes', default='', metavar='JSON',
                    help='search boxes replacing the declared ones, {"law": {"z.omega": [lo, hi]}} (a summary\'s '
                    'spec.boxes)')
    ap.add_argument('--widen-rounds', type=int, default=0,
                    help='after the tune, widen each box edge a winner sits on and tune again, up to N times')
    ap.add_argument('--widen-factor', type=float, default=WIDEN_FACTOR,
                    help=f'a flagged edge moves out by this factor per round (default {WIDEN_FACTOR:g})')
    ap.add_argument('--edge', type=float, default=EDGE,
                    help=f'flag a winner within this distance (log units of its box) of an edge (default {EDGE:g})')
    ap.add_argument('--workers', type=int, default=None, help='campaign processes (default: CPU count)')
    ap.add_argument('--write-params', nargs='?', const='config/params', default=None, metavar='DIR',
                    help='write controller_<law>_tuned.yaml into DIR (default config/params)')
    args = ap.parse_args(argv)
    try:
        boxes = {law: {g: tuple(v) for g, v in bx.items()} for law, bx in json.loads(args.boxes).items()} \
            if args.boxes else {}
        spec = TuneSpec(laws=tuple(args.laws.split(',')), scenarios=tuple(args.scenarios.split(',')),
                        train_seeds=_seeds(args.train_seeds), test_seeds=_seeds(args.test_seeds),
                        duration=args.duration, held_out_duration=args.held_out_duration, profile=args.profile,
                        budget=Budget(sobol=args.sobol, rounds=args.rounds, per_round=args.per_round, seed=args.seed),
                        boxes=boxes)
        tune_and_write(args.out, spec, args.write_params, workers=args.workers, progress=True,
                       widen_rounds=args.widen_rounds, factor=args.widen_factor, edge=args.edge)
    except (ConfigError, ValueError, AttributeError, TypeError) as err:
        sys.exit(f'tune: error: {err}')
    print(Path(args.out, 'summary.md').read_text())


if __name__ == '__main__':
    main()
