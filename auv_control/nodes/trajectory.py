"""trajectory_generator: publishes look-ahead windows of the scenario's reference.

Publishes ``reference`` (trajectory_msgs/MultiDOFJointTrajectory, reliable, transient local,
depth 1; layout in docs/interfaces.md). The first window [0, window] goes out at start-up;
afterwards, whenever ``/clock`` passes the middle of the current window, a new window
starting at the grid point floor(t / period) * period is published. Grid times are integer
nanoseconds (i * period_ns), so the controller samples them exactly.

Run length: `duration` (s; -1: the scenario's, 0: forever), the same for every node of a run.
Past the end of the scenario's reference (its duration) the windows hold its last point with
zero rates (station keeping), and the node logs that once. Nothing new is published once the
clock is past the run length + window.

With every window it also publishes ``reference/path`` (nav_msgs/Path in odom_ned, latched):
the reference `path_horizon` s ahead of the window start, one pose every `path_step` s, for
viewers (docs/visualisation.md); the controller does not read it.
"""
from __future__ import annotations

import numpy as np
from nav_msgs.msg import Path
from rclpy.node import Node
from trajectory_msgs.msg import MultiDOFJointTrajectory

from auv_control.config.node_params import TrajectoryParams
from auv_control.guidance.scenario import load_scenario
from auv_control.nodes.clock_sub import subscribe_clock
from auv_control.nodes.common import NS, QOS_LATCHED, exit_node, run_node
from auv_control.nodes.convert import BODY_FRAME, WORLD_FRAME
from auv_control.nodes.params_bridge import NodeParams
from auv_control.nodes.visual import path_times
from auv_control.nodes.viz import PathMessage
from auv_control.nodes.window_cdr import window_to_cdr

__all__ = ['TrajectoryGenerator', 'main']

QOS_CLOCK = 10  # rclpy default profile: reliable, volatile, keep last 10


class TrajectoryGenerator(Node):
    """Wraps auv_control.guidance.trajectory.Reference (built from the scenario) in reference windows."""

    def __init__(self, **kwargs) -> None:
        super().__init__('trajectory_generator', **kwargs)
        p = NodeParams(self, TrajectoryParams()).value
        period, window = p.period, p.window
        path_horizon, path_step = p.path_horizon, p.path_step
        sc = load_scenario(p.scenario)
        self._reference = sc.reference()
        self._ref_end_ns = round(sc.duration * NS)  # the reference ends here; later: its last point held
        run = sc.duration if p.duration < 0 else p.duration
        self._period_ns = round(period * NS)
        n_steps = round(window / period)  # the schema checked that window is a multiple of period
        self._n_points = n_steps + 1
        self._window_ns = n_steps * self._period_ns
        self._end_ns = round(run * NS) + self._window_ns if run > 0 else None
        self._start_index = 0
        self._finished = self._holding = False
        self._pub = self.create_publisher(MultiDOFJointTrajectory, 'reference', QOS_LATCHED)
        self._path_ns = (round(path_horizon * NS), round(path_step * NS))
        self._pub_path = self.create_publisher(Path, 'reference/path', QOS_LATCHED) if path_horizon > 0 else None
        self._path = PathMessage()
        self._publish(0)
        subscribe_clock(self, self._on_clock, QOS_CLOCK)  # and the node's clock (the node keeps the subscription)
        until = 'forever' if self._end_ns is None else f'until t = {self._end_ns / NS} s'
        hold = f'; after t = {sc.duration:g} s its last point is held' if run <= 0 or run > sc.duration else ''
        self.get_logger().info(
            f"scenario '{sc.name}': windows of {self._n_points} points every {period} s "
            f'({window} s look-ahead) {until}{hold}')

    def _publish(self, start_index: int) -> None:
        self._start_index = start_index
        t_ns = (start_index + np.arange(self._n_points, dtype=np.int64)) * self._period_ns
        eta, eta_dot, eta_ddot = self._reference.sample_many(np.minimum(t_ns, self._ref_end_ns) / NS)
        past = t_ns > self._ref_end_ns
        if past.any():  # station keeping: the reference's last point, at rest
            eta_dot[past], eta_ddot[past] = 0.0, 0.0
            if not self._holding:
                self._holding = True
                self.get_logger().info(f'the reference ends at t = {self._ref_end_ns / NS} s: holding its last '
                                       f'point {np.round(eta[past][0], 4).tolist()} (station keeping)')
        # its CDR bytes written directly: 1 ms, where rclpy's message objects take 25 ms (window_cdr)
        self._pub.publish(window_to_cdr(int(t_ns[0]), self._period_ns, eta, eta_dot, eta_ddot, WORLD_FRAME, BODY_FRAME))
        if self._pub_path is not None:
            ahead = path_times(int(t_ns[0]), *self._path_ns)
            pose, _, _ = self._reference.sample_many(np.minimum(ahead, self._ref_end_ns) / NS)
            self._pub_path.publish(self._path(ahead, pose, int(t_ns[0])))

    def _on_clock(self, t_ns: int) -> None:
        start_ns = self._start_index * self._period_ns
        if self._end_ns is not None and t_ns > self._end_ns:
            if not self._finished:
                self._finished = True
                self.get_logger().info(f'clock t = {t_ns / NS} s is past the run length + window: '
                                       'no further windows')
            return
        if t_ns < start_ns:  # the clock went back (a restarted simulator): start again from t
            self.get_logger().warning(f'clock went back to t = {t_ns / NS} s: republishing')
            self._finished = self._holding = False
        elif 2 * (t_ns - start_ns) <= self._window_ns:
            return
        self._publish(t_ns // self._period_ns)


def main(args: list[str] | None = None) -> int:
    """Entry point ``trajectory``: spin until SIGINT/SIGTERM; exit code 2 on a bad scenario."""
    return run_node(TrajectoryGenerator, args)


if __name__ == '__main__':
    exit_node(main())
