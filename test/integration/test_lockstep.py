"""Lockstep semantics over real DDS: a run is a function of scenario, seed and parameters.

* a controller stopped (SIGSTOP) far beyond every wall-clock timeout of the graph gives the
  same wrench and thrust sequences, bit for bit, as an undisturbed run: the failsafe
  commands the timeouts produce are counted and never applied;
* a killed controller still leads to zero thrust, after the simulator's fault timeout,
  and the run is marked as not reproducible; a restarted controller resumes tracking.

Outcomes are judged on simulated progress and on the simulator's own counters
(`simulator/status`); wall-clock waits are generous safety nets only. Domains 86-87.
"""
from __future__ import annotations

import json
import signal
import subprocess
import time

import numpy as np
from geometry_msgs.msg import WrenchStamped
from harness import Listener, use_domain
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from test_reliability import _depth_recovery, _now_ns, _plan, _start, _stop
from test_suite import errors
from trajectory_msgs.msg import MultiDOFJointTrajectory

from auv_control.analysis.metrics import rmse
from auv_control.nodes.common import stamp_to_ns
from auv_control.nodes.convert import wrench_to_array

TOPICS = {'odometry/ground_truth': Odometry, 'reference': MultiDOFJointTrajectory,
          'controller/wrench': WrenchStamped, 'thrusters/command': JointState, 'thrusters/state': JointState,
          'controller/internals': JointState, 'simulator/status': String, '/clock': Clock}
NODES = ('trajectory', 'controller', 'allocator', 'simulator')
SAFETY = 300.0  # s wall: a safety net for a loaded machine, never the outcome


def _status(lis: Listener) -> dict:
    msgs = lis.get('simulator/status')
    return json.loads(msgs[-1].data) if msgs else {}


def _wait(predicate, what: str, timeout: float = SAFETY) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, f'safety net: no {what} within {timeout} s'
        time.sleep(0.01)


def _sequences(lis: Listener) -> dict[str, list[tuple[int, tuple]]]:
    """Per topic the (stamp, values) of the real (not failsafe) messages in stamp order; a
    stamp repeated (the start-up handshake) must repeat the same values."""
    out: dict[str, list[tuple[int, tuple]]] = {}
    for topic in ('controller/wrench', 'thrusters/command', 'thrusters/state'):
        seq: dict[int, tuple] = {}
        for m in lis.get(topic):
            if m.header.frame_id == 'failsafe':
                continue
            vals = tuple(wrench_to_array(m.wrench)) if topic == 'controller/wrench' else tuple(m.effort)
            assert seq.setdefault(stamp_to_ns(m.header.stamp), vals) == vals, f'{topic}: a stamp answered twice'
        out[topic] = sorted(seq.items())
    return out


def _run(tmp_path, domain_id: int, name: str, duration: float, stop_at: float | None = None,
         stop_for: float = 0.0) -> tuple[dict, dict, Listener]:
    """One lockstep run of separate node processes; optionally the controller SIGSTOPped
    at sim time `stop_at` for `stop_for` wall s."""
    use_domain(domain_id)
    lis = Listener(TOPICS, name=name)
    plan = _plan('--scenario', 'nominal', '--duration', str(duration), '--wait-for', name)
    procs: dict[str, subprocess.Popen] = {}
    logs = {e: open(tmp_path / f'{name}_{e}.log', 'w') for e in NODES}
    stopped = {}
    try:
        for exe in NODES:
            procs[exe] = _start(exe, plan.ros_args[exe], domain_id, logs[exe])
        if stop_at is not None:
            _wait(lambda: len(lis.get('controller/wrench')) > stop_at * 100,
                  f'sim time {stop_at} s')
            n_cmd, n_state = len(lis.get('thrusters/command')), len(lis.get('thrusters/state'))
            procs['controller'].send_signal(signal.SIGSTOP)
            t0 = time.monotonic()
            time.sleep(stop_for)
            stopped['failsafe_seen'] = sum(m.header.frame_id == 'failsafe'
                                           for m in lis.get('thrusters/command')[n_cmd:])
            stopped['steps_while_stopped'] = len({stamp_to_ns(m.header.stamp)
                                                 for m in lis.get('thrusters/state')[n_state:]})
            procs['controller'].send_signal(signal.SIGCONT)
            stopped['wall'] = time.monotonic() - t0
        procs['simulator'].wait(timeout=SAFETY)
        lis.drain()
    finally:
        if 'controller' in procs and procs['controller'].poll() is None:
            procs['controller'].send_signal(signal.SIGCONT)
        _stop(procs)
        lis.close()
        for f in logs.values():
            f.close()
    assert procs['simulator'].returncode == 0
    return _status(lis), stopped, lis


