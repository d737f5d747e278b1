"""disturbance_injector: the scenario's disturbances, in lockstep with the simulator.

For each ``odometry/ground_truth`` stamped t_k it publishes ``disturbance/wrench`` (body-frame
pushes plus waves at the true attitude and depth) and ``disturbance/current`` (the current
process advanced by t_k - t_{k-1}; not advanced on the first sample), both stamped t_k.
Parametric plant changes due in (t_{k-1}, t_k] are set on the simulator through its
``<simulator_node>/set_parameters`` service first; the outputs for t_k are published only
once the response has arrived, so that a lockstep simulator applies the change exactly at
step k. Outputs leave in stamp order. Nothing here blocks the executor.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.srv import SetParameters
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future

from auv_control.model.kinematics import rotation_from_quat
from auv_control.nodes.common import NS, QOS_DATA, QOS_DATA_IN, exit_node, ns_to_stamp, run_node, stamp_to_ns
from auv_control.nodes.convert import WORLD_FRAME, quat_msg_to_array, to_vector3, wrench_stamped
from auv_control.nodes.kernel_load import load_kernels
from auv_control.nodes.match_report import MatchReport, subscribers_matched
from auv_control.nodes.params_bridge import NodeParams
from auv_sim.node_params import DisturbanceParams
from auv_sim.scenario import load_scenario

__all__ = ['DisturbanceInjector', 'main']

RETRY_PERIOD = 0.05     # s (steady clock): how often a waiting parameter set is re-checked
SERVICE_TIMEOUT = 10.0  # s (steady clock): give up on a parameter set after this long


@dataclass
class _Outgoing:
    """The messages for one odometry stamp, held back while its parameter set is in flight."""

    t_ns: int
    wrench: WrenchStamped
    current: Vector3Stamped
    request: SetParameters.Request | None = None
    future: Future | None = None
    since_ns: int = 0


class DisturbanceInjector(Node):
    """Wraps auv_sim.disturbance.schedule.DisturbanceSchedule (built from the scenario)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('disturbance_injector', **kwargs)
        p = NodeParams(self, DisturbanceParams()).value
        scenario, sim, duration = p.scenario, p.simulator_node, p.duration
        self._scenario = load_scenario(scenario)
        self._schedule = self._scenario.disturbance()
        self._current = self._schedule.current_run()  # the run of the current process: its state and noise
        run = self._scenario.duration if duration < 0 else duration
        self._prev_ns: int | None = None
        self._queue: deque[_Outgoing] = deque()
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._service = self.resolve_service_name(f'{sim}/set_parameters')
        self._client = self.create_client(SetParameters, self._service)
        self._pub_wrench = self.create_publisher(WrenchStamped, 'disturbance/wrench', QOS_DATA)
        self._pub_current = self.create_publisher(Vector3Stamped, 'disturbance/current', QOS_DATA)
        self._match_report = MatchReport(self, subscribers_matched((self._pub_wrench, self._pub_current)))
        # A steady-clock timer: with use_sim_time a lockstep sim clock stands still while we wait.
        self._retry = self.create_timer(RETRY_PERIOD, self._pump, clock=self._steady, autostart=False)
        self.create_subscription(Odometry, 'odometry/ground_truth', self._on_odom, QOS_DATA_IN)  # the node keeps it
        load_kernels(self, 'the disturbances', self._warm_kernels)  # while discovery runs
        s = self._schedule
        self.get_logger().info(
            f"scenario '{self._scenario.name}': {len(s.pushes)} push(es), "
            f"current {'on' if s.current_model else 'off'}, waves {'on' if s.waves else 'off'}, "
            f'{len(s.parametric)} parametric change(s) via {self._service}')
        late = [p.start for p in s.pushes if run > 0 and p.start >= run]
        if late:
            self.get_logger().warning(f'{len(late)} push(es) start at or after the run length {run:g} s and will not '
                                      f'happen (t = {late})')

    def _warm_kernels(self) -> None:
        """An odometry sample's path on a made-up pose, on a run of the current of its own
        (results discarded: kernel_load)."""
        self._schedule.wrench(0.0, rotation_from_quat(np.array([1.0, 0.0, 0.0, 0.0])), 0.0)
        current = self._schedule.current_run()
        if current is not None:
            current.advance(0.01)

    def _on_odom(self, msg: Odometry) -> None:
        t_ns, prev = stamp_to_ns(msg.header.stamp), self._prev_ns
        if prev is None:
            self._match_report.stop()  # step 0 is out: the start-up handshake is over
        if prev is not None and t_ns < prev:
            self.get_logger().warning(f'odometry went back to t = {t_ns / NS} s: restarting the schedule')
            self._schedule, prev = self._scenario.disturbance(), None
            self._current = self._schedule.current_run()
        t, t_prev = t_ns / NS, (-math.inf if prev is None else prev / NS)
        pose = msg.pose.pose
        tau = self._schedule.wrench(t, rotation_from_quat(quat_msg_to_array(pose.orientation)), pose.position.z)
        if self._current is None:
            v_c = np.zeros(3)
        else:
            v_c = self._current.velocity if prev in (None, t_ns) else self._current.advance((t_ns - prev) / NS)
        for i, push in self._schedule.pushes_starting(t_prev, t):
            self.get_logger().info(f'push {i} starts at t = {push.start} s ({push.duration} s, '
                                   f'{push.frame} frame, peak {push.wrench.tolist()})')
        self._prev_ns = t_ns
        self._queue.append(_Outgoing(t_ns, wrench_stamped(tau, t_ns), _vector3_stamped(v_c, t_ns),
                                     self._request(t, self._schedule.parametric_due(t_prev, t))))
        self._pump()

    def _request(self, t: float, changes: list[dict[str, Any]]) -> SetParameters.Request | None:
        """One SetParameters request for all changes due now (later ones win), or None."""
        merged: dict[str, Any] = {}
        for change in changes:
            self.get_logger().info(f'parametric change at t = {t} s on {self._service}: '
                                   + ', '.join(f'{k}={v}' for k, v in change.items()))
            merged.update(change)
        if not merged:
            return None
        return SetParameters.Request(
            parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in merged.items()])

    def _pump(self) -> None:
        """Publish queued outputs in order; the head waits while its parameter set is pending."""
        while self._queue:
            head = self._queue[0]
            if head.request is not None and not self._send(head):
                self._retry.reset()
                return
            self._queue.popleft()
            self._pub_wrench.publish(head.wrench)
            self._pub_current.publish(head.current)
        self._retry.cancel()

    def _send(self, head: _Outgoing) -> bool:
        """Advance head's parameter set; True once it is settled (answered or given up)."""
        now = self._steady.now().nanoseconds
        if head.future is None:
            if not head.since_ns:
                head.since_ns = now
            if self._client.service_is_ready():
                head.future = self._client.call_async(head.request)
                head.future.add_done_callback(lambda f, h=head: self._on_response(h, f))
                return False
        elif head.future.done():
            return True
        if now - head.since_ns > SERVICE_TIMEOUT * NS:
            if head.future is not None:
                self._client.remove_pending_request(head.future)
            self.get_logger().error(
                f'no answer from {self._service} within {SERVICE_TIMEOUT} s: '
                f'publishing t = {head.t_ns / NS} s without its parametric change')
            head.request = None
            return True
        return False

    def _on_response(self, head: _Outgoing, future: Future) -> None:
        if head.request is None:  # already given up on
            return
        err = future.exception()
        if err is not None:
            self.get_logger().error(f'{self._service} failed: {err!r}')
        else:
            for p, res in zip(head.request.parameters, future.result().results, strict=False):
                if not res.successful:
                    self.get_logger().error(f'{self._service} rejected {p.name}: {res.reason}')
        head.request = None
        self._pump()


def _vector3_stamped(v, stamp_ns: int) -> Vector3Stamped:
    msg = Vector3Stamped()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.header.frame_id = WORLD_FRAME
    msg.vector = to_vector3(v)
    return msg


def main(args: list[str] | None = None) -> int:
    """Entry point ``disturbance``: spin until SIGINT/SIGTERM; exit code 2 on a bad scenario."""
    return run_node(DisturbanceInjector, args)


if __name__ == '__main__':
    exit_node(main())
