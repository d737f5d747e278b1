"""The start-up handshake with recorders (data topics are volatile, docs/interfaces.md QoS).

A lockstep simulator does not take step 0 while a recorder in the graph reports fewer
matched publishers on a data topic than the graph shows, and takes it once the report
catches up. The recorder side (its report from its own subscriptions) is checked on a real
recorder process. Domain 76.
"""
from __future__ import annotations

import json
import subprocess
import sys
import time

from geometry_msgs.msg import WrenchStamped
from harness import ROOT, ros_env, use_domain
from sensor_msgs.msg import Imu
from std_msgs.msg import String

from auv_control.bag_format import MATCHED_TOPIC
from auv_control.nodes.common import QOS_DATA, QOS_DATA_IN, QOS_LATCHED

DOMAIN = 76
SAFETY = 120.0  # s wall: a safety net for a loaded machine, never the outcome
HELD = 3.0      # s wall the blocked start is watched (10x the simulator's 0.3 s graph settle)


def _spin_until(executor, predicate, what: str, timeout: float = SAFETY) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, f'safety net: no {what} within {timeout} s'
        executor.spin_once(timeout_sec=0.05)


def test_the_simulator_takes_step_0_only_once_every_recorder_has_matched_every_publisher(tmp_path):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    use_domain(DOMAIN)
    rclpy.init()
    node = rclpy.create_node('test_gate')
    samples: list[Imu] = []
    reports: list[dict] = []
    node.create_subscription(Imu, 'sensors/imu', samples.append, QOS_DATA_IN)
    node.create_publisher(WrenchStamped, 'controller/wrench', QOS_DATA)  # a data publisher in the graph
    fake = node.create_publisher(String, MATCHED_TOPIC, QOS_LATCHED)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    log = open(tmp_path / 'nodes.log', 'w')
    sim = subprocess.Popen([sys.executable, '-m', 'auv_sim.nodes.simulator', '--ros-args', '-p', 'scenario:=nominal',
                            '-p', 'wait_for:=[test_gate]', '-p', 'duration:=1.0'],
                           env=ros_env(DOMAIN), cwd=ROOT, stdout=log, stderr=subprocess.STDOUT)
    rec = None
    try:
        fake.publish(String(data=json.dumps({'node': '/fake_recorder', 'matched': {'/controller/wrench': 0}})))
        _spin_until(executor, lambda: fake.get_subscription_count() > 0 and node.count_publishers('sensors/imu') > 0,
                    'simulator in the graph')
        t0 = time.monotonic()
        while time.monotonic() - t0 < HELD:
            executor.spin_once(timeout_sec=0.05)
        assert samples == [], 'step 0 was taken while a recorder had not matched /controller/wrench'

        fake.publish(String(data=json.dumps({'node': '/fake_recorder', 'matched': {'/controller/wrench': 1}})))
        _spin_until(executor, lambda: len(samples) > 0, 'step 0 after the report caught up')
        assert samples[0].header.stamp.sec == 0 and samples[0].header.stamp.nanosec == 0

        # a real recorder reports what its own subscriptions have matched
        node.create_subscription(String, MATCHED_TOPIC, lambda m: reports.append(json.loads(m.data)), QOS_LATCHED)
        rec = subprocess.Popen([sys.executable, '-m', 'auv_control.nodes.recorder', '--ros-args',
                                '-p', f'output:={tmp_path / "bag"}'],
                               env=ros_env(DOMAIN), cwd=ROOT, stdout=log, stderr=subprocess.STDOUT)

        def matched_all() -> bool:
            mine = [r for r in reports if r['node'] == '/recorder']
            return bool(mine) and mine[-1]['matched'].get('/controller/wrench') == 1 \
                and mine[-1]['matched'].get('/sensors/imu') == 1
        _spin_until(executor, matched_all, 'a recorder report with /controller/wrench and /sensors/imu matched')
        last = [r for r in reports if r['node'] == '/recorder'][-1]['matched']
        assert '/rosout' not in last and '/reference' not in last, last  # data topics only
    finally:
        for p in (sim, rec):
            if p is not None and p.poll() is None:
                p.terminate()
        for p in (sim, rec):
            if p is not None:
                try:
                    p.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
        log.close()
        node.destroy_node()
        rclpy.try_shutdown()
