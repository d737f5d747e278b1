"""External disturbances: pushes and waves (pure functions of time), a seeded current process,
and scheduled parametric changes of the plant (built from a scenario's config by
`auv_sim.disturbance.config.schedule_from_config`).

Wrenches are [X Y Z K M N] in base_link_fsd (N, Nm); currents are NED velocities (m/s).
Config dicts give angles in degrees (``*_deg`` keys), converted on load.
"""
from __future__ import annotations

import bisect
import copy
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from auv_control.errors import ConfigError

__all__ = ['Push', 'push_wrench', 'CurrentRun', 'CurrentState', 'GaussMarkovCurrent', 'Waves', 'DisturbanceSchedule',
           'checked_float', 'checked_vector']

Vec = NDArray[np.float64]
FRAMES = ('world', 'body')


def checked_float(name: str, value: Any, *, lo: float | None = None, strict: bool = False,
           hi: float | None = None) -> float:
    """A finite float with optional bounds; ConfigError naming ``name`` otherwise."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f'{name} must be a number, got {value!r}') from None
    bad = not math.isfinite(v) or (lo is not None and (v <= lo if strict else v < lo)) \
        or (hi is not None and v > hi)
    if bad:
        rule = ''.join([f" {'>' if strict else '>='} {lo}" if lo is not None else '',
                        f' <= {hi}' if hi is not None else ''])
        raise ConfigError(f'{name} must be finite{rule}, got {value!r}')
    return v


def checked_vector(name: str, value: Any, n: int) -> Vec:
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        a = np.full(0, np.nan)
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise ConfigError(f'{name} must be {n} finite numbers, got {value!r}')
    return a


# --- pushes --------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class Push:
    """A smooth-edged pulse of peak ``wrench`` (6,) over [start, start + duration].

    The edges are raised-cosine ramps of ``ramp_fraction * duration`` each, so the impulse
    is ``wrench * duration * (1 - ramp_fraction)`` (0.9 of the rectangle by default).
    ``frame='world'``: wrench is an NED force/torque; ``'body'``: base_link_fsd.
    """

    start: float
    duration: float
    wrench: Vec
    frame: str = 'world'
    ramp_fraction: float = 0.1

    def __post_init__(self) -> None:
        w = checked_vector('wrench', self.wrench, 6)
        w.flags.writeable = False
        object.__setattr__(self, 'wrench', w)
        object.__setattr__(self, 'start', checked_float('start', self.start))
        object.__setattr__(self, 'duration', checked_float('duration', self.duration, lo=0.0, strict=True))
        object.__setattr__(self, 'ramp_fraction',
                           checked_float('ramp_fraction', self.ramp_fraction, lo=0.0, strict=True, hi=0.5))
        if self.frame not in FRAMES:
            raise ConfigError(f'frame must be one of {FRAMES}, got {self.frame!r}')

    def shape(self, t: float) -> float:
        """Pulse envelope in [0, 1] at time t."""
        from auv_sim.plant import kernels as K  # here: checking a scenario needs no numba
        return K.push_shape_k(float(t), self.start, self.duration, self.ramp_fraction)

    def row(self) -> Vec:
        """[start, duration, ramp_fraction, world?, wrench (6)]: the kernels' packed form."""
        return np.array([self.start, self.duration, self.ramp_fraction,
                         1.0 if self.frame == 'world' else 0.0, *self.wrench])


def push_wrench(pushes: Iterable[Push], t: float, R_world_from_body: NDArray[np.float64]) -> Vec:
    """Body-frame wrench (6,) of the pushes active at t; world pushes rotated by R^T."""
    out = np.zeros(6)
    from auv_sim.plant import kernels as K  # here: checking a scenario needs no numba
    K.push_wrench_add(pack_pushes(pushes), float(t), np.ascontiguousarray(R_world_from_body, dtype=float), out)
    return out


def pack_pushes(pushes: Iterable[Push]) -> NDArray[np.float64]:
    """(k, 10) rows of `Push.row` for the kernels."""
    rows = [p.row() for p in pushes]
    return np.array(rows) if rows else np.zeros((0, 10))


# --- current -------------------------------------------------------------------------

@dataclass(frozen=True)
class CurrentState:
    """State of the current process: speed V (m/s) and direction beta (rad)."""

    speed: float
    direction: float


