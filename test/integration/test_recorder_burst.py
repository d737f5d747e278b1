"""The recorder under a burst, and loss made visible.

1. A burst on three suite topics with the suite's publisher QoS, at a rate set by the machine:
   the test first runs a fixed CPU benchmark (:func:`cpu_benchmark`: the recorder's
   per-message Python work, a deque hand-over, a stamp read and a count, in one thread) and
   asks ``BURST_FRACTION`` of its operations per second as the total message rate of the
   burst (on this 2-core machine about 2e6 op/s, so about 3,000 msg/s: 3 topics x 1000 Hz,
   10x the suite's 100 Hz). A slow or loaded machine lowers the rate asked, not the standard:
   zero drops, every message in the bag, the counts (log, counts.json, metadata.yaml) agreeing.
2. Loss is never silent: the recorder is frozen (SIGSTOP) while a publisher with a small
   KEEP_LAST history publishes 16 MB past it, so the transport buffers overflow and the
   middleware overwrites what the recorder has not taken; the recorder's lost count (sequence
   gaps) must equal published - received exactly, in counts.json, metadata.yaml, its log, and
   as a warning of ``read_run``.
"""
from __future__ import annotations

import json
import os
import signal
import struct
import subprocess
import sys
import time
from collections import deque
from pathlib import Path

import pytest
import yaml
from harness import ROOT, domain, ros_env

DOMAIN = 96
BURST_FRACTION = 0.0015  # total msg/s asked per CPU-benchmark op/s
MAX_RATE = 2000.0  # Hz per topic at most (bounds the test's length on a fast machine)
SECONDS = 3.0
T0_NS = 1_000_000_000
DEADLINE = 60.0  # s of wall time: discovery, acknowledgements (safety nets only)


def cpu_benchmark(n: int = 200_000) -> float:
    """Operations per second of a fixed single-thread workload (best of 3)."""
    data = b'\x00\x01\x00\x00' + bytes(range(64))
    q: deque = deque()
    counts: dict[str, int] = {}
    best = float('inf')
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(n):
            q.append(('t', data))
            key, d = q.popleft()
            struct.unpack_from('<iI', d, 4)
            counts[key] = counts.get(key, 0) + 1
        best = min(best, time.perf_counter() - t0)
    return n / best


def _stamp(ns: int):
    from builtin_interfaces.msg import Time
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _start_recorder(tmp_path, name: str, *params: str):
    bag = tmp_path / name
    log = (tmp_path / f'{name}.log').open('w')
    proc = subprocess.Popen([sys.executable, '-m', 'auv_control.nodes.recorder', '--ros-args', '-p',
                             f'output:={bag}', '-p', 'discover:=false', *params],
                            env=ros_env(DOMAIN), cwd=ROOT, stdout=log, stderr=subprocess.STDOUT)
    return bag, log, proc


def _publisher_node(name: str):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain(DOMAIN))
    node = rclpy.create_node(name, context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    return ctx, node, ex


def _close(ctx, node, ex) -> None:
    import rclpy
    ex.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)


def _wait_subscribed(pubs, proc, ex, log) -> None:
    """Until every publisher has the recorder as subscriber and the recorder says it records."""
    deadline = time.monotonic() + DEADLINE
    while any(p.get_subscription_count() < 1 for p in pubs) or 'recording' not in Path(log.name).read_text():
        assert proc.poll() is None and time.monotonic() < deadline, 'recorder did not subscribe'
        ex.spin_once(timeout_sec=0.05)


def _stop(proc, log) -> None:
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=DEADLINE) == 0
    log.close()


