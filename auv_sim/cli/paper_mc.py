"""The Monte Carlo section of the paper job (issue 14.3): the claims judged over seeds, the
metric distributions, where the node-suite runs fall among the seeds, and the figures.

The statistics are `auv_control.analysis.statistics` (docs/statistics.md says which test and
which interval); the runs are `auv_sim.cli.montecarlo`.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from auv_control.analysis import plots
from auv_control.analysis.mc_figures import gain_band, metric_boxes
from auv_control.analysis.statistics import (
    ALPHA,
    GROWING_DRIFT,
    SETTLED_DRIFT,
    format_p,
    holm,
    paired_test,
    percentile_of,
    push_rises_and_falls,
    share_test,
    spread,
    verdict,
)
from auv_sim.cli.montecarlo import LAWS, MonteCarlo

__all__ = ['Claim', 'bag_check', 'mc_claims', 'mc_figures', 'mc_section', 'metric_table', 'tuning_table']

AXES = ('z', 'psi')
AXIS_NAME = {'z': 'depth', 'psi': 'yaw'}
#: metric column -> (title, unit per axis)
METRICS = {
    'rmse': ('RMSE', {'z': 'm', 'psi': 'deg'}),
    'ise': ('ISE', {'z': 'm^2 s', 'psi': 'deg^2 s'}),
    'iae': ('IAE', {'z': 'm s', 'psi': 'deg s'}),
    'int': ('INT', {'z': 'N', 'psi': 'N m'}),
    'rms_above_1hz': ('tau rms above 1 Hz', {'z': 'N', 'psi': 'N m'}),
}


@dataclass(frozen=True)
class Claim:
    """One claim judged over the seeds: text, the two laws' summaries, effect, verdict."""

    scenario: str
    text: str
    iagsta: str
    agsta: str
    effect: str
    verdict: str
    p: float


def _pairs(mc: MonteCarlo, sc: str, name: str) -> tuple[np.ndarray, np.ndarray]:
    a, b = mc.metric(sc, 'iagsta', name), mc.metric(sc, 'agsta', name)
    ok = np.isfinite(a) & np.isfinite(b)  # a seed counts only when both laws ran on it
    return a[ok], b[ok]


def _g(v: float) -> str:
    return f'{v:.4g}'


def _summary(x: np.ndarray) -> str:
    s = spread(x)
    return f'{_g(s.median)} [{_g(s.ci_lo)}, {_g(s.ci_hi)}]'


def _metric_claim(mc: MonteCarlo, sc: str, text: str, name: str, claim: str, paper: tuple | None) -> Claim | None:
    a, b = _pairs(mc, sc, name)
    if a.size < 2:
        return None
    t = paired_test(a, b)
    effect = f'{_g(t.hl)} [{_g(t.hl_lo)}, {_g(t.hl_hi)}] ({t.hl / max(abs(spread(b).median), 1e-300):+.1%})'
    paper_text = f'; paper {paper[0]} vs {paper[1]}' if paper else ''
    return Claim(sc, text + paper_text, _summary(a), _summary(b), effect, verdict(t, claim), t.p)


def _share_verdict(p: float, holds: bool) -> str:
    if p >= ALPHA:
        return f'no significant difference (p = {format_p(p)})'
    return f'reproduced (p = {format_p(p)})' if holds else f'not reproduced (p = {format_p(p)}, the opposite holds)'


def _gain_claim(mc: MonteCarlo, sc: str) -> Claim | None:
    drift = {law: np.column_stack([mc.metric(sc, law, f'k1_drift_{ax}') for ax in AXES]) for law in LAWS}
    ok = np.all(np.isfinite(drift['iagsta']), axis=1) & np.all(np.isfinite(drift['agsta']), axis=1)
    if ok.sum() < 2:
        return None
    settled = {law: np.all(np.abs(d[ok]) < SETTLED_DRIFT, axis=1) for law, d in drift.items()}
    growing = np.all(drift['agsta'][ok] > GROWING_DRIFT, axis=1)
    s = share_test(settled['iagsta'], settled['agsta'])
    return Claim(sc, f'IAGSTA gains settle, AGSTA gains keep growing (share of seeds whose k1 drift is within '
                 f'+-{SETTLED_DRIFT:.0%} on both axes; AGSTA growing, drift > {GROWING_DRIFT:.0%}: '
                 f'{growing.mean():.0%})',
                 f'settled {s.share_a:.0%} [{s.a_lo:.0%}, {s.a_hi:.0%}]',
                 f'settled {s.share_b:.0%} [{s.b_lo:.0%}, {s.b_hi:.0%}]',
                 f'{s.only_a} seeds only IAGSTA settles, {s.only_b} only AGSTA (McNemar)',
                 _share_verdict(s.p, s.share_a > s.share_b), s.p)


