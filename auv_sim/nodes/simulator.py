"""Simulator node: integrates the plant, publishes /clock, sensors, ground truth and thrust.

Lockstep (default): publish the sensors for t_k, wait for the thrust command stamped t_k
(and the disturbance stamped t_k when `lockstep_disturbance`), integrate one period, repeat.
A wall-clock watchdog steps anyway after `watchdog_timeout` and counts it.
Real time: integrate on a wall timer with the latest command.

Reliability: a thrust command of the wrong size, non-finite, or beyond a thruster limit by
more than 1 % is rejected and counted (`rejected_commands` on `diagnostics`); it is not
applied: the last accepted command stays in effect (in lockstep the step keeps waiting for a
valid command, the watchdog then steps with the last accepted one). If the plant state
becomes non-finite the node logs the cause (step, time, wrench, disturbance, the first
non-finite state components) and stops with exit code 1; bringup exits with that code.
`fail_thruster` (run time) makes one more thruster produce no thrust: a physical fault.
"""
from __future__ import annotations

import sys
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, Imu, JointState

from auv_control.allocation import allocation_matrix
from auv_control.errors import ConfigError
from auv_control.nodes.common import QOS_DATA, QOS_DATA_IN, declare_read_only, ns_to_stamp, run_node, stamp_to_ns
from auv_control.nodes.convert import (BODY_FRAME, WORLD_FRAME, array_to_quat_msg, joint_state, to_vector3,
                                       vec3, wrench_to_array)
from auv_control.validation import check_command
from auv_sim.kinematics import rotation_from_quat
from auv_sim.plant import NU, P, Q, initial_state, plant_dynamics, plant_step, specific_force
from auv_sim.scenario import load_scenario
from auv_sim.sensors import SensorNoise, imu_reading, pressure_reading
from auv_sim.thrusters import thruster_step
from auv_sim.vehicle import load_vehicle

MATCH_TIMEOUT = 10.0  # wall s the start waits for subscribers seen in the graph to match
START_SETTLE = 1.0    # wall s the graph must stay unchanged before step 0
PLANT_PARAMS = ('buoyancy_offset', 'damping_scale', 'added_mass_scale')


def _desc(text: str, lo: float | None = None, hi: float | None = None, read_only: bool = False):
    d = ParameterDescriptor(description=text, read_only=read_only)
    if lo is not None:
        d.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi)]
    return d


class SimulatorNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__('simulator', **kwargs)
        dp = self.declare_parameter
        self.scenario = load_scenario(dp('scenario', 'nominal', _desc('Scenario name or path', read_only=True)).value)
        vehicle = dp('vehicle', '', _desc('Vehicle preset (empty: the scenario\'s)', read_only=True)).value
        self.nominal = load_vehicle(vehicle or self.scenario.vehicle)
        self.period = dp('period', 0.01, _desc('Control and sensor period (s)', 1e-4, 1.0, True)).value
        self.substeps = declare_read_only(self, 'substeps', 2, 'RK4 steps per period', lo=1, hi=1000)
        self.mode = dp('mode', 'lockstep', _desc('lockstep | realtime', read_only=True)).value
        if self.mode not in ('lockstep', 'realtime'):
            raise ConfigError(f'simulator: mode={self.mode!r} must be lockstep or realtime')
        duration = dp('duration', -1.0, _desc('Run length (s); -1: the scenario\'s; 0: forever', -1.0, 1e6, True)).value
        self.duration = self.scenario.duration if duration < 0 else duration
        self.watchdog_timeout = dp('watchdog_timeout', 2.0, _desc('Lockstep wall-clock watchdog (s)', 0.01, 60.0, True)).value
        seed = declare_read_only(self, 'seed', -1, 'Noise seed (-1: the scenario\'s)', lo=-1, hi=2**31 - 1)
        self.wait_for = [n for n in dp('wait_for', [''], ParameterDescriptor(
            description='Node names to wait for before the first step', read_only=True)).value if n]
        self.lockstep_disturbance = dp('lockstep_disturbance', False, ParameterDescriptor(
            description='Also wait for disturbance/wrench stamped t_k each step', read_only=True)).value
        self.noise = SensorNoise(
            pressure=dp('noise.pressure', 20.0, _desc('Pressure noise std (Pa)', 0.0, 1e4, True)).value,
            attitude=dp('noise.attitude', 0.002, _desc('Attitude noise std (rad)', 0.0, 1.0, True)).value,
            gyro=dp('noise.gyro', 0.002, _desc('Gyro noise std (rad/s)', 0.0, 10.0, True)).value,
            accel=dp('noise.accel', 0.02, _desc('Accelerometer noise std (m/s^2)', 0.0, 100.0, True)).value)
        dp('buoyancy_offset', 0.0, _desc('Buoyancy added to rho g V (N), e.g. floats', -1e3, 1e3))
        dp('damping_scale', [1.0] * 6, _desc('Per-axis damping scale of the plant (6 finite values > 0)'))
        dp('added_mass_scale', 1.0, _desc('Added-mass scale of the plant', 0.01, 100.0))
        th = self.nominal.thrusters
        self.B = allocation_matrix(th.positions, th.directions)
        self.failed = np.zeros(th.n, dtype=bool)
        if any(i >= th.n for i in self.scenario.failed_thrusters):
            raise ConfigError(f'{self.scenario.path}: failed_thrusters {list(self.scenario.failed_thrusters)} '
                              f'outside 0..{th.n - 1} of {self.nominal.name}')
        self.failed[list(self.scenario.failed_thrusters)] = True
        self.scenario_failed = self.failed.copy()
        fail = dp('fail_thruster', -1, ParameterDescriptor(
            description=f'Run-time fault: this thruster (0..{th.n - 1}) stops producing thrust, in addition to the '
                        'scenario\'s failed_thrusters; -1: none',
            integer_range=[IntegerRange(from_value=-1, to_value=th.n - 1)])).value
        if fail >= 0:
            self.failed[fail] = True
        self.plant = self._plant_with({})
        self.add_on_set_parameters_callback(self._on_set)

        self.rng = np.random.default_rng(self.scenario.seed if seed < 0 else seed)
        self.x = initial_state(self.scenario.initial_eta)
        self.thrust = np.zeros(th.n)
        self.cmd = np.zeros(th.n)
        self.dist = np.zeros(6)
        self.current = None
        self.tau_total = np.zeros(6)
        self.k = 0
        self.period_ns = int(round(self.period * 1e9))
        self.have_cmd = self.have_dist = False
        self.started = False
        self.match_since: float | None = None
        self.graph_seen: tuple = ()
        self.graph_since = 0.0
        self.commands = self.watchdog_fired = self.rejected = 0
        self.last_pub_wall = time.monotonic()
        self.wall_start = time.monotonic()
        self.done = False
        self.exit_code = 0

        self.pub_clock = self.create_publisher(Clock, '/clock', QOS_DATA)
        self.pub_pressure = self.create_publisher(FluidPressure, 'sensors/pressure', QOS_DATA)
        self.pub_imu = self.create_publisher(Imu, 'sensors/imu', QOS_DATA)
        self.pub_odom = self.create_publisher(Odometry, 'odometry/ground_truth', QOS_DATA)
        self.pub_thrust = self.create_publisher(JointState, 'thrusters/state', QOS_DATA)
        self.pub_diag = self.create_publisher(DiagnosticArray, 'diagnostics', 10)
        self.create_subscription(JointState, 'thrusters/command', self._on_command, QOS_DATA_IN)
        self.create_subscription(WrenchStamped, 'disturbance/wrench', self._on_disturbance, QOS_DATA_IN)
        self.create_subscription(Vector3Stamped, 'disturbance/current', self._on_current, QOS_DATA_IN)
        tick = self.period if self.mode == 'realtime' else 0.05
        self.create_timer(tick, self._on_timer)
        self.get_logger().info(f'{self.mode} simulation of {self.nominal.name}, scenario '
                               f'{self.scenario.name}, {self.duration:g} s')

    # --- parameters ------------------------------------------------------------------
    def _plant_with(self, changes: dict):
        vals = {n: self.get_parameter(n).value for n in PLANT_PARAMS} | changes
        scale = np.asarray(list(vals['damping_scale']), dtype=float)
        if scale.shape != (6,) or not np.all(np.isfinite(scale)) or np.any(scale <= 0):
            raise ConfigError(f'damping_scale={list(scale)} must be 6 finite values > 0')
        return self.nominal.with_changes(buoyancy_offset=float(vals['buoyancy_offset']), damping_scale=scale,
                                         added_mass_scale=float(vals['added_mass_scale']))

    def _on_set(self, params) -> SetParametersResult:
        failed = None
        for p in params:
            if p.name == 'fail_thruster':
                failed = self.scenario_failed.copy()
                if p.value >= 0:
                    failed[p.value] = True  # the IntegerRange keeps it in 0..n-1
        changes = {p.name: p.value for p in params if p.name in PLANT_PARAMS}
        if changes:
            try:
                self.plant = self._plant_with(changes)
            except (ConfigError, TypeError, ValueError) as err:
                return SetParametersResult(successful=False, reason=str(err))
            self.get_logger().info(f'plant changed at t={self.k * self.period:.2f} s: {changes}')
        if failed is not None:
            self.failed = failed
            self.get_logger().warn(f'thrusters {np.flatnonzero(failed).tolist()} failed at t={self.k * self.period:.2f} s')
        return SetParametersResult(successful=True)

    # --- inputs ----------------------------------------------------------------------
    def _on_command(self, msg: JointState) -> None:
        u = np.asarray(msg.effort, dtype=float)
        th = self.nominal.thrusters
        why = check_command(u, th.f_min, th.f_max)
        if why is not None:
            self.rejected += 1
            self.get_logger().warn(f'thrust command rejected ({why}, {self.rejected} so far): {list(u)}; '
                                   'the last accepted command stays', throttle_duration_sec=1.0)
            return
        self.commands += 1
        if self.mode == 'realtime':
            self.cmd = u
        elif stamp_to_ns(msg.header.stamp) == self.k * self.period_ns and self.started:
            self.cmd, self.have_cmd = u, True
            self._try_advance()

    def _on_disturbance(self, msg: WrenchStamped) -> None:
        w = wrench_to_array(msg.wrench)
        if not np.all(np.isfinite(w)):
            return
        if not self.lockstep_disturbance:
            self.dist = w
        elif stamp_to_ns(msg.header.stamp) == self.k * self.period_ns:
            self.dist, self.have_dist = w, True
            self._try_advance()

    def _on_current(self, msg: Vector3Stamped) -> None:
        v = vec3(msg.vector)
        if np.all(np.isfinite(v)):
            self.current = v

    # --- stepping ----------------------------------------------------------------------
    def _on_timer(self) -> None:
        if self.done:
            return
        if not self.started:
            names = {n for n, _ in self.get_node_names_and_namespaces()}
            if all(n in names for n in self.wait_for) and self._outputs_matched():
                self.started = True
                self.wall_start = time.monotonic()
                self._publish_step()
            return
        if self.mode == 'realtime':
            self._advance()
            return
        idle = time.monotonic() - self.last_pub_wall
        if self.k == 0 and self.commands == 0 and idle > 0.5:
            self._publish(self.step_msgs)  # start-up handshake: the same messages again
        elif idle > self.watchdog_timeout:
            self.watchdog_fired += 1
            self.get_logger().warn(f'lockstep watchdog fired at t={self.k * self.period:.2f} s '
                                   f'({self.watchdog_fired} so far): stepping with the last command')
            self._advance()

    def _outputs_matched(self) -> bool:
        """Start condition after the awaited nodes are present: every subscriber the graph
        shows for the simulator's data topics has matched, and the graph (every endpoint of
        every topic) has not changed for START_SETTLE wall s, so that the other nodes have
        matched each other too (the recorder sees the controller); gives up after
        MATCH_TIMEOUT wall s."""
        now = time.monotonic()
        if self.match_since is None:
            self.match_since = now
        pubs = (self.pub_clock, self.pub_pressure, self.pub_imu, self.pub_odom, self.pub_thrust)
        graph = tuple(sorted((t, self.count_publishers(t), self.count_subscribers(t))
                             for t, _ in self.get_topic_names_and_types()))
        if graph != self.graph_seen:
            self.graph_seen, self.graph_since = graph, now
        matched = all(p.get_subscription_count() >= self.count_subscribers(p.topic_name) for p in pubs)
        if matched and now - self.graph_since >= START_SETTLE:
            return True
        if now - self.match_since > MATCH_TIMEOUT:
            self.get_logger().warn(f'starting although the graph did not settle within {MATCH_TIMEOUT} s')
            return True
        return False

    def _try_advance(self) -> None:
        if self.have_cmd and (self.have_dist or not self.lockstep_disturbance):
            self._advance()

    def _advance(self) -> None:
        th = self.nominal.thrusters
        h = self.period / self.substeps
        x = self.x
        try:
            with np.errstate(all='ignore'):
                for _ in range(self.substeps):
                    self.thrust = thruster_step(self.thrust, self.cmd, th, h, self.failed)
                    self.tau_total = self.B @ self.thrust + self.dist
                    x = plant_step(x, self.plant, self.tau_total, h, self.current)
            error = '' if np.all(np.isfinite(x)) else 'non-finite state'
        except (ArithmeticError, ValueError, np.linalg.LinAlgError) as err:
            error = f'{type(err).__name__}: {err}'
        if error:
            bad = np.flatnonzero(~np.isfinite(np.asarray(x, dtype=float))).tolist()
            self.get_logger().error(
                f'plant state diverged at step {self.k} (t={self.k * self.period:.2f} s): {error} '
                f'(non-finite state components {bad[:6]}; thrust wrench {list(self.B @ self.thrust)}, '
                f'disturbance {list(self.dist)}); stopping with exit code 1')
            self.exit_code, self.done = 1, True
            self._report()
            return
        self.x = x
        self.k += 1
        self.have_cmd = self.have_dist = False
        if self.duration > 0 and self.k * self.period_ns >= int(round(self.duration * 1e9)):
            self._publish_step()
            self._report()
            wall = time.monotonic() - self.wall_start
            self.get_logger().info(f'finished: {self.k} steps, {self.k * self.period:.2f} s sim in {wall:.2f} s '
                                   f'wall (real-time factor {self.k * self.period / wall:.2f}), watchdog fired '
                                   f'{self.watchdog_fired} times, {self.rejected} commands rejected')
            self.done = True
            return
        self._publish_step()

    # --- outputs -----------------------------------------------------------------------
    def _publish(self, msgs) -> None:
        for pub, msg in zip((self.pub_clock, self.pub_pressure, self.pub_imu, self.pub_odom, self.pub_thrust), msgs):
            pub.publish(msg)
        self.last_pub_wall = time.monotonic()

    def _publish_step(self) -> None:
        """Build (sampling the sensor noise once) and publish the messages of step k."""
        t_ns = self.k * self.period_ns
        stamp = ns_to_stamp(t_ns)
        x = self.x
        f_sp = specific_force(self.plant, x, plant_dynamics(0.0, x, self.plant, self.tau_total, self.current))
        imu = imu_reading(x, f_sp, self.noise, self.rng)
        p = FluidPressure()
        p.header.stamp, p.header.frame_id = stamp, BODY_FRAME
        p.fluid_pressure = pressure_reading(x[2], self.plant.rho, self.plant.gravity, self.noise.pressure, self.rng)
        p.variance = self.noise.pressure ** 2
        m = Imu()
        m.header.stamp, m.header.frame_id = stamp, BODY_FRAME
        array_to_quat_msg(imu.orientation, m.orientation)
        m.angular_velocity = to_vector3(imu.angular_velocity)
        m.linear_acceleration = to_vector3(imu.linear_acceleration)
        m.orientation_covariance[0::4] = [self.noise.attitude ** 2] * 3
        m.angular_velocity_covariance[0::4] = [self.noise.gyro ** 2] * 3
        m.linear_acceleration_covariance[0::4] = [self.noise.accel ** 2] * 3
        o = Odometry()
        o.header.stamp, o.header.frame_id, o.child_frame_id = stamp, WORLD_FRAME, BODY_FRAME
        o.pose.pose.position.x, o.pose.pose.position.y, o.pose.pose.position.z = (float(v) for v in x[P])
        array_to_quat_msg(x[Q], o.pose.pose.orientation)
        o.twist.twist.linear = to_vector3(x[NU][:3])
        o.twist.twist.angular = to_vector3(x[NU][3:])
        self.step_msgs = (Clock(clock=stamp), p, m, o,
                          joint_state(self.nominal.thrusters.names, t_ns, effort=self.thrust))
        self._publish(self.step_msgs)
        if self.k % 100 == 0:
            self._report()

    def _report(self) -> None:
        level, text = DiagnosticStatus.OK, 'ok'
        if self.watchdog_fired or self.rejected:
            level, text = DiagnosticStatus.WARN, 'watchdog fired or commands rejected'
        if self.exit_code:
            level, text = DiagnosticStatus.ERROR, 'plant state diverged: stopped'
        st = DiagnosticStatus(name='simulator', hardware_id=self.nominal.name, level=level, message=text)
        st.values = [KeyValue(key='t', value=f'{self.k * self.period:.3f}'),
                     KeyValue(key='watchdog_fired', value=str(self.watchdog_fired)),
                     KeyValue(key='rejected_commands', value=str(self.rejected))]
        d = DiagnosticArray()
        d.header.stamp = ns_to_stamp(self.k * self.period_ns)
        d.status = [st]
        self.pub_diag.publish(d)


def main(args=None) -> int:
    return run_node(SimulatorNode, args)


if __name__ == '__main__':
    sys.exit(main())
