"""Run the suite's nodes in one process (one executor), each with its own ROS arguments."""
from __future__ import annotations

import importlib
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.signals import SignalHandlerOptions

from auv_control.errors import ConfigError
from auv_control.nodes.common import close_nodes, make_executor, spin
from auv_control.stop import STOP

def run_composed(ros_args: dict[str, list[str]], order: list[str]) -> int:
    """Create every node with cli_args and spin them until the simulator is done; SIGINT or
    SIGTERM end the run cleanly (exit 130), the recorder (first created) closes last."""
    STOP.install()
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    nodes: list = []
    executor = None
    code = 0
    try:
        for exe in order:
            from auv_control.cli.bringup import NODES
            module, _, cls = NODES[exe]
            node_cls = getattr(importlib.import_module(module), cls)
            nodes.append(node_cls(cli_args=['--ros-args', *ros_args[exe]]))
        sim = nodes[order.index('simulator')]
        executor = make_executor()
        spin(executor, nodes, lambda: sim.done)
        code = 130 if STOP.requested else sim.exit_code
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 130
    except ConfigError as err:
        print(f'bringup --compose: {err}', file=sys.stderr)
        code = 2
    finally:
        STOP.spinning = STOP.requested = True
        close_nodes(list(reversed(nodes)))
        if executor is not None:
            executor.shutdown()
        rclpy.try_shutdown()
    return code
