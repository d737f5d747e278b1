"""Reference profiles with exact derivatives, per axis of eta = [x y z phi theta psi].

Each profile maps a time t (s) to (position, velocity, acceleration). Angles are radians
here; config dicts give them in degrees (keys ending in ``_deg``), converted on load by
`auv_control.guidance.reference_config`.
"""
from __future__ import annotations

import bisect
import csv
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from numpy.typing import NDArray

from auv_control.config.params import AXES
from auv_control.errors import ConfigError

if TYPE_CHECKING:
    from scipy.interpolate import CubicSpline

__all__ = ['AXES', 'ANGLE_AXES', 'Profile', 'Constant', 'Waypoints', 'Sinusoid', 'Spline',
           'profile_from_csv', 'Reference', 'finite_number']

ANGLE_AXES = frozenset({3, 4, 5})
Sample = tuple[float, float, float]
Vec = NDArray[np.float64]


class Profile(Protocol):
    """A scalar reference: ``sample(t) -> (position, velocity, acceleration)``."""

    def sample(self, t: float) -> Sample: ...


def _min_jerk(tau: float) -> Sample:
    """Quintic blend s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 and its first two derivatives."""
    t2 = tau * tau
    return (t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2),
            30.0 * t2 * (1.0 - 2.0 * tau + t2),
            60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2))


def _min_jerk_v(tau: Vec) -> tuple[Vec, Vec, Vec]:
    """`_min_jerk` on an array of tau."""
    t2 = tau * tau
    return (t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2),
            30.0 * t2 * (1.0 - 2.0 * tau + t2),
            60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2))


def _finite_seq(name: str, values: Sequence[float], *, min_len: int = 1) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in values)
    except (TypeError, ValueError):
        raise ConfigError(f'{name!r} must be a list of numbers, got {values!r}') from None
    if len(out) < min_len:
        raise ConfigError(f'{name!r} needs at least {min_len} values, got {len(out)}')
    if not all(math.isfinite(v) for v in out):
        raise ConfigError(f'{name!r} must be finite, got {values!r}')
    return out


