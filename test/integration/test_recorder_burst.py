"""The recorder under a burst (issue 4): a known number of messages published at >= 1000 Hz per
topic (10x the suite's 100 Hz) on three suite topics, for a few seconds, with the suite's
publisher QoS; the bag (read with auv_control.analysis.bag.read_run) must hold every one, and
the recorder's own counts (log, counts.json, metadata.yaml custom data) must agree."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest
import yaml

from harness import domain, ROOT, ros_env

DOMAIN = 96
RATE = float(os.environ.get('AUV_BURST_RATE', '1000'))  # Hz per topic (>= 10x the suite's 100 Hz)
SECONDS = 3.0
N = int(RATE * SECONDS)
T0_NS = 1_000_000_000


def _stamp(ns: int):
    from builtin_interfaces.msg import Time
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def test_a_1000_hz_burst_on_three_topics_is_recorded_without_drops(tmp_path, capsys):
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.duration import Duration
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState

    from auv_control.analysis.bag import read_run
    from auv_control.nodes.common import QOS_DATA

    bag = tmp_path / 'bag'
    log = (tmp_path / 'recorder.log').open('w')
    proc = subprocess.Popen([sys.executable, '-m', 'auv_control.nodes.recorder', '--ros-args', '-p',
                             f'output:={bag}', '-p', 'discover:=false'],
                            env=ros_env(DOMAIN), cwd=ROOT, stdout=log, stderr=subprocess.STDOUT)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain(DOMAIN))
    node = rclpy.create_node('burst_publisher', context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    try:
        types = {'odometry/ground_truth': Odometry, 'controller/wrench': WrenchStamped,
                 'thrusters/command': JointState}
        pubs = {t: node.create_publisher(m, t, QOS_DATA) for t, m in types.items()}  # the suite's QoS
        deadline = time.monotonic() + 20
        while any(p.get_subscription_count() < 1 for p in pubs.values()):
            assert proc.poll() is None and time.monotonic() < deadline, 'recorder did not subscribe'
            ex.spin_once(timeout_sec=0.05)
        odo, w, j = Odometry(), WrenchStamped(), JointState(name=[f't{i}' for i in range(6)])
        odo.pose.pose.orientation.w = 1.0
        start = time.monotonic()
        for k in range(N):
            ns = T0_NS + k * 10_000_000
            stamp = _stamp(ns)
            odo.header.stamp = w.header.stamp = j.header.stamp = stamp
            odo.pose.pose.position.z = float(k)
            w.wrench.force.z = float(k)
            j.effort = [float(k)] * 6
            pubs['odometry/ground_truth'].publish(odo)
            pubs['controller/wrench'].publish(w)
            pubs['thrusters/command'].publish(j)
            ahead = start + (k + 1) / RATE - time.monotonic()
            if ahead > 0:
                time.sleep(ahead)
        elapsed = time.monotonic() - start
        for p in pubs.values():
            assert p.wait_for_all_acked(Duration(seconds=20))
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=30) == 0
    log.close()
    out = (tmp_path / 'recorder.log').read_text()

    run = read_run(bag)
    counts = json.loads((bag / 'counts.json').read_text())
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    custom = json.loads(meta['custom_data']['auv_control.counts'])
    rate = N / elapsed
    rows = []
    for t in types:
        topic = '/' + t
        in_bag = run.counts.get(topic, 0)
        rows.append((topic, N, counts[topic], in_bag, N - in_bag, custom['lost'].get(topic, 0)))
    with capsys.disabled():
        print(f'\nburst: {N} messages per topic on {len(types)} topics in {elapsed:.2f} s '
              f'({rate:.0f} Hz per topic, {len(types) * rate:.0f} msg/s in total)')
        print('| topic | published | received (recorder) | in the bag (read_run) | dropped | lost events |')
        print('|---|---|---|---|---|---|')
        for r in rows:
            print('| ' + ' | '.join(str(x) for x in r) + ' |')
    assert rate >= RATE * 0.9, f'the test could only publish at {rate:.0f} Hz'
    for topic, pub, rec, in_bag, dropped, lost in rows:
        assert dropped == 0 and rec == pub and lost == 0, (topic, pub, rec, in_bag)
        assert custom['received'][topic] == pub
        assert f'{topic}: {pub}' in out
    assert len(run.t_ns) == N and run.eta[-1, 2] == N - 1  # every odometry stamp, in order
    assert run.tau.values[:, 2].tolist() == [float(k) for k in range(N)]
