"""The simulator's messages built from plain values: sensor samples and its diagnostics."""
from __future__ import annotations

import os
import time
from collections.abc import Sequence

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, Imu

from auv_control.nodes.cdr import Template
from auv_control.nodes.common import ns_to_stamp
from auv_control.nodes.convert import BODY_FRAME, WORLD_FRAME, array_to_quat_msg, joint_state, to_vector3
from auv_sim.plant.plant import NU, P, Q
from auv_sim.plant.sensors import ImuReading, SensorNoise


def process_start() -> float:
    """time.monotonic() of this process's start (Linux /proc), else of this call."""
    now = time.monotonic()
    try:
        with open('/proc/self/stat') as f:
            start_ticks = int(f.read().rsplit(')', 1)[1].split()[19])
        with open('/proc/uptime') as f:
            uptime = float(f.read().split()[0])
        return now - max(0.0, uptime - start_ticks / os.sysconf('SC_CLK_TCK'))
    except (OSError, ValueError, IndexError):
        return now


def run_status(mode: str, k: int, period: float, t_process: float, wall_stepping: float | None,
               faults: int, **counters: int) -> dict:
    """The `simulator/status` JSON of step k: the fault counters, reproducibility, the stepping
    real-time factor (the steps after step 0, which includes the start-up) and the start-up."""
    now = time.monotonic()
    start = wall_stepping if wall_stepping is not None else now
    stepping_wall = now - start
    stepped = max(k - 1, 0) * period
    return {'reproducible': mode == 'lockstep' and faults == 0, 'mode': mode, 'faults': faults,
            'failsafe_commands': counters['failsafe_commands'], 'failsafe_steps': counters['failsafe_steps'],
            'fault_timeouts': counters['fault_timeouts'], 'watchdog_steps': counters['watchdog_steps'],
            'rejected_commands': counters['rejected_commands'], 'steps': k, 't': round(k * period, 9),
            'stepping_rtf': round(stepped / stepping_wall, 4) if stepping_wall > 0 else 0.0,
            'stepping_wall_s': round(stepping_wall, 3),
            'startup_s': round(start - t_process, 3) if wall_stepping is not None else -1.0}


def finished_line(st: dict) -> str:
    """The log line of a finished run, from its `run_status`."""
    return (f'finished: {st["steps"]} steps, {st["t"]:.2f} s sim, start-up {st["startup_s"]:.2f} s, '
            f'stepping {st["stepping_wall_s"]:.2f} s wall (real-time factor {st["stepping_rtf"]:.2f}), '
            f'watchdog fired {st["watchdog_steps"]} times, {st["fault_timeouts"]} fault timeouts, '
            f'{st["failsafe_commands"]} failsafe commands ({st["failsafe_steps"]} applied), '
            f'{st["rejected_commands"]} commands rejected; '
            + ('reproducible' if st['reproducible'] else f'NOT reproducible ({st["faults"]} faults)'))


def sensor_messages(stamp: Time, pressure: float, imu: ImuReading, noise: SensorNoise,
                    heading: float | None = None) -> tuple[FluidPressure, Imu]:
    """Pressure and IMU samples (with their noise variances; yaw std `heading`, None: the
    roll and pitch one)."""
    p = FluidPressure()
    p.header.stamp, p.header.frame_id = stamp, BODY_FRAME
    p.fluid_pressure = pressure
    p.variance = noise.pressure ** 2
    m = Imu()
    m.header.stamp, m.header.frame_id = stamp, BODY_FRAME
    array_to_quat_msg(imu.orientation, m.orientation)
    m.angular_velocity = to_vector3(imu.angular_velocity)
    m.linear_acceleration = to_vector3(imu.linear_acceleration)
    m.orientation_covariance[0::4] = [noise.attitude ** 2] * 2 + [(noise.attitude if heading is None else heading) ** 2]
    m.angular_velocity_covariance[0::4] = [noise.gyro ** 2] * 3
    m.linear_acceleration_covariance[0::4] = [noise.accel ** 2] * 3
    return p, m


