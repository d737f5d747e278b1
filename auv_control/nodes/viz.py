"""Visualisation messages (TF, robot description, thrust arrows, the path ahead) and their
publishers. The geometry is ROS-free (auv_control.model.frames, .urdf, .visual); this module only
fills messages.

`tf2_msgs` is not part of common_interfaces and PyPI has no wheel of it, so /tf and
/tf_static are published only where it is importable (a ROS install, the colcon path); the
viewer then forwards them, and otherwise builds the same transforms from
`odometry/ground_truth` (docs/visualisation.md).
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
from geometry_msgs.msg import Point, PoseStamped, TransformStamped
from nav_msgs.msg import Path
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import ColorRGBA, String
from visualization_msgs.msg import Marker, MarkerArray

from auv_control.model.frames import (
    BASE_LINK_FSD,
    ODOM_NED,
    Transform,
    odom_to_base_link,
    quats_from_euler,
    static_transforms,
)
from auv_control.model.urdf import robot_description
from auv_control.model.vehicle import VehicleParams
from auv_control.nodes.common import QOS_DATA, QOS_LATCHED, ns_to_stamp
from auv_control.nodes.convert import array_to_quat_msg, to_vector3
from auv_control.nodes.visual import thrust_arrows

try:
    from tf2_msgs.msg import TFMessage
except ImportError:  # a pip-only venv: no tf2_msgs (see the module docstring)
    TFMessage = None

THRUST_MARKERS = 'thrusters/markers'  # visualization_msgs/MarkerArray, one arrow per thruster
# tf2_ros's broadcasters: /tf reliable volatile depth 100, /tf_static latched depth 1
QOS_TF = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                    durability=DurabilityPolicy.VOLATILE)
QOS_TF_STATIC = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)
PUSH = ColorRGBA(r=0.1, g=0.8, b=0.2, a=1.0)   # thrust >= 0
PULL = ColorRGBA(r=0.9, g=0.2, b=0.1, a=1.0)   # thrust < 0


def transform_stamped(tf: Transform, stamp_ns: int) -> TransformStamped:
    msg = TransformStamped()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.header.frame_id, msg.child_frame_id = tf.parent, tf.child
    msg.transform.translation = to_vector3(tf.translation)
    array_to_quat_msg(tf.rotation, msg.transform.rotation)
    return msg


class ThrustMarkers:
    """One ARROW marker per thruster (namespace `thrust`, id = thruster index) in base_link_fsd.

    The message is built once and updated in place (points, colour, stamp): building rclpy
    Marker messages costs about 0.1 ms each, the update a tenth of that."""

    def __init__(self, n: int) -> None:
        self.msg = MarkerArray()
        for i in range(n):
            m = Marker()
            m.header.frame_id = BASE_LINK_FSD
            m.ns, m.id, m.type, m.action = 'thrust', i, Marker.ARROW, Marker.ADD
            m.points = [Point(), Point()]
            m.pose.orientation.w = 1.0
            m.scale.x, m.scale.y, m.scale.z = 0.015, 0.03, 0.04  # shaft and head diameter, head length (m)
            m.frame_locked = True
            self.msg.markers.append(m)

    def __call__(self, arrows: np.ndarray, thrust: np.ndarray, stamp_ns: int) -> MarkerArray:
        stamp = ns_to_stamp(stamp_ns)
        for m, (a, b), u in zip(self.msg.markers, arrows, thrust, strict=True):
            m.header.stamp = stamp
            p, q = m.points
            p.x, p.y, p.z = float(a[0]), float(a[1]), float(a[2])
            q.x, q.y, q.z = float(b[0]), float(b[1]), float(b[2])
            m.color = PUSH if u >= 0 else PULL
        return self.msg


class PathMessage:
    """nav_msgs/Path in odom_ned, one pose per row of eta (x y z and the quaternion of phi
    theta psi); the poses are reused from one call to the next (see ThrustMarkers)."""

    def __init__(self) -> None:
        self.msg = Path()
        self.msg.header.frame_id = ODOM_NED

    def __call__(self, times_ns: np.ndarray, eta: np.ndarray, stamp_ns: int) -> Path:
        poses = self.msg.poses
        if len(poses) != len(times_ns):
            poses = [PoseStamped() for _ in range(len(times_ns))]
            for p in poses:
                p.header.frame_id = ODOM_NED
        quats = quats_from_euler(eta[:, 3:])
        for p, t, e, q in zip(poses, times_ns, eta.tolist(), quats.tolist(), strict=True):
            p.header.stamp = ns_to_stamp(int(t))
            pos, o = p.pose.position, p.pose.orientation
            pos.x, pos.y, pos.z = e[0], e[1], e[2]
            o.w, o.x, o.y, o.z = q
        self.msg.poses = poses
        self.msg.header.stamp = ns_to_stamp(stamp_ns)
        return self.msg


class TfOutput:
    """/tf and /tf_static publishers of a node, where tf2_msgs is importable (else inert)."""

    def __init__(self, node) -> None:
        self.available = TFMessage is not None
        if self.available:
            self._tf = node.create_publisher(TFMessage, '/tf', QOS_TF)
            self._static = node.create_publisher(TFMessage, '/tf_static', QOS_TF_STATIC)

    def publish_static(self, transforms: Sequence[Transform], stamp_ns: int = 0) -> None:
        if self.available:
            self._static.publish(TFMessage(transforms=[transform_stamped(t, stamp_ns) for t in transforms]))

    def publish(self, transforms: Sequence[Transform], stamp_ns: int) -> None:
        if self.available:
            self._tf.publish(TFMessage(transforms=[transform_stamped(t, stamp_ns) for t in transforms]))


class VehicleView:
    """A simulated vehicle's visual outputs (docs/visualisation.md): at start the static frames
    and the robot description (latched, as robot_state_publisher does), then the ground-truth
    pose on /tf and the thrust arrows on THRUST_MARKERS."""

    def __init__(self, node, vehicle: VehicleParams) -> None:
        self.thrusters = vehicle.thrusters
        self.tf = TfOutput(node)
        self.tf.publish_static(static_transforms())
        self.pub_markers = node.create_publisher(MarkerArray, THRUST_MARKERS, QOS_DATA)
        self.markers = ThrustMarkers(self.thrusters.n)
        self.pub_description = node.create_publisher(String, 'robot_description', QOS_LATCHED)
        self.pub_description.publish(String(data=robot_description(vehicle)))

    def publish(self, p: np.ndarray, q: np.ndarray, thrust: np.ndarray, stamp_ns: int) -> None:
        """The pose (position p in odom_ned, quaternion q body -> NED) and the thrusts at stamp_ns."""
        th = self.thrusters
        self.tf.publish([odom_to_base_link(p, q)], stamp_ns)
        self.pub_markers.publish(self.markers(thrust_arrows(th.positions, th.directions, thrust), thrust, stamp_ns))
