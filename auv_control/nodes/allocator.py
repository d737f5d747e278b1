"""Thrust allocator node: controller/wrench -> thrusters/command (+ allocator/unmet)."""
from __future__ import annotations

import sys

import numpy as np
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from sensor_msgs.msg import JointState

from auv_control.allocation import Allocator
from auv_control.errors import ConfigError
from auv_control.nodes.common import QOS_DATA, run_node, stamp_to_ns
from auv_control.nodes.convert import joint_state, wrench_stamped, wrench_to_array
from auv_sim.vehicle import load_vehicle


class AllocatorNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__('thrust_allocator', **kwargs)
        vehicle = self.declare_parameter('vehicle', 'leonard', ParameterDescriptor(
            description='Vehicle preset giving the thruster layout', read_only=True)).value
        self.th = load_vehicle(vehicle).thrusters
        n = self.th.n
        self.failed = self._check_failed(list(self.declare_parameter(
            'failed_thrusters', [-1], ParameterDescriptor(
                description=f'Indices of failed thrusters (0..{n - 1}; [-1] = none), excluded from B',
                integer_range=[IntegerRange(from_value=-1, to_value=n - 1)])).value))
        w = list(self.declare_parameter('weights', [1.0] * 6, ParameterDescriptor(
            description='Wrench-component weights used when the wrench is infeasible (6 finite values > 0)')).value)
        self.alloc = Allocator(self.th.positions, self.th.directions, self.th.f_min, self.th.f_max, weights=w)
        self.add_on_set_parameters_callback(self._on_set)
        self.rejected = 0
        self.pub_cmd = self.create_publisher(JointState, 'thrusters/command', QOS_DATA)
        self.pub_unmet = self.create_publisher(WrenchStamped, 'allocator/unmet', QOS_DATA)
        self.create_subscription(WrenchStamped, 'controller/wrench', self._on_wrench, QOS_DATA)

    def _check_failed(self, ids: list[int]) -> tuple[int, ...]:
        ids = [i for i in ids if i != -1]
        bad = [i for i in ids if not 0 <= i < self.th.n]
        if bad:
            raise ConfigError(f'failed_thrusters: indices {bad} outside 0..{self.th.n - 1}')
        return tuple(sorted(set(ids)))

    def _on_set(self, params) -> SetParametersResult:
        failed, alloc = self.failed, self.alloc  # all checked first: a rejected set changes nothing
        try:
            for p in params:
                if p.name == 'failed_thrusters':
                    failed = self._check_failed(list(p.value))
                elif p.name == 'weights':
                    alloc = Allocator(self.th.positions, self.th.directions, self.th.f_min,
                                      self.th.f_max, weights=list(p.value))
        except (ValueError, TypeError) as err:
            return SetParametersResult(successful=False, reason=str(err))
        if failed != self.failed:
            self.get_logger().warn(f'failed thrusters now {list(failed)}')
        self.failed, self.alloc = failed, alloc
        return SetParametersResult(successful=True)

    def _on_wrench(self, msg: WrenchStamped) -> None:
        tau = wrench_to_array(msg.wrench)
        if not np.all(np.isfinite(tau)):
            self.rejected += 1
            self.get_logger().warn(f'non-finite wrench rejected ({self.rejected} so far)',
                                   throttle_duration_sec=1.0)
            return
        res = self.alloc.allocate(tau, failed=self.failed)
        t_ns = stamp_to_ns(msg.header.stamp)
        self.pub_cmd.publish(joint_state(self.th.names, t_ns, effort=res.thrust))
        self.pub_unmet.publish(wrench_stamped(res.unmet, t_ns))


def main(args=None) -> int:
    return run_node(AllocatorNode, args)


if __name__ == '__main__':
    sys.exit(main())
