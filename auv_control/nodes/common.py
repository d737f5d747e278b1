"""Shared rclpy plumbing for the node shells: entry point, QoS, time stamps, config lookup."""
from __future__ import annotations

import os
import sys
import time
from pathlib import Path
from typing import Callable, NoReturn

import rclpy
from rclpy.duration import Duration
from rclpy.exceptions import InvalidParameterException, ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from auv_control.config.params_file import check_params_file
from auv_control.config.paths import config_dir  # noqa: F401 (re-exported)
from auv_control.errors import ConfigError
from auv_control.nodes import priority
from auv_control.nodes.kernel_load import CompileReport, track_compiles
from auv_control.runtime.stop import STOP

# Data publishers: reliable and volatile (live data, as ROS users expect: a late
# `ros2 topic echo` prints the next sample, not a history); keep-last 1000 so that nothing is
# dropped for a slow matched reader. Late joiners are handled by the simulator's start-up
# handshake, which waits until every recorder reports that it has matched every publisher.
QOS_DATA = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                      durability=DurabilityPolicy.VOLATILE)
# Data subscriptions of the nodes: live samples only, deep enough that nothing is dropped at
# lockstep rates.
QOS_DATA_IN = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
# Latched: the last sample is delivered to late joiners (reference windows, run status).
QOS_LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)
# The newest sample only: rclpy's TimeSource subscribes to /clock so (best effort, depth 1).
QOS_NEWEST = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT)
# /clock as Gazebo's bridge publishes it (reliable, volatile, keep last 10); rclpy's and
# rclcpp's time sources subscribe best-effort depth 1, which matches.
QOS_CLOCK = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                       durability=DurabilityPolicy.VOLATILE)
# diagnostics as diagnostic_updater publishes them (reliable, volatile); depth 10 so that a
# burst of status changes is not overwritten before a monitor takes it.
QOS_DIAGNOSTICS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                             durability=DurabilityPolicy.VOLATILE)

NS = 1_000_000_000
SPIN_SLICE = 0.1  # s: how often `spin` looks at its stop conditions


def stamp_to_ns(stamp) -> int:
    """builtin_interfaces/Time -> integer nanoseconds."""
    return int(stamp.sec) * NS + int(stamp.nanosec)


