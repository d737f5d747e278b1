"""Message <-> array conversions (the only place that knows message layouts)."""
from __future__ import annotations

from typing import Sequence

import numpy as np
from geometry_msgs.msg import Vector3, Wrench, WrenchStamped
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import MultiDOFJointTrajectory

from auv_control.model.kinematics import euler_from_quat, quat_from_euler
from auv_control.nodes.common import ns_to_stamp, stamp_to_ns

BODY_FRAME = 'base_link_fsd'
WORLD_FRAME = 'odom_ned'


def quat_msg_to_array(q) -> np.ndarray:
    """geometry_msgs/Quaternion (x y z w) -> [w x y z]."""
    return np.array([q.w, q.x, q.y, q.z])


def array_to_quat_msg(q: np.ndarray, msg) -> None:
    """[w x y z] -> fill geometry_msgs/Quaternion."""
    msg.w, msg.x, msg.y, msg.z = (float(v) for v in q)


def vec3(msg) -> np.ndarray:
    return np.array([msg.x, msg.y, msg.z])


def to_vector3(a) -> Vector3:
    return Vector3(x=float(a[0]), y=float(a[1]), z=float(a[2]))


def wrench_to_array(w: Wrench) -> np.ndarray:
    return np.concatenate([vec3(w.force), vec3(w.torque)])


def wrench_stamped(tau: np.ndarray, stamp_ns: int, frame: str = BODY_FRAME) -> WrenchStamped:
    msg = WrenchStamped()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.header.frame_id = frame
    msg.wrench.force = to_vector3(tau[:3])
    msg.wrench.torque = to_vector3(tau[3:])
    return msg


def joint_state(names: Sequence[str], stamp_ns: int, *, position=None, effort=None, frame: str = '') -> JointState:
    msg = JointState()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.header.frame_id = frame
    msg.name = list(names)
    if position is not None:
        msg.position = [float(v) for v in position]
    if effort is not None:
        msg.effort = [float(v) for v in effort]
    return msg


def reference_window(t0_ns: int, period_ns: int, eta: np.ndarray, eta_dot: np.ndarray,
                     eta_ddot: np.ndarray) -> MultiDOFJointTrajectory:
    """A reference window: rows of (N, 6) eta, eta_dot, eta_ddot at t0 + i period."""
    from builtin_interfaces.msg import Duration
    from geometry_msgs.msg import Transform, Twist
    from trajectory_msgs.msg import MultiDOFJointTrajectoryPoint
    msg = MultiDOFJointTrajectory()
    msg.header.stamp = ns_to_stamp(t0_ns)
    msg.header.frame_id = WORLD_FRAME
    msg.joint_names = [BODY_FRAME]
    for i in range(len(eta)):
        tr = Transform()
        tr.translation = to_vector3(eta[i, :3])
        array_to_quat_msg(quat_from_euler(*eta[i, 3:]), tr.rotation)
        pt = MultiDOFJointTrajectoryPoint()
        pt.transforms = [tr]
        pt.velocities = [Twist(linear=to_vector3(eta_dot[i, :3]), angular=to_vector3(eta_dot[i, 3:]))]
        pt.accelerations = [Twist(linear=to_vector3(eta_ddot[i, :3]), angular=to_vector3(eta_ddot[i, 3:]))]
        ns = i * period_ns
        pt.time_from_start = Duration(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
        msg.points.append(pt)
    return msg


def window_to_arrays(msg: MultiDOFJointTrajectory) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Inverse of reference_window: times (N,) int ns and (N, 6) eta, eta_dot, eta_ddot."""
    t0 = stamp_to_ns(msg.header.stamp)
    n = len(msg.points)
    times = np.empty(n, dtype=np.int64)
    eta, eta_dot, eta_ddot = np.empty((n, 6)), np.empty((n, 6)), np.empty((n, 6))
    for i, pt in enumerate(msg.points):
        times[i] = t0 + pt.time_from_start.sec * 1_000_000_000 + pt.time_from_start.nanosec
        tr = pt.transforms[0]
        eta[i, :3] = vec3(tr.translation)
        eta[i, 3:] = euler_from_quat(quat_msg_to_array(tr.rotation))
        eta_dot[i] = np.concatenate([vec3(pt.velocities[0].linear), vec3(pt.velocities[0].angular)])
        eta_ddot[i] = np.concatenate([vec3(pt.accelerations[0].linear), vec3(pt.accelerations[0].angular)])
    return times, eta, eta_dot, eta_ddot
