"""Figures of analysed runs: per axis, tracking, error, control effort, gains and the
power spectrum of tau across runs (matplotlib, no display; ROS-free), and their writing
in parallel processes."""
from __future__ import annotations

import multiprocessing as mp
import re
import threading
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from auv_control.analysis import plots
from auv_control.analysis.bag import Run
from auv_control.analysis.report import AXIS_INFO, RunResult, axis_series, run_labels

__all__ = ['figures', 'save_figures']


SPECTRUM_FROM = 10.0  # s: the power spectrum of tau is taken after the start-up transient


def _safe(name: str) -> str:
    return re.sub(r'[^A-Za-z0-9_.-]+', '_', name).strip('_') or 'run'


def _axis_figures(prefix: str, axis: str, series: list[plots.AxisSeries]) -> dict[str, Figure]:
    label, unit, tau_unit, angular = AXIS_INFO[axis]
    out = {f'{prefix}_{axis}_tracking.png': plots.tracking_figure(
        label, unit, tau_unit, series, error_wrap=360.0 if angular else None)}
    if any(s.k1 is not None or s.k2 is not None for s in series):
        out[f'{prefix}_{axis}_gains.png'] = plots.gains_figure(label, series)
    t_end = min(float(s.t[-1]) for s in series)
    t_from = SPECTRUM_FROM if t_end >= 2 * SPECTRUM_FROM else 0.5 * t_end  # past the transient
    if all(np.count_nonzero(s.t >= t_from) >= 16 for s in series):
        out[f'{prefix}_{axis}_spectrum.png'] = plots.spectrum_figure(label, tau_unit, series, t_from=t_from)
    return out


def figures(runs: Sequence[Run], results: Sequence[RunResult]) -> dict[str, Figure]:
    """Tracking and gain figures per run and axis, and an overlay per scenario and axis of
    the controllers run on it (when there are several runs).

    Args:
        runs: The runs, in the order of ``results``.
        results: Their analyses.

    Returns:
        File name (relative, ``.png``) -> figure.
    """
    labels = run_labels(results)
    out: dict[str, Figure] = {}
    by_scenario: dict[str, dict[str, list[plots.AxisSeries]]] = {}
    for run, res, lab in zip(runs, results, labels, strict=True):
        for x in res.axes:
            s = axis_series(run, x.axis, lab)
            if s is None:
                continue
            out.update(_axis_figures(f'{_safe(run.name)}/{_safe(run.name)}', x.axis, [s]))
            by_scenario.setdefault(res.scenario, {}).setdefault(x.axis, []).append(s)
    for scenario, per_axis in by_scenario.items():
        for axis, series in per_axis.items():
            if len(series) > 1:
                out.update(_axis_figures(f'overlay_{_safe(scenario)}', axis, series))
    return out


_TO_SAVE: dict[str, Figure] = {}  # the figures a forked writer inherits (save_figures)


def _save_some(names: list[str], root: str) -> None:
    for name in names:
        plots.save(_TO_SAVE[name], Path(root) / name)


def save_figures(figs: Mapping[str, Figure], root: Path, workers: int = 2) -> None:
    """Write ``figs`` (relative .png name -> figure) under ``root`` with `plots.save`, split
    over ``workers`` forked processes (each renders the parent's own Figure objects, so the
    files are those a serial loop writes); serially where fork is not available, or where this
    process runs other threads (a forked child would hold only this one, and any lock another
    held)."""
    names = list(figs)
    if (workers < 2 or len(names) < 2 or 'fork' not in mp.get_all_start_methods()
            or threading.active_count() > 1):
        for name in names:
            plots.save(figs[name], root / name)
        return
    _TO_SAVE.update(figs)
    try:
        with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context('fork')) as pool:
            parts = [pool.submit(_save_some, names[i::workers], str(root)) for i in range(workers)]
            for part in parts:
                part.result()
    finally:
        _TO_SAVE.clear()
