"""trajectory_generator and disturbance_injector as real processes over real DDS.

Each test runs on a ROS domain of its own (harness.domain), localhost discovery
only. The test side is an rclpy node in this process with its own context; every wait has a
deadline.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from contextlib import contextmanager
from itertools import count
from pathlib import Path

import numpy as np
import pytest
from harness import domain as claim_domain

rclpy = pytest.importorskip('rclpy')

from geometry_msgs.msg import Vector3Stamped, WrenchStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult  # noqa: E402
from rcl_interfaces.srv import SetParameters  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.signals import SignalHandlerOptions  # noqa: E402
from rclpy.task import Future  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from trajectory_msgs.msg import MultiDOFJointTrajectory  # noqa: E402

from auv_control.model.kinematics import euler_from_quat, quat_from_euler, rotation_from_quat, wrap_angle  # noqa: E402
from auv_control.nodes.common import QOS_DATA, QOS_DATA_IN, ns_to_stamp, stamp_to_ns  # noqa: E402
from auv_sim.scenario import load_scenario  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
DEADLINE = 30.0  # s, for every wait (discovery is slow on a loaded 2-core machine)
PERIOD_NS = 10_000_000
_DOMAINS = count()  # one nominal id per test


# --- fixtures and helpers --------------------------------------------------------------

@pytest.fixture
def ros_env(monkeypatch) -> dict[str, str]:
    """Give the test its own ROS domain (os.environ, for this process) and the child env."""
    monkeypatch.setenv('ROS_DOMAIN_ID', str(claim_domain(next(_DOMAINS))))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    return dict(os.environ, AMENT_PREFIX_PATH=os.environ.get('AMENT_PREFIX_PATH', sys.prefix),
                PYTHONPATH=str(ROOT), PYTHONUNBUFFERED='1')


class NodeProcess:
    """A node module started as `python -m`; output goes to files (no pipe can fill up)."""

    def __init__(self, module: str, params: dict[str, str], env: dict[str, str], logdir: Path) -> None:
        cmd = [sys.executable, '-m', module, '--ros-args']
        for k, v in params.items():
            cmd += ['-p', f'{k}:={v}']
        name = module.rsplit('.', 1)[-1]
        self.out_path, self.err_path = logdir / f'{name}.out', logdir / f'{name}.err'
        with self.out_path.open('wb') as out, self.err_path.open('wb') as err:
            self.proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=out, stderr=err)

    def stop(self, sig: int = signal.SIGINT) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            return self.proc.wait(timeout=DEADLINE)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            raise

    @property
    def stderr(self) -> str:
        return self.err_path.read_text()


@pytest.fixture
def start(ros_env, tmp_path):
    """start(module, **params) -> NodeProcess; at teardown any still running is SIGINTed and
    must exit 0 without a traceback."""
    procs: list[NodeProcess] = []

    def _start(module: str, **params: str) -> NodeProcess:
        p = NodeProcess(module, params, ros_env, tmp_path)
        procs.append(p)
        return p

    yield _start
    for p in procs:
        if p.proc.poll() is None:
            assert p.stop() == 0, p.stderr
            assert 'Traceback' not in p.stderr, p.stderr


@contextmanager
def ros_node(name: str = 'tester', **kwargs):
    """An rclpy node in this process with its own context, destroyed in every case."""
    ctx = rclpy.Context()
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    node = executor = None
    try:
        node = rclpy.create_node(name, context=ctx, **kwargs)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        yield node, executor
    finally:
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def spin_until(executor, predicate, timeout: float = DEADLINE, what: str = 'condition', resend=None) -> None:
    """Spin until ``predicate()``; ``resend()`` (if given) every 0.1 s meanwhile: the first
    message to a node that the test's publisher has matched can still be lost while the
    node's subscription has not matched the publisher yet (matching is not symmetric)."""
    deadline = time.monotonic() + timeout
    sent = time.monotonic()
    while not predicate():
        assert time.monotonic() < deadline, f'timed out after {timeout} s waiting for {what}'
        executor.spin_once(timeout_sec=0.02)
        if resend is not None and time.monotonic() - sent >= 0.1:
            resend()
            sent = time.monotonic()


