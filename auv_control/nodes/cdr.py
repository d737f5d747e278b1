"""The lockstep loop's messages as CDR bytes, written and read without rclpy's message objects.

rclpy turns every message into Python objects and back: taking a sensor_msgs/Imu costs 66 us
(deserialization and conversion), building and publishing one 33 us, while publishing its
bytes costs 2.4 us. A 3-node ring that passes Imu objects makes 1,200-2,400 round trips/s
here; the same ring passing bytes 8,000-14,000 (docs/performance.md). So the nodes publish the
bytes of a `Template` (a message whose strings and sequence lengths are fixed, its stamp and
float64 fields written in place) and read the loop's inputs from their bytes (`read_*`).

The bytes are rclpy's, field for field: the same encapsulation (plain CDR, little endian),
alignment and length. Padding is zero here, where rclpy leaves it uninitialised
(test/auv_control/nodes/test_cdr.py compares both with `serialize_message`). A reader that
meets bytes it was not written for (big endian, another layout, a short buffer) raises
ValueError; `decode` then falls back to rclpy's deserialization.
"""
from __future__ import annotations

import struct
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from auv_control.nodes.common import NS, stamp_to_ns

__all__ = ['CDR_LE', 'Template', 'align', 'cdr_string', 'clock_from', 'decode', 'fluid_pressure_from', 'imu_from',
           'joint_state_from', 'read_clock', 'read_fluid_pressure', 'read_imu', 'read_joint_state', 'read_wrench',
           'wrench_from']

CDR_LE = b'\x00\x01'  # encapsulation: plain CDR, little endian (then 2 option bytes)
_PRIMITIVES = {'int32': struct.Struct('<i'), 'uint32': struct.Struct('<I'), 'double': struct.Struct('<d')}
_STAMP = struct.Struct('<iI')
_U32 = struct.Struct('<I')


def align(off: int, n: int) -> int:
    """`off` rounded up to a multiple of n (CDR aligns a field to its size, from the body's start)."""
    return off + (-off) % n


def cdr_string(body: bytearray, text: str) -> None:
    """Append a CDR string (4-aligned length with the NUL, the bytes, the NUL) to ``body``."""
    body += bytes((-len(body)) % 4)
    raw = text.encode() + b'\0'
    body += len(raw).to_bytes(4, 'little') + raw


def _write(body: bytearray, value: Any, typ: str, path: str, offsets: dict[str, int]) -> None:
    """Append ``value`` of rosidl type ``typ`` to ``body``; the offset of each primitive field
    (``a.b.c``, sequence and array elements ``a[i]``) goes to ``offsets``."""
    if typ in _PRIMITIVES:
        st = _PRIMITIVES[typ]
        body += bytes(align(len(body), st.size) - len(body))
        offsets[path] = len(body)
        body += st.pack(value)
    elif typ == 'string':
        cdr_string(body, value)
    elif typ.startswith('sequence<') or typ.endswith(']'):
        inner = typ[9:-1] if typ.startswith('sequence<') else typ[:typ.index('[')]
        if typ.startswith('sequence<'):
            body += bytes(align(len(body), 4) - len(body)) + len(value).to_bytes(4, 'little')
        for i, v in enumerate(value):
            _write(body, float(v) if inner == 'double' else v, inner, f'{path}[{i}]', offsets)
    elif '/' in typ:
        for name, t in type(value).get_fields_and_field_types().items():
            _write(body, getattr(value, name), t, f'{path}.{name}' if path else name, offsets)
    else:
        raise TypeError(f'no CDR writer for {typ!r} ({path})')


