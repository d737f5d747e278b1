"""Parameter schemas of the controller, thrust allocator, trajectory generator and recorder
nodes (auv_control.config.schema; docs/interfaces.md lists them). The node shells declare exactly
these, through ``auv_control.nodes.params_bridge.NodeParams``."""
from __future__ import annotations

from dataclasses import MISSING, dataclass

from auv_control.config.params import FAILSAFE_MODES, ControllerParams, EstimatorParams, SampleLimits
from auv_control.config.schema import check_bounds, group, spec
from auv_control.errors import ConfigError

#: Upper bound of a thruster index before the vehicle is known; a node narrows it to n - 1.
MAX_THRUSTERS = 64


def duration_spec(meaning: str) -> float:
    """The run length every node of a run shares (bringup sets it)."""
    return spec(-1.0, f'Run length shared by every node; {meaning}', lo=-1.0, hi=1e6, units='s', read_only=True)


#: ``thread_priority``: 0 (the normal scheduler) or a SCHED_FIFO priority (bringup's --rt-priority too)
PRIORITY_RANGE = (0, 99)


def priority_spec() -> int:
    """SCHED_FIFO priority of a node of the sensor-to-thrust chain (auv_control.nodes.priority)."""
    return spec(0, "SCHED_FIFO priority of the process's threads (1-99; needs CAP_SYS_NICE or an rtprio "
                'limit); 0: the normal scheduler', lo=PRIORITY_RANGE[0], hi=PRIORITY_RANGE[1], read_only=True)


@dataclass(frozen=True)
class ControllerNodeParams:
    """The controller node: nominal model, timing, estimator, sample checks, failsafe, law."""

    vehicle: str = spec('leonard', 'Nominal model preset (config/vehicles or a path)', read_only=True)
    period: float = spec(0.01, "Control period: the first step's dt; a sample older than two periods pauses "
                         'adaptation', lo=1e-4, hi=1.0, units='s', read_only=True)
    duration: float = duration_spec('<= 0: unknown or forever')
    sensor_timeout: float = spec(1.0, 'Pressure/IMU older than this (ROS clock, or no data on the steady clock) '
                                 '-> failsafe', lo=0.01, hi=60.0, units='s', read_only=True)
    thread_priority: int = priority_spec()
    failsafe_mode: str = spec('zero', 'Failsafe wrench: zero | hold (nominal buoyancy compensation)',
                              read_only=True, choices=FAILSAFE_MODES)
    estimator: EstimatorParams = group(EstimatorParams)
    limits: SampleLimits = group(SampleLimits)
    control: ControllerParams = group(ControllerParams)

    def __post_init__(self) -> None:
        check_bounds(self)


@dataclass(frozen=True)
class AllocatorNodeParams:
    """The thrust allocator node."""

    vehicle: str = spec('leonard', 'Vehicle preset giving the thruster layout', read_only=True)
    failed_thrusters: tuple[int, ...] = spec((-1,), 'Indices of failed thrusters (0..n-1 of the vehicle), '
                                             'excluded from B; [-1]: none',
                                             lo=-1, hi=MAX_THRUSTERS - 1)
    weights: tuple[float, ...] = spec((1.0,) * 6, 'Wrench-component weights used when the wrench is infeasible',
                                      lo=1e-6, hi=1e6, length=6)
    wrench_timeout: float = spec(0.5, 'No wrench for this long (steady clock) -> all thrusters 0', lo=0.01,
                                 hi=60.0, units='s', read_only=True)
    duration: float = duration_spec('<= 0: unknown or forever')
    thread_priority: int = priority_spec()

    def __post_init__(self) -> None:
        check_bounds(self)


@dataclass(frozen=True)
class TrajectoryParams:
    """The trajectory generator node (look-ahead windows of the scenario's reference)."""

    scenario: str = spec('nominal', 'Scenario: a name in config/scenarios or a path to a YAML file',
                         read_only=True)
    period: float = spec(0.01, 'Window grid step; must equal the control period', lo=1e-4, hi=1.0, units='s',
                         read_only=True)
    window: float = spec(2.0, 'Look-ahead window length, a multiple of period', lo=1e-3, hi=600.0, units='s',
                         read_only=True)
    duration: float = duration_spec("-1: the scenario's; 0: forever")
    path_horizon: float = spec(10.0, 'Length of reference/path ahead; 0: no path', lo=0.0, hi=600.0, units='s',
                               read_only=True)
    path_step: float = spec(0.1, 'Time step between the poses of reference/path', lo=1e-3, hi=10.0, units='s',
                            read_only=True)

    def __post_init__(self) -> None:
        check_bounds(self)
        n = round(self.window / self.period)
        if n < 1 or abs(n * self.period - self.window) > 1e-9 * max(self.window, 1.0):
            raise ConfigError(f'window={self.window!r} must be a positive multiple of period={self.period!r}')


@dataclass(frozen=True)
class RecorderParams:
    """The recorder node; ``output`` and ``topics`` have no fixed default: the node gives a
    time-stamped bag name and the contract topics."""

    output: str = spec(MISSING, 'Bag directory to create (must not exist); one per run', read_only=True)
    topics: tuple[str, ...] = spec(MISSING, 'Topics to record (relative names resolve in the node namespace)',
                                   read_only=True)
    discover: bool = spec(True, 'Also record new topics appearing in the namespace (1 s wall checks)',
                          read_only=True)
    provenance: str = spec('{}', 'JSON object: scenario, parameters, vehicle, controller, version, git',
                           read_only=True)
    flush_period: float = spec(0.5, 'Wall time between MCAP chunk flushes (bounds the loss on a kill)',
                               lo=0.01, hi=60.0, units='s', read_only=True)

    def __post_init__(self) -> None:
        check_bounds(self)


@dataclass(frozen=True)
class ViewerParams:
    """The Foxglove viewer node; ``topics`` has no fixed default: the node serves its whole list."""

    topics: tuple[str, ...] = spec(MISSING, "Topics to serve (names from the viewer's list)", read_only=True)
    host: str = spec('127.0.0.1', 'Address to bind (default: localhost only)', read_only=True)
    port: int = spec(8765, 'WebSocket port (0: any free port)', lo=0, hi=65535, read_only=True)
    tf_from_odometry: str = spec('auto', 'Serve /tf built from the ground truth: auto (where tf2_msgs is not '
                                 'importable) | true | false', read_only=True, choices=('auto', 'true', 'false'))

    def __post_init__(self) -> None:
        check_bounds(self)
