"""Controller node: sensors + reference window -> body wrench (IAGSTA by default).

Thin shell over auv_control.law / estimation: it pairs pressure and IMU samples by stamp,
samples the reference window at that stamp, makes one control step and publishes the wrench
and the internals stamped with the sensor time.

Reliability (logic in auv_control.validation): a sample that is non-finite, has a zero or
non-unit quaternion, an implausible depth or rate, or a stamp older than the last accepted
one is rejected and counted (the same stamp again is the lockstep handshake: the last wrench
is re-sent). When pressure or IMU is older than `sensor_timeout` on the node's ROS clock, or
nothing arrived for that long on the steady clock, the node is in failsafe: it publishes the
`failsafe_mode` wrench (zero, or hold = nominal buoyancy compensation), makes no control step
(adaptive gains and integrals frozen), reports ERROR on `diagnostics`, and leaves the failsafe
when fresh data returns. Every published wrench passes a final finite/limit guard.
"""
from __future__ import annotations

import sys
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import FluidPressure, Imu, JointState
from trajectory_msgs.msg import MultiDOFJointTrajectory

from auv_control.estimation import (DepthObserverState, depth_observer_step, differentiator_init,
                                    eta_from_sensors, levant_step, vertical_acceleration)
from auv_control.law import GainTable, control_step, initial_state
from auv_control.nodes.common import QOS_DATA, QOS_DATA_IN, QOS_LATCHED, declare_read_only, run_node, stamp_to_ns
from auv_control.nodes.convert import (joint_state, quat_msg_to_array, vec3, window_to_arrays,
                                       wrench_stamped)
from auv_control.nodes.params_bridge import declare_controller_params, merge_params
from auv_control.params import AXES
from auv_control.reference_window import ReferenceWindows
from auv_control.validation import (FAILSAFE_MODES, REASONS, SampleLimits, Supervisor, check_imu, check_pressure,
                                    guard_wrench, hold_wrench)
from auv_sim.vehicle import load_vehicle

INTERNALS = ('e', 'sigma', 'k1', 'k2', 'lambda')
WATCHDOG_PERIOD = 0.05  # s, steady clock
DIAG_EVERY = 20         # watchdog ticks per diagnostics message (1 Hz)
MAX_PENDING = 200       # unpaired samples kept


