"""recorder: every topic of the suite, written unchanged into an MCAP rosbag2 directory
(docs/recording.md has the whole design; the rosbag2 plumbing is `auv_control.nodes.bag_io`).

* Receive path: raw subscriptions (CDR bytes) whose callback is one deque append, on rclpy's
  EventsExecutor; a writer thread does the rest: the two times, the MCAP writer
  (`bag_io.BagWriter`), sequence bookkeeping, chunk flushes.
* Times, as rosbag2 (Jazzy) records them: ``log_time`` is the receive time (with
  use_sim_time the recorder's clock, i.e. the last /clock received; else the middleware's
  receive timestamp); ``publish_time`` is the header stamp (or a Clock's time), else the
  log time. The bag's ``ros_distro`` is ``jazzy``.
* QoS: each contract topic subscribed reliable with the durability its publishers offer,
  stored with the QoS they offer; reliable subscriptions are KEEP_ALL. The matched
  publishers go out on `handshake/matched` for the simulator's start-up handshake.
* No silent loss: losses are the gaps in the publishers' sequence numbers
  (`auv_control.analysis.sequence`), logged and stored in `counts.json` and the bag's
  `auv_control.counts` custom data; the last `simulator/status` in `auv_control.run_status`.
* Provenance: `provenance.json`, a latched `/auv_control/provenance` message (first in the
  bag, so it survives a kill once the first chunk is flushed), and the Writer's custom data.
* SIGINT/SIGTERM: drain what was received, empty the queue, close the writer
  (metadata.yaml), log and write the counts. After a SIGKILL `read_run` still reads every
  flushed chunk.
"""
from __future__ import annotations

import functools
import inspect
import json
import threading
import time
from collections import deque
from collections.abc import Callable
from datetime import datetime, timezone
from importlib.metadata import version
from pathlib import Path
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosbags.rosbag2 import StoragePlugin
from rosbags.typesys import Stores, get_typestore

from auv_control.analysis import bag_format as fmt
from auv_control.analysis.sequence import SequenceTracker
from auv_control.config.node_params import RecorderParams
from auv_control.errors import BagError, ConfigError
from auv_control.nodes import bag_io
from auv_control.nodes.common import QOS_DATA, QOS_LATCHED, exit_node, run_node
from auv_control.nodes.match_report import MatchReport
from auv_control.nodes.params_bridge import NodeParams

__all__ = ['Recorder', 'main']

DISCOVERY_PERIOD = 1.0  # s of wall time between graph checks
DRAIN_TIMEOUT = 1.0  # s of wall time spent at most on taking in-flight messages at shutdown
DRAIN_QUIET = 0.06  # s of wall time without a new message that end the drain
WRITER_POLL = 0.005  # s the writer thread sleeps when the queue is empty

# rclpy picks "message and info" for a callback that binds two arguments; the Python
# executors then call it with (msg, info), rclpy 7.1's EventsExecutor with ((msg, info),).
_TWO_ARGS = inspect.Signature([inspect.Parameter(n, inspect.Parameter.POSITIONAL_ONLY) for n in ('msg', 'info')])


def _receiver(append: Callable[[Any], None], key: str) -> Callable[..., None]:
    """The whole per-message Python work of the receive path: one deque append."""
    def on_message(*args: Any) -> None:
        append((key, args))
    on_message.__signature__ = _TWO_ARGS  # type: ignore[attr-defined]
    return on_message


class _Topic:
    """Writer-thread state of one recorded topic."""

    __slots__ = ('conn', 'msgtype', 'name', 'seq', 'stamped', 'status')

    def __init__(self, name: str, msgtype: str, stamped: bool, seq: SequenceTracker, status: bool) -> None:
        self.name, self.msgtype, self.stamped, self.seq, self.status = name, msgtype, stamped, seq, status
        self.conn: Any = None


