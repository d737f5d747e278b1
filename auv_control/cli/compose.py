"""Run the suite's nodes in one process (one executor), each with its own ROS arguments."""
from __future__ import annotations

import importlib
import sys

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from auv_control.errors import ConfigError


def _nodes():
    from auv_control.cli.bringup import NODES
    return NODES



def run_composed(ros_args: dict[str, list[str]], order: list[str]) -> int:
    """Create every node with cli_args and spin them until the simulator is done."""
    rclpy.init()
    nodes = []
    code = 0
    try:
        for exe in order:
            module, _, cls = _nodes()[exe]
            node_cls = getattr(importlib.import_module(module), cls)
            nodes.append(node_cls(cli_args=['--ros-args', *ros_args[exe]]))
        sim = nodes[order.index('simulator')]
        executor = SingleThreadedExecutor()
        for n in nodes:
            executor.add_node(n)
        while rclpy.ok() and not sim.done:
            executor.spin_once(timeout_sec=0.1)
        code = sim.exit_code
        for n in reversed(nodes):  # recorder (first created) closes last
            n.destroy_node()
        nodes = []
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 130
    except ConfigError as err:
        print(f'bringup --compose: {err}', file=sys.stderr)
        code = 2
    finally:
        for n in reversed(nodes):
            n.destroy_node()
        rclpy.try_shutdown()
    return code
