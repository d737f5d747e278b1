"""Reliability over real DDS: malformed sensors, a sensor dropout, a thruster failing at run
time, a diverging plant (a killed controller: test_lockstep.py). Each test prints its
measured figures (run with -s to see them); the only time limits are generous safety nets.
Tracking with a thruster failed from the start is the batch core's
(test/auv_sim/batch/test_closed_loop.py), which the node suite equals on that scenario
(test_node_batch_agreement.py).

Domains 80, 82-84.
"""
from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from harness import ROOT, Listener, bringup_session, ros_env, run_to_end, start_bringup, use_domain
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, Imu, JointState
from std_msgs.msg import String
from test_suite import _set, errors
from trajectory_msgs.msg import MultiDOFJointTrajectory

from auv_control.analysis.metrics import rmse
from auv_control.estimation.validation import hold_wrench
from auv_control.model.dynamics_kernels import P_ATM
from auv_control.model.vehicle import load_vehicle
from auv_control.nodes.common import QOS_DATA, QOS_LATCHED, ns_to_stamp, stamp_to_ns
from auv_control.nodes.convert import reference_window, wrench_to_array

LEONARD = load_vehicle('leonard')
TH = LEONARD.thrusters
WRENCH_LIMIT = np.array([200.0, 200.0, 200.0, 50.0, 50.0, 50.0])  # config/params/controller.yaml
TOPICS = {'odometry/ground_truth': Odometry, 'reference': MultiDOFJointTrajectory,
          'controller/wrench': WrenchStamped, 'thrusters/command': JointState,
          'controller/internals': JointState, 'diagnostics': DiagnosticArray, '/clock': Clock,
          'simulator/status': String}


def _report(title: str, rows: list[tuple]) -> None:
    print(f'\n--- {title}')
    for r in rows:
        print('  ' + ' | '.join(str(c) for c in r))


def _unsafe_commands(msgs: list[JointState]) -> list[JointState]:
    """Thrust commands that are non-finite, of the wrong size or beyond a limit."""
    bad = []
    for m in msgs:
        u = np.asarray(m.effort, dtype=float)
        if u.shape != (TH.n,) or not np.all(np.isfinite(u)) or np.any(u > TH.f_max) or np.any(u < TH.f_min):
            bad.append(m)
    return bad


def _unsafe_wrenches(msgs: list[WrenchStamped]) -> list[WrenchStamped]:
    return [m for m in msgs if not np.all(np.isfinite(w := wrench_to_array(m.wrench)))
            or np.any(np.abs(w) > WRENCH_LIMIT)]


def _status(msg: DiagnosticArray, name: str):
    for st in msg.status:
        if st.name == name:
            return st, {kv.key: kv.value for kv in st.values}
    return None, {}


def _last_status(lis: Listener, name: str) -> dict:
    for m in reversed(lis.get('diagnostics')):
        st, kv = _status(m, name)
        if st is not None:
            return kv
    return {}


def _now_ns(lis: Listener) -> int:
    """The latest /clock (sim time) the listener received."""
    with lis.lock:
        return stamp_to_ns(lis.msgs['/clock'][-1].clock)


def _depth_recovery(t: np.ndarray, e_z: np.ndarray, t0: float, tol: float) -> float:
    """Sim seconds after t0 until |e_z| stays below tol."""
    after = t >= t0
    bad = np.flatnonzero(after & (np.abs(e_z) >= tol))
    return 0.0 if len(bad) == 0 else float(t[bad[-1]] - t0 + (t[1] - t[0]))


# --- fuzz ----------------------------------------------------------------------------------

