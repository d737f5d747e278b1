"""The viewer's ROS-free part and the visual geometry: schemas, stamps, TF from odometry, arrows."""
import numpy as np
import pytest
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message

from auv_control.model.frames import odom_to_base_link
from auv_control.model.kinematics import quat_from_euler
from auv_control.nodes.viewer_core import (
    TF_TYPE,
    VIEW_TOPICS,
    has_leading_stamp,
    leading_stamp_ns,
    ros2msg_schema,
    tf_from_odometry,
    tf_static_cdr,
)
from auv_control.nodes.visual import path_times, thrust_arrows


def _decode(msgtype: str, data: bytes):
    schema = Schema(id=1, name=msgtype, encoding='ros2msg', data=ros2msg_schema(msgtype))
    return DecoderFactory().decoder_for('cdr', schema)(data)


def test_every_served_type_has_a_schema_that_names_its_dependencies():
    for msgtype in set(VIEW_TOPICS.values()):
        assert ros2msg_schema(msgtype)
    odom = ros2msg_schema('nav_msgs/msg/Odometry').decode()
    assert odom.startswith('std_msgs/Header header')
    assert 'MSG: geometry_msgs/PoseWithCovariance' in odom
    with pytest.raises(KeyError, match='not a ROS 2 Jazzy message type'):
        ros2msg_schema('auv_msgs/msg/Nothing')


def test_stamps_are_read_from_headers_and_clocks_only():
    assert has_leading_stamp('nav_msgs/msg/Odometry') and has_leading_stamp('rosgraph_msgs/msg/Clock')
    assert not has_leading_stamp('std_msgs/msg/String') and not has_leading_stamp(TF_TYPE)
    o = Odometry()
    o.header.stamp.sec, o.header.stamp.nanosec = 12, 340_000_000
    assert leading_stamp_ns(serialize_message(o)) == 12_340_000_000


def test_tf_from_rclpy_odometry_bytes_is_the_frames_transform():
    o = Odometry()
    o.header.stamp.sec, o.header.stamp.nanosec = 3, 250_000_000
    o.pose.pose.position.x, o.pose.pose.position.y, o.pose.pose.position.z = 1.5, -2.0, 4.25
    q = quat_from_euler(0.1, -0.2, 2.5)
    o.pose.pose.orientation.w, o.pose.pose.orientation.x, o.pose.pose.orientation.y, o.pose.pose.orientation.z = q
    t_ns, data = tf_from_odometry(serialize_message(o))
    assert t_ns == 3_250_000_000
    (ts,) = _decode(TF_TYPE, data).transforms
    want = odom_to_base_link(np.array([1.5, -2.0, 4.25]), q)
    assert (ts.header.frame_id, ts.child_frame_id) == ('odom', 'base_link')
    assert (ts.header.stamp.sec, ts.header.stamp.nanosec) == (3, 250_000_000)
    tr, r = ts.transform.translation, ts.transform.rotation
    assert np.allclose([tr.x, tr.y, tr.z], want.translation, atol=1e-12)
    assert np.allclose([r.w, r.x, r.y, r.z], want.rotation, atol=1e-12)
    static = _decode(TF_TYPE, tf_static_cdr()).transforms
    assert [(t.header.frame_id, t.child_frame_id) for t in static] == [('odom', 'odom_ned'),
                                                                         ('base_link', 'base_link_fsd')]


def test_thrust_arrows_point_along_the_force_on_the_vehicle():
    pos = np.array([[0.1, 0.2, 0.0], [-0.1, 0.0, 0.05]])
    d = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    a = thrust_arrows(pos, d, np.array([10.0, -20.0]), scale=0.01)
    assert np.allclose(a[:, 0], pos)
    assert np.allclose(a[0, 1], [0.2, 0.2, 0.0]) and np.allclose(a[1, 1], [-0.1, 0.0, -0.15])
    with pytest.raises(ValueError, match='shape'):
        thrust_arrows(pos, d, np.zeros(3))


def test_path_times_cover_the_horizon_on_the_step_grid():
    t = path_times(1_000_000_000, 2_000_000_000, 100_000_000)
    assert t[0] == 1_000_000_000 and t[-1] == 3_000_000_000 and len(t) == 21 and t.dtype == np.int64
    with pytest.raises(ValueError):
        path_times(0, 1, 0)


def test_vectorised_quaternions_equal_the_kinematics_ones():
    from auv_control.model.frames import quats_from_euler
    rng = np.random.default_rng(3)
    angles = rng.uniform([-3.1, -1.5, -3.1], [3.1, 1.5, 3.1], size=(50, 3))
    want = np.array([quat_from_euler(*a) for a in angles])
    assert np.max(np.abs(quats_from_euler(angles) - want)) < 1e-12


def test_reused_path_and_marker_messages_carry_each_calls_values():
    from auv_control.nodes.viz import PathMessage, ThrustMarkers
    make_path = PathMessage()
    for shift in (0.0, 1.0):
        t = path_times(0, 1_000_000_000, 500_000_000)
        eta = np.array([[shift + i, 0.0, 2.0, 0.0, 0.0, 0.5 * i] for i in range(3)])
        msg = make_path(t, eta, 7)
        assert msg.header.frame_id == 'odom_ned' and msg.header.stamp.nanosec == 7
        assert [p.pose.position.x for p in msg.poses] == [shift, shift + 1, shift + 2]
        assert [p.header.stamp.nanosec for p in msg.poses] == [0, 500_000_000, 0]
        q = msg.poses[2].pose.orientation
        assert np.allclose([q.w, q.x, q.y, q.z], quat_from_euler(0.0, 0.0, 1.0))
    markers = ThrustMarkers(2)
    pos, d = np.zeros((2, 3)), np.eye(3)[:2]
    for u in (np.array([5.0, -5.0]), np.array([-1.0, 2.0])):
        msg = markers(thrust_arrows(pos, d, u), u, 11)
        assert [m.points[1].x for m in msg.markers] == [0.01 * u[0], 0.0]
        assert [m.points[1].y for m in msg.markers] == [0.0, 0.01 * u[1]]
        assert [m.color.r > m.color.g for m in msg.markers] == list(u < 0)  # red pulls, green pushes
        assert {m.header.frame_id for m in msg.markers} == {'base_link_fsd'}