def _push_claims(mc: MonteCarlo, sc: str = 'pushes') -> list[Claim]:
    from scipy import stats

    from auv_sim.scenario import load_scenario
    rows = {law: {r['seed']: r for r in mc.rows if r['scenario'] == sc and r['controller'] == law
                  and r['status'] == 'ok'} for law in LAWS}
    out = []
    for i, p in enumerate(load_scenario(sc).disturbance_cfg.get('pushes', [])):
        flags = {}
        for law in LAWS:
            resp = [r['push_k1'][i] for r in rows[law].values() if r['push_k1'][i] is not None]
            flags[law] = np.array([push_rises_and_falls(*x) for x in resp], dtype=bool)
        n, k = flags['iagsta'].size, int(flags['iagsta'].sum())
        if n < 2:
            continue
        test = stats.binomtest(k, n, 0.5)
        ci = test.proportion_ci(confidence_level=0.95, method='wilson')
        ag = flags['agsta']
        out.append(Claim(sc, f'depth k1 rises and falls again after the push at {p["start"]:g} s (IAGSTA; '
                         'share of seeds against one half, binomial test)',
                         f'{k / n:.0%} [{ci.low:.0%}, {ci.high:.0%}] of {n}',
                         f'{ag.mean():.0%} of {ag.size}' if ag.size else 'N.C.',
                         f'{k} of {n} seeds', _share_verdict(float(test.pvalue), k / n > 0.5), float(test.pvalue)))
    return out


def mc_claims(mc: MonteCarlo, paper: dict | None = None) -> list[Claim]:
    """The paper's claims (DESIGN.md section 8; paper.claims on one run each) over the seeds."""
    paper = paper or {}
    out: list[Claim | None] = []
    for sc in ('nominal', 'parametric'):
        if sc not in mc.seeds:
            continue
        out.append(_gain_claim(mc, sc))
        for axis in AXES:
            out.append(_metric_claim(mc, sc, f'IAGSTA spends less control effort on {AXIS_NAME[axis]} (INT)',
                                     f'int_{axis}', 'less', paper.get((sc, 'int', axis))))
        out.append(_metric_claim(mc, sc, 'depth tracking better with IAGSTA (RMSE, m)', 'rmse_z', 'less',
                                 paper.get((sc, 'rmse', 'z'))))
        out.append(_metric_claim(mc, sc, 'yaw tracking slightly better with AGSTA (RMSE, deg)', 'rmse_psi',
                                 'greater', paper.get((sc, 'rmse', 'psi'))))
    if 'pushes' in mc.seeds:
        out += _push_claims(mc)
    return [c for c in out if c is not None]


def _md(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    return ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header),
            *('| ' + ' | '.join(r) + ' |' for r in rows)]


def claims_table(claims: Sequence[Claim], second: Sequence[Claim] | None = None, label: str = '',
                 second_label: str = '') -> list[str]:
    """The claims with their verdicts; `second` (same claims, other gains) as an extra column."""
    adj: Sequence[float] | np.ndarray = holm([c.p for c in claims]) if claims else []
    header = ['scenario', 'claim', 'IAGSTA median [95 % CI]', 'AGSTA median [95 % CI]',
              'effect: IAGSTA - AGSTA, Hodges-Lehmann [95 % CI]', f'verdict{label}', 'Holm p']
    if second is not None:
        header.append(f'verdict{second_label}')
    # the same claims in the same order (a gain claim's text carries its own figures)
    other = [c.verdict for c in second] if second is not None and len(second) == len(claims) else None
    rows = []
    for i, (c, h) in enumerate(zip(claims, adj, strict=True)):
        row = [c.scenario, c.text, c.iagsta, c.agsta, c.effect, f'**{c.verdict}**', format_p(float(h))]
        if second is not None:
            row.append(other[i] if other is not None else 'N.C.')
        rows.append(row)
    return _md(header, rows)


