"""Bags as rosbag2 (Jazzy) writes them, on a recorded lockstep run:

* rosbags' rosbag2 Reader opens it through its metadata.yaml (``ros_distro: jazzy``, the
  provenance keys), and mcap's reader with the mcap_ros2 decoder opens the .mcap; every
  message decodes and the counts agree (metadata.yaml, the MCAP statistics, counts.json);
* the two times: ``publish_time`` is the header stamp (else the log time), ``log_time`` the
  recorder's sim clock at receipt (a /clock time);
* the analysis of the run equals that of the same messages rewritten with the recorder's
  former single time (log = publish) and with system-clock receive times (a recorder
  without use_sim_time): nothing reads the receive time where sim time is meant;
* replay works from either time base (``--time-base log`` and ``header``);
* `BagWriter` on its own (no ROS): both times and the distro read back.
"""
from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import yaml
from harness import ROOT, Listener, bringup, ros_env, use_domain
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.interfaces import QosDurability, QosReliability
from rosbags.rosbag2 import Reader, StoragePlugin
from rosbags.typesys import Stores, get_typestore

from auv_control.analysis.bag import read_messages, read_run
from auv_control.analysis.bag_format import COUNTS_KEY, PROVENANCE_KEY, PROVENANCE_TOPIC, RUN_STATUS_KEY
from auv_control.analysis.mcap_io import read_mcap
from auv_control.analysis.report import analyze_run
from auv_control.nodes.bag_io import BagWriter
from auv_control.nodes.replay import in_time_base

RECORD_DOMAIN, REPLAY_DOMAIN = 77, 78
DURATION = 2.0
NS = 1_000_000_000
WALL_T0_NS = 1_800_000_000 * NS  # a system-clock receive time (2027)


def _stamp_ns(msg) -> int:
    return int(msg.sec) * NS + int(msg.nanosec)


@pytest.fixture(scope='module')
def bag(tmp_path_factory) -> Path:
    """A short recorded IAGSTA run of the pushes scenario (the recorder with use_sim_time)."""
    tmp = tmp_path_factory.mktemp('compat')
    out = tmp / 'run'
    res = bringup('--scenario', 'pushes', '--duration', str(DURATION), '--record', str(out),
                  domain_id=RECORD_DOMAIN, log_dir=tmp / 'logs', wait=())
    assert res.returncode == 0, res.stderr
    return out


def _metadata(bag: Path) -> dict:
    return yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']


def test_rosbags_reader_opens_it_every_message_decodes_counts_match(bag):
    meta = _metadata(bag)
    assert meta['ros_distro'] == 'jazzy' and meta['version'] == 9 and meta['storage_identifier'] == 'mcap'
    assert {PROVENANCE_KEY, COUNTS_KEY, RUN_STATUS_KEY} <= set(meta['custom_data'])
    received = json.loads((bag / 'counts.json').read_text())['received']
    typestore = get_typestore(Stores.ROS2_JAZZY)
    seen: Counter[str] = Counter()
    with Reader(bag) as reader:  # through metadata.yaml
        assert reader.message_count == meta['message_count'] and reader.ros_distro == 'jazzy'
        for conn, _t, raw in reader.messages():
            typestore.deserialize_cdr(raw, conn.msgtype)
            seen[conn.topic] += 1
        assert dict(seen) == {c.topic: c.msgcount for c in reader.connections}
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
    assert {t: seen[t] for t in received} == received and seen[PROVENANCE_TOPIC] == 1
    assert set(seen) == {t for t, n in received.items() if n} | {PROVENANCE_TOPIC}
    for topic in ('/sensors/imu', '/odometry/ground_truth', '/controller/wrench', '/thrusters/command'):
        assert seen[topic] >= DURATION * 100, topic  # 100 Hz
    # each topic with the QoS its publishers offer
    assert all(qos[t] for t in seen), {t for t in seen if not qos[t]}
    for topic, durability in (('/sensors/imu', QosDurability.VOLATILE), ('/reference', QosDurability.TRANSIENT_LOCAL),
                              ('/simulator/status', QosDurability.TRANSIENT_LOCAL)):
        assert [(q.reliability, q.durability) for q in qos[topic]] == [(QosReliability.RELIABLE, durability)], topic


