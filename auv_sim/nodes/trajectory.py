"""trajectory_generator: publishes look-ahead windows of the scenario's reference.

Publishes ``reference`` (trajectory_msgs/MultiDOFJointTrajectory, reliable, transient local,
depth 1; layout in docs/interfaces.md). The first window [0, window] goes out at start-up;
afterwards, whenever ``/clock`` passes the middle of the current window, a new window
starting at the grid point floor(t / period) * period is published. Grid times are integer
nanoseconds (i * period_ns), so the controller samples them exactly. Nothing new is published
once the clock is past the scenario duration + window.
"""
from __future__ import annotations

import sys

import numpy as np
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterValueException
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from trajectory_msgs.msg import MultiDOFJointTrajectory

from auv_control.errors import ConfigError
from auv_control.nodes.common import declare_read_only, NS, QOS_LATCHED, run_node, stamp_to_ns
from auv_control.nodes.convert import reference_window
from auv_sim.scenario import load_scenario

__all__ = ['TrajectoryGenerator', 'main']

QOS_CLOCK = 10  # rclpy default profile: reliable, volatile, keep last 10


class TrajectoryGenerator(Node):
    """Wraps auv_sim.trajectory.Reference (built from the scenario) in reference windows."""

    def __init__(self, **kwargs) -> None:
        super().__init__('trajectory_generator', **kwargs)
        scenario = self._declare('scenario', 'nominal',
                                 'Scenario: a name in config/scenarios or a path to a YAML file')
        period = self._declare('period', 0.01, 'Window grid step (s); must equal the control period',
                               lo=1e-4, hi=1.0)
        window = self._declare('window', 2.0, 'Look-ahead window length (s), a multiple of period',
                               lo=1e-3, hi=600.0)
        sc = load_scenario(scenario)
        self._reference = sc.reference()
        self._period_ns = round(period * NS)
        n_steps = round(window / period)
        if n_steps < 1 or abs(n_steps * period - window) > 1e-9 * max(window, 1.0):
            raise ConfigError(f"parameter 'window'={window!r} must be a positive multiple of "
                              f"'period'={period!r}")
        self._n_points = n_steps + 1
        self._window_ns = n_steps * self._period_ns
        self._end_ns = round(sc.duration * NS) + self._window_ns
        self._start_index = 0
        self._finished = False
        self._pub = self.create_publisher(MultiDOFJointTrajectory, 'reference', QOS_LATCHED)
        self._publish(0)
        self._sub = self.create_subscription(Clock, '/clock', self._on_clock, QOS_CLOCK)
        self.get_logger().info(
            f"scenario '{sc.name}': windows of {self._n_points} points every {period} s "
            f'({window} s look-ahead) until t = {self._end_ns / NS} s')

    def _declare(self, name: str, default, description: str, **limits):
        return declare_read_only(self, name, default, description, **limits)

    def _publish(self, start_index: int) -> None:
        self._start_index = start_index
        t_ns = (start_index + np.arange(self._n_points, dtype=np.int64)) * self._period_ns
        eta, eta_dot, eta_ddot = self._reference.sample_many(t_ns / NS)
        self._pub.publish(reference_window(int(t_ns[0]), self._period_ns, eta, eta_dot, eta_ddot))

    def _on_clock(self, msg: Clock) -> None:
        t_ns = stamp_to_ns(msg.clock)
        start_ns = self._start_index * self._period_ns
        if t_ns > self._end_ns:
            if not self._finished:
                self._finished = True
                self.get_logger().info(f'clock t = {t_ns / NS} s is past the scenario end: '
                                       'no further windows')
            return
        if t_ns < start_ns:  # the clock went back (a restarted simulator): start again from t
            self.get_logger().warning(f'clock went back to t = {t_ns / NS} s: republishing')
            self._finished = False
        elif 2 * (t_ns - start_ns) <= self._window_ns:
            return
        self._publish(t_ns // self._period_ns)


def main(args: list[str] | None = None) -> int:
    """Entry point ``trajectory``: spin until SIGINT/SIGTERM; exit code 2 on a bad scenario."""
    return run_node(TrajectoryGenerator, args)


if __name__ == '__main__':
    sys.exit(main())
