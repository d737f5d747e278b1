"""The paper's Tables I-IV from analysed runs, and their text forms: Markdown (with the
runs' facts), CSV per table, JSON of everything (ROS-free). One table per metric, rows =
scenario, columns = controller x axis; a missing combination reads ``N.C.`` as in the paper."""
from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

from auv_control.analysis import metrics
from auv_control.analysis.bag import format_times
from auv_control.analysis.report import (
    AXIS_INFO,
    CONTROLLER_ORDER,
    NOT_COMPUTED,
    SATURATION_REL_TOL,
    SCENARIO_ORDER,
    AxisResult,
    Cell,
    RunResult,
    run_labels,
)
from auv_control.config.params import AXES

__all__ = ['Table', 'csv_text', 'json_text', 'markdown', 'paper_tables']


@dataclass(frozen=True)
class Table:
    """One metric in the paper's layout.

    Attributes:
        key: File-name key (``'rmse'``).
        title: Heading.
        note: Units, equation, sample rate.
        columns: Column labels (controller x axis).
        rows: (scenario, one cell per column); None means not computed.
    """

    key: str
    title: str
    note: str
    columns: tuple[str, ...]
    rows: tuple[tuple[str, tuple[Cell, ...]], ...]


_METRICS: tuple[tuple[str, str, str, str], ...] = (
    ('rmse', 'RMSE', '[P eq. 45]', '{u}'),
    ('ise', 'ISE', '[P eq. 46]', '{u}^2 s'),
    ('iae', 'IAE', '[P eq. 47]', '{u} s'),
    ('int', 'INT', '[P eq. 48]', '{tu}'),
    ('itae', 'ITAE', 'integral of (t - t0) |e| dt', '{u} s^2'),
    ('max_error_after_settle', 'Max |error| after settling', 'max |e| after the settling time', '{u}'),
    ('chattering', 'Chattering', 'total variation of tau per second', '{tu}/s'),
    ('rms_above_1hz', 'Chatter rms above 1 Hz', 'rms of tau above 1 Hz (power spectrum)', '{tu}'),
    ('dominant_hz', 'Chatter dominant frequency', 'largest line of the spectrum of tau above 1 Hz', 'Hz'),
)
_GAINS: tuple[tuple[str, str, str], ...] = (
    ('k1_start', 'k1 start', 'start'), ('k1_max', 'k1 max', 'max'), ('k1_final', 'k1 final', 'final'),
    ('k1_growing', 'k1 still growing at the end', 'growing'),
    ('k2_start', 'k2 start', 'start'), ('k2_max', 'k2 max', 'max'), ('k2_final', 'k2 final', 'final'),
    ('k2_growing', 'k2 still growing at the end', 'growing'),
)


def _order(values: Sequence[str], known: Sequence[str]) -> list[str]:
    uniq = list(dict.fromkeys(values))
    return sorted(uniq, key=lambda v: (known.index(v) if v in known else len(known), v))


def _rates_note(results: Sequence[RunResult]) -> str:
    rates = sorted({round(r.control_rate_hz, 3) for r in results if r.control_rate_hz})
    if not rates:
        return 'control rate unknown'
    text = ', '.join(f'{x:g} Hz' for x in rates)
    return f'control samples at the controller/wrench rate ({text})' + (
        ': rates differ, INT values are not comparable' if len(rates) > 1 else '')


def paper_tables(results: Sequence[RunResult]) -> list[Table]:
    """Tables in the layout of the paper's Tables I-IV, one per metric, plus gains and
    thruster saturation time.

    Args:
        results: Analysed runs (any scenarios and controllers).

    Returns:
        Tables for RMSE, ISE, IAE, INT (the paper's), ITAE, max error after settling,
        chattering, the k1/k2 statistics (columns controller x axis) and saturation time
        (columns controller).
    """
    labels = run_labels(results)
    scenarios = _order([r.scenario for r in results], SCENARIO_ORDER)
    controllers = _order(labels, CONTROLLER_ORDER)
    axes = [a for a in AXES if any(x.axis == a for r in results for x in r.axes)]
    unit = {a: AXIS_INFO[a][1] for a in axes}  # of the error: m or deg
    index: dict[tuple[str, str], tuple[RunResult, dict[str, AxisResult]]] = {
        (r.scenario, lab): (r, {x.axis: x for x in r.axes}) for r, lab in zip(results, labels, strict=True)}
    columns = tuple(f'{c} {AXIS_INFO[a][0]}' for c in controllers for a in axes)

    def units(fmt: str) -> str:
        return 'units: ' + ', '.join(
            f'{AXIS_INFO[a][0]} {fmt.format(u=unit[a], tu=AXIS_INFO[a][2])}' for a in axes)

    def cells(get: Any) -> tuple[tuple[str, tuple[Cell, ...]], ...]:
        rows = []
        for s in scenarios:
            row: list[Cell] = []
            for c in controllers:
                for a in axes:
                    entry = index.get((s, c))
                    x = entry[1].get(a) if entry else None
                    row.append(None if x is None else get(x))
            rows.append((s, tuple(row)))
        return tuple(rows)

    tables = []
    for key, title, eq, fmt in _METRICS:
        note = f'{eq}; {units(fmt)}'
        if key == 'int':
            note += f'; a sum over the {_rates_note(results)}'
        tables.append(Table(key, title, note, columns,
                            cells(lambda x, k=key: None if x.metrics is None else getattr(x.metrics, k))))
    for key, title, attr in _GAINS:
        gain = key[:2]
        tables.append(Table(key, title, 'from controller/internals' + (
            f' (fitted over the last {metrics.GAIN_TAIL_FRACTION:.0%} of the run)' if attr == 'growing' else ''),
            columns, cells(lambda x, g=gain, a=attr: None if getattr(x, g) is None else getattr(getattr(x, g), a))))
    sat_rows = tuple((s, tuple(index[(s, c)][0].saturation_time if (s, c) in index else None
                               for c in controllers)) for s in scenarios)
    tables.append(Table('saturation_time', 'Thruster saturation time',
                        f's with any thrusters/command at a limit (within {SATURATION_REL_TOL:g} of the range)',
                        tuple(controllers), sat_rows))
    return tables