def _finite_state(st) -> bool:
    return all(np.all(np.isfinite(a)) for a in (st.k1, st.lam, st.integral))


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
        self._declare_safety()

        self.pub_diag = self.create_publisher(DiagnosticArray, 'diagnostics', 10)
        self.pub_wrench = self.create_publisher(WrenchStamped, 'controller/wrench', QOS_DATA)
        self.pub_internals = self.create_publisher(JointState, 'controller/internals', QOS_DATA)
        self.create_subscription(FluidPressure, 'sensors/pressure', self._on_pressure, QOS_DATA_IN)
        self.create_subscription(Imu, 'sensors/imu', self._on_imu, QOS_DATA_IN)
        self.create_subscription(MultiDOFJointTrajectory, 'reference', self._on_reference, QOS_LATCHED)
        self.create_timer(WATCHDOG_PERIOD, self._on_watchdog, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f'{self.params.controller_type} on axes {list(self.params.axes)}, '
                               f'nominal model {self.model.name}')

    def _declare_safety(self) -> None:
        dro = lambda n, v, d, lo, hi: declare_read_only(self, n, v, d, lo=lo, hi=hi)  # noqa: E731
        self.limits = SampleLimits(
            depth_min=dro('depth_min', -2.0, 'Shallowest plausible depth (m, NED down)', -1e4, 1e4),
            depth_max=dro('depth_max', 100.0, 'Deepest plausible depth (m)', -1e4, 1e4),
            quat_tolerance=dro('quat_tolerance', 0.01, 'Accepted | |q| - 1 | of the IMU quaternion', 1e-6, 0.5),
            max_angular_rate=dro('max_angular_rate', 20.0, 'Accepted |body rate| per axis (rad/s)', 1e-3, 1e4),
            max_specific_force=dro('max_specific_force', 200.0, 'Accepted |specific force| per axis (m/s^2)',
                                   1e-3, 1e5))
        self.sup = Supervisor(dro('sensor_timeout', 1.0, 'Pressure/IMU older than this (s; ROS clock, or no '
                                  'data on the steady clock) -> failsafe', 0.01, 60.0))
        self.failsafe_mode = declare_read_only(self, 'failsafe_mode', 'zero',
                                               'Failsafe wrench: zero | hold (nominal buoyancy compensation)',
                                               choices=FAILSAFE_MODES)
        if self.failsafe_mode not in FAILSAFE_MODES:
            raise ConfigError(f'failsafe_mode={self.failsafe_mode!r} must be one of {FAILSAFE_MODES}')
        self.counts = dict.fromkeys((*REASONS, 'duplicate', 'unpaired', 'wrench_guarded'), 0)
        self.rejected_reported = 0
        self.eta = np.zeros(6)  # last estimate (attitude for the hold wrench)
        self.waiting_ref = False
        self.last_fs_pub = 0.0
        self.ticks = 0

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
        self._add(stamp_to_ns(msg.header.stamp), 'pressure',
                  *check_pressure(msg.fluid_pressure, self.model.rho, self.model.gravity, self.limits))

    def _on_imu(self, msg: Imu) -> None:
        self._add(stamp_to_ns(msg.header.stamp), 'imu',
                  *check_imu(quat_msg_to_array(msg.orientation), vec3(msg.angular_velocity),
                             vec3(msg.linear_acceleration), self.limits))

    def _add(self, t_ns: int, key: str, value, reason: str | None) -> None:
        steady = time.monotonic()
        if reason is None:
            order = self.sup.order(key, t_ns)
            if order == 'duplicate':
                self.counts['duplicate'] += 1
                self.sup.alive(key, steady)
                if key == 'imu' and self.last_wrench is not None and stamp_to_ns(self.last_wrench.header.stamp) == t_ns:
                    self.pub_wrench.publish(self.last_wrench)  # lockstep handshake: answer again
                return
            reason = 'stamp' if order == 'old' else None
        if reason is not None:
            self.counts[reason] += 1
            self.get_logger().warn(f'{key} sample rejected ({reason}); {self._rejected()} so far',
                                   throttle_duration_sec=1.0)
            return
        self.sup.accept(key, t_ns, steady)
        if self.last_ns is None or t_ns > self.last_ns:
            self.pending.setdefault(t_ns, {})[key] = value
        now = max(self.get_clock().now().nanoseconds, t_ns)  # the stamp proves time has reached t
        self._supervise(now, steady)
        if not self.sup.active:
            self._process()
        elif self.sup.stale_on_ros_clock(now):
            self._publish_failsafe(t_ns)  # answer this sample (keeps lockstep going)
        # else: stale only on the steady clock, the partner sample is about to arrive

    def _rejected(self) -> int:
        return sum(self.counts[r] for r in REASONS)

    # --- failsafe --------------------------------------------------------------------
    def _supervise(self, now_ns: int, steady: float) -> None:
        if self.last_ns is None:
            return  # armed by the first control step (the start-up handshake has gaps by design)
        tr = self.sup.update(now_ns, steady, hold_steady=self.waiting_ref)
        log = self.get_logger()
        if tr == 'enter':
            ages = ', '.join(f'{k} {ros:.2f} s (steady {wall:.2f} s)'
                             for k, (ros, wall) in self.sup.ages(now_ns, steady).items())
            log.error(f'FAILSAFE ({self.failsafe_mode}): {", ".join(self.sup.stale)} older than '
                      f'{self.sup.timeout:g} s (ages: {ages}); adaptation frozen')
            self._diagnostics(now_ns, steady)
        elif tr == 'leave':
            log.info('fresh sensor data: leaving failsafe')
            self._diagnostics(now_ns, steady)
        elif self.sup.active:
            log.warn(f'in failsafe ({self.failsafe_mode}): {", ".join(self.sup.stale)} stale',
                     throttle_duration_sec=5.0)

    def _failsafe_tau(self) -> np.ndarray:
        if self.failsafe_mode == 'hold':
            return hold_wrench(self.model, self.eta, self.table.mask, self.table.limit)
        return np.zeros(6)

    def _publish_failsafe(self, t_ns: int) -> None:
        tau, _ = guard_wrench(self._failsafe_tau(), self.table.limit)
        self.last_wrench = wrench_stamped(tau, t_ns)
        self.pub_wrench.publish(self.last_wrench)
        self.last_fs_pub = time.monotonic()

    def _on_watchdog(self) -> None:
        """Steady-clock tick: staleness when no data arrives at all, failsafe output, diagnostics."""
        steady, now = time.monotonic(), self.get_clock().now().nanoseconds
        self._supervise(now, steady)
        last = -1 if self.last_wrench is None else stamp_to_ns(self.last_wrench.header.stamp)
        if self.sup.active and now > last and steady - self.last_fs_pub >= 0.5 * WATCHDOG_PERIOD:
            self._publish_failsafe(now)  # the clock runs on (real time): keep commanding the failsafe
        self.ticks += 1
        if self.ticks % DIAG_EVERY == 0:
            self._diagnostics(now, steady)

    def _diagnostics(self, now_ns: int, steady: float) -> None:
        rejected = self._rejected()
        if self.sup.active:
            level, text = DiagnosticStatus.ERROR, f'failsafe ({self.failsafe_mode}): stale {", ".join(self.sup.stale)}'
        elif self.last_ns is None:
            level, text = DiagnosticStatus.WARN, 'waiting for sensor data'
        elif rejected > self.rejected_reported:
            level, text = DiagnosticStatus.WARN, f'{rejected - self.rejected_reported} samples rejected'
        else:
            level, text = DiagnosticStatus.OK, 'ok'
        self.rejected_reported = rejected
        kv = {'failsafe': str(self.sup.active).lower(), 'failsafe_mode': self.failsafe_mode,
              'failsafe_entries': self.sup.entries, 'rejected': rejected,
              **{f'rejected.{r}': self.counts[r] for r in REASONS},
              **{k: self.counts[k] for k in ('duplicate', 'unpaired', 'wrench_guarded')}}
        for k, (ros, wall) in self.sup.ages(now_ns, steady).items():
            kv[f'age.{k}'] = f'{ros:.3f}'
            kv[f'age_steady.{k}'] = f'{wall:.3f}'
        st = DiagnosticStatus(level=level, name='controller', message=text, hardware_id=self.model.name,
                              values=[KeyValue(key=k, value=str(v)) for k, v in kv.items()])
        d = DiagnosticArray(status=[st])
        d.header.stamp = self.get_clock().now().to_msg()
        self.pub_diag.publish(d)

    # --- control ---------------------------------------------------------------------
    def _process(self) -> None:
        self.waiting_ref = False
        complete = [t for t, s in self.pending.items() if len(s) == 2]
        for t_ns in sorted(self.pending):
            sample = self.pending[t_ns]
            if len(sample) < 2:
                if complete and max(complete) > t_ns:
                    del self.pending[t_ns]  # its partner never came
                    self.counts['unpaired'] += 1
                    continue
                break
            ref = self.windows.sample(t_ns)
            if ref is None:
                self.waiting_ref = True
                break  # wait for a window covering t
            del self.pending[t_ns]
            self._step(t_ns, sample, ref)
        while len(self.pending) > MAX_PENDING:
            del self.pending[min(self.pending)]
            self.counts['unpaired'] += 1

    def _step(self, t_ns: int, sample: dict, ref) -> None:
        dt = self.period if self.last_ns is None else (t_ns - self.last_ns) * 1e-9
        if dt > self.sup.timeout:  # back from a gap: restart the estimators, no large step
            self.obs, self.diff, dt = DepthObserverState(), differentiator_init(), self.period
        q, omega, f_sp = sample['imu']
        depth = sample['pressure']
        if self.depth_rate == 'levant':
            self.diff = levant_step(self.diff, depth, dt, self.levant_L)
            z, w = self.diff.z[0], self.diff.z[1]
        else:
            a_z = vertical_acceleration(q, f_sp, self.model.gravity)
            self.obs = depth_observer_step(self.obs, depth, a_z, dt, self.bandwidth)
            z, w = self.obs.z, self.obs.w
        eta, eta_dot = eta_from_sensors(z, w, q, omega)
        if self.last_ns is None:
            k1 = ', '.join(f'{AXES[i]} {self.state.k1[i]:g}' for i in np.flatnonzero(self.table.mask))
            self.get_logger().info(f'first control step at t={t_ns * 1e-9:.3f} s with k1: {k1} (k1_init)')
        tau, state, inner = control_step(self.table, self.model, ref, eta, eta_dot, self.state, dt)
        tau, ok = guard_wrench(tau, self.table.limit, fallback=self._failsafe_tau())
        if ok and _finite_state(state):
            self.state, self.eta = state, eta
        else:  # never reached with validated inputs; keep the last good state
            self.counts['wrench_guarded'] += 1
            self.get_logger().error(f'control step gave a non-finite or out-of-limit result at t={t_ns * 1e-9:.3f} '
                                    f's ({self.counts["wrench_guarded"]} so far): state kept, wrench guarded '
                                    '(clipped; the failsafe wrench if non-finite)',
                                    throttle_duration_sec=1.0)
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
