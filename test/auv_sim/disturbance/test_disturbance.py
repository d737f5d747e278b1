"""Disturbances: push pulses and frames, Gauss-Markov current, waves, schedule and config."""
import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auv_control.errors import ConfigError
from auv_control.model.kinematics import Rzyx
from auv_sim.disturbance.config import schedule_from_config
from auv_sim.disturbance.schedule import (
    CurrentRun,
    DisturbanceSchedule,
    GaussMarkovCurrent,
    Push,
    Waves,
    push_wrench,
)

CONFIG = {
    'pushes': [{'start': 20.0, 'duration': 0.5, 'force': [0, 0, -40], 'torque': [0, 0, 0],
                'frame': 'world'}],
    'current': {'speed': 0.1, 'direction_deg': 30, 'mu': 0.0, 'sigma': 0.0, 'min': 0.0, 'max': 0.5},
    'waves': {'amplitude': 5.0, 'period': 4.0},
    'parametric': [{'time': 0.0, 'set': {'buoyancy_offset': 2.0}}],
}
WRENCH = np.array([10.0, -4.0, 30.0, 1.0, -2.0, 0.5])


def impulse(push, n=200_001):
    t = np.linspace(push.start - 0.1, push.start + push.duration + 0.1, n)
    w = np.array([push_wrench([push], ti, np.eye(3)) for ti in t])
    return np.trapezoid(w, t, axis=0)


@pytest.mark.parametrize('ramp_fraction', [0.1, 0.25, 0.5])
def test_push_impulse_is_peak_times_duration_times_one_minus_ramp_fraction(ramp_fraction):
    push = Push(5.0, 0.8, WRENCH, frame='body', ramp_fraction=ramp_fraction)
    expected = WRENCH * 0.8 * (1.0 - ramp_fraction)  # shape factor 0.9 for the default 0.1
    np.testing.assert_allclose(impulse(push), expected, rtol=1e-6, atol=1e-9)


def test_push_has_smooth_edges_and_full_peak():
    push = Push(2.0, 1.0, WRENCH, frame='body')
    assert push.shape(2.0) == 0.0 and push.shape(3.0) == 0.0
    assert push.shape(2.0 + 1e-6) < 1e-9 and push.shape(3.0 - 1e-6) < 1e-9
    assert push.shape(2.05) == pytest.approx(0.5)
    assert push.shape(2.5) == 1.0
    np.testing.assert_array_equal(push_wrench([push], 2.5, Rzyx(0.3, 0.2, 1.0)), WRENCH)


