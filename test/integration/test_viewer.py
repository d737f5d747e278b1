"""The viewer over the real graph: a Foxglove WebSocket client (websocket-client, the
protocol by hand) lists the channels of a lockstep run, subscribes to the ground truth, TF,
the robot description, the path and the thrust arrows, and decodes what it receives with
mcap-ros2-support's CDR decoder from the schemas the server advertised. Values must equal
those in the run's bag."""
from __future__ import annotations

import json
import socket
import struct
import subprocess
import threading
import time

import numpy as np
import websocket
from harness import ros_env, start_bringup, stop_bringup, use_domain
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from auv_control.guidance.scenario import load_scenario
from auv_control.model.urdf import robot_description
from auv_control.model.vehicle import load_vehicle

DOMAIN = 90
WANTED = ('/odometry/ground_truth', '/tf', '/tf_static', '/robot_description', '/reference/path',
          '/thrusters/markers')
SUBPROTOCOL = 'foxglove.sdk.v1'  # foxglove-sdk 0.30's subprotocol (the app speaks it)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


class FoxgloveClient:
    """Collects the advertised channels and the message data of its subscriptions."""

    def __init__(self, url: str, deadline: float) -> None:
        while True:
            try:
                self.ws = websocket.create_connection(url, subprotocols=[SUBPROTOCOL], timeout=5)
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)
        self.channels: dict[int, dict] = {}
        self.subscribed: dict[int, int] = {}  # subscription id -> channel id
        self.messages: dict[str, list[tuple[int, bytes]]] = {}
        self.lock = threading.Lock()
        self.closed = threading.Event()

    def receive_advertisements(self, topics: tuple[str, ...], deadline: float) -> None:
        while {c['topic'] for c in self.channels.values()} < set(topics) and time.monotonic() < deadline:
            self._receive()

    def _receive(self) -> bool:
        """Take one data frame (pings are answered inside recv_data); False once closed."""
        opcode, data = self.ws.recv_data()
        if opcode == websocket.ABNF.OPCODE_CLOSE:
            return False
        self._handle(data.decode() if opcode == websocket.ABNF.OPCODE_TEXT else data)
        return True

    def subscribe(self, topics: tuple[str, ...]) -> None:
        subs = []
        for cid, c in self.channels.items():
            if c['topic'] in topics:
                sid = len(self.subscribed) + 1
                self.subscribed[sid] = cid
                subs.append({'id': sid, 'channelId': cid})
        self.ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subs}))

    def _handle(self, frame) -> None:
        if isinstance(frame, str):
            msg = json.loads(frame)
            if msg.get('op') == 'advertise':
                for c in msg['channels']:
                    self.channels[c['id']] = c
            return
        if frame and frame[0] == 1:  # message data: opcode, uint32 subscription, uint64 log time, payload
            sid, log_time = struct.unpack_from('<IQ', frame, 1)
            topic = self.channels[self.subscribed[sid]]['topic']
            with self.lock:
                self.messages.setdefault(topic, []).append((log_time, bytes(frame[13:])))

    def run(self) -> None:
        self.ws.settimeout(1.0)
        while not self.closed.is_set():
            try:
                if not self._receive():  # the server closed the connection
                    break
            except websocket.WebSocketTimeoutException:
                continue
            except (websocket.WebSocketConnectionClosedException, OSError):
                break

    def decoded(self, topic: str) -> list[tuple[int, object]]:
        c = next(c for c in self.channels.values() if c['topic'] == topic)
        assert (c['encoding'], c['schemaEncoding']) == ('cdr', 'ros2msg')
        decode = DecoderFactory().decoder_for('cdr', Schema(id=1, name=c['schemaName'], encoding='ros2msg',
                                                             data=c['schema'].encode()))
        with self.lock:
            return [(t, decode(data)) for t, data in self.messages.get(topic, [])]


