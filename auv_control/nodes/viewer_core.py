"""The viewer's ROS-free part: which topics it serves, their ros2msg schemas, and the TF it
builds from the ground truth where no /tf is published (docs/visualisation.md).

Messages go to Foxglove as the CDR bytes they arrived in, with the ros2msg schema text that
rosbag2 and Foxglove's ROS 2 bridge send (the definition, then each dependency after a line
of '=' and `MSG: pkg/Type`); schemas come from rosbags' ROS 2 Jazzy typestore, which also
holds tf2_msgs, so /tf is served in its own type even where tf2_msgs is not importable.
"""
from __future__ import annotations

import struct
from functools import lru_cache

import numpy as np
from rosbags.typesys import Stores, get_typestore

from auv_control.analysis.bag_format import CONTRACT_TOPICS, LATCHED
from auv_control.model.frames import Transform, odom_to_base_link, static_transforms

TF_TYPE = 'tf2_msgs/msg/TFMessage'
ODOMETRY_TOPIC = 'odometry/ground_truth'

#: topic -> type served by default: the data contract (docs/interfaces.md) but the ROS graph's
#: own topics and the current, plus TF
VIEW_TOPICS: dict[str, str] = {
    **{t: ty for t, ty in CONTRACT_TOPICS.items() if t not in ('/parameter_events', '/rosout', 'disturbance/current')},
    '/tf': TF_TYPE,
    '/tf_static': TF_TYPE,
}
#: published latched (transient local): subscribed so, and re-sent to a client that subscribes late
LATCHED_TOPICS = LATCHED | {'/tf_static'}


@lru_cache(maxsize=1)
def typestore():
    return get_typestore(Stores.ROS2_JAZZY)


def ros2msg_schema(msgtype: str) -> bytes:
    """The ros2msg schema text of 'pkg/msg/Type' (with its dependencies)."""
    ts = typestore()
    if msgtype not in ts.fielddefs:
        raise KeyError(f'{msgtype} is not a ROS 2 Jazzy message type')
    text, _ = ts.generate_msgdef(msgtype, ros_version=2)
    return text.encode()


def schema_name(msgtype: str) -> str:
    """Foxglove's schema name of a ROS 2 type: 'pkg/msg/Type' as rosbag2 writes it."""
    return msgtype


def leading_stamp_ns(data: bytes) -> int:
    """The builtin_interfaces/Time at the start of a CDR payload (a Header's stamp, a Clock)."""
    sec, nsec = struct.unpack_from('<iI' if data[1] == 1 else '>iI', data, 4)
    return sec * 1_000_000_000 + nsec


def has_leading_stamp(msgtype: str) -> bool:
    """True when the type's first field is a std_msgs/Header, or it is a Clock."""
    if msgtype == 'rosgraph_msgs/msg/Clock':
        return True
    fields = typestore().fielddefs[msgtype][1]
    return bool(fields) and fields[0][0] == 'header'


def tf_message_cdr(transforms: list[Transform], stamp_ns: int) -> bytes:
    """tf2_msgs/msg/TFMessage (CDR, little endian) of the transforms, all stamped stamp_ns."""
    ts = typestore()
    Time = ts.types['builtin_interfaces/msg/Time']
    Header = ts.types['std_msgs/msg/Header']
    Vector3 = ts.types['geometry_msgs/msg/Vector3']
    Quaternion = ts.types['geometry_msgs/msg/Quaternion']
    TransformMsg = ts.types['geometry_msgs/msg/Transform']
    TransformStamped = ts.types['geometry_msgs/msg/TransformStamped']
    TFMessage = ts.types[TF_TYPE]
    stamp = Time(sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000)
    out = []
    for t in transforms:
        w, x, y, z = (float(v) for v in t.rotation)
        out.append(TransformStamped(
            header=Header(stamp=stamp, frame_id=t.parent), child_frame_id=t.child,
            transform=TransformMsg(translation=Vector3(*(float(v) for v in t.translation)),
                                   rotation=Quaternion(x=x, y=y, z=z, w=w))))
    return bytes(ts.serialize_cdr(TFMessage(transforms=out), TF_TYPE))


def tf_from_odometry(data: bytes) -> tuple[int, bytes]:
    """(stamp ns, /tf CDR) of the odom -> base_link transform of a nav_msgs/Odometry CDR payload."""
    msg = typestore().deserialize_cdr(data, 'nav_msgs/msg/Odometry')
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    t_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
    tf = odom_to_base_link(np.array([p.x, p.y, p.z]), np.array([q.w, q.x, q.y, q.z]))
    return t_ns, tf_message_cdr([tf], t_ns)


def tf_static_cdr() -> bytes:
    """/tf_static CDR of the REP-156 static transforms (stamp 0, as static transforms are)."""
    return tf_message_cdr(list(static_transforms()), 0)