def spin_for(executor, seconds: float) -> None:
    """Bounded spin, only to show that something does *not* happen."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.02)


def odometry(t_ns: int, eta: np.ndarray) -> Odometry:
    msg = Odometry()
    msg.header.stamp = ns_to_stamp(t_ns)
    msg.header.frame_id = 'odom_ned'
    msg.child_frame_id = 'base_link_fsd'
    p = msg.pose.pose
    p.position.x, p.position.y, p.position.z = (float(v) for v in eta[:3])
    q = quat_from_euler(*eta[3:])
    p.orientation.w, p.orientation.x, p.orientation.y, p.orientation.z = (float(v) for v in q)
    return msg


def R_of(msg: Odometry) -> np.ndarray:
    o = msg.pose.pose.orientation
    return rotation_from_quat(np.array([o.w, o.x, o.y, o.z]))


def wrench_of(msg: WrenchStamped) -> np.ndarray:
    f, m = msg.wrench.force, msg.wrench.torque
    return np.array([f.x, f.y, f.z, m.x, m.y, m.z])


def assert_window_matches_reference(msg: MultiDOFJointTrajectory, start_index: int, reference,
                                    end_ns: int = 60_000_000_000) -> None:
    """Points on the reference; past its end (the scenario duration) its last point at rest."""
    assert msg.joint_names == ['base_link_fsd']
    assert stamp_to_ns(msg.header.stamp) == start_index * PERIOD_NS
    assert len(msg.points) == 201  # [0, 2 s] at 10 ms
    for i, pt in enumerate(msg.points):
        assert pt.time_from_start.sec * 1_000_000_000 + pt.time_from_start.nanosec == i * PERIOD_NS
        t_ns = (start_index + i) * PERIOD_NS
        eta, eta_dot, eta_ddot = reference.sample(min(t_ns, end_ns) / 1e9)
        if t_ns > end_ns:
            eta_dot, eta_ddot = np.zeros(6), np.zeros(6)
        tr, v, a = pt.transforms[0], pt.velocities[0], pt.accelerations[0]
        np.testing.assert_allclose([tr.translation.x, tr.translation.y, tr.translation.z], eta[:3],
                                   rtol=0, atol=1e-9)
        angles = euler_from_quat(np.array([tr.rotation.w, tr.rotation.x, tr.rotation.y, tr.rotation.z]))
        np.testing.assert_allclose(wrap_angle(angles - eta[3:]), 0.0, rtol=0, atol=1e-9)
        for got, want in ((v, eta_dot), (a, eta_ddot)):
            np.testing.assert_allclose([got.linear.x, got.linear.y, got.linear.z,
                                        got.angular.x, got.angular.y, got.angular.z], want, rtol=0, atol=1e-9)


REFERENCE_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)


# --- trajectory_generator ----------------------------------------------------------------

def test_trajectory_latches_the_first_window_on_the_grid_of_the_reference(start):
    start('auv_control.nodes.trajectory', scenario='nominal', use_sim_time='true')
    reference = load_scenario('nominal').reference()
    with ros_node() as (node, ex):
        windows: list[MultiDOFJointTrajectory] = []
        node.create_subscription(MultiDOFJointTrajectory, 'reference', windows.append, REFERENCE_QOS)
        spin_until(ex, lambda: windows, what='the latched first window')
        assert_window_matches_reference(windows[0], 0, reference)


def test_trajectory_publishes_a_new_window_once_the_clock_passes_half_the_window(start):
    start('auv_control.nodes.trajectory', scenario='nominal', use_sim_time='true')
    reference = load_scenario('nominal').reference()
    with ros_node() as (node, ex):
        windows: list[MultiDOFJointTrajectory] = []
        node.create_subscription(MultiDOFJointTrajectory, 'reference', windows.append, REFERENCE_QOS)
        clock = node.create_publisher(Clock, '/clock', 10)
        # the node has one /clock subscription, which also drives its clock (auv_control.nodes.clock_sub)
        spin_until(ex, lambda: windows and clock.get_subscription_count() >= 1, what='discovery')

        def tick(t_ns: int) -> None:
            clock.publish(Clock(clock=ns_to_stamp(t_ns)))

        tick(1_000_000_000)            # exactly half the window: no new window
        tick(1_234_567_891)            # past half: a window from floor(t / period) = 123
        # re-sent until that window came (the same clock again changes nothing)
        spin_until(ex, lambda: len(windows) >= 2, what='the second window', resend=lambda: tick(1_234_567_891))
        assert_window_matches_reference(windows[1], 123, reference)
        tick(61_500_000_000)           # still within duration + window (62 s)
        tick(62_000_000_001)           # past it: nothing more ...
        tick(70_000_000_000)
        tick(5_000_000_000)            # ... until the clock goes back (a restarted simulator)
        spin_until(ex, lambda: len(windows) >= 4, what='the windows after the end')
        assert [stamp_to_ns(w.header.stamp) for w in windows] == [0, 1_230_000_000, 61_500_000_000,
                                                                  5_000_000_000]
        assert_window_matches_reference(windows[2], 6150, reference)


def test_trajectory_holds_the_last_point_past_the_scenario_end_until_the_run_length(start):
    proc = start('auv_control.nodes.trajectory', scenario='nominal', use_sim_time='true', duration='70.0')
    reference = load_scenario('nominal').reference()
    with ros_node() as (node, ex):
        windows: list[MultiDOFJointTrajectory] = []
        node.create_subscription(MultiDOFJointTrajectory, 'reference', windows.append, REFERENCE_QOS)
        clock = node.create_publisher(Clock, '/clock', 10)
        spin_until(ex, lambda: windows and clock.get_subscription_count() >= 1, what='discovery')
        first = Clock(clock=ns_to_stamp(59_500_000_000))
        clock.publish(first)  # re-sent until its window came (the same clock again changes nothing)
        spin_until(ex, lambda: len(windows) >= 2, what='the first window', resend=lambda: clock.publish(first))
        for t_ns in (65_000_000_000, 71_500_000_000, 72_000_000_001, 80_000_000_000):
            clock.publish(Clock(clock=ns_to_stamp(t_ns)))
        spin_until(ex, lambda: len(windows) >= 4, what='the windows past the scenario end')
        spin_for(ex, 0.5)
    assert [stamp_to_ns(w.header.stamp) for w in windows] == [0, 59_500_000_000, 65_000_000_000, 71_500_000_000]
    assert_window_matches_reference(windows[1], 5950, reference)  # crosses the end at 60 s
    assert_window_matches_reference(windows[3], 7150, reference)  # all of it held
    held = windows[3].points[-1].transforms[0].translation.z
    assert held == pytest.approx(reference.sample(60.0)[0][2], abs=1e-12)
    out = proc.stop()
    assert out == 0
    assert 'holding its last point' in proc.stderr and 'until t = 72.0 s' in proc.stderr


# --- disturbance_injector ----------------------------------------------------------------

class DisturbanceProbe:
    """Publishes odometry, collects disturbance/wrench and disturbance/current."""

    def __init__(self, node, ex) -> None:
        self.node, self.ex = node, ex
        self.wrenches: list[WrenchStamped] = []
        self.currents: list[Vector3Stamped] = []
        self.events: list[tuple[str, object]] = []
        self.odom = node.create_publisher(Odometry, 'odometry/ground_truth', QOS_DATA)
        self.sub_w = node.create_subscription(WrenchStamped, 'disturbance/wrench', self._on_wrench, QOS_DATA_IN)
        self.sub_c = node.create_subscription(Vector3Stamped, 'disturbance/current', self.currents.append,
                                              QOS_DATA_IN)
        spin_until(ex, lambda: self.odom.get_subscription_count() >= 1 and self.sub_w.get_publisher_count() >= 1
                   and self.sub_c.get_publisher_count() >= 1, what='discovery of disturbance_injector')

    def _on_wrench(self, msg: WrenchStamped) -> None:
        self.wrenches.append(msg)
        self.events.append(('wrench', stamp_to_ns(msg.header.stamp)))

    def step(self, msg: Odometry) -> tuple[WrenchStamped, Vector3Stamped]:
        """Lockstep: publish one odometry and wait for the outputs stamped like it."""
        n = len(self.wrenches)
        self.odom.publish(msg)
        spin_until(self.ex, lambda: len(self.wrenches) > n and len(self.currents) > n,
                   what=f'disturbance stamped {stamp_to_ns(msg.header.stamp)} ns')
        w, c = self.wrenches[n], self.currents[n]
        assert w.header.stamp == msg.header.stamp and c.header.stamp == msg.header.stamp
        assert (w.header.frame_id, c.header.frame_id) == ('base_link_fsd', 'odom_ned')
        return w, c


def test_disturbance_wrench_is_the_schedules_push_in_the_body_frame_and_zero_outside(start):
    proc = start('auv_sim.nodes.disturbance', scenario='pushes', use_sim_time='true')
    schedule = load_scenario('pushes').disturbance()
    eta = np.array([1.0, -0.5, 0.6, 0.1, -0.2, 0.7])
    with ros_node() as (node, ex):
        probe = DisturbanceProbe(node, ex)
        for t_ns, pushing in ((10_000_000_000, False), (15_200_000_000, True), (16_000_000_000, False),
                              (30_020_000_000, True), (45_200_000_000, True), (50_000_000_000, False)):
            odom = odometry(t_ns, eta)
            w, c = probe.step(odom)
            expected = schedule.wrench(t_ns / 1e9, R_of(odom), eta[2])
            assert np.any(expected != 0.0) == pushing
            np.testing.assert_allclose(wrench_of(w), expected, rtol=0, atol=1e-9)
            assert (c.vector.x, c.vector.y, c.vector.z) == (0.0, 0.0, 0.0)
    assert proc.stop(signal.SIGTERM) == 0
    for i in range(3):
        assert f'push {i} starts' in proc.stderr


def test_disturbance_current_advances_by_the_stamp_difference_from_a_zero_first_step(start):
    start('auv_sim.nodes.disturbance', scenario='current', use_sim_time='true')
    schedule = load_scenario('current').disturbance()
    run = schedule.current_run()
    expected = [run.velocity] + [run.advance(dt) for dt in (0.01, 0.01, 0.5)]
    with ros_node() as (node, ex):
        probe = DisturbanceProbe(node, ex)
        for t_ns, want in zip((0, 10_000_000, 20_000_000, 520_000_000), expected, strict=True):
            _, c = probe.step(odometry(t_ns, np.zeros(6)))
            np.testing.assert_allclose([c.vector.x, c.vector.y, c.vector.z], want, rtol=0, atol=1e-12)
    assert np.linalg.norm(expected[0][:2]) == pytest.approx(0.15)


PLANT_PARAMS = {'buoyancy_offset': 0.0, 'damping_scale': [1.0] * 6, 'added_mass_scale': 1.0}


@contextmanager
def fake_simulator(reject: str | None = None):
    """A node named 'simulator' declaring the plant parameters, serving its own
    set_parameters whose answer the test releases; `reject` names a parameter it refuses."""
    with ros_node('simulator', start_parameter_services=False) as (node, ex):
        for name, default in PLANT_PARAMS.items():
            node.declare_parameter(name, default, ParameterDescriptor(description=name))
        if reject:
            node.add_on_set_parameters_callback(lambda ps: SetParametersResult(
                successful=not any(p.name == reject for p in ps), reason=f'{reject} refused by the test'))
        probe = DisturbanceProbe(node, ex)
        release = Future()

        async def on_set(request, response):
            probe.events.append(('set', {p.name: Parameter.from_parameter_msg(p).value for p in request.parameters}))
            await release
            response.results = node.set_parameters([Parameter.from_parameter_msg(p) for p in request.parameters])
            return response

        node.create_service(SetParameters, '~/set_parameters', on_set)
        yield node, ex, probe, release


def test_disturbance_sets_parametric_changes_before_it_publishes_the_wrench_stamped_t0(start):
    start('auv_sim.nodes.disturbance', scenario='parametric', use_sim_time='true')
    with fake_simulator() as (node, ex, probe, release):
        probe.odom.publish(odometry(0, np.zeros(6)))
        spin_until(ex, lambda: probe.events, what='the set_parameters request')
        kind, values = probe.events[0]
        assert kind == 'set'
        assert values['buoyancy_offset'] == 8.0
        assert list(values['damping_scale']) == [1.0, 1.0, 1.0, 1.0, 1.0, 2.5]
        spin_for(ex, 0.5)
        assert probe.wrenches == [], 'wrench published before the simulator answered'
        release.set_result(True)
        spin_until(ex, lambda: probe.wrenches, what='the wrench stamped 0')
        assert stamp_to_ns(probe.wrenches[0].header.stamp) == 0
        assert node.get_parameter('buoyancy_offset').value == 8.0
        assert list(node.get_parameter('damping_scale').value)[5] == 2.5
        probe.step(odometry(PERIOD_NS, np.zeros(6)))  # nothing more is due: straight through
        assert [e[0] for e in probe.events] == ['set', 'wrench', 'wrench']


def test_disturbance_logs_a_rejected_parametric_change_with_the_reason_and_goes_on(start):
    proc = start('auv_sim.nodes.disturbance', scenario='parametric', use_sim_time='true')
    with fake_simulator(reject='damping_scale') as (node, ex, probe, release):
        release.set_result(True)
        probe.step(odometry(0, np.zeros(6)))
        assert [e[0] for e in probe.events] == ['set', 'wrench']
        assert node.get_parameter('damping_scale').value == [1.0] * 6
    assert proc.stop(signal.SIGTERM) == 0
    assert 'damping_scale refused by the test' in proc.stderr
    assert '[ERROR]' in proc.stderr and 'parametric change at t = 0.0 s' in proc.stderr


# --- both: configuration errors and signals ---------------------------------------------------

@pytest.mark.parametrize('module', ['auv_control.nodes.trajectory', 'auv_sim.nodes.disturbance'])
def test_an_invalid_scenario_exits_2_with_one_line_naming_file_and_key(start, tmp_path, module):
    bad = tmp_path / 'bad_scenario.yaml'
    bad.write_text((ROOT / 'config' / 'scenarios' / 'nominal.yaml').read_text()
                   .replace('duration: 60.0', 'duration: -1.0'))
    proc = start(module, scenario=str(bad))
    assert proc.proc.wait(timeout=DEADLINE) == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert str(bad) in lines[0] and "'duration'" in lines[0]


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_a_signal_ends_both_nodes_with_code_0_and_no_traceback(start, sig):
    procs = [start('auv_control.nodes.trajectory', scenario='nominal', use_sim_time='true'),
             start('auv_sim.nodes.disturbance', scenario='pushes', use_sim_time='true')]
    with ros_node() as (node, ex):  # wait until both are up (spinning), not a fixed sleep
        spin_until(ex, lambda: {'trajectory_generator', 'disturbance_injector'}
                   <= set(node.get_node_names()), what='both nodes')
    for p in procs:
        assert p.stop(sig) == 0, p.stderr
        assert 'Traceback' not in p.stderr, p.stderr
