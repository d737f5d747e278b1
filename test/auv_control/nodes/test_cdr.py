"""auv_control.nodes.cdr: the loop's messages written as bytes are the messages the nodes built
as rclpy objects before (rclpy deserializes them to equal messages), in canonical CDR (rosbags,
an independent implementation, writes the same bytes: zero padding, the same length); the
readers give the fields of any such message bit for bit, whatever the frame's length does to
the alignment; other bytes go through rclpy's deserialization, and malformed ones give None."""
from __future__ import annotations

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, Imu

from auv_control.nodes.cdr import (
    Template,
    clock_from,
    fluid_pressure_from,
    imu_from,
    joint_state_from,
    read_fluid_pressure,
    read_imu,
    read_joint_state,
    read_wrench,
    wrench_from,
)
from auv_control.nodes.common import ns_to_stamp
from auv_control.nodes.convert import joint_state, wrench_stamped
from auv_sim.nodes.sim_messages import StepBytes, ground_truth, sensor_messages
from auv_sim.plant.sensors import ImuReading, SensorNoise

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
RNG = np.random.default_rng(7)
FRAMES = ['', 'a', 'ab', 'abc', 'abcd', 'base_link_fsd', 'failsafe']  # every alignment of what follows
STAMPS = [0, 1, 999_999_999, 1_000_000_000, 123_456_789_012]


def _canonical(data: bytes, msg_type: type) -> bytes:
    """rosbags' bytes for the message in ``data``: zero padding, nothing after the last field."""
    name = f'{msg_type.__module__.split(".")[0]}/msg/{msg_type.__name__}'
    return bytes(TYPESTORE.serialize_cdr(TYPESTORE.deserialize_cdr(data, name), name))


def _is(data: bytes, want) -> None:
    assert deserialize_message(data, type(want)) == want
    assert data == _canonical(data, type(want))


@pytest.mark.parametrize('t_ns', STAMPS)
def test_the_simulators_step_bytes_are_the_messages_it_built(t_ns):
    noise = SensorNoise(pressure=3.0, attitude=0.01, gyro=0.002, accel=0.05)
    names = ('t0', 'thr_1', 'thruster_two')
    step = StepBytes(noise, 0.05, names)
    q = RNG.normal(size=4)
    imu = ImuReading(q / np.linalg.norm(q), RNG.normal(size=3), RNG.normal(size=3))
    pressure = float(RNG.uniform(1e5, 2e5))
    x, thrust = RNG.normal(size=13), RNG.normal(size=3)
    p, m = step.sensors(t_ns, pressure, imu)
    want_p, want_m = sensor_messages(ns_to_stamp(t_ns), pressure, imu, noise, 0.05)
    _is(p, want_p)
    _is(m, want_m)
    truth, clock, state = step.others(t_ns, x, thrust)
    _is(truth, ground_truth(ns_to_stamp(t_ns), x))
    _is(clock, Clock(clock=ns_to_stamp(t_ns)))
    _is(state, joint_state(names, t_ns, effort=thrust))


@pytest.mark.parametrize('frame', FRAMES)
def test_a_wrench_and_a_joint_state_template_write_the_message(frame):
    tau, u = RNG.normal(size=6), RNG.normal(size=8)
    _is(Template(wrench_stamped(np.zeros(6), 0, frame=frame), ('wrench',)).pack(5, tau), wrench_stamped(tau, 5, frame))
    names = [f'thruster_{i}' for i in range(8)]
    cmd = Template(joint_state(names, 0, effort=np.zeros(8), frame=frame), ('effort',))
    _is(cmd.pack(7, u), joint_state(names, 7, effort=u, frame=frame))
    inner = Template(joint_state(['e.z', 'sigma.psi'], 0, position=np.zeros(2)), ('position',))
    _is(inner.pack(9, u[:2]), joint_state(['e.z', 'sigma.psi'], 9, position=u[:2]))


def test_a_template_refuses_a_missing_field_and_a_wrong_count():
    with pytest.raises(KeyError, match='no float64 field'):
        Template(WrenchStamped(), ('wrench.thrust',))
    with pytest.raises(ValueError, match='6 values expected'):
        Template(WrenchStamped(), ('wrench',)).pack(0, np.zeros(5))


