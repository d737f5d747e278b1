"""The recorder's rosbag2 plumbing (ROS message types, no node): QoS profiles translated to
what rosbags stores, a profile compatible with every publisher, message classes by type
name, values read straight from CDR bytes, the bag writer, and MCAP chunk flushes.

Writer (`BagWriter`): rosbags' Writer writes one timestamp into both MCAP times and
``ros_distro: rosbags``; rosbag2 (Jazzy) writes the receive time as ``log_time``, a second
time as ``publish_time`` and its distro. `BagWriter.write_times` stores both times (its MCAP
storage writes the Message record as rosbags does, with the two times) and its close writes
``ros_distro: jazzy`` into metadata.yaml and the MCAP ``rosbag2`` metadata record.

Chunks: rosbags' MCAP writer closes a chunk only at 1 MiB and has no knob for it, so the
recorder's writer thread closes the pending chunk and flushes the file every
``flush_period`` s (`flush_chunk`); after a SIGKILL `auv_control.analysis.bag.read_run`
still reads every flushed chunk.
"""
from __future__ import annotations

import importlib
import json
import re
import struct
from io import BytesIO
from typing import Any

from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import McapWriter, write_record, write_uint16, write_uint32, write_uint64

from auv_control.analysis.bag_format import ROS_DISTRO

DEPTH = 1000  # history depth of KEEP_LAST subscriptions (best-effort) and of transient-local ones

_DISTRO_LINE = re.compile(r'^(\s*)ros_distro: .*$', re.MULTILINE)

__all__ = ['BagWriter', 'bag_qos', 'cdr_stamp_ns', 'compatible_profile', 'flush_chunk', 'has_leading_stamp',
           'message_class', 'profile', 'provenance_arg', 'string_data', 'supports_flush']

_QOS_REL = {ReliabilityPolicy.RELIABLE: QosReliability.RELIABLE,
            ReliabilityPolicy.BEST_EFFORT: QosReliability.BEST_EFFORT}
_QOS_DUR = {DurabilityPolicy.TRANSIENT_LOCAL: QosDurability.TRANSIENT_LOCAL,
            DurabilityPolicy.VOLATILE: QosDurability.VOLATILE}
_QOS_HIST = {HistoryPolicy.KEEP_LAST: QosHistory.KEEP_LAST, HistoryPolicy.KEEP_ALL: QosHistory.KEEP_ALL}
_QOS_LIVE = {LivelinessPolicy.AUTOMATIC: QosLiveliness.AUTOMATIC,
             LivelinessPolicy.MANUAL_BY_TOPIC: QosLiveliness.MANUAL_BY_TOPIC}


def profile(reliability: ReliabilityPolicy, durability: DurabilityPolicy) -> QoSProfile:
    # KEEP_ALL for reliable topics: the middleware then holds what the recorder has not taken
    # yet (and applies back-pressure) instead of overwriting it; depth only sizes transient-local.
    history = HistoryPolicy.KEEP_ALL if reliability == ReliabilityPolicy.RELIABLE else HistoryPolicy.KEEP_LAST
    return QoSProfile(depth=DEPTH, history=history, reliability=reliability, durability=durability)


def _qos_time(d: Any) -> QosTime:
    ns = int(getattr(d, 'nanoseconds', 0))
    if ns <= 0 or ns >= 2**63 - 1:  # rmw's "infinite"/"default"
        return QosTime(0, 0)
    return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)


def bag_qos(p: QoSProfile) -> Qos:
    """rclpy profile (ours or a publisher's offered one) -> rosbags' Qos for the bag."""
    return Qos(_QOS_HIST.get(p.history, QosHistory.UNKNOWN), int(p.depth),
               _QOS_REL.get(p.reliability, QosReliability.RELIABLE),
               _QOS_DUR.get(p.durability, QosDurability.VOLATILE), _qos_time(p.deadline), _qos_time(p.lifespan),
               _QOS_LIVE.get(p.liveliness, QosLiveliness.AUTOMATIC), _qos_time(p.liveliness_lease_duration),
               False)


def compatible_profile(offered: list[QoSProfile], base: QoSProfile) -> QoSProfile:
    """A subscription profile compatible with every offered one: ``base`` with reliability
    lowered to best-effort if any publisher is best-effort and durability lowered to volatile
    if any publisher is volatile (never raised: a volatile request matches transient-local)."""
    rel, dur = base.reliability, base.durability
    if any(q.reliability == ReliabilityPolicy.BEST_EFFORT for q in offered):
        rel = ReliabilityPolicy.BEST_EFFORT
    if any(q.durability == DurabilityPolicy.VOLATILE for q in offered):
        dur = DurabilityPolicy.VOLATILE
    return profile(rel, dur)


def message_class(msgtype: str) -> type:
    """'pkg/msg/Type' -> the rclpy message class."""
    pkg, _, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


def has_leading_stamp(cls: Any) -> bool:
    """True when the first field is a std_msgs/Header (or the message is a Clock): its stamp
    is then the first 8 bytes after the 4-byte CDR encapsulation header."""
    fields = list(cls.get_fields_and_field_types().items())
    if not fields:
        return False
    name, kind = fields[0]
    if name == 'header' and kind == 'std_msgs/Header':
        return True
    return kind == 'builtin_interfaces/Time' and cls.__module__.startswith('rosgraph_msgs')


