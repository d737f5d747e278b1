"""auv_control.nodes.window_cdr: a reference window read from its CDR bytes equals rclpy's
deserialization followed by window_to_arrays, bit for bit; any other layout gives None. The
bytes window_cdr writes are rclpy's message (padding aside: rclpy leaves it uninitialised)."""
from __future__ import annotations

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from trajectory_msgs.msg import MultiDOFJointTrajectory

from auv_control.nodes.convert import reference_window, window_to_arrays
from auv_control.nodes.window_cdr import window_from_cdr, window_to_cdr


def _rows(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    eta = rng.normal(size=(n, 6))
    eta[:, 3:] = rng.uniform(-1.4, 1.4, size=(n, 3))  # zyx angles away from the gimbal lock
    return eta, rng.normal(size=(n, 6)), rng.normal(size=(n, 6))


def _window(n: int, seed: int = 0, t0_ns: int = 3_250_000_000) -> MultiDOFJointTrajectory:
    return reference_window(t0_ns, 10_000_000, *_rows(n, seed))


def _same(msg: MultiDOFJointTrajectory) -> None:
    data = bytes(serialize_message(msg))
    fast = window_from_cdr(data)
    assert fast is not None
    want = window_to_arrays(deserialize_message(data, MultiDOFJointTrajectory))
    for got, exp in zip(fast, want, strict=True):
        assert got.dtype == exp.dtype and got.shape == exp.shape
        np.testing.assert_array_equal(got, exp)


@pytest.mark.parametrize('n', [0, 1, 2, 3, 201])
def test_the_trajectory_nodes_windows_read_bit_for_bit(n):
    _same(_window(n, seed=n))


@pytest.mark.parametrize('frame, names', [('', []), ('x', ['a']), ('odom_ned', ['base_link_fsd', 'b']),
                                          ('abcdefg', ['abc'])])
def test_every_alignment_of_the_points_reads_bit_for_bit(frame, names):
    msg = _window(5, seed=1)
    msg.header.frame_id, msg.joint_names = frame, names  # the points' start moves by 4 bytes
    _same(msg)


def test_a_window_with_another_layout_gives_none():
    from geometry_msgs.msg import Transform
    two = _window(4)
    two.points[2].transforms = [two.points[2].transforms[0], Transform()]
    none = _window(4)
    none.points[1].velocities = []
    for msg in (two, none):
        assert window_from_cdr(bytes(serialize_message(msg))) is None


def test_short_or_foreign_bytes_give_none():
    data = bytes(serialize_message(_window(3)))
    for bad in (data[:-1], data[:40], data[:3], b'', b'\x01' + data[1:], data + b'\x00' * 8):
        assert window_from_cdr(bad) is None


@pytest.mark.parametrize('n, t0_ns, frame, joint', [(0, 0, 'odom_ned', 'base_link_fsd'), (1, 5, 'x', 'a'),
                                                    (2, 10**10 + 7, '', 'abc'), (201, 3_250_000_000, 'odom_ned',
                                                                                 'base_link_fsd'),
                                                    (7, 1_230_000_000, 'abcdefg', 'ab')])
def test_written_bytes_are_the_window_and_read_back_bit_for_bit(n, t0_ns, frame, joint):
    rows = _rows(n, seed=n)
    want = reference_window(t0_ns, 10_000_000, *rows)
    want.header.frame_id, want.joint_names = frame, [joint]
    data = window_to_cdr(t0_ns, 10_000_000, *rows, frame, joint)
    assert deserialize_message(data, MultiDOFJointTrajectory) == want
    assert len(data) == len(serialize_message(want))
    got, exp = window_from_cdr(data), window_to_arrays(want)
    assert got is not None
    for a, b in zip(got, exp, strict=True):
        np.testing.assert_array_equal(a, b)
