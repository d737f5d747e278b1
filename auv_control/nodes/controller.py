"""Controller node: sensors + reference window -> body wrench (IAGSTA by default).

Thin shell over auv_control.law / estimation: it pairs pressure and IMU samples by stamp,
samples the reference window at that stamp, makes one control step and publishes the wrench
and the internals stamped with the sensor time.
"""
from __future__ import annotations

import sys

import numpy as np
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from sensor_msgs.msg import FluidPressure, Imu, JointState
from trajectory_msgs.msg import MultiDOFJointTrajectory

from auv_control.estimation import (DepthObserverState, depth_observer_step, differentiator_init,
                                    eta_from_sensors, levant_step, vertical_acceleration)
from auv_control.law import GainTable, control_step, initial_state
from auv_control.nodes.common import QOS_DATA, QOS_LATCHED, declare_read_only, run_node, stamp_to_ns
from auv_control.nodes.convert import (joint_state, quat_msg_to_array, vec3, window_to_arrays,
                                       wrench_stamped)
from auv_control.nodes.params_bridge import declare_controller_params, merge_params
from auv_control.params import AXES
from auv_control.reference_window import ReferenceWindows
from auv_sim.sensors import depth_from_pressure
from auv_sim.vehicle import load_vehicle

INTERNALS = ('e', 'sigma', 'k1', 'k2', 'lambda')


class ControllerNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__('controller', **kwargs)
        self.model = load_vehicle(self.declare_parameter(
            'vehicle', 'leonard', ParameterDescriptor(description='Nominal model preset', read_only=True)).value)
        self.depth_rate = declare_read_only(
            self, 'depth_rate', 'observer', 'Depth-rate estimator: observer (pressure + accelerometer) | levant',
            choices=('observer', 'levant'))
        self.bandwidth = declare_read_only(self, 'observer_bandwidth', 2.0, 'Depth observer bandwidth w0 (rad/s)',
                                           lo=0.01, hi=20.0)
        self.levant_L = declare_read_only(self, 'levant_L', 5.0, "Levant differentiator bound on |z'''| (m/s^3)",
                                          lo=1e-3, hi=1e4)
        self.period = declare_read_only(self, 'period', 0.01, 'Control period (s) assumed for the first step',
                                        lo=1e-4, hi=1.0)
        self.params = declare_controller_params(self)
        self.table = GainTable(self.params)
        self.state = initial_state(self.params)
        self.add_on_set_parameters_callback(self._on_set)
        self.add_post_set_parameters_callback(self._post_set)
        self._candidate = self.params

        self.windows = ReferenceWindows()
        self.pending: dict[int, dict] = {}
        self.last_ns: int | None = None
        self.last_wrench: WrenchStamped | None = None
        self.last_internals: JointState | None = None
        self.obs = DepthObserverState()
        self.diff = differentiator_init()
        self.rejected = 0

        self.pub_wrench = self.create_publisher(WrenchStamped, 'controller/wrench', QOS_DATA)
        self.pub_internals = self.create_publisher(JointState, 'controller/internals', QOS_DATA)
        self.create_subscription(FluidPressure, 'sensors/pressure', self._on_pressure, QOS_DATA)
        self.create_subscription(Imu, 'sensors/imu', self._on_imu, QOS_DATA)
        self.create_subscription(MultiDOFJointTrajectory, 'reference', self._on_reference, QOS_LATCHED)
        self.get_logger().info(f'{self.params.controller_type} on axes {list(self.params.axes)}, '
                               f'nominal model {self.model.name}')

    # --- parameters ------------------------------------------------------------------
    def _on_set(self, params) -> SetParametersResult:
        self._candidate, result = merge_params(self.params, params)
        return result

    def _post_set(self, params) -> None:
        if self._candidate is not self.params:
            self.params = self._candidate
            self.table = GainTable(self.params)
            self.get_logger().info(f'parameters updated ({", ".join(p.name for p in params)})')

    # --- inputs ----------------------------------------------------------------------
    def _on_reference(self, msg: MultiDOFJointTrajectory) -> None:
        self.windows.add(*window_to_arrays(msg))
        self._process()

    def _on_pressure(self, msg: FluidPressure) -> None:
        self._add(stamp_to_ns(msg.header.stamp), 'pressure', msg.fluid_pressure)

    def _on_imu(self, msg: Imu) -> None:
        self._add(stamp_to_ns(msg.header.stamp), 'imu',
                  (quat_msg_to_array(msg.orientation), vec3(msg.angular_velocity), vec3(msg.linear_acceleration)))

    def _add(self, t_ns: int, key: str, value) -> None:
        if self.last_ns is not None and t_ns <= self.last_ns:
            if t_ns == self.last_ns and key == 'imu' and self.last_wrench is not None:
                self.pub_wrench.publish(self.last_wrench)  # lockstep handshake: answer again
            return
        self.pending.setdefault(t_ns, {})[key] = value
        self._process()

    # --- control ---------------------------------------------------------------------
    def _process(self) -> None:
        for t_ns in sorted(self.pending):
            sample = self.pending[t_ns]
            if len(sample) < 2:
                return
            ref = self.windows.sample(t_ns)
            if ref is None:
                return  # wait for a window covering t
            del self.pending[t_ns]
            self._step(t_ns, sample, ref)

    def _step(self, t_ns: int, sample: dict, ref) -> None:
        dt = self.period if self.last_ns is None else (t_ns - self.last_ns) * 1e-9
        q, omega, f_sp = sample['imu']
        depth = depth_from_pressure(sample['pressure'], self.model.rho, self.model.gravity)
        if self.depth_rate == 'levant':
            self.diff = levant_step(self.diff, depth, dt, self.levant_L)
            z, w = self.diff.z[0], self.diff.z[1]
        else:
            a_z = vertical_acceleration(q, f_sp, self.model.gravity)
            self.obs = depth_observer_step(self.obs, depth, a_z, dt, self.bandwidth)
            z, w = self.obs.z, self.obs.w
        eta, eta_dot = eta_from_sensors(z, w, q, omega)
        tau, self.state, inner = control_step(self.table, self.model, ref, eta, eta_dot, self.state, dt)
        self.last_ns = t_ns
        self.last_wrench = wrench_stamped(tau, t_ns)
        self.pub_wrench.publish(self.last_wrench)
        self.pub_internals.publish(self._internals(t_ns, inner))

    def _internals(self, t_ns: int, inner) -> JointState:
        idx = np.flatnonzero(self.table.mask)
        names, values = [], []
        for q, arr in zip(INTERNALS, (inner.e, inner.sigma, inner.k1, inner.k2, inner.lam)):
            for i in idx:
                names.append(f'{q}.{AXES[i]}')
                values.append(arr[i])
        return joint_state(names, t_ns, position=values)


def main(args=None) -> int:
    return run_node(ControllerNode, args)


if __name__ == '__main__':
    sys.exit(main())
