"""The TF tree of the suite (REP-105 + REP-156), ROS-free.

    odom ──(ground truth)──> base_link ──(static, roll pi)──> base_link_fsd
      └──(static, ENU -> NED)──> odom_ned

REP-105 frames are ENU / FLU (REP-103); REP-156 adds the NED world `odom_ned` and the
forward-starboard-down body `base_link_fsd` as secondary frames with the same origins. The
plant's state is the pose of base_link_fsd in odom_ned (Fossen's eta), so the dynamic
transform odom -> base_link is that pose conjugated by the two static rotations:

    R_odom_base = R_odom_ned R(q) R_base_fsd^T,   t_odom_base = R_odom_ned p_ned

A transform (parent, child, t, q) maps a point in the child frame to the parent frame:
p_parent = R(q) p_child + t. Quaternions are [w, x, y, z] (scalar first) as in
auv_control's kinematics; ROS messages use x, y, z, w.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

ODOM = 'odom'                # REP-105 world, ENU
BASE_LINK = 'base_link'      # REP-105 body, FLU
ODOM_NED = 'odom_ned'        # REP-156 world, NED
BASE_LINK_FSD = 'base_link_fsd'  # REP-156 body, forward-starboard-down

_S = math.sqrt(0.5)
Q_ODOM_NED = np.array([0.0, _S, _S, 0.0])     # x_ned = y_enu, y_ned = x_enu, z_ned = -z_enu
Q_BASE_FSD = np.array([0.0, 1.0, 0.0, 0.0])   # roll pi: y and z flip


@dataclass(frozen=True)
class Transform:
    """Pose of `child` in `parent`: p_parent = R(rotation) p_child + translation."""

    parent: str
    child: str
    translation: np.ndarray  # (3,)
    rotation: np.ndarray     # (4,) unit quaternion [w x y z]

    def apply(self, p: np.ndarray) -> np.ndarray:
        """Map a point (3,) from the child frame to the parent frame."""
        return rotation_matrix(self.rotation) @ np.asarray(p, dtype=float) + self.translation

    def inverse(self) -> Transform:
        q = quat_conjugate(self.rotation)
        return Transform(self.child, self.parent, -(rotation_matrix(q) @ self.translation), q)

    def then(self, inner: Transform) -> Transform:
        """self (a -> b) composed with inner (b -> c): a -> c."""
        if inner.parent != self.child:
            raise ValueError(f'cannot chain {self.parent}->{self.child} with {inner.parent}->{inner.child}')
        return Transform(self.parent, inner.child, self.apply(inner.translation),
                         quat_multiply(self.rotation, inner.rotation))


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a ⊗ b of [w x y z] quaternions."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw])


def quat_conjugate(q: np.ndarray) -> np.ndarray:
    return np.array([q[0], -q[1], -q[2], -q[3]])


def rotation_matrix(q: np.ndarray) -> np.ndarray:
    """R(q) of a unit quaternion [w x y z] (Fossen 2021, eq. 2.83)."""
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def quats_from_euler(angles: np.ndarray) -> np.ndarray:
    """(n, 4) unit quaternions [w x y z] of (n, 3) zyx Euler angles (phi, theta, psi) (Fossen 2021, eq. 2.90)."""
    a = np.asarray(angles, dtype=float) / 2
    sf, cf = np.sin(a[:, 0]), np.cos(a[:, 0])
    st, ct = np.sin(a[:, 1]), np.cos(a[:, 1])
    sp, cp = np.sin(a[:, 2]), np.cos(a[:, 2])
    return np.stack([cf * ct * cp + sf * st * sp, sf * ct * cp - cf * st * sp,
                     cf * st * cp + sf * ct * sp, cf * ct * sp - sf * st * cp], axis=1)


def static_transforms() -> tuple[Transform, Transform]:
    """The two REP-156 static transforms: odom -> odom_ned and base_link -> base_link_fsd."""
    zero = np.zeros(3)
    return (Transform(ODOM, ODOM_NED, zero, Q_ODOM_NED.copy()),
            Transform(BASE_LINK, BASE_LINK_FSD, zero, Q_BASE_FSD.copy()))


def odom_to_base_link(position_ned: np.ndarray, q_ned_fsd: np.ndarray) -> Transform:
    """The dynamic REP-105 transform odom -> base_link from the pose of base_link_fsd in odom_ned."""
    q = np.asarray(q_ned_fsd, dtype=float)
    n = float(np.linalg.norm(q))
    if not np.isfinite(n) or n < 1e-9:
        raise ValueError(f'orientation {list(q)} is not a quaternion')
    rot = quat_multiply(quat_multiply(Q_ODOM_NED, q / n), quat_conjugate(Q_BASE_FSD))
    return Transform(ODOM, BASE_LINK, rotation_matrix(Q_ODOM_NED) @ np.asarray(position_ned, dtype=float), rot)


def fsd_in_ned(dynamic: Transform) -> Transform:
    """odom_ned -> base_link_fsd through the tree (odom_ned <- odom -> base_link -> base_link_fsd)."""
    on, bf = static_transforms()
    return on.inverse().then(dynamic).then(bf)