def test_world_push_north_on_vehicle_facing_east_acts_to_port():
    push = Push(0.0, 1.0, [1.0, 0, 0, 0, 0, 1.0], frame='world')  # north force, yaw torque
    w = push_wrench([push], 0.5, Rzyx(0.0, 0.0, math.pi / 2))
    np.testing.assert_allclose(w, [0.0, -1.0, 0.0, 0.0, 0.0, 1.0], atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(angles=st.tuples(st.floats(-3, 3), st.floats(-1.5, 1.5), st.floats(-3, 3)))
def test_world_push_is_rotated_into_body_by_R_transpose(angles):
    R = Rzyx(*angles)
    pushes = [Push(0.0, 1.0, WRENCH, frame='world'), Push(0.2, 1.0, -0.5 * WRENCH, frame='body')]
    w = push_wrench(pushes, 0.6, R)
    expected = np.concatenate([R.T @ WRENCH[:3], R.T @ WRENCH[3:]]) - 0.5 * WRENCH
    np.testing.assert_allclose(w, expected, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm((R @ (w + 0.5 * WRENCH)[:3])), np.linalg.norm(WRENCH[:3]))


def test_constant_current_is_the_zero_mu_zero_sigma_case():
    run = CurrentRun(GaussMarkovCurrent(0.2, math.radians(30), v_max=0.5, seed=7))
    for _ in range(100):
        v = run.advance(0.05)
    np.testing.assert_allclose(v, [0.2 * math.cos(math.radians(30)), 0.1, 0.0])


def gm(seed):
    return GaussMarkovCurrent(0.2, 0.5, mu=0.1, sigma=0.3, v_min=0.05, v_max=0.4,
                              direction_mu=0.05, direction_sigma=0.2, vertical=0.01, seed=seed)


def run(current, n=2000, dt=0.1):
    r = CurrentRun(current)
    return np.array([r.advance(dt) for _ in range(n)])


def test_the_process_is_immutable_and_each_run_starts_from_its_start_and_seed():
    c = gm(4)
    first = run(c, n=50)
    np.testing.assert_array_equal(run(c, n=50), first)  # a second run repeats the first
    s = c.initial()
    assert c.step(s, 0.1, (0.0, 0.0)) == c.step(s, 0.1, (0.0, 0.0)) and s == c.initial()
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.mu = 0.5


def test_gauss_markov_is_reproducible_with_the_same_seed_and_differs_with_another():
    a, b, c = run(gm(1)), run(gm(1)), run(gm(2))
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


def test_gauss_markov_speed_stays_within_bounds_and_moves():
    v = run(gm(3))
    speed = np.linalg.norm(v[:, :2], axis=1)
    assert speed.min() >= 0.05 - 1e-12 and speed.max() <= 0.4 + 1e-12
    assert np.ptp(speed) > 0.1  # the bounds are actually reached or approached
    np.testing.assert_array_equal(v[:, 2], 0.01)


def test_gauss_markov_rejects_speed_outside_bounds():
    with pytest.raises(ConfigError, match='speed'):
        GaussMarkovCurrent(0.6, 0.0, v_max=0.5)


def test_wave_force_decays_with_depth_as_exp_minus_kz():
    waves = Waves(amplitude=5.0, period=4.0, surge_amplitude=2.0, direction=0.0)
    k = (2 * math.pi / 4.0) ** 2 / 9.81
    surface, deep = waves.wrench(0.0, np.eye(3), 0.0), waves.wrench(0.0, np.eye(3), 1.5)
    assert surface[2] == pytest.approx(5.0)
    assert deep[2] == pytest.approx(5.0 * math.exp(-k * 1.5))
    quarter = waves.wrench(1.0, np.eye(3), 0.0)  # a quarter period later: horizontal peak
    np.testing.assert_allclose(quarter, [2.0, 0, 0, 0, 0, 0], atol=1e-12)


def test_schedule_wrench_is_pushes_plus_waves():
    sched = schedule_from_config(CONFIG, seed=0)
    R = Rzyx(0.0, 0.0, 0.7)
    t, depth = 20.25, 0.5
    expected = push_wrench(sched.pushes, t, R) + sched.waves.wrench(t, R, depth)
    np.testing.assert_allclose(sched.wrench(t, R, depth), expected)
    assert sched.wrench(t, R, depth)[2] < -30  # the upward (NED -z) push dominates


def test_schedule_without_current_returns_zero_current():
    assert DisturbanceSchedule().current_run() is None


def test_schedule_is_deterministic_for_a_seed():
    cfg = {'current': {'speed': 0.1, 'mu': 0.2, 'sigma': 0.05, 'max': 0.5},
           'waves': {'amplitude': 3.0, 'period': 5.0, 'components': 4}}
    a, b, c = (schedule_from_config(cfg, seed=s) for s in (11, 11, 12))
    assert a.waves == b.waves and a.waves != c.waves
    ca, cb = ([r.advance(0.1) for _ in range(50)] for r in (a.current_run(), b.current_run()))
    np.testing.assert_array_equal(ca, cb)


def test_parametric_due_returns_each_change_exactly_once_over_consecutive_steps():
    changes = [(0.0, {'buoyancy_offset': 2.0}), (0.3, {'damping_scale': [1, 1, 1, 1, 1, 2.0]}),
               (0.3, {'buoyancy_offset': 0.0}), (1.234, {'added_mass_scale': 1.1}), (9.0, {'x': 1.0})]
    sched = DisturbanceSchedule(parametric=list(reversed(changes)))
    dt, got, t_prev = 0.1, [], -math.inf
    for k in range(60):
        t = k * dt
        got += sched.parametric_due(t_prev, t)
        t_prev = t
    assert sorted(map(repr, got)) == sorted(repr(c) for _, c in changes[:4])
    assert got[0] == {'buoyancy_offset': 2.0}
    assert sched.parametric_due(5.0, 5.0) == []


def test_parametric_due_returns_copies():
    sched = DisturbanceSchedule(parametric=[(1.0, {'damping_scale': [1.0] * 6})])
    sched.parametric_due(0.0, 1.0)[0]['damping_scale'][5] = 9.0
    assert sched.parametric_due(0.0, 1.0)[0]['damping_scale'][5] == 1.0


def test_config_example_loads():
    sched = schedule_from_config(CONFIG, seed=0)
    assert len(sched.pushes) == 1 and sched.pushes[0].frame == 'world'
    np.testing.assert_allclose(sched.current_run().advance(0.1), [0.1 * math.cos(math.pi / 6), 0.05, 0.0])
    assert sched.parametric_due(-math.inf, 0.0) == [{'buoyancy_offset': 2.0}]
    assert schedule_from_config({}, seed=0).current_model is None


@pytest.mark.parametrize('cfg, match', [
    ({'gusts': []}, "unknown key 'gusts'"),
    ({'pushes': {'start': 1}}, 'pushes must be a list'),
    ({'pushes': [{'duration': 1}]}, r"pushes\[0\].*'start'"),
    ({'pushes': [{'start': 1, 'duration': 0}]}, r'pushes\[0\]\.duration.*0'),
    ({'pushes': [{'start': 1, 'duration': 1, 'force': [1, 2]}]}, r'pushes\[0\]\.force.*\[1, 2\]'),
    ({'pushes': [{'start': 1, 'duration': 1, 'torque': [0, 0, 'x']}]}, r'pushes\[0\]\.torque'),
    ({'pushes': [{'start': 1, 'duration': 1, 'frame': 'ned'}]}, r"pushes\[0\]\.frame.*'ned'"),
    ({'pushes': [{'start': 1, 'duration': 1, 'ramp_fraction': 0.7}]}, r'pushes\[0\]\.ramp_fraction.*0.7'),
    ({'pushes': [{'start': float('nan'), 'duration': 1}]}, r'pushes\[0\]\.start.*nan'),
    ({'current': {'direction_deg': 10}}, "current: missing key 'speed'"),
    ({'current': {'speed': 0.6, 'max': 0.5}}, r'current\.speed.*0.6'),
    ({'current': {'speed': 0.1, 'sigma': -1}}, r'current\.sigma.*-1'),
    ({'current': {'speed': 0.1, 'speeed': 1}}, "current: unknown key 'speeed'"),
    ({'waves': {'period': 4.0}}, "waves: missing key 'amplitude'"),
    ({'waves': {'amplitude': 1.0, 'period': -4.0}}, r'waves\.period.*-4'),
    ({'waves': {'amplitude': 1.0, 'period': 4.0, 'components': 0}}, r'waves\.components.*0'),
    ({'parametric': [{'set': {'a': 1}}]}, r"parametric\[0\].*'time'"),
    ({'parametric': [{'time': 1.0, 'set': {}}]}, r'parametric\[0\]\.set'),
    ({'parametric': [{'time': 1.0, 'set': {'damping_scale': [1, 'a']}}]},
     r'parametric\[0\]\.set\.damping_scale.*a'),
])
def test_bad_config_raises_config_error_naming_key_and_value(cfg, match):
    with pytest.raises(ConfigError, match=match):
        schedule_from_config(cfg, seed=0)
