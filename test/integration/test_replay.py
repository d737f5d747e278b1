"""replay over real DDS: a recorded run published back arrives complete, in order, unchanged;
--through-controller re-evaluates it and writes a bag the analysis reads."""
from __future__ import annotations

import signal
import subprocess
import sys

import numpy as np
import pytest
from harness import ROOT, Listener, bringup, ros_env, use_domain

from auv_control.analysis.bag import read_messages, read_run

RECORD_DOMAIN, REPLAY_DOMAIN, CONTROLLER_DOMAIN = 72, 73, 74
DURATION = 4.0


def _replay(*args: str, domain_id: int, timeout: float = 240.0) -> subprocess.CompletedProcess:
    cmd = [sys.executable, '-m', 'auv_control.nodes.replay', *args]
    return subprocess.run(cmd, env=ros_env(domain_id), cwd=ROOT, capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope='module')
def source(tmp_path_factory) -> str:
    """A short recorded IAGSTA run of the pushes scenario."""
    tmp = tmp_path_factory.mktemp('replay')
    bag = tmp / 'source'
    res = bringup('--scenario', 'pushes', '--duration', str(DURATION), '--record', str(bag),
                  domain_id=RECORD_DOMAIN, log_dir=tmp / 'logs', wait=())
    assert res.returncode == 0, res.stderr
    # the recorder acknowledged the last step before the simulator left (config/dds/simulator.xml)
    log = (tmp / 'logs' / 'simulator.log').read_text()
    assert 'not all acknowledged' not in log
    assert 'did not settle' not in log  # step 0 on the handshake's reports, not on its timeout
    return str(bag)


def test_replay_arrives_complete_in_order_unchanged(source):
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import FluidPressure, Imu, JointState
    from trajectory_msgs.msg import MultiDOFJointTrajectory

    recorded, _ = read_messages(source)
    topics = {'/clock': Clock, '/sensors/pressure': FluidPressure, '/odometry/ground_truth': Odometry,
              '/controller/wrench': WrenchStamped, '/thrusters/command': JointState,
              '/disturbance/wrench': WrenchStamped, 'reference': MultiDOFJointTrajectory}
    use_domain(REPLAY_DOMAIN)
    listener = Listener({**topics, '/replayed/imu': Imu})
    try:
        res = _replay(source, '--rate', '1', '--remap', '/sensors/imu:=/replayed/imu',
                      '--wait-for', 'test_listener', domain_id=REPLAY_DOMAIN)
        assert res.returncode == 0, res.stderr
        expected = {t: [m.data for m in recorded if m.topic == ('/' + t if t == 'reference' else t)] for t in topics}
        expected['/replayed/imu'] = [m.data for m in recorded if m.topic == '/sensors/imu']
        for topic, want in expected.items():
            assert want, f'{topic}: nothing recorded'
            got = listener.wait_for(topic, len(want), timeout=30.0)
            mtype = topics.get(topic, Imu)
            assert got == [deserialize_message(d, mtype) for d in want], topic  # same contents, same order
    finally:
        listener.close()
    clock = [m.log_time for m in recorded if m.topic == '/clock']
    span = (clock[-1] - clock[0]) * 1e-9
    wall = float(res.stderr.rsplit(' in ', 1)[1].split()[0])
    print(f'replay: {span:.2f} s of bag in {wall:.2f} s wall at rate 1')
    assert wall >= 0.95 * span  # the original timing, not faster


def test_through_controller_same_gains_reproduce_the_recorded_wrench(source, tmp_path):
    out = tmp_path / 'same'
    res = _replay(source, '--through-controller', '--out', str(out), domain_id=CONTROLLER_DOMAIN)
    assert res.returncode == 0, res.stderr
    a, b = read_run(source), read_run(out)
    assert b.provenance['replay_of'].endswith('source')
    assert len(b.tau) == len(a.tau) == int(DURATION / 0.01) + 1
    np.testing.assert_array_equal(b.tau.stamp_ns, a.tau.stamp_ns)
    np.testing.assert_allclose(b.tau.values, a.tau.values, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.thrust.values, a.thrust.values, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(b.eta, a.eta)  # the recorded ground truth comes along


def test_through_controller_other_gains_feed_the_analysis(source, tmp_path):
    out = tmp_path / 'agsta'
    res = _replay(source, '--through-controller', '--controller', 'agsta', '-p', 'z.mu:=0.05',
                  '-p', 'psi.k1_init:=3.0', '--out', str(out), domain_id=CONTROLLER_DOMAIN)
    assert res.returncode == 0, res.stderr
    a, b = read_run(source), read_run(out)
    assert b.controller == 'agsta'
    assert np.abs(b.tau.values - a.tau.values).max() > 1e-3  # other gains, other commands
    assert b.internals['k1']['psi'][1][0] == pytest.approx(3.0)
    report = tmp_path / 'analysis'
    res = subprocess.run([sys.executable, '-m', 'auv_control.cli.analyze', source, str(out), '--out', str(report)],
                         cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    text = (report / 'tables.md').read_text()
    assert 'AGSTA' in text and 'IAGSTA' in text
    assert list(report.glob('overlay_pushes_*_tracking.png'))


@pytest.mark.parametrize('args, message', [
    (('/nonexistent/bag',), 'no such bag'),
    (('{source}', '--through-controller'), '--out'),
    (('{source}', '--topics', '/no/such/topic'), 'no messages'),
    (('{source}', '--remap', 'nonsense'), 'FROM:=TO'),
])
def test_bad_input_is_one_line_and_exit_2(source, args, message):
    res = _replay(*(a.format(source=source) for a in args), domain_id=REPLAY_DOMAIN, timeout=60)
    assert res.returncode == 2
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert lines and message in lines[-1] and 'Traceback' not in res.stderr


# the `replay` executable's entry point (auv_control.runtime.entry), with an atexit hook that
# shows whether the interpreter's finalisation ran
ENTRY = ("import atexit, sys; atexit.register(print, 'finalised', flush=True); sys.argv = ['replay', *sys.argv[1:]]; "
         "from auv_control.runtime.entry import run; sys.exit(run('replay'))")


def test_ctrl_c_during_playback_exits_0_without_the_interpreters_finalisation(source):
    """replay has its own main (not run_node's): the signal's SystemExit unwinds it, its finally
    blocks destroy the node and shut rclpy down, and the process then leaves at once, not
    through the finalisation that ran beside Fast DDS's threads."""
    from rosgraph_msgs.msg import Clock
    use_domain(REPLAY_DOMAIN)
    listener = Listener({'/clock': Clock})
    try:
        proc = subprocess.Popen([sys.executable, '-c', ENTRY, source, '--rate', '0.25'],
                                env=ros_env(REPLAY_DOMAIN), cwd=ROOT, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True)
        listener.wait_for('/clock', 5, timeout=120.0)  # playing (16 s of playback at rate 0.25)
        assert proc.poll() is None
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=30)
    finally:
        listener.close()
    assert proc.returncode == 0 and 'finalised' not in out and 'Traceback' not in out, out
