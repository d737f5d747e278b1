"""Shared rclpy plumbing for the node shells: entry point, QoS, time stamps, config lookup."""
from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Callable

import rclpy
from rclpy.exceptions import InvalidParameterException, ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from auv_control.errors import ConfigError
from auv_control.paths import config_dir  # noqa: F401 (re-exported)

# Lockstep data: reliable, deep enough that nothing is dropped at lockstep rates.
QOS_DATA = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
# Latched: the last sample is delivered to late joiners (reference windows).
QOS_LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)

NS = 1_000_000_000


def stamp_to_ns(stamp) -> int:
    """builtin_interfaces/Time -> integer nanoseconds."""
    return int(stamp.sec) * NS + int(stamp.nanosec)


def ns_to_stamp(ns: int):
    """Integer nanoseconds -> builtin_interfaces/Time."""
    from builtin_interfaces.msg import Time
    return Time(sec=int(ns // NS), nanosec=int(ns % NS))


def run_node(factory: Callable[[], Node], args: list[str] | None = None) -> int:
    """Standard entry point: init, spin, clean exit on SIGINT/SIGTERM (no traceback),
    one clear line and exit code 2 for configuration errors."""
    rclpy.init(args=args if args is not None else sys.argv)
    node = None
    code = 0
    try:
        node = factory()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while rclpy.ok() and not getattr(node, 'done', False):
            executor.spin_once(timeout_sec=0.1)
        code = getattr(node, 'exit_code', 0)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ConfigError, ParameterException, InvalidParameterException) as err:
        print(f'{os.path.basename(sys.argv[0])}: {err}', file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def declare_read_only(node: Node, name: str, default, description: str, *, lo: float | None = None,
                      hi: float | None = None):
    """Declare a read-only parameter (closed range [lo, hi]); a bad value becomes a ConfigError."""
    from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
    from rclpy.exceptions import InvalidParameterValueException
    d = ParameterDescriptor(description=description, read_only=True)
    if lo is not None:
        d.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi)]
    try:
        return node.declare_parameter(name, default, d).value
    except InvalidParameterValueException as err:
        raise ConfigError(f'parameter {name!r}: {err}') from None
