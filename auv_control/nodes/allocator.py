"""Thrust allocator node: controller/wrench -> thrusters/command (+ allocator/unmet).

Reliability: a non-finite wrench is rejected (counted); every command passes a final guard
(finite, within [f_min, f_max], exactly 0 for failed thrusters); once a wrench has been
received, no wrench for `wrench_timeout` s (steady clock) commands all thrusters to 0, at up
to 20 Hz, stamped with the node's ROS time and only when that is newer than the last command,
until wrenches return. Such a zero command, and the command allocated from a failsafe wrench,
carries `header.frame_id = 'failsafe'`: a lockstep simulator never takes it for the real
answer of a step (it applies it only after its own fault timeout). Once the ROS time has
reached the run length (`duration`), no wrench is the end of the run, not a timeout.
`failed_thrusters` can be set at run time. Status on `diagnostics` at 1 Hz.
"""
from __future__ import annotations

import math
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState

from auv_control.allocation.allocator import Allocator
from auv_control.config.node_params import AllocatorNodeParams
from auv_control.estimation.validation import guard_thrust
from auv_control.model.vehicle import load_vehicle
from auv_control.nodes.cdr import Template, wrench_from
from auv_control.nodes.clock_sub import keep_time, subscribe_clock
from auv_control.nodes.common import QOS_DATA, QOS_DATA_IN, QOS_DIAGNOSTICS, QOS_NEWEST, exit_node, run_node
from auv_control.nodes.convert import joint_state, wrench_stamped
from auv_control.nodes.kernel_load import load_kernels
from auv_control.nodes.match_report import MatchReport, subscribers_matched
from auv_control.nodes.params_bridge import NodeParams

TICK = 0.05  # s, steady clock
FAILSAFE_FRAME = 'failsafe'  # header.frame_id of a failsafe wrench or command


class AllocatorNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__('thrust_allocator', **kwargs)
        self.node_params = NodeParams(self, AllocatorNodeParams(), limits_from=(('vehicle',), self._thrusters),
                                      prepare=self._prepare, commit=self._commit)
        p = self.node_params.value
        self.failed = self._failed_of(p.failed_thrusters)
        self.alloc = self._allocator(p.weights)
        self.timeout = p.wrench_timeout
        self.duration_ns = round(p.duration * 1e9)
        self.ended = False
        self.rejected = self.guarded = self.timeouts = self.failsafe = 0
        self.last_wrench_wall: float | None = None
        self.last_stamp = -1  # ns of the newest command published
        self.timed_out = False
        self.ticks = 0
        self.pub_diag = self.create_publisher(DiagnosticArray, 'diagnostics', QOS_DIAGNOSTICS)
        self.pub_cmd = self.create_publisher(JointState, 'thrusters/command', QOS_DATA)
        self.pub_unmet = self.create_publisher(WrenchStamped, 'allocator/unmet', QOS_DATA)
        self.match_report = MatchReport(self, subscribers_matched((self.pub_cmd, self.pub_unmet)))
        # the loop's messages as bytes (auv_control.nodes.cdr): rclpy's objects cost more than the allocation
        self.cmd_bytes = {frame: Template(joint_state(self.th.names, 0, effort=np.zeros(self.th.n), frame=frame),
                                          ('effort',)) for frame in ('', FAILSAFE_FRAME)}
        self.unmet_bytes = Template(wrench_stamped(np.zeros(6), 0), ('wrench',))
        self.create_subscription(WrenchStamped, 'controller/wrench', self._on_wrench, QOS_DATA_IN, raw=True)
        subscribe_clock(self, keep_time, QOS_NEWEST)  # the ROS clock from /clock's bytes (clock_sub)
        self.create_timer(TICK, self._on_timer, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.started = False
        load_kernels(self, 'the allocation', self._warm_kernels)  # while discovery runs

    def _warm_kernels(self) -> None:
        """A wrench's path on made-up wrenches, results discarded (kernel_load): a feasible
        one and one beyond the limits (the bounded solver). In the constructor, so that a
        compile holds step 0 (the start-up handshake) instead of stalling the loop after it
        and tripping the controller's and this node's watchdogs."""
        for tau in (np.zeros(6), np.full(6, 1e4)):
            res = self.alloc.allocate(tau, failed=self.failed)
            guard_thrust(res.thrust, self.th.f_min, self.th.f_max, self.failed)

    def _thrusters(self, vehicle: str) -> dict[str, tuple[int, int]]:
        """The vehicle's thruster layout; failed_thrusters then ranges over its indices."""
        self.th = load_vehicle(vehicle).thrusters
        return {'failed_thrusters': (-1, self.th.n - 1)}

    @staticmethod
    def _failed_of(ids: tuple[int, ...]) -> tuple[int, ...]:
        return tuple(sorted({i for i in ids if i != -1}))  # the schema keeps each in -1..n-1

    def _allocator(self, weights: tuple[float, ...]) -> Allocator:
        return Allocator(self.th.positions, self.th.directions, self.th.f_min, self.th.f_max, weights=list(weights))

    def _prepare(self, p: AllocatorNodeParams) -> Allocator:
        """On-set: the allocator for the candidate weights (Allocator checks them); nothing changes yet."""
        return self._allocator(p.weights)

    def _commit(self, old: AllocatorNodeParams, new: AllocatorNodeParams, alloc: Allocator, _names) -> None:
        failed = self._failed_of(new.failed_thrusters)
        if failed != self.failed:  # from the wrench after the newest one allocated
            self.get_logger().warn(f'failed thrusters now {list(failed)}, '
                                   f'from the wrench after t={self.last_stamp * 1e-9:.3f} s')
        self.failed, self.alloc = failed, alloc

    def _on_wrench(self, data: bytes) -> None:
        got = wrench_from(data)
        if got is None or not all(map(math.isfinite, got[2])):
            self.rejected += 1
            self.get_logger().warn(f'{"malformed" if got is None else "non-finite"} wrench rejected '
                                   f'({self.rejected} so far)', throttle_duration_sec=1.0)
            return
        t_ns, frame, values = got
        tau = np.array(values)
        if not self.started:
            self.started = True
            self.match_report.stop()  # step 0 is out: the start-up handshake is over
        self.last_wrench_wall = time.monotonic()  # the wrench timeout is armed by the first wrench
        if self.timed_out:
            self.timed_out = False
            self.get_logger().info('wrenches again: thrust commands resumed')
        try:
            res = self.alloc.allocate(tau, failed=self.failed)
            u, unmet = res.thrust, res.unmet
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as err:
            self.get_logger().error(f'allocation failed ({err}): zero thrust', throttle_duration_sec=1.0)
            u, unmet = np.full(self.th.n, np.nan), tau
        u, ok = guard_thrust(u, self.th.f_min, self.th.f_max, self.failed)
        if not ok:
            self.guarded += 1
            self.get_logger().error(f'thrust command guarded ({self.guarded} so far)', throttle_duration_sec=1.0)
        self.last_stamp = max(self.last_stamp, t_ns)
        failsafe = frame == FAILSAFE_FRAME
        self.failsafe += failsafe
        self.pub_cmd.publish(self.cmd_bytes[FAILSAFE_FRAME if failsafe else ''].pack(t_ns, u))
        self.pub_unmet.publish(self.unmet_bytes.pack(t_ns, unmet))

    def _on_timer(self) -> None:
        if self.last_wrench_wall is not None and time.monotonic() - self.last_wrench_wall > self.timeout:
            now = self.get_clock().now().nanoseconds
            if self.duration_ns > 0 and now >= self.duration_ns:
                if not self.ended:
                    self.ended = True
                    self.get_logger().info(f'run ended at t={now * 1e-9:.2f} s (duration)')
            else:
                if not self.timed_out:
                    self.timed_out = True
                    self.timeouts += 1
                    self.get_logger().error(f'no wrench for {self.timeout:g} s: all thrusters commanded 0 '
                                            '(failsafe commands)')
                if now > self.last_stamp:  # one zero per stamp: a lockstep plant waits, it is not dead
                    self.last_stamp = now
                    self.failsafe += 1
                    self.pub_cmd.publish(self.cmd_bytes[FAILSAFE_FRAME].pack(now, np.zeros(self.th.n)))
        self.ticks += 1
        if self.ticks % 20 == 0:
            self._diagnostics()

    def _diagnostics(self) -> None:
        if self.timed_out:
            level, text = DiagnosticStatus.ERROR, 'no wrench: thrusters at 0'
        elif self.rejected or self.guarded:
            level, text = DiagnosticStatus.WARN, 'wrenches rejected or commands guarded'
        else:
            level, text = DiagnosticStatus.OK, 'ok'
        kv = {'timed_out': str(self.timed_out).lower(), 'timeouts': self.timeouts, 'rejected': self.rejected,
              'failsafe_commands': self.failsafe,
              'guarded': self.guarded, 'failed_thrusters': list(self.failed)}
        d = DiagnosticArray(status=[DiagnosticStatus(level=level, name='thrust_allocator', message=text,
                                                     values=[KeyValue(key=k, value=str(v)) for k, v in kv.items()])])
        d.header.stamp = self.get_clock().now().to_msg()
        self.pub_diag.publish(d)


def main(args=None) -> int:
    return run_node(AllocatorNode, args)


if __name__ == '__main__':
    exit_node(main())
