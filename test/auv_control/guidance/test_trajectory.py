"""Reference profiles: exact derivatives, smooth blends, config loading and its errors."""
import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from auv_control.errors import ConfigError
from auv_control.guidance.reference_config import reference_from_config
from auv_control.guidance.trajectory import (
    Constant,
    Reference,
    Sinusoid,
    Spline,
    Waypoints,
    profile_from_csv,
)

H = 1e-5  # finite-difference step (s)

PROFILES = {
    'constant': Constant(0.5),
    'waypoints': Waypoints((0.0, 10.0, 30.0, 50.0), (0.3, 0.3, 0.8, 0.5)),
    'sinusoid': Sinusoid(0.5, 0.2, 8.0, phase=0.4, start=2.0),
    'sinusoid_no_ramp': Sinusoid(0.5, 0.2, 8.0, phase=0.4, start=2.0, ramp=0.0),
    'spline_clamped': Spline((0.0, 5.0, 12.0, 20.0), (0.2, 0.9, 0.4, 0.6)),
    'spline_natural': Spline((0.0, 5.0, 12.0, 20.0), (0.2, 0.9, 0.4, 0.6), bc='natural'),
}


def central_difference(f, t):
    return (f(t + H) - f(t - H)) / (2 * H)


# Times where a profile is only C0 (velocity steps) or C1 (acceleration steps), by design:
# a plain sinusoid starting with nonzero slope, a natural spline entering its hold, and the
# clamped spline (zero slope, nonzero curvature) entering its hold.
C0_AT = {'sinusoid_no_ramp': (2.0,), 'spline_natural': (0.0, 20.0)}
C1_AT = {**C0_AT, 'spline_clamped': (0.0, 20.0)}


def near(t, knots):
    return any(abs(t - k) < 2 * H for k in knots)


@pytest.mark.parametrize('name', PROFILES)
@settings(max_examples=60, deadline=None)
@given(t=st.floats(-5.0, 60.0))
@example(t=0.0)
@example(t=2.0)
@example(t=5.0)
@example(t=10.0)
@example(t=12.0)
@example(t=30.0)
@example(t=50.0)
def test_derivatives_match_finite_differences(name, t):
    prof = PROFILES[name]
    _, vel, acc = prof.sample(t)
    if not near(t, C0_AT.get(name, ())):
        assert vel == pytest.approx(central_difference(lambda s: prof.sample(s)[0], t), abs=1e-6)
    if not near(t, C1_AT.get(name, ())):
        assert acc == pytest.approx(central_difference(lambda s: prof.sample(s)[1], t), abs=1e-5)


@pytest.mark.parametrize('knot', [0.0, 10.0, 30.0, 50.0])
def test_waypoint_blends_are_continuous_in_pos_vel_acc_at_knots(knot):
    prof = PROFILES['waypoints']
    before, at, after = (np.array(prof.sample(knot + d)) for d in (-1e-9, 0.0, 1e-9))
    np.testing.assert_allclose(before, at, atol=1e-7)
    np.testing.assert_allclose(after, at, atol=1e-7)
    assert at[1] == 0.0 and at[2] == 0.0


def test_waypoints_pass_through_values_and_hold_outside():
    prof = PROFILES['waypoints']
    for t, v in zip(prof.times, prof.values, strict=True):
        assert prof.sample(t)[0] == pytest.approx(v)
    assert prof.sample(-3.0) == (0.3, 0.0, 0.0)
    assert prof.sample(99.0) == (0.5, 0.0, 0.0)
    assert prof.sample(40.0)[0] == pytest.approx(0.65)  # midpoint of the blend


def test_sinusoid_holds_before_start_is_c2_at_start_and_plain_after_ramp():
    s = PROFILES['sinusoid']
    hold = 0.5 + 0.2 * math.sin(0.4)
    assert s.sample(0.0) == (hold, 0.0, 0.0)
    np.testing.assert_allclose(s.sample(2.0 + 1e-9), (hold, 0.0, 0.0), atol=1e-7)
    w = 2 * math.pi / 8.0
    t = 2.0 + 8.0 + 3.3
    arg = w * (t - 2.0) + 0.4
    np.testing.assert_allclose(s.sample(t), (0.5 + 0.2 * math.sin(arg), 0.2 * w * math.cos(arg),
                                             -0.2 * w * w * math.sin(arg)))


def test_spline_interpolates_and_clamped_ends_have_zero_slope():
    s = PROFILES['spline_clamped']
    for t, v in zip(s.times, s.values, strict=True):
        assert s.sample(t)[0] == pytest.approx(v)
    assert s.sample(1e-9)[1] == pytest.approx(0.0, abs=1e-6)
    assert s.sample(-1.0) == (0.2, 0.0, 0.0)
    assert s.sample(25.0) == (0.6, 0.0, 0.0)


def test_profile_from_csv_reads_the_column(tmp_path):
    f = tmp_path / 'ref.csv'
    f.write_text('t,z,psi\n0,0.3,0\n5,0.6,10\n10,0.4,20\n')
    s = profile_from_csv(f, 'z')
    assert s.times == (0.0, 5.0, 10.0)
    assert s.sample(5.0)[0] == pytest.approx(0.6)


@pytest.mark.parametrize('text, match', [
    ('t,x\n0,1\n1,2\n', "column 'z'"),
    ('time,z\n0,1\n1,2\n', "column 't'"),
    ('t,z\n0,1\n1,abc\n', 'line 3'),
    ('t,z\n0,1\n0,2\n', 'strictly increasing'),
    ('t,z\n0,1\n', 'at least 2'),
    ('', 'empty'),
])
def test_bad_csv_raises_config_error_naming_file_and_column(tmp_path, text, match):
    f = tmp_path / 'bad.csv'
    f.write_text(text)
    with pytest.raises(ConfigError, match=match) as err:
        profile_from_csv(f, 'z')
    assert 'bad.csv' in str(err.value)


