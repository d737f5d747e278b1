"""Parameter schemas of the simulator and disturbance nodes (auv_control.config.schema), and the
schema of every node of the suite by node name (for the params-file check and the docs)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

from auv_control.config.node_params import (
    MAX_THRUSTERS,
    AllocatorNodeParams,
    ControllerNodeParams,
    RecorderParams,
    TrajectoryParams,
    ViewerParams,
    duration_spec,
    priority_spec,
)
from auv_control.config.schema import Param, check_bounds, group, params_of, spec
from auv_sim.plant.sensors import SensorNoise

SIM_MODES = ('lockstep', 'realtime')


@dataclass(frozen=True)
class SimulatorParams:
    """The simulator node. Settable at run time: the plant changes (buoyancy_offset,
    damping_scale, added_mass_scale) and the fault injection fail_thruster."""

    scenario: str = spec('nominal', 'Scenario: a name in config/scenarios or a path to a YAML file',
                         read_only=True)
    vehicle: str = spec('', "Vehicle preset (empty: the scenario's)", read_only=True)
    period: float = spec(0.01, 'Control and sensor period', lo=1e-4, hi=1.0, units='s', read_only=True)
    substeps: int = spec(2, 'RK4 steps per period', lo=1, hi=1000, read_only=True)
    mode: str = spec('lockstep', 'lockstep | realtime', read_only=True, choices=SIM_MODES)
    duration: float = duration_spec("-1: the scenario's; 0: forever")
    thread_priority: int = priority_spec()
    watchdog_timeout: float = spec(10.0, 'Lockstep: no command at all for this long (wall time) -> a zero-thrust '
                                   'step, a fault', lo=0.01, hi=600.0, units='s', read_only=True)
    fault_timeout: float = spec(10.0, 'Lockstep: only failsafe commands for this long (wall time) -> the failsafe '
                                'is applied, a fault', lo=0.01, hi=600.0, units='s', read_only=True)
    seed: int = spec(-1, "Noise and plant-draw seed (-1: the scenario's)", lo=-1, hi=2**31 - 1, read_only=True)
    plant_profile: str = spec('', "Plant profile: a name in config/profiles or a path to a YAML file (empty: the "
                              "scenario's; docs/realism.md)", read_only=True)
    wait_for: tuple[str, ...] = spec(('',), 'Node names to wait for before the first step', read_only=True)
    lockstep_disturbance: bool = spec(False, 'Also wait for disturbance/wrench and disturbance/current stamped '
                                      't_k each step', read_only=True)
    noise: SensorNoise = group(SensorNoise, prefix='noise.')
    buoyancy_offset: float = spec(0.0, 'Buoyancy added to rho g V, e.g. floats', lo=-1e3, hi=1e3, units='N')
    damping_scale: tuple[float, ...] = spec((1.0,) * 6, 'Per-axis damping scale of the plant', lo=0.01,
                                            hi=100.0, length=6)
    added_mass_scale: float = spec(1.0, 'Added-mass scale of the plant', lo=0.01, hi=100.0)
    fail_thruster: int = spec(-1, "Run-time fault: this thruster (0..n-1 of the vehicle) stops producing thrust, "
                              "in addition to the scenario's failed_thrusters; -1: none", lo=-1, hi=MAX_THRUSTERS - 1)
    visual_period: float = spec(0.1, 'Sim time between /tf (where tf2_msgs is importable) and thrusters/markers '
                                'messages, on the step grid; 0: none', lo=0.0, hi=10.0, units='s', read_only=True)

    def __post_init__(self) -> None:
        check_bounds(self)


@dataclass(frozen=True)
class DisturbanceParams:
    """The disturbance injector node."""

    scenario: str = spec('nominal', 'Scenario: a name in config/scenarios or a path to a YAML file',
                         read_only=True)
    simulator_node: str = spec('simulator', 'Name of the simulator node whose plant parameters are set '
                               '(resolved in this namespace)', read_only=True)
    duration: float = duration_spec("-1: the scenario's; 0: forever")

    def __post_init__(self) -> None:
        check_bounds(self)


#: Node name -> its schema (with the node's own defaults where the schema has none).
NODE_SCHEMAS: dict[str, Callable[[], Any]] = {
    'controller': ControllerNodeParams,
    'thrust_allocator': AllocatorNodeParams,
    'simulator': SimulatorParams,
    'trajectory_generator': TrajectoryParams,
    'disturbance_injector': DisturbanceParams,
    'recorder': lambda: RecorderParams(output='bags/run_<UTC time>', topics=('<the contract topics>',)),
    'viewer': lambda: ViewerParams(topics=('<the viewer topics>',)),
}


def thruster_limits(node: str, n_thrusters: int) -> dict[str, tuple[float, float]]:
    """The ranges a node narrows once its vehicle's thruster count is known."""
    names = {'thrust_allocator': ('failed_thrusters',), 'simulator': ('fail_thruster',)}.get(node, ())
    return {name: (-1, n_thrusters - 1) for name in names}