@pytest.mark.alone  # the rate is scaled to the machine measured at the start: no other test's load may join
def test_a_burst_at_a_machine_scaled_rate_on_three_topics_is_recorded_without_drops(tmp_path, capsys):
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.duration import Duration
    from sensor_msgs.msg import JointState

    from auv_control.analysis.bag import read_run
    from auv_control.nodes.common import QOS_DATA

    ops = cpu_benchmark()
    types = {'odometry/ground_truth': Odometry, 'controller/wrench': WrenchStamped,
             'thrusters/command': JointState}
    rate = min(MAX_RATE, BURST_FRACTION * ops / len(types))  # Hz per topic
    n = int(rate * SECONDS)
    bag, log, proc = _start_recorder(tmp_path, 'bag')
    ctx, node, ex = _publisher_node('burst_publisher')
    try:
        pubs = {t: node.create_publisher(m, t, QOS_DATA) for t, m in types.items()}  # the suite's QoS
        _wait_subscribed(pubs.values(), proc, ex, log)
        odo, w, j = Odometry(), WrenchStamped(), JointState(name=[f't{i}' for i in range(6)])
        odo.pose.pose.orientation.w = 1.0
        start = time.monotonic()
        for k in range(n):
            odo.header.stamp = w.header.stamp = j.header.stamp = _stamp(T0_NS + k * 10_000_000)
            odo.pose.pose.position.z = float(k)
            w.wrench.force.z = float(k)
            j.effort = [float(k)] * 6
            pubs['odometry/ground_truth'].publish(odo)
            pubs['controller/wrench'].publish(w)
            pubs['thrusters/command'].publish(j)
            ahead = start + (k + 1) / rate - time.monotonic()
            if ahead > 0:
                time.sleep(ahead)
        elapsed = time.monotonic() - start
        for p in pubs.values():
            assert p.wait_for_all_acked(Duration(seconds=DEADLINE))
    finally:
        _close(ctx, node, ex)
    _stop(proc, log)
    out = (tmp_path / 'bag.log').read_text()

    run = read_run(bag)
    counts = json.loads((bag / 'counts.json').read_text())
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    custom = json.loads(meta['custom_data']['auv_control.counts'])
    rows = []
    for t in types:
        topic = '/' + t
        in_bag = run.counts.get(topic, 0)
        rows.append((topic, n, counts['received'][topic], in_bag, n - in_bag, counts['lost'][topic]))
    with capsys.disabled():
        print(f'\nburst: CPU benchmark {ops:.3g} op/s -> asked {rate:.0f} Hz per topic '
              f'({BURST_FRACTION:g} x benchmark in total); published {n} messages per topic on {len(types)} '
              f'topics in {elapsed:.2f} s ({n / elapsed:.0f} Hz per topic, {len(types) * n / elapsed:.0f} msg/s)')
        print('| topic | published | received (recorder) | in the bag (read_run) | dropped | lost (recorder) |')
        print('|---|---|---|---|---|---|')
        for r in rows:
            print('| ' + ' | '.join(str(x) for x in r) + ' |')
    assert n / elapsed >= 0.5 * rate, f'the test could only publish at {n / elapsed:.0f} Hz of {rate:.0f}'
    for topic, pub, rec, _in_bag, dropped, lost in rows:
        assert dropped == 0 and rec == pub and lost == 0, (topic, pub, rec, dropped, lost)
        assert custom['received'][topic] == pub and custom['lost'][topic] == 0
        assert f'{topic}: {pub}' in out
    assert 'lost 0 messages' in out
    assert len(run.t_ns) == n and run.eta[-1, 2] == n - 1  # every odometry stamp, in order
    assert run.tau.values[:, 2].tolist() == [float(k) for k in range(n)]
    assert not any('lost' in w for w in run.warnings)


def test_messages_the_middleware_overwrites_while_the_recorder_is_frozen_are_counted_as_lost(tmp_path):
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    from auv_control.analysis.bag import read_run

    topic = '/thrusters/command'
    small = QoSProfile(depth=5, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)
    bag, log, proc = _start_recorder(tmp_path, 'lossy', '-p', 'flush_period:=0.1')
    ctx, node, ex = _publisher_node('lossy_publisher')
    published = 0
    try:
        pub = node.create_publisher(JointState, topic, small)
        _wait_subscribed([pub], proc, ex, log)
        j = JointState(name=['t0'], effort=[0.0] * 1000)  # 8 kB: the frozen reader's buffers overflow

        def burst(count: int) -> None:
            nonlocal published
            for _ in range(count):
                j.header.stamp = _stamp(T0_NS + published * 10_000_000)
                pub.publish(j)
                published += 1

        for _ in range(4):  # 5 at a time: the 5-deep history must not overrun before the freeze
            burst(5)  # (under load it did: the tracker counts an overrun head as before the start)
            assert pub.wait_for_all_acked(_dur(DEADLINE))
        os.kill(proc.pid, signal.SIGSTOP)  # frozen: the 5-deep history overruns
        try:
            burst(2000)  # 16 MB
        finally:
            os.kill(proc.pid, signal.SIGCONT)
        burst(20)  # after the resume: the gap shows in the sequence numbers
        assert pub.wait_for_all_acked(_dur(DEADLINE))
    finally:
        _close(ctx, node, ex)
    _stop(proc, log)
    out = (tmp_path / 'lossy.log').read_text()

    counts = json.loads((bag / 'counts.json').read_text())
    received, lost = counts['received'][topic], counts['lost'][topic]
    assert lost > 0 and received + lost == published, counts  # exact: the publisher's own numbering
    assert counts['sequence_gaps'][topic] == lost
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert json.loads(meta['custom_data']['auv_control.counts'])['lost'][topic] == lost
    assert 'messages lost before the recorder took them' in out and str(lost) in out
    run = read_run(bag)
    assert run.lost is not None and run.lost[topic] == lost
    assert any(f'the recorder lost {lost} messages' in w for w in run.warnings)


def _dur(seconds: float):
    from rclpy.duration import Duration
    return Duration(seconds=seconds)
