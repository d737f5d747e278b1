"""The recorder as a real process over DDS: what is published is what the bag holds.

Each test starts ``python -m auv_control.nodes.recorder`` on its own ROS_DOMAIN_ID (loopback
only), publishes from a node in this process, waits on discovery and acknowledgements with
deadlines, then signals the recorder and reads the bag with rosbags' Reader, with
mcap-ros2-support's reader and with the project's read_run.
"""

import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from harness import domain  # noqa: E402

DOMAIN = 71  # nominal (harness.domain)
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'  # before rclpy.init in this process

import rclpy  # noqa: E402
from builtin_interfaces.msg import Time  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import WrenchStamped  # noqa: E402
from mcap_ros2.reader import read_ros2_messages  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rcl_interfaces.msg import ParameterEvent  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.duration import Duration  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rosbags.interfaces import QosDurability  # noqa: E402
from rosbags.rosbag2 import Reader  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from auv_control.analysis.bag import read_messages, read_run  # noqa: E402
from auv_control.analysis.bag_format import (  # noqa: E402
    CONTRACT_TOPICS,
    LOG_TIME_RECEIVED,
    LOG_TIME_SIM,
    PROVENANCE_TOPIC,
)
from auv_control.nodes.bag_io import provenance_arg  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
DEADLINE = 10.0  # s of wall time for discovery and acknowledgements
QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)  # volatile, as the suite's QOS_DATA
QOS_TL = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,  # the suite's former QOS_DATA
                    durability=DurabilityPolicy.TRANSIENT_LOCAL)
QOS_STATUS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
QOS_DIAG = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)  # as diagnostic_updater
PROVENANCE = {'scenario': {'name': 'nominal', 'duration': 60.0}, 'controller_type': 'iagsta',
              'vehicle_preset': {'name': 'leonard'}, 'package_version': '0.1.0',
              'git_revision': "deadbeef (it's dirty)"}
SIM_T0_NS = 100 * 1_000_000_000


@pytest.fixture
def ros():
    """A node in this process on the test's domain, with its own context and executor."""
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain(DOMAIN))
    node = rclpy.create_node('recorder_test_publisher', context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    yield node, executor
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)


class RecorderProcess:
    def __init__(self, tmp_path: Path, *params: str) -> None:
        self.bag = tmp_path / 'bag'
        self.log = tmp_path / 'recorder.log'
        env = dict(os.environ, AMENT_PREFIX_PATH=os.environ.get('AMENT_PREFIX_PATH', str(ROOT / '.venv')),
                   PYTHONPATH=str(ROOT), ROS_DOMAIN_ID=str(domain(DOMAIN)),
                   ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
        cmd = [sys.executable, '-m', 'auv_control.nodes.recorder', '--ros-args',
               '-p', f'output:={self.bag}', '-p', provenance_arg(PROVENANCE), *params]
        self._out = self.log.open('w')
        self.proc = subprocess.Popen(cmd, env=env, stdout=self._out, stderr=subprocess.STDOUT)

    def stop(self, sig: int, timeout: float = 15.0) -> int:
        self.proc.send_signal(sig)
        try:
            return self.proc.wait(timeout=timeout)
        finally:
            self._out.close()

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=10)
        self._out.close()

    def output(self) -> str:
        return self.log.read_text()


@pytest.fixture
def recorder(tmp_path):
    started: list[RecorderProcess] = []

    def start(*params: str) -> RecorderProcess:
        started.append(RecorderProcess(tmp_path, *params))
        return started[-1]

    yield start
    for r in started:
        r.kill()


def wait_for(executor, predicate, what: str, deadline: float = DEADLINE) -> None:
    end = time.monotonic() + deadline
    while not predicate():
        if time.monotonic() > end:
            raise AssertionError(f'timed out after {deadline} s waiting for {what}')
        executor.spin_once(timeout_sec=0.05)


def wait_matched(executor, publishers: dict[str, object], proc: RecorderProcess, counts=None) -> None:
    for topic, pub in publishers.items():
        need = (counts or {}).get(topic, 1)
        wait_for(executor, lambda p=pub, n=need: proc.proc.poll() is not None or p.get_subscription_count() >= n,
                 f'the recorder to subscribe to {topic}')
        assert proc.proc.poll() is None, proc.output()


def wait_acked(publishers: dict[str, object]) -> None:
    for topic, pub in publishers.items():
        assert pub.wait_for_all_acked(Duration(seconds=DEADLINE)), f'{topic}: not acknowledged'