def test_a_foxglove_client_receives_decodable_channels_equal_to_the_bag(tmp_path):
    import rclpy
    port = _free_port()
    bag = tmp_path / 'bag'
    proc = start_bringup('--scenario', 'nominal', '--duration', '3.0', '--record', str(bag), '--viewer', str(port),
                         '--wait-for', 'view_client', domain_id=DOMAIN, log_dir=tmp_path / 'logs')
    ctx = rclpy.Context()
    try:
        deadline = time.monotonic() + 120.0  # wall safety net only: start-up under load
        client = FoxgloveClient(f'ws://127.0.0.1:{port}', deadline)
        client.receive_advertisements(WANTED, deadline)
        topics = {c['topic']: c for c in client.channels.values()}
        assert set(WANTED) <= set(topics), sorted(topics)
        assert topics['/odometry/ground_truth']['schemaName'] == 'nav_msgs/msg/Odometry'
        assert topics['/tf']['schemaName'] == 'tf2_msgs/msg/TFMessage'
        client.subscribe(WANTED)
        reader = threading.Thread(target=client.run, daemon=True)
        reader.start()
        # the run starts once this node exists: the subscriptions are in place by then
        use_domain(DOMAIN)
        rclpy.init(context=ctx)
        node = rclpy.create_node('view_client', context=ctx)
        code = proc.wait(timeout=300)
        client.closed.set()
        reader.join(timeout=10)
        node.destroy_node()
    finally:
        stop_bringup(proc)
        if ctx.ok():
            rclpy.shutdown(context=ctx)
    assert code == 0, proc.stderr.read()

    odom = client.decoded('/odometry/ground_truth')
    assert len(odom) > 100  # 3 s at 100 Hz, nearly all of it
    bagged = {}
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        conns = [c for c in r.connections if c.topic == '/odometry/ground_truth']
        for c, _t, raw in r.messages(connections=conns):
            m = r.deserialize(raw, c.msgtype)
            p = m.pose.pose.position
            bagged[m.header.stamp.sec * 10**9 + m.header.stamp.nanosec] = (p.x, p.y, p.z)
    for log_time, m in odom:
        stamp = m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
        assert log_time == stamp  # log time: the sim stamp
        p = m.pose.pose.position
        assert (p.x, p.y, p.z) == bagged[stamp]

    tf = client.decoded('/tf')
    assert len(tf) > 100
    for _t, m in tf:
        (ts,) = m.transforms
        assert (ts.header.frame_id, ts.child_frame_id) == ('odom', 'base_link')
        x, y, z = bagged[ts.header.stamp.sec * 10**9 + ts.header.stamp.nanosec]
        tr = ts.transform.translation
        assert np.allclose([tr.x, tr.y, tr.z], [y, x, -z], atol=1e-9)  # NED -> ENU
    (_, static), *_ = client.decoded('/tf_static')
    assert {(t.header.frame_id, t.child_frame_id) for t in static.transforms} == {
        ('odom', 'odom_ned'), ('base_link', 'base_link_fsd')}

    vehicle = load_vehicle(load_scenario('nominal').vehicle)
    (_, desc), *_ = client.decoded('/robot_description')
    assert desc.data == robot_description(vehicle)
    (_, path), *_ = client.decoded('/reference/path')
    assert path.header.frame_id == 'odom_ned' and len(path.poses) == 101
    markers = client.decoded('/thrusters/markers')
    assert markers and all(len(m.markers) == vehicle.thrusters.n for _t, m in markers)
    assert {mk.header.frame_id for _t, m in markers for mk in m.markers} == {'base_link_fsd'}


def _viewer(*ros_args: str) -> subprocess.CompletedProcess:
    import sys
    return subprocess.run([sys.executable, '-m', 'auv_control.runtime.entry', 'viewer', '--ros-args', *ros_args],
                          env=ros_env(DOMAIN + 1), capture_output=True, text=True, timeout=120)


def test_a_port_in_use_and_an_unknown_topic_are_clear_errors():
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        s.listen()
        res = _viewer('-p', f'port:={s.getsockname()[1]}')
    assert res.returncode == 2
    assert 'cannot serve on 127.0.0.1' in res.stderr and 'Address already in use' in res.stderr
    res = _viewer('-p', 'topics:=[sensors/depth]')
    assert res.returncode == 2 and "['sensors/depth'] are not served" in res.stderr
