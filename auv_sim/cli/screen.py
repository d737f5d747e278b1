"""Factor screening of the IAGSTA-AGSTA comparison: `screen --out DIR [--factors FILE]
[--trajectories R] [--seeds K] [--duration S] [--backend local|inline|ray --address HOST:PORT]
[--write-summary]` (docs/screening.md).

A Morris design (SALib) over the factors of the factor file (config/screening/paper_gap.yaml:
plant-profile fields, case fields, the gain set), each design point a campaign variant run by
both laws on the same K seeds of the `screening` set on every scenario (auv_sim.campaigns.runner:
the batch core, locally or on a Ray cluster; DIR/campaign/cases.csv, a killed screening
resumes on the same DIR). Writes DIR/points.csv (factor values and effects per point),
DIR/indices.json (Morris mu, mu*, sigma per claim and factor), DIR/summary.md, DIR/summary.json,
DIR/figures/ and, with --write-summary, docs/screening-summary.json.
"""
from __future__ import annotations

import argparse
import csv
import datetime
import json
import shlex
import sys
import time
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from auv_control.errors import ConfigError
from auv_sim.experiment.screen_design import Screening, campaign_config, design, load_screening, seeds_of

__all__ = ['ScreenRun', 'main', 'run_screening']

SUMMARY = Path(__file__).resolve().parents[2] / 'docs' / 'screening-summary.json'


class ScreenRun:
    """What a screening produced: the design, the effects per point and the indices per claim."""

    def __init__(self, s: Screening, X: np.ndarray, points: list[dict[str, Any]], eff: list[dict[str, float]],
                 idx: dict, seeds: list[int], cases: int, ran: int, seconds: float) -> None:
        self.s, self.X, self.points, self.effects, self.idx = s, X, points, eff, idx
        self.seeds, self.cases, self.ran, self.seconds = seeds, cases, ran, seconds

    def Y(self, claim: str) -> np.ndarray:  # noqa: N802 (the design's output, SALib's name)
        return np.array([e[claim] for e in self.effects], dtype=float)


def run_screening(s: Screening, out: str | Path, backend: str = 'local', address: str | None = None,
                  workers: int | None = None, threads: int = 1, batch: int = 32, restart: bool = False,
                  progress: bool = True) -> ScreenRun:
    """Run (or resume) the screening's campaign in out/campaign and analyse it."""
    from auv_sim.campaigns import runner as campaign
    from auv_sim.campaigns.campaign_file import expand
    from auv_sim.experiment.screen_report import claim_ids, effects, indices
    t0 = time.monotonic()
    X, points = design(s)
    seeds = seeds_of(s)
    cfg = campaign_config(s, points, seeds)
    res = campaign.run(cfg, Path(out) / 'campaign', backend=backend, workers=workers, batch=batch, address=address,
                       threads=threads, restart=restart, progress=progress)
    variant_of = {c['case']: c['variant'] for c in expand(cfg)}
    eff = effects(res.rows, variant_of, len(points), s)
    run = ScreenRun(s, X, points, eff, {}, seeds, len(res.rows), res.ran, 0.0)
    run.idx = {claim: indices(s, X, run.Y(claim), claim) for claim in claim_ids(s)}
    run.seconds = time.monotonic() - t0
    return run


def design_record(run: ScreenRun) -> dict[str, Any]:
    """The design as data (summary JSON and indices.json)."""
    s = run.s
    return {'method': 'Morris elementary effects (SALib.sample.morris, SALib.analyze.morris)',
            'factor_file': _rel(s.where), 'base_profile': s.base_profile, 'scenarios': list(s.scenarios),
            'laws': list(s.laws), 'duration_s': s.duration, 'trajectories': s.trajectories,
            'num_levels': s.num_levels, 'design_seed': s.design_seed, 'points': len(run.points),
            'seeds_per_point': s.seeds, 'seed_set': s.seed_set, 'seeds': [run.seeds[0], run.seeds[-1]],
            'cases': run.cases, 'cases_run': run.ran, 'effect': s.effect, 'paper_fraction': s.paper_fraction,
            'factors': [{'name': f.name, 'target': f.target, 'distribution': f.distribution,
                         **({'levels': list(f.levels)} if f.distribution == 'levels' else {'range': [f.lo, f.hi]}),
                         'unit': f.unit, 'source': f.source} for f in s.factors],
            'wall_s': round(run.seconds, 1)}  # of this invocation (a resumed one runs only what is missing)


