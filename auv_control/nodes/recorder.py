"""recorder: every topic of the suite, written unchanged into an MCAP rosbag2 directory.

Subscriptions are raw (serialized CDR bytes) and the bytes go unchanged through rosbags'
``Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)``, which writes ``ros2msg``
schemas (Foxglove, mcap-ros2-support and rosbags' Reader decode the bag) and, on a clean
close, ``metadata.yaml``.

* Log time = the ``header.stamp`` of messages that have a header (sim time; read straight
  from the CDR bytes), the clock of ``rosgraph_msgs/Clock``, else the node clock
  (``use_sim_time`` is true in the suite, so also sim time).
* Provenance (the launcher's JSON: scenario file, node parameters, vehicle preset, controller
  type, package version, git revision): rosbags' Writer exposes neither MCAP metadata
  records nor attachments, so it is stored three ways: ``provenance.json`` in the bag
  directory (written at start), a latched ``std_msgs/String`` topic
  ``/auv_control/provenance`` in the bag (the first message, so it survives a kill once the
  first chunk is flushed), and the Writer's ``custom_data`` (``metadata.yaml`` and the MCAP
  ``rosbag2`` metadata record, on a clean close only).
* Chunks: rosbags' MCAP writer closes a chunk only at 1 MiB and has no knob for it, so a
  wall timer closes the pending chunk and flushes the file every ``flush_period`` s (see
  :func:`flush_chunk`). After a SIGKILL the ``.mcap`` lacks its summary and metadata.yaml is
  missing; ``auv_control.analysis.bag.read_run`` still reads every flushed chunk.
* SIGINT/SIGTERM: the messages already received are drained, the writer is closed
  (metadata.yaml), the per-topic counts are logged and written to ``counts.json``.
* Bursts: reliable topics are subscribed KEEP_ALL, so the middleware keeps what the recorder
  has not taken yet instead of overwriting it (a 1000 Hz burst on three topics is recorded
  whole: test/integration/test_recorder_burst.py). Messages the middleware reports lost
  (a publisher's KEEP_LAST history overrun, far beyond 10x the suite's rate) are counted per
  topic, logged (throttled, and as an error at close) and stored with the received counts in
  the ``auv_control.counts`` custom data of metadata.yaml and the MCAP metadata record.
"""
from __future__ import annotations

import importlib
import json
import signal
import struct
import sys
import time
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks, UnsupportedEventTypeError
from rclpy.exceptions import InvalidParameterValueException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import uninstall_signal_handlers
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from auv_control.errors import BagError, ConfigError
from auv_control.nodes.common import declare_read_only, QOS_DATA, QOS_LATCHED, run_node

__all__ = ['CONTRACT_TOPICS', 'PROVENANCE_TOPIC', 'Recorder', 'flush_chunk', 'main', 'message_class',
           'provenance_arg']

#: docs/interfaces.md (relative names resolve in the node's namespace) plus the ROS topics.
CONTRACT_TOPICS: dict[str, str] = {
    '/clock': 'rosgraph_msgs/msg/Clock',
    'sensors/pressure': 'sensor_msgs/msg/FluidPressure',
    'sensors/imu': 'sensor_msgs/msg/Imu',
    'odometry/ground_truth': 'nav_msgs/msg/Odometry',
    'thrusters/state': 'sensor_msgs/msg/JointState',
    'thrusters/command': 'sensor_msgs/msg/JointState',
    'reference': 'trajectory_msgs/msg/MultiDOFJointTrajectory',
    'disturbance/wrench': 'geometry_msgs/msg/WrenchStamped',
    'disturbance/current': 'geometry_msgs/msg/Vector3Stamped',
    'controller/wrench': 'geometry_msgs/msg/WrenchStamped',
    'controller/internals': 'sensor_msgs/msg/JointState',
    'allocator/unmet': 'geometry_msgs/msg/WrenchStamped',
    'diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
    '/parameter_events': 'rcl_interfaces/msg/ParameterEvent',
    '/rosout': 'rcl_interfaces/msg/Log',
}
#: Latched topics of the contract: subscribed transient-local to get the last sample.
LATCHED = frozenset({'reference'})
PROVENANCE_TOPIC = '/auv_control/provenance'
PROVENANCE_TYPE = 'std_msgs/msg/String'
PROVENANCE_KEY = 'auv_control.provenance'
COUNTS_KEY = 'auv_control.counts'  # custom_data: {"received": {topic: n}, "lost": {topic: n}}
DISCOVERY_PERIOD = 1.0  # s of wall time between graph checks
DRAIN_TIMEOUT = 1.0  # s of wall time spent at most on taking in-flight messages at shutdown
DEPTH = 1000  # subscription history: the recorder must not drop at lockstep rates

