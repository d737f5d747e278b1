"""Simulator node: integrates the plant, publishes /clock, sensors, ground truth and thrust.

Lockstep (default): publish the sensors for t_k, wait for the thrust command stamped t_k
(and the disturbance wrench and current stamped t_k when `lockstep_disturbance`), integrate
one period with them held, repeat: a run is a function of its inputs only. A failsafe command
(`header.frame_id == 'failsafe'`: the allocator's wrench timeout, the controller's failsafe)
never answers a step while the real command is awaited: it is counted and kept; only after
`fault_timeout` wall s without the real command is it applied (zero thrust). With no command
at all for `watchdog_timeout` wall s the watchdog steps with zero thrust. Both are faults:
counted, logged, on `diagnostics` and on `simulator/status` (JSON, latched), and they mark the
run as not reproducible. After a fault, failsafe commands are applied at once until a real
command returns. Unanswered step messages are re-sent every RESEND wall s (same content: a
sample lost to a full queue cannot stall the run).
Real time: integrate on a wall timer with the latest command (failsafe ones included).

A malformed thrust command is rejected and counted (the last accepted one stays); a
non-finite plant state stops the node with exit code 1 (docs/interfaces.md). The plant
period (`auv_sim.plant.period_kernels`) and the plant profile (docs/realism.md) run on the batch
core's kernels (`auv_sim.plant.hardware`) and noise stream, so a lockstep run and
`auv_sim.batch.closed_loop.simulate` agree on the same inputs.
"""
from __future__ import annotations

import json
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, Imu, JointState
from std_msgs.msg import String

from auv_control.allocation.allocator import allocation_matrix
from auv_control.errors import ConfigError
from auv_control.estimation.validation import check_command
from auv_control.model.vehicle import load_vehicle
from auv_control.nodes.cdr import joint_state_from
from auv_control.nodes.common import (
    QOS_CLOCK,
    QOS_DATA,
    QOS_DATA_IN,
    QOS_DIAGNOSTICS,
    QOS_LATCHED,
    exit_node,
    run_node,
    stamp_to_ns,
    wait_acked,
)
from auv_control.nodes.convert import vec3, wrench_to_array
from auv_control.nodes.kernel_load import load_kernels
from auv_control.nodes.params_bridge import NodeParams
from auv_control.nodes.viz import VehicleView
from auv_sim.node_params import SimulatorParams
from auv_sim.nodes.sim_messages import StepBytes, finished_line, process_start, run_status, simulator_diagnostics
from auv_sim.nodes.start_gate import StartGate
from auv_sim.nodes.warm import warm_kernels
from auv_sim.plant.hardware import Hardware
from auv_sim.plant.plant import P, Q, initial_state, plant_dynamics, plant_period, specific_force
from auv_sim.plant.realism import draw_plant, heading_noise, plant_thrusters, sensor_noise
from auv_sim.plant.sensors import NoiseStream, imu_reading, pressure_reading
from auv_sim.scenario import load_scenario

FLUSH_TIMEOUT = 2.0   # wall s the end of a run waits for the last messages to be acknowledged
RESEND = 1.0          # wall s without an answer before the step's messages are re-sent (0.5 s at step 0)
PLANT_PARAMS = ('buoyancy_offset', 'damping_scale', 'added_mass_scale')
FAILSAFE_FRAME = 'failsafe'  # header.frame_id of a command a timer or fault path produced


class SimulatorNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__('simulator', **kwargs)
        self.node_params = NodeParams(self, SimulatorParams(), limits_from=(('scenario', 'vehicle'), self._vehicle),
                                      prepare=self._plant_of, commit=self._commit)
        p = self.node_params.value
        self.period, self.substeps, self.mode = p.period, p.substeps, p.mode
        self.duration = self.scenario.duration if p.duration < 0 else p.duration
        self.watchdog_timeout, self.fault_timeout = p.watchdog_timeout, p.fault_timeout
        self.wait_for = [n for n in p.wait_for if n]
        self.lockstep_disturbance = p.lockstep_disturbance
        self.profile = self.scenario.plant_profile(p.plant_profile)
        self.noise, self.heading_sd = sensor_noise(self.profile, p.noise), heading_noise(self.profile, p.noise)  # S5
        th = self.nominal.thrusters
        self.plant_thrusters = plant_thrusters(th, self.profile)  # the profile's lag (T5)
        self.B = allocation_matrix(th.positions, th.directions)
        self.scenario_failed = np.zeros(th.n, dtype=bool)
        self.scenario_failed[list(self.scenario.failed_thrusters)] = True
        self.failed = self._failed_of(p.fail_thruster)
        self.plant = self._plant_of(p)
        visual_period = p.visual_period

        self.rng = NoiseStream(self._seed_of(p))  # the batch core's stream (module docstring)
        self.hardware = Hardware(self.profile, self.period, th)
        self.x = initial_state(self.scenario.initial_eta)
        self.thrust, self.cmd = np.zeros(th.n), np.zeros(th.n)
        self.dist, self.tau_total = np.zeros(6), np.zeros(6)
        self.current: np.ndarray | None = None  # NED current (m/s) of the last message
        self.k, self.period_ns = 0, int(round(self.period * 1e9))
        self.have_cmd = self.have_dist = self.have_current = self.started = False
        self.commands = self.watchdog_fired = self.rejected = self.exit_code = 0
        self.faults = self.fault_timeouts = self.failsafe_commands = self.failsafe_steps = 0
        self.in_fault = self.done = False
        self.fs_cmd: np.ndarray | None = None  # a failsafe command for step k, held back
        self.status_seen: tuple = ()
        self.last_pub_wall = self.step_wall = time.monotonic()
        self.t_process = process_start()
        self.wall_stepping: float | None = None  # when step 0 was answered

        self.pub_clock = self.create_publisher(Clock, '/clock', QOS_CLOCK)
        self.pub_pressure = self.create_publisher(FluidPressure, 'sensors/pressure', QOS_DATA)
        self.pub_imu = self.create_publisher(Imu, 'sensors/imu', QOS_DATA)
        self.pub_odom = self.create_publisher(Odometry, 'odometry/ground_truth', QOS_DATA)
        self.pub_thrust = self.create_publisher(JointState, 'thrusters/state', QOS_DATA)
        self.pub_diag = self.create_publisher(DiagnosticArray, 'diagnostics', QOS_DIAGNOSTICS)
        self.pub_status = self.create_publisher(String, 'simulator/status', QOS_LATCHED)
        # a step's messages in the order they leave: the controller's samples first (_publish_step)
        self.step_pubs = (self.pub_pressure, self.pub_imu, self.pub_odom, self.pub_clock, self.pub_thrust)
        self.start_gate = StartGate(self, self.step_pubs)
        self.step_bytes = StepBytes(self.noise, self.heading_sd, th.names)
        # visualisation (docs/visualisation.md): not awaited by the start-up, never read back
        self.visual_every = max(1, round(visual_period / self.period)) if visual_period > 0 else 0
        self.view = VehicleView(self, self.nominal)
        self.create_subscription(JointState, 'thrusters/command', self._on_command, QOS_DATA_IN, raw=True)
        self.create_subscription(WrenchStamped, 'disturbance/wrench', self._on_disturbance, QOS_DATA_IN)
        self.create_subscription(Vector3Stamped, 'disturbance/current', self._on_current, QOS_DATA_IN)
        tick = self.period if self.mode == 'realtime' else 0.05
        self.create_timer(tick, self._on_timer)
        self.start_gate.observe()  # its settle, like discovery, runs while the kernels load
        # step 0's kernels and a step's, while discovery runs: a compile holds step 0 (kernel_load)
        load_kernels(self, 'the plant and sensors', lambda: warm_kernels(self))
        self.get_logger().info(f'{self.mode} simulation of {self.nominal.name}, scenario '
                               f'{self.scenario.name}, plant profile {self.profile.name}, {self.duration:g} s')

    # --- parameters ------------------------------------------------------------------
    def _vehicle(self, scenario: str, vehicle: str) -> dict[str, tuple[int, int]]:
        """The scenario and the nominal vehicle (its thrusters give fail_thruster's range)."""
        self.scenario = load_scenario(scenario)
        self.nominal = load_vehicle(vehicle or self.scenario.vehicle)
        n = self.nominal.thrusters.n
        if any(i >= n for i in self.scenario.failed_thrusters):
            raise ConfigError(f'{self.scenario.path}: failed_thrusters {list(self.scenario.failed_thrusters)} '
                              f'outside 0..{n - 1} of {self.nominal.name}')
        return {'fail_thruster': (-1, n - 1)}

    def _seed_of(self, p: SimulatorParams) -> int:
        return self.scenario.seed if p.seed < 0 else p.seed

    def _plant_of(self, p: SimulatorParams):
        """The plant of parameters ``p`` (on-set: built and checked, not yet in effect): the
        profile's draw of the seed around the nominal vehicle with the plant parameters."""
        changed = self.nominal.with_changes(buoyancy_offset=p.buoyancy_offset,
                                            damping_scale=np.asarray(p.damping_scale),
                                            added_mass_scale=p.added_mass_scale)
        return draw_plant(changed, self.scenario.plant_profile(p.plant_profile), self._seed_of(p))

    def _failed_of(self, fail_thruster: int) -> np.ndarray:
        failed = self.scenario_failed.copy()
        if fail_thruster >= 0:
            failed[fail_thruster] = True  # the schema's range keeps it in 0..n-1
        return failed

    def _commit(self, old: SimulatorParams, new: SimulatorParams, plant, names: tuple[str, ...]) -> None:
        """Post-set: the validated plant and thruster fault take effect from the next step."""
        t = self.k * self.period
        changes = {n: getattr(new, n) for n in PLANT_PARAMS if getattr(new, n) != getattr(old, n)}
        if changes:
            self.plant = plant
            self.get_logger().info(f'plant changed at t={t:.2f} s: {changes}')
        if 'fail_thruster' in names:
            self.failed = self._failed_of(new.fail_thruster)
            self.get_logger().warn(f'thrusters {np.flatnonzero(self.failed).tolist()} failed at t={t:.2f} s')

    # --- inputs ----------------------------------------------------------------------
    def _on_command(self, data: bytes) -> None:
        cmd = joint_state_from(data)  # its bytes: rclpy's objects cost more than the plant step
        th = self.nominal.thrusters
        if cmd is None:
            self.rejected += 1
            self.get_logger().warn(f'malformed thrust command rejected ({self.rejected} so far)',
                                   throttle_duration_sec=1.0)
            return
        t_ns, frame, _names, _position, _velocity, u = cmd
        why = check_command(u, th.f_min, th.f_max)
        if why is not None:
            self.rejected += 1
            self.get_logger().warn(f'thrust command rejected ({why}, {self.rejected} so far): {list(u)}; '
                                   'the last accepted command stays', throttle_duration_sec=1.0)
            return
        failsafe = frame == FAILSAFE_FRAME
        self.commands += 1
        if failsafe:
            self.failsafe_commands += 1
        if self.mode == 'realtime':
            if failsafe and not self.in_fault:
                self._fault('failsafe command applied (real time)')
            elif not failsafe and self.in_fault:
                self._leave_fault()
            self.cmd = u
            self._status()
        elif t_ns == self.k * self.period_ns and self.started:
            if not failsafe:
                if self.in_fault:
                    self._leave_fault()
                self.cmd, self.have_cmd, self.fs_cmd = u, True, None
                self._try_advance()
            elif self.in_fault:  # after a fault: the failsafe is in effect until real commands return
                self.cmd, self.have_cmd = u, True
                self.failsafe_steps += 1
                self._try_advance()
            else:  # the real command for this step is still to come: wait for it
                self.fs_cmd = u
            self._status()

    def _fault(self, what: str) -> None:
        self.faults += 1
        self.in_fault = True
        self.get_logger().error(f'FAULT at t={self.k * self.period:.2f} s: {what} ({self.faults} faults so far); '
                                'this run is not reproducible')
        self._report()

    def _leave_fault(self) -> None:
        self.in_fault = False
        self.get_logger().info(f'real thrust commands again at t={self.k * self.period:.2f} s')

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
        if not np.all(np.isfinite(v)):
            return
        if not self.lockstep_disturbance:
            self.current = v
        elif stamp_to_ns(msg.header.stamp) == self.k * self.period_ns:
            # the current of step k, not whichever arrived last: the wrench alone must not step
            self.current, self.have_current = v, True
            self._try_advance()

    # --- stepping ----------------------------------------------------------------------
    def _on_timer(self) -> None:
        if self.done:
            return
        if not self.started:
            if self.start_gate.ready(self.wait_for):
                self.started = True
                self._publish_step()
                self._status()
            return
        now = time.monotonic()
        waited, idle = now - self.step_wall, now - self.last_pub_wall
        if self.k == 0 and self.commands == 0:  # both modes: the clock runs from step 0's first answer,
            if idle > 0.5:                      # when every node has loaded its kernels
                self._publish(self.step_msgs)  # start-up handshake: the same messages again
            return
        if self.mode == 'realtime':
            self._advance()
            return
        if self.fs_cmd is not None and not self.have_cmd:
            if waited > self.fault_timeout:
                self._fault(f'only failsafe commands for {waited:.1f} s (fault_timeout {self.fault_timeout:g} s): '
                            'applying the failsafe')
                self.fault_timeouts += 1
                self.failsafe_steps += 1
                self.cmd = self.fs_cmd
                self._advance()
                return
        elif waited > self.watchdog_timeout:
            self.watchdog_fired += 1
            if self.have_cmd:
                what = 'no disturbance/wrench or disturbance/current: stepping with the last disturbance'
            else:
                what = 'no thrust command: stepping with zero thrust'
                self.cmd = np.zeros_like(self.cmd)
            self._fault(f'lockstep watchdog after {waited:.1f} s (watchdog_timeout {self.watchdog_timeout:g} s, '
                        f'fired {self.watchdog_fired} times): {what}')
            self._advance()
            return
        if idle > RESEND:
            self._publish(self.step_msgs)  # unanswered: the same messages again (a lost sample cannot stall)

    def _try_advance(self) -> None:  # never once done: composed, the others still answer the last step
        disturbed = (self.have_dist and self.have_current) or not self.lockstep_disturbance
        if not self.done and self.have_cmd and disturbed:
            self._advance()

    def _advance(self) -> None:
        x = self.x
        try:
            with np.errstate(all='ignore'):
                target = self.hardware.thrust_targets(self.cmd, self.k)  # the profile's thruster chain
                # the batch core's plant period: substeps of thruster lag, B u + d, RK4 with the current
                x, self.thrust, self.tau_total = plant_period(x, self.thrust, self.plant, self.B, self.plant_thrusters,
                                                              self.failed, target, self.dist, self.current,
                                                              self.period, self.substeps)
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
            self._status(final=True)
            return
        self.x = x
        self.k += 1
        self.have_cmd = self.have_dist = self.have_current = False
        self.fs_cmd = None
        if self.wall_stepping is None:
            self.wall_stepping = time.monotonic()
        if self.duration > 0 and self.k * self.period_ns >= int(round(self.duration * 1e9)):
            self._publish_step()
            self._report()
            self._status(final=True)
            self.get_logger().info(finished_line(self.status()))
            self._flush()
            self.done = True
            return
        self._publish_step()

    # --- outputs -----------------------------------------------------------------------
    def _publish(self, msgs) -> None:
        for pub, msg in zip(self.step_pubs, msgs, strict=True):
            pub.publish(msg)
        self.last_pub_wall = time.monotonic()

    def _flush(self) -> None:
        """Before exiting: let every reliable subscriber acknowledge the last messages, so that
        a recorder gets the final step too."""
        late = wait_acked((*self.step_pubs, self.pub_status), FLUSH_TIMEOUT)  # /clock too: it leaves after the samples
        if late:
            self.get_logger().warn(f'{", ".join(late)}: the last messages were not all acknowledged within '
                                   f'{FLUSH_TIMEOUT:g} s')

    def status(self) -> dict:
        """The run's fault counters and figures (the `simulator/status` JSON)."""
        return run_status(self.mode, self.k, self.period, self.t_process, self.wall_stepping,
                          faults=self.faults, failsafe_commands=self.failsafe_commands,
                          failsafe_steps=self.failsafe_steps, fault_timeouts=self.fault_timeouts,
                          watchdog_steps=self.watchdog_fired, rejected_commands=self.rejected)

    def _status(self, final: bool = False) -> None:
        """Publish simulator/status when a fault counter changed (and at the end)."""
        seen = (self.faults, self.failsafe_commands, self.failsafe_steps, self.watchdog_fired)
        if seen == self.status_seen and not final:
            return
        self.status_seen = seen
        st = self.status()
        st['final'] = final
        self.pub_status.publish(String(data=json.dumps(st)))

    def _publish_step(self) -> None:
        """Build (sampling the sensor noise once) and publish the messages of step k: the
        pressure and IMU samples first, the rest built and sent while the controller steps
        (the ground truth next: a lockstep disturbance injector answers it)."""
        t_ns = self.k * self.period_ns
        x = self.x
        f_sp = specific_force(self.plant, x, plant_dynamics(0.0, x, self.plant, self.tau_total, self.current))
        imu = imu_reading(x, f_sp, self.noise, self.rng, self.heading_sd)
        pressure = pressure_reading(x[2], self.plant.rho, self.plant.gravity, self.noise.pressure, self.rng)
        pressure, imu = self.hardware.readings(pressure, imu, self.rng, self.k)  # the profile's sensor stages
        p, m = self.step_bytes.sensors(t_ns, pressure, imu)
        self.pub_pressure.publish(p)
        self.pub_imu.publish(m)
        self.step_msgs = (p, m, *self.step_bytes.others(t_ns, x, self.thrust))
        for pub, msg in zip(self.step_pubs[2:], self.step_msgs[2:], strict=True):
            pub.publish(msg)
        self.step_wall = self.last_pub_wall = time.monotonic()
        if self.visual_every and self.k % self.visual_every == 0:
            self.view.publish(self.x[P], self.x[Q], self.thrust, t_ns)
        if self.k % 100 == 0:
            self._report()

    def _report(self) -> None:
        self.pub_diag.publish(simulator_diagnostics(self.nominal.name, self.k * self.period, self.k * self.period_ns,
            self.status(), self.rejected, self.faults, self.exit_code, self.in_fault))

def main(args=None) -> int:
    return run_node(SimulatorNode, args, dds_profile='simulator')  # heartbeats every 0.2 s: a short flush


if __name__ == '__main__':
    exit_node(main())
