"""The Monte Carlo section of the paper job: the claims judged over the seeds against the
comparison declared in config/experiment/comparison.yaml (the first screen), the section's
assembly and its figures; the tables beside the claims are `auv_sim.experiment.paper_mc_tables`.

The claims and their ids are `auv_control.analysis.comparison.CLAIMS`; the statistics are
`auv_control.analysis.statistics` (docs/statistics.md); the runs are `auv_sim.experiment.montecarlo`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from matplotlib.figure import Figure

from auv_control.analysis import plots
from auv_control.analysis.comparison import (
    CLAIMS,
    ClaimSpec,
    Comparison,
    PaperTables,
    load_comparison,
    load_paper_tables,
    screening_reasons,
)
from auv_control.analysis.mc_figures import gain_band, metric_boxes
from auv_control.analysis.statistics import (
    Paired,
    ShareTest,
    format_p,
    holm,
    judge_metric,
    judge_share,
    paired_test,
    push_rises_and_falls,
    share_against,
    share_test,
    spread,
    tost_paired,
)
from auv_control.config.paths import config_dir
from auv_sim.experiment.montecarlo import LAWS, MonteCarlo
from auv_sim.experiment.paper_mc_tables import (
    AXES,
    METRICS,
    bag_check,
    bag_values,
    fmt_g,
    like_with_like,
    md_table,
    median_ci,
    metric_table,
    paired_values,
    tuning_table,
)

__all__ = ['Claim', 'SCREENING_SUMMARY', 'claims_table', 'mc_claims', 'mc_figure_set', 'mc_figures', 'mc_section']

#: the factor screening's summary (docs/statistics.md, "The first screen"); its reason per claim id
SCREENING_SUMMARY = config_dir().parent / 'docs' / 'screening-summary.json'
NOT_SCREENED = 'not screened'


@dataclass(frozen=True)
class Claim:
    """One claim judged over the seeds.

    paper: the paper's effect with its table and row (or figure); effect: ours with its 95 %
    interval; p / p_equiv: the raw difference (or share) and equivalence p, p_adj /
    p_equiv_adj the Holm-adjusted ones over the claims of the table (nan: no such test)."""

    spec: ClaimSpec
    paper: str
    iagsta: str
    agsta: str
    effect: str
    margin: str
    verdict: str
    p: float
    p_adj: float
    p_equiv: float
    p_equiv_adj: float
    note: str = ''
    alpha: float = 0.05
    against: bool = False  # the shift has the sign opposite to the claim's

    @property
    def id(self) -> str:
        return self.spec.id


@dataclass(frozen=True)
class _Evidence:
    """A claim's tests before the correction: the judge gets the adjusted p-values."""

    spec: ClaimSpec
    p: float
    p_equiv: float
    fields: dict[str, str]
    paired: Paired | None = None
    margin: float = math.nan
    share: ShareTest | None = None


def claim_column(spec: ClaimSpec, comparison: Comparison) -> str:
    """The Monte Carlo column a metric claim is judged on: the tracking errors on the signal
    the comparison declares (the controller's pose: ``rmse_hat_<axis>``), INT as is."""
    base, axis = spec.metric.rsplit('_', 1)
    return f'{base}_hat_{axis}' if base in ('rmse', 'ise', 'iae') and comparison.signal == 'estimate' else spec.metric


def _relative(t: Paired, base: float) -> str:
    if base == 0:
        return 'N.C.'
    lo, hi = sorted((t.hl_lo / abs(base), t.hl_hi / abs(base)))
    return f'{t.hl / abs(base):+.1%} [{lo:+.1%}, {hi:+.1%}]'


def _metric_evidence(mc: MonteCarlo, spec: ClaimSpec, comparison: Comparison,
                     tables: PaperTables) -> _Evidence | None:
    col = claim_column(spec, comparison)
    a, b = paired_values(mc, spec.scenario, col)
    if a.size < 2:
        return None
    base_name, axis = spec.metric.rsplit('_', 1)
    unit = METRICS[base_name][1][axis]
    t = paired_test(a, b)
    base = spread(b).median
    m = comparison.margins[spec.metric]
    margin = m.absolute(base)
    p_equiv = tost_paired(a, b, margin).p if margin > 0 else 1.0
    row = tables.get(spec.scenario, base_name, axis)
    note = 'INT at our control rate; the relative effect is free of the rate' if base_name == 'int' else ''
    if col != spec.metric:  # the true pose beside the controller's
        at, bt = paired_values(mc, spec.scenario, spec.metric)
        if at.size >= 2:
            note = (f'on the controller\'s pose ({col}); on the true pose ({spec.metric}): '
                    f'{_relative(paired_test(at, bt), spread(bt).median)}')
    fields = {'paper': row.effect() if row else f'{spec.source}: N.C.',
              'iagsta': median_ci(a), 'agsta': median_ci(b),
              'effect': f'{_relative(t, base)} ({fmt_g(t.hl)} [{fmt_g(t.hl_lo)}, {fmt_g(t.hl_hi)}] {unit})',
              'margin': f'+-{fmt_g(margin)} {unit} ({m.describe()})', 'note': note}
    return _Evidence(spec, t.p, p_equiv, fields, paired=t, margin=max(margin, math.ulp(0.0)))


