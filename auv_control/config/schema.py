"""The one parameter-schema mechanism: frozen dataclasses whose field metadata carries the
description, range, units, fixed length and read-only flag (the type is the default's), and
the map between a schema instance and flat ROS names (``period``, ``noise.pressure``,
``z.k1_init``). ROS-free: ``auv_control.nodes.params_bridge`` declares a schema on a node and
checks every set against it.

A field is one of:

* ``spec(default, desc, ...)``: one parameter;
* ``group(Schema, prefix='noise.')``: a nested schema, its names prefixed (``''``: inline);
* ``per_key(factory, keys)``: a tuple of nested schemas, one per key, named ``key.name``.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields, replace
from typing import Any, Callable, Iterable, Mapping

from auv_control.errors import ConfigError

_KINDS = {bool: 'true or false', int: 'an integer', float: 'a number', str: 'a string'}


def spec(default: Any, desc: str, *, lo: float | None = None, hi: float | None = None,
         read_only: bool = False, choices: tuple[str, ...] | None = None, units: str = '',
         length: int | None = None) -> Any:
    """A dataclass field that is one parameter (``default=dataclasses.MISSING``: the node
    supplies the value, e.g. a time-stamped file name)."""
    meta = {'desc': desc, 'lo': lo, 'hi': hi, 'read_only': read_only, 'choices': choices, 'units': units,
            'length': length}
    if default is dataclasses.MISSING:
        return field(metadata=meta)
    return field(default=default, metadata=meta)


def group(factory: Callable[[], Any], *, prefix: str = '') -> Any:
    """A dataclass field holding a nested schema whose parameters are named ``prefix + name``."""
    return field(default_factory=factory, metadata={'group': prefix})


def per_key(factory: Callable[[], tuple], keys: Iterable[str]) -> Any:
    """A dataclass field holding one nested schema per key, named ``key + '.' + name``."""
    return field(default_factory=factory, metadata={'keys': tuple(keys)})


@dataclass(frozen=True)
class Param:
    """One flat parameter of a schema: its name, default (whose type is the parameter's),
    description, range, units, fixed length (arrays) and read-only flag."""

    name: str
    default: Any
    desc: str
    lo: float | None = None
    hi: float | None = None
    read_only: bool = False
    choices: tuple[str, ...] | None = None
    units: str = ''
    length: int | None = None

    @property
    def is_array(self) -> bool:
        return isinstance(self.default, tuple)

    @property
    def kind(self) -> type:
        """bool, int, float or str: of the value, or of each element of an array."""
        v = self.default[0] if self.is_array else self.default
        return bool if isinstance(v, bool) else type(v)

    @property
    def description(self) -> str:
        """The description with its units, as ``ros2 param describe`` shows it."""
        return f'{self.desc} [{self.units}]' if self.units else self.desc

    def check(self, value: Any) -> Any:
        """``value`` as the schema's type (an int for a float parameter becomes a float, a
        sequence a tuple); ConfigError naming the parameter when the type, the length, the
        range or the choices are broken."""
        if self.is_array:
            if hasattr(value, 'tolist'):
                value = value.tolist()
            if not isinstance(value, (list, tuple)) or not value:
                raise ConfigError(f'{self.name}={value!r} must be a non-empty list of {self._kind_text()}s')
            if self.length is not None and len(value) != self.length:
                raise ConfigError(f'{self.name}={list(value)!r} must have {self.length} entries')
            return tuple(self._check_one(x, f'{self.name}[{i}]') for i, x in enumerate(value))
        return self._check_one(value, self.name)

    def _kind_text(self) -> str:
        return {bool: 'boolean', int: 'integer', float: 'number', str: 'string'}[self.kind]

    def _check_one(self, x: Any, name: str) -> Any:
        kind = self.kind
        ok = (isinstance(x, bool) if kind is bool else
              isinstance(x, (int, float)) and not isinstance(x, bool) if kind is float else
              isinstance(x, int) and not isinstance(x, bool) if kind is int else isinstance(x, str))
        if not ok:
            raise ConfigError(f'{name}={x!r} must be {_KINDS[kind]}')
        if kind is float:
            x = float(x)
            if not math.isfinite(x):
                raise ConfigError(f'{name}={x!r} must be finite')
        if kind in (int, float) and ((self.lo is not None and x < self.lo) or (self.hi is not None and x > self.hi)):
            raise ConfigError(f'{name}={x!r} is outside its range [{_g(self.lo, "-inf")}, {_g(self.hi, "inf")}]')
        if self.choices is not None and x not in self.choices:
            raise ConfigError(f'{name}={x!r} is not one of {", ".join(self.choices)}')
        return x


def _g(x: float | None, none: str) -> str:
    return none if x is None else f'{x:g}'


def _param(f: dataclasses.Field, name: str, value: Any) -> Param:
    m = f.metadata
    return Param(name, value, m['desc'], lo=m['lo'], hi=m['hi'], read_only=m['read_only'],
                 choices=m['choices'], units=m['units'], length=m['length'])


def check_bounds(obj: Any) -> None:
    """Check every ``spec`` field of one schema instance (for ``__post_init__``); the
    message names the field."""
    for f in fields(obj):
        if 'desc' in f.metadata:
            _param(f, f.name, getattr(obj, f.name)).check(getattr(obj, f.name))


def params_of(obj: Any, *, limits: Mapping[str, tuple[float, float]] | None = None) -> dict[str, Param]:
    """The flat parameters of schema instance ``obj``, its values as the defaults, in field
    order; ``limits`` narrows ranges only known at run time (the thruster count)."""
    out: dict[str, Param] = {}
    _walk(obj, '', out)
    for name, (lo, hi) in (limits or {}).items():
        if name not in out:
            raise ConfigError(f'limits for unknown parameter {name!r}')
        out[name] = replace(out[name], lo=lo, hi=hi)
    return out


def _walk(obj: Any, prefix: str, out: dict[str, Param]) -> None:
    for f in fields(obj):
        m, v = f.metadata, getattr(obj, f.name)
        if 'keys' in m:
            for key, sub in zip(m['keys'], v, strict=True):
                _walk(sub, f'{prefix}{key}.', out)
        elif 'group' in m:
            _walk(v, prefix + m['group'], out)
        elif 'desc' in m:
            name = prefix + f.name
            if name in out:
                raise ConfigError(f'{type(obj).__name__}: parameter name {name!r} is used twice')
            out[name] = _param(f, name, v)


def to_flat(obj: Any) -> dict[str, Any]:
    """Flat name -> value (arrays as lists) of a schema instance."""
    return {n: list(p.default) if p.is_array else p.default for n, p in params_of(obj).items()}


def from_flat(base: Any, flat: Mapping[str, Any], *, limits: Mapping[str, tuple[float, float]] | None = None,
              what: str = '') -> Any:
    """``base`` with the flat values merged in, every value and every cross-field rule checked
    (on the merged values: the order of the names never matters). Raises ConfigError naming
    the parameter; ``base`` is frozen, so a rejected merge changes nothing."""
    table = params_of(base, limits=limits)
    checked = {}
    for key, value in flat.items():
        if key not in table:
            raise ConfigError(f'unknown {what + " " if what else ""}parameter {key!r}')
        checked[key] = table[key].check(value)
    return _rebuild(base, checked, '')


def _rebuild(obj: Any, flat: Mapping[str, Any], prefix: str) -> Any:
    changes: dict[str, Any] = {}
    for f in fields(obj):
        m, v = f.metadata, getattr(obj, f.name)
        if 'keys' in m:
            new = tuple(_rebuild(sub, flat, f'{prefix}{key}.') for key, sub in zip(m['keys'], v, strict=True))
            if any(a is not b for a, b in zip(new, v, strict=True)):
                changes[f.name] = new
        elif 'group' in m:
            sub = _rebuild(v, flat, prefix + m['group'])
            if sub is not v:
                changes[f.name] = sub
        elif prefix + f.name in flat:
            changes[f.name] = flat[prefix + f.name]
    if not changes:
        return obj
    try:
        return replace(obj, **changes)
    except ConfigError as err:  # a cross-field rule of this group: name it with the prefix
        raise ConfigError(f'{prefix}{err}') from None