@dataclass(frozen=True)
class GaussMarkovCurrent:
    """Horizontal current of first-order Gauss-Markov speed V and direction beta (Fossen 2011,
    section 8.3), plus a constant vertical component: the process's parameters (immutable;
    its state is a `CurrentState`, its run a `CurrentRun`).

    V_dot = -mu (V - mean_speed) + w, w white noise of intensity sigma (m/s per sqrt(s)), then
    V is clamped to [v_min, v_max]; beta likewise with direction_mu, direction_sigma (rad per
    sqrt(s)), unclamped. Fossen writes the process for V itself (mean zero); here it acts on
    the deviation from the nominal speed so mu > 0 does not decay the current to zero.
    Discretised exactly (Ornstein-Uhlenbeck), so statistics do not depend on dt. mu = sigma = 0
    is a constant current. ``mean_direction`` is where the current flows to, from north to
    east. ``seed`` (an int or a numpy SeedSequence) fixes the noise stream of every run.
    """

    mean_speed: float
    mean_direction: float
    mu: float = 0.0
    sigma: float = 0.0
    v_min: float = 0.0
    v_max: float = math.inf
    direction_mu: float = 0.0
    direction_sigma: float = 0.0
    vertical: float = 0.0
    seed: int | np.random.SeedSequence = 0

    def __post_init__(self) -> None:
        checked_float('min', self.v_min, lo=0.0)
        if self.v_max != math.inf:
            checked_float('max', self.v_max, lo=self.v_min)
        checked_float('speed', self.mean_speed, lo=self.v_min, hi=self.v_max)
        checked_float('direction', self.mean_direction)
        checked_float('mu', self.mu, lo=0.0)
        checked_float('sigma', self.sigma, lo=0.0)
        checked_float('direction_mu', self.direction_mu, lo=0.0)
        checked_float('direction_sigma', self.direction_sigma, lo=0.0)
        checked_float('vertical', self.vertical)

    def initial(self) -> CurrentState:
        """The state at the start of a run: the mean speed and direction."""
        return CurrentState(float(self.mean_speed), float(self.mean_direction))

    def step(self, state: CurrentState, dt: float, noise: Sequence[float] | NDArray[np.float64]) -> CurrentState:
        """The state dt seconds later, for two standard normals ``noise`` (speed, direction):
        `auv_sim.plant.kernels.gauss_markov_current_s`, the step the batch core runs."""
        dt = checked_float('dt', dt, lo=0.0, strict=True)
        from auv_sim.plant import kernels as K  # here: checking a scenario needs no numba
        return CurrentState(*K.gauss_markov_current_s(
            float(state.speed), float(state.direction), float(self.mean_speed), float(self.mean_direction),
            float(self.mu), float(self.sigma), float(self.v_min), float(self.v_max), float(self.direction_mu),
            float(self.direction_sigma), float(dt), float(noise[0]), float(noise[1])))

    def velocity(self, state: CurrentState) -> Vec:
        """NED current velocity (3,) m/s in the given state: `auv_sim.plant.kernels.current_velocity_s`,
        as the batch core computes it."""
        from auv_sim.plant import kernels as K  # here: checking a scenario needs no numba
        return np.array(K.current_velocity_s(float(state.speed), float(state.direction), float(self.vertical)))

    def noise(self) -> np.random.Generator:
        """A new generator of the process's noise stream (two normals per step, from ``seed``)."""
        return np.random.default_rng(self.seed)


class CurrentRun:
    """One run of a `GaussMarkovCurrent`: its state and noise generator, owned by whoever runs
    it (the disturbance node, a test's reference loop); the process itself stays unchanged."""

    def __init__(self, model: GaussMarkovCurrent) -> None:
        self.model = model
        self.state = model.initial()
        self._rng = model.noise()

    @property
    def velocity(self) -> Vec:
        """NED current (3,) now, without advancing."""
        return self.model.velocity(self.state)

    def advance(self, dt: float) -> Vec:
        """Advance by dt seconds; returns the new NED current (3,)."""
        self.state = self.model.step(self.state, dt, self._rng.standard_normal(2))
        return self.velocity