def _fmt(v: Cell) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return NOT_COMPUTED
    if isinstance(v, bool):
        return 'yes' if v else 'no'
    if abs(v) >= 1000:
        return f'{v:.0f}'
    return f'{v:.4g}'


def _md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    out = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    out += ['| ' + ' | '.join(r) + ' |' for r in rows]
    return out


def markdown(tables: Sequence[Table], results: Sequence[RunResult],
             keys: Sequence[str] | None = None) -> str:
    """Markdown report: one section per run (axis x metric), then the paper-layout tables.

    Args:
        tables: From :func:`paper_tables`.
        results: The analysed runs.
        keys: Table keys to include (default: all), e.g. ``PAPER_TABLES``.

    Returns:
        The Markdown text.
    """
    lines = ['# Run analysis', '']
    for r in results:
        rate = f'{r.control_rate_hz:g} Hz' if r.control_rate_hz else 'unknown'
        lines += [f'## {r.name}: scenario {r.scenario}, controller {r.controller}', '',
                  f'Control rate {rate}; {r.duration:.3f} s analysed; thruster saturation time '
                  f'{_fmt(r.saturation_time)} s' + ('; **bag truncated**' if r.truncated else '') + '.', '']
        if r.saturation_per_thruster:
            lines += ['Saturation time per thruster (s): ' + ', '.join(
                f'{k} {_fmt(v)}' for k, v in r.saturation_per_thruster.items()) + '.', '']
        header = ['axis', 'RMSE', 'ISE', 'IAE', 'INT', 'ITAE', 'max err (settled)', 'chattering',
                  'tau rms > 1 Hz', 'tau dominant (Hz)',
                  'k1 start/max/final', 'k2 start/max/final', 'error from']
        rows = []
        for x in r.axes:
            m = x.metrics
            vals = [_fmt(None if m is None else getattr(m, k)) for k, _, _, _ in _METRICS]
            gains = [NOT_COMPUTED if g is None else
                     f'{_fmt(g.start)}/{_fmt(g.max)}/{_fmt(g.final)}' + (' growing' if g.growing else '')
                     for g in (x.k1, x.k2)]
            rows.append([f'{x.label} ({x.unit}; tau {x.tau_unit})', *vals, *gains, x.error_source or '-'])
        lines += _md_table(header, rows) + ['']
        lines += _run_facts(r)
        if r.warnings:
            lines += ['Warnings:', ''] + [f'- {w}' for w in r.warnings] + ['']
    for t in tables:
        if keys is not None and t.key not in keys:
            continue
        lines += [f'## {t.title}', '', t.note + '.', '']
        lines += _md_table(['Scenario', *t.columns], [[s, *(_fmt(v) for v in vals)] for s, vals in t.rows])
        lines.append('')
    return '\n'.join(lines)


def _run_facts(r: RunResult) -> list[str]:
    """The run's status, losses, switches, duplicate answers and failsafe messages."""
    out = []
    if r.reproducible is False:
        out.append('**NOT REPRODUCIBLE**: the simulator marked this run reproducible=false.')
    if r.run_status is not None:
        out.append('Run status: ' + ', '.join(f'{k} {v}' for k, v in sorted(r.run_status.items())) + '.')
    if r.lost is not None:
        lost = {t: n for t, n in sorted(r.lost.items()) if n}
        out.append(f'**Recorder lost messages**: {lost}.' if lost else 'Recorder: 0 messages lost.')
    for t, old, new in r.controller_switches:
        out.append(f'controller_type switched from {old} to {new} at {t:.3f} s.')
    for topic, times in sorted(r.answered_twice.items()):
        out.append(f'{topic}: stamps answered twice with different contents at {format_times(times)}.')
    for topic, times in sorted(r.failsafe.items()):
        out.append(f'{topic}: failsafe messages at {format_times(times)}.')
    return [*(f'- {x}' for x in out), ''] if out else []


def csv_text(table: Table) -> str:
    """One table as CSV (empty cell = not computed).

    Args:
        table: From :func:`paper_tables`.

    Returns:
        The CSV text, header ``scenario`` then the columns.
    """
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator='\n')
    w.writerow(['scenario', *table.columns])
    for s, vals in table.rows:
        w.writerow([s, *('' if v is None else v for v in vals)])
    return buf.getvalue()


def _clean(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    return x


def json_text(results: Sequence[RunResult], tables: Sequence[Table]) -> str:
    """Everything as JSON: per-run results (per-axis metrics, gains, rate, saturation,
    warnings) and the tables (null = not computed).

    Args:
        results: The analysed runs.
        tables: From :func:`paper_tables`.

    Returns:
        The JSON text.
    """
    runs = []
    for r in results:
        d = asdict(r)
        d['axes'] = {x.axis: asdict(x) for x in r.axes}
        runs.append(d)
    tabs = {t.key: {'title': t.title, 'note': t.note, 'columns': list(t.columns),
                    'rows': [{'scenario': s, 'values': list(v)} for s, v in t.rows]} for t in tables}
    return json.dumps(_clean({'runs': runs, 'tables': tabs}), indent=2) + '\n'
