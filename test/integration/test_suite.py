"""The five nodes in lockstep over real DDS: tracking, determinism, live tuning, plant changes."""
from __future__ import annotations

import time

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from harness import Listener, bringup, start_bringup, use_domain
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import MultiDOFJointTrajectory

from auv_control.analysis.metrics import rmse
from auv_control.control.law import tracking_error
from auv_control.guidance.reference_window import ReferenceWindows
from auv_control.model.kinematics import euler_from_quat
from auv_control.nodes.common import stamp_to_ns
from auv_control.nodes.convert import quat_msg_to_array, window_to_arrays, wrench_to_array

TOPICS = {'odometry/ground_truth': Odometry, 'reference': MultiDOFJointTrajectory,
          'controller/wrench': WrenchStamped, 'thrusters/command': JointState,
          'controller/internals': JointState}


def errors(lis: Listener) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) and tracking errors (N, 6) from ground truth vs the reference windows."""
    win = ReferenceWindows(keep=10_000)
    for m in lis.get('reference'):
        win.add(*window_to_arrays(m))
    t, e = [], []
    for o in lis.get('odometry/ground_truth'):
        ns = stamp_to_ns(o.header.stamp)
        ref = win.sample(ns)
        if ref is None:
            continue
        p = o.pose.pose.position
        eta = np.array([p.x, p.y, p.z, *euler_from_quat(quat_msg_to_array(o.pose.pose.orientation))])
        t.append(ns * 1e-9)
        e.append(tracking_error(ref[0], eta))
    return np.array(t), np.array(e)


def test_suite_tracks_depth_and_yaw_in_lockstep(tmp_path):
    use_domain(51)
    lis = Listener(TOPICS)
    try:
        res = bringup('--scenario', 'nominal', '--duration', '30.0', domain_id=51, log_dir=tmp_path)
        time.sleep(0.5)
    finally:
        lis.close()
    assert res.returncode == 0, res.stderr
    t, e = errors(lis)
    assert t[-1] == pytest.approx(30.0)
    # every step made and answered by the control law (the simulator's own count; the test's
    # listener, starved on a loaded machine, may drop a few samples from its queue)
    log = (tmp_path / 'simulator.log').read_text()
    assert 'finished: 3000 steps' in log and 'watchdog fired 0 times' in log and '; reproducible' in log
    assert len(t) >= 0.9 * 3001
    m = t >= 10.0
    assert rmse(e[m, 2]) < 0.02
    assert np.rad2deg(rmse(e[m, 5])) < 2.0


def _sequence(lis: Listener, topic: str) -> list[tuple[int, tuple]]:
    """(stamp, values) of the real (not failsafe) messages in stamp order; start-up handshake
    repeats of a stamp must be identical."""
    out: dict[int, tuple] = {}
    for m in lis.get(topic):
        if m.header.frame_id == 'failsafe':  # counted by the simulator, never applied in lockstep
            continue
        vals = tuple(wrench_to_array(m.wrench)) if topic == 'controller/wrench' else tuple(m.effort)
        ns = stamp_to_ns(m.header.stamp)
        assert out.setdefault(ns, vals) == vals
    return sorted(out.items())


def _same_on_common_stamps(a: list[tuple[int, tuple]], b: list[tuple[int, tuple]], steps: int) -> None:
    """Bit-identical values at every stamp both listeners received; each received nearly all
    (a starved test listener may drop a few from its queue; the simulator counts its steps)."""
    da, db = dict(a), dict(b)
    common = sorted(da.keys() & db.keys())
    assert len(common) >= 0.95 * steps
    assert [da[t] for t in common] == [db[t] for t in common]


def test_two_runs_with_the_same_seed_are_identical(tmp_path):
    runs = []
    for i in range(2):
        use_domain(52)
        lis = Listener(TOPICS)
        try:
            res = bringup('--scenario', 'pushes', '--duration', '8.0', domain_id=52, log_dir=tmp_path / str(i))
            time.sleep(0.5)
        finally:
            lis.close()
        assert res.returncode == 0, res.stderr
        assert '; reproducible' in (tmp_path / str(i) / 'simulator.log').read_text()
        runs.append((_sequence(lis, 'controller/wrench'), _sequence(lis, 'thrusters/command')))
    _same_on_common_stamps(runs[0][0], runs[1][0], 801)
    _same_on_common_stamps(runs[0][1], runs[1][1], 801)


def _set(node, target: str, params, timeout=10.0):
    from rclpy.parameter_client import AsyncParameterClient
    client = AsyncParameterClient(node, target)
    assert client.wait_for_services(timeout_sec=timeout)
    fut = client.set_parameters(params)
    deadline = time.monotonic() + timeout
    while not fut.done() and time.monotonic() < deadline:
        time.sleep(0.01)
    return fut.result().results


def _get(node, target: str, names, timeout=10.0):
    from rclpy.parameter_client import AsyncParameterClient
    client = AsyncParameterClient(node, target)
    assert client.wait_for_services(timeout_sec=timeout)
    fut = client.get_parameters(names)
    deadline = time.monotonic() + timeout
    while not fut.done() and time.monotonic() < deadline:
        time.sleep(0.01)
    return fut.result().values


def test_live_tuning_takes_effect_and_invalid_values_change_nothing(tmp_path):
    from rclpy.parameter import Parameter
    use_domain(53)
    lis = Listener(TOPICS, name='tuner')
    proc = start_bringup('--scenario', 'nominal', '--duration', '30.0', domain_id=53, log_dir=tmp_path)
    try:
        lis.wait_for('controller/wrench', 200, timeout=300)
        bad = _set(lis.node, '/controller', [Parameter('z.k_min', value=1e6)])
        assert not bad[0].successful and 'k_min' in bad[0].reason
        bad = _set(lis.node, '/controller', [Parameter('z.mu', value=float('nan'))])
        assert not bad[0].successful
        bad = _set(lis.node, '/controller', [Parameter('controller_type', value='lqr')])
        assert not bad[0].successful and 'controller_type' in bad[0].reason
        kept = _get(lis.node, '/controller', ['z.k_min', 'z.mu', 'controller_type'])
        assert kept[0].double_value == pytest.approx(0.2) and kept[2].string_value == 'iagsta'
        t_set = stamp_to_ns(lis.get('controller/wrench')[-1].header.stamp)
        ok = _set(lis.node, '/controller', [Parameter('wrench_limit', value=[1.0] * 6)])
        assert ok[0].successful
        # the listener lags the controller: wrenches stamped before the set took effect may
        # still arrive, so judge those received 500 samples after the set was answered
        n_after = len(lis.get('controller/wrench'))
        lis.wait_for('controller/wrench', n_after + 600, timeout=300)
    finally:
        proc.wait(timeout=600)
        lis.close()
    assert proc.returncode == 0
    wrenches = [(stamp_to_ns(m.header.stamp), wrench_to_array(m.wrench)) for m in lis.get('controller/wrench')]
    before = [w for t, w in wrenches if t <= t_set]
    after = [w for _, w in wrenches[n_after + 500:]]
    assert max(np.abs(w).max() for w in before) > 1.0
    assert max(np.abs(w).max() for w in after) <= 1.0 + 1e-12


def test_a_parametric_change_through_the_parameter_service_changes_the_plant(tmp_path):
    from rclpy.parameter import Parameter
    use_domain(54)
    lis = Listener(TOPICS, name='plant_changer')
    proc = start_bringup('--scenario', 'nominal', '--duration', '25.0', domain_id=54, log_dir=tmp_path)
    try:
        lis.wait_for('controller/wrench', 800, timeout=300)
        res = _set(lis.node, '/simulator', [Parameter('buoyancy_offset', value=40.0)])
        assert res[0].successful
        t_set = stamp_to_ns(lis.get('controller/wrench')[-1].header.stamp) * 1e-9
        bad = _set(lis.node, '/simulator', [Parameter('damping_scale', value=[1.0, -1.0, 1.0, 1.0, 1.0, 1.0])])
        assert not bad[0].successful
    finally:
        proc.wait(timeout=600)
        lis.close()
    assert proc.returncode == 0
    w = np.array([(stamp_to_ns(m.header.stamp) * 1e-9, m.wrench.force.z) for m in lis.get('controller/wrench')])
    before = w[(w[:, 0] > t_set - 4) & (w[:, 0] <= t_set), 1].mean()
    after = w[(w[:, 0] > t_set + 4) & (w[:, 0] <= t_set + 8), 1].mean()
    assert after - before == pytest.approx(40.0, abs=8.0)  # the controller now holds 40 N more buoyancy down


def test_composed_run_matches_separate_processes(tmp_path):
    runs = []
    for i, extra in enumerate(([], ['--compose'])):
        use_domain(55)
        lis = Listener(TOPICS)
        try:
            res = bringup('--scenario', 'pushes', '--duration', '6.0', *extra, domain_id=55, log_dir=tmp_path / str(i))
            time.sleep(0.5)
        finally:
            lis.close()
        assert res.returncode == 0, res.stderr
        log = res.stdout + res.stderr + ''.join(f.read_text() for f in (tmp_path / str(i)).glob('simulator.log'))
        assert 'finished: 600 steps' in log and '; reproducible' in log
        runs.append([r for r in _sequence(lis, 'thrusters/command') if r[0] < 6_000_000_000])
    _same_on_common_stamps(runs[0], runs[1], 600)