def cdr_stamp_ns(data: bytes) -> int:
    """builtin_interfaces/Time at the start of a CDR payload -> ns (either endianness)."""
    sec, nsec = struct.unpack_from('<iI' if data[1] == 1 else '>iI', data, 4)
    return sec * 1_000_000_000 + nsec


def provenance_arg(provenance: dict[str, Any]) -> str:
    """The ``-p`` argument passing ``provenance`` to the recorder on the command line.

    ``--ros-args -p name:=value`` parses the value as YAML, where a bare JSON object is a
    mapping, not a string; it is therefore sent as a single-quoted YAML scalar.

    Args:
        provenance: JSON-serialisable mapping (scenario file contents, parameters, ...).

    Returns:
        ``provenance:='<json>'`` with single quotes doubled.
    """
    text = json.dumps(provenance, sort_keys=True).replace("'", "''")
    return f"provenance:='{text}'"


def flush_chunk(writer: Writer) -> bool:
    """Close the pending MCAP chunk of a rosbags Writer and flush it to the file.

    rosbags (0.11.x) closes a chunk only when it exceeds 1 MiB and exposes no option for it;
    this reaches into its MCAP storage (``close_chunk``, ``chunk``, ``bio``), the one place
    that depends on rosbags internals. Returns False when there was nothing to flush.
    """
    storage = writer.storage
    if storage is None or not storage.chunk.msgs:  # type: ignore[attr-defined]
        return False
    storage.close_chunk()  # type: ignore[attr-defined]
    storage.bio.flush()  # type: ignore[attr-defined]
    return True


def supports_flush(writer: Writer) -> bool:
    s = writer.storage
    return all(hasattr(s, a) for a in ('close_chunk', 'chunk', 'bio')) and hasattr(s.chunk, 'msgs')  # type: ignore[attr-defined]


def string_data(cdr: bytes) -> str:
    """std_msgs/String CDR -> its text (4-byte encapsulation, uint32 length incl. NUL)."""
    (n,) = struct.unpack_from('<I' if cdr[1] == 1 else '>I', cdr, 4)
    return cdr[8:8 + max(0, n - 1)].decode('utf-8', errors='replace')


class _McapStorage(McapWriter):
    """rosbags' MCAP storage writing ``publish_time`` apart from ``log_time`` (the record is
    laid out as rosbags' own ``write`` lays it out; the message index and the chunk and
    file time ranges follow log time, as rosbag2's do) and ``ros_distro: jazzy``."""

    publish_time: int | None = None  # set by BagWriter.write_times for the next write

    def write(self, connection: Any, timestamp: int, data: bytes | memoryview) -> None:
        publish_time = timestamp if self.publish_time is None else self.publish_time
        self.publish_time = None
        self.message_start_time = min(timestamp, self.message_start_time)
        self.message_end_time = max(timestamp, self.message_end_time)
        self.channel_stats[connection.id] += 1
        chunk = self.chunk
        chunk.message_start_time = min(timestamp, chunk.message_start_time)
        chunk.message_end_time = max(timestamp, chunk.message_end_time)
        chunk.msgs[connection.id].append((timestamp, chunk.bio.tell()))
        rec = BytesIO()
        write_uint16(rec, connection.id)
        write_uint32(rec, 0)  # sequence
        write_uint64(rec, timestamp)  # log_time
        write_uint64(rec, publish_time)
        rec.write(data)
        write_record(chunk.bio, 0x05, rec)  # Message
        if chunk.bio.tell() > 2**20:
            self.close_chunk()

    def close(self, version: int, metadata: str) -> None:
        super().close(version, jazzy_metadata(metadata))


class BagWriter(Writer):
    """rosbags' Writer (MCAP storage) writing bags as rosbag2 Jazzy does: see the module docstring."""

    STORAGE_PLUGINS = {**Writer.STORAGE_PLUGINS, StoragePlugin.MCAP: _McapStorage}

    def write_times(self, connection: Any, log_time: int, publish_time: int, data: bytes) -> None:
        """Write one message with its receive time (``log_time``) and ``publish_time`` (ns)."""
        storage = self.storage
        assert isinstance(storage, _McapStorage), 'BagWriter writes MCAP only'
        storage.publish_time = publish_time
        self.write(connection, log_time, data)

    def close(self) -> None:
        super().close()
        self.metapath.write_text(jazzy_metadata(self.metapath.read_text(encoding='utf-8')), encoding='utf-8')


def jazzy_metadata(text: str) -> str:
    """rosbag2 metadata YAML with ``ros_distro: jazzy`` (rosbags writes ``rosbags``).

    >>> jazzy_metadata('a: 1\\n  ros_distro: rosbags\\n')
    'a: 1\\n  ros_distro: jazzy\\n'
    """
    out, n = _DISTRO_LINE.subn(lambda m: f'{m.group(1)}ros_distro: {ROS_DISTRO}', text)
    if n != 1:
        raise ValueError(f'rosbag2 metadata with {n} ros_distro lines (expected 1): has rosbags changed?')
    return out
