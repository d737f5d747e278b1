"""The TF tree (auv_control.model.frames): REP-105 + REP-156 chain against the ground truth."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auv_control.model.frames import (
    BASE_LINK,
    BASE_LINK_FSD,
    ODOM,
    ODOM_NED,
    fsd_in_ned,
    odom_to_base_link,
    rotation_matrix,
    static_transforms,
)
from auv_control.model.kinematics import Rzyx, quat_from_euler

finite = st.floats(-50.0, 50.0, allow_nan=False)
angle = st.floats(-3.1, 3.1, allow_nan=False)
pitch = st.floats(-1.5, 1.5, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(st.tuples(finite, finite, finite), angle, pitch, angle, st.tuples(finite, finite, finite))
def test_a_point_in_base_link_fsd_maps_to_the_ground_truth_in_odom_ned(p, phi, theta, psi, r):
    """Through odom_ned <- odom <- base_link <- base_link_fsd: the body origin lands on the
    ground-truth position and a body point r on p + Rzyx(phi, theta, psi) r (Fossen eq. 2.18)."""
    p, r = np.array(p), np.array(r)
    dynamic = odom_to_base_link(p, quat_from_euler(phi, theta, psi))
    on, bf = static_transforms()
    point_in_odom = dynamic.apply(bf.apply(r))
    in_ned = on.inverse().apply(point_in_odom)
    assert np.max(np.abs(in_ned - (p + Rzyx(phi, theta, psi) @ r))) < 1e-9
    assert np.max(np.abs(on.inverse().apply(dynamic.apply(bf.apply(np.zeros(3)))) - p)) < 1e-9
    chained = fsd_in_ned(dynamic)
    assert (chained.parent, chained.child) == (ODOM_NED, BASE_LINK_FSD)
    assert np.max(np.abs(chained.apply(r) - in_ned)) < 1e-9


def test_static_rotations_are_rep_103_axes():
    on, bf = static_transforms()
    assert (on.parent, on.child, bf.parent, bf.child) == (ODOM, ODOM_NED, BASE_LINK, BASE_LINK_FSD)
    # NED north (x) is ENU y, east (y) is ENU x, down is -up
    assert np.allclose(rotation_matrix(on.rotation), [[0, 1, 0], [1, 0, 0], [0, 0, -1]], atol=1e-15)
    # FSD forward is FLU forward, starboard is -left, down is -up
    assert np.allclose(rotation_matrix(bf.rotation), np.diag([1, -1, -1]), atol=1e-15)


def test_heading_north_is_yaw_pi_over_2_in_enu():
    """A vehicle at psi = 0 (facing north) faces ENU +y: base_link's x axis is (0, 1, 0) in odom."""
    t = odom_to_base_link(np.array([1.0, 2.0, 3.0]), quat_from_euler(0.0, 0.0, 0.0))
    assert np.allclose(rotation_matrix(t.rotation)[:, 0], [0, 1, 0], atol=1e-15)
    assert np.allclose(t.translation, [2.0, 1.0, -3.0])  # 3 m deep is z = -3 m in ENU


def test_chaining_needs_matching_frames():
    on, bf = static_transforms()
    with pytest.raises(ValueError, match='cannot chain'):
        on.then(bf)


def test_a_zero_quaternion_is_rejected():
    with pytest.raises(ValueError, match='not a quaternion'):
        odom_to_base_link(np.zeros(3), np.zeros(4))
