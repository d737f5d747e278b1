"""Controller node: sensors + reference window -> body wrench (IAGSTA by default).

Thin shell over auv_control.control.law / estimation: it pairs pressure and IMU samples by stamp,
samples the reference window at that stamp, makes one control step and publishes the wrench
and the internals stamped with the sensor time.

Real time under load: each sensor callback first takes every sample already queued on both
sensor subscriptions, then steps on the newest complete pair only; older complete pairs are
dropped and counted (`stale_dropped`). A pair older than two control periods (behind the
node's ROS clock or a newer stamp) is still answered, but with adaptation paused (gains and
integrals kept; `late_steps`), so load degrades tracking instead of winding up the gains. In
lockstep neither happens: the plant waits for every answer.

Reliability (logic in auv_control.estimation.validation): a sample that is non-finite, has a zero or
non-unit quaternion, an implausible depth or rate, or a stamp older than the last accepted
one is rejected and counted (the same stamp again is the lockstep handshake: the last wrench
is re-sent). When pressure or IMU is older than `sensor_timeout` on the node's ROS clock, or
nothing arrived for that long on the steady clock, the node is in failsafe: it publishes the
`failsafe_mode` wrench (zero, or hold = nominal buoyancy compensation), makes no control step
(adaptive gains and integrals frozen), reports ERROR on `diagnostics`, and leaves the failsafe
when fresh data returns. A failsafe wrench carries `header.frame_id = 'failsafe'` (a lockstep
simulator never takes it for the answer of a step). Every published wrench passes a final
finite/limit guard. Without a reference window covering the sample the status is WARN.
Once the last control step has reached the run length (`duration`), silence is the end of
the run, not a failsafe.
"""
from __future__ import annotations

import math
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidHandle
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import FluidPressure, Imu, JointState
from trajectory_msgs.msg import MultiDOFJointTrajectory

from auv_control.config.node_params import ControllerNodeParams
from auv_control.config.params import AXES
from auv_control.control.law import GainTable, initial_state
from auv_control.control.step import EstimatorState, Sample, controller_step
from auv_control.estimation.validation import (
    REASONS,
    Supervisor,
    check_pressure,
    guard_wrench,
    hold_wrench,
    imu_reason,
)
from auv_control.guidance.reference_window import ReferenceWindows
from auv_control.model.dynamics_kernels import P_ATM
from auv_control.model.vehicle import load_vehicle
from auv_control.nodes.cdr import Template, fluid_pressure_from, imu_from
from auv_control.nodes.clock_sub import subscribe_clock
from auv_control.nodes.common import (
    NS,
    QOS_DATA,
    QOS_DATA_IN,
    QOS_DIAGNOSTICS,
    QOS_LATCHED,
    QOS_NEWEST,
    exit_node,
    run_node,
)
from auv_control.nodes.controller_status import controller_diagnostics
from auv_control.nodes.convert import BODY_FRAME, joint_state, reference_window, window_to_arrays, wrench_stamped
from auv_control.nodes.kernel_load import load_kernels
from auv_control.nodes.match_report import MatchReport, subscribers_matched
from auv_control.nodes.params_bridge import NodeParams
from auv_control.nodes.window_cdr import window_from_cdr

INTERNALS = ('e', 'sigma', 'k1', 'k2', 'lambda')  # published names of LawInternals e ... lambda_ (bags keep them)
WATCHDOG_PERIOD = 0.05  # s, steady clock
DIAG_EVERY = 20         # watchdog ticks per diagnostics message (1 Hz)
MAX_PENDING = 200       # unpaired samples kept
MAX_DRAIN = 1000        # queued samples taken per callback
LATE_PERIODS = 2        # a sample older than this many periods pauses adaptation
FAILSAFE_FRAME = 'failsafe'  # header.frame_id of a failsafe wrench


def _finite_state(st) -> bool:
    return bool(np.isfinite(st.k1).all() and np.isfinite(st.lambda_).all() and np.isfinite(st.integral).all())


class ControllerNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__('controller', **kwargs)
        self.node_params = NodeParams(self, ControllerNodeParams(), commit=self._commit)
        p = self.node_params.value
        self.model = load_vehicle(p.vehicle)
        self.estimator, self.period, self.limits = p.estimator, p.period, p.limits
        self.duration_ns = round(p.duration * NS)
        self.params = p.control
        self.table = GainTable(self.params)
        self.state = initial_state(self.params)

        self.windows = ReferenceWindows()
        self.pending: dict[int, dict] = {}
        self.last_ns: int | None = None
        self.last_wrench: bytes | None = None  # CDR bytes (auv_control.nodes.cdr)
        self.last_wrench_ns = -1
        self.last_wrench_failsafe = False
        self.wrench_bytes = {frame: Template(wrench_stamped(np.zeros(6), 0, frame=frame), ('wrench',))
                             for frame in (BODY_FRAME, FAILSAFE_FRAME)}
        self.internals_bytes: Template | None = None
        self.fresh = False  # a sample was accepted since the last processing
        self.internal_names: tuple[int, ...] = ()
        self.est = EstimatorState()
        self._init_safety()

        self.pub_diag = self.create_publisher(DiagnosticArray, 'diagnostics', QOS_DIAGNOSTICS)
        self.pub_wrench = self.create_publisher(WrenchStamped, 'controller/wrench', QOS_DATA)
        self.pub_internals = self.create_publisher(JointState, 'controller/internals', QOS_DATA)
        self.match_report = MatchReport(self, subscribers_matched((self.pub_wrench, self.pub_internals)))
        # the samples as bytes (auv_control.nodes.cdr): rclpy's objects cost more than the control step
        self.sub_pressure = self.create_subscription(FluidPressure, 'sensors/pressure', self._on_pressure, QOS_DATA_IN,
                                                     raw=True)
        self.sub_imu = self.create_subscription(Imu, 'sensors/imu', self._on_imu, QOS_DATA_IN, raw=True)
        # the newest /clock the middleware holds (taken in every sensor callback): how late a sample is
        self.sub_clock = subscribe_clock(self, self._on_clock, QOS_NEWEST)  # and the node's clock
        self.create_subscription(MultiDOFJointTrajectory, 'reference', self._on_reference, QOS_LATCHED, raw=True)
        self.create_timer(WATCHDOG_PERIOD, self._on_watchdog, clock=Clock(clock_type=ClockType.STEADY_TIME))
        load_kernels(self, 'the controller step', self._warm_kernels)  # while discovery runs
        self.get_logger().info(f'{self.params.controller_type} on axes {list(self.params.axes)}, '
                               f'nominal model {self.model.name}')

    def _warm_kernels(self) -> None:
        """One pass of a sample's path on made-up inputs, results discarded (kernel_load): a
        two-point reference window, a pressure and an IMU sample checked, one control step."""
        m, zero, windows = self.model, np.zeros((2, 6)), ReferenceWindows()
        windows.add(*window_to_arrays(reference_window(0, round(self.period * NS), zero, zero, zero)))
        ref = windows.sample(round(self.period * NS) // 2)
        depth, _ = check_pressure(P_ATM + m.rho * m.gravity, m.rho, m.gravity, self.limits)
        _, n = imu_reason(1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -m.gravity, self.limits)
        sample = Sample(1.0 if depth is None else depth, np.array([1.0, 0.0, 0.0, 0.0]) / n, np.zeros(3),
                        np.array([0.0, 0.0, -m.gravity]))
        step = controller_step(self.table, m, self.estimator, EstimatorState(), self.state, ref, sample, self.period)
        guard_wrench(step.tau, self.table.limit, fallback=self._failsafe_tau())

    def _init_safety(self) -> None:
        p = self.node_params.value
        self.sup = Supervisor(p.sensor_timeout)
        self.failsafe_mode = p.failsafe_mode
        self.counts = dict.fromkeys((*REASONS, 'duplicate', 'unpaired', 'wrench_guarded', 'stale_dropped',
                                     'late_steps'), 0)
        self.rejected_reported = self.late_reported = 0
        self.eta = np.zeros(6)  # last estimate (attitude for the hold wrench)
        self.waiting_ref = False
        self.newest_ns = -1     # newest accepted stamp
        self.clock_ns = -1      # newest /clock seen
        self.last_warn = 0.0    # steady time of the last rejection warning
        self.ended = False      # the run length is reached
        self.last_fs_pub = 0.0
        self.ticks = 0

    # --- parameters ------------------------------------------------------------------
    def _commit(self, old, new, _prepared, names: tuple[str, ...]) -> None:
        """Post-set: the validated gains and limits take effect from the next step."""
        if new.control != old.control:
            self.params = new.control
            self.table = GainTable(self.params)
            self.get_logger().info(f'parameters updated ({", ".join(names)})')

    # --- inputs ----------------------------------------------------------------------
    def _on_reference(self, data: bytes) -> None:
        arrays = window_from_cdr(data)  # 0.2 ms instead of 7.5 for 201 points (a late sample)
        self.windows.add(*(arrays or window_to_arrays(deserialize_message(data, MultiDOFJointTrajectory))))
        self._process()

    def _on_pressure(self, data: bytes) -> None:
        self._take_pressure(data)
        self._drain()
        self._after_input()

    def _on_imu(self, data: bytes) -> None:
        self._take_imu(data)
        self._drain()
        self._after_input()

    def _take_pressure(self, data: bytes) -> None:
        got = fluid_pressure_from(data)
        if got is None:
            self._add(-1, 'pressure', None, 'malformed')
            return
        t_ns, _frame, pressure = got
        depth, reason = check_pressure(pressure, self.model.rho, self.model.gravity, self.limits)
        self._add(t_ns, 'pressure', depth, reason)

    def _take_imu(self, data: bytes) -> None:
        got = imu_from(data)
        if got is None:
            self._add(-1, 'imu', None, 'malformed')
            return
        t_ns, _frame, (qx, qy, qz, qw, wx, wy, wz, fx, fy, fz) = got
        reason, n = imu_reason(qw, qx, qy, qz, wx, wy, wz, fx, fy, fz, self.limits)
        value = None if reason is not None else (np.array([qw / n, qx / n, qy / n, qz / n]), np.array([wx, wy, wz]),
                                                 np.array([fx, fy, fz]))
        self._add(t_ns, 'imu', value, reason)

    def _on_clock(self, t_ns: int) -> None:
        self.clock_ns = max(self.clock_ns, t_ns)

    def _drain(self) -> None:
        """Take the samples already queued on both sensor subscriptions (so that the control
        step works on the newest pair; the executor finds the queues empty afterwards) and
        the newest /clock (the sim time now, however long the executor's backlog)."""
        for sub, take in ((self.sub_pressure, self._take_pressure), (self.sub_imu, self._take_imu),
                          (self.sub_clock, self.sub_clock.callback)):
            for _ in range(MAX_DRAIN):
                try:
                    with sub.handle:
                        got = sub.handle.take_message(sub.msg_type, sub.raw)
                except InvalidHandle:  # destroyed at shutdown
                    return
                if got is None:
                    break
                take(got[0])

    def _add(self, t_ns: int, key: str, value, reason: str | None) -> None:
        """Validate order and record one sample; cheap when it is rejected."""
        if reason is None:
            order = self.sup.order(key, t_ns)
            if order == 'duplicate':
                self.counts['duplicate'] += 1
                self.sup.alive(key, time.monotonic())
                answered = self.last_wrench is not None and self.last_wrench_ns == t_ns
                if answered and self.last_wrench_failsafe and (
                        self.last_ns is None or t_ns > self.last_ns):
                    # only a failsafe answered this stamp (the controller was stalled): the
                    # re-sent sample gets its control step now instead of the failsafe again
                    self.pending.setdefault(t_ns, {})[key] = value
                    self.fresh = True
                elif key == 'imu' and answered:
                    self.pub_wrench.publish(self.last_wrench)  # lockstep handshake: answer again
                return
            reason = 'stamp' if order == 'old' else None
        if reason is not None:
            self.counts[reason] += 1
            steady = time.monotonic()
            if steady - self.last_warn >= 1.0:
                self.last_warn = steady
                self.get_logger().warn(f'{key} sample rejected ({reason}); {self._rejected()} so far')
            return
        self.sup.accept(key, t_ns, time.monotonic())
        self.fresh = True
        if t_ns > self.newest_ns:
            self.newest_ns = t_ns
        if self.last_ns is None or t_ns > self.last_ns:
            self.pending.setdefault(t_ns, {})[key] = value

    def _after_input(self) -> None:
        if not self.fresh:
            return
        self.fresh = False
        steady = time.monotonic()
        newest = self.newest_ns
        now = max(self.get_clock().now().nanoseconds, newest)  # the stamp proves time has reached it
        self._supervise(now, steady)
        if not self.sup.active:
            self._process()
        elif self.sup.stale_on_ros_clock(now):
            self._publish_failsafe(newest)  # answer the newest sample (keeps lockstep going)
        # else: stale only on the steady clock, the partner sample is about to arrive

    def _rejected(self) -> int:
        return sum(self.counts[r] for r in REASONS)

    # --- failsafe --------------------------------------------------------------------
    def _supervise(self, now_ns: int, steady: float) -> None:
        if self.last_ns is None:
            return  # armed by the first control step (the start-up handshake has gaps by design)
        if self.duration_ns > 0 and self.last_ns >= self.duration_ns:
            if not self.ended:
                self.ended = True
                self.get_logger().info(f'run ended at t={self.last_ns / NS:.2f} s (duration): no failsafe from now')
            return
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

    def _publish_wrench(self, tau: np.ndarray, t_ns: int, failsafe: bool = False) -> None:
        self.last_wrench = self.wrench_bytes[FAILSAFE_FRAME if failsafe else BODY_FRAME].pack(t_ns, tau)
        self.last_wrench_ns, self.last_wrench_failsafe = t_ns, failsafe
        self.pub_wrench.publish(self.last_wrench)

    def _publish_failsafe(self, t_ns: int) -> None:
        tau, _ = guard_wrench(self._failsafe_tau(), self.table.limit)
        self._publish_wrench(tau, t_ns, failsafe=True)
        self.last_fs_pub = time.monotonic()

    def _on_watchdog(self) -> None:
        """Steady-clock tick: staleness when no data arrives at all, failsafe output, diagnostics."""
        steady, now = time.monotonic(), self.get_clock().now().nanoseconds
        self._supervise(now, steady)
        last = -1 if self.last_wrench is None else self.last_wrench_ns
        if self.sup.active and now > last and steady - self.last_fs_pub >= 0.5 * WATCHDOG_PERIOD:
            self._publish_failsafe(now)  # the clock runs on (real time): keep commanding the failsafe
        self.ticks += 1
        if self.ticks % DIAG_EVERY == 0:
            self._diagnostics(now, steady)

    def _diagnostics(self, now_ns: int, steady: float) -> None:
        d, (self.rejected_reported, self.late_reported) = controller_diagnostics(
            vehicle=self.model.name, sup=self.sup, failsafe_mode=self.failsafe_mode, counts=self.counts,
            ended=self.ended, stepped=self.last_ns is not None, waiting_ref=self.waiting_ref,
            reported=(self.rejected_reported, self.late_reported), now_ns=now_ns, steady=steady,
            stamp=self.get_clock().now().to_msg())
        self.pub_diag.publish(d)

    # --- control ---------------------------------------------------------------------
    def _process(self) -> None:
        """Step on the newest complete pair that a reference window covers; older complete
        pairs are dropped as stale, incomplete ones older than it as unpaired."""
        was_waiting, self.waiting_ref = self.waiting_ref, False
        complete = sorted(t for t, smp in self.pending.items() if len(smp) == 2)
        if complete:
            t_ns = complete[-1]
            ref = self.windows.sample(t_ns)
            if ref is None:
                self.waiting_ref = True  # wait for a window covering t (it may come after the sample)
                if not was_waiting and self.last_ns is not None:  # at start-up the window may come later
                    self.get_logger().warn(f'no reference window covers t={t_ns / NS:.3f} s: waiting for one')
            else:
                for t in [t for t in self.pending if t < t_ns]:
                    self.counts['stale_dropped' if len(self.pending.pop(t)) == 2 else 'unpaired'] += 1
                self._step(t_ns, self.pending.pop(t_ns), ref)
        while len(self.pending) > MAX_PENDING:
            del self.pending[min(self.pending)]
            self.counts['unpaired'] += 1

    def _step(self, t_ns: int, sample: dict, ref) -> None:
        dt = self.period if self.last_ns is None else (t_ns - self.last_ns) * 1e-9
        if dt > self.sup.timeout:  # back from a gap: restart the estimators, no large step
            self.est, dt = EstimatorState(), self.period
        now = max(self.get_clock().now().nanoseconds, self.clock_ns, self.newest_ns)
        adapt = now - t_ns <= LATE_PERIODS * round(self.period * NS)
        if not adapt:
            if self.counts['late_steps'] == 0 or math.log2(self.counts['late_steps'] + 1).is_integer():
                self.get_logger().warn(f'sample t={t_ns / NS:.3f} s is {(now - t_ns) / NS:.3f} s late: adaptation '
                                       f'paused for this step ({self.counts["late_steps"] + 1} late so far)')
            self.counts['late_steps'] += 1
        q, omega, f_sp = sample['imu']
        if self.last_ns is None:
            self.match_report.stop()  # step 0 is out: the start-up handshake is over
            k1 = ', '.join(f'{AXES[i]} {self.state.k1[i]:g}' for i in np.flatnonzero(self.table.mask))
            self.get_logger().info(f'first control step at t={t_ns * 1e-9:.3f} s with k1: {k1} (k1_init)')
        step = controller_step(self.table, self.model, self.estimator, self.est, self.state, ref,
                               Sample(sample['pressure'], q, omega, f_sp), dt, adapt=adapt)
        self.est = step.estimator
        tau, state, inner, eta = step.tau, step.state, step.internals, step.eta
        tau, ok = guard_wrench(tau, self.table.limit, fallback=self._failsafe_tau())
        self.last_ns = t_ns
        self._publish_wrench(tau, t_ns)  # the loop's message first; the rest while it travels
        if ok and _finite_state(state):
            self.state, self.eta = state, eta
        else:  # never reached with validated inputs; keep the last good state
            self.counts['wrench_guarded'] += 1
            self.get_logger().error(f'control step gave a non-finite or out-of-limit result at t={t_ns * 1e-9:.3f} '
                                    f's ({self.counts["wrench_guarded"]} so far): state kept, wrench guarded '
                                    '(clipped; the failsafe wrench if non-finite)',
                                    throttle_duration_sec=1.0)
        self.pub_internals.publish(self._internals(t_ns, inner))

    def _internals(self, t_ns: int, inner) -> bytes:
        idx = np.flatnonzero(self.table.mask)
        if self.internals_bytes is None or self.internal_names != tuple(idx):  # e.x ... lambda.psi of the axes
            self.internal_names = tuple(idx)
            names = [f'{q}.{AXES[i]}' for q in INTERNALS for i in idx]
            self.internals_bytes = Template(joint_state(names, 0, position=np.zeros(len(names))), ('position',))
        return self.internals_bytes.pack(t_ns, np.stack((inner.e, inner.sigma, inner.k1, inner.k2,
                                                         inner.lambda_))[:, idx].ravel())


def main(args=None) -> int:
    return run_node(ControllerNode, args)


if __name__ == '__main__':
    exit_node(main())