def ground_truth(stamp: Time, x: np.ndarray) -> Odometry:
    """The ground truth of state x."""
    o = Odometry()
    o.header.stamp, o.header.frame_id, o.child_frame_id = stamp, WORLD_FRAME, BODY_FRAME
    o.pose.pose.position.x, o.pose.pose.position.y, o.pose.pose.position.z = (float(v) for v in x[P])
    array_to_quat_msg(x[Q], o.pose.pose.orientation)
    o.twist.twist.linear = to_vector3(x[NU][:3])
    o.twist.twist.angular = to_vector3(x[NU][3:])
    return o


class StepBytes:
    """The CDR bytes of a step's messages (`auv_control.nodes.cdr`): those of `sensor_messages`,
    `ground_truth`, its Clock and the thrusters' JointState, without rclpy's message objects."""

    def __init__(self, noise: SensorNoise, heading: float | None, thrusters: Sequence[str]) -> None:
        zero = ns_to_stamp(0)
        p, m = sensor_messages(zero, 0.0, ImuReading(np.array([1.0, 0, 0, 0]), np.zeros(3), np.zeros(3)), noise,
                               heading)
        self._pressure = Template(p, ('fluid_pressure',))
        self._imu = Template(m, ('orientation', 'angular_velocity', 'linear_acceleration'))
        self._truth = Template(ground_truth(zero, np.zeros(13)), ('pose.pose', 'twist.twist'))
        self._clock = Template(Clock())
        self._thrust = Template(joint_state(thrusters, 0, effort=np.zeros(len(thrusters))), ('effort',))
        self._imu_values, self._truth_values = np.empty(10), np.empty(13)

    def sensors(self, t_ns: int, pressure: float, imu: ImuReading) -> tuple[bytes, bytes]:
        """The pressure and IMU samples of `sensor_messages`."""
        v, q = self._imu_values, imu.orientation
        v[0:3], v[3] = q[1:], q[0]  # the message's x y z w
        v[4:7], v[7:10] = imu.angular_velocity, imu.linear_acceleration
        return self._pressure.pack(t_ns, (pressure,)), self._imu.pack(t_ns, v)

    def others(self, t_ns: int, x: np.ndarray, thrust: np.ndarray) -> tuple[bytes, bytes, bytes]:
        """The ground truth of state x, the Clock and the thrusters' state (effort = thrust)."""
        v = self._truth_values
        v[0:3], v[3:6], v[6], v[7:13] = x[P], x[Q][1:], x[Q][0], x[NU]
        return self._truth.pack(t_ns, v), self._clock.pack(t_ns), self._thrust.pack(t_ns, thrust)


def simulator_diagnostics(hardware_id: str, t: float, t_ns: int, figures: dict, rejected: int, faults: int,
                          exit_code: int, in_fault: bool) -> DiagnosticArray:
    """The simulator's diagnostic status: its fault counters and the run's figures."""
    level, text = DiagnosticStatus.OK, 'ok'
    if rejected:
        level, text = DiagnosticStatus.WARN, 'commands rejected'
    if faults:
        level, text = DiagnosticStatus.WARN, f'{faults} faults: run not reproducible'
    if exit_code:
        level, text = DiagnosticStatus.ERROR, 'plant state diverged: stopped'
    st = DiagnosticStatus(name='simulator', hardware_id=hardware_id, level=level, message=text)
    st.values = [KeyValue(key='t', value=f'{t:.3f}'),
                 KeyValue(key='watchdog_fired', value=str(figures['watchdog_steps'])),
                 KeyValue(key='rejected_commands', value=str(rejected)),
                 KeyValue(key='in_fault', value=str(in_fault).lower())]
    st.values += [KeyValue(key=k, value=str(v).lower() if isinstance(v, bool) else str(v))
                  for k, v in figures.items() if k not in ('t', 'watchdog_steps', 'rejected_commands')]
    d = DiagnosticArray()
    d.header.stamp = ns_to_stamp(t_ns)
    d.status = [st]
    return d
