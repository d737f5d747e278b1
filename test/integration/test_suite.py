"""The five nodes in lockstep over real DDS: live tuning and plant changes (one run serves
both). A composed run equals separate processes message for message in test_compose_bags.py.

Tracking is the batch core's (test/auv_sim/batch/test_closed_loop.py), which the node suite
equals to 1e-9 (test_node_batch_agreement.py); two runs of the same seed are bit-identical
composed in test_paper.py (beside burners and without) and as separate processes in
test_lockstep.py. Domain 53.
"""
from __future__ import annotations

import time

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from harness import Listener, start_bringup, use_domain
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import MultiDOFJointTrajectory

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


@pytest.fixture(scope='module')
def tuned(tmp_path_factory):
    """One nominal run that serves both live-parameter tests: first the plant changes through
    the simulator's parameter service (and a bad change is refused), then, once 8 s of sim time
    have passed after it, the controller's parameters (bad sets refused, a wrench limit taken).
    Returns the answers of every set and the wrenches received."""
    from rclpy.parameter import Parameter
    tmp = tmp_path_factory.mktemp('tuned')
    use_domain(53)
    lis = Listener(TOPICS, name='tuner')
    # the plant change inside the depth hold of 25-40 s (nominal.yaml): judged there, the wrench
    # moves by the offset alone (in the ramp of 10-25 s its own change added 4-8 N)
    proc = start_bringup('--scenario', 'nominal', '--duration', '45.0', domain_id=53, log_dir=tmp)
    run: dict = {}
    try:
        lis.wait_for('controller/wrench', 2750, timeout=300)  # t >= 27.5 s
        run['buoyancy'] = _set(lis.node, '/simulator', [Parameter('buoyancy_offset', value=40.0)])
        run['t_plant'] = stamp_to_ns(lis.get('controller/wrench')[-1].header.stamp) * 1e-9
        flipped = [1.0, -1.0, 1.0, 1.0, 1.0, 1.0]
        run['damping'] = _set(lis.node, '/simulator', [Parameter('damping_scale', value=flipped)])
        # the plant test judges (t_plant + 4, t_plant + 8]: the controller's sets come after it
        deadline = time.monotonic() + 300
        while stamp_to_ns(lis.get('controller/wrench')[-1].header.stamp) * 1e-9 <= run['t_plant'] + 8.5:
            assert time.monotonic() < deadline, 'sim time stopped before t_plant + 8.5 s'
            time.sleep(0.02)
        run['bad'] = [_set(lis.node, '/controller', [Parameter('z.k_min', value=1e6)]),
                      _set(lis.node, '/controller', [Parameter('z.mu', value=float('nan'))]),
                      _set(lis.node, '/controller', [Parameter('controller_type', value='lqr')])]
        run['kept'] = _get(lis.node, '/controller', ['z.k_min', 'z.mu', 'controller_type'])
        run['t_limit'] = stamp_to_ns(lis.get('controller/wrench')[-1].header.stamp)
        run['limit'] = _set(lis.node, '/controller', [Parameter('wrench_limit', value=[1.0] * 6)])
        # the listener lags the controller: wrenches stamped before the set took effect may
        # still arrive, so judge those received 500 samples after the set was answered
        run['n_after'] = len(lis.get('controller/wrench'))
        lis.wait_for('controller/wrench', run['n_after'] + 600, timeout=300)
    finally:
        proc.wait(timeout=600)
        lis.close()
    run['code'] = proc.returncode
    run['wrenches'] = lis.get('controller/wrench')
    return run


def test_a_parametric_change_through_the_parameter_service_changes_the_plant(tuned):
    assert tuned['code'] == 0
    assert tuned['buoyancy'][0].successful and not tuned['damping'][0].successful
    t_set = tuned['t_plant']
    w = np.array([(stamp_to_ns(m.header.stamp) * 1e-9, m.wrench.force.z) for m in tuned['wrenches']])
    before = w[(w[:, 0] > t_set - 1.5) & (w[:, 0] <= t_set), 1].mean()  # the hold, past the ramp's end
    after = w[(w[:, 0] > t_set + 4) & (w[:, 0] <= t_set + 8), 1].mean()
    assert after - before == pytest.approx(40.0, abs=8.0)  # the controller now holds 40 N more buoyancy down


def test_live_tuning_takes_effect_and_invalid_values_change_nothing(tuned):
    assert tuned['code'] == 0
    k_min, mu, ctype = tuned['bad']
    assert not k_min[0].successful and 'k_min' in k_min[0].reason
    assert not mu[0].successful
    assert not ctype[0].successful and 'controller_type' in ctype[0].reason
    kept = tuned['kept']
    assert kept[0].double_value == pytest.approx(0.2) and kept[2].string_value == 'iagsta'
    assert tuned['limit'][0].successful
    wrenches = [(stamp_to_ns(m.header.stamp), wrench_to_array(m.wrench)) for m in tuned['wrenches']]
    before = [w for t, w in wrenches if t <= tuned['t_limit']]
    after = [w for _, w in wrenches[tuned['n_after'] + 500:]]
    assert max(np.abs(w).max() for w in before) > 1.0
    assert max(np.abs(w).max() for w in after) <= 1.0 + 1e-12