_QOS_REL = {ReliabilityPolicy.RELIABLE: QosReliability.RELIABLE,
            ReliabilityPolicy.BEST_EFFORT: QosReliability.BEST_EFFORT}
_QOS_DUR = {DurabilityPolicy.TRANSIENT_LOCAL: QosDurability.TRANSIENT_LOCAL,
            DurabilityPolicy.VOLATILE: QosDurability.VOLATILE}


def _profile(reliability: ReliabilityPolicy, durability: DurabilityPolicy) -> QoSProfile:
    # KEEP_ALL for reliable topics: the middleware then holds what the recorder has not taken
    # yet (and applies back-pressure) instead of overwriting it; depth only sizes transient-local.
    history = HistoryPolicy.KEEP_ALL if reliability == ReliabilityPolicy.RELIABLE else HistoryPolicy.KEEP_LAST
    return QoSProfile(depth=DEPTH, history=history, reliability=reliability, durability=durability)


def _bag_qos(p: QoSProfile) -> Qos:
    """rclpy profile -> rosbags' Qos (stored as the topic's offered_qos_profiles)."""
    zero = QosTime(0, 0)
    return Qos(QosHistory.KEEP_LAST, int(p.depth), _QOS_REL.get(p.reliability, QosReliability.RELIABLE),
               _QOS_DUR.get(p.durability, QosDurability.VOLATILE), zero, zero,
               QosLiveliness.AUTOMATIC, zero, False)


def message_class(msgtype: str) -> type:
    """'pkg/msg/Type' -> the rclpy message class."""
    pkg, _, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


def _has_leading_stamp(cls: type) -> bool:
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


def _supports_flush(writer: Writer) -> bool:
    s = writer.storage
    return all(hasattr(s, a) for a in ('close_chunk', 'chunk', 'bio')) and hasattr(s.chunk, 'msgs')