def stamp(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


# --------------------------------------------------------------------------- contract


def test_the_recorders_topic_list_is_the_interface_contract():
    text = (ROOT / 'docs' / 'interfaces.md').read_text()
    documented = {m.group(1): m.group(2).replace('/', '/msg/', 1)
                  for m in re.finditer(r'^\| `([^`]+)` \| (\w+/\w+) \|', text, re.MULTILINE)}
    ours = {k: v for k, v in CONTRACT_TOPICS.items() if k not in ('/parameter_events', '/rosout')}
    assert {k: ours.get(k) for k in documented} == documented
    # simulator/status is the agreed interface of the simulator (a row of its own in the
    # simulator's part of docs/interfaces.md); every other recorded topic is documented
    assert set(ours) - set(documented) <= {'simulator/status'}
    assert ours['simulator/status'] == 'std_msgs/msg/String'


def test_the_recorder_refuses_an_existing_output_directory(tmp_path, recorder):
    (tmp_path / 'bag').mkdir()
    proc = recorder()
    assert proc.proc.wait(timeout=30) == 2
    assert 'exists already' in proc.output()
    assert list((tmp_path / 'bag').iterdir()) == []


# --------------------------------------------------------------------------- clean shutdown


def test_everything_published_is_in_the_bag_after_a_signal(ros, recorder, capfd):
    """SIGINT (Ctrl-C). SIGTERM takes the same handler and close (auv_control.runtime.stop), and
    test_signals checks the recorder's bag after either, at every phase of a run."""
    sig = signal.SIGINT
    node, executor = ros
    n = 50
    pubs = {
        '/clock': node.create_publisher(Clock, '/clock', QOS),
        '/controller/wrench': node.create_publisher(WrenchStamped, 'controller/wrench', QOS),
        '/odometry/ground_truth': node.create_publisher(Odometry, 'odometry/ground_truth', QOS_TL),
        '/controller/internals': node.create_publisher(JointState, 'controller/internals', QOS),
        '/parameter_events': node.create_publisher(ParameterEvent, '/parameter_events', QOS),
        '/simulator/status': node.create_publisher(String, 'simulator/status', QOS_STATUS),
        '/diagnostics': node.create_publisher(DiagnosticArray, 'diagnostics', QOS_DIAG),
    }
    proc = recorder('-p', 'use_sim_time:=true')
    # /clock has two subscriptions in the recorder: its time source and the raw one
    wait_matched(executor, pubs, proc, counts={'/clock': 2})
    pubs['/extra/status'] = node.create_publisher(String, '/extra/status', QOS)  # found by discovery
    wait_matched(executor, {'/extra/status': pubs['/extra/status']}, proc)

    for k in range(n):
        ns = SIM_T0_NS + k * 10_000_000
        pubs['/clock'].publish(Clock(clock=stamp(ns)))
        w = WrenchStamped()
        w.header.stamp = stamp(ns)
        w.wrench.force.z = float(k)
        pubs['/controller/wrench'].publish(w)
        o = Odometry()
        o.header.stamp = stamp(ns)
        o.pose.pose.position.z = 0.5
        o.pose.pose.orientation.w = 1.0
        pubs['/odometry/ground_truth'].publish(o)
        j = JointState(name=['e.z', 'k1.z'], position=[0.01, 1.0 + k])
        j.header.stamp = stamp(ns)
        pubs['/controller/internals'].publish(j)
        if k in (0, n - 1):
            status = {'reproducible': k == 0, 'faults': k, 'steps': k + 1}
            pubs['/simulator/status'].publish(String(data=json.dumps(status)))
            pubs['/diagnostics'].publish(DiagnosticArray())
    wait_acked({'/clock': pubs['/clock']})  # the recorder's sim clock is at the last tick ...
    for k in range(3):  # ... when these unstamped messages arrive
        pubs['/parameter_events'].publish(ParameterEvent(node='/fake_node'))
        pubs['/extra/status'].publish(String(data=f'status {k}'))
    wait_acked(pubs)
    assert proc.stop(sig) == 0, proc.output()

    bag = proc.bag
    assert (bag / 'metadata.yaml').is_file()
    expected = {'/clock': n, '/controller/wrench': n, '/odometry/ground_truth': n,
                '/controller/internals': n, '/extra/status': 3, '/simulator/status': 2, '/diagnostics': 2}
    counts = json.loads((bag / 'counts.json').read_text())
    assert {t: counts['received'][t] for t in expected} == expected
    assert set(counts['lost'].values()) == {0} and set(counts['sequence_gaps'].values()) == {0}
    assert 'closed' in proc.output() and "/controller/wrench: 50" in proc.output()
    assert 'lost 0 messages' in proc.output()
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['ros_distro'] == 'jazzy'
    assert json.loads(meta['custom_data']['auv_control.counts']) == counts
    last_status = {'reproducible': False, 'faults': n - 1, 'steps': n}
    assert json.loads(meta['custom_data']['auv_control.run_status']) == last_status
    # no QoS warning on either side (the recorder's log, this process's publishers)
    out = proc.output() + ''.join(capfd.readouterr())
    assert 'incompatible' not in out.lower(), out

    with Reader(bag) as reader:  # rosbags
        by_topic = {c.topic: c.msgcount for c in reader.connections}
        assert {t: by_topic[t] for t in expected} == expected
        # each topic with the QoS its publisher offers
        durability = {c.topic: [q.durability for q in c.ext.offered_qos_profiles] for c in reader.connections}
        assert durability['/odometry/ground_truth'] == [QosDurability.TRANSIENT_LOCAL]
        assert durability['/simulator/status'] == [QosDurability.TRANSIENT_LOCAL]
        assert durability['/controller/wrench'] == [QosDurability.VOLATILE]
        assert durability['/diagnostics'] == [QosDurability.VOLATILE]
        typestore = get_typestore(Stores.ROS2_JAZZY)
        prov = [typestore.deserialize_cdr(raw, c.msgtype)
                for c, _, raw in reader.messages() if c.topic == PROVENANCE_TOPIC]
    assert len(prov) == 1 and json.loads(prov[0].data)['git_revision'] == PROVENANCE['git_revision']
    assert json.loads((bag / 'provenance.json').read_text())['controller_type'] == 'iagsta'
    assert json.loads((bag / 'provenance.json').read_text())['recorder']['log_time'] == LOG_TIME_SIM

    seen: dict[str, int] = {}  # mcap-ros2-support decodes with the ros2msg schemas in the file
    fake_events = []
    ticks = {SIM_T0_NS + k * 10_000_000 for k in range(n)}
    log_times = []
    for m in read_ros2_messages(str(next(bag.glob('*.mcap')))):
        seen[m.channel.topic] = seen.get(m.channel.topic, 0) + 1
        if m.channel.topic != PROVENANCE_TOPIC:
            log_times.append(m.log_time_ns)
        if m.channel.topic == '/controller/wrench':
            # publish time: the header stamp; log time: the recorder's sim clock at receipt
            assert m.publish_time_ns == m.ros_msg.header.stamp.sec * 1_000_000_000 + m.ros_msg.header.stamp.nanosec
            assert m.log_time_ns in ticks | {0}  # 0: received before the recorder had any /clock
        if m.channel.topic == '/clock':
            assert m.log_time_ns == m.publish_time_ns  # the clock's own time once received
        if m.channel.topic == '/parameter_events' and m.ros_msg.node == '/fake_node':
            fake_events.append((m.log_time_ns, m.publish_time_ns))
    assert {t: seen[t] for t in expected} == expected
    assert log_times == sorted(log_times)  # receive order: the sim clock never goes back
    assert len(fake_events) == 3
    last_tick = SIM_T0_NS + (n - 1) * 10_000_000
    assert all(t == (last_tick, last_tick) for t in fake_events)  # unstamped: publish time = log time

    run = read_run(bag)
    assert len(run.t) == n and not run.truncated
    assert run.scenario == 'nominal' and run.controller == 'iagsta'
    assert run.tau.values[:, 2].tolist() == [float(k) for k in range(n)]


# --------------------------------------------------------------------------- SIGKILL


def test_after_sigkill_read_run_recovers_all_but_the_last_flush_period(ros, recorder, capsys):
    node, executor = ros
    pub = node.create_publisher(Odometry, 'odometry/ground_truth', QOS)
    proc = recorder('-p', 'flush_period:=0.5')
    wait_matched(executor, {'/odometry/ground_truth': pub}, proc)
    published = []
    start = time.monotonic()
    k = 0
    # ~3 s at 100 Hz, stamped with wall time; 3.25 s puts the kill mid-way between two
    # flushes (the flush timer starts with the recorder, just before the publishing)
    while time.monotonic() - start < 3.25:
        o = Odometry()
        ns = time.time_ns()
        o.header.stamp = stamp(ns)
        o.pose.pose.position.z = 0.01 * k
        o.pose.pose.orientation.w = 1.0
        pub.publish(o)
        published.append(ns)
        k += 1
        time.sleep(max(0.0, start + k * 0.01 - time.monotonic()))  # pacing only
    kill_ns = time.time_ns()
    proc.proc.send_signal(signal.SIGKILL)
    assert proc.proc.wait(timeout=10) == -signal.SIGKILL

    assert not (proc.bag / 'metadata.yaml').exists()
    run = read_run(proc.bag)
    assert run.truncated
    lag = (kill_ns - run.t_ns[-1]) * 1e-9
    recovered = len(run.t)
    with capsys.disabled():
        print(f'\nSIGKILL: recovered {recovered} of {len(published)} odometry messages; the last one '
              f'recovered was stamped {lag:.3f} s before the kill')
    assert lag < 1.0
    assert run.t_ns.tolist() == published[:recovered]  # a prefix, in order, nothing invented
    # without use_sim_time the log time is the middleware's receive time (system clock), after
    # the publish time (the header stamp, the system clock just before publishing)
    rows, _ = read_messages(proc.bag)
    odom = [m for m in rows if m.topic == '/odometry/ground_truth']
    assert [m.publish_time for m in odom] == published[:recovered]
    delays = [(m.log_time - m.publish_time) * 1e-9 for m in odom]
    assert all(0 <= d < 30.0 for d in delays), (min(delays), max(delays))
    assert json.loads((proc.bag / 'provenance.json').read_text())['recorder']['log_time'] == LOG_TIME_RECEIVED
    assert math.isclose(run.eta[-1, 2], 0.01 * (recovered - 1), abs_tol=1e-12)
