"""The paper job's comparison, declared before any run, and the paper's numbers it is judged
against (ROS-free):

* `CLAIMS` / `CLAIM_IDS`: the claims of the first screen and their ids, the one place they
  are defined (the factor screening keys its summary, docs/screening-summary.json, by them);
* `load_comparison`: config/experiment/comparison.yaml, the margin of practical relevance
  per claimed metric, the level, the tests and the correction, each with its reason;
* `load_paper_tables`: config/experiment/paper_tables.yaml, the paper's Tables I-IV;
* `screening_reasons`: the one-line reason per claim id of the screening summary.

docs/statistics.md describes how they are used.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from auv_control.config.paths import load_config_file
from auv_control.errors import ConfigError

__all__ = ['CLAIMS', 'CLAIM_IDS', 'ClaimSpec', 'Comparison', 'Margin', 'PaperRow', 'PaperTables',
           'comparison_from', 'load_comparison', 'load_paper_tables', 'screening_reasons']


@dataclass(frozen=True)
class ClaimSpec:
    """One claim of the paper as the Monte Carlo judges it.

    kind: 'metric' (IAGSTA - AGSTA of `metric` per seed, claimed sign `direction`: 'less'
    means IAGSTA lower), 'settle' (IAGSTA's share of seeds whose gains settle), 'grow'
    (AGSTA's share whose gains keep growing), 'push' (IAGSTA's share whose depth k1 rises and
    falls again after every push the run covers). `source` is where the paper shows it."""

    id: str
    scenario: str
    kind: str
    text: str
    source: str
    metric: str = ''
    direction: str = ''

    @property
    def axis(self) -> str:
        return self.metric.rpartition('_')[2]


def _scenario_claims(sc: str, settle_fig: str, grow_fig: str, table_row: int) -> tuple[ClaimSpec, ...]:
    t = f'scenario {table_row}'
    return (
        ClaimSpec(f'{sc}:gains_settle', sc, 'settle', "IAGSTA's gains settle", settle_fig),
        ClaimSpec(f'{sc}:gains_grow', sc, 'grow', "AGSTA's gains keep growing", grow_fig),
        ClaimSpec(f'{sc}:int_z', sc, 'metric', 'IAGSTA spends less depth thrust (INT)', f'Table IV, {t}', 'int_z',
                  'less'),
        ClaimSpec(f'{sc}:int_psi', sc, 'metric', 'IAGSTA spends less yaw torque (INT)', f'Table IV, {t}', 'int_psi',
                  'less'),
        ClaimSpec(f'{sc}:rmse_z', sc, 'metric', 'IAGSTA tracks depth better (RMSE)', f'Table I, {t}', 'rmse_z',
                  'less'),
        ClaimSpec(f'{sc}:rmse_psi', sc, 'metric', 'AGSTA tracks yaw slightly better (RMSE)', f'Table I, {t}',
                  'rmse_psi', 'greater'),
    )


#: The claims of the first screen, in its order. Ids: `<scenario>:<metric>_<axis>` for the
#: metric claims, `<scenario>:gains_settle` / `<scenario>:gains_grow` for the two halves of a
#: gain claim, `pushes:gains_react` for the push claim.
CLAIMS: tuple[ClaimSpec, ...] = (
    *_scenario_claims('nominal', 'Fig. 4', 'Fig. 3', 1),
    *_scenario_claims('parametric', 'Fig. 8', 'Fig. 7', 2),
    ClaimSpec('pushes:gains_react', 'pushes', 'push', "IAGSTA's depth k1 rises and falls again after each push",
              'Fig. 10'),
)
CLAIM_IDS: tuple[str, ...] = tuple(c.id for c in CLAIMS)
#: the metrics that need a margin: those of the metric claims
CLAIMED_METRICS: tuple[str, ...] = tuple(dict.fromkeys(c.metric for c in CLAIMS if c.kind == 'metric'))


@dataclass(frozen=True)
class Margin:
    """The margin of practical relevance of one metric: absolute (in `unit`) or relative (a
    share of the baseline's median, applied as an absolute margin)."""

    metric: str
    kind: str
    value: float
    unit: str
    reason: str

    def absolute(self, baseline_median: float) -> float:
        """The margin in the metric's unit; a relative one is value x |baseline median|."""
        return self.value * abs(baseline_median) if self.kind == 'relative' else self.value

    def describe(self) -> str:
        return f'{self.value:.0%} of AGSTA\'s median' if self.kind == 'relative' else f'{self.value:g} {self.unit}'


@dataclass(frozen=True)
class Comparison:
    """config/experiment/comparison.yaml, checked; `where` is the file it came from."""

    alpha: float
    margins: Mapping[str, Margin]
    settled_drift: float
    growing_drift: float
    share_threshold: float
    push: Mapping[str, float]  # rise, peak_within (s), after (s)
    signal: str
    confidence: float
    raw: Mapping[str, Any]
    where: str

    def lines(self) -> list[str]:
        """The declared comparison as Markdown bullets, each with its reason (the report prints them)."""
        r = self.raw
        t = r['tests']
        out = [f'* alpha = {self.alpha:g}: {r["alpha"]["reason"]}',
               f'* correction: {r["correction"]["method"]} over {r["correction"]["family"]}: '
               f'{r["correction"]["reason"]}']
        for name, label in (('difference', 'difference test'), ('equivalence', 'equivalence test'),
                            ('effect', 'effect and interval'), ('share', 'share test')):
            out.append(f'* {label}: {t[name]["method"]}: {t[name]["reason"]}')
        out.append(f'* beyond the margin: rule `{t["beyond_margin"]["rule"]}`: {t["beyond_margin"]["reason"]}')
        out.append(f'* error signal: {self.signal}: {r["signal"]["reason"]}')
        for m in self.margins.values():
            out.append(f'* margin {m.metric}: {m.describe()}: {m.reason}')
        for key in ('settled_drift', 'growing_drift', 'share_threshold'):
            g = r['gains'][key]
            out.append(f'* {key} = {g["value"]:g}: {g["reason"]}')
        p = self.push
        out.append(f'* push: rise {p["rise"]:g}, peak within {p["peak_within"]:g} s, after {p["after"]:g} s: '
                   f'{r["gains"]["push"]["reason"]}')
        return out


def _entry(where: str, data: Mapping, key: str, parent: str = '') -> Mapping:
    v = data.get(key)
    name = f'{parent}.{key}' if parent else key
    if not isinstance(v, Mapping):
        raise ConfigError(f'{where}: {name} must be a mapping, got {v!r}')
    if not isinstance(v.get('reason'), str) or not v['reason'].strip():
        raise ConfigError(f'{where}: {name}.reason must be a one-line reason')
    return v


def _number(where: str, key: str, v: Any, lo: float = 0.0, hi: float = math.inf) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not lo < v < hi:
        raise ConfigError(f'{where}: {key} must be a number in ({lo:g}, {hi:g}), got {v!r}')
    return float(v)


_METHODS = {'difference': 'wilcoxon_signed_rank', 'equivalence': 'tost_wilcoxon', 'effect': 'hodges_lehmann',
            'share': 'binomial'}


def comparison_from(data: Any, where: str) -> Comparison:
    """Comparison from a mapping of the file's form; ConfigError naming the file and key of a
    missing or malformed entry (a claimed metric without a margin, a margin <= 0, a test or
    correction the analysis does not implement)."""
    if not isinstance(data, Mapping):
        raise ConfigError(f'{where}: must be a mapping')
    alpha = _number(where, 'alpha.value', _entry(where, data, 'alpha').get('value'), 0.0, 1.0)
    corr = _entry(where, data, 'correction')
    if corr.get('method') != 'holm' or not isinstance(corr.get('family'), str):
        raise ConfigError(f'{where}: correction.method must be holm (with a family), got {corr.get("method")!r}')
    tests = data.get('tests')
    if not isinstance(tests, Mapping):
        raise ConfigError(f'{where}: tests must be a mapping')
    for name, method in _METHODS.items():
        t = _entry(where, tests, name, 'tests')
        if t.get('method') != method:
            raise ConfigError(f'{where}: tests.{name}.method must be {method}, got {t.get("method")!r}')
    confidence = _number(where, 'tests.effect.confidence', tests['effect'].get('confidence'), 0.0, 1.0)
    if _entry(where, tests, 'beyond_margin', 'tests').get('rule') != 'ci':
        raise ConfigError(f'{where}: tests.beyond_margin.rule must be ci, got {tests["beyond_margin"].get("rule")!r}')
    signal = _entry(where, data, 'signal').get('error')
    if signal not in ('estimate', 'truth'):
        raise ConfigError(f'{where}: signal.error must be estimate or truth, got {signal!r}')
    raw_margins = data.get('margins')
    if not isinstance(raw_margins, Mapping):
        raise ConfigError(f'{where}: margins must be a mapping of metric -> margin')
    margins = {}
    for metric in CLAIMED_METRICS:
        if metric not in raw_margins:
            raise ConfigError(f'{where}: margins.{metric} missing (every claimed metric needs a margin)')
        m = _entry(where, raw_margins, metric, 'margins')
        kind = m.get('kind')
        if kind not in ('absolute', 'relative'):
            raise ConfigError(f'{where}: margins.{metric}.kind must be absolute or relative, got {kind!r}')
        value = _number(where, f'margins.{metric}.value', m.get('value'))
        unit = m.get('unit', '')
        if kind == 'absolute' and not (isinstance(unit, str) and unit):
            raise ConfigError(f'{where}: margins.{metric}.unit missing (an absolute margin has a unit)')
        margins[metric] = Margin(metric, kind, value, str(unit), m['reason'])
    unknown = sorted(set(raw_margins) - set(CLAIMED_METRICS))
    if unknown:
        raise ConfigError(f'{where}: margins.{unknown[0]} is not a claimed metric ({", ".join(CLAIMED_METRICS)})')
    gains = data.get('gains')
    if not isinstance(gains, Mapping):
        raise ConfigError(f'{where}: gains must be a mapping')
    g = {k: _number(where, f'gains.{k}.value', _entry(where, gains, k, 'gains').get('value'), 0.0, hi)
         for k, hi in (('settled_drift', math.inf), ('growing_drift', math.inf), ('share_threshold', 1.0))}
    push = _entry(where, gains, 'push', 'gains')
    p = {k: _number(where, f'gains.push.{k}', push.get(k)) for k in ('rise', 'peak_within', 'after')}
    if p['peak_within'] > p['after']:
        raise ConfigError(f'{where}: gains.push.peak_within must be <= gains.push.after')
    return Comparison(alpha, margins, g['settled_drift'], g['growing_drift'], g['share_threshold'], p, signal,
                      confidence, data, where)


def load_comparison(path: str | Path | None = None) -> Comparison:
    """config/experiment/comparison.yaml (or `path`), checked."""
    data, p = load_config_file(path or 'comparison', 'experiment', 'comparison')
    return comparison_from(data, str(p))


@dataclass(frozen=True)
class PaperRow:
    """One cell pair of the paper's Tables I-IV: the same metric, scenario and axis for both laws."""

    table: str
    metric: str
    scenario: int
    axis: str
    iagsta: float
    agsta: float | None
    unit: str
    repeats: str = ''

    def cite(self) -> str:
        """'Table IV, scenario 1, depth'."""
        return f'Table {self.table}, scenario {self.scenario}, {"depth" if self.axis == "z" else "yaw"}'

    def effect(self) -> str:
        """'Table IV, scenario 1, depth: 2824 vs 17295 N, ratio 0.16, -84 %'."""
        if self.agsta is None:
            return f'{self.cite()}: {self.iagsta:g} {self.unit} (AGSTA N.C.)'
        ratio = self.iagsta / self.agsta
        return (f'{self.cite()}: {self.iagsta:g} vs {self.agsta:g} {self.unit}, ratio {ratio:.2f}, '
                f'{ratio - 1:+.0%}')


@dataclass(frozen=True)
class PaperTables:
    """The paper's Tables I-IV by (scenario name, metric, axis)."""

    rows: Mapping[tuple[str, str, str], PaperRow]
    where: str

    def get(self, scenario: str, metric: str, axis: str) -> PaperRow | None:
        return self.rows.get((scenario, metric, axis))


def load_paper_tables(path: str | Path | None = None) -> PaperTables:
    """config/experiment/paper_tables.yaml (or `path`), checked: every row names its table,
    metric, scenario, axis, both laws' values (AGSTA may be null: N.C.) and a unit."""
    data, p = load_config_file(path or 'paper_tables', 'experiment', 'paper tables')
    where = str(p)
    if not isinstance(data, Mapping) or not isinstance(data.get('rows'), list) \
            or not isinstance(data.get('scenarios'), Mapping):
        raise ConfigError(f'{where}: must hold scenarios (number -> name) and rows (a list)')
    names = data['scenarios']
    rows: dict[tuple[str, str, str], PaperRow] = {}
    for i, r in enumerate(data['rows']):
        key = f'rows[{i}]'
        if not isinstance(r, Mapping):
            raise ConfigError(f'{where}: {key} must be a mapping')
        missing = [k for k in ('table', 'metric', 'scenario', 'axis', 'iagsta', 'agsta', 'unit') if k not in r]
        if missing:
            raise ConfigError(f'{where}: {key}.{missing[0]} missing')
        if r['scenario'] not in names or r['axis'] not in ('z', 'psi'):
            raise ConfigError(f'{where}: {key}: scenario {r["scenario"]!r} or axis {r["axis"]!r} unknown')
        for law in ('iagsta', 'agsta'):
            v = r[law]
            if not (v is None and law == 'agsta') and (isinstance(v, bool) or not isinstance(v, (int, float))):
                raise ConfigError(f'{where}: {key}.{law} must be a number{" or null" if law == "agsta" else ""}, '
                                  f'got {v!r}')
        row = PaperRow(str(r['table']), str(r['metric']), int(r['scenario']), str(r['axis']), float(r['iagsta']),
                       None if r['agsta'] is None else float(r['agsta']), str(r['unit']), str(r.get('repeats', '')))
        k3 = (str(names[r['scenario']]), row.metric, row.axis)
        if k3 in rows:
            raise ConfigError(f'{where}: {key} repeats {k3}')
        rows[k3] = row
    return PaperTables(rows, where)


def screening_reasons(path: str | Path) -> dict[str, str]:
    """claim id -> the screening summary's one-line reason (docs/screening-summary.json);
    empty when the file does not exist. ConfigError when it exists but is not of the form
    {"claims": {"<claim id>": {"reason": "...", ...}}, ...}."""
    p = Path(path)
    if not p.is_file():
        return {}
    try:
        data = json.loads(p.read_text())
    except (OSError, ValueError) as err:
        raise ConfigError(f'{p}: screening summary not readable ({err})') from None
    claims = data.get('claims') if isinstance(data, dict) else None
    if not isinstance(claims, dict):
        raise ConfigError(f'{p}: claims must be a mapping of claim id -> entry')
    out = {}
    for cid, entry in claims.items():
        reason = entry.get('reason') if isinstance(entry, dict) else None
        if isinstance(reason, str) and reason.strip():
            out[str(cid)] = ' '.join(reason.split())
    return out