class Recorder(Node):
    """Raw subscriptions -> a deque -> writer thread -> rosbags MCAP Writer; see the module
    docstring."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('recorder', **kwargs)
        self.done = False
        self.exit_code = 0
        self._closed = False
        self._writer: bag_io.BagWriter | None = None
        self._thread: threading.Thread | None = None
        stamp = datetime.now(timezone.utc).strftime('%Y%m%dT%H%M%S')
        p = NodeParams(self, RecorderParams(output=f'bags/run_{stamp}', topics=tuple(fmt.CONTRACT_TOPICS))).value
        output, topics, prov_text = p.output, p.topics, p.provenance
        self.discover, self.flush_period = p.discover, p.flush_period
        self.provenance = self._provenance(prov_text, output, self.flush_period)
        self.path = Path(output)
        if self.path.exists():
            raise ConfigError(f"parameter 'output'={output!r} exists already: a bag directory is "
                              'never overwritten, pass a new one')

        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        self._writer = bag_io.BagWriter(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        text = json.dumps(self.provenance, sort_keys=True)
        self._writer.set_custom_data(fmt.PROVENANCE_KEY, text)
        try:
            self._writer.open()
        except Exception as err:  # noqa: BLE001 - any failure to create the bag is fatal
            self._writer = None
            raise ConfigError(f"parameter 'output'={output!r}: cannot create the bag: {err}") from None
        (self.path / 'provenance.json').write_text(text + '\n', encoding='utf-8')
        self._can_flush = bag_io.supports_flush(self._writer)
        if not self._can_flush:
            self.get_logger().warning('this rosbags version hides its MCAP chunks: chunks are '
                                      'written every 1 MiB only, a kill loses more')
        self._prov_conn = self._writer.add_connection(
            fmt.PROVENANCE_TOPIC, fmt.PROVENANCE_TYPE, typestore=self.typestore,
            offered_qos_profiles=[bag_io.bag_qos(QOS_LATCHED)])
        self._prov_data = bytes(self.typestore.serialize_cdr(
            self.typestore.types[fmt.PROVENANCE_TYPE](data=text), fmt.PROVENANCE_TYPE))
        self._prov_written = False

        # shared between the executor thread (appends, events) and the writer thread
        self._queue: deque[tuple[str, tuple[Any, ...]]] = deque()
        self._lock = threading.Lock()  # the rosbags Writer
        self._stop = threading.Event()
        self._sim_time = bool(self.get_parameter('use_sim_time').value)
        self._last_clock: int | None = None
        self.run_status: str | None = None
        self.peak_queue = 0
        self.writer_error: str | None = None

        self.counts: dict[str, int] = {}
        self._topics: dict[str, _Topic] = {}
        self._subs: dict[str, tuple[Any, QoSProfile]] = {}
        self._mismatch: set[str] = set()  # topics with a QoS mismatch event: resubscribe
        self._skipped: set[str] = set()
        self._wanted: dict[str, str | None] = {}  # resolved name -> type (None: from the graph)
        self._clock_topic = self.resolve_topic_name('/clock')
        self._volatile_aux = {self.resolve_topic_name(t) for t in fmt.VOLATILE_TOPICS}
        self._status_topic = self.resolve_topic_name(fmt.STATUS_TOPIC)
        for name in topics:
            resolved = self.resolve_topic_name(name)
            self._wanted[resolved] = fmt.CONTRACT_TOPICS.get(name)
            msgtype = self._wanted[resolved]
            if msgtype is not None:
                # what the suite's publisher offers: transient-local history heals a late match
                dur = (DurabilityPolicy.TRANSIENT_LOCAL if name in fmt.LATCHED
                       else DurabilityPolicy.VOLATILE if name in fmt.VOLATILE_TOPICS else QOS_DATA.durability)
                base = bag_io.profile(ReliabilityPolicy.RELIABLE, dur)
                offered = [i.qos_profile for i in self.get_publishers_info_by_topic(resolved)]
                self._subscribe(resolved, msgtype, bag_io.compatible_profile(offered, base))

        self._thread = threading.Thread(target=self._write_loop, name='recorder-writer', daemon=True)
        self._thread.start()
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(DISCOVERY_PERIOD, self._discover, clock=wall)
        self._matched = MatchReport(self, self._publishers_matched)
        self.get_logger().info(f'recording {len(self._subs)} topics into {self.path} '
                               f'(discover={self.discover}, flush every {self.flush_period} s)')

    # --- parameters ------------------------------------------------------------------------
    def _provenance(self, text: str, output: str, flush_period: float) -> dict[str, Any]:
        try:
            prov = json.loads(text or '{}')
        except json.JSONDecodeError as err:
            raise ConfigError(f"parameter 'provenance' is not JSON ({err.msg} at char {err.pos})") from None
        if not isinstance(prov, dict):
            raise ConfigError(f"parameter 'provenance' must be a JSON object, got {type(prov).__name__}")
        sim = bool(self.get_parameter('use_sim_time').value)
        prov.setdefault('recorder', {
            'output': output, 'namespace': self.get_namespace(), 'flush_period': flush_period,
            'started_wall': datetime.now(timezone.utc).isoformat(timespec='seconds'),
            'log_time': fmt.LOG_TIME_SIM if sim else fmt.LOG_TIME_RECEIVED,
            'publish_time': fmt.PUBLISH_TIME, 'writer': f'rosbags {version("rosbags")}'})
        return prov

    # --- subscriptions (executor thread) ---------------------------------------------------
    def _subscribe(self, topic: str, msgtype: str, qos: QoSProfile) -> None:
        if msgtype not in self.typestore.fielddefs:
            if topic not in self._skipped:
                self._skipped.add(topic)
                self.get_logger().warning(f'not recording {topic}: type {msgtype} is not in the '
                                          'ROS 2 Jazzy typestore (no schema for the bag)')
            return
        try:
            cls = bag_io.message_class(msgtype)
        except (ImportError, AttributeError, ValueError):
            if topic not in self._skipped:
                self._skipped.add(topic)
                self.get_logger().warning(f'not recording {topic}: cannot import {msgtype}')
            return
        if topic not in self._topics:
            seq = SequenceTracker(functools.partial(self.count_publishers, topic))
            self._topics[topic] = _Topic(topic, msgtype, bag_io.has_leading_stamp(cls), seq,
                                         topic == self._status_topic)
            self.counts[topic] = 0
        callback = _receiver(self._queue.append, topic)
        events = SubscriptionEventCallbacks(incompatible_qos=lambda _info: self._on_mismatch(topic))
        sub = self.create_subscription(cls, topic, callback, qos, raw=True, event_callbacks=events)
        self._subs[topic] = (sub, qos)

    def _publishers_matched(self) -> dict[str, dict[str, int]]:
        """The recorder's side of the start-up handshake: publishers matched per data
        subscription (the volatile data topics; /rosout, /parameter_events and the like do
        not hold a run)."""
        return {'matched': {t: sub.get_publisher_count() for t, (sub, qos) in sorted(self._subs.items())
                            if qos.durability == DurabilityPolicy.VOLATILE and t not in self._volatile_aux}}

    def _on_mismatch(self, topic: str) -> None:
        self._mismatch.add(topic)  # fixed at the next discovery check (no warning: it is handled)

    def _discover(self) -> None:
        ns = self.get_namespace().rstrip('/')
        for topic, types in self.get_topic_names_and_types():
            if topic in (fmt.PROVENANCE_TOPIC, self._matched.topic) or not types:
                continue
            if topic in self._subs:
                sub, qos = self._subs[topic]
                offered = [i.qos_profile for i in self.get_publishers_info_by_topic(topic)]
                fit = bag_io.compatible_profile(offered, qos)
                if (fit.reliability, fit.durability) != (qos.reliability, qos.durability):
                    self.get_logger().info(f'{topic}: a publisher offers less than '
                                           f'{qos.reliability.name}/{qos.durability.name}: resubscribing '
                                           f'{fit.reliability.name}/{fit.durability.name}')
                    self.destroy_subscription(sub)
                    self._subscribe(topic, self._topics[topic].msgtype, fit)
                self._mismatch.discard(topic)
                continue
            if topic in self._skipped:
                continue
            if topic in self._wanted or (self.discover and (not ns or topic.startswith(ns + '/'))):
                if len(types) > 1:
                    self.get_logger().warning(f'{topic} has several types {types}: recording {types[0]}')
                latched = bag_io.profile(ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL)
                offered = [i.qos_profile for i in self.get_publishers_info_by_topic(topic)]
                self._subscribe(topic, self._wanted.get(topic) or types[0], bag_io.compatible_profile(offered, latched))
                if topic in self._subs:
                    self.get_logger().info(f'recording {topic} ({types[0]})')

    # --- writing (writer thread) -----------------------------------------------------------
    def _connection(self, t: _Topic) -> Any:
        """The bag connection of a topic, added at its first message with the QoS profiles
        its publishers offer (the subscription's own profile when none is visible)."""
        offered = [bag_io.bag_qos(i.qos_profile) for i in self.get_publishers_info_by_topic(t.name)]
        if not offered:
            offered = [bag_io.bag_qos(self._subs[t.name][1])]
        t.conn = self._writer.add_connection(t.name, t.msgtype, typestore=self.typestore,  # type: ignore[union-attr]
                                             offered_qos_profiles=offered)
        return t.conn

    def _receive_time(self, info: Any) -> int:
        """log_time as rosbag2 (Jazzy) records it: with use_sim_time the recorder's clock at
        receipt (the last /clock received before the message, this one included; the node
        clock before any), else the middleware's receive time (system clock)."""
        if self._sim_time:
            return self._last_clock if self._last_clock is not None else self.get_clock().now().nanoseconds
        received = info.get('received_timestamp', 0) if info else 0
        return int(received) if received > 0 else self.get_clock().now().nanoseconds

    def _write_batch(self) -> int:
        """Write what is queued now; returns the number of messages written."""
        q, topics, writer, n = self._queue, self._topics, self._writer, 0
        assert writer is not None
        with self._lock:
            while q:
                key, args = q.popleft()
                data, info = args[0] if len(args) == 1 else args
                t = topics[key]
                stamp = bag_io.cdr_stamp_ns(data) if t.stamped else None
                if key == self._clock_topic:
                    self._last_clock = stamp
                log_ns = self._receive_time(info)
                if not self._prov_written:
                    writer.write_times(self._prov_conn, log_ns, log_ns, self._prov_data)
                    self._prov_written = True
                writer.write_times(t.conn or self._connection(t), log_ns, log_ns if stamp is None else stamp, data)
                self.counts[key] += 1
                n += 1
                if t.seq.add(info.get('publication_sequence_number') if info else None):
                    self.get_logger().warning(f'{key}: {t.seq.lost} message(s) lost so far (gaps in the '
                                              'publisher\'s sequence numbers)', throttle_duration_sec=1.0)
                if t.status:
                    self.run_status = bag_io.string_data(data)
        return n

    def _write_loop(self) -> None:
        next_flush = time.monotonic() + self.flush_period
        try:
            while True:
                stopping = self._stop.is_set()
                self.peak_queue = max(self.peak_queue, len(self._queue))
                if not self._write_batch():
                    if stopping:
                        return
                    time.sleep(WRITER_POLL)
                if self._can_flush and time.monotonic() >= next_flush:
                    with self._lock:
                        bag_io.flush_chunk(self._writer)  # type: ignore[arg-type]
                    next_flush = time.monotonic() + self.flush_period
        except Exception as err:  # noqa: BLE001 - reported at close, and the process ends non-zero
            self.writer_error = f'{type(err).__name__}: {err}'
            self.exit_code = 1
            self.done = True

    def _drain(self) -> None:
        """Take what has already arrived (SIGINT/SIGTERM path: the context is still valid),
        until nothing new for DRAIN_QUIET s. Quiet is wall time, not a count of empty
        spins: composed (`bringup --compose`), a spin may run another node's callback, and the
        last step's messages give the other nodes several before the recorder's."""
        executor = self.executor
        if executor is None or not self.context.ok():
            return
        now = time.monotonic()
        deadline, changed = now + DRAIN_TIMEOUT, now
        while now < deadline and now - changed < DRAIN_QUIET:
            before = len(self._queue) + sum(self.counts.values())
            executor.spin_once(timeout_sec=0.02)
            now = time.monotonic()
            if len(self._queue) + sum(self.counts.values()) != before:
                changed = now

    def tally(self) -> dict[str, Any]:
        """Per-topic counts: received, lost (events + sequence gaps) and their parts."""
        gaps = {t: s.seq.lost for t, s in self._topics.items()}
        lost = {t: gaps.get(t, 0) for t in self.counts}
        return {'received': dict(self.counts), 'lost': lost,
                'sequence_gaps': gaps, 'before_start': {t: s.seq.before_start for t, s in self._topics.items()},
                'unnumbered': {t: s.seq.unnumbered for t, s in self._topics.items()},
                'peak_queue': self.peak_queue}

    def close(self) -> None:
        """Drain, stop the writer thread, close the writer (metadata.yaml), log and write the
        counts. Idempotent."""
        if self._closed or self._writer is None:
            return
        self._closed = True
        try:
            self._drain()
        except Exception as err:  # noqa: BLE001 - closing the bag matters more
            self.get_logger().warning(f'drain at shutdown stopped: {err}')
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        if self.writer_error is None and self._queue:  # the thread died: write the rest here
            self._write_batch()
        if self.writer_error:
            self.get_logger().error(f'{self.path}: writing the bag failed: {self.writer_error}')
        if not self._prov_written:
            now = self._receive_time(None)
            self._writer.write_times(self._prov_conn, now, now, self._prov_data)
        tally = self.tally()
        self._writer.set_custom_data(fmt.COUNTS_KEY, json.dumps(tally, sort_keys=True))
        if self.run_status is not None:
            self._writer.set_custom_data(fmt.RUN_STATUS_KEY, self.run_status)
        try:
            self._writer.close()
        except Exception as err:  # noqa: BLE001
            raise BagError(f'{self.path}: closing the bag failed: {err}') from None
        finally:
            (self.path / 'counts.json').write_text(json.dumps(tally, indent=2, sort_keys=True) + '\n',
                                                   encoding='utf-8')
        lines = ', '.join(f'{t}: {n}' for t, n in sorted(self.counts.items()))
        self.get_logger().info(f'closed {self.path} ({sum(self.counts.values())} messages; {lines}; '
                               f'peak queue {self.peak_queue})')
        lost = {t: n for t, n in sorted(tally['lost'].items()) if n}
        if lost:
            self.get_logger().error(f'{self.path}: messages lost before the recorder took them (gaps in the '
                                    f"publishers' sequence numbers): {lost}")
        else:
            self.get_logger().info(f'{self.path}: lost 0 messages')
        blind = sorted(t for t, n in tally['unnumbered'].items() if n)
        if blind:
            self.get_logger().warning(f'{self.path}: messages without sequence numbers on {blind}: losses '
                                      'there cannot be counted')

    def destroy_node(self) -> None:
        self.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Entry point ``recorder``: record until SIGINT/SIGTERM; exit code 2 on a bad parameter.
    A signal during start-up still leaves a complete (empty) bag."""
    return run_node(Recorder, args, defer_signals=True)


if __name__ == '__main__':
    exit_node(main())