def node_params(node: str, n_thrusters: int | None = None) -> dict[str, Param]:
    """The flat parameters of one node of the suite, by node name."""
    limits = thruster_limits(node, n_thrusters) if n_thrusters is not None else None
    return params_of(NODE_SCHEMAS[node](), limits=limits)


def params_file_findings(text: str) -> list[str]:
    """What is wrong with one ROS params file against the node schemas: an unknown node or
    parameter name, a value the schema refuses (an integer for a float parameter included:
    rcl would read it as an INTEGER), and a value that differs from the schema's default with
    no comment on its line or the line above saying why. Empty when the file is fine."""
    import yaml
    lines = text.splitlines()
    data = yaml.safe_load(text)
    root = yaml.compose(text)
    out: list[str] = []
    for key_node, value_node in root.value:
        node = key_node.value.rsplit('/', 1)[-1]
        if node not in NODE_SCHEMAS:
            out.append(f'line {key_node.start_mark.line + 1}: unknown node {key_node.value!r}')
            continue
        table = node_params(node)
        params = {k.value: v for k, v in value_node.value}.get('ros__parameters')
        values = data[key_node.value].get('ros__parameters') or {}
        for name, line, value in _flat_entries(params, values, ''):
            where = f'line {line + 1}: {node} {name}'
            p = table.get(name)
            if p is None:
                out.append(f'{where}: unknown parameter (not in the {node} schema)')
                continue
            if p.kind is float and any(isinstance(v, int) and not isinstance(v, bool)
                                       for v in (value if isinstance(value, list) else [value])):
                out.append(f'{where}={value!r}: write a float (rcl reads an integer as INTEGER)')
                continue
            try:
                checked = p.check(value)
            except ValueError as err:
                out.append(f'{where}: {err}')
                continue
            commented = '#' in lines[line] or (line > 0 and lines[line - 1].lstrip().startswith('#'))
            if checked != p.default and not commented:
                out.append(f'{where}={value!r} differs from the default {p.default!r} without a comment saying why')
    return out


def _flat_entries(node: Any, values: Any, prefix: str):
    """(flat name, 0-based line of the key, value) of a ros__parameters mapping."""
    if node is None:
        return
    for key_node, value_node in node.value:
        name, value = prefix + key_node.value, values[key_node.value]
        if isinstance(value, dict):
            yield from _flat_entries(value_node, value, name + '.')
        else:
            yield name, key_node.start_mark.line, value


def _fmt(v: Any) -> str:
    if isinstance(v, tuple):
        return '[' + ', '.join(_fmt(x) for x in v) + ']'
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        return f'{v:g}'
    return f"'{v}'" if isinstance(v, str) else str(v)


def markdown_tables() -> str:
    """docs/interfaces.md's parameter reference, from the schemas (a unit test keeps the doc
    equal to this). Per-axis gains are listed once as ``<axis>.name``."""
    from auv_control.config.params import AXES
    out = []
    for node in NODE_SCHEMAS:
        rows: dict[str, list[tuple[str, Param]]] = {}
        for name, p in node_params(node).items():
            axis, _, rest = name.partition('.')
            key = f'<axis>.{rest}' if axis in AXES and rest else name
            rows.setdefault(key, []).append((axis, p))
        out += [f'**`{node}`**', '', '| parameter | default | range | units | set at run time | description |',
                '|---|---|---|---|---|---|']
        for key, items in rows.items():
            p = items[0][1]
            defaults: dict[str, list[str]] = {}
            for axis, q in items:
                defaults.setdefault(_fmt(q.default), []).append(axis)
            default = (next(iter(defaults)) if len(defaults) == 1 else
                       ', '.join(f'{v} ({" ".join(axes)})' for v, axes in defaults.items()))
            rng = (' \\| '.join(p.choices) if p.choices else
                   f'[{_fmt(p.lo)}, {_fmt(p.hi)}]' if p.lo is not None else '')
            if p.length is not None:
                rng += f', {p.length} values'
            desc = p.desc.replace('|', '\\|')
            out.append(f'| `{key}` | {default} | {rng} | {p.units} | {"no" if p.read_only else "yes"} | {desc} |')
        out.append('')
    return '\n'.join(out)


if __name__ == '__main__':
    print(markdown_tables())