def test_mcap_reader_decodes_every_message_with_both_times(bag):
    meta = _metadata(bag)
    seen: Counter[str] = Counter()
    times: dict[str, list[tuple[int, int, int | None]]] = {}
    (path,) = bag.glob('*.mcap')
    with path.open('rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        assert summary.statistics.message_count == meta['message_count']
        (record,) = [m for m in reader.iter_metadata() if m.name == 'rosbag2']
        assert yaml.safe_load(record.metadata['serialized_metadata'])['ros_distro'] == 'jazzy'
        for _schema, channel, message, decoded in reader.iter_decoded_messages():
            seen[channel.topic] += 1
            header = getattr(decoded, 'header', None)
            stamp = (_stamp_ns(header.stamp) if header is not None and hasattr(header, 'stamp')
                     else _stamp_ns(decoded.clock) if channel.topic == '/clock' else None)
            times.setdefault(channel.topic, []).append((message.log_time, message.publish_time, stamp))
    assert dict(seen) == {t['topic_metadata']['name']: t['message_count'] for t in meta['topics_with_message_count']}
    clock = {lt for lt, _pt, _s in times['/clock']}
    for topic, rows in times.items():
        for log_time, publish_time, stamp in rows:
            assert publish_time == (log_time if stamp is None else stamp), topic
            assert log_time in clock | {0}, topic  # the recorder's sim clock at receipt
    assert all(lt == pt for lt, pt, _s in times['/clock'])
    # rosbag2's bag times follow log time (here equal to those of rosbags' metadata.yaml)
    assert summary.statistics.message_start_time == meta['starting_time']['nanoseconds_since_epoch']


def _rewrite(src: Path, dst: Path, log_time) -> None:
    """The messages of ``src`` in file order, written with ``log_time(index, message)`` as
    log time and their publish time (as the recorder writes, with the same QoS and custom data)."""
    raw = read_mcap(next(src.glob('*.mcap')))
    typestore = get_typestore(Stores.ROS2_JAZZY)
    with Reader(src) as reader:
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
    writer = BagWriter(dst, version=9, storage_plugin=StoragePlugin.MCAP)
    for key, value in (_metadata(src)['custom_data'] or {}).items():
        writer.set_custom_data(key, value)
    writer.open()
    conns = {}
    for i, (lt, topic, msgtype, data, pt) in enumerate(raw.order):
        if topic not in conns:
            conns[topic] = writer.add_connection(topic, msgtype, typestore=typestore, offered_qos_profiles=qos[topic])
        writer.write_times(conns[topic], log_time(i, lt, pt), pt, data)
    writer.close()


def _result(bag: Path):
    run = read_run(bag)
    res = analyze_run(run)
    return run, repr(dataclasses.replace(res, name='', path=''))


def _variant(bag: Path, out: Path, variant: str) -> Path:
    if variant == 'single time':  # the former recorder: log time = publish time
        _rewrite(bag, out, lambda i, lt, pt: pt)
    elif variant == 'system clock':  # a recorder without use_sim_time: system-clock receive times
        _rewrite(bag, out, lambda i, lt, pt: WALL_T0_NS + 37_000 * i)
    else:  # receive times running backwards, against the run: nothing may read them
        _rewrite(bag, out, lambda i, lt, pt: WALL_T0_NS - 37_000 * i)
    return out


@pytest.mark.parametrize('variant', ['single time', 'system clock', 'backwards'])
def test_the_analysis_does_not_depend_on_the_receive_time(bag, tmp_path, variant):
    other = _variant(bag, tmp_path / 'other', variant)
    a, ra = _result(bag)
    b, rb = _result(other)
    assert rb == ra
    for name in ('t_ns', 'eta', 'nu', 'eta_d'):
        np.testing.assert_array_equal(getattr(b, name), getattr(a, name))
    for name in ('tau', 'thrust', 'thrust_state', 'unmet'):
        np.testing.assert_array_equal(getattr(b, name).stamp_ns, getattr(a, name).stamp_ns)
        np.testing.assert_array_equal(getattr(b, name).values, getattr(a, name).values)
    assert b.internals.keys() == a.internals.keys() and b.counts == a.counts
    assert (b.run_status, b.lost, b.provenance, b.controller, b.warnings) == (
        a.run_status, a.lost, a.provenance, a.controller, a.warnings)
    assert len(a.t) >= DURATION * 100 and a.provenance['scenario'] == 'pushes'


def test_through_controller_follows_the_header_time_of_a_system_clock_bag(bag, tmp_path):
    """replay --through-controller groups the steps by header stamp: on a bag whose log times
    are system-clock receive times it reproduces the recorded wrench as on the bag itself."""
    other = _variant(bag, tmp_path / 'system_clock', 'system clock')
    out = tmp_path / 'replayed'
    res = _replay(str(other), '--through-controller', '--out', str(out))
    assert res.returncode == 0, res.stderr
    a, b = read_run(bag), read_run(out)
    assert len(b.tau) == len(a.tau) >= DURATION * 100
    np.testing.assert_array_equal(b.tau.stamp_ns, a.tau.stamp_ns)
    np.testing.assert_allclose(b.tau.values, a.tau.values, rtol=0, atol=1e-9)


def test_bag_writer_stores_both_times_and_the_distro(tmp_path):
    """BagWriter alone (no ROS): rosbags and mcap read back each message's two times, the
    index and the bag's time range follow log time, ros_distro is jazzy in both metadata."""
    typestore = get_typestore(Stores.ROS2_JAZZY)
    msgtype = 'std_msgs/msg/String'
    data = bytes(typestore.serialize_cdr(typestore.types[msgtype](data='x'), msgtype))
    times = [(5_000, 30), (6_000, 10), (7_000, 20)]  # (log, publish): publish out of log order
    writer = BagWriter(tmp_path / 'b', version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    conn = writer.add_connection('/s', msgtype, typestore=typestore)
    for log_time, publish_time in times:
        writer.write_times(conn, log_time, publish_time, data)
    writer.close()
    with Reader(tmp_path / 'b') as reader:
        assert [t for _c, t, _d in reader.messages()] == [lt for lt, _pt in times]
        assert (reader.ros_distro, reader.start_time, reader.end_time) == ('jazzy', 5_000, 7_001)
    with (tmp_path / 'b' / 'b.mcap').open('rb') as f:
        mcap = make_reader(f, decoder_factories=[DecoderFactory()])
        got = [(m.log_time, m.publish_time, d.data) for _s, _c, m, d in mcap.iter_decoded_messages()]
        (record,) = list(mcap.iter_metadata())
    assert got == [(lt, pt, 'x') for lt, pt in times]
    assert yaml.safe_load(record.metadata['serialized_metadata'])['ros_distro'] == 'jazzy'
    assert [(m.log_time, m.publish_time) for m in read_messages(tmp_path / 'b')[0]] == times


def test_time_bases_order_by_receive_or_header_time():
    from auv_control.analysis.mcap_io import BagMessage
    a = BagMessage(10, '/x', 't', b'a', 200)
    b = BagMessage(20, '/x', 't', b'b', 100)
    c = BagMessage(20, '/y', 't', b'c', 150)
    assert in_time_base([a, b, c], 'log') == [a, b, c]
    assert in_time_base([a, b, c], 'header') == [b, c, a]


def _replay(*args: str, timeout: float = 240.0) -> subprocess.CompletedProcess:
    cmd = [sys.executable, '-m', 'auv_control.nodes.replay', *args]
    return subprocess.run(cmd, env=ros_env(REPLAY_DOMAIN), cwd=ROOT, capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize('base', ['log', 'header'])
def test_replay_from_either_time_base(bag, base):
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu

    recorded = in_time_base(read_messages(bag)[0], base)
    topics = {'/clock': Clock, '/sensors/imu': Imu, '/odometry/ground_truth': Odometry}
    use_domain(REPLAY_DOMAIN)
    listener = Listener(topics)
    try:
        res = _replay(str(bag), '--time-base', base, '--topics', *topics, '--wait-for', 'test_listener')
        assert res.returncode == 0, res.stderr
        for topic, mtype in topics.items():
            want = [deserialize_message(m.data, mtype) for m in recorded if m.topic == topic]
            assert listener.wait_for(topic, len(want), timeout=30.0) == want, topic
    finally:
        listener.close()
    assert f'({base} time)' in res.stderr
    chosen = [m for m in recorded if m.topic in topics]
    t = [m.log_time if base == 'log' else m.publish_time for m in chosen]
    span = (t[-1] - t[0]) * 1e-9
    wall = float(res.stderr.rsplit(' in ', 1)[1].split()[0])
    assert span > 0.9 * DURATION and wall >= 0.95 * span  # the bag's timing in that base
