"""Sensor-sample validation, staleness supervision and the output guards (no ROS)."""
from __future__ import annotations

import numpy as np
import pytest

from auv_control.config.params import SampleLimits
from auv_control.errors import ConfigError
from auv_control.estimation.validation import (
    Supervisor,
    check_command,
    check_imu,
    check_pressure,
    guard_thrust,
    guard_wrench,
    hold_wrench,
    imu_reason,
)
from auv_control.model.dynamics import restoring
from auv_control.model.dynamics_kernels import P_ATM
from auv_control.model.vehicle import load_vehicle

LIM = SampleLimits()
RHO, G = 1000.0, 9.81
Q1 = np.array([1.0, 0.0, 0.0, 0.0])
Z3 = np.zeros(3)


def test_a_plausible_pressure_gives_its_depth():
    depth, why = check_pressure(P_ATM + RHO * G * 2.0, RHO, G, LIM)
    assert why is None and depth == pytest.approx(2.0)


@pytest.mark.parametrize('p, reason', [(float('nan'), 'non_finite'), (float('inf'), 'non_finite'),
                                       (-float('inf'), 'non_finite'), (1e12, 'depth'), (0.0, 'depth'),
                                       (-1e5, 'depth')])
def test_bad_pressures_are_rejected_with_their_reason(p, reason):
    assert check_pressure(p, RHO, G, LIM) == (None, reason)


def test_depth_bounds_are_configurable():
    p = P_ATM + RHO * G * 150.0
    assert check_pressure(p, RHO, G, LIM)[1] == 'depth'
    assert check_pressure(p, RHO, G, SampleLimits(depth_max=200.0))[1] is None


def test_a_nearly_unit_quaternion_is_renormalised():
    (q, _, _), why = check_imu(Q1 * 1.005, Z3, Z3, LIM)
    assert why is None and np.linalg.norm(q) == pytest.approx(1.0)


@pytest.mark.parametrize('q, omega, f, reason', [
    (np.zeros(4), Z3, Z3, 'quaternion'),
    (Q1 * 2.0, Z3, Z3, 'quaternion'),
    (np.array([0.5, 0.5, 0.0, 0.0]), Z3, Z3, 'quaternion'),
    (np.array([np.nan, 0, 0, 0]), Z3, Z3, 'non_finite'),
    (Q1, np.array([0, np.inf, 0]), Z3, 'non_finite'),
    (Q1, Z3, np.array([0, 0, -np.inf]), 'non_finite'),
    (Q1, np.array([1e9, 0, 0]), Z3, 'range'),
    (Q1, Z3, np.array([0, 0, 1e30]), 'range'),
])
def test_bad_imu_samples_are_rejected_with_their_reason(q, omega, f, reason):
    assert check_imu(q, omega, f, LIM) == (None, reason)


def test_inconsistent_limits_are_a_config_error():
    with pytest.raises(ConfigError, match='depth_min'):
        SampleLimits(depth_min=5.0, depth_max=1.0)
    with pytest.raises(ConfigError, match='quat_tolerance'):
        SampleLimits(quat_tolerance=0.0)


def test_the_same_stamp_again_is_a_duplicate_and_an_older_one_is_old():
    s = Supervisor(timeout=0.5)
    assert s.order('imu', 10) == 'new'
    s.accept('imu', 10, 0.0)
    assert s.order('imu', 10) == 'duplicate'
    assert s.order('imu', 9) == 'old'
    assert s.order('imu', 11) == 'new'
    assert s.order('pressure', 10) == 'new'  # arming does not make the other sensor's stamp a duplicate


def test_nothing_is_stale_before_the_first_sample():
    s = Supervisor(timeout=0.5)
    assert s.update(now_ns=10**12, steady=1e6) is None and not s.active


def test_a_sensor_older_than_the_timeout_on_the_ros_clock_enters_failsafe_and_fresh_data_leaves_it():
    s = Supervisor(timeout=0.5)
    s.accept('pressure', 0, 0.0)
    s.accept('imu', 0, 0.0)
    s.accept('imu', 600_000_000, 0.01)  # IMU keeps coming, pressure does not
    assert s.update(now_ns=600_000_000, steady=0.01) == 'enter'
    assert s.active and s.stale == ('pressure',) and s.entries == 1
    assert s.update(now_ns=610_000_000, steady=0.02) is None
    s.accept('pressure', 610_000_000, 0.02)
    s.accept('imu', 610_000_000, 0.02)
    assert s.update(now_ns=610_000_000, steady=0.02) == 'leave' and not s.active


def test_sensors_stopping_entirely_is_caught_on_the_steady_clock_though_the_ros_clock_stopped():
    s = Supervisor(timeout=0.5)
    s.accept('pressure', 5_000_000_000, 100.0)
    s.accept('imu', 5_000_000_000, 100.0)
    assert s.update(now_ns=5_000_000_000, steady=100.4) is None
    assert s.update(now_ns=5_000_000_000, steady=100.6, hold_steady=True) is None  # node is the one waiting
    assert s.update(now_ns=5_000_000_000, steady=100.6) == 'enter'
    assert set(s.stale) == {'pressure', 'imu'}
    assert s.stale_on_ros_clock(5_000_000_000) == ()
    assert s.stale_on_ros_clock(5_600_000_000) == ('pressure', 'imu')