def _share_fields(st: ShareTest, what: str) -> str:
    return f'{st.share:.0%} [{st.lo:.0%}, {st.hi:.0%}] of {st.n} seeds {what}'


def _gain_evidence(mc: MonteCarlo, spec: ClaimSpec, comparison: Comparison) -> _Evidence | None:
    sc = spec.scenario
    drift = {law: np.column_stack([mc.metric(sc, law, f'k1_drift_{ax}') for ax in AXES]) for law in LAWS}
    ok = np.all(np.isfinite(drift['iagsta']), axis=1) & np.all(np.isfinite(drift['agsta']), axis=1)
    if ok.sum() < 2:
        return None
    settled = {law: np.all(np.abs(d[ok]) < comparison.settled_drift, axis=1) for law, d in drift.items()}
    growing = {law: np.all(d[ok] > comparison.growing_drift, axis=1) for law, d in drift.items()}
    thr = comparison.share_threshold
    if spec.kind == 'settle':
        st = share_against(settled['iagsta'], thr)
        mcn = share_test(settled['iagsta'], settled['agsta'])
        effect = _share_fields(st, f'settle (k1 drift within +-{comparison.settled_drift:.0%} on both axes)')
        note = (f'AGSTA settles on {mcn.share_b:.0%}; exact McNemar of the two shares p = {format_p(mcn.p)} '
                '(exploratory)')
        paper = f'{spec.source}: IAGSTA k1 levels off (one run, no number)'
    else:
        st = share_against(growing['agsta'], thr)
        effect = _share_fields(st, f'keep growing (k1 drift > {comparison.growing_drift:.0%} on both axes)')
        note = f'IAGSTA keeps growing on {growing["iagsta"].mean():.0%}'
        paper = f'{spec.source}: AGSTA k1 keeps rising (one run, no number)'
    fields = {'paper': paper, 'iagsta': f'settled {settled["iagsta"].mean():.0%}, growing '
              f'{growing["iagsta"].mean():.0%}', 'agsta': f'settled {settled["agsta"].mean():.0%}, growing '
              f'{growing["agsta"].mean():.0%}', 'effect': effect, 'margin': f'share threshold {thr:.0%}',
              'note': note}
    return _Evidence(spec, st.p, math.nan, fields, share=st)


def _push_evidence(mc: MonteCarlo, spec: ClaimSpec, comparison: Comparison) -> _Evidence | None:
    rows = {law: [r for r in mc.rows if r['scenario'] == spec.scenario and r['controller'] == law
                  and r['status'] == 'ok'] for law in LAWS}
    flags = {}
    for law in LAWS:  # per seed: every push the run covers (10 s after it) rises and falls
        judged = [[x for x in r['push_k1'] if x is not None] for r in rows[law]]
        flags[law] = np.array([all(push_rises_and_falls(x[0], x[1], x[2], comparison.push['rise']) for x in j)
                               for j in judged if j], dtype=bool)
    if flags['iagsta'].size < 2:
        return None
    st = share_against(flags['iagsta'], comparison.share_threshold)
    n_push = max((sum(x is not None for x in r['push_k1']) for r in rows['iagsta']), default=0)
    ag = flags['agsta']
    fields = {'paper': f'{spec.source}: IAGSTA k1 rises at each push and falls back (one run, no number)',
              'iagsta': f'{st.share:.0%} of {st.n}', 'agsta': f'{ag.mean():.0%} of {ag.size}' if ag.size else 'N.C.',
              'effect': _share_fields(st, f'rise and fall after all {n_push} pushes the run covers'),
              'margin': f'share threshold {comparison.share_threshold:.0%}', 'note': ''}
    return _Evidence(spec, st.p, math.nan, fields, share=st)


