"""Figures like the paper's: tracking (Figs 2, 6, 9) and adaptive gains (Figs 3, 4, 7, 8, 10).

Object API only: functions build and return a :class:`matplotlib.figure.Figure` and never
touch ``pyplot`` state or the global backend, so they are safe in batch runs, tests and
threads. :func:`save` writes PNG through the figure's own canvas.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TypeAlias

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from numpy.typing import ArrayLike, NDArray

__all__ = ['AxisSeries', 'gains_figure', 'save', 'tracking_figure']

Vec: TypeAlias = NDArray[np.float64]

TRACKING_FIGSIZE = (8.0, 8.0)
GAINS_FIGSIZE = (8.0, 5.0)
DPI = 120
#: The paper draws IAGSTA red and AGSTA blue; other labels take the next free colour.
LABEL_COLORS = {'IAGSTA': 'tab:red', 'AGSTA': 'tab:blue', 'GSTA': 'tab:green', 'PID': 'tab:purple'}
_OTHER_COLORS = ('tab:orange', 'tab:brown', 'tab:pink', 'tab:olive', 'tab:cyan', 'tab:gray')


def _series(label: str, name: str, x: ArrayLike | None, n: int | None) -> Vec:
    """Return ``x`` as a finite read-only 1-D float copy of length ``n`` (if given)."""
    try:
        a = np.array(x, dtype=np.float64)
    except (TypeError, ValueError):
        msg = f'AxisSeries {label!r}: {name} must be a 1-D array of numbers'
        raise ValueError(msg) from None
    if a.ndim != 1 or a.size < 2:
        msg = f'AxisSeries {label!r}: {name} must be 1-D with >= 2 samples, got shape {a.shape}'
        raise ValueError(msg)
    if n is not None and a.size != n:
        msg = f'AxisSeries {label!r}: {name} has length {a.size}, t has {n}'
        raise ValueError(msg)
    if not np.all(np.isfinite(a)):
        msg = f'AxisSeries {label!r}: {name} must be finite'
        raise ValueError(msg)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class AxisSeries:
    """One run's signals on one axis, sampled on a common time base.

    Arrays are copied to read-only float arrays on construction.

    Attributes:
        label: Legend label, e.g. ``'IAGSTA'``.
        t: Sample times, shape (N,), s.
        ref: Reference q_d, shape (N,), in the axis unit.
        actual: Measured q, shape (N,), in the axis unit.
        tau: Control input, shape (N,), in the control unit.
        k1: Adaptive gain k1, shape (N,), or ``None`` (a controller without one).
        k2: Adaptive gain k2, shape (N,), or ``None``.
    """

    label: str
    t: Vec
    ref: Vec
    actual: Vec
    tau: Vec
    k1: Vec | None = None
    k2: Vec | None = None

    def __post_init__(self) -> None:
        """Validate shapes and finiteness; freeze the arrays."""
        t = _series(self.label, 't', self.t, None)
        if np.any(np.diff(t) < 0.0):
            msg = f'AxisSeries {self.label!r}: t must be non-decreasing'
            raise ValueError(msg)
        object.__setattr__(self, 't', t)
        for name in ('ref', 'actual', 'tau', 'k1', 'k2'):
            value = getattr(self, name)
            if value is None and name in ('k1', 'k2'):
                continue
            object.__setattr__(self, name, _series(self.label, name, value, t.size))

    @property
    def error(self) -> Vec:
        """Tracking error e = ref - actual, shape (N,)."""
        return self.ref - self.actual


def _colors(runs: Sequence[AxisSeries]) -> list[str]:
    spare: Iterator[str] = itertools.cycle(_OTHER_COLORS)
    return [LABEL_COLORS.get(r.label) or next(spare) for r in runs]


def _check_runs(runs: Sequence[AxisSeries]) -> None:
    if len(runs) == 0:
        msg = 'runs: need at least one AxisSeries'
        raise ValueError(msg)
    for i, r in enumerate(runs):
        if not isinstance(r, AxisSeries):
            msg = f'runs[{i}]: expected AxisSeries, got {type(r).__name__}'
            raise ValueError(msg)


def _same_reference(a: AxisSeries, b: AxisSeries) -> bool:
    return a.t.shape == b.t.shape and bool(
        np.allclose(a.t, b.t) and np.allclose(a.ref, b.ref),
    )


def _wrap(e: Vec, period: float | None) -> Vec:
    """Wrap ``e`` into (-period/2, period/2] (e.g. 2 pi or 360 for yaw)."""
    if period is None:
        return e
    half = 0.5 * period
    return half - np.mod(half - e, period)


def _finish(ax: Axes, title: str, ylabel: str) -> None:
    ax.set_title(title)
    ax.set_ylabel(ylabel)
    ax.grid(visible=True, alpha=0.4)
    ax.legend(loc='best', fontsize='small')


def tracking_figure(
    axis_name: str,
    unit: str,
    tau_unit: str,
    runs: Sequence[AxisSeries],
    *,
    error_wrap: float | None = None,
) -> Figure:
    """Tracking figure with three stacked panels, as in the paper's Figs 2, 6 and 9.

    Top: the reference (black dashed) and each run's actual value; middle: each run's
    error ref - actual; bottom: each run's control input. One line per run per panel;
    the reference is drawn once, plus once more for each run whose reference differs
    from the first run's.

    Args:
        axis_name: Axis shown in titles, e.g. ``'Depth'`` or ``'Yaw'``.
        unit: Unit of ref/actual/error, e.g. ``'m'`` or ``'deg'``.
        tau_unit: Unit of the control input, e.g. ``'N'`` or ``'N m'``.
        runs: One :class:`AxisSeries` per controller run, at least one.
        error_wrap: If given, the period into which errors are wrapped to
            (-period/2, period/2] (``360`` for yaw in degrees, ``2 * pi`` in rad).

    Returns:
        A figure of size ``TRACKING_FIGSIZE`` with 3 axes sharing the time axis.

    Raises:
        ValueError: ``runs`` is empty or holds something other than AxisSeries;
            ``error_wrap`` is not positive.
    """
    _check_runs(runs)
    if error_wrap is not None and not (np.isfinite(error_wrap) and error_wrap > 0.0):
        msg = f'error_wrap: must be a positive period, got {error_wrap!r}'
        raise ValueError(msg)
    fig = Figure(figsize=TRACKING_FIGSIZE, layout='constrained')
    ax_q, ax_e, ax_tau = fig.subplots(3, 1, sharex=True)
    colors = _colors(runs)

    ax_q.plot(runs[0].t, runs[0].ref, 'k--', linewidth=1.2, label='reference')
    for r in runs[1:]:
        if not _same_reference(runs[0], r):
            ax_q.plot(r.t, r.ref, 'k:', linewidth=1.2, label=f'reference ({r.label})')
    for r, c in zip(runs, colors, strict=True):
        ax_q.plot(r.t, r.actual, color=c, linewidth=1.0, label=r.label)
        ax_e.plot(r.t, _wrap(r.error, error_wrap), color=c, linewidth=1.0, label=r.label)
        ax_tau.plot(r.t, r.tau, color=c, linewidth=0.8, label=r.label)

    _finish(ax_q, f'{axis_name} tracking', f'{axis_name} ({unit})')
    _finish(ax_e, f'{axis_name} tracking error', f'error ({unit})')
    _finish(ax_tau, f'{axis_name} control input', f'tau ({tau_unit})')
    ax_tau.set_xlabel('time (s)')
    return fig


def gains_figure(axis_name: str, runs: Sequence[AxisSeries]) -> Figure:
    """Adaptive gains k1 (top) and k2 (bottom) over time, as in the paper's Figs 3, 4, 7, 8, 10.

    Runs without a gain (``k1``/``k2`` is ``None``, e.g. PID) are skipped in that panel.

    Args:
        axis_name: Axis shown in titles, e.g. ``'Depth'``.
        runs: One :class:`AxisSeries` per controller run, at least one with a gain.

    Returns:
        A figure of size ``GAINS_FIGSIZE`` with 2 axes sharing the time axis.

    Raises:
        ValueError: ``runs`` is empty, holds something other than AxisSeries, or no run
            has k1 or k2.
    """
    _check_runs(runs)
    if all(r.k1 is None and r.k2 is None for r in runs):
        msg = 'runs: no run has an adaptive gain (k1 and k2 are None in all)'
        raise ValueError(msg)
    fig = Figure(figsize=GAINS_FIGSIZE, layout='constrained')
    ax_k1, ax_k2 = fig.subplots(2, 1, sharex=True)
    for r, c in zip(runs, _colors(runs), strict=True):
        if r.k1 is not None:
            ax_k1.plot(r.t, r.k1, color=c, linewidth=1.0, label=r.label)
        if r.k2 is not None:
            ax_k2.plot(r.t, r.k2, color=c, linewidth=1.0, label=r.label)
    for ax, name in ((ax_k1, 'k1'), (ax_k2, 'k2')):
        ax.set_title(f'{axis_name} adaptive gain {name}')
        ax.set_ylabel(name)
        ax.grid(visible=True, alpha=0.4)
        if ax.lines:
            ax.legend(loc='best', fontsize='small')
    ax_k2.set_xlabel('time (s)')
    return fig


def spectrum_figure(axis_name: str, tau_unit: str, runs: Sequence[AxisSeries], t_from: float = 10.0) -> Figure:
    """Power spectral density of tau per run (log scale), from t >= t_from; the legend gives
    each run's rms of tau above 1 Hz (the chatter, docs/chattering.md).

    Raises:
        ValueError: ``runs`` is empty or a run has fewer than 4 samples after t_from.
    """
    from auv_control.analysis.metrics import CHATTER_CUTOFF_HZ, power_spectrum, rms_above
    _check_runs(runs)
    fig = Figure(figsize=(8.0, 4.0))
    ax = fig.add_subplot(1, 1, 1)
    for r, color in zip(runs, _colors(runs), strict=True):
        m = r.t >= t_from
        f, psd = power_spectrum(r.t[m], r.tau[m])
        hf = rms_above(r.t[m], r.tau[m], CHATTER_CUTOFF_HZ)
        ax.semilogy(f[1:], np.maximum(psd[1:], 1e-12), color=color, lw=0.8,
                    label=f'{r.label} (rms > {CHATTER_CUTOFF_HZ:g} Hz: {hf:.3g} {tau_unit})')
    ax.axvline(CHATTER_CUTOFF_HZ, color='0.5', ls='--', lw=0.8)
    ax.set_xlabel('frequency (Hz)')
    _finish(ax, f'{axis_name}: power spectrum of tau (t >= {t_from:g} s)', f'PSD ({tau_unit}^2/Hz)')
    return fig


def save(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` as a PNG (``DPI`` dots per inch), creating parent directories.

    Args:
        fig: The figure to write.
        path: Destination file; its suffix must be ``.png``.

    Returns:
        The path written, as a :class:`pathlib.Path`.

    Raises:
        ValueError: ``path`` does not end in ``.png``.
    """
    p = Path(path)
    if p.suffix.lower() != '.png':
        msg = f'path: expected a .png file, got {str(p)!r}'
        raise ValueError(msg)
    p.parent.mkdir(parents=True, exist_ok=True)
    engine, dpi = fig.get_layout_engine(), fig.get_dpi()
    if engine is None:
        fig.savefig(p, format='png', dpi=DPI)
        return p
    # savefig with a layout engine lays out and draws once without rendering, then lays out
    # and draws again; the layout done once at the save's dpi, then drawn once, gives the same
    # pixels (every figure of the paper job checked) for 13 % less time.
    try:
        fig.set_dpi(DPI)
        engine.execute(fig)
        fig.set_layout_engine(None)
        fig.savefig(p, format='png', dpi=DPI)
    finally:
        fig.set_layout_engine(engine)
        fig.set_dpi(dpi)
    return p