def _knots(times: Sequence[float], values: Sequence[float], *,
           min_len: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
    t = _finite_seq('times', times, min_len=min_len)
    v = _finite_seq('values', values, min_len=min_len)
    if len(t) != len(v):
        raise ConfigError(f"'times' and 'values' differ in length: {len(t)} != {len(v)}")
    if any(b <= a for a, b in zip(t, t[1:], strict=False)):
        raise ConfigError(f"'times' must be strictly increasing, got {list(t)!r}")
    return t, v


def finite_number(name: str, value: Any, *, positive: bool = False, nonneg: bool = False) -> float:
    """float(value), or a ConfigError naming ``name`` when it is not a finite number (or not > 0
    with ``positive``, not >= 0 with ``nonneg``)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f'{name!r} must be a number, got {value!r}') from None
    if not math.isfinite(v) or (positive and v <= 0.0) or (nonneg and v < 0.0):
        rule = 'finite and > 0' if positive else 'finite and >= 0' if nonneg else 'finite'
        raise ConfigError(f'{name!r} must be {rule}, got {value!r}')
    return v


@dataclass(frozen=True)
class Constant:
    """A fixed value (zero velocity and acceleration)."""

    value: float

    def __post_init__(self) -> None:
        object.__setattr__(self, 'value', finite_number('value', self.value))

    def sample(self, t: float) -> Sample:
        return (self.value, 0.0, 0.0)

    def sample_many(self, ts: Vec) -> tuple[Vec, Vec, Vec]:
        """`sample` at each of the times ts, as three arrays."""
        return np.full(ts.shape, self.value), np.zeros(ts.shape), np.zeros(ts.shape)


@dataclass(frozen=True)
class Waypoints:
    """Minimum-jerk quintic blends between (time, value) waypoints.

    Velocity and acceleration are zero at every waypoint, so position, velocity and
    acceleration are continuous. Holds the first value before ``times[0]`` and the last
    after ``times[-1]``.
    """

    times: tuple[float, ...]
    values: tuple[float, ...]

    def __post_init__(self) -> None:
        t, v = _knots(self.times, self.values, min_len=1)
        object.__setattr__(self, 'times', t)
        object.__setattr__(self, 'values', v)

    def sample(self, t: float) -> Sample:
        ts, vs = self.times, self.values
        if t <= ts[0]:
            return (vs[0], 0.0, 0.0)
        if t >= ts[-1]:
            return (vs[-1], 0.0, 0.0)
        i = bisect.bisect_right(ts, t) - 1
        h, dv = ts[i + 1] - ts[i], vs[i + 1] - vs[i]
        s, ds, dds = _min_jerk((t - ts[i]) / h)
        return (vs[i] + dv * s, dv * ds / h, dv * dds / (h * h))

    def sample_many(self, t: Vec) -> tuple[Vec, Vec, Vec]:
        """`sample` at each of the times t (vectorised, the same arithmetic), as three arrays."""
        ts, vs = np.asarray(self.times), np.asarray(self.values)
        pos, vel, acc = np.where(t <= ts[0], vs[0], vs[-1]), np.zeros(t.shape), np.zeros(t.shape)
        mid = (t > ts[0]) & (t < ts[-1])
        tm = t[mid]
        i = np.searchsorted(ts, tm, side='right') - 1
        h, dv = ts[i + 1] - ts[i], vs[i + 1] - vs[i]
        s, ds, dds = _min_jerk_v((tm - ts[i]) / h)
        pos[mid], vel[mid], acc[mid] = vs[i] + dv * s, dv * ds / h, dv * dds / (h * h)
        return pos, vel, acc


@dataclass(frozen=True)
class Sinusoid:
    """offset + amplitude sin(2 pi (t - start) / period + phase), faded in smoothly.

    Before ``start`` it holds ``offset + amplitude sin(phase)``. Over ``ramp`` seconds after
    ``start`` (default: one period) the deviation from that value is multiplied by a
    minimum-jerk envelope rising from 0 to 1, so the reference is C2 at ``start``; after the
    ramp it is the plain sinusoid. ``ramp=0`` gives the plain sinusoid with a velocity step.
    """

    offset: float
    amplitude: float
    period: float
    phase: float = 0.0
    start: float = 0.0
    ramp: float | None = None

    def __post_init__(self) -> None:
        for name in ('offset', 'amplitude', 'phase', 'start'):
            object.__setattr__(self, name, finite_number(name, getattr(self, name)))
        object.__setattr__(self, 'period', finite_number('period', self.period, positive=True))
        ramp = self.period if self.ramp is None else finite_number('ramp', self.ramp, nonneg=True)
        object.__setattr__(self, 'ramp', ramp)

    def sample(self, t: float) -> Sample:
        a, w = self.amplitude, 2.0 * math.pi / self.period
        hold = self.offset + a * math.sin(self.phase)
        tau = t - self.start
        if tau <= 0.0:
            return (hold, 0.0, 0.0)
        arg = w * tau + self.phase
        g, dg, ddg = math.sin(arg) - math.sin(self.phase), w * math.cos(arg), -w * w * math.sin(arg)
        ramp = self.ramp or 0.0
        if tau >= ramp:
            return (hold + a * g, a * dg, a * ddg)
        r, dr, ddr = _min_jerk(tau / ramp)
        dr, ddr = dr / ramp, ddr / (ramp * ramp)
        return (hold + a * g * r, a * (dg * r + g * dr), a * (ddg * r + 2.0 * dg * dr + g * ddr))

    def sample_many(self, t: Vec) -> tuple[Vec, Vec, Vec]:
        """`sample` at each of the times t (vectorised, the same arithmetic), as three arrays."""
        a, w = self.amplitude, 2.0 * math.pi / self.period
        hold = self.offset + a * math.sin(self.phase)
        pos, vel, acc = np.full(t.shape, hold), np.zeros(t.shape), np.zeros(t.shape)
        on = (t - self.start) > 0.0
        tau = t[on] - self.start
        arg = w * tau + self.phase
        g, dg, ddg = np.sin(arg) - math.sin(self.phase), w * np.cos(arg), -w * w * np.sin(arg)
        p, v, c = hold + a * g, a * dg, a * ddg
        ramp = self.ramp or 0.0
        up = tau < ramp
        if up.any():
            r, dr, ddr = _min_jerk_v(tau[up] / ramp)
            dr, ddr = dr / ramp, ddr / (ramp * ramp)
            gu, dgu, ddgu = g[up], dg[up], ddg[up]
            p[up] = hold + a * gu * r
            v[up] = a * (dgu * r + gu * dr)
            c[up] = a * (ddgu * r + 2.0 * dgu * dr + gu * ddr)
        pos[on], vel[on], acc[on] = p, v, c
        return pos, vel, acc


@dataclass(frozen=True)
class Spline:
    """Cubic spline through samples (scipy CubicSpline), held constant outside the range.

    ``bc='clamped'`` (zero end slopes, so velocity stays continuous when the hold starts)
    or ``'natural'`` (zero end curvature; velocity steps to zero at the ends).
    """

    times: tuple[float, ...]
    values: tuple[float, ...]
    bc: str = 'clamped'
    _cs: CubicSpline = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        t, v = _knots(self.times, self.values, min_len=2)
        if self.bc not in ('clamped', 'natural'):
            raise ConfigError(f"'bc' must be 'clamped' or 'natural', got {self.bc!r}")
        object.__setattr__(self, 'times', t)
        object.__setattr__(self, 'values', v)
        # imported here: only a spline reference needs scipy.interpolate
        from scipy.interpolate import CubicSpline
        object.__setattr__(self, '_cs', CubicSpline(t, v, bc_type=self.bc))

    def sample(self, t: float) -> Sample:
        if t <= self.times[0]:
            return (self.values[0], 0.0, 0.0)
        if t >= self.times[-1]:
            return (self.values[-1], 0.0, 0.0)
        cs = self._cs
        return (float(cs(t)), float(cs(t, 1)), float(cs(t, 2)))

    def sample_many(self, t: Vec) -> tuple[Vec, Vec, Vec]:
        """`sample` at each of the times t, as three arrays."""
        pos = np.where(t <= self.times[0], self.values[0], self.values[-1])
        vel, acc = np.zeros(t.shape), np.zeros(t.shape)
        mid = (t > self.times[0]) & (t < self.times[-1])
        tm = t[mid]
        pos[mid], vel[mid], acc[mid] = self._cs(tm), self._cs(tm, 1), self._cs(tm, 2)
        return pos, vel, acc


def profile_from_csv(path: str | Path, column: str, *, bc: str = 'clamped', scale: float = 1.0) -> Spline:
    """A Spline through column ``column`` against column ``t`` of a CSV file with a header.

    ``scale`` multiplies the values (e.g. pi/180 for a column in degrees).

    Raises:
        ConfigError: unreadable file, missing column, non-numeric or bad samples.
    """
    path = Path(path)
    try:
        with path.open(newline='') as fh:
            rows = list(csv.reader(fh))
    except OSError as err:
        raise ConfigError(f'{path}: cannot read CSV ({err.strerror})') from None
    if not rows:
        raise ConfigError(f'{path}: empty CSV, expected a header with columns t and {column!r}')
    header = [h.strip() for h in rows[0]]
    for name in ('t', column):
        if name not in header:
            raise ConfigError(f'{path}: column {name!r} not in header {header!r}')
    it, iv = header.index('t'), header.index(column)
    times, values = [], []
    for line, row in enumerate(rows[1:], start=2):
        if not any(c.strip() for c in row):
            continue
        try:
            times.append(float(row[it]))
            values.append(float(row[iv]) * scale)
        except (IndexError, ValueError):
            raise ConfigError(f'{path} line {line}: columns t/{column!r} need numbers, got {row!r}') from None
    try:
        return Spline(tuple(times), tuple(values), bc=bc)
    except ConfigError as err:
        raise ConfigError(f'{path} column {column!r}: {err}') from None


class Reference:
    """Desired eta, eta_dot, eta_ddot from one profile per axis; other axes hold ``hold``."""

    def __init__(self, profiles: Mapping[int, Profile], hold: Sequence[float] = (0.0,) * 6) -> None:
        for axis in profiles:
            if axis not in range(6):
                raise ConfigError(f'axis index must be 0..5 ({AXES}), got {axis!r}')
        h = np.asarray(hold, dtype=float)
        if h.shape != (6,) or not np.all(np.isfinite(h)):
            raise ConfigError(f"'hold' must be 6 finite numbers, got {hold!r}")
        self.profiles: dict[int, Profile] = dict(profiles)
        self.hold = h
        self.hold.flags.writeable = False

    def sample(self, t: float) -> tuple[Vec, Vec, Vec]:
        """(eta_d, eta_d_dot, eta_d_ddot) at time t, each shape (6,)."""
        pos, vel, acc = self.hold.copy(), np.zeros(6), np.zeros(6)
        for axis, prof in self.profiles.items():
            pos[axis], vel[axis], acc[axis] = prof.sample(float(t))
        return pos, vel, acc

    def sample_many(self, times: NDArray[np.floating]) -> tuple[Vec, Vec, Vec]:
        """Like ``sample`` for each of N times; arrays of shape (N, 6)."""
        ts = np.asarray(times, dtype=float).reshape(-1)
        out = np.zeros((3, ts.size, 6))
        out[0] = self.hold
        for axis, prof in self.profiles.items():
            many = getattr(prof, 'sample_many', None)  # the built-in profiles vectorise
            if many is not None:
                out[0, :, axis], out[1, :, axis], out[2, :, axis] = many(ts)
            else:
                out[:, :, axis] = np.array([prof.sample(float(t)) for t in ts]).reshape(-1, 3).T
        return out[0], out[1], out[2]