def mc_claims(mc: MonteCarlo, comparison: Comparison | None = None,
              tables: PaperTables | None = None) -> list[Claim]:
    """The claims of `CLAIMS` whose scenario the Monte Carlo ran, judged (docs/statistics.md):
    Holm over the difference (and share) p-values of these claims, and over their
    equivalence p-values, at the declared alpha."""
    comparison = comparison or load_comparison()
    tables = tables or load_paper_tables()
    ev: list[_Evidence] = []
    for spec in CLAIMS:
        if spec.scenario not in mc.seeds:
            continue
        e = (_metric_evidence(mc, spec, comparison, tables) if spec.kind == 'metric' else
             _gain_evidence(mc, spec, comparison) if spec.kind in ('settle', 'grow') else
             _push_evidence(mc, spec, comparison))
        if e is not None:
            ev.append(e)
    p_adj = holm([e.p for e in ev])
    eq = [i for i, e in enumerate(ev) if math.isfinite(e.p_equiv)]
    eq_adj = dict(zip(eq, holm([ev[i].p_equiv for i in eq]), strict=True))
    out = []
    for i, e in enumerate(ev):
        pe = float(eq_adj.get(i, math.nan))
        if e.paired is not None:
            v = judge_metric(e.paired, float(p_adj[i]), pe, e.margin, e.spec.direction, comparison.alpha)
        else:
            assert e.share is not None
            v = judge_share(e.share, float(p_adj[i]), comparison.alpha)
        against = e.paired is not None and (e.paired.hl > 0 if e.spec.direction == 'less' else e.paired.hl < 0)
        out.append(Claim(e.spec, e.fields['paper'], e.fields['iagsta'], e.fields['agsta'], e.fields['effect'],
                         e.fields['margin'], v, e.p, float(p_adj[i]), e.p_equiv, pe, e.fields['note'],
                         comparison.alpha, against))
    return out


def _pcell(c: Claim) -> str:
    p = f'Holm p = {format_p(c.p_adj)}'
    p += f', TOST Holm p = {format_p(c.p_equiv_adj)}' if math.isfinite(c.p_equiv_adj) else ''
    if c.verdict in ('equivalent', 'inconclusive') and c.spec.kind == 'metric' and c.p_adj < c.alpha:
        p += '; significant but not beyond the margin' + (' (the other way)' if c.against else '')
    return p


def claims_table(claims: Sequence[Claim], second: Sequence[Claim] | None = None, second_label: str = '',
                 reasons: dict[str, str] | None = None) -> list[str]:
    """The first screen: per claim the paper's effect, ours [95 % CI], the margin, the
    verdict (with its corrected p), the verdict with the other gains (`second`) and the
    screening's reason ('not screened' without one)."""
    reasons = reasons or {}
    header = ['claim', "paper's effect (table, row)", 'ours: IAGSTA vs AGSTA [95 % CI]', 'margin', 'verdict']
    if second is not None:
        header.append(f'verdict{second_label}')
    header.append('reason (factor screening)')
    other = {c.id: c.verdict for c in second or ()}
    rows = []
    for c in claims:
        row = [f'`{c.id}`: {c.spec.text}', c.paper, c.effect, c.margin, f'**{c.verdict}** ({_pcell(c)})']
        if second is not None:
            row.append(other.get(c.id, 'N.C.'))
        row.append(reasons.get(c.id, NOT_SCREENED).replace('|', '\\|'))
        rows.append(row)
    return md_table(header, rows)


def claims_detail(claims: Sequence[Claim]) -> list[str]:
    """Per claim the two laws' summaries, the raw and corrected p-values and a note."""
    rows = [[f'`{c.id}`', c.iagsta, c.agsta, format_p(c.p), format_p(c.p_adj),
             format_p(c.p_equiv) if math.isfinite(c.p_equiv) else '-',
             format_p(c.p_equiv_adj) if math.isfinite(c.p_equiv_adj) else '-', c.note] for c in claims]
    return md_table(['claim', 'IAGSTA median [95 % CI]', 'AGSTA median [95 % CI]', 'p', 'Holm p', 'TOST p',
                'TOST Holm p', 'note'], rows)


def mc_figure_set(mc: MonteCarlo, results=(), prefix: str = 'montecarlo') -> dict[str, Figure]:
    """The figures of `mc_figures`, not yet written: name under the figures directory
    (``<prefix>/box_<metric>.png``, ``<prefix>/gains_<scenario>.png``) -> figure."""
    bags = bag_values(results)
    figs: dict[str, Figure] = {}
    scenarios = list(mc.seeds)
    for m, (title, unit) in METRICS.items():
        values = {(sc, axis, law.upper()): mc.metric(sc, law, f'{m}_{axis}')
                  for sc in scenarios for axis in AXES for law in LAWS}
        bag = {(sc, axis, law.upper()): bags[(sc, law, f'{m}_{axis}')]
               for sc in scenarios for axis in AXES for law in LAWS if (sc, law, f'{m}_{axis}') in bags}
        label = 'node suite (bag)'
        figs[f'{prefix}/box_{m}.png'] = metric_boxes(title, unit, scenarios, AXES, values, bag, bag_label=label)
    for sc in scenarios:
        k1 = {law.upper(): mc.k1[(sc, law)] for law in LAWS if (sc, law) in mc.k1}
        if k1:
            figs[f'{prefix}/gains_{sc}.png'] = gain_band(sc, mc.t_gain, k1, AXES)
    return figs