def metric_table(mc: MonteCarlo) -> list[str]:
    """Per scenario, metric and axis: median [bootstrap CI] and 2.5-97.5 % of each law, the
    paired shift and p."""
    rows = []
    for sc in mc.seeds:
        for m, (title, unit) in METRICS.items():
            for axis in AXES:
                a, b = _pairs(mc, sc, f'{m}_{axis}')
                if a.size < 2:
                    continue
                sa, sb, t = spread(a), spread(b), paired_test(a, b)
                rows.append([sc, f'{title} {AXIS_NAME[axis]} ({unit[axis]})', str(a.size),
                             f'{_g(sa.median)} [{_g(sa.ci_lo)}, {_g(sa.ci_hi)}]', f'{_g(sa.q_lo)} - {_g(sa.q_hi)}',
                             f'{_g(sb.median)} [{_g(sb.ci_lo)}, {_g(sb.ci_hi)}]', f'{_g(sb.q_lo)} - {_g(sb.q_hi)}',
                             f'{_g(t.hl)} [{_g(t.hl_lo)}, {_g(t.hl_hi)}]', format_p(t.p)])
    return _md(['scenario', 'metric', 'seeds', 'IAGSTA median [95 % CI]', 'IAGSTA 2.5-97.5 %',
                'AGSTA median [95 % CI]', 'AGSTA 2.5-97.5 %', 'IAGSTA - AGSTA (HL [95 % CI])', 'Wilcoxon p'], rows)


def bag_values(results) -> dict[tuple[str, str, str], float]:
    """(scenario, law, metric column) -> the node-suite run's value (from the bag)."""
    out = {}
    for r in results:
        for a in r.axes:
            if a.axis in AXES and a.metrics is not None:
                for m in METRICS:
                    out[(r.scenario, r.controller.lower(), f'{m}_{a.axis}')] = float(getattr(a.metrics, m))
    return out


def bag_check(mc: MonteCarlo, results) -> list[str]:
    """Each node-suite run's metrics: the bag's value, the batch core's value on the same
    seed (seed index 0) and the bag value's percentile among the batch seeds of the case."""
    bags = bag_values(results)
    rows = []
    outside = 0
    order = {m: i for i, m in enumerate(f'{m}_{axis}' for axis in AXES for m in METRICS)}
    for (sc, law, name), v in sorted(bags.items(), key=lambda kv: (list(mc.seeds).index(kv[0][0])
                                                                  if kv[0][0] in mc.seeds else 99,
                                                                  kv[0][1] != 'iagsta', order.get(kv[0][2], 99))):
        if sc not in mc.seeds or law not in LAWS:
            continue
        x = mc.metric(sc, law, name)
        seed0 = x[0]
        x = x[np.isfinite(x)]
        if x.size == 0 or not np.isfinite(v):
            continue
        pct = percentile_of(v, x)
        inside = 2.5 <= pct <= 97.5
        outside += not inside
        m, axis = name.rsplit('_', 1)
        rows.append([sc, law.upper(), f'{METRICS[m][0]} {AXIS_NAME[axis]}', _g(v), _g(seed0),
                     f'{(v - seed0) / seed0:+.2%}' if seed0 else 'N.C.', f'{pct:.0f}',
                     'yes' if inside else '**no**'])
    head = [f'{len(rows)} bag metrics; {outside} outside the 2.5-97.5 % of the batch seeds (plant profile '
            f'`{mc.profile}` on both paths).', '']
    return head + _md(['scenario', 'law', 'metric', 'bag (node suite)', 'batch, same seed', 'bag vs batch',
                       'percentile of the bag among the seeds', 'inside 2.5-97.5 %'], rows)