def _rel(where: str) -> str:
    try:
        return str(Path(where).resolve().relative_to(SUMMARY.parents[1]))
    except ValueError:
        return where


def write_outputs(run: ScreenRun, out: Path, command: str, write_summary: bool = False) -> dict[str, Any]:
    """points.csv, indices.json, summary.json, summary.md and figures/ in out (and the
    committed summary when asked); returns the summary."""
    from auv_sim.experiment.screen_report import claim_figure, musigma_figure, paper_effects, summary
    s = run.s
    out.mkdir(parents=True, exist_ok=True)
    claims = list(run.idx)
    with open(out / 'points.csv', 'w', newline='') as fh:
        w = csv.writer(fh, lineterminator='\n')
        extra = [f'{sc}:pairs' for sc in s.scenarios] + ['failed']
        w.writerow(['point', 'trajectory', *s.names, *claims, *extra])
        for i, (p, e) in enumerate(zip(run.points, run.effects, strict=True)):
            w.writerow([i, i // (len(s.factors) + 1), *(p[n] for n in s.names), *(repr(e[c]) for c in claims),
                        *(int(e[x]) for x in extra)])
    rec = design_record(run)
    (out / 'indices.json').write_text(json.dumps(
        {'design': rec, 'claims': {c: {'trajectories': ci.trajectories,
                                       'factors': {r['factor']: {k: v for k, v in r.items() if k != 'factor'}
                                                   for r in ci.ranked()}}
                                   for c, ci in run.idx.items()}}, indent=2, default=_jsonable))
    date = datetime.date.today().isoformat()
    summ = summary(s, command, date, rec, run.idx, {c: run.Y(c) for c in claims}, run.points)
    text = json.dumps(summ, indent=2, default=_jsonable) + '\n'
    (out / 'summary.json').write_text(text)
    if write_summary:
        SUMMARY.write_text(text)
    paper = paper_effects()
    figs = out / 'figures'
    for c in claims:
        if np.isfinite(run.idx[c].mu_star).any():
            claim_figure(s, c, run.idx[c], run.Y(c), run.points, paper[c][0], figs / f'{c.replace(":", "_")}.png')
    musigma_figure(s, run.idx, figs / 'mu_star_sigma.png')
    (out / 'summary.md').write_text(summary_md(run, summ, paper))
    return summ


def _jsonable(v: Any) -> Any:
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    raise TypeError(f'not JSON: {type(v).__name__}')


