"""A reference window straight from its CDR bytes (the controller's `reference` subscription).

rclpy turns a 201-point MultiDOFJointTrajectory into about 2,400 Python objects: 6 ms, plus
1.5 ms for `window_to_arrays`, during which the controller's executor takes no sample (once
per window, so about 1 sample in 100: the real-time p99). The windows of the trajectory node
have one transform, one velocity and one acceleration per point, so every point has the same
size and the points are one strided array in the message's bytes. `window_from_cdr` reads
them as numpy views and returns what `window_to_arrays(deserialize_message(data))` returns,
bit for bit (the same Euler kernel per row); rosbags' CDR deserializer would still take
2.5 ms, building objects too. Any other layout gives None: the caller then deserializes as
usual. `window_to_cdr` writes these bytes for the trajectory node: the bytes of
`serialize_message(reference_window(...))`, bit for bit, in under 1 ms instead of 25 ms
(rclpy's objects) plus 2.7 ms (their serialization).
"""
from __future__ import annotations

import numpy as np

from auv_control.model.kinematics import euler_from_quat, quat_from_euler
from auv_control.nodes.cdr import CDR_LE, align, cdr_string
from auv_control.nodes.common import NS

__all__ = ['window_from_cdr', 'window_to_cdr']

Arrays = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def _point(off: int) -> tuple[int, ...]:
    """Offsets in one point at `off` with one element per sequence: transforms count, its 7
    doubles (translation xyz, rotation xyzw), velocities count, 6 doubles, accelerations
    count, 6 doubles, time_from_start (int32 sec, uint32 nanosec), the point's end. A point
    that starts 8-aligned is 184 bytes and ends 8-aligned; one that does not is 180 bytes and
    also ends 8-aligned, so only the first point can differ from the others."""
    d_tr = align(off + 4, 8)
    c_vel = d_tr + 56
    d_vel = align(c_vel + 4, 8)
    c_acc = d_vel + 48
    d_acc = align(c_acc + 4, 8)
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
    off = align(12 + u32(8), 4)  # after header.frame_id
    names, off = u32(off), off + 4
    for _ in range(names):  # joint_names
        off = align(off, 4)
        off += 4 + u32(off)
    off = align(off, 4)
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


def window_to_cdr(t0_ns: int, period_ns: int, eta: np.ndarray, eta_dot: np.ndarray, eta_ddot: np.ndarray,
                  frame_id: str, joint: str) -> bytes:
    """The serialized MultiDOFJointTrajectory of `convert.reference_window` (same arguments;
    its frame and joint name given): one transform, one velocity and one acceleration per
    point, at the offsets `_point` gives."""
    n = len(eta)
    body = bytearray(int(t0_ns // NS).to_bytes(4, 'little', signed=True) + int(t0_ns % NS).to_bytes(4, 'little'))
    cdr_string(body, frame_id)
    body += bytes((-len(body)) % 4) + (1).to_bytes(4, 'little')
    cdr_string(body, joint)
    body += bytes((-len(body)) % 4) + n.to_bytes(4, 'little')
    first = _point(len(body))
    rest = _point(first[-1])
    stride = rest[-1] - rest[0]
    head = len(body)
    body += bytes(first[-1] - head + max(n - 1, 0) * stride if n else 0)
    raw = np.frombuffer(body, dtype=np.uint8)
    ns = np.arange(n, dtype=np.int64) * period_ns
    quats = np.array([quat_from_euler(*row) for row in eta[:, 3:]]).reshape(n, 4)
    fields = ((0, '<u4', np.ones((n, 1))), (1, '<f8', np.column_stack([eta[:, :3], quats[:, 1:], quats[:, :1]])),
              (2, '<u4', np.ones((n, 1))), (3, '<f8', eta_dot), (4, '<u4', np.ones((n, 1))), (5, '<f8', eta_ddot),
              (6, '<i4', (ns // NS)[:, None]), (7, '<u4', (ns % NS)[:, None]))
    for field, dtype, values in fields:
        size = np.dtype(dtype).itemsize
        off = first[6] + 4 if field == 7 else first[field]
        roff = rest[6] + 4 if field == 7 else rest[field]
        width = values.shape[1]
        if n:
            np.ndarray((1, width), dtype=dtype, buffer=raw, offset=off)[:] = values[:1]
        if n > 1:
            np.ndarray((n - 1, width), dtype=dtype, buffer=raw, offset=roff, strides=(stride, size))[:] = values[1:]
    return CDR_LE + b'\x00\x00' + bytes(body)
