"""The factor screening's analysis (docs/screening.md): per design point and claim the
IAGSTA-AGSTA effect, the Morris indices per claim (SALib), the generated reason and
paper-region lines, and the figures.

Claims (`CLAIMS`: the paper job's claims of auv_control.analysis.comparison on the screened
scenarios, ids `<scenario>:<metric>_<axis>` and `<scenario>:gains_settle|grow`):
* a metric claim's effect at a point is the Hodges-Lehmann shift of a - b over the seeds on
  which both laws ran (a the compared law, b the baseline), over |median(b)|: the paper job's
  relative paired effect (auv_sim.experiment.paper_mc._metric_evidence);
* `gains_settle` is the share of those seeds on which the compared law's k1 drift is within
  +-settled_drift on both axes, `gains_grow` the share on which the baseline's k1 drift
  exceeds growing_drift on both axes (the thresholds of config/experiment/comparison.yaml, the
  paper job's gain claims).
The paper's value of a metric claim is (IAGSTA - AGSTA) / AGSTA of its row of Tables I-IV
(config/experiment/paper_tables.yaml); of a gain claim 1 (its single runs: Figs 3-4, 7-8).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from auv_control.analysis.comparison import CLAIMS as COMPARED_CLAIMS
from auv_control.analysis.comparison import load_comparison, load_paper_tables
from auv_sim.experiment.screen_design import Screening

__all__ = ['CLAIMS', 'ClaimIndex', 'claim_ids', 'effects', 'headline', 'indices', 'paper_effects', 'paper_region',
           'reason', 'summary']

#: the paper job's claims that a screening point can judge: the metric claims and both halves of
#: the gain claims (the push claim needs the pushes scenario's schedule)
_SPECS = tuple(c for c in COMPARED_CLAIMS if c.kind in ('metric', 'settle', 'grow'))
CLAIMS = tuple(c.id for c in _SPECS)
METRICS = tuple(dict.fromkeys(c.metric for c in _SPECS if c.kind == 'metric'))
GAIN_CLAIMS = ('gains_settle', 'gains_grow')
TITLE = {'int_z': 'INT depth', 'int_psi': 'INT yaw', 'rmse_z': 'RMSE depth', 'rmse_psi': 'RMSE yaw',
         'gains_settle': 'share of seeds whose IAGSTA k1 settles',
         'gains_grow': 'share of seeds whose AGSTA k1 keeps growing'}


def claim_ids(s: Screening) -> list[str]:
    return [c.id for c in _SPECS if c.scenario in s.scenarios]


def is_share(claim: str) -> bool:
    return claim.split(':')[1] in GAIN_CLAIMS


def paper_effects() -> dict[str, tuple[float, str]]:
    """claim -> (the paper's effect, its source)."""
    tables = load_paper_tables()
    out: dict[str, tuple[float, str]] = {}
    for c in _SPECS:
        if c.kind != 'metric':
            out[c.id] = (1.0, c.source)
            continue
        row = tables.get(c.scenario, c.metric.rpartition('_')[0], c.axis)
        if row is not None and row.agsta:
            out[c.id] = ((row.iagsta - row.agsta) / row.agsta, row.effect())
    return out


def _point_effects(rows: Sequence[Mapping[str, Any]], s: Screening, sc: str) -> dict[str, float]:
    from auv_control.analysis.statistics import paired_test
    crit = load_comparison()
    a_law, b_law = s.laws
    by = {law: {r['seed']: r for r in rows if r['scenario'] == sc and r['controller'] == law
                and r['status'] == 'ok'} for law in s.laws}
    seeds = sorted(set(by[a_law]) & set(by[b_law]))
    out: dict[str, float] = {f'{sc}:pairs': float(len(seeds))}
    for m in METRICS:
        a = np.array([float(by[a_law][x][m]) for x in seeds])
        b = np.array([float(by[b_law][x][m]) for x in seeds])
        ok = np.isfinite(a) & np.isfinite(b)
        eff = math.nan
        if ok.sum() >= 2:
            t = paired_test(a[ok], b[ok])
            eff = t.hl / max(abs(float(np.median(b[ok]))), 1e-300)
        out[f'{sc}:{m}'] = eff
    drift = {law: np.array([[float(by[law][x][f'k1_drift_{ax}']) for ax in ('z', 'psi')] for x in seeds])
             .reshape(len(seeds), 2) for law in s.laws}
    ok = np.all(np.isfinite(drift[a_law]), axis=1) & np.all(np.isfinite(drift[b_law]), axis=1)
    n = int(ok.sum())
    settle = np.all(np.abs(drift[a_law][ok]) < crit.settled_drift, axis=1)
    out[f'{sc}:gains_settle'] = float(settle.mean()) if n else math.nan
    out[f'{sc}:gains_grow'] = float(np.all(drift[b_law][ok] > crit.growing_drift, axis=1).mean()) if n else math.nan
    return out


def effects(rows: Sequence[Mapping[str, Any]], variant_of: Mapping[int, int], n_points: int,
            s: Screening) -> list[dict[str, float]]:
    """Per design point: every claim's effect (nan when fewer than two seeds ran on both laws),
    `<scenario>:pairs` (the seeds that count) and `failed` (cases that did not run)."""
    per: list[list[Mapping[str, Any]]] = [[] for _ in range(n_points)]
    for r in rows:
        per[variant_of[int(r['case'])]].append(r)
    out = []
    for pr in per:
        e: dict[str, float] = {'failed': float(sum(r['status'] != 'ok' for r in pr))}
        for sc in s.scenarios:
            e.update(_point_effects(pr, s, sc))
        out.append(e)
    return out


@dataclass(frozen=True)
class ClaimIndex:
    """Morris indices of one claim: per factor mu, mu*, sigma and mu*'s 95 % bootstrap half
    width, from the trajectories whose points all have the claim's effect."""

    claim: str
    factors: tuple[str, ...]
    mu: tuple[float, ...]
    mu_star: tuple[float, ...]
    sigma: tuple[float, ...]
    mu_star_conf: tuple[float, ...]
    trajectories: int

    def ranked(self) -> list[dict[str, Any]]:
        """Factors by mu* (largest first)."""
        order = sorted(range(len(self.factors)), key=lambda i: -self.mu_star[i] if math.isfinite(self.mu_star[i])
                       else math.inf)
        return [{'factor': self.factors[i], 'mu_star': self.mu_star[i], 'sigma': self.sigma[i], 'mu': self.mu[i],
                 'mu_star_conf': self.mu_star_conf[i]} for i in order]


def indices(s: Screening, X: np.ndarray, Y: np.ndarray, claim: str) -> ClaimIndex:
    """SALib's Morris analysis of one claim's effects Y (one per row of the unit sample X);
    a trajectory with a nan effect is left out (SALib needs whole trajectories)."""
    from SALib.analyze import morris
    k = len(s.factors)
    per = k + 1
    n_traj = X.shape[0] // per
    keep = [t for t in range(n_traj) if np.all(np.isfinite(Y[t * per:(t + 1) * per]))]
    nan = (math.nan,) * k
    if len(keep) < 2:
        return ClaimIndex(claim, tuple(s.names), nan, nan, nan, nan, len(keep))
    rows = np.concatenate([np.arange(t * per, (t + 1) * per) for t in keep])
    problem = {'num_vars': k, 'names': s.names, 'bounds': [[0.0, 1.0]] * k}
    res = morris.analyze(problem, X[rows], Y[rows], num_levels=s.num_levels, print_to_console=False,
                         seed=s.design_seed)
    def col(name: str) -> tuple[float, ...]:
        return tuple(float(v) for v in np.asarray(res[name], dtype=float))
    return ClaimIndex(claim, tuple(s.names), col('mu'), col('mu_star'), col('sigma'), col('mu_star_conf'), len(keep))


def _fmt(claim: str, v: float) -> str:
    return f'{v:.0%}' if is_share(claim) else f'{v:+.0%}'


def _direction(f, mu: float, towards: bool) -> str:
    where = 'towards' if towards else 'away from'
    if f.distribution == 'levels':
        return f'{where} the paper from {f.levels[0]} to {f.levels[-1]}'
    return f'{where} the paper as it rises over {f.span()}'


def reason(s: Screening, idx: ClaimIndex, Y: np.ndarray, paper: float, top: int = 3) -> str:
    """One line from the indices: the effect's median over the points against the paper's,
    then the factors by mu* with sigma and the direction (mu's sign against the gap)."""
    claim = idx.claim
    y = Y[np.isfinite(Y)]
    if y.size == 0 or not idx.ranked() or not math.isfinite(idx.ranked()[0]['mu_star']):
        return f'no indices: {y.size} of {Y.size} points have the effect (too few whole trajectories)'
    med = float(np.median(y))
    gap = paper - med
    unit = ' of share' if is_share(claim) else ' of effect'
    parts = []
    for i, r in enumerate(idx.ranked()[:top]):
        f = s.factor(r['factor'])
        mixed = ', nonlinear or interacting' if r['sigma'] > r['mu_star'] else ''
        towards = (r['mu'] > 0) == (gap > 0)
        head = 'moved most by' if i == 0 else 'then'
        parts.append(f'{head} {f.name} (mu* {r["mu_star"]:.2f}{unit if i == 0 else ""}, sigma {r["sigma"]:.2f}'
                     f'{mixed}; {_direction(f, r["mu"], towards)})')
    return (f'median {_fmt(claim, med)} over {y.size} points (paper {_fmt(claim, paper)}); ' + ', '.join(parts))


def headline(s: Screening, idx: ClaimIndex, Y: np.ndarray, points: Sequence[Mapping[str, Any]],
             paper: float) -> str:
    """The first screen's reason: the two factors of largest mu* and where the paper's size
    appears (the share of points, and the factor whose values there cover least of its range)."""
    claim = idx.claim
    ranked = [r for r in idx.ranked() if math.isfinite(r['mu_star'])]
    y = np.isfinite(Y)
    if not ranked or not y.any():
        return 'not screened: too few points with the effect'
    top = ' and '.join(f'{r["factor"]} (mu* {r["mu_star"]:.2f})' for r in ranked[:2])
    thr = s.paper_fraction * paper
    up = paper > 0 or is_share(claim)
    inside = ((Y >= thr) if up else (Y <= thr)) & y
    if not inside.any():
        best = float(np.nanmax(Y) if up else np.nanmin(Y))
        return (f'{top} move it most; half the paper\'s size is reached at none of {int(y.sum())} points '
                f'(closest {_fmt(claim, best)})')
    where = paper_region(s, claim, Y, points, paper, '').split('; there ', 1)[-1].split('; ')[0]
    return (f'{top} move it most; half the paper\'s size appears at {inside.sum() / y.sum():.0%} of the points'
            + ('' if where.startswith('every factor') else f', those with {where}'))


def paper_region(s: Screening, claim: str, Y: np.ndarray, points: Sequence[Mapping[str, Any]],
                 paper: float, source: str) -> str:
    """The region of the design where the effect reaches paper_fraction of the paper's: the
    share of points there and each factor's values among them (the factors whose values there
    cover less of their range first); or that none was found, with the closest point."""
    thr = s.paper_fraction * paper
    inside = (Y >= thr) if (paper > 0 or is_share(claim)) else (Y <= thr)
    inside &= np.isfinite(Y)
    cmp = '>=' if (paper > 0 or is_share(claim)) else '<='
    what = f'{TITLE[claim.split(":")[1]]} {cmp} {_fmt(claim, thr)} ({s.paper_fraction:g} of the paper\'s ' \
           f'{_fmt(claim, paper)}, {source})'
    ok = np.isfinite(Y)
    if not inside.any():
        if not ok.any():
            return f'{what}: no point has the effect'
        best = int(np.nanargmax(Y) if cmp == '>=' else np.nanargmin(Y))
        vals = ', '.join(f'{k} {_val(s.factor(k), v)}' for k, v in points[best].items())
        return f'{what}: none of {int(ok.sum())} points; closest {_fmt(claim, float(Y[best]))} at {vals}'
    idx = np.flatnonzero(inside)
    cover = []
    for f in s.factors:
        v = [points[int(i)][f.name] for i in idx]
        if f.distribution == 'levels':
            present = [lv for lv in f.levels if lv in v]
            frac = len(present) / len(f.levels)
            text = f'{f.name} {"/".join(map(str, present))}'
        else:
            lo, hi = min(v), max(v)
            if f.distribution == 'log':
                frac = math.log(hi / lo) / math.log(f.hi / f.lo) if hi > lo else 0.0
            else:
                frac = (hi - lo) / (f.hi - f.lo)
            unit = f' {f.unit}' if f.unit not in ('', '-') else ''
            text = f'{f.name} {_val(f, lo)}' + (f'-{_val(f, hi)}' if hi > lo else '') + unit
        cover.append((frac, text))
    narrowed = [t for frac, t in sorted(cover, key=lambda c: c[0]) if frac < 1.0]
    ranges = '; '.join(narrowed) if narrowed else 'every factor over its whole range'
    return f'{what}: {idx.size} of {int(ok.sum())} points ({idx.size / ok.sum():.0%}); there {ranges}'


def _val(f, v: Any) -> str:
    if f.distribution == 'levels':
        return str(v)
    return f'{v:.3g}'


def summary(s: Screening, command: str, date: str, design: Mapping[str, Any],
            idx: Mapping[str, ClaimIndex], Y: Mapping[str, np.ndarray],
            points: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """docs/screening-summary.json: per claim the first screen's reason (`headline`), the longer
    reading of the indices (`reason`), the factors by mu* and the paper region."""
    paper = paper_effects()
    claims = {}
    for claim, ci in idx.items():
        p, src = paper[claim]
        claims[claim] = {
            'reason': headline(s, ci, Y[claim], points, p),
            'detail': reason(s, ci, Y[claim], p),
            'top_factors': [{'factor': r['factor'], 'mu_star': _num(r['mu_star']), 'sigma': _num(r['sigma']),
                             'mu': _num(r['mu'])} for r in ci.ranked()],
            'paper_region': paper_region(s, claim, Y[claim], points, p, src),
        }
    return {'claims': claims, 'command': command, 'date': date, 'design': dict(design)}


def _num(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


# --------------------------------------------------------------------------- figures


def _axis_values(f, vals: Sequence[Any], rng: np.random.Generator, jitter: bool = False) -> np.ndarray:
    """Plot coordinates: levels at 0, 1, ... (jittered), values as they are or, with `jitter`,
    moved by up to 3 % of the range (Morris points sit on a grid and would hide each other)."""
    if f.distribution == 'levels':
        return np.array([f.levels.index(v) for v in vals], dtype=float) + rng.uniform(-0.15, 0.15, len(vals))
    x = np.asarray(vals, dtype=float)
    if not jitter:
        return x
    j = rng.uniform(-0.03, 0.03, len(vals))
    return x * (f.hi / f.lo) ** j if f.distribution == 'log' else x + (f.hi - f.lo) * j


def _set_axis(ax, f, which: str) -> None:
    from matplotlib.ticker import NullLocator
    set_label = ax.set_xlabel if which == 'x' else ax.set_ylabel
    set_label(f.label() + (', log scale' if f.distribution == 'log' else ''))
    set_ticks = ax.set_xticks if which == 'x' else ax.set_yticks
    if f.distribution == 'levels':
        set_ticks(range(len(f.levels)), [str(v) for v in f.levels])
    elif f.distribution == 'log':
        (ax.set_xscale if which == 'x' else ax.set_yscale)('log')
        ticks = np.geomspace(f.lo, f.hi, 5)
        set_ticks(ticks, [f'{t:.2g}' for t in ticks])
        (ax.xaxis if which == 'x' else ax.yaxis).set_minor_locator(NullLocator())


def claim_figure(s: Screening, claim: str, ci: ClaimIndex, Y: np.ndarray, points: Sequence[Mapping[str, Any]],
                 paper: float, path: Path) -> Path:
    """The effect against the most influential factor (the paper's value as a line) and the
    design points over the two most influential factors, coloured by the effect (the paper's
    value marked on the colour bar, points that reach paper_fraction of it ringed)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from matplotlib.colors import TwoSlopeNorm
    ranked = [r['factor'] for r in ci.ranked()]
    f1, f2 = s.factor(ranked[0]), s.factor(ranked[1])
    rng = np.random.default_rng(0)
    ok = np.isfinite(Y)
    scale = 100.0
    y = Y * scale
    unit = '% of seeds' if is_share(claim) else '% (IAGSTA vs AGSTA)'
    sc, m = claim.split(':')
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2))
    x1 = _axis_values(f1, [p[f1.name] for p in points], rng)
    a1.scatter(x1[ok], y[ok], s=14, alpha=0.7, color='tab:blue', label='design points')
    a1.axhline(paper * scale, color='tab:red', ls='--', label=f'paper {paper * scale:+.0f} %')
    a1.axhline(s.paper_fraction * paper * scale, color='tab:red', ls=':', lw=1,
               label=f'{s.paper_fraction:g} of the paper')
    if not is_share(claim):
        a1.axhline(0.0, color='0.5', lw=0.8)
    _set_axis(a1, f1, 'x')
    a1.set_ylabel(f'{TITLE[m]}, {unit}')
    a1.set_title(f'{sc}: {TITLE[m]} against {f1.name}', fontsize=10)
    a1.legend(fontsize=8, loc='best')
    x2 = _axis_values(f1, [p[f1.name] for p in points], rng, jitter=True)
    y2 = _axis_values(f2, [p[f2.name] for p in points], rng, jitter=True)
    lo, hi = float(np.nanmin(y[ok])) if ok.any() else -1.0, float(np.nanmax(y[ok])) if ok.any() else 1.0
    lo, hi = min(lo, paper * scale), max(hi, paper * scale)
    centre = 0.0 if lo < 0 < hi else 0.5 * (lo + hi)
    norm = TwoSlopeNorm(vcenter=centre, vmin=min(lo, centre - 1e-9), vmax=max(hi, centre + 1e-9))
    pts = a2.scatter(x2[ok], y2[ok], c=y[ok], cmap='coolwarm', norm=norm, s=26, edgecolors='none')
    thr = s.paper_fraction * paper
    reach = ok & ((Y >= thr) if (paper > 0 or is_share(claim)) else (Y <= thr))
    if reach.any():
        a2.scatter(x2[reach], y2[reach], s=70, facecolors='none', edgecolors='k', lw=1.0,
                   label=f'reaches {s.paper_fraction:g} of the paper')
        a2.legend(fontsize=8, loc='best')
    cb = fig.colorbar(pts, ax=a2)
    cb.set_label(f'{TITLE[m]}, {unit} (black line: paper)')
    cb.ax.axhline(paper * scale, color='k', lw=2.5)
    _set_axis(a2, f1, 'x')
    _set_axis(a2, f2, 'y')
    a2.set_title(f'the two factors of largest mu* ({ci.ranked()[0]["mu_star"]:.2f}, '
                 f'{ci.ranked()[1]["mu_star"]:.2f}); points jittered off the grid', fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def musigma_figure(s: Screening, idx: Mapping[str, ClaimIndex], path: Path) -> Path:
    """mu* against sigma per claim, one colour per factor (Morris' plane: far right moves the
    effect, high sigma against mu* means a nonlinear or interacting factor)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    claims = list(idx)
    ncol = 4
    nrow = -(-len(claims) // ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.0 * ncol, 3.3 * nrow + 0.8), squeeze=False)
    colours = plt.get_cmap('tab10')
    for ax, claim in zip(axes.flat, claims, strict=False):
        ci = idx[claim]
        for j, name in enumerate(ci.factors):
            ax.scatter(ci.mu_star[j], ci.sigma[j], color=colours(j % 10), s=30, label=name,
                       marker='o' if j < 10 else 's')
        lim = np.nanmax([*ci.mu_star, *ci.sigma, 1e-3]) * 1.1 if np.isfinite(ci.mu_star).any() else 1.0
        ax.plot([0, lim], [0, lim], color='0.7', lw=0.8, ls='--')
        ax.set_xlim(0, lim)
        ax.set_ylim(0, lim)
        sc, m = claim.split(':')
        what = 'share' if is_share(claim) else 'relative effect'
        ax.set_title(f'{sc}: {TITLE[m] if not is_share(claim) else m} ({ci.trajectories} traj.)', fontsize=9)
        ax.set_xlabel(f'mu* ({what} per range)', fontsize=8)
        ax.set_ylabel('sigma', fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(claims):]:
        ax.axis('off')
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc='lower center', ncol=min(len(labels), 9), fontsize=8)
    fig.suptitle('Morris screening: mu* (how much a factor moves the effect) against sigma (nonlinear or '
                 'interacting above the dashed line)', fontsize=10)
    fig.tight_layout(rect=(0, 0.06, 1, 0.96))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
