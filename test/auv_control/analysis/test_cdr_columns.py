"""Columnar CDR decoding (analysis.cdr_columns) against rosbags' deserializer, message by
message and bit for bit: uniform topics take one group, any message whose strings, sequence
lengths or type differ is decoded on its own, and a layout walk that disagrees with rosbags
is not used."""
from __future__ import annotations

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from auv_control.analysis import cdr_columns
from auv_control.analysis.cdr_columns import columns

TS = get_typestore(Stores.ROS2_JAZZY)
T = TS.types
JOINT, WRENCH, ODOM, TRAJ = ('sensor_msgs/msg/JointState', 'geometry_msgs/msg/WrenchStamped',
                             'nav_msgs/msg/Odometry', 'trajectory_msgs/msg/MultiDOFJointTrajectory')


def _header(i: int, frame: str = '') -> object:
    stamp = T['builtin_interfaces/msg/Time'](sec=i // 100, nanosec=(i % 100) * 10_000_000)
    return T['std_msgs/msg/Header'](stamp=stamp, frame_id=frame)


def _v3(rng: np.random.Generator) -> object:
    return T['geometry_msgs/msg/Vector3'](*rng.standard_normal(3))


def joint(i: int, rng: np.random.Generator, names: tuple[str, ...] = ('t1', 't2', 't3'), frame: str = '') -> object:
    k = len(names)
    return T[JOINT](header=_header(i, frame), name=list(names), position=rng.standard_normal(k),
                    velocity=np.zeros(0), effort=rng.standard_normal(k))


def wrench(i: int, rng: np.random.Generator, frame: str = '') -> object:
    return T[WRENCH](header=_header(i, frame), wrench=T['geometry_msgs/msg/Wrench'](force=_v3(rng), torque=_v3(rng)))


def odometry(i: int, rng: np.random.Generator) -> object:
    pose = T['geometry_msgs/msg/Pose'](position=T['geometry_msgs/msg/Point'](*rng.standard_normal(3)),
                                       orientation=T['geometry_msgs/msg/Quaternion'](*rng.standard_normal(4)))
    twist = T['geometry_msgs/msg/Twist'](linear=_v3(rng), angular=_v3(rng))
    return T[ODOM](header=_header(i, 'odom_ned'), child_frame_id='base_link',
                   pose=T['geometry_msgs/msg/PoseWithCovariance'](pose=pose, covariance=rng.standard_normal(36)),
                   twist=T['geometry_msgs/msg/TwistWithCovariance'](twist=twist, covariance=rng.standard_normal(36)))


def trajectory(i: int, rng: np.random.Generator, n_points: int = 5) -> object:
    def point(j: int) -> object:
        tr = T['geometry_msgs/msg/Transform'](translation=_v3(rng),
                                              rotation=T['geometry_msgs/msg/Quaternion'](*rng.standard_normal(4)))
        tw = T['geometry_msgs/msg/Twist'](linear=_v3(rng), angular=_v3(rng))
        return T['trajectory_msgs/msg/MultiDOFJointTrajectoryPoint'](
            transforms=[tr], velocities=[tw], accelerations=[tw],
            time_from_start=T['builtin_interfaces/msg/Duration'](sec=j // 100, nanosec=(j % 100) * 10_000_000))
    return T[TRAJ](header=_header(i), joint_names=['base_link'], points=[point(j) for j in range(n_points)])


def _rows(msgs: list[tuple[str, object]]) -> list[tuple[int, str, bytes]]:
    return [(i, t, bytes(TS.serialize_cdr(m, t))) for i, (t, m) in enumerate(msgs)]


def _plain(x: object, row: int | None) -> object:
    """A message (rosbags, or row ``row`` of a columnar one) as nested plain values; floats
    as their hex so that the comparison is bit for bit."""
    if isinstance(x, np.ndarray):
        v = x if row is None else x[row]
        return [float(a).hex() if v.dtype.kind == 'f' else int(a) for a in np.ravel(v)]
    if isinstance(x, float):
        return [x.hex()]
    if isinstance(x, bool | int):
        return [int(x)]
    if isinstance(x, str):
        return x
    if isinstance(x, list):
        return [_plain(v, row) for v in x]
    return {k: _plain(v, row) for k, v in vars(x).items() if not k.startswith('__')}


def _check(rows: list[tuple[int, str, bytes]]) -> list[cdr_columns.Group]:
    """Every row is in one group and its columns equal rosbags' decode of it."""
    groups = columns(rows)
    seen = np.concatenate([idx for idx, _ in groups])
    assert sorted(seen.tolist()) == list(range(len(rows)))
    for idx, col in groups:
        for r, i in enumerate(idx):
            want = TS.deserialize_cdr(rows[i][2], rows[i][1])
            assert _plain(col, r) == _plain(want, None), i
    return groups


@pytest.mark.parametrize('make', [joint, wrench, odometry, trajectory])
def test_a_uniform_topic_is_one_group_equal_to_rosbags(make):
    rng = np.random.default_rng(3)
    groups = _check(_rows([(_type(make), make(i, rng)) for i in range(40)]))
    assert len(groups) == 1 and groups[0][0].size == 40


def _type(make) -> str:
    return {joint: JOINT, wrench: WRENCH, odometry: ODOM, trajectory: TRAJ}[make]


def test_messages_with_other_strings_or_counts_are_decoded_on_their_own():
    rng = np.random.default_rng(4)
    msgs = [(JOINT, joint(i, rng)) for i in range(30)]
    msgs[5] = (JOINT, joint(5, rng, names=('t1', 't2', 't3x')))  # longer name: another length
    msgs[9] = (JOINT, joint(9, rng, names=('t1', 't2', 't4')))  # same length, other bytes
    msgs[12] = (JOINT, joint(12, rng, names=('t1', 't2')))  # another count
    msgs[20] = (JOINT, joint(20, rng, frame='failsafe'))
    msgs[21] = (WRENCH, wrench(21, rng))  # another type on the topic
    groups = _check(_rows(msgs))
    assert groups[0][0].size == 25
    assert {int(idx[0]) for idx, _ in groups[1:]} == {5, 9, 12, 20, 21}
    assert groups[[int(g[0][0]) for g in groups].index(9)][1].name == ['t1', 't2', 't4']


def test_strings_of_every_length_and_many_layouts():
    rng = np.random.default_rng(5)
    msgs = [(WRENCH, wrench(i, rng, frame='f' * (i % 11))) for i in range(60)]
    groups = _check(_rows(msgs))
    assert len(groups) > cdr_columns.MAX_TEMPLATES  # past the templates tried, one by one


def test_a_layout_walk_that_disagrees_with_rosbags_is_not_used(monkeypatch):
    rng = np.random.default_rng(6)
    view = cdr_columns._view

    def shifted(tree, raw):  # a walk one byte off: the check against rosbags must refuse it
        return view(tree, np.roll(raw, 1, axis=1))

    monkeypatch.setattr(cdr_columns, '_view', shifted)
    groups = _check(_rows([(ODOM, odometry(i, rng)) for i in range(10)]))
    assert len(groups) == 10


def test_big_endian_messages_are_left_to_rosbags_and_an_empty_topic_has_no_group():
    rng = np.random.default_rng(7)
    rows = [(i, WRENCH, bytes(TS.serialize_cdr(wrench(i, rng), WRENCH, little_endian=False))) for i in range(4)]
    assert rows[0][2][:2] == b'\x00\x00'
    assert len(_check(rows)) == 4
    assert columns([]) == []