def _stamped(msg, frame: str, t_ns: int):
    msg.header.frame_id, msg.header.stamp = frame, ns_to_stamp(t_ns)
    return msg


@pytest.mark.parametrize('frame', FRAMES)
@pytest.mark.parametrize('t_ns', STAMPS[::2])
def test_the_readers_give_every_field_bit_for_bit(frame, t_ns):
    v = RNG.normal(size=10)
    v[3] = -0.0  # the sign of a zero survives
    m = _stamped(Imu(), frame, t_ns)
    m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w = v[:4]
    m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = v[4:7]
    m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = v[7:]
    m.orientation_covariance[0] = 3.0
    got = read_imu(_canonical(serialize_message(m), Imu))
    assert got[:2] == (t_ns, frame)
    assert np.array_equal(np.array(got[2]).view(np.int64), v.view(np.int64))
    p = _stamped(FluidPressure(fluid_pressure=float(v[0]), variance=2.0), frame, t_ns)
    assert read_fluid_pressure(_canonical(serialize_message(p), FluidPressure)) == (t_ns, frame, v[0])
    w = wrench_stamped(v[:6], t_ns, frame=frame)
    assert read_wrench(_canonical(serialize_message(w), WrenchStamped)) == (t_ns, frame, tuple(v[:6]))


@pytest.mark.parametrize('names, position, velocity, effort', [
    ([], [], [], []), (['a'], [], [], [1.5]), (['ab', 'abc', 'abcde'], [1.0, 2.0, 3.0], [], [4.0, 5.0, 6.0]),
    (['x'], [1.0], [2.0], [3.0]), ([''], [], [0.5, 0.25], [])])
def test_a_joint_state_reads_back_whatever_its_names_and_sequences(names, position, velocity, effort):
    t = TYPESTORE.types
    for frame in FRAMES[:5]:  # rosbags writes them (rclpy's serialize_message adds bytes after some JointStates)
        m = t['sensor_msgs/msg/JointState'](
            header=t['std_msgs/msg/Header'](stamp=t['builtin_interfaces/msg/Time'](sec=0, nanosec=42), frame_id=frame),
            name=names, **{k: np.array(v, dtype=float) for k, v in
                           (('position', position), ('velocity', velocity), ('effort', effort))})
        data = bytes(TYPESTORE.serialize_cdr(m, 'sensor_msgs/msg/JointState'))
        t_ns, fr, got_names, pos, vel, eff = read_joint_state(data)
        assert (t_ns, fr, list(got_names)) == (42, frame, names)
        for got, want in ((pos, position), (vel, velocity), (eff, effort)):
            assert got.dtype == np.float64 and got.tolist() == want


def test_bytes_the_readers_were_not_written_for_go_through_rclpy_and_malformed_ones_give_none():
    m = joint_state(['a', 'b'], 3, effort=[1.0, 2.0], frame='failsafe')
    data = bytes(serialize_message(m)) + bytes(8)  # trailing bytes: not the reader's layout
    with pytest.raises(ValueError):
        read_joint_state(data)
    t_ns, frame, names, _, _, effort = joint_state_from(data)
    assert (t_ns, frame, names, effort.tolist()) == (3, 'failsafe', ('a', 'b'), [1.0, 2.0])
    imu = bytes(serialize_message(_stamped(Imu(), 'x', 8)))
    for good, take in ((imu, imu_from), (bytes(serialize_message(wrench_stamped(np.ones(6), 1))), wrench_from),
                       (bytes(serialize_message(FluidPressure(fluid_pressure=1.0))), fluid_pressure_from)):
        assert take(good) is not None
        for bad in (good[:20], good[:3], b'', b'\x00\x01\x00\x00' + bytes(8), b'\x00\x01\x00\x00\xff\xff\xff\xff'):
            assert take(bad) is None


@pytest.mark.parametrize('t_ns', STAMPS)
def test_a_clocks_time_reads_back_and_malformed_bytes_give_none(t_ns):
    assert clock_from(Template(Clock()).pack(t_ns)) == t_ns
    assert clock_from(bytes(serialize_message(Clock(clock=ns_to_stamp(t_ns))))) == t_ns
    for bad in (b'', b'\x00\x01\x00\x00', b'\x00\x01\x00\x00' + bytes(3)):
        assert clock_from(bad) is None