def ns_to_stamp(ns: int):
    """Integer nanoseconds -> builtin_interfaces/Time."""
    from builtin_interfaces.msg import Time
    return Time(sec=int(ns // NS), nanosec=int(ns % NS))


class ParameterError(ConfigError):
    """A parameter value (from -p, a params file or a set) breaks its range or a rule."""


def params_files(args: list[str]) -> list[str]:
    """The ``--params-file`` paths among the ROS arguments of a command line."""
    out, ros = [], False
    for i, a in enumerate(args):
        if a == '--ros-args':
            ros = True
        elif a == '--':
            ros = False
        elif ros and a == '--params-file' and i + 1 < len(args):
            out.append(args[i + 1])
    return out


def unknown_file_params(path: str, node_name: str, declared: set[str]) -> list[str]:
    """Names set for ``node_name`` by its own entry in params file ``path`` (``/**/name``,
    ``/name``, ``name``, a namespace ``/ns/name`` or nested namespaces; not ``/**``, which is
    meant for every node) that the node does not declare: a typo or an old name, which rcl
    would silently ignore."""
    import yaml
    data = yaml.safe_load(Path(path).read_text())
    found: list[str] = []

    def flat(values: dict, prefix: str) -> None:
        for k, v in values.items():
            if isinstance(v, dict):
                flat(v, f'{prefix}{k}.')
            elif f'{prefix}{k}' not in declared:
                found.append(f'{prefix}{k}')

    def walk(node: dict, names: list[str]) -> None:
        for key, value in node.items():
            if key == 'ros__parameters':
                if names and names[-1] == node_name:
                    flat(value, '')
            elif isinstance(value, dict):
                walk(value, names + [n for n in str(key).split('/') if n])

    walk(data, [])
    return found


def _warn_unknown(node: Node, files: list[str]) -> None:
    declared = set(node.list_parameters([], 0).names)
    for path in files:
        unknown = unknown_file_params(path, node.get_name(), declared)
        if unknown:
            node.get_logger().warn(f'{path}: {", ".join(unknown)} not parameters of {node.get_name()} '
                                   '(ignored; a typo or an old name? `ros2 param list` shows the names)')


def _error_line(err: Exception, files: list[str]) -> str:
    text = str(err)
    if files and isinstance(err, (ParameterError, ParameterException)):
        text += f' (parameters from {", ".join(files)} and -p)'
    return ' '.join(text.split())  # one line


def make_executor(context=None):
    """The suite's executor: rclpy's EventsExecutor (C++ event queue: no wait-set rebuild per
    callback; a two-process ping-pong runs about 3x faster than SingleThreadedExecutor)."""
    if os.environ.get('AUV_EXECUTOR') == 'single':  # for comparisons (bench/graph.py)
        from rclpy.executors import SingleThreadedExecutor
        return SingleThreadedExecutor(context=context)
    from rclpy.experimental import EventsExecutor
    return EventsExecutor(context=context)


def spin(executor, nodes: list[Node], until: Callable[[], bool]) -> None:
    """Spin ``nodes`` until ``until()``, SIGINT/SIGTERM (:data:`auv_control.runtime.stop.STOP`), or
    the end of the context; returns at once when a signal came before."""
    STOP.executor = executor
    STOP.spinning = True
    for n in nodes:
        executor.add_node(n)
    never = Future()  # spin 0.1 s at a time in the executor's own loop: no Python round per callback
    while not STOP.requested and rclpy.ok() and not until():
        executor.spin_until_future_complete(never, timeout_sec=SPIN_SLICE)


def close_nodes(nodes: list[Node]) -> None:
    """``close()`` (drain, write files; context still valid) then ``destroy_node`` for each
    node, in the given order; a failure in one is logged and the others still close."""
    for n in nodes:
        close = getattr(n, 'close', None)
        try:
            if close is not None:
                close()
        except Exception as err:  # noqa: BLE001 - every node must still be destroyed
            print(f'{n.get_name()}: close failed: {err}', file=sys.stderr)
    for n in nodes:
        try:
            n.destroy_node()
        except Exception as err:  # noqa: BLE001
            print(f'{n.get_name()}: destroy failed: {err}', file=sys.stderr)


def run_node(factory: Callable[[], Node], args: list[str] | None = None, *, defer_signals: bool = False,
             dds_profile: str = 'node') -> int:
    """Standard entry point: init, spin, clean exit 0 on SIGINT/SIGTERM at any moment (no
    traceback), one clear line and exit code 2 for configuration errors (parameters, params
    files, presets, scenarios, bag paths). A node ends the loop itself with ``done = True``
    and sets its ``exit_code``; ``close()``, if it has one, runs before ``destroy_node``.

    A signal while the node is built does not interrupt the build: the node is closed once
    built, and a compile ends the process at once (`auv_control.runtime.stop`), unless
    ``defer_signals`` (the recorder: its bag is always complete). ``dds_profile``:
    config/dds/NAME.xml for this process unless one is chosen (`use_dds_profile`; node.xml: a
    participant announced every 0.2 s for its first 30 s, docs/runtime.md)."""
    STOP.defer = defer_signals
    STOP.install()
    track_compiles()  # a signal during a compile ends the process at once (auv_control.runtime.stop)
    if STOP.requested:  # signalled while the node's modules were imported
        return 0
    argv = args if args is not None else sys.argv
    prog = os.path.basename(sys.argv[0])
    files = params_files(list(argv))
    try:
        for f in files:
            check_params_file(f)
    except ConfigError as err:
        print(f'{prog}: {err}', file=sys.stderr)
        return 2
    if dds_profile:
        use_dds_profile(dds_profile)
    node = None
    executor = None
    code = 0
    try:
        # A signal while rcl starts or the node is built ends the process once it is built (a
        # compile: at once, Stop): a SystemExit raised into rclpy's constructors left half-built
        # handles to the interpreter's finalisation, beside Fast DDS's threads ("double free")
        with STOP.hold():
            try:
                rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
            except RuntimeError as err:  # rcl's argument parser (RCLError): a params file it rejects
                print(f'{prog}: bad ROS arguments: {" ".join(str(err).split())}', file=sys.stderr)
                return 2
            # a compile while the node is built (its kernels load there: kernel_load) says so
            with CompileReport(getattr(factory, '__name__', prog), 'its start-up') as report:
                node = factory()
            report.done(node.get_logger())
            _warn_unknown(node, files)
            priority.apply(node)  # after the build: the kernels are loaded on the normal scheduler
            executor = make_executor()
        spin(executor, [node], lambda: getattr(node, 'done', False))
        code = getattr(node, 'exit_code', 0)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except SystemExit:  # the signal's, at the end of the hold: the node (if built) closes below
        if not STOP.requested:
            raise
    except (ConfigError, ParameterException, InvalidParameterException) as err:
        print(f'{prog}: {_error_line(err, files)}', file=sys.stderr)
        code = 2
    finally:
        STOP.spinning = True  # from here a signal changes nothing: closing is bounded
        STOP.requested = True
        if node is not None:
            close_nodes([node])
        STOP.teardown()
        if executor is not None:
            executor.shutdown()
        rclpy.try_shutdown()
        STOP.closing()
    return code


def exit_node(code: int) -> NoReturn:
    """End a node process run as ``python -m MODULE`` with ``code``: once `run_node` has
    closed its node, without the interpreter's finalisation, as the entry points do
    (`auv_control.runtime.entry`; docs/runtime.md)."""
    sys.exit(STOP.finish(code))


DDS_PROFILE_ENV = 'FASTRTPS_DEFAULT_PROFILES_FILE'


def dds_profile_path(name: str) -> Path:
    """config/dds/NAME.xml: a Fast DDS profile of the suite (docs/runtime.md)."""
    return config_dir() / 'dds' / f'{name}.xml'


def use_dds_profile(name: str) -> None:
    """This process's Fast DDS profile: config/dds/NAME.xml, unless one is chosen already
    (the user's wins). Call before the process's first node."""
    if not os.environ.get(DDS_PROFILE_ENV):
        os.environ[DDS_PROFILE_ENV] = str(dds_profile_path(name))


def wait_acked(pubs, timeout: float) -> list[str]:
    """Wait up to `timeout` wall s in all until every reliable subscriber of `pubs` has
    acknowledged their messages; the topics still unacknowledged then."""
    deadline = time.monotonic() + timeout
    late = []
    for pub in pubs:
        left = max(0.0, deadline - time.monotonic())
        if not pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
            late.append(pub.topic_name)
    return late
