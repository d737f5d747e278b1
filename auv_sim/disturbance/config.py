"""A scenario's ``disturbances`` mapping (pushes, current, waves, parametric) checked and built
into a `auv_sim.disturbance.schedule.DisturbanceSchedule`; every error names the key and the value."""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from auv_control.errors import ConfigError
from auv_sim.disturbance.schedule import (
    Change,
    DisturbanceSchedule,
    GaussMarkovCurrent,
    Push,
    Waves,
    checked_float,
    checked_vector,
)

__all__ = ['schedule_from_config']


def _mapping(value: Any, where: str, allowed: set[str]) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ConfigError(f'{where} must be a mapping, got {value!r}')
    unknown = sorted(set(value) - allowed)
    if unknown:
        raise ConfigError(f'{where}: unknown key {unknown[0]!r}; allowed {sorted(allowed)}')
    return value


def _list(value: Any, where: str) -> Sequence[Any]:
    if not isinstance(value, (list, tuple)):
        raise ConfigError(f'{where} must be a list, got {value!r}')
    return value


def _need(cfg: Mapping[str, Any], key: str, where: str) -> Any:
    if key not in cfg:
        raise ConfigError(f'{where}: missing key {key!r}')
    return cfg[key]


def _push(cfg: Any, where: str) -> Push:
    c = _mapping(cfg, where, {'start', 'duration', 'force', 'torque', 'frame', 'ramp_fraction'})
    try:
        wrench = np.concatenate([checked_vector('force', c.get('force', [0.0] * 3), 3),
                                 checked_vector('torque', c.get('torque', [0.0] * 3), 3)])
        return Push(start=_need(c, 'start', where), duration=_need(c, 'duration', where),
                    wrench=wrench, frame=c.get('frame', 'world'),
                    ramp_fraction=c.get('ramp_fraction', 0.1))
    except ConfigError as err:
        msg = str(err)
        raise ConfigError(msg if msg.startswith(where) else f'{where}.{msg}') from None


def _current(cfg: Any, seed: np.random.SeedSequence) -> GaussMarkovCurrent:
    w = 'current'
    c = _mapping(cfg, w, {'speed', 'direction_deg', 'mu', 'sigma', 'min', 'max', 'direction_mu',
                          'direction_sigma_deg', 'vertical'})
    v_max = c.get('max', math.inf)
    args = dict(
        mean_speed=checked_float(f'{w}.speed', _need(c, 'speed', w), lo=0.0),
        mean_direction=math.radians(checked_float(f'{w}.direction_deg', c.get('direction_deg', 0.0))),
        mu=checked_float(f'{w}.mu', c.get('mu', 0.0), lo=0.0),
        sigma=checked_float(f'{w}.sigma', c.get('sigma', 0.0), lo=0.0),
        v_min=checked_float(f'{w}.min', c.get('min', 0.0), lo=0.0),
        v_max=v_max if v_max == math.inf else checked_float(f'{w}.max', v_max, lo=0.0),
        direction_mu=checked_float(f'{w}.direction_mu', c.get('direction_mu', 0.0), lo=0.0),
        direction_sigma=math.radians(checked_float(f'{w}.direction_sigma_deg',
                                            c.get('direction_sigma_deg', 0.0), lo=0.0)),
        vertical=checked_float(f'{w}.vertical', c.get('vertical', 0.0)))
    try:
        return GaussMarkovCurrent(**args, seed=seed)
    except ConfigError as err:  # cross-field rules: min <= speed <= max
        raise ConfigError(f'{w}.{err} (min={args["v_min"]}, max={args["v_max"]})') from None


def _waves(cfg: Any, rng: np.random.Generator) -> Waves:
    w = 'waves'
    c = _mapping(cfg, w, {'amplitude', 'period', 'direction_deg', 'surge_amplitude', 'components'})
    n = c.get('components', 1)
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise ConfigError(f'{w}.components must be an integer >= 1, got {n!r}')
    phases = tuple(rng.uniform(0.0, 2.0 * math.pi, n)) if n > 1 else (0.0,)
    return Waves(amplitude=checked_float(f'{w}.amplitude', _need(c, 'amplitude', w), lo=0.0),
                 period=checked_float(f'{w}.period', _need(c, 'period', w), lo=0.0, strict=True),
                 direction=math.radians(checked_float(f'{w}.direction_deg', c.get('direction_deg', 0.0))),
                 surge_amplitude=checked_float(f'{w}.surge_amplitude', c.get('surge_amplitude', 0.0), lo=0.0),
                 components=n, phases=phases)


def _change(cfg: Any, where: str) -> tuple[float, Change]:
    c = _mapping(cfg, where, {'time', 'set'})
    t = checked_float(f'{where}.time', _need(c, 'time', where))
    values = _need(c, 'set', where)
    if not isinstance(values, Mapping) or not values:
        raise ConfigError(f'{where}.set must be a non-empty mapping of param: value, got {values!r}')
    out: Change = {}
    for name, v in values.items():
        key = f'{where}.set.{name}'
        if not isinstance(name, str) or not name.isidentifier():
            raise ConfigError(f'{where}.set: parameter name must be an identifier, got {name!r}')
        if isinstance(v, (list, tuple)):
            out[name] = [checked_float(key, x) for x in v]
        else:
            out[name] = checked_float(key, v)
    return t, out


def schedule_from_config(cfg: Mapping[str, Any], seed: int) -> DisturbanceSchedule:
    """Build a DisturbanceSchedule from a config dict (keys pushes, current, waves, parametric).

    The seed fixes the current process and the wave phases (independent streams).

    Raises:
        ConfigError: naming the key and value.
    """
    c = _mapping({} if cfg is None else cfg, 'disturbances', {'pushes', 'current', 'waves', 'parametric'})
    seed_current, seed_waves = np.random.SeedSequence(seed).spawn(2)
    rng_waves = np.random.default_rng(seed_waves)
    pushes = tuple(_push(p, f'pushes[{i}]') for i, p in enumerate(_list(c.get('pushes', []), 'pushes')))
    changes = [_change(p, f'parametric[{i}]')
               for i, p in enumerate(_list(c.get('parametric', []), 'parametric'))]
    return DisturbanceSchedule(
        pushes=pushes,
        current_model=None if c.get('current') is None else _current(c['current'], seed_current),
        waves=None if c.get('waves') is None else _waves(c['waves'], rng_waves),
        parametric=changes)