def tuning_table(tuned: MonteCarlo, defaults: MonteCarlo) -> list[str]:
    """How much tuning matters: per case, median with the defaults and with the tuned gains,
    and the paired shift (tuned - defaults, same seeds)."""
    rows = []
    for sc in tuned.seeds:
        for law in LAWS:
            for name in ('rmse_z', 'rmse_psi', 'int_z', 'int_psi', 'rms_above_1hz_z', 'rms_above_1hz_psi'):
                a, b = tuned.metric(sc, law, name), defaults.metric(sc, law, name)
                ok = np.isfinite(a) & np.isfinite(b)
                if ok.sum() < 2:
                    continue
                t = paired_test(a[ok], b[ok])
                m, axis = name.rsplit('_', 1)
                rows.append([sc, law.upper(), f'{METRICS[m][0]} {AXIS_NAME[axis]}', _g(float(np.median(b[ok]))),
                             _g(float(np.median(a[ok]))), f'{_g(t.hl)} [{_g(t.hl_lo)}, {_g(t.hl_hi)}]',
                             format_p(t.p)])
    return _md(['scenario', 'law', 'metric', 'median, defaults', 'median, tuned', 'tuned - defaults (HL [95 % CI])',
                'Wilcoxon p'], rows)


def mc_figures(mc: MonteCarlo, out: Path, results=(), prefix: str = 'montecarlo') -> list[Path]:
    """Box plots per metric (the bags as diamonds) and the k1 bands per scenario, as PNGs."""
    bags = bag_values(results)
    paths = []
    scenarios = list(mc.seeds)
    for m, (title, unit) in METRICS.items():
        values = {(sc, axis, law.upper()): mc.metric(sc, law, f'{m}_{axis}')
                  for sc in scenarios for axis in AXES for law in LAWS}
        bag = {(sc, axis, law.upper()): bags[(sc, law, f'{m}_{axis}')]
               for sc in scenarios for axis in AXES for law in LAWS if (sc, law, f'{m}_{axis}') in bags}
        label = 'node suite (bag)'
        paths.append(plots.save(metric_boxes(title, unit, scenarios, AXES, values, bag, bag_label=label),
                                out / prefix / f'box_{m}.png'))
    for sc in scenarios:
        k1 = {law.upper(): mc.k1[(sc, law)] for law in LAWS if (sc, law) in mc.k1}
        if k1:
            paths.append(plots.save(gain_band(sc, mc.t_gain, k1, AXES), out / prefix / f'gains_{sc}.png'))
    return paths


def mc_section(mc: MonteCarlo, paper: dict, results=(), defaults: MonteCarlo | None = None) -> dict[str, Any]:
    """The Markdown parts of the section: 'claims' (first screen), 'detail' (the rest)."""
    claims = mc_claims(mc, paper)
    second = mc_claims(defaults, paper) if defaults is not None else None
    n = min(len(s) for s in mc.seeds.values())
    failed = mc.failed()
    intro = [f'Monte Carlo on the batch core: scenarios {", ".join(mc.seeds)} x IAGSTA/AGSTA on {n} seeds each '
             f'(paired: seed i is the scenario\'s seed + i for both laws, with the same plant draw, sensor noise and '
             f'disturbances), plant profile `{mc.profile}`, gains: {mc.gains_label}. '
             f'Verdicts at alpha = {ALPHA} per claim: paired Wilcoxon signed-rank test (two-sided) for the metric '
             'claims, exact McNemar test for the gain-settling shares, binomial test against one half for the push '
             'claims; "Holm p" is the Holm-Bonferroni p over the claims of this table. Medians with the 95 % '
             'percentile-bootstrap interval of the median; shares with the 95 % Wilson interval '
             '(docs/statistics.md).' + (f' **{len(failed)} cases failed** (left out of their pairs).' if failed else '')]
    lab = f' ({mc.gains_label.split(" (")[0]})' if second is not None else ''  # the files are named above
    out = {'claims': intro + [''] + claims_table(claims, second, lab, f' ({defaults.gains_label})' if defaults else ''),
           'detail': ['### Metrics over the seeds', '', *metric_table(mc), '']}
    if results:
        out['detail'] += ['### The node-suite runs among the seeds', '',
                          'A bag inside the 2.5-97.5 % of its case is an ordinary seed of the batch distribution; '
                          'the batch value of the same seed shows how closely the two paths agree.', '',
                          *bag_check(mc, results), '']
    if defaults is not None:
        out['detail'] += ['### How much tuning matters', '', *tuning_table(mc, defaults), '']
    if failed:
        out['detail'] += ['Failed cases: ' + '; '.join(f'{r["scenario"]} {r["controller"]} seed {r["seed"]}: '
                                                       f'{r["status"]} ({r["reason"]})' for r in failed[:20]), '']
    return out
