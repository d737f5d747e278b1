"""The reference from a scenario's config: ``{axis_name: {type: ..., ...}}`` -> a `Reference`
of the profiles of `auv_control.guidance.trajectory`, angles given in degrees (keys ending in ``_deg``)
and converted here; every error names the axis and the key.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from auv_control.config.params import AXES
from auv_control.errors import ConfigError
from auv_control.guidance.trajectory import (
    ANGLE_AXES,
    Constant,
    Profile,
    Reference,
    Sinusoid,
    Spline,
    Waypoints,
    finite_number,
    profile_from_csv,
)

_KEYS = {  # type -> (required, optional) keys, linear-axis spelling
    'constant': ({'value'}, set()),
    'waypoints': ({'times', 'values'}, set()),
    'sinusoid': ({'offset', 'amplitude', 'period'}, {'phase_deg', 'start', 'ramp'}),
    'spline': ({'times', 'values'}, {'bc'}),
    'csv': ({'file', 'column'}, {'bc'}),
}
_ANGLE_KEYS = {'value', 'values', 'offset', 'amplitude'}  # spelled with _deg on angle axes


def _seq(spec: Mapping, key: str, scale: float) -> tuple[float, ...]:
    raw = spec[key]
    if not isinstance(raw, (list, tuple)):
        raise ConfigError(f'{key!r} must be a list of numbers, got {raw!r}')
    return tuple(finite_number(key, v) * scale for v in raw)


def _profile(spec: Any, angle: bool, base_dir: Path) -> Profile:
    if not isinstance(spec, Mapping):
        raise ConfigError(f'must be a mapping with a type, got {spec!r}')
    kind = spec.get('type')
    if kind not in _KEYS:
        raise ConfigError(f"key 'type' must be one of {sorted(_KEYS)}, got {kind!r}")

    def key(k: str) -> str:
        return f'{k}_deg' if angle and k in _ANGLE_KEYS else k

    req, opt = _KEYS[kind]
    allowed = {key(k) for k in req} | opt | {'type'}
    for k in spec:
        if k not in allowed:
            hint = f' (angle axes use {key(k)!r}, in degrees)' if key(k) != k else ''
            raise ConfigError(f'unknown key {k!r} for type {kind!r}{hint}; allowed {sorted(allowed)}')
    for k in sorted({key(k) for k in req} - set(spec)):
        raise ConfigError(f'missing key {k!r} for type {kind!r}')
    scale = math.pi / 180.0 if angle else 1.0

    if kind == 'constant':
        return Constant(finite_number(key('value'), spec[key('value')]) * scale)
    if kind in ('waypoints', 'spline'):
        t, v = _seq(spec, 'times', 1.0), _seq(spec, key('values'), scale)
        if len(t) != len(v):
            raise ConfigError(f"{key('values')!r} has {len(v)} entries but 'times' has {len(t)}")
        return Waypoints(t, v) if kind == 'waypoints' else Spline(t, v, bc=spec.get('bc', 'clamped'))
    if kind == 'sinusoid':
        return Sinusoid(finite_number(key('offset'), spec[key('offset')]) * scale,
                        finite_number(key('amplitude'), spec[key('amplitude')]) * scale,
                        finite_number('period', spec['period'], positive=True),
                        phase=math.radians(finite_number('phase_deg', spec.get('phase_deg', 0.0))),
                        start=finite_number('start', spec.get('start', 0.0)), ramp=spec.get('ramp'))
    path = Path(str(spec['file']))
    return profile_from_csv(path if path.is_absolute() else base_dir / path, str(spec['column']),
                            bc=spec.get('bc', 'clamped'), scale=scale)


def reference_from_config(cfg: Mapping, base_dir: Path | None = None,
                          hold: Sequence[float] = (0.0,) * 6) -> Reference:
    """Build a Reference from ``{axis_name: {type: ..., ...}}`` (angles in degrees).

    Types: constant (value), waypoints (times, values), sinusoid (offset, amplitude, period,
    phase_deg, start, ramp), spline (times, values, bc), csv (file, column, bc; file relative
    to ``base_dir``, a column on an angle axis in degrees). On phi/theta/psi the keys value,
    values, offset and amplitude are spelled value_deg, values_deg, offset_deg, amplitude_deg.

    Raises:
        ConfigError: naming the axis and key.
    """
    if not isinstance(cfg, Mapping):
        raise ConfigError(f'reference config must be a mapping of axis -> profile, got {cfg!r}')
    base = Path('.') if base_dir is None else Path(base_dir)
    profiles: dict[int, Profile] = {}
    for name, spec in cfg.items():
        if name not in AXES:
            raise ConfigError(f'unknown reference axis {name!r}; expected one of {AXES}')
        axis = AXES.index(name)
        try:
            profiles[axis] = _profile(spec, axis in ANGLE_AXES, base)
        except ConfigError as err:
            raise ConfigError(f'reference axis {name!r}: {err}') from None
    return Reference(profiles, hold)