# --- waves ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Waves:
    """First-order wave force near the surface: a sum of sinusoids decaying as exp(-k z).

    Component j has period ``period * r_j`` (r_j spread geometrically over [0.8, 1.25] when
    ``components > 1``), amplitude 1/n of the total and phase ``phases[j]``. Its NED force is
    vertical ``amplitude cos(...)`` and horizontal, along ``direction`` (rad, heading of
    propagation), ``surge_amplitude sin(...)``, scaled by exp(-k_j depth) with
    k_j = (2 pi / T_j)^2 / g (deep water), and rotated into the body. The vehicle's own
    horizontal position is neglected (pool-scale motion).
    """

    amplitude: float               # N, heave force at the surface
    period: float                  # s, dominant period
    direction: float = 0.0         # rad
    surge_amplitude: float = 0.0   # N, horizontal force at the surface
    components: int = 1
    phases: tuple[float, ...] = ()  # rad, one per component; empty -> zeros
    gravity: float = 9.81
    _periods: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        checked_float('amplitude', self.amplitude, lo=0.0)
        checked_float('surge_amplitude', self.surge_amplitude, lo=0.0)
        checked_float('period', self.period, lo=0.0, strict=True)
        checked_float('direction', self.direction)
        checked_float('gravity', self.gravity, lo=0.0, strict=True)
        n = self.components
        if not isinstance(n, int) or isinstance(n, bool) or n < 1:
            raise ConfigError(f'components must be an integer >= 1, got {n!r}')
        phases = tuple(checked_float('phases', p) for p in self.phases) or (0.0,) * n
        if len(phases) != n:
            raise ConfigError(f'phases must have {n} entries (components), got {len(phases)}')
        object.__setattr__(self, 'phases', phases)
        ratios = np.geomspace(0.8, 1.25, n) if n > 1 else np.ones(1)
        object.__setattr__(self, '_periods', tuple(float(r) * self.period for r in ratios))

    def wrench(self, t: float, R_world_from_body: NDArray[np.float64], depth: float) -> Vec:
        """Body-frame wave wrench (6,) at time t and depth z (m, positive down)."""
        out = np.zeros(6)
        from auv_sim.plant import kernels as K  # here: checking a scenario needs no numba
        K.wave_wrench_add(self.packed(), float(t), np.ascontiguousarray(R_world_from_body, dtype=float),
                          float(depth), out)
        return out

    def packed(self) -> Vec:
        """[amplitude, surge_amplitude, direction, gravity, T_1, phase_1, ...] for the kernels."""
        return np.array([self.amplitude, self.surge_amplitude, self.direction, self.gravity,
                         *(v for pair in zip(self._periods, self.phases, strict=True) for v in pair)], dtype=float)


# --- schedule ------------------------------------------------------------------------

Change = dict[str, Any]


@dataclass
class DisturbanceSchedule:
    """All disturbances of a scenario, a description: a run of the current is `current_run`.

    ``parametric`` is a list of (time, {param: value}) plant changes, kept sorted by time.
    """

    pushes: tuple[Push, ...] = ()
    current_model: GaussMarkovCurrent | None = None
    waves: Waves | None = None
    parametric: list[tuple[float, Change]] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.pushes = tuple(self.pushes)
        self.parametric = sorted(((float(t), dict(c)) for t, c in self.parametric), key=lambda x: x[0])
        self._times = [t for t, _ in self.parametric]

    def wrench(self, t: float, R: NDArray[np.float64], depth: float) -> Vec:
        """Body-frame disturbance wrench (6,): pushes plus waves."""
        w = push_wrench(self.pushes, t, R)
        return w if self.waves is None else w + self.waves.wrench(t, R, depth)

    def current_run(self) -> CurrentRun | None:
        """A new run of the current process (from its start and seed); None without a current."""
        return None if self.current_model is None else CurrentRun(self.current_model)

    def pushes_starting(self, t_prev: float, t: float) -> list[tuple[int, Push]]:
        """(index, push) of the pushes whose start lies in (t_prev, t], in schedule order."""
        return [(i, p) for i, p in enumerate(self.pushes) if t_prev < p.start <= t]

    def parametric_due(self, t_prev: float, t: float) -> list[Change]:
        """Copies of the changes with time in (t_prev, t], in time order.

        Pass ``t_prev=-math.inf`` on the first step so changes at t = 0 are applied.
        """
        lo, hi = bisect.bisect_right(self._times, t_prev), bisect.bisect_right(self._times, t)
        return [copy.deepcopy(c) for _, c in self.parametric[lo:hi]]
