"""A reference window straight from its CDR bytes (the controller's `reference` subscription).

rclpy turns a 201-point MultiDOFJointTrajectory into about 2,400 Python objects: 6 ms, plus
1.5 ms for `window_to_arrays`, during which the controller's executor takes no sample (once
per window, so about 1 sample in 100: the real-time p99). The windows of the trajectory node
have one transform, one velocity and one acceleration per point, so every point has the same
size and the points are one strided array in the message's bytes. `window_from_cdr` reads
them as numpy views and returns what `window_to_arrays(deserialize_message(data))` returns,
bit for bit (the same Euler kernel per row); rosbags' CDR deserializer would still take
2.5 ms, building objects too. Any other layout gives None: the caller then deserializes as
usual.
"""
from __future__ import annotations

import numpy as np

from auv_control.model.kinematics import euler_from_quat
from auv_control.nodes.common import NS

__all__ = ['window_from_cdr']

CDR_LE = b'\x00\x01'  # encapsulation: plain CDR, little endian
Arrays = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def _align(off: int, n: int) -> int:
    return off + (-off) % n


def _point(off: int) -> tuple[int, ...]:
    """Offsets in one point at `off` with one element per sequence: transforms count, its 7
    doubles (translation xyz, rotation xyzw), velocities count, 6 doubles, accelerations
    count, 6 doubles, time_from_start (int32 sec, uint32 nanosec), the point's end. A point
    that starts 8-aligned is 184 bytes and ends 8-aligned; one that does not is 180 bytes and
    also ends 8-aligned, so only the first point can differ from the others."""
    d_tr = _align(off + 4, 8)
    c_vel = d_tr + 56
    d_vel = _align(c_vel + 4, 8)
    c_acc = d_vel + 48
    d_acc = _align(c_acc + 4, 8)
    dur = d_acc + 48
    return off, d_tr, c_vel, d_vel, c_acc, d_acc, dur, dur + 8


def window_from_cdr(data: bytes) -> Arrays | None:
    """Times (N,) int ns and (N, 6) eta, eta_dot, eta_ddot of a serialized window, or None
    when its layout is not one element per sequence in every point (or the bytes are short)."""
    try:
        return _parse(memoryview(data))
    except (IndexError, ValueError, TypeError):
        return None


def _parse(data: memoryview) -> Arrays | None:
    if bytes(data[:2]) != CDR_LE:
        return None
    body = data[4:]  # CDR alignment counts from here

    def u32(off: int) -> int:
        if off + 4 > len(body):
            raise IndexError(off)
        return int.from_bytes(body[off:off + 4], 'little')

    sec, nanosec = int.from_bytes(body[0:4], 'little', signed=True), u32(4)
    off = _align(12 + u32(8), 4)  # after header.frame_id
    names, off = u32(off), off + 4
    for _ in range(names):  # joint_names
        off = _align(off, 4)
        off += 4 + u32(off)
    off = _align(off, 4)
    n = u32(off)
    first = _point(off + 4)
    rest = _point(first[-1])  # points 1 .. n-1, all alike
    stride = rest[-1] - rest[0]
    if (first[-1] if n else first[0]) + max(n - 1, 0) * stride != len(body):
        return None
    raw = np.frombuffer(body, dtype=np.uint8)

    def column(field: int, dtype: str, width: int) -> np.ndarray:
        size = np.dtype(dtype).itemsize
        rows = [np.empty((0, width), dtype=dtype)]
        if n:
            rows.append(np.ndarray((1, width), dtype=dtype, buffer=raw, offset=first[field]))
        if n > 1:
            rows.append(np.ndarray((n - 1, width), dtype=dtype, buffer=raw, offset=rest[field], strides=(stride, size)))
        return np.concatenate(rows).astype(dtype.lstrip('<'))

    if not all((column(c, '<u4', 1) == 1).all() for c in (0, 2, 4)):  # one element per sequence
        return None
    tr = column(1, '<f8', 7)
    times = (sec * NS + nanosec) + column(6, '<i4', 1)[:, 0].astype(np.int64) * NS \
        + column(6, '<u4', 2)[:, 1].astype(np.int64)
    eta = np.empty((n, 6))
    eta[:, :3] = tr[:, :3]
    for i, q in enumerate(tr[:, [6, 3, 4, 5]]):  # [w x y z]
        eta[i, 3:] = euler_from_quat(q)
    return times, eta, column(3, '<f8', 6), column(5, '<f8', 6)