def summary_md(run: ScreenRun, summ: dict[str, Any], paper: dict[str, tuple[float, str]]) -> str:
    from auv_sim.experiment.screen_report import is_share
    s = run.s
    d = summ['design']
    lines = [f'# Factor screening `{s.name}`', '',
             f'{d["points"]} design points (Morris, {s.trajectories} trajectories x {len(s.factors) + 1}, '
             f'{s.num_levels} levels, seed {s.design_seed}) x {", ".join(s.scenarios)} x {" / ".join(s.laws)} on '
             f'{s.seeds} seeds ({s.seed_set} {run.seeds[0]}-{run.seeds[-1]}), {s.duration:g} s each: '
             f'{run.cases} cases ({run.ran} run now), {run.seconds:.0f} s. Base profile `{s.base_profile}`. '
             f'Command: `{summ["command"]}`.', '',
             'Effect: Hodges-Lehmann shift of IAGSTA - AGSTA over the seeds, relative to the median of AGSTA '
             '(metric claims); share of seeds (gain claims). mu* is the mean |elementary effect| over the '
             'trajectories, per unit of the factor\'s range; sigma their spread (docs/screening.md).', '',
             '| claim | paper | median over points | top factors (mu*, sigma) | paper region |',
             '|---|---|---|---|---|']
    for c, v in summ['claims'].items():
        y = run.Y(c)
        med = float(np.nanmedian(y)) if np.isfinite(y).any() else float('nan')
        fmt = (lambda x: f'{x:.0%}') if is_share(c) else (lambda x: f'{x:+.0%}')
        top = '; '.join(f'{t["factor"]} ({t["mu_star"]:.2f}, {t["sigma"]:.2f})' for t in v['top_factors'][:3]
                        if t['mu_star'] is not None)
        lines.append(f'| `{c}` | {fmt(paper[c][0])} ({paper[c][1]}) | {fmt(med)} | {top} | {v["paper_region"]} |')
    lines += ['', '## Reasons (generated from the indices)', '']
    lines += [f'* `{c}`: {v["reason"]}' for c, v in summ['claims'].items()]
    lines += ['', '## Factors', '', '| factor | target | range | source |', '|---|---|---|---|']
    lines += [f'| {f.name} | {f.target} | {f.span()} | {f.source} |' for f in s.factors]
    failed = sum(int(e['failed']) for e in run.effects)
    lines += ['', f'Failed cases: {failed} of {run.cases}.', '',
              'Figures: `figures/<scenario>_<claim>.png` (the effect against the two factors of largest mu*, the '
              'paper\'s value marked) and `figures/mu_star_sigma.png`.', '']
    return '\n'.join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or '').splitlines()[0])
    ap.add_argument('--out', required=True, help='output directory (started again on it: resumes)')
    ap.add_argument('--factors', default='paper_gap', help='factor file: a name in config/screening or a path')
    ap.add_argument('--trajectories', type=int, default=None, help='Morris trajectories R (default: the file\'s)')
    ap.add_argument('--seeds', type=int, default=None, help='seeds per point K (default: the file\'s)')
    ap.add_argument('--duration', type=float, default=None, help='s per run (default: the file\'s)')
    ap.add_argument('--backend', default='local', choices=('local', 'inline', 'ray'))
    ap.add_argument('--address', default=None, help='Ray cluster (default: RAY_ADDRESS; none: a local instance)')
    ap.add_argument('--workers', type=int, default=None, help='processes / Ray tasks in flight (campaign --workers)')
    ap.add_argument('--threads', type=int, default=1, help='numba threads per task')
    ap.add_argument('--batch', type=int, default=32, help='cases per task')
    ap.add_argument('--restart', action='store_true', help='discard the rows in --out instead of resuming')
    ap.add_argument('--write-summary', action='store_true', help=f'also write {_rel(str(SUMMARY))}')
    args = ap.parse_args(argv)
    command = 'python -m auv_sim.cli.screen ' + ' '.join(shlex.quote(a) for a in (argv if argv is not None
                                                                                  else sys.argv[1:]))
    try:
        s = load_screening(args.factors, trajectories=args.trajectories, seeds=args.seeds, duration=args.duration)
        run = run_screening(s, args.out, args.backend, args.address, args.workers, args.threads, args.batch,
                            args.restart)
    except ConfigError as err:
        sys.exit(f'screen: error: {err}')
    summ = write_outputs(run, Path(args.out), command, args.write_summary)
    print(f'{len(run.points)} points x {s.seeds} seeds x {len(s.scenarios)} scenarios x 2 laws = {run.cases} cases '
          f'({run.ran} run) in {run.seconds:.1f} s -> {args.out}/summary.md')
    for c, v in summ['claims'].items():
        top = ', '.join(f'{t["factor"]} {t["mu_star"]:.2f}' for t in v['top_factors'][:3] if t['mu_star'] is not None)
        print(f'  {c}: {top}')


if __name__ == '__main__':
    main()