def test_duplicates_keep_a_source_alive_on_the_steady_clock_only():
    s = Supervisor(timeout=0.5)
    s.accept('pressure', 0, 0.0)
    s.accept('imu', 0, 0.0)
    s.alive('pressure', 0.45)
    s.alive('imu', 0.45)
    assert s.update(now_ns=0, steady=0.8) is None
    assert s.update(now_ns=600_000_000, steady=0.8) == 'enter'


def test_the_hold_wrench_is_the_nominal_buoyancy_compensation_on_the_controlled_axes():
    m = load_vehicle('leonard')
    eta = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.3])
    mask = np.array([False, False, True, False, False, True])
    tau = hold_wrench(m, eta, mask, np.full(6, 1e3))
    assert tau[2] == pytest.approx(restoring(m, eta)[2])
    assert np.all(tau[~mask] == 0.0)
    assert np.all(np.abs(hold_wrench(m, eta, mask, np.full(6, 0.1))) <= 0.1)


def test_the_wrench_guard_replaces_non_finite_and_clips_out_of_limit_values():
    lim = np.array([10.0, 10, 10, 1, 1, 1])
    tau, ok = guard_wrench(np.array([1.0, 2, 3, 0.1, 0.2, 0.3]), lim)
    assert ok and tau.tolist() == [1.0, 2, 3, 0.1, 0.2, 0.3]
    tau, ok = guard_wrench(np.array([np.nan, 0, 0, 0, 0, 0]), lim)
    assert not ok and np.all(tau == 0)
    tau, ok = guard_wrench(np.array([1e9, 0, 0, 0, 0, -np.inf]), lim, fallback=np.ones(6))
    assert not ok and tau.tolist() == [1.0, 1, 1, 1, 1, 1]
    tau, ok = guard_wrench(np.array([1e9, 0, 0, 0, 0, -5]), lim)
    assert not ok and tau.tolist() == [10.0, 0, 0, 0, 0, -1]


def test_the_thrust_guard_keeps_limits_and_zeroes_failed_thrusters():
    lo, hi = np.array([-1.0, -1, -2]), np.array([2.0, 2, 1])
    u, ok = guard_thrust(np.array([0.5, -0.5, 0.5]), lo, hi)
    assert ok and u.tolist() == [0.5, -0.5, 0.5]
    u, ok = guard_thrust(np.array([5.0, -5.0, 0.5]), lo, hi, failed=(2,))
    assert not ok and u.tolist() == [2.0, -1.0, 0.0]
    u, ok = guard_thrust(np.array([np.nan, 0.0, 0.0]), lo, hi)
    assert not ok and u.tolist() == [0.0, 0.0, 0.0]
    u, ok = guard_thrust(np.array([0.0, 0.0]), lo, hi)
    assert not ok and u.tolist() == [0.0, 0.0, 0.0]


def test_a_thrust_command_is_checked_for_shape_finiteness_and_size():
    lo, hi = np.array([-1.0, -2.0]), np.array([2.0, 1.0])
    assert check_command(np.array([2.0, -2.0]), lo, hi) is None
    assert check_command(np.array([2.01, 0.0]), lo, hi) is None  # within 1 %
    assert check_command(np.array([2.1, 0.0]), lo, hi) == 'oversize'
    assert check_command(np.array([0.0, -1e6]), lo, hi) == 'oversize'
    assert check_command(np.array([0.0, np.nan]), lo, hi) == 'non_finite'
    assert check_command(np.array([0.0]), lo, hi) == 'shape'


def test_imu_reason_takes_any_float_without_a_numpy_warning_and_agrees_with_check_imu():
    import timeit
    import warnings
    huge, nan, inf = 1e300, float('nan'), float('inf')
    cases = [((huge, huge, 0, 0), (0, 0, 0), (0, 0, 0), 'quaternion'),
             ((1, 0, 0, 0), (huge, 0, 0), (0, 0, 0), 'range'),
             ((1, 0, 0, 0), (0, 0, 0), (0, 0, -huge), 'range'), ((nan, 0, 0, 0), (0, 0, 0), (0, 0, 0), 'non_finite'),
             ((1, 0, 0, 0), (0, 0, 0), (inf, 0, 0), 'non_finite'),
             ((1e-300, 0, 0, 0), (0, 0, 0), (0, 0, 0), 'quaternion'),
             ((1.004, 0, 0, 0), (0.1, 0, 0), (0, 0, -9.81), None)]
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        for q, w, f, reason in cases:
            assert imu_reason(*q, *w, *f, LIM)[0] == reason
            assert check_imu(np.array(q, float), np.array(w, float), np.array(f, float), LIM)[1] == reason
    args = (*cases[0][0], *cases[0][1], *cases[0][2], LIM)
    n = 100_000
    cost = timeit.timeit(lambda: imu_reason(*args), number=n) / n
    print(f'\n  imu_reason: {cost * 1e6:.2f} us per rejected sample')