def _fuzz_messages(now_ns: int, i: int) -> tuple[str, str, object]:
    """The i-th malformed message (topic, kind, msg) stamped around sim time now_ns."""
    rho_g = LEONARD.rho * LEONARD.gravity
    p_ok = P_ATM + rho_g * 0.5
    old = now_ns - int(0.05e9) - (i % 50) * int(0.1e9)
    kinds_p = [('NaN', float('nan'), now_ns), ('+Inf', float('inf'), now_ns), ('-Inf', -float('inf'), now_ns),
               ('huge 1e12 Pa', 1e12, now_ns), ('negative -1e6 Pa', -1e6, now_ns),
               ('depth 1 km', P_ATM + rho_g * 1000.0, now_ns), ('NaN, future stamp', float('nan'), now_ns + 10**9),
               ('stamp backwards', p_ok, old)]
    q1, z3 = (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    nan, inf = float('nan'), float('inf')
    kinds_i = [('NaN quaternion', (nan, 0, 0, 0), z3, (0, 0, -9.81), now_ns),
               ('zero quaternion', (0, 0, 0, 0), z3, (0, 0, -9.81), now_ns),
               ('non-unit quaternion |q|=2', (2, 0, 0, 0), z3, (0, 0, -9.81), now_ns),
               ('non-unit quaternion |q|=0.7', (0.5, 0.5, 0, 0), z3, (0, 0, -9.81), now_ns),
               ('Inf gyro', q1, (0, inf, 0), (0, 0, -9.81), now_ns),
               ('NaN accel', q1, z3, (nan, 0, 0), now_ns),
               ('huge gyro 1e9', q1, (1e9, 0, 0), (0, 0, -9.81), now_ns),
               ('huge accel 1e30', q1, z3, (0, 0, 1e30), now_ns),
               ('stamp backwards', q1, z3, (0, 0, -9.81), old)]
    if i % 2 == 0:
        kind, value, t = kinds_p[(i // 2) % len(kinds_p)]
        m = FluidPressure(fluid_pressure=float(value))
        m.header.stamp = ns_to_stamp(max(t, 0))
        return 'sensors/pressure', kind, m
    kind, q, w, f, t = kinds_i[(i // 2) % len(kinds_i)]
    m = Imu()
    m.header.stamp = ns_to_stamp(max(t, 0))
    m.orientation.w, m.orientation.x, m.orientation.y, m.orientation.z = (float(v) for v in q)
    m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = (float(v) for v in w)
    m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = (float(v) for v in f)
    return 'sensors/imu', kind, m


def test_malformed_sensor_flood_never_reaches_the_thrusters_and_tracking_recovers(tmp_path):
    """Lockstep: the plant advances only when the controller answers, so the flood competes
    with the real samples for the controller's queue and the result is judged on sim time,
    independent of the shared machine's load."""
    use_domain(80)
    lis = Listener({k: v for k, v in TOPICS.items() if k != 'controller/internals'}, name='fuzzer')
    pubs = {'sensors/pressure': lis.node.create_publisher(FluidPressure, 'sensors/pressure', QOS_DATA),
            'sensors/imu': lis.node.create_publisher(Imu, 'sensors/imu', QOS_DATA)}
    n_fuzz = 4000
    sent: dict[tuple[str, str], int] = {}
    proc = start_bringup('--scenario', 'nominal', '--duration', '30.0', '--wait-for', 'fuzzer',
                         domain_id=80, log_dir=tmp_path)
    with bringup_session(proc, lis):
        lis.wait_for('controller/wrench', 300, timeout=300)
        t_start = _now_ns(lis) * 1e-9
        for i in range(n_fuzz):
            now_ns = _now_ns(lis)
            topic, kind, msg = _fuzz_messages(now_ns, i)
            pubs[topic].publish(msg)
            sent[(topic, kind)] = sent.get((topic, kind), 0) + 1
            if i % 10 == 9:
                time.sleep(0.005)
        t_end = _now_ns(lis) * 1e-9
        run_to_end(proc, timeout=600)
    assert proc.returncode == 0, proc.stderr.read()
    cmds, wrenches = lis.get('thrusters/command'), lis.get('controller/wrench')
    status = json.loads(lis.get('simulator/status')[-1].data)
    logs = {n: (tmp_path / f'{n}.log').read_text() for n in ('controller', 'allocator', 'simulator')}
    unsafe_c, unsafe_w = _unsafe_commands(cmds), _unsafe_wrenches(wrenches)
    ctl, alloc = _last_status(lis, 'controller'), _last_status(lis, 'thrust_allocator')
    t, e = errors(lis)
    recovery = _depth_recovery(t, e[:, 2], t_end, 0.05)
    late = t >= t_end + 5.0
    rows = [(topic, kind, n) for (topic, kind), n in sorted(sent.items())]
    _report(f'fuzz: {n_fuzz} malformed messages published during sim t = {t_start:.2f} .. {t_end:.2f} s', rows)
    _report('controller counters at the end', [(k, v) for k, v in ctl.items() if not k.startswith('age')])
    _report('allocator counters at the end', list(alloc.items()))
    _report('simulator status at the end', list(status.items()))
    _report('what reached the thrusters', [
        ('thrusters/command messages received (of 3001 steps)', len(cmds), 'unsafe (non-finite / out of limit)',
         len(unsafe_c)),
        ('controller/wrench messages received', len(wrenches), 'unsafe', len(unsafe_w)),
        ('depth |e| < 0.05 m for good after the flood', f'{recovery:.2f} s sim'),
        ('depth RMSE from flood end + 5 s', f'{rmse(e[late, 2]):.4f} m'),
        ('yaw RMSE from flood end + 5 s', f'{np.rad2deg(rmse(e[late, 5])):.3f} deg')])
    assert not unsafe_c and not unsafe_w
    assert ctl['wrench_guarded'] == '0' and alloc['rejected'] == '0' and alloc['guarded'] == '0'
    rejected = int(ctl['rejected'])
    assert rejected >= 0.5 * n_fuzz  # most of the flood was delivered, all of that was rejected
    for reason in ('non_finite', 'quaternion', 'depth', 'range', 'stamp'):
        assert int(ctl[f'rejected.{reason}']) > 0
    # lockstep: every one of the 3000 steps answered by the control law, none by a failsafe. The
    # allocator's wrench_timeout is wall time: on a loaded machine it may send a failsafe
    # command while a step is late, which the simulator counts and does not apply
    assert ctl['failsafe_entries'] == '0'
    assert status['steps'] == 3000 and status['reproducible'] and status['failsafe_steps'] == 0
    assert status['fault_timeouts'] == 0 and status['watchdog_steps'] == 0
    assert not any('RuntimeWarning' in text or 'Traceback' in text for text in logs.values())
    assert t[-1] == pytest.approx(30.0)
    assert rmse(e[late, 2]) < 0.05 and recovery < 10.0


# --- controller killed and restarted ---------------------------------------------------------

def _plan(*argv: str):
    from auv_sim.cli import bringup
    return bringup.plan(bringup.parser().parse_args(list(argv)))


def _start(exe: str, ros_args: list[str], domain_id: int, log) -> subprocess.Popen:
    from auv_sim.cli.bringup import NODES
    return subprocess.Popen([sys.executable, '-m', NODES[exe][0], '--ros-args', *ros_args],
                            env=ros_env(domain_id), cwd=ROOT, stdout=log, stderr=subprocess.STDOUT)


def _stop(procs: dict[str, subprocess.Popen]) -> None:
    for p in procs.values():
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    for p in procs.values():
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


# --- sensor dropout ----------------------------------------------------------------------------

class _FakeSensors:
    """Publishes /clock, a constant-depth reference and level pressure + IMU at 100 Hz."""

    def __init__(self, node, depth: float = 0.5) -> None:
        self.pub_clock = node.create_publisher(Clock, '/clock', QOS_DATA)
        self.pub_p = node.create_publisher(FluidPressure, 'sensors/pressure', QOS_DATA)
        self.pub_i = node.create_publisher(Imu, 'sensors/imu', QOS_DATA)
        self.pub_ref = node.create_publisher(MultiDOFJointTrajectory, 'reference', QOS_LATCHED)
        n = 6001  # 60 s window
        eta = np.zeros((n, 6))
        eta[:, 2] = depth
        self.pub_ref.publish(reference_window(0, 10_000_000, eta, np.zeros((n, 6)), np.zeros((n, 6))))
        self.depth, self.t_ns = depth, 0

    def step(self, sensors: bool = True, clock: bool = True) -> None:
        self.t_ns += 10_000_000
        stamp = ns_to_stamp(self.t_ns)
        if clock:
            self.pub_clock.publish(Clock(clock=stamp))
        if sensors:
            p = FluidPressure(fluid_pressure=P_ATM + LEONARD.rho * LEONARD.gravity * self.depth)
            p.header.stamp = stamp
            m = Imu()
            m.header.stamp = stamp
            m.orientation.w = 1.0
            m.linear_acceleration.z = -LEONARD.gravity
            self.pub_p.publish(p)
            self.pub_i.publish(m)

    def run(self, seconds: float, **kw) -> float:
        """Publish for `seconds` of wall time at ~100 Hz; returns the wall time of the last step."""
        end = time.monotonic() + seconds
        last = time.monotonic()
        while time.monotonic() < end:
            self.step(**kw)
            last = time.monotonic()
            time.sleep(0.01)
        return last


def _transition(lis: Listener, since: int, failsafe: bool) -> tuple[float, dict] | None:
    """Receive time (monotonic, recorded by the caller's poll) is not in the message: poll."""
    for m in lis.get('diagnostics')[since:]:
        st, kv = _status(m, 'controller')
        if st is not None and kv.get('failsafe') == str(failsafe).lower():
            return st, kv
    return None


def _wait_transition(lis: Listener, since: int, failsafe: bool, timeout: float = 10.0):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        found = _transition(lis, since, failsafe)
        if found is not None:
            return time.monotonic(), found
        time.sleep(0.005)
    raise TimeoutError(f'no diagnostics with failsafe={failsafe} within {timeout} s')


def test_a_sensor_dropout_enters_the_failsafe_within_the_timeout_and_fresh_data_leaves_it(tmp_path):
    use_domain(82)
    lis = Listener({'controller/wrench': WrenchStamped, 'diagnostics': DiagnosticArray,
                    'controller/internals': JointState}, name='dropout')
    fake = _FakeSensors(lis.node)
    log = open(tmp_path / 'controller.log', 'w')
    timeout = 0.5
    ctl = _start('controller', ['-p', 'use_sim_time:=true', '-p', 'failsafe_mode:=hold',
                                '-p', f'sensor_timeout:={timeout}'], 82, log)
    rows = []
    try:
        t0 = time.monotonic()
        while not lis.get('controller/wrench') and time.monotonic() - t0 < 60:
            fake.step()
            time.sleep(0.01)
        fake.run(2.0)
        k1_before = lis.get('controller/internals')[-1]
        # 1. the sensors stop, the clock runs on: stale on the ROS clock
        nd = len(lis.get('diagnostics'))
        nw = len(lis.get('controller/wrench'))
        last_sample_ns = fake.t_ns
        t_stop = time.monotonic()
        t_seen = None
        end = t_stop + 2.0
        while time.monotonic() < end:
            fake.step(sensors=False)
            if t_seen is None and _transition(lis, nd, True) is not None:
                t_seen = time.monotonic()
            time.sleep(0.01)
        assert t_seen is not None, 'no failsafe diagnostics'
        _, kv = _transition(lis, nd, True)
        st_err, _ = _transition(lis, nd, True)
        # answers to the last samples may still be in flight when nw is read: only later stamps count
        fs_wrenches = [m for m in lis.get('controller/wrench')[nw:]
                       if m.header.stamp.sec * 10**9 + m.header.stamp.nanosec > last_sample_ns]
        rows.append(('sensors stop, clock runs: stop -> failsafe diagnostics (wall)', f'{t_seen - t_stop:.3f} s',
                     f'(sensor_timeout {timeout} s)'))
        # 2. fresh data returns
        nd = len(lis.get('diagnostics'))
        n_int = len(lis.get('controller/internals'))
        t_fresh = time.monotonic()
        fake.step()
        t_left, _ = _wait_transition(lis, nd, False)
        rows.append(('fresh data -> failsafe left (wall)', f'{t_left - t_fresh:.3f} s'))
        fake.run(1.0)
        k1_after = lis.get('controller/internals')[n_int]
        # 3. everything stops, the clock too: only the steady clock notices
        nd = len(lis.get('diagnostics'))
        t_stop2 = time.monotonic()
        t_seen2, _ = _wait_transition(lis, nd, True)
        rows.append(('sensors and clock stop: stop -> failsafe diagnostics (wall)', f'{t_seen2 - t_stop2:.3f} s'))
        nd = len(lis.get('diagnostics'))
        t_fresh2 = time.monotonic()
        fake.step()
        t_left2, _ = _wait_transition(lis, nd, False)
        rows.append(('fresh data -> failsafe left (wall)', f'{t_left2 - t_fresh2:.3f} s'))
        fake.run(0.5)
    finally:
        ctl.send_signal(signal.SIGINT)
        ctl.wait(timeout=10)
        lis.close()
        log.close()
    _report('sensor dropout (controller alone, failsafe_mode hold)', rows)
    assert st_err.level == DiagnosticStatus.ERROR and kv['failsafe_mode'] == 'hold'
    hold = hold_wrench(LEONARD, np.array([0, 0, 0.5, 0, 0, 0.0]), np.array([0, 0, 1, 0, 0, 1], bool), WRENCH_LIMIT)
    assert len(fs_wrenches) >= 3 and all(m.header.frame_id == 'failsafe' for m in fs_wrenches)
    assert wrench_to_array(fs_wrenches[-1].wrench) == pytest.approx(hold, abs=1e-6)
    print(f'  hold wrench published in failsafe: Z = {hold[2]:.2f} N (nominal g(eta)); '
          f'{len(fs_wrenches)} failsafe wrenches in 2 s')
    k1b = dict(zip(k1_before.name, k1_before.position, strict=True))['k1.z']
    k1a = dict(zip(k1_after.name, k1_after.position, strict=True))['k1.z']
    print(f'  k1.z before the dropout {k1b:.5f}, just after it {k1a:.5f} (frozen in failsafe)')
    assert k1a == pytest.approx(k1b, abs=0.02)
    assert t_seen - t_stop < 3 * timeout + 1.0 and t_seen2 - t_stop2 < 3 * timeout + 1.0
    assert ctl.returncode == 0


# --- thruster failure at run time ------------------------------------------------------------------

def test_a_thruster_failing_at_run_time_is_carried_by_the_others_within_limits(tmp_path):
    from rclpy.parameter import Parameter
    use_domain(83)
    lis = Listener({**TOPICS, 'thrusters/state': JointState}, name='fault_injector')
    failed = 3
    proc = start_bringup('--scenario', 'nominal', '--duration', '30.0', '--wait-for', 'fault_injector',
                         domain_id=83, log_dir=tmp_path)
    with bringup_session(proc, lis):
        lis.wait_for('controller/wrench', 500, timeout=300)
        res_sim = _set(lis.node, '/simulator', [Parameter('fail_thruster', value=failed)])
        res_alloc = _set(lis.node, '/thrust_allocator', [Parameter('failed_thrusters', value=[failed])])
        bad = _set(lis.node, '/thrust_allocator', [Parameter('failed_thrusters', value=[99])])
        run_to_end(proc)
    assert proc.returncode == 0
    assert res_sim[0].successful and res_alloc[0].successful and not bad[0].successful
    cmds = lis.get('thrusters/command')
    assert not _unsafe_commands(cmds)
    # the allocator logs the newest wrench stamp it had allocated when the set took effect: the
    # fault is in every command after it, and in none before (whatever the load)
    said = re.findall(r'failed thrusters now \[3\], from the wrench after t=([0-9.]+) s',
                      (tmp_path / 'allocator.log').read_text())
    assert len(said) == 1, said
    t_fail = float(said[0])
    def stamp_s(m) -> float:
        return stamp_to_ns(m.header.stamp) * 1e-9
    zeroed = [stamp_s(m) for m in cmds if m.effort[failed] == 0.0]
    before = [stamp_s(m) for m in cmds if t_fail - 1.0 < stamp_s(m) <= t_fail + 5e-4]  # the last second
    assert zeroed and zeroed[0] > t_fail and zeroed[0] - t_fail < 0.0105, (t_fail, zeroed[:1])
    assert before and not any(s in zeroed for s in before)
    after = [m for m in cmds if stamp_s(m) >= zeroed[0]]
    assert len(after) > 1000 and all(m.effort[failed] == 0.0 for m in after)
    actual = [m for m in lis.get('thrusters/state') if stamp_s(m) > zeroed[0] + 0.05]
    assert actual and all(m.effort[failed] == 0.0 for m in actual)  # the simulator's thruster is dead too
    u = np.array([m.effort for m in after])
    t, e = errors(lis)
    m_after = t >= t_fail + 5.0
    z_rmse, psi_rmse = rmse(e[m_after, 2]), np.rad2deg(rmse(e[m_after, 5]))
    _report(f'thruster {TH.names[failed]} (index {failed}) failed at t = {t_fail:.2f} s (simulator + allocator)', [
        ('depth RMSE from failure + 5 s', f'{z_rmse:.4f} m'),
        ('yaw RMSE from failure + 5 s', f'{psi_rmse:.3f} deg'),
        ('peak |thrust| per thruster after the failure (N)', np.round(np.abs(u).max(axis=0), 1).tolist()),
        ('limits f_max (N)', TH.f_max.tolist())])
    assert z_rmse < 0.05 and psi_rmse < 5.0


# --- the simulator: bad commands and a diverging plant --------------------------------------------------

def test_the_simulator_rejects_bad_commands_and_stops_with_an_error_when_the_plant_diverges(tmp_path):
    use_domain(84)
    lis = Listener({'odometry/ground_truth': Odometry, 'diagnostics': DiagnosticArray}, name='saboteur')
    pub_cmd = lis.node.create_publisher(JointState, 'thrusters/command', QOS_DATA)
    pub_dist = lis.node.create_publisher(WrenchStamped, 'disturbance/wrench', QOS_DATA)
    proc = start_bringup('--scenario', 'nominal', '--mode', 'realtime', '--duration', '60.0',
                         '--wait-for', 'saboteur', domain_id=84, log_dir=tmp_path)
    bad_cmds = [[float('nan')] * TH.n, [float('inf')] + [0.0] * (TH.n - 1), [1e9] * TH.n, [0.0] * (TH.n - 1)]
    with bringup_session(proc, lis):
        lis.wait_for('odometry/ground_truth', 200, timeout=300)
        for i in range(100):
            m = JointState(name=list(TH.names)[:len(bad_cmds[i % 4])], effort=bad_cmds[i % 4])
            pub_cmd.publish(m)
            time.sleep(0.002)
        time.sleep(1.2)
        rejected = int(_last_status(lis, 'simulator').get('rejected_commands', -1))
        n_odom = len(lis.get('odometry/ground_truth'))
        w = WrenchStamped()
        w.wrench.force.z = 1e300
        t_sent = time.monotonic()
        pub_dist.publish(w)
        code = proc.wait(timeout=120)
        t_exit = time.monotonic() - t_sent
        time.sleep(0.3)
    log = (tmp_path / 'simulator.log').read_text()
    odom = lis.get('odometry/ground_truth')
    finite = all(np.isfinite([o.pose.pose.position.z, o.twist.twist.linear.z]).all() for o in odom)
    _report('simulator faults (real time)', [
        ('malformed thrust commands published / rejected by the simulator', 100, rejected),
        ('1e300 N disturbance -> bringup exit', f'code {code} after {t_exit:.2f} s'),
        ('odometry messages, all finite', len(odom), finite)])
    assert rejected >= 90
    assert code == 1 and 'diverged' in log and 'exit code 1' in log
    assert finite and len(odom) >= n_odom
