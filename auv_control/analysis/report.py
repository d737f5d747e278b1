"""Per-run, per-axis metrics of recorded runs (ROS-free); the paper's Tables I-IV of them are
`auv_control.analysis.tables`, their figures `auv_control.analysis.figures`.

Signals are compared on the control samples: one per distinct ``controller/wrench`` stamp
(the controller's rate). At those stamps the tracking error is e = eta_d - eta with eta
from ``odometry/ground_truth`` (exact at coinciding stamps, else linear) and eta_d from the
reference windows (exact grid lookup); angles are wrapped to (-180, 180] deg. When the
bag has no odometry or no reference, the controller's own ``e.<axis>`` internals are used
instead (from its estimates; the run's warnings say so). Depth and other positions are in
m, angles in degrees (as the paper's tables), tau in N or N m. INT [P eq. 48] is a sum over
those control samples, so it scales with the control rate reported next to it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, TypeAlias

import numpy as np
from numpy.typing import NDArray

from auv_control.analysis import metrics, plots
from auv_control.analysis.bag import Run, sample_reference
from auv_control.analysis.metrics import AxisMetrics, GainStats
from auv_control.config.params import AXES
from auv_control.errors import ConfigError
from auv_control.model.kinematics import wrap_angle

__all__ = [
    'AxisResult',
    'RunResult',
    'analyze_run',
    'axis_series',
    'run_labels',
    'thrust_limits',
]

Vec: TypeAlias = NDArray[np.float64]
Cell: TypeAlias = 'float | bool | None'

#: axis -> (display name, unit, tau unit, angular)
AXIS_INFO: dict[str, tuple[str, str, str, bool]] = {
    'x': ('X', 'm', 'N', False),
    'y': ('Y', 'm', 'N', False),
    'z': ('Depth', 'm', 'N', False),
    'phi': ('Roll', 'deg', 'N m', True),
    'theta': ('Pitch', 'deg', 'N m', True),
    'psi': ('Yaw', 'deg', 'N m', True),
}
#: A thrust command within this fraction of the thruster's range of a limit is saturated.
SATURATION_REL_TOL = 1e-3
CONTROLLER_ORDER = ('IAGSTA', 'AGSTA', 'GSTA', 'PID')
SCENARIO_ORDER = ('nominal', 'parametric', 'pushes', 'current', 'thruster_failure')
NOT_COMPUTED = 'N.C.'
#: The paper's Tables I-IV.
PAPER_TABLES = ('rmse', 'ise', 'iae', 'int')
SOURCE_TRUTH = 'odometry/ground_truth vs reference'
SOURCE_INTERNALS = 'controller internals e (estimate-based)'


# --------------------------------------------------------------------------- results


@dataclass(frozen=True)
class AxisResult:
    """Metrics of one controlled axis of one run (units: see ``unit``/``tau_unit``).

    Attributes:
        axis: Axis name (``'z'``, ``'psi'`` ...).
        label: Display name (``'Depth'``, ``'Yaw'`` ...).
        unit: Unit of the error metrics' base (``'m'`` or ``'deg'``).
        tau_unit: Unit of tau (``'N'`` or ``'N m'``).
        metrics: The paper's and extra metrics, or None when not computable.
        k1: Gain statistics of k1 (None for a controller without it).
        k2: Gain statistics of k2.
        samples: Number of control samples used.
        error_source: Where the error came from (``SOURCE_TRUTH`` or ``SOURCE_INTERNALS``).
    """

    axis: str
    label: str
    unit: str
    tau_unit: str
    metrics: AxisMetrics | None  # (the field shadows the module inside the class body)
    k1: GainStats | None
    k2: GainStats | None
    samples: int
    error_source: str


@dataclass(frozen=True)
class RunResult:
    """Analysis of one run.

    Attributes:
        name: Bag name.
        scenario: Scenario name.
        controller: Controller label (upper case, e.g. ``'IAGSTA'``).
        path: Bag path.
        axes: One result per controlled axis.
        control_rate_hz: Rate of the control samples (median of the wrench stamp steps).
        saturation_time: Time any thruster command sat at a limit, s (None: no limits or
            no thrust commands).
        saturation_per_thruster: Thruster name -> its saturated time, s (None as above).
        duration: Span of the control samples, s.
        truncated: The bag was cut (recorder killed).
        warnings: Everything that was missing, damaged or not computable.
        reproducible: The simulator's verdict from its run status (None: not recorded).
        run_status: The simulator's last status mapping (None: not recorded).
        lost: Messages the recorder lost, per topic (None: the bag does not say).
        answered_twice: Topic -> stamps (s) answered twice with different contents.
        failsafe: Topic -> stamps (s) of failsafe messages.
        controller_switches: (time s, old, new) run-time switches of controller_type.
    """

    name: str
    scenario: str
    controller: str
    path: str
    axes: tuple[AxisResult, ...]
    control_rate_hz: float | None
    saturation_time: float | None
    duration: float
    truncated: bool
    warnings: tuple[str, ...]
    reproducible: bool | None = None
    run_status: dict[str, Any] | None = None
    lost: dict[str, int] | None = None
    answered_twice: dict[str, list[float]] = field(default_factory=dict)
    failsafe: dict[str, list[float]] = field(default_factory=dict)
    controller_switches: tuple[tuple[float, str, str], ...] = ()
    saturation_per_thruster: dict[str, float] | None = None


# --------------------------------------------------------------------------- signals


@dataclass(frozen=True)
class _Grid:
    t: Vec
    e: Vec
    tau: Vec
    ref: Vec
    actual: Vec
    source: str


def _interp(t: Vec, tp: Vec, fp: Vec) -> Vec:
    """Linear interpolation, exact at coinciding stamps."""
    return np.interp(t, tp, fp)


def _control_grid(run: Run, axis: str, warnings: list[str]) -> _Grid | None:
    i = AXES.index(axis)
    _label, _unit, _tau_unit, angular = AXIS_INFO[axis]
    scale = math.degrees(1.0) if angular else 1.0
    t_all, tau_all = run.tau.t, run.tau.values[:, i] if len(run.tau) else np.zeros(0)
    if t_all.size < 2:
        warnings.append(f'{axis}: fewer than 2 controller/wrench samples: no metrics')
        return None
    if run.t.size >= 2 and run.windows:
        sel = (run.tau.stamp_ns >= run.t_ns[0]) & (run.tau.stamp_ns <= run.t_ns[-1])
        eta_d, _ = sample_reference(run.windows, run.tau.stamp_ns[sel])
        ok = np.isfinite(eta_d[:, i])
        t = t_all[sel][ok]
        ref = eta_d[ok, i]
        q = np.unwrap(run.eta[:, i]) if angular else run.eta[:, i]
        actual = _interp(t, run.t, q)
        e = wrap_angle(ref - actual) if angular else ref - actual
        tau = tau_all[sel][ok]
        source = SOURCE_TRUTH
        if angular:  # continuous curves for the plots, actual on the same turn as ref
            ref = np.unwrap(ref)
            actual = actual + 2 * np.pi * np.round((ref[0] - actual[0]) / (2 * np.pi)) if t.size else actual
    else:
        e_int = run.internals.get('e', {}).get(axis)
        if e_int is None or e_int[0].size < 2:
            warnings.append(f'{axis}: neither odometry + reference nor controller internals e: no metrics')
            return None
        warnings.append(f'{axis}: no odometry or no reference: error from the controller internals')
        te, ev = e_int
        sel = (t_all >= te[0]) & (t_all <= te[-1])
        t, tau = t_all[sel], tau_all[sel]
        e = _interp(t, te, ev)
        actual = np.zeros_like(e)
        ref = e.copy()
        source = SOURCE_INTERNALS
    if t.size < 2:
        warnings.append(f'{axis}: fewer than 2 control samples with a reference: no metrics')
        return None
    return _Grid(t, np.asarray(e) * scale, tau, np.asarray(ref) * scale, np.asarray(actual) * scale, source)


def _gain(run: Run, name: str, axis: str) -> tuple[Vec, Vec] | None:
    g = run.internals.get(name, {}).get(axis)
    return g if g is not None and g[0].size >= 2 else None


def axis_series(run: Run, axis: str, label: str | None = None) -> plots.AxisSeries | None:
    """One run's axis on the control grid, in display units, for :mod:`plots`.

    Args:
        run: A run from :func:`auv_control.analysis.bag.read_run`.
        axis: Axis name in ``AXES``.
        label: Legend label (default: the run's controller, upper case).

    Returns:
        An :class:`plots.AxisSeries` (k1/k2 interpolated onto the grid when recorded), or
        None when the axis has fewer than 2 usable samples.
    """
    grid = _control_grid(run, axis, [])
    if grid is None:
        return None
    k = {}
    for name in ('k1', 'k2'):
        g = _gain(run, name, axis)
        k[name] = None if g is None else _interp(grid.t, g[0], g[1])
    return plots.AxisSeries(label or run.controller.upper(), grid.t, grid.ref, grid.actual,
                            grid.tau, k['k1'], k['k2'])


# --------------------------------------------------------------------------- saturation


def thrust_limits(run: Run) -> tuple[Vec, Vec] | None:
    """Lower and upper thrust limits (N) of ``run.thrust.names`` from the provenance.

    The provenance's ``vehicle_preset`` (or ``vehicle``) is the preset mapping (its
    ``thrusters`` list with ``name``, ``min``, ``max``) or a preset name, which is then
    loaded from ``config/vehicles``.

    Args:
        run: The run.

    Returns:
        (lo, hi), each shape (n_thrusters,), or None when the limits are unknown.
    """
    preset: Any = None
    for key in ('vehicle_preset', 'vehicle'):
        if run.provenance.get(key) is not None:
            preset = run.provenance[key]
            break
    items: list[Any] = []
    if isinstance(preset, Mapping) and isinstance(preset.get('thrusters'), list):
        items = list(preset['thrusters'])
    elif isinstance(preset, str) and preset:
        from auv_control.model.vehicle import load_vehicle
        try:
            th = load_vehicle(preset).thrusters
        except ConfigError:
            return None
        if th is None:
            return None
        items = [{'name': n, 'min': float(a), 'max': float(b)}
                 for n, a, b in zip(th.names, th.f_min, th.f_max, strict=True)]
    by_name: dict[str, tuple[float, float]] = {}
    for i, item in enumerate(items):
        if isinstance(item, Mapping) and 'min' in item and 'max' in item:
            by_name[str(item.get('name', f't{i}'))] = (float(item['min']), float(item['max']))
    if not by_name or not all(n in by_name for n in run.thrust.names):
        return None
    lo = np.array([by_name[n][0] for n in run.thrust.names])
    hi = np.array([by_name[n][1] for n in run.thrust.names])
    return lo, hi


def _saturation(run: Run, warnings: list[str]) -> float | None:
    if len(run.thrust) < 2 or not run.thrust.names:
        warnings.append('no thrusters/command samples: no saturation time')
        return None
    flags = _saturation_flags(run)
    if flags is None:
        warnings.append('no thrust limits (vehicle preset) in the provenance: no saturation time')
        return None
    return metrics.saturation_time(run.thrust.t, flags)


def _saturation_flags(run: Run) -> np.ndarray | None:
    """Per sample and thruster: the command sits at a limit (None without thrust limits)."""
    limits = thrust_limits(run)
    if limits is None:
        return None
    lo, hi = limits
    tol = SATURATION_REL_TOL * (hi - lo)
    u = run.thrust.values
    with np.errstate(invalid='ignore'):
        return np.isfinite(u) & ((u >= hi - tol) | (u <= lo + tol))


def _saturation_per_thruster(run: Run) -> dict[str, float] | None:
    """Thruster name -> time its command sat at a limit, s (None when `_saturation` is)."""
    if len(run.thrust) < 2 or not run.thrust.names:
        return None
    flags = _saturation_flags(run)
    if flags is None:
        return None
    return dict(zip(run.thrust.names, metrics.saturation_time_per_thruster(run.thrust.t, flags), strict=True))


# --------------------------------------------------------------------------- analysis


def analyze_run(run: Run, settle: float | None = None) -> RunResult:
    """All metrics of one run, per controlled axis.

    Args:
        run: A run from :func:`auv_control.analysis.bag.read_run`.
        settle: Settling time for the max-error metric, s from the first control sample
            (None: ``metrics.SETTLE_FRACTION`` of the run).

    Returns:
        A :class:`RunResult`; what could not be computed is None and explained in its
        ``warnings`` (which start with the bag's own warnings).
    """
    warnings = list(run.warnings)
    axes = run.axes or tuple(a for a in ('z', 'psi') if len(run.tau))
    results = []
    span = 0.0
    for axis in axes:
        label, unit, tau_unit, _ = AXIS_INFO[axis]
        grid = _control_grid(run, axis, warnings)
        m = None
        if grid is not None:
            span = max(span, float(grid.t[-1] - grid.t[0]))
            try:
                m = metrics.axis_metrics(grid.t, grid.e, grid.tau, settle)
            except ValueError as err:
                warnings.append(f'{axis}: metrics not computed ({err})')
        gains = {}
        for name in ('k1', 'k2'):
            g = _gain(run, name, axis)
            gains[name] = metrics.gain_stats(*g) if g is not None and g[0][-1] > g[0][0] else None
        results.append(AxisResult(axis, label, unit, tau_unit, m, gains['k1'], gains['k2'],
                                  0 if grid is None else int(grid.t.size),
                                  '' if grid is None else grid.source))
    steps = np.diff(run.tau.t)
    steps = steps[steps > 0]
    rate = float(1.0 / np.median(steps)) if steps.size else None
    return RunResult(
        name=run.name,
        scenario=run.scenario,
        controller=run.controller.upper(),
        path=str(run.path),
        axes=tuple(results),
        control_rate_hz=rate,
        saturation_time=_saturation(run, warnings),
        saturation_per_thruster=_saturation_per_thruster(run),
        duration=span,
        truncated=run.truncated,
        warnings=tuple(warnings),
        reproducible=run.reproducible,
        run_status=run.run_status,
        lost=run.lost,
        answered_twice=dict(run.answered_twice),
        failsafe=dict(run.failsafe),
        controller_switches=tuple(run.controller_switches),
    )


def run_labels(results: Sequence[RunResult]) -> list[str]:
    """Column label per run: the controller, plus the bag name when a scenario repeats it."""
    seen: dict[tuple[str, str], int] = {}
    for r in results:
        seen[(r.scenario, r.controller)] = seen.get((r.scenario, r.controller), 0) + 1
    return [r.controller if seen[(r.scenario, r.controller)] == 1 else f'{r.controller} [{r.name}]'
            for r in results]
