"""The controller node's input handling, driven in this process (rclpy, no other process):
the cost of rejecting a bad sample, no numpy warning for any value, the newest complete pair
wins over older ones (counted stale), a late pair pauses adaptation, and the failsafe wrench
is marked. Exact, independent of the machine's speed (the cost is printed, not asserted).

Domain 88 (nothing is published to other processes; the domain only isolates discovery).
"""
from __future__ import annotations

import time
import warnings

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from harness import use_domain
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import FluidPressure, Imu, JointState

from auv_control.model.dynamics_kernels import P_ATM
from auv_control.model.vehicle import load_vehicle
from auv_control.nodes.common import ns_to_stamp
from auv_control.nodes.convert import reference_window

LEONARD = load_vehicle('leonard')
MS = 1_000_000  # ns


class _Capture:
    """A publisher's stand-in: the messages it was given (bytes deserialized as ``msg_type``)."""

    def __init__(self, msg_type=None) -> None:
        self.msgs: list = []
        self.msg_type = msg_type

    def publish(self, msg) -> None:
        self.msgs.append(deserialize_message(msg, self.msg_type) if isinstance(msg, bytes) else msg)


@pytest.fixture
def node():
    import rclpy

    from auv_control.nodes.controller import ControllerNode
    use_domain(88)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    n = ControllerNode(context=ctx, parameter_overrides=[Parameter('use_sim_time', value=True)])
    n.pub_wrench, n.pub_internals = _Capture(WrenchStamped), _Capture(JointState)
    k = 6001
    eta = np.zeros((k, 6))
    eta[:, 2] = 0.5
    n._on_reference(serialize_message(reference_window(0, 10 * MS, eta, np.zeros((k, 6)), np.zeros((k, 6)))))  # raw
    try:
        yield n
    finally:
        n.destroy_node()
        rclpy.try_shutdown(context=ctx)


def _pressure(t_ns: int, depth: float = 0.4, value: float | None = None) -> bytes:
    """A pressure sample's bytes, as the node's subscription takes them."""
    m = FluidPressure(fluid_pressure=P_ATM + LEONARD.rho * LEONARD.gravity * depth if value is None else value)
    m.header.stamp = ns_to_stamp(t_ns)
    return serialize_message(m)


def _imu(t_ns: int, q=(1.0, 0.0, 0.0, 0.0), f=(0.0, 0.0, -9.81)) -> bytes:
    """An IMU sample's bytes, as the node's subscription takes them."""
    m = Imu()
    m.header.stamp = ns_to_stamp(t_ns)
    m.orientation.w, m.orientation.x, m.orientation.y, m.orientation.z = (float(v) for v in q)
    m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = (float(v) for v in f)
    return serialize_message(m)


def _k1z(msg) -> float:
    return dict(zip(msg.name, msg.position, strict=True))['k1.z']


def test_rejecting_bad_samples_is_cheap_counted_and_raises_no_numpy_warning(node):
    node._on_pressure(_pressure(0))
    node._on_imu(_imu(0))
    assert len(node.pub_wrench.msgs) == 1
    imu, pressure = node._on_imu, node._on_pressure
    bad = [(imu, _imu(10 * MS, q=(1e200, 1e200, 0, 0))), (imu, _imu(10 * MS, q=(float('nan'), 0, 0, 0))),
           (imu, _imu(10 * MS, f=(0, 0, 1e300))), (imu, _imu(10 * MS, q=(1e-300, 0, 0, 0))),
           (pressure, _pressure(10 * MS, value=1e308)), (pressure, _pressure(10 * MS, value=float('-inf'))),
           (pressure, _pressure(0)), (imu, _imu(10 * MS)[:40]), (pressure, b'\x00\x01\x00\x00' + bytes(8))]
    n = 20_000
    with warnings.catch_warnings():
        warnings.simplefilter('error')  # a numpy RuntimeWarning would fail the test
        t0 = time.perf_counter()
        for i in range(n):
            take, data = bad[i % len(bad)]  # the last two: cut short, and not a message at all
            take(data)
        cost = (time.perf_counter() - t0) / n
    print(f'\n  controller node: {cost * 1e6:.1f} us per rejected sample (callback incl. queue drain; '
          f'message construction excluded), {n} samples')
    c = node.counts
    assert c['non_finite'] + c['quaternion'] + c['depth'] + c['range'] + c['duplicate'] + c['malformed'] == n
    assert c['quaternion'] > 0 and c['range'] > 0 and c['depth'] > 0 and c['non_finite'] > 0 and c['malformed'] > 0
    assert len(node.pub_wrench.msgs) == 1 and node.sup.entries == 0  # nothing answered, no failsafe
    node._on_pressure(_pressure(10 * MS))
    node._on_imu(_imu(10 * MS))
    assert len(node.pub_wrench.msgs) == 2  # good samples go on through the flood


