"""The paper job's Monte Carlo tables beside the claims: the paper's Tables I-IV next to ours
on the same signals (like with like), the metric distributions (exploratory), where the
node-suite runs fall among the seeds, and how much tuning matters; with the small helpers
that the claims table (`auv_sim.experiment.paper_mc`) shares.

The statistics are `auv_control.analysis.statistics` (docs/statistics.md); the runs are
`auv_sim.experiment.montecarlo`.
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from auv_control.analysis.comparison import PaperTables
from auv_control.analysis.statistics import format_p, holm, paired_test, percentile_of, spread
from auv_sim.experiment.montecarlo import LAWS, MonteCarlo

__all__ = ['AXES', 'AXIS_NAME', 'METRICS', 'bag_check', 'bag_values', 'fmt_g', 'implied_lengths', 'like_with_like',
           'md_table', 'median_ci', 'metric_table', 'paired_values', 'tuning_table']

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


def paired_values(mc: MonteCarlo, sc: str, name: str) -> tuple[np.ndarray, np.ndarray]:
    a, b = mc.metric(sc, 'iagsta', name), mc.metric(sc, 'agsta', name)
    ok = np.isfinite(a) & np.isfinite(b)  # a seed counts only when both laws ran on it
    return a[ok], b[ok]


def fmt_g(v: float) -> str:
    return f'{v:.4g}'


def median_ci(x: np.ndarray) -> str:
    s = spread(x)
    return f'{fmt_g(s.median)} [{fmt_g(s.ci_lo)}, {fmt_g(s.ci_hi)}]'


def md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    return ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header),
            *('| ' + ' | '.join(r) + ' |' for r in rows)]


def metric_table(mc: MonteCarlo) -> list[str]:
    """Per scenario, metric and axis: median [bootstrap CI] and 2.5-97.5 % of each law, the
    paired shift and p, and the Holm p over the rows of the table (exploratory: no margin,
    no verdict)."""
    rows, ps = [], []
    for sc in mc.seeds:
        for m, (title, unit) in METRICS.items():
            for axis in AXES:
                a, b = paired_values(mc, sc, f'{m}_{axis}')
                if a.size < 2:
                    continue
                sa, sb, t = spread(a), spread(b), paired_test(a, b)
                ps.append(t.p)
                rows.append([sc, f'{title} {AXIS_NAME[axis]} ({unit[axis]})', str(a.size),
                             f'{fmt_g(sa.median)} [{fmt_g(sa.ci_lo)}, {fmt_g(sa.ci_hi)}]',
                             f'{fmt_g(sa.q_lo)} - {fmt_g(sa.q_hi)}',
                             f'{fmt_g(sb.median)} [{fmt_g(sb.ci_lo)}, {fmt_g(sb.ci_hi)}]',
                             f'{fmt_g(sb.q_lo)} - {fmt_g(sb.q_hi)}',
                             f'{fmt_g(t.hl)} [{fmt_g(t.hl_lo)}, {fmt_g(t.hl_hi)}]', format_p(t.p)])
    for r, h in zip(rows, holm(ps), strict=True):
        r.append(format_p(float(h)))
    return md_table(['scenario', 'metric', 'seeds', 'IAGSTA median [95 % CI]', 'IAGSTA 2.5-97.5 %',
                'AGSTA median [95 % CI]', 'AGSTA 2.5-97.5 %', 'IAGSTA - AGSTA (HL [95 % CI])', 'Wilcoxon p',
                'Holm p (this table)'], rows)


def _ratio(a: float, b: float | None) -> str:
    return 'N.C.' if b is None or b == 0 or not math.isfinite(b) else f'{a / b:.2f}'


def _medians(mc: MonteCarlo, sc: str, col: str) -> tuple[float, float]:
    out = []
    for law in LAWS:
        x = mc.metric(sc, law, col)
        x = x[np.isfinite(x)]
        out.append(float(np.median(x)) if x.size else math.nan)
    return out[0], out[1]


def _pair_cell(a: float, b: float) -> str:
    return f'{fmt_g(a)} / {fmt_g(b)} ({_ratio(a, b)})'


def implied_lengths(tables: PaperTables) -> list[float]:
    """ISE / RMSE^2 per law and cell of the paper's Tables I and II: by eqs 45-46 the run
    length in s if both are of one error signal at one rate (N dt = T)."""
    out = []
    for (sc, metric, axis), row in tables.rows.items():
        if metric != 'ise' or row.repeats:
            continue
        r = tables.get(sc, 'rmse', axis)
        if r is None:
            continue
        for ise_v, rmse_v in ((row.iagsta, r.iagsta), (row.agsta, r.agsta)):
            if ise_v is not None and rmse_v:
                out.append(ise_v / rmse_v ** 2)
    return out


def like_with_like(mc: MonteCarlo, tables: PaperTables) -> list[str]:
    """The paper's Tables I-IV beside ours on the same signals: tracking errors on the
    controller's pose (as the paper) and on the true pose, INT at our rate and as mean |tau|
    = INT / N; medians over the seeds, IAGSTA / AGSTA (ratio)."""
    from auv_sim.batch.loop import DEFAULT_LOOP
    rate = 1.0 / DEFAULT_LOOP.dt
    rows = []
    for sc in ('nominal', 'parametric', 'pushes'):
        if sc not in mc.seeds:
            continue
        for m in ('rmse', 'ise', 'iae', 'int'):
            for axis in AXES:
                row = tables.get(sc, m, axis)
                if row is None or row.repeats:
                    continue
                paper = f'{row.iagsta:g} / {row.agsta:g} ({_ratio(row.iagsta, row.agsta)})' if row.agsta \
                    is not None else f'{row.iagsta:g} / N.C.'
                if m == 'int':
                    ours_a = f'INT at {rate:g} Hz: {_pair_cell(*_medians(mc, sc, f"int_{axis}"))}'
                    ours_b = f'mean abs tau = INT / N: {_pair_cell(*_medians(mc, sc, f"tau_mean_{axis}"))}'
                else:
                    ours_a = _pair_cell(*_medians(mc, sc, f'{m}_hat_{axis}'))
                    ours_b = f'true pose: {_pair_cell(*_medians(mc, sc, f"{m}_{axis}"))}'
                rows.append([sc, f'{METRICS[m][0]} {AXIS_NAME[axis]} ({row.unit})', row.cite(), paper, ours_a,
                             ours_b])
    lengths = implied_lengths(tables)
    n = _medians(mc, next(iter(mc.seeds)), 'samples')[0] if mc.seeds else math.nan
    head = [
        'The paper computes every metric on what its controller sees: depth from the pressure sensor, yaw from the '
        'IMU (a pool has no truth); its INT [P eq. 48] sums |tau| over the control samples at a rate the paper does '
        f'not state. Ours: the tracking errors on the controller\'s pose (`eta_hat`, the claims\' signal) and on '
        f'the true pose; INT over our {rate:g} Hz control samples (N = {n:.0f} per run) and as mean |tau| = INT / N, '
        'free of the rate. Medians over the seeds, IAGSTA / AGSTA (ratio).',
        '']
    if lengths:
        head += [f'The paper\'s own numbers do not give its rate: by eqs 45-46, ISE / RMSE^2 is the run length '
                 f'when both are of one error at one rate, and Tables II / I give {min(lengths):.2g} to '
                 f'{max(lengths):.2g} s over its {len(lengths)} cells, so the tables are not all of one signal at '
                 'one rate (and its scenario-3 rows of Tables II-IV repeat Table I). Compare ratios, not levels.', '']
    return head + md_table(['scenario', 'metric', "paper's table, row", 'paper IAGSTA / AGSTA (ratio)',
                       "ours, as the paper (controller's pose; INT at our rate)", 'ours, other signal'], rows)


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
        rows.append([sc, law.upper(), f'{METRICS[m][0]} {AXIS_NAME[axis]}', fmt_g(v), fmt_g(seed0),
                     f'{(v - seed0) / seed0:+.2%}' if seed0 else 'N.C.', f'{pct:.0f}',
                     'yes' if inside else '**no**'])
    head = [f'{len(rows)} bag metrics; {outside} outside the 2.5-97.5 % of the batch seeds (plant profile '
            f'`{mc.profile}` on both paths).', '']
    return head + md_table(['scenario', 'law', 'metric', 'bag (node suite)', 'batch, same seed', 'bag vs batch',
                       'percentile of the bag among the seeds', 'inside 2.5-97.5 %'], rows)


def tuning_table(tuned: MonteCarlo, defaults: MonteCarlo) -> list[str]:
    """How much tuning matters: per case, median with the defaults and with the tuned gains,
    the paired shift (tuned - defaults, same seeds), its p and the Holm p over the rows of the
    table (exploratory: no margin, no verdict)."""
    rows, ps = [], []
    for sc in tuned.seeds:
        for law in LAWS:
            for name in ('rmse_z', 'rmse_psi', 'int_z', 'int_psi', 'rms_above_1hz_z', 'rms_above_1hz_psi'):
                a, b = tuned.metric(sc, law, name), defaults.metric(sc, law, name)
                ok = np.isfinite(a) & np.isfinite(b)
                if ok.sum() < 2:
                    continue
                t = paired_test(a[ok], b[ok])
                ps.append(t.p)
                m, axis = name.rsplit('_', 1)
                rows.append([sc, law.upper(), f'{METRICS[m][0]} {AXIS_NAME[axis]}', fmt_g(float(np.median(b[ok]))),
                             fmt_g(float(np.median(a[ok]))), f'{fmt_g(t.hl)} [{fmt_g(t.hl_lo)}, {fmt_g(t.hl_hi)}]',
                             format_p(t.p)])
    for r, h in zip(rows, holm(ps), strict=True):
        r.append(format_p(float(h)))
    return md_table(['scenario', 'law', 'metric', 'median, defaults', 'median, tuned',
                     'tuned - defaults (HL [95 % CI])', 'Wilcoxon p', 'Holm p (this table)'], rows)
