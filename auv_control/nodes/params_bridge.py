"""Schema (auv_control.config.schema) -> ROS parameter declarations, and ROS parameter sets ->
validated schema values: the one way every node of the suite declares its parameters."""
from __future__ import annotations

from typing import Any, Callable, Generic, Iterable, Mapping, TypeVar

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter

from auv_control.config.schema import Param, from_flat, params_of
from auv_control.errors import ConfigError
from auv_control.nodes.common import ParameterError

S = TypeVar('S')


def descriptor(p: Param) -> ParameterDescriptor:
    """The ParameterDescriptor of one schema parameter: description (with units), read-only,
    the range (IntegerRange for integers; rclpy enforces it on scalars, the schema check on
    every element of an array), and the choices and fixed length in additional_constraints."""
    d = ParameterDescriptor(name=p.name, description=p.description, read_only=p.read_only)
    if p.lo is not None and p.hi is not None:
        if p.kind is int:
            d.integer_range = [IntegerRange(from_value=int(p.lo), to_value=int(p.hi), step=1)]
        else:
            d.floating_point_range = [FloatingPointRange(from_value=float(p.lo), to_value=float(p.hi))]
    constraints = []
    if p.choices:
        constraints.append('one of: ' + ', '.join(p.choices))
    if p.length is not None:
        constraints.append(f'exactly {p.length} values')
    if p.is_array and p.lo is not None:
        constraints.append('the range applies to each value')
    d.additional_constraints = '; '.join(constraints)
    return d


def _declare(node: Node, p: Param) -> Any:
    try:
        return node.declare_parameter(p.name, list(p.default) if p.is_array else p.default, descriptor(p)).value
    except InvalidParameterValueException as err:
        raise ParameterError(f'parameter {p.name!r}: {err}') from None


def _plain(values: Mapping[str, Any]) -> dict[str, Any]:
    return {k: (list(v) if hasattr(v, 'tolist') or isinstance(v, (list, tuple)) else v) for k, v in values.items()}


class NodeParams(Generic[S]):
    """A node's parameters from one schema instance ``base`` (its values are the defaults).

    Declares every flat parameter (values from params files and ``-p``) and validates them
    together (ParameterError naming the parameter); ``limits_from=(names, f)`` declares
    ``names`` first and narrows ranges to ``f(*their values)``. Then every set is validated in the
    on-set callback: the schema (types, ranges, cross-field rules on the merged values) and
    ``prepare(candidate)``, which may raise ConfigError/ValueError and returns what ``commit``
    needs (e.g. a new plant); nothing changes there. The post-set callback commits: ``value``
    becomes the candidate and ``commit(old, new, prepared, names)`` runs. Names the schema
    does not have (use_sim_time) are left to their owners."""

    def __init__(self, node: Node, base: S, *, limits: Mapping[str, tuple[float, float]] | None = None,
                 limits_from: tuple[tuple[str, ...], Callable[..., Mapping[str, tuple[float, float]]]] | None = None,
                 prepare: Callable[[S], Any] | None = None,
                 commit: Callable[[S, S, Any, tuple[str, ...]], None] | None = None) -> None:
        values: dict[str, Any] = {}
        if limits_from is not None:  # ranges that follow from other parameters (the vehicle's thrusters)
            keys, limits_of = limits_from
            first = params_of(base)
            for key in keys:
                values[key] = _declare(node, first[key])
            limits = {**(limits or {}), **limits_of(*(values[k] for k in keys))}
        self.limits = dict(limits or {})
        self.table = params_of(base, limits=self.limits)
        for name, p in self.table.items():
            if name not in values:
                values[name] = _declare(node, p)
        try:
            self.value: S = from_flat(base, _plain(values), limits=self.limits)
        except ConfigError as err:
            raise ParameterError(str(err)) from None
        self._prepare, self._commit = prepare, commit
        self._pending: tuple[S, Any, tuple[str, ...]] | None = None
        node.add_on_set_parameters_callback(self._on_set)
        node.add_post_set_parameters_callback(self._post_set)

    def check(self, params: Iterable[Parameter]) -> tuple[S, Any, tuple[str, ...]] | str:
        """The candidate (value, prepared, names) after a set of ``params``, or why it is refused."""
        mine = {p.name: p.value for p in params if p.name in self.table}
        try:
            candidate = from_flat(self.value, _plain(mine), limits=self.limits) if mine else self.value
            prepared = self._prepare(candidate) if self._prepare is not None and mine else None
        except (ConfigError, TypeError, ValueError) as err:
            return str(err)
        return candidate, prepared, tuple(mine)

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        got = self.check(params)
        if isinstance(got, str):
            self._pending = None
            return SetParametersResult(successful=False, reason=got)
        self._pending = got if got[2] else None
        return SetParametersResult(successful=True)

    def _post_set(self, params: list[Parameter]) -> None:
        if self._pending is None:
            return
        (candidate, prepared, names), self._pending = self._pending, None
        old, self.value = self.value, candidate
        if self._commit is not None:
            self._commit(old, candidate, prepared, names)