def test_the_newest_complete_pair_is_controlled_and_older_ones_are_dropped_as_stale(node):
    node._on_pressure(_pressure(0))
    node._on_imu(_imu(0))
    for t in (10, 20, 30):  # three pairs queued before the node gets to them
        node._take_pressure(_pressure(t * MS))
        node._take_imu(_imu(t * MS))
    node._after_input()
    stamps = [m.header.stamp.nanosec for m in node.pub_wrench.msgs]
    assert stamps == [0, 30 * MS]
    assert node.counts['stale_dropped'] == 2 and node.counts['late_steps'] == 0


def test_a_sample_older_than_two_periods_is_answered_with_adaptation_paused(node):
    for t in (0, 10, 20):
        node._on_pressure(_pressure(t * MS, depth=0.2))
        node._on_imu(_imu(t * MS))
    k1_on_time = [_k1z(m) for m in node.pub_internals.msgs]
    assert k1_on_time[2] != k1_on_time[1]  # adapting (|sigma| > mu: depth error 0.3 m)
    node._take_pressure(_pressure(30 * MS, depth=0.2))
    node._take_pressure(_pressure(60 * MS, depth=0.2))  # the newest sample: t = 30 ms is 30 ms late
    node._take_imu(_imu(30 * MS))
    node._after_input()
    node._on_imu(_imu(60 * MS))
    node._on_pressure(_pressure(70 * MS, depth=0.2))
    node._on_imu(_imu(70 * MS))
    k1 = [_k1z(m) for m in node.pub_internals.msgs]
    stamps = [m.header.stamp.nanosec // MS for m in node.pub_wrench.msgs]
    assert stamps == [0, 10, 20, 30, 60, 70]
    assert node.counts['late_steps'] == 1
    # internals report k1 entering the step: the late step (30) leaves it for the next one (60)
    assert k1[4] == k1[3]
    assert k1[5] != k1[4]  # on time again: adapting again


def test_a_failsafe_wrench_is_marked_and_a_control_wrench_is_not(node):
    node._on_pressure(_pressure(0))
    node._on_imu(_imu(0))
    node._publish_failsafe(10 * MS)
    frames = [m.header.frame_id for m in node.pub_wrench.msgs]
    assert frames == ['base_link_fsd', 'failsafe']


def test_without_a_reference_covering_the_sample_the_status_is_warn(node):
    from diagnostic_msgs.msg import DiagnosticStatus
    node.pub_diag = _Capture()
    node._on_pressure(_pressure(0))
    node._on_imu(_imu(0))
    node._diagnostics(0, time.monotonic())
    assert node.pub_diag.msgs[-1].status[0].level == DiagnosticStatus.OK
    from auv_control.guidance.reference_window import ReferenceWindows
    node.windows = ReferenceWindows()  # the reference is gone (e.g. no trajectory node)
    node._on_pressure(_pressure(10 * MS))
    node._on_imu(_imu(10 * MS))
    node._diagnostics(10 * MS, time.monotonic())
    st = node.pub_diag.msgs[-1].status[0]
    kv = {v.key: v.value for v in st.values}
    assert st.level == DiagnosticStatus.WARN and 'no reference' in st.message and kv['waiting_reference'] == 'true'
    assert len(node.pub_wrench.msgs) == 1  # the sample waits for a window