class Template:
    """The CDR bytes of ``proto`` with its stamp and the float64 ``fields`` written in place.

    ``fields``: attribute paths of float64 fields, sequences or arrays, in the order of the
    values `pack` takes (``('pose.pose.position.x', ...)``, ``('effort',)``). The stamp is
    ``header.stamp`` (or ``clock`` for rosgraph_msgs/Clock). Everything else (strings, names,
    covariances, sequence lengths) stays as in ``proto``."""

    def __init__(self, proto: Any, fields: Sequence[str] = ()) -> None:
        body, offsets = bytearray(), dict[str, int]()
        _write(body, proto, f'{type(proto).__module__.split(".")[0]}/{type(proto).__name__}', '', offsets)
        self._proto = bytes(body)
        stamp = 'header.stamp' if 'header.stamp.sec' in offsets else 'clock'
        self._stamp = offsets[f'{stamp}.sec']
        starts: list[int] = []
        for f in fields:
            inside = (f + '[', f + '.')  # a sequence's, an array's or a message's fields
            elements = [offsets[f]] if f in offsets else [o for k, o in offsets.items() if k.startswith(inside)]
            if not elements:
                raise KeyError(f'{type(proto).__name__} has no float64 field {f!r}')
            starts += elements
        self.count = len(starts)
        self._runs: list[tuple[int, int, int]] = []  # (byte offset, first value, values): contiguous doubles
        for i, off in enumerate(starts):
            if self._runs and self._runs[-1][0] + 8 * self._runs[-1][2] == off:
                o, a, n = self._runs[-1]
                self._runs[-1] = (o, a, n + 1)
            else:
                self._runs.append((off, i, 1))

    def pack(self, t_ns: int, values: Any = ()) -> bytes:
        """The message's bytes with stamp ``t_ns`` and ``values`` (``count`` floats, in field order)."""
        buf = bytearray(self._proto)
        _STAMP.pack_into(buf, self._stamp, t_ns // NS, t_ns % NS)
        if self.count:
            data = np.asarray(values, dtype='<f8').tobytes()
            if len(data) != 8 * self.count:
                raise ValueError(f'{self.count} values expected, got {len(data) // 8}')
            for off, a, n in self._runs:
                buf[off:off + 8 * n] = data[8 * a:8 * (a + n)]
        return CDR_LE + b'\x00\x00' + bytes(buf)


_HEADER = struct.Struct('<iII')  # stamp sec, nanosec, frame_id length


def _header(data: bytes) -> tuple[int, str, int]:
    """(stamp ns, frame_id, body offset after it) of little-endian CDR bytes that start with a
    std_msgs/Header (body offsets count from byte 4, after the encapsulation)."""
    if data[:2] != CDR_LE or len(data) < 16:
        raise ValueError('not little-endian plain CDR')
    sec, nanosec, n = _HEADER.unpack_from(data, 4)
    end = 16 + n
    if n == 0 or end > len(data) or data[end - 1] != 0:
        raise ValueError('malformed header')
    return sec * NS + nanosec, data[16:end - 1].decode(), end - 4


def _fixed(data: bytes, fmt: struct.Struct) -> tuple[int, str, tuple[float, ...]]:
    """A header, then float64 fields of fixed size only (``fmt``), to the message's end."""
    t_ns, frame, off = _header(data)
    off = 4 + align(off, 8)
    if off + fmt.size != len(data):
        raise ValueError('unexpected layout')
    return t_ns, frame, fmt.unpack_from(data, off)


_PRESSURE = struct.Struct('<2d')
_IMU = struct.Struct('<4d72x3d72x3d72x')  # orientation, its covariance, angular velocity, ..., linear acceleration, ...
_WRENCH = struct.Struct('<6d')


def read_fluid_pressure(data: bytes) -> tuple[int, str, float]:
    """(stamp ns, frame_id, fluid_pressure) of a sensor_msgs/FluidPressure."""
    t_ns, frame, (p, _variance) = _fixed(data, _PRESSURE)
    return t_ns, frame, p


def read_imu(data: bytes) -> tuple[int, str, tuple[float, ...]]:
    """(stamp ns, frame_id, (qx, qy, qz, qw, wx, wy, wz, fx, fy, fz)) of a sensor_msgs/Imu."""
    return _fixed(data, _IMU)


def read_wrench(data: bytes) -> tuple[int, str, tuple[float, ...]]:
    """(stamp ns, frame_id, (fx, fy, fz, tx, ty, tz)) of a geometry_msgs/WrenchStamped."""
    return _fixed(data, _WRENCH)


def read_joint_state(data: bytes) -> tuple[int, str, tuple[str, ...], np.ndarray, np.ndarray, np.ndarray]:
    """(stamp ns, frame_id, names, position, velocity, effort) of a sensor_msgs/JointState."""
    t_ns, frame, off = _header(data)
    body = memoryview(data)[4:]
    off = align(off, 4)
    (n,) = _U32.unpack_from(body, off)
    off += 4
    names = []
    for _ in range(n):
        off = align(off, 4)
        (m,) = _U32.unpack_from(body, off)
        if m == 0 or off + 4 + m > len(body):
            raise ValueError('malformed name')
        names.append(bytes(body[off + 4:off + 3 + m]).decode())
        off += 4 + m
    seqs = []
    for _ in range(3):
        off = align(off, 4)
        (m,) = _U32.unpack_from(body, off)
        off += 4
        if m:
            off = align(off, 8)
        if off + 8 * m > len(body):
            raise ValueError('short sequence')
        seqs.append(np.frombuffer(body, dtype='<f8', count=m, offset=off).astype(float))
        off += 8 * m
    if off != len(body):
        raise ValueError('unexpected layout')
    return t_ns, frame, tuple(names), seqs[0], seqs[1], seqs[2]


_NOT_OURS = (ValueError, struct.error, UnicodeDecodeError)


def decode(data: bytes, read: Callable[[bytes], Any], msg_type: str, of_message: Callable[[Any], Any]) -> Any:
    """``read(data)``; for bytes it was not written for, ``of_message`` of rclpy's
    deserialization as ``msg_type`` (``'sensor_msgs.msg.Imu'``, imported then only): the same
    tuple; None when rclpy cannot deserialize them either (malformed)."""
    try:
        return read(data)
    except _NOT_OURS:
        pass
    import importlib

    from rclpy.serialization import deserialize_message
    module, name = msg_type.rsplit('.', 1)
    try:
        return of_message(deserialize_message(data, getattr(importlib.import_module(module), name)))
    except Exception:  # noqa: BLE001  # rclpy raises its own error types for malformed bytes
        return None


def _header_of(msg: Any) -> tuple[int, str]:
    return stamp_to_ns(msg.header.stamp), msg.header.frame_id


def _imu_of(m: Any) -> tuple[int, str, tuple[float, ...]]:
    q, w, f = m.orientation, m.angular_velocity, m.linear_acceleration
    return (*_header_of(m), (q.x, q.y, q.z, q.w, w.x, w.y, w.z, f.x, f.y, f.z))


def _wrench_of(m: Any) -> tuple[int, str, tuple[float, ...]]:
    f, t = m.wrench.force, m.wrench.torque
    return (*_header_of(m), (f.x, f.y, f.z, t.x, t.y, t.z))


def _joint_state_of(m: Any) -> tuple[int, str, tuple[str, ...], np.ndarray, np.ndarray, np.ndarray]:
    t_ns, frame = _header_of(m)
    pos, vel, eff = (np.asarray(a, dtype=float) for a in (m.position, m.velocity, m.effort))
    return t_ns, frame, tuple(m.name), pos, vel, eff


def read_clock(data: bytes) -> int:
    """The time (ns) of a rosgraph_msgs/Clock."""
    if len(data) != 12 or data[:2] != CDR_LE:
        raise ValueError('not a little-endian Clock')
    sec, nanosec = _STAMP.unpack_from(data, 4)
    return sec * NS + nanosec


# the loop's readers, each falling back to rclpy for other bytes (`decode`; None: malformed)
def fluid_pressure_from(data: bytes) -> tuple[int, str, float] | None:
    return decode(data, read_fluid_pressure, 'sensor_msgs.msg.FluidPressure',
                  lambda m: (*_header_of(m), m.fluid_pressure))


def imu_from(data: bytes) -> tuple[int, str, tuple[float, ...]] | None:
    return decode(data, read_imu, 'sensor_msgs.msg.Imu', _imu_of)


def wrench_from(data: bytes) -> tuple[int, str, tuple[float, ...]] | None:
    return decode(data, read_wrench, 'geometry_msgs.msg.WrenchStamped', _wrench_of)


def joint_state_from(data: bytes) -> tuple[int, str, tuple[str, ...], np.ndarray, np.ndarray, np.ndarray] | None:
    return decode(data, read_joint_state, 'sensor_msgs.msg.JointState', _joint_state_of)


def clock_from(data: bytes) -> int | None:
    return decode(data, read_clock, 'rosgraph_msgs.msg.Clock', lambda m: stamp_to_ns(m.clock))