def test_missing_csv_file_is_named(tmp_path):
    with pytest.raises(ConfigError, match='nope.csv'):
        profile_from_csv(tmp_path / 'nope.csv', 'z')


def test_reference_holds_unprofiled_axes_and_sample_many_matches_sample():
    ref = Reference({2: PROFILES['waypoints'], 5: PROFILES['sinusoid']}, hold=[1, 2, 0, 0, 0, 0])
    times = np.linspace(-1.0, 55.0, 41)
    pos, vel, acc = ref.sample_many(times)
    assert pos.shape == vel.shape == acc.shape == (41, 6)
    for i, t in enumerate(times):
        p, v, a = ref.sample(t)
        np.testing.assert_array_equal(pos[i], p)
        np.testing.assert_array_equal(vel[i], v)
        np.testing.assert_array_equal(acc[i], a)
    np.testing.assert_array_equal(pos[:, :2], np.tile([1.0, 2.0], (41, 1)))
    assert not vel[:, [0, 1, 3, 4]].any()


def test_reference_rejects_bad_axis_and_hold():
    with pytest.raises(ConfigError, match='axis'):
        Reference({6: Constant(0.0)})
    with pytest.raises(ConfigError, match='hold'):
        Reference({}, hold=[0.0] * 5)


def test_config_example_loads_with_degrees_converted(tmp_path):
    (tmp_path / 'ref.csv').write_text('t,x\n0,0\n10,2\n')
    cfg = {
        'z': {'type': 'waypoints', 'times': [0, 10, 30, 50], 'values': [0.3, 0.3, 0.8, 0.5]},
        'psi': {'type': 'sinusoid', 'offset_deg': 0, 'amplitude_deg': 45, 'period': 40, 'ramp': 0},
        'theta': {'type': 'constant', 'value_deg': 10},
        'phi': {'type': 'waypoints', 'times': [0, 10], 'values_deg': [0, 90]},
        'y': {'type': 'constant', 'value': 0.5},
        'x': {'type': 'csv', 'file': 'ref.csv', 'column': 'x'},
    }
    ref = reference_from_config(cfg, base_dir=tmp_path)
    pos, _, _ = ref.sample(10.0)
    np.testing.assert_allclose(pos, [2.0, 0.5, 0.3, math.pi / 2, math.radians(10), math.radians(45)])


def test_csv_on_an_angle_axis_is_in_degrees(tmp_path):
    (tmp_path / 'yaw.csv').write_text('t,psi\n0,0\n10,180\n')
    ref = reference_from_config({'psi': {'type': 'csv', 'file': 'yaw.csv', 'column': 'psi'}}, tmp_path)
    assert ref.sample(10.0)[0][5] == pytest.approx(math.pi)


@pytest.mark.parametrize('cfg, match', [
    ({'depth': {'type': 'constant', 'value': 1}}, "axis 'depth'"),
    ({'z': {'type': 'ramp'}}, "'z'.*'type'"),
    ({'z': {'value': 1}}, "'z'.*'type'"),
    ({'z': {'type': 'constant'}}, "'z'.*missing key 'value'"),
    ({'z': {'type': 'sinusoid', 'offset': 0, 'amplitude': 1}}, "'z'.*missing key 'period'"),
    ({'psi': {'type': 'constant', 'value': 10}}, "'psi'.*'value'.*value_deg"),
    ({'psi': {'type': 'waypoints', 'times': [0, 1], 'values': [0, 1]}}, "'psi'.*'values'"),
    ({'z': {'type': 'constant', 'value': 1, 'extra': 2}}, "'z'.*'extra'"),
    ({'z': {'type': 'waypoints', 'times': [0, 1, 2], 'values': [0, 1]}}, "'z'.*'values'.*'times'"),
    ({'psi': {'type': 'waypoints', 'times': [0, 1], 'values_deg': [0, 1, 2]}}, "'psi'.*'values_deg'"),
    ({'z': {'type': 'waypoints', 'times': [0, 2, 1], 'values': [0, 1, 2]}}, "'z'.*'times'.*increasing"),
    ({'z': {'type': 'waypoints', 'times': [0, 1], 'values': [0, float('nan')]}}, "'z'.*'values'.*finite"),
    ({'z': {'type': 'waypoints', 'times': 5, 'values': [0]}}, "'z'.*'times'"),
    ({'z': {'type': 'constant', 'value': float('inf')}}, "'z'.*'value'"),
    ({'z': {'type': 'constant', 'value': 'deep'}}, "'z'.*'value'"),
    ({'z': {'type': 'sinusoid', 'offset': 0, 'amplitude': 1, 'period': 0}}, "'z'.*'period'"),
    ({'z': {'type': 'sinusoid', 'offset': 0, 'amplitude': 1, 'period': 5, 'ramp': -1}}, "'z'.*'ramp'"),
    ({'z': {'type': 'spline', 'times': [0, 1], 'values': [0, 1], 'bc': 'periodic'}}, "'z'.*'bc'"),
    ({'z': {'type': 'csv', 'file': 'missing.csv', 'column': 'z'}}, "'z'.*missing.csv"),
    ({'z': {'type': 'csv', 'file': 'missing.csv'}}, "'z'.*'column'"),
])
def test_bad_config_raises_config_error_naming_axis_and_key(tmp_path, cfg, match):
    with pytest.raises(ConfigError, match=match):
        reference_from_config(cfg, base_dir=tmp_path)
