"""viewer: serves the suite's topics to Foxglove over its WebSocket protocol (foxglove-sdk).

Each topic of auv_control.nodes.viewer_core.VIEW_TOPICS (parameter `topics`) is subscribed raw and
forwarded as the CDR bytes it arrived in, on a channel with the topic's ros2msg schema, so
Foxglove decodes it natively; the log time is the message's header stamp (sim time), else
the last /clock. Where no node publishes /tf (tf2_msgs is not importable in a pip-only venv),
the viewer serves `/tf` itself, built from `odometry/ground_truth`, and `/tf_static` with the
REP-156 static transforms (`tf_from_odometry`: auto | true | false). Latched topics are
re-sent to a client that subscribes after they came. Binds `host` (default 127.0.0.1) and
`port` (default 8765; 0: any free port, logged and on `viewer/port`).
"""
from __future__ import annotations

import threading

import foxglove
from foxglove import Channel, Schema
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from auv_control.config.node_params import ViewerParams
from auv_control.errors import ConfigError
from auv_control.nodes.bag_io import message_class
from auv_control.nodes.common import QOS_LATCHED, exit_node, run_node
from auv_control.nodes.params_bridge import NodeParams
from auv_control.nodes.viewer_core import (
    LATCHED_TOPICS,
    ODOMETRY_TOPIC,
    TF_TYPE,
    VIEW_TOPICS,
    has_leading_stamp,
    leading_stamp_ns,
    ros2msg_schema,
    schema_name,
    tf_from_odometry,
    tf_static_cdr,
)
from auv_control.nodes.viz import TFMessage

QOS_LIVE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                      durability=DurabilityPolicy.VOLATILE)


class _Latch(foxglove.ServerListener):
    """foxglove ServerListener: a client subscribing to a latched channel gets its last message."""

    def __init__(self) -> None:
        self.last: dict[int, tuple[Channel, bytes, int]] = {}
        self.lock = threading.Lock()

    def keep(self, channel: Channel, data: bytes, t_ns: int) -> None:
        with self.lock:
            self.last[channel.id()] = (channel, data, t_ns)

    def on_subscribe(self, client, channel) -> None:
        with self.lock:
            kept = self.last.get(channel.id)
        if kept is not None:
            ch, data, t_ns = kept
            ch.log(data, log_time=t_ns)

    def on_unsubscribe(self, client, channel) -> None:
        pass


class Viewer(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__('viewer', **kwargs)
        p = NodeParams(self, ViewerParams(topics=tuple(VIEW_TOPICS))).value
        host, port, mode = p.host, p.port, p.tf_from_odometry
        topics = [t for t in p.topics if t]
        unknown = [t for t in topics if t not in VIEW_TOPICS]
        if unknown:
            raise ConfigError(f'viewer: topics {unknown} are not served (known: {", ".join(VIEW_TOPICS)})')
        self.synth_tf = mode == 'true' or (mode == 'auto' and TFMessage is None)
        self.latch = _Latch()
        self.clock_ns = 0
        self.channels: dict[str, Channel] = {}
        for topic in topics:
            msgtype = VIEW_TOPICS[topic]
            self.channels[topic] = Channel(self.resolve_topic_name(topic), message_encoding='cdr', schema=Schema(
                name=schema_name(msgtype), encoding='ros2msg', data=ros2msg_schema(msgtype)))
        for topic in topics:
            msgtype = VIEW_TOPICS[topic]
            if msgtype == TF_TYPE and (self.synth_tf or TFMessage is None):
                continue  # served from the ground truth below
            qos = QOS_LATCHED if topic in LATCHED_TOPICS else QOS_LIVE
            self.create_subscription(message_class(msgtype), topic, self._forward(topic, msgtype), qos, raw=True)
        if self.synth_tf and '/tf' in self.channels and ODOMETRY_TOPIC not in self.channels:
            self.create_subscription(message_class(VIEW_TOPICS[ODOMETRY_TOPIC]), ODOMETRY_TOPIC,
                                     self._forward(ODOMETRY_TOPIC, VIEW_TOPICS[ODOMETRY_TOPIC], serve=False),
                                     QOS_LIVE, raw=True)
        try:
            self.server = foxglove.start_server(name='auv_control', host=host, port=port, server_listener=self.latch)
        except Exception as err:  # the SDK raises its own error types (address in use, bad host)
            raise ConfigError(f'viewer: cannot serve on {host}:{port}: {err}') from None
        if self.synth_tf and '/tf_static' in self.channels:
            self._log('/tf_static', tf_static_cdr(), 0)
        self.port = self.server.port
        self.create_publisher(String, 'viewer/port', QOS_LATCHED).publish(String(data=str(self.port)))
        self.get_logger().info(f'serving {len(self.channels)} topics to Foxglove on ws://{host}:{self.port} '
                               f'(/tf {"from the ground truth" if self.synth_tf else "forwarded"})')

    def _log(self, topic: str, data: bytes, t_ns: int) -> None:
        ch = self.channels[topic]
        if topic in LATCHED_TOPICS:
            self.latch.keep(ch, data, t_ns)
        ch.log(data, log_time=t_ns)

    def _forward(self, topic: str, msgtype: str, serve: bool = True):
        stamped = has_leading_stamp(msgtype)
        is_clock = topic == '/clock'
        odometry = topic == ODOMETRY_TOPIC and self.synth_tf and '/tf' in self.channels

        def on_message(data: bytes) -> None:
            t_ns = leading_stamp_ns(data) if stamped else self.clock_ns
            if is_clock:
                self.clock_ns = t_ns
            if serve:
                self._log(topic, data, t_ns)
            if odometry:
                stamp, tf = tf_from_odometry(data)
                self._log('/tf', tf, stamp)
        return on_message

    def destroy_node(self) -> None:
        server = getattr(self, 'server', None)
        if server is not None:
            server.stop()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    return run_node(Viewer, args)


if __name__ == '__main__':
    exit_node(main())