class Recorder(Node):
    """Raw subscriptions -> rosbags MCAP Writer; see the module docstring."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('recorder', **kwargs)
        self.done = False
        self.exit_code = 0
        self._closed = False
        self._writer: Writer | None = None
        stamp = datetime.now(timezone.utc).strftime('%Y%m%dT%H%M%S')
        output = self._declare('output', f'bags/run_{stamp}',
                               'Bag directory to create (must not exist); one per run')
        topics = self._declare('topics', [*CONTRACT_TOPICS],
                               'Topics to record (relative names resolve in the node namespace)')
        self.discover = self._declare('discover', True,
                                      'Also record new topics appearing in the namespace (1 s wall checks)')
        prov_text = self._declare('provenance', '{}',
                                  'JSON object: scenario, parameters, vehicle, controller, version, git')
        flush_period = self._declare('flush_period', 0.5,
                                     'Wall seconds between MCAP chunk flushes (bounds the loss on a kill)',
                                     lo=0.01, hi=60.0)
        self.provenance = self._provenance(prov_text, output, flush_period)
        self.path = Path(output)
        if self.path.exists():
            raise ConfigError(f"parameter 'output'={output!r} exists already: a bag directory is "
                              'never overwritten, pass a new one')

        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        text = json.dumps(self.provenance, sort_keys=True)
        self._writer.set_custom_data(PROVENANCE_KEY, text)
        try:
            self._writer.open()
        except Exception as err:  # noqa: BLE001 - any failure to create the bag is fatal
            self._writer = None
            raise ConfigError(f"parameter 'output'={output!r}: cannot create the bag: {err}") from None
        (self.path / 'provenance.json').write_text(text + '\n', encoding='utf-8')
        self._can_flush = _supports_flush(self._writer)
        if not self._can_flush:
            self.get_logger().warning('this rosbags version hides its MCAP chunks: chunks are '
                                      'written every 1 MiB only, a kill loses more')
        self._prov_conn = self._writer.add_connection(
            PROVENANCE_TOPIC, PROVENANCE_TYPE, typestore=self.typestore,
            offered_qos_profiles=[_bag_qos(QOS_LATCHED)])
        self._prov_data = bytes(self.typestore.serialize_cdr(
            self.typestore.types[PROVENANCE_TYPE](data=text), PROVENANCE_TYPE))
        self._prov_written = False

        self.counts: dict[str, int] = {}
        self.lost: dict[str, int] = {}  # the RMW's message-lost events (samples it dropped)
        self._lost_supported = True
        self._subs: dict[str, tuple[Any, QoSProfile]] = {}
        self._conns: dict[str, Any] = {}
        self._skipped: set[str] = set()
        self._wanted: dict[str, str | None] = {}  # resolved name -> type (None: from the graph)
        for name in topics:
            resolved = self.resolve_topic_name(name)
            self._wanted[resolved] = CONTRACT_TOPICS.get(name)
            if self._wanted[resolved] is not None:
                qos = QOS_LATCHED if name in LATCHED else QOS_DATA
                self._subscribe(resolved, self._wanted[resolved], _profile(qos.reliability, qos.durability))

        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(DISCOVERY_PERIOD, self._discover, clock=wall)
        self.create_timer(flush_period, self._flush, clock=wall)
        self.get_logger().info(f'recording {len(self._subs)} topics into {self.path} '
                               f'(discover={self.discover}, flush every {flush_period} s)')

    # --- parameters ------------------------------------------------------------------------
    def _declare(self, name: str, default, description: str, **limits):
        return declare_read_only(self, name, default, description, **limits)

    def _provenance(self, text: str, output: str, flush_period: float) -> dict[str, Any]:
        try:
            prov = json.loads(text or '{}')
        except json.JSONDecodeError as err:
            raise ConfigError(f"parameter 'provenance' is not JSON ({err.msg} at char {err.pos})") from None
        if not isinstance(prov, dict):
            raise ConfigError(f"parameter 'provenance' must be a JSON object, got {type(prov).__name__}")
        prov.setdefault('recorder', {
            'output': output, 'namespace': self.get_namespace(), 'flush_period': flush_period,
            'started_wall': datetime.now(timezone.utc).isoformat(timespec='seconds')})
        return prov

    # --- signals ---------------------------------------------------------------------------
    def install_signal_handlers(self) -> None:
        """Standalone process only: SIGINT/SIGTERM end the spin loop (run_node checks
        ``done``) while the context is still valid, so in-flight messages are drained before
        the writer closes. (A composed process keeps rclpy's handlers; ``destroy_node`` then
        drains while the context is still up.)"""
        uninstall_signal_handlers()
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._on_signal)

    def _on_signal(self, _signum: int, _frame: Any) -> None:
        self.done = True  # a second signal changes nothing: the drain is bounded anyway

    # --- subscriptions ---------------------------------------------------------------------
    def _subscribe(self, topic: str, msgtype: str, qos: QoSProfile) -> None:
        if msgtype not in self.typestore.fielddefs:
            if topic not in self._skipped:
                self._skipped.add(topic)
                self.get_logger().warning(f'not recording {topic}: type {msgtype} is not in the '
                                          'ROS 2 Jazzy typestore (no schema for the bag)')
            return
        try:
            cls = message_class(msgtype)
        except (ImportError, AttributeError, ValueError):
            if topic not in self._skipped:
                self._skipped.add(topic)
                self.get_logger().warning(f'not recording {topic}: cannot import {msgtype}')
            return
        if topic not in self._conns:
            self._conns[topic] = self._writer.add_connection(
                topic, msgtype, typestore=self.typestore, offered_qos_profiles=[_bag_qos(qos)])
            self.counts[topic] = 0
        conn = self._conns[topic]
        stamped = _has_leading_stamp(cls)
        callback = (lambda data, c=conn, s=stamped: self._on_message(c, s, data))
        events = SubscriptionEventCallbacks(message_lost=lambda info, t=topic: self._on_lost(t, info))
        try:
            sub = self.create_subscription(cls, topic, callback, qos, raw=True,
                                           event_callbacks=events if self._lost_supported else None)
        except UnsupportedEventTypeError:
            self._lost_supported = False
            self.get_logger().warning('this RMW reports no message-lost events: drops are visible only '
                                      'by comparing the counts with what was published')
            sub = self.create_subscription(cls, topic, callback, qos, raw=True)
        self._subs[topic] = (sub, qos)

    def _on_lost(self, topic: str, info: Any) -> None:
        n = int(getattr(info, 'total_count_change', 0) or 0) or 1
        self.lost[topic] = self.lost.get(topic, 0) + n
        self.get_logger().warning(f'{topic}: the middleware lost {n} message(s) before the recorder took '
                                  f'them ({self.lost[topic]} so far)', throttle_duration_sec=1.0)

    def _publisher_qos(self, topic: str, base: QoSProfile) -> QoSProfile:
        """A profile compatible with every current publisher (reliable and transient-local
        only when all of them offer it; transient-local only where ``base`` asks for it or
        for newly discovered latched topics)."""
        infos = self.get_publishers_info_by_topic(topic)
        rel, dur = base.reliability, base.durability
        if any(i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for i in infos):
            rel = ReliabilityPolicy.BEST_EFFORT
        if infos and any(i.qos_profile.durability == DurabilityPolicy.VOLATILE for i in infos):
            dur = DurabilityPolicy.VOLATILE
        return _profile(rel, dur)

    def _discover(self) -> None:
        ns = self.get_namespace().rstrip('/')
        for topic, types in self.get_topic_names_and_types():
            if topic == PROVENANCE_TOPIC or not types:
                continue
            if topic in self._subs:
                sub, qos = self._subs[topic]
                fit = self._publisher_qos(topic, qos)
                if (fit.reliability, fit.durability) != (qos.reliability, qos.durability):
                    self.get_logger().warning(f'{topic}: a publisher is incompatible with '
                                              f'{qos.reliability.name}/{qos.durability.name}: resubscribing')
                    self.destroy_subscription(sub)
                    self._subscribe(topic, self._conns[topic].msgtype, fit)
                continue
            if topic in self._skipped:
                continue
            if topic in self._wanted or (self.discover and (not ns or topic.startswith(ns + '/'))):
                if len(types) > 1:
                    self.get_logger().warning(f'{topic} has several types {types}: recording {types[0]}')
                latched = _profile(ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL)
                self._subscribe(topic, self._wanted.get(topic) or types[0],
                                self._publisher_qos(topic, latched))
                if topic in self._subs:
                    self.get_logger().info(f'recording {topic} ({types[0]})')

    # --- writing ---------------------------------------------------------------------------
    def _on_message(self, conn: Any, stamped: bool, data: bytes) -> None:
        t_ns = cdr_stamp_ns(data) if stamped else self.get_clock().now().nanoseconds
        if not self._prov_written:
            self._writer.write(self._prov_conn, t_ns, self._prov_data)
            self._prov_written = True
        self._writer.write(conn, t_ns, data)
        self.counts[conn.topic] += 1

    def _flush(self) -> None:
        if self._can_flush and self._writer is not None:
            flush_chunk(self._writer)

    def _drain(self) -> None:
        """Take what has already arrived (SIGINT/SIGTERM path: the context is still valid)."""
        executor = self.executor
        if executor is None or not self.context.ok():
            return
        deadline = time.monotonic() + DRAIN_TIMEOUT
        idle = 0
        while idle < 3 and time.monotonic() < deadline:
            before = sum(self.counts.values())
            executor.spin_once(timeout_sec=0.02)
            idle = idle + 1 if sum(self.counts.values()) == before else 0

    def close(self) -> None:
        """Drain, close the writer (metadata.yaml), log and write the counts. Idempotent."""
        if self._closed or self._writer is None:
            return
        self._closed = True
        try:
            self._drain()
        except Exception as err:  # noqa: BLE001 - closing the bag matters more
            self.get_logger().warning(f'drain at shutdown stopped: {err}')
        if not self._prov_written:
            self._writer.write(self._prov_conn, self.get_clock().now().nanoseconds, self._prov_data)
        tally = json.dumps({'received': self.counts, 'lost': self.lost,
                            'lost_events_supported': self._lost_supported}, sort_keys=True)
        self._writer.set_custom_data(COUNTS_KEY, tally)  # metadata.yaml and the MCAP metadata record
        try:
            self._writer.close()
        except Exception as err:  # noqa: BLE001
            raise BagError(f'{self.path}: closing the bag failed: {err}') from None
        finally:
            (self.path / 'counts.json').write_text(
                json.dumps(self.counts, indent=2, sort_keys=True) + '\n', encoding='utf-8')
        lines = ', '.join(f'{t}: {n}' for t, n in sorted(self.counts.items()))
        self.get_logger().info(f'closed {self.path} ({sum(self.counts.values())} messages; {lines})')
        if any(self.lost.values()):
            self.get_logger().error(f'{self.path}: the middleware lost messages before the recorder took '
                                    f'them: {dict(sorted(self.lost.items()))}')

    def destroy_node(self) -> None:
        self.close()
        super().destroy_node()


def _standalone() -> Recorder:
    node = Recorder()
    node.install_signal_handlers()
    return node


def main(args: list[str] | None = None) -> int:
    """Entry point ``recorder``: record until SIGINT/SIGTERM; exit code 2 on a bad parameter."""
    return run_node(_standalone, args)


if __name__ == '__main__':
    sys.exit(main())