def test_a_controller_stopped_beyond_every_timeout_gives_the_same_run_bit_for_bit(tmp_path):
    """Stays: the only test that holds a node past every wall-clock timeout of the graph."""
    # 8.5 s of sim time after the stop: at a lockstep RTF of 3-10 that is 1-3 wall s, more than
    # the test listener's lag (with 4 s in all, it once saw t = 1.5 s only as the run ended)
    duration, stop_at = 10.0, 1.5
    st_a, _, lis_a = _run(tmp_path, 86, 'undisturbed', duration)
    st_b, stopped, lis_b = _run(tmp_path, 86, 'stopped', duration, stop_at=stop_at, stop_for=2.5)
    a, b = _sequences(lis_a), _sequences(lis_b)
    print(f'\n--- controller SIGSTOPped for {stopped["wall"]:.2f} s at sim t >= 1.5 s (allocator '
          f'wrench_timeout 0.5 s, controller sensor_timeout 1 s, simulator fault_timeout 10 s)')
    print(f'  failsafe commands seen while stopped: {stopped["failsafe_seen"]}; thrusters/state stamps received '
          f'while stopped (in flight or late in the listener): {stopped["steps_while_stopped"]}')
    print(f'  status undisturbed: {st_a}')
    print(f'  status stopped:     {st_b}')
    steps = round(duration * 100)
    assert st_a['steps'] == st_b['steps'] == steps
    assert st_a['reproducible'] and st_a['faults'] == 0 and st_a['failsafe_commands'] == 0
    assert st_b['reproducible'] and st_b['faults'] == 0 and st_b['failsafe_steps'] == 0
    assert st_b['failsafe_commands'] >= 1  # the allocator's timeout did fire ...
    assert stopped['failsafe_seen'] >= 1  # ... and answered nothing (failsafe_steps 0, the sequences below)
    # the simulator counted every step. The test listener may miss a run's first samples (the
    # controller's writer can match it after the listener has seen the writer and the run has
    # started); from the stop on, where a failsafe would show, it must hold nearly every step
    after = set(range(round(stop_at * 100) * 10_000_000, steps * 10_000_000 + 1, 10_000_000))
    for topic in a:
        da, db = dict(a[topic]), dict(b[topic])
        common = sorted(da.keys() & db.keys())
        missing = sorted(set(range(0, steps * 10_000_000 + 1, 10_000_000)) - set(common))
        where = f'{topic}: {len(missing)} steps not in both runs, sim t {missing[0] * 1e-9 if missing else 0:.2f}-' \
                f'{missing[-1] * 1e-9 if missing else 0:.2f} s'
        print(f'  {where}')
        assert len(common) >= 0.85 * (steps + 1) and len(after & set(common)) >= 0.95 * len(after), where
        assert [da[t] for t in common] == [db[t] for t in common], f'{topic} differs'


def test_a_killed_controller_zeroes_the_thrusters_after_the_fault_timeout_and_a_restart_resumes(tmp_path):
    """Stays: the only test of a node lost for good in lockstep (the fault timeout, then a restart)."""
    use_domain(87)
    lis = Listener(TOPICS, name='killer')
    plan = _plan('--scenario', 'nominal', '--duration', '24.0', '--wait-for', 'killer')
    procs: dict[str, subprocess.Popen] = {}
    logs = {e: open(tmp_path / f'{e}.log', 'w') for e in (*NODES, 'controller2')}
    try:
        for exe in NODES:
            procs[exe] = _start(exe, plan.ros_args[exe], 87, logs[exe])
        _wait(lambda: len(lis.get('controller/wrench')) >= 500, 'sim time 5 s')
        k1_before = lis.get('controller/internals')[-1]
        procs['controller'].send_signal(signal.SIGKILL)
        t_kill = time.monotonic()
        t_kill_sim = _now_ns(lis) * 1e-9
        _wait(lambda: _status(lis).get('faults', 0) >= 1, 'fault')
        t_fault = time.monotonic() - t_kill
        t_fault_sim = _now_ns(lis) * 1e-9
        _wait(lambda: _now_ns(lis) * 1e-9 >= t_fault_sim + 3.0, 'three sim seconds of failsafe stepping')
        t_restart = _now_ns(lis) * 1e-9
        procs['controller2'] = _start('controller', plan.ros_args['controller'], 87, logs['controller2'])
        procs['simulator'].wait(timeout=SAFETY)
        time.sleep(0.5)
    finally:
        _stop(procs)
        lis.close()
        for f in logs.values():
            f.close()
    assert procs['simulator'].returncode == 0
    st = _status(lis)
    state = [(stamp_to_ns(m.header.stamp) * 1e-9, np.abs(m.effort).max()) for m in lis.get('thrusters/state')]
    dead = [u for t, u in state if t_fault_sim + 1.5 <= t <= t_restart]
    first = [ln for ln in (tmp_path / 'controller2.log').read_text().splitlines() if 'first control step' in ln]
    t_first = float(first[0].split('at t=')[1].split(' s')[0])
    t, e = errors(lis)
    recovery = _depth_recovery(t, e[:, 2], t_first, 0.05)
    late = t >= t_first + 8.0
    k1 = dict(zip(k1_before.name, k1_before.position, strict=True))
    print(f'\n--- controller killed at sim t = {t_kill_sim:.2f} s (lockstep)')
    print(f'  kill -> simulator fault (wall): {t_fault:.1f} s (fault_timeout 10 s); fault at sim t = '
          f'{t_fault_sim:.2f} s, restart at sim t = {t_restart:.2f} s, first control step {t_first:.2f} s')
    print(f'  largest |thrust| from fault + 1.5 s to the restart: {max(dead):.2e} N over {len(dead)} steps')
    print(f'  recovery to |e_z| < 0.05 m: {recovery:.2f} s sim; depth RMSE from first step + 8 s: '
          f'{rmse(e[late, 2]):.4f} m; k1.z before the kill {k1["k1.z"]:.3f}')
    print(f'  status: {st}')
    assert t_fault >= 10.0  # never before the fault timeout
    assert st['faults'] >= 1 and not st['reproducible'] and st['fault_timeouts'] >= 1
    assert st['failsafe_steps'] >= 100 and st['steps'] == 2400
    assert len(dead) >= 100 and max(dead) < 1e-3  # zero thrust while the controller is dead
    assert 'k1: z 1, psi 1 (k1_init)' in first[0]
    assert recovery < 15.0 and rmse(e[late, 2]) < 0.05