def mc_figures(mc: MonteCarlo, out: Path, results=(), prefix: str = 'montecarlo') -> list[Path]:
    """Box plots per metric (the bags as diamonds) and the k1 bands per scenario, as PNGs."""
    return [plots.save(fig, out / name) for name, fig in mc_figure_set(mc, results, prefix).items()]


def mc_section(mc: MonteCarlo, results=(), defaults: MonteCarlo | None = None,
               comparison: Comparison | None = None, tables: PaperTables | None = None,
               screening: str | Path | None = None) -> dict[str, Any]:
    """The Markdown parts of the section: 'claims' (the first screen: the claims table, then
    the declared comparison) and 'detail' (the rest). `screening`: the factor screening's
    summary (default `SCREENING_SUMMARY`), whose reason per claim id the table shows."""
    comparison = comparison or load_comparison()
    tables = tables or load_paper_tables()
    summary = Path(screening) if screening is not None else SCREENING_SUMMARY
    reasons = screening_reasons(summary)
    claims = mc_claims(mc, comparison, tables)
    second = mc_claims(defaults, comparison, tables) if defaults is not None else None
    n = min(len(s) for s in mc.seeds.values())
    failed = mc.failed()
    root = config_dir().parent
    where = Path(comparison.where)
    where_s = where.relative_to(root).as_posix() if where.is_relative_to(root) else str(where)
    summary_s = summary.relative_to(root).as_posix() if summary.is_relative_to(root) else str(summary)
    judged = {c.id for c in claims}
    unjudged = [s.id for s in CLAIMS if s.scenario in mc.seeds and s.id not in judged]
    intro = [f'{n} paired seeds per scenario and law on the batch core, plant profile `{mc.profile}`, gains: '
             f'{mc.gains_label}. Ours: IAGSTA - AGSTA, the Hodges-Lehmann shift as a share of AGSTA\'s median '
             '[95 % interval] (in the metric\'s unit in brackets), tracking errors on the pose the controller sees '
             f'as in the paper; for a gain claim the share of seeds [95 % Wilson interval]. Holm over the '
             f'{len(claims)} claims, alpha = {comparison.alpha:g}; margins and tests declared in `{where_s}` (below).'
             + (f' Not judged on these runs: {", ".join(f"`{i}`" for i in unjudged)} (too few seeds, or no push '
                f'{comparison.push["after"]:g} s before the end).' if unjudged else '')
             + (f' **{len(failed)} cases failed** (left out of their pairs).' if failed else '')]
    legend = ['Verdicts (docs/statistics.md): **reproduced**: significant in the claimed direction, the whole '
              'interval beyond the margin; **same sign, negligible**: significant in the claimed direction, the '
              'shift inside the margin; **equivalent**: the two one-sided tests (TOST) put the effect within '
              '+-margin; **opposite**: significant the other way, the whole interval beyond the margin; '
              '**inconclusive**: none of these. A gain claim is a two-sided binomial test of the share of seeds '
              f'against {comparison.share_threshold:.0%}: reproduced above it, opposite below. The reason column is '
              f'the factor screening\'s (`{summary_s}`'
              + (')' if reasons else ', not there yet: every claim reads "not screened")') + '.']
    lab = f' ({defaults.gains_label})' if defaults is not None else ''
    out = {'claims': intro + [''] + claims_table(claims, second, lab, reasons) + [
        '', *legend, '', f'The comparison (`{where_s}`, read by the analysis):', '', *comparison.lines()],
        'detail': ['### The claims in detail', '', *claims_detail(claims), '',
                   "### Beside the paper's Tables I-IV, like with like", '', *like_with_like(mc, tables), '',
                   '### Metrics over the seeds (exploratory)', '',
                   'No margin and no verdict: the Holm p is over the rows of this table.', '',
                   *metric_table(mc), '']}
    if results:
        out['detail'] += ['### The node-suite runs among the seeds', '',
                          'A bag inside the 2.5-97.5 % of its case is an ordinary seed of the batch distribution; '
                          'the batch value of the same seed shows how closely the two paths agree.', '',
                          *bag_check(mc, results), '']
    if defaults is not None:
        out['detail'] += ['### How much tuning matters (exploratory)', '',
                          'No margin and no verdict: the Holm p is over the rows of this table.', '',
                          *tuning_table(mc, defaults), '']
    if failed:
        out['detail'] += ['Failed cases: ' + '; '.join(f'{r["scenario"]} {r["controller"]} seed {r["seed"]}: '
                                                       f'{r["status"]} ({r["reason"]})' for r in failed[:20]), '']
    return out
