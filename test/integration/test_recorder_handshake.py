"""The start-up handshake's reports (data topics are volatile, docs/interfaces.md QoS).

A lockstep simulator does not take step 0 while a node in the graph reports fewer matched
endpoints on a data topic than the graph shows (a recorder: publishers; the controller:
subscriptions), or reports that it is still loading its kernels, and takes it once the report
catches up. Each side's report is also checked
on a real process (recorder, controller). Domain 76.
"""
from __future__ import annotations

import json
import subprocess
import sys
import time

import pytest
from geometry_msgs.msg import WrenchStamped
from harness import ROOT, ros_env, use_domain
from sensor_msgs.msg import Imu
from std_msgs.msg import String

from auv_control.analysis.bag_format import MATCHED_TOPIC
from auv_control.nodes.common import QOS_DATA, QOS_DATA_IN, QOS_LATCHED

DOMAIN = 76
SAFETY = 120.0  # s wall: a safety net for a loaded machine, never the outcome
HELD = 3.0      # s wall the blocked start is watched (10x the simulator's 0.3 s graph settle)


def _spin_until(executor, predicate, what: str, timeout: float = SAFETY) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, f'safety net: no {what} within {timeout} s'
        executor.spin_once(timeout_sec=0.05)


# side -> (the fake reporter, the real node reporting that side, what it reports on /controller/wrench)
SIDES = {'matched': ('/fake_recorder', 'auv_control.nodes.recorder', '/recorder'),
         'subscribers': ('/fake_controller', 'auv_control.nodes.controller', '/controller')}


@pytest.mark.parametrize('side', SIDES)
def test_the_simulator_takes_step_0_only_once_every_report_has_matched_the_graph(side, tmp_path):
    """`matched`: a recorder has not matched the wrench publisher the graph shows; `subscribers`:
    the controller's wrench publisher has not matched the subscription the graph shows (its
    answer to step 0 would not reach the bag)."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    fake_name, real_module, real_name = SIDES[side]
    use_domain(DOMAIN)
    rclpy.init()
    node = rclpy.create_node('test_gate')
    samples: list[Imu] = []
    reports: list[dict] = []
    node.create_subscription(Imu, 'sensors/imu', samples.append, QOS_DATA_IN)
    if side == 'matched':  # a data publisher in the graph
        node.create_publisher(WrenchStamped, 'controller/wrench', QOS_DATA)
    else:  # a data subscriber in the graph
        node.create_subscription(WrenchStamped, 'controller/wrench', lambda _m: None, QOS_DATA_IN)
    fake = node.create_publisher(String, MATCHED_TOPIC, QOS_LATCHED)
    other = node.create_publisher(String, MATCHED_TOPIC, QOS_LATCHED)  # a second reporter, matched from the start
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    log = open(tmp_path / 'nodes.log', 'w')
    sim = subprocess.Popen([sys.executable, '-m', 'auv_sim.nodes.simulator', '--ros-args', '-p', 'scenario:=nominal',
                            '-p', 'wait_for:=[test_gate]', '-p', 'duration:=1.0'],
                           env=ros_env(DOMAIN), cwd=ROOT, stdout=log, stderr=subprocess.STDOUT)
    real = None
    try:
        other.publish(String(data=json.dumps({'node': '/other', side: {}})))
        fake.publish(String(data=json.dumps({'node': fake_name, side: {'/controller/wrench': 0}})))
        _spin_until(executor, lambda: fake.get_subscription_count() > 0 and node.count_publishers('sensors/imu') > 0,
                    'simulator in the graph')
        t0 = time.monotonic()
        while time.monotonic() - t0 < HELD:
            executor.spin_once(timeout_sec=0.05)
        assert samples == [], f'step 0 was taken while {fake_name} had not matched /controller/wrench'

        fake.publish(String(data=json.dumps({'node': fake_name, side: {'/controller/wrench': 1}})))
        _spin_until(executor, lambda: len(samples) > 0, 'step 0 after the report caught up')
        assert samples[0].header.stamp.sec == 0 and samples[0].header.stamp.nanosec == 0
        log.flush()
        # both reports arrived at once and were kept: the gate opened on them, not on its timeout
        assert 'did not settle' not in (tmp_path / 'nodes.log').read_text()

        # the real node reports what its own endpoints have matched
        node.create_subscription(String, MATCHED_TOPIC, lambda m: reports.append(json.loads(m.data)), QOS_LATCHED)
        args = ['-p', f'output:={tmp_path / "bag"}'] if side == 'matched' else []
        real = subprocess.Popen([sys.executable, '-m', real_module, '--ros-args', *args],
                                env=ros_env(DOMAIN), cwd=ROOT, stdout=log, stderr=subprocess.STDOUT)

        def matched_all() -> bool:
            mine = [r for r in reports if r['node'] == real_name and side in r]  # after its 'loading' one
            want = ('/controller/wrench', '/sensors/imu') if side == 'matched' else ('/controller/wrench',)
            return bool(mine) and all(mine[-1][side].get(t) == 1 for t in want)
        _spin_until(executor, matched_all, f'a {real_name} report with /controller/wrench matched')
        last = [r for r in reports if r['node'] == real_name and side in r][-1][side]
        if side == 'matched':
            assert '/rosout' not in last and '/reference' not in last, last  # data topics only
        else:
            assert set(last) == {'/controller/wrench', '/controller/internals'}, last
    finally:
        _end(sim, real)
        log.close()
        node.destroy_node()
        rclpy.try_shutdown()


def _end(*procs) -> None:
    """Terminate the started processes (None: not started) and reap them; kill after 20 s."""
    started = [p for p in procs if p is not None]
    for p in started:
        if p.poll() is None:
            p.terminate()
    for p in started:
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()

def test_a_node_still_loading_its_kernels_holds_step_0(tmp_path):
    """A report ``{"loading": true}`` (a node being built: its kernels load or compile) holds
    step 0 until the node's counts follow, and the simulator says what it waits for."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    use_domain(DOMAIN)
    rclpy.init()
    node = rclpy.create_node('test_gate')
    samples: list[Imu] = []
    node.create_subscription(Imu, 'sensors/imu', samples.append, QOS_DATA_IN)
    fake = node.create_publisher(String, MATCHED_TOPIC, QOS_LATCHED)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    log = open(tmp_path / 'nodes.log', 'w')
    sim = subprocess.Popen([sys.executable, '-m', 'auv_sim.nodes.simulator', '--ros-args', '-p', 'scenario:=nominal',
                            '-p', 'wait_for:=[test_gate]', '-p', 'duration:=1.0'],
                           env=ros_env(DOMAIN), cwd=ROOT, stdout=log, stderr=subprocess.STDOUT)
    try:
        fake.publish(String(data=json.dumps({'node': '/fake_allocator', 'loading': True})))
        _spin_until(executor, lambda: fake.get_subscription_count() > 0 and node.count_publishers('sensors/imu') > 0,
                    'simulator in the graph')
        t0 = time.monotonic()
        while time.monotonic() - t0 < HELD:
            executor.spin_once(timeout_sec=0.05)
        said = 'step 0 waits for /fake_allocator: it is still loading'  # after 2 s of it (SAY_LOADING)
        _spin_until(executor, lambda: said in (tmp_path / 'nodes.log').read_text(), 'the wait logged')
        assert samples == [], 'step 0 was taken while /fake_allocator was still loading its kernels'

        fake.publish(String(data=json.dumps({'node': '/fake_allocator', 'subscribers': {}})))
        _spin_until(executor, lambda: len(samples) > 0, 'step 0 once the node is built')
        assert samples[0].header.stamp.sec == 0 and samples[0].header.stamp.nanosec == 0
    finally:
        _end(sim)
        log.close()
        node.destroy_node()
        rclpy.try_shutdown()
