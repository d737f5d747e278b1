"""Plant profiles (auv_sim.plant.realism): per-seed draws, and the numpy oracle of the thruster and
sensor stages (test/oracles/realism_oracle.py) that the kernels are checked against."""
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from realism_oracle import (
    command_from_force,
    delay_line,
    delay_step,
    gyro_bias_step,
    pressure_measurement,
    quantise,
    reading_is_new,
    sample_and_hold,
    thrust_from_command,
)

from auv_control.errors import ConfigError
from auv_control.model.vehicle import load_vehicle
from auv_sim.plant.realism import (
    IDEAL,
    PlantProfile,
    check_vehicle,
    damping_factor,
    delay_samples,
    draw_plant,
    heading_noise,
    load_profile,
    plant_thrusters,
    pressure_latency,
    profile_from_config,
)

NOMINAL = load_vehicle('leonard')  # the vehicle `pool` models
POOL = load_profile('pool')
F_MAX, F_MIN = 51.5, -40.2


def _hydro(p):
    return np.concatenate([p.added_mass, p.linear_damping, p.quadratic_damping, p.r_g, p.r_b,
                           [p.buoyancy_offset]])


# --- profiles ---------------------------------------------------------------------------

def test_pool_profile_loads_and_differs_from_ideal():
    assert POOL.name == 'pool' and POOL.vehicle == 'leonard' and IDEAL.vehicle is None
    assert POOL.draws_hydrodynamics and not IDEAL.draws_hydrodynamics
    assert 0 < POOL.deadband < 0.2 and POOL.esc_step > 0 and POOL.thruster_delay > 0
    assert load_profile('ideal') is IDEAL


def test_profile_loads_from_a_path_and_keeps_null_noise(tmp_path):
    path = tmp_path / 'tank.yaml'
    path.write_text('name: tank\nsource: "test"\ndeadband: 0.05\ngyro_noise: null\nr_b_band: [0.001, 0.001, 0.002]\n')
    prof = load_profile(path)
    assert prof.name == 'tank' and prof.deadband == 0.05 and prof.gyro_noise is None
    assert prof.r_b_band == (0.001, 0.001, 0.002) and prof.draws_hydrodynamics


def test_a_profile_without_the_new_keys_loads_with_neutral_defaults():
    prof = profile_from_config({'name': 'old', 'deadband': 0.05, 'linear_damping_band': 0.25, 'sensor_delay': 0.02})
    assert prof.vehicle is None and prof.damping_distribution == 'uniform' and prof.thruster_lag is None
    assert not prof.deadband_compensation and prof.pressure_period == 0.0 and prof.pressure_latency is None
    assert prof.heading_noise is None and pressure_latency(prof) == 0.02  # the pressure keeps the IMU's latency


def test_new_profile_keys_load_and_are_checked():
    prof = profile_from_config({'name': 'x', 'vehicle': 'leonard', 'damping_distribution': 'loguniform',
                                'quadratic_damping_band': 2.0, 'deadband_compensation': True, 'thruster_lag': 0.05,
                                'pressure_period': 0.04, 'pressure_latency': None, 'heading_noise': 0.03})
    assert prof.quadratic_damping_band == 2.0 and prof.deadband_compensation and prof.thruster_lag == 0.05
    for bad, match in (({'damping_distribution': 'gaussian'}, 'damping_distribution'),
                       ({'deadband_compensation': 1}, 'deadband_compensation'),
                       ({'thruster_lag': 0.0}, 'thruster_lag'), ({'vehicle': ''}, 'vehicle'),
                       ({'pressure_period': -0.01}, 'pressure_period'), ({'heading_noise': -1.0}, 'heading_noise')):
        with pytest.raises(ConfigError, match=match):
            profile_from_config({'name': 'x', **bad})
    with pytest.raises(ConfigError, match='quadratic_damping_band'):  # a relative band < 1 under uniform only
        PlantProfile(quadratic_damping_band=1.5)


def test_a_profile_for_another_vehicle_is_refused():
    check_vehicle(POOL, 'leonard')
    check_vehicle(IDEAL, 'bluerov2_heavy')
    with pytest.raises(ConfigError, match=r"'pool' models the vehicle 'leonard', not 'bluerov2_heavy'"):
        draw_plant(load_vehicle('bluerov2_heavy'), POOL, 0)
    with pytest.raises(ConfigError, match='leonard'):  # also where the profile draws nothing
        draw_plant(load_vehicle('bluerov2_heavy'), PlantProfile(name='t', vehicle='leonard', deadband=0.1), 0)


def test_realism_is_ros_free():
    code = 'import sys, auv_sim.plant.realism; assert "rclpy" not in sys.modules'
    subprocess.run([sys.executable, '-c', code], check=True)


def test_negative_band_is_rejected():
    with pytest.raises(ConfigError, match='added_mass_band'):
        PlantProfile(added_mass_band=-0.1)


def test_relative_band_of_one_is_rejected():
    with pytest.raises(ConfigError, match='quadratic_damping_band'):
        PlantProfile(quadratic_damping_band=1.0)


def test_inverted_buoyancy_range_is_rejected():
    with pytest.raises(ConfigError, match='buoyancy_range'):
        PlantProfile(buoyancy_range=(1.0, -1.0))


def test_unknown_profile_key_is_rejected():
    with pytest.raises(ConfigError, match='deadbnd'):
        profile_from_config({'name': 'x', 'deadbnd': 0.1})


def test_profile_key_of_wrong_length_is_rejected():
    with pytest.raises(ConfigError, match='r_g_band'):
        profile_from_config({'name': 'x', 'r_g_band': [0.001, 0.001]})


def test_missing_profile_file_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match='plant profile not found'):
        load_profile(tmp_path / 'nope.yaml')


# --- per-seed draws ---------------------------------------------------------------------

def test_ideal_gives_back_the_nominal_model_itself():
    assert draw_plant(NOMINAL, IDEAL, 0) is NOMINAL
    assert draw_plant(NOMINAL, IDEAL, 12345) is NOMINAL


def test_draws_are_reproducible_per_seed():
    a, b = draw_plant(NOMINAL, POOL, 7), draw_plant(NOMINAL, POOL, 7)
    np.testing.assert_array_equal(_hydro(a), _hydro(b))


def test_draws_ignore_numpy_global_random_state():
    np.random.seed(1)
    a = _hydro(draw_plant(NOMINAL, POOL, 3))
    np.random.seed(2)
    np.random.standard_normal(100)
    np.testing.assert_array_equal(a, _hydro(draw_plant(NOMINAL, POOL, 3)))


def test_draws_differ_across_seeds():
    draws = np.array([_hydro(draw_plant(NOMINAL, POOL, s)) for s in range(20)])
    nonzero = NOMINAL.added_mass > 0
    assert len({tuple(row) for row in draws[:, :6][:, nonzero]}) == 20


def test_draws_stay_within_their_bands_over_many_seeds():
    lo, hi = POOL.buoyancy_range
    for seed in range(300):
        p = draw_plant(NOMINAL, POOL, seed)
        assert np.all(np.abs(p.added_mass - NOMINAL.added_mass) <= POOL.added_mass_band * NOMINAL.added_mass + 1e-12)
        for got, nom, band in ((p.linear_damping, NOMINAL.linear_damping, POOL.linear_damping_band),
                               (p.quadratic_damping, NOMINAL.quadratic_damping, POOL.quadratic_damping_band)):
            a = math.exp(band)  # log-uniform: a factor in [1/a, a]
            assert np.all(got >= nom / a * (1 - 1e-12)) and np.all(got <= nom * a * (1 + 1e-12))
        assert np.all(np.abs(p.r_g - NOMINAL.r_g) <= np.asarray(POOL.r_g_band) + 1e-15)
        assert np.all(np.abs(p.r_b - NOMINAL.r_b) <= np.asarray(POOL.r_b_band) + 1e-15)
        assert lo <= p.buoyancy_offset - NOMINAL.buoyancy_offset <= hi
        assert np.min(np.linalg.eigvalsh(0.5 * (p.M + p.M.T))) > 0


def test_draws_fill_their_bands():
    w = np.array([(draw_plant(NOMINAL, POOL, s).added_mass / NOMINAL.added_mass - 1) / POOL.added_mass_band
                  for s in range(300)])
    assert w.min() < -0.9 and w.max() > 0.9  # uniform on [-1, 1]: P(miss) ~ 0.95**300


def test_loguniform_damping_fills_its_log_band_around_the_nominal():
    # log(D / D_nominal) / band is uniform on [-1, 1]: it reaches +-0.9 (P(miss) ~ 0.95**300),
    # and its mean, of standard error 1 / sqrt(3 * 300 * 6) = 0.014, is within 0.06 of 0
    assert POOL.damping_distribution == 'loguniform'
    w = np.array([np.log(draw_plant(NOMINAL, POOL, s).quadratic_damping / NOMINAL.quadratic_damping)
                  / POOL.quadratic_damping_band for s in range(300)])
    assert w.min() >= -1 - 1e-12 and w.max() <= 1 + 1e-12 and w.min() < -0.9 and w.max() > 0.9
    assert abs(w.mean()) < 0.06
    # the bounds of the factor: [1/8, 8] for band ln 8
    np.testing.assert_allclose(damping_factor(math.log(8.0), np.array([-1.0, 0.0, 1.0]), 'loguniform'),
                               [1 / 8, 1.0, 8.0], rtol=1e-12)
    np.testing.assert_allclose(damping_factor(0.25, np.array([-1.0, 1.0]), 'uniform'), [0.75, 1.25], rtol=1e-15)


def test_the_damping_distribution_keeps_the_unit_draws():
    # the same unit draws under both distributions: D_uniform = nom (1 + b w), D_log = nom e^(b w)
    uni = PlantProfile(**{**POOL.__dict__, 'damping_distribution': 'uniform', 'linear_damping_band': 0.5,
                          'quadratic_damping_band': 0.5})
    log = PlantProfile(**{**POOL.__dict__, 'quadratic_damping_band': 0.5})
    a, b = draw_plant(NOMINAL, uni, 9), draw_plant(NOMINAL, log, 9)
    w = (a.quadratic_damping / NOMINAL.quadratic_damping - 1) / 0.5
    np.testing.assert_allclose(b.quadratic_damping, NOMINAL.quadratic_damping * np.exp(0.5 * w), rtol=1e-12)
    np.testing.assert_array_equal(a.added_mass, b.added_mass)


def test_each_quantity_has_its_own_draw():
    # the unit draws behind M_A, D_l, D_q, r_g, r_b: pairwise different within one seed
    units = []
    for seed in range(20):
        p = draw_plant(NOMINAL, POOL, seed)
        units.append(np.concatenate([
            (p.added_mass / NOMINAL.added_mass - 1) / POOL.added_mass_band,
            np.log(p.quadratic_damping / NOMINAL.quadratic_damping) / POOL.quadratic_damping_band,
            (p.r_g - NOMINAL.r_g) / np.asarray(POOL.r_g_band),
            (p.r_b - NOMINAL.r_b) / np.asarray(POOL.r_b_band)]))
    corr = np.corrcoef(np.array(units).T)
    off_diagonal = corr[~np.eye(len(corr), dtype=bool)]
    assert np.all(np.abs(off_diagonal) < 0.999)


def test_changing_one_band_leaves_the_other_draws_alone():
    narrow = PlantProfile(**{**POOL.__dict__, 'added_mass_band': 0.05})
    a, b = draw_plant(NOMINAL, POOL, 5), draw_plant(NOMINAL, narrow, 5)
    np.testing.assert_array_equal(a.quadratic_damping, b.quadratic_damping)
    np.testing.assert_array_equal(a.r_g, b.r_g)
    assert not np.array_equal(a.added_mass, b.added_mass)


def test_negative_seed_is_rejected():
    with pytest.raises(ConfigError, match='seed'):
        draw_plant(NOMINAL, POOL, -1)


# --- thrusters --------------------------------------------------------------------------

def test_thrust_curve_is_monotone_and_forward_is_stronger():
    u = np.linspace(-1.0, 1.0, 4001)
    f = thrust_from_command(u, F_MAX, F_MIN, POOL.deadband, POOL.curve_exponent)
    assert np.all(np.diff(f) >= 0)
    outside = np.abs(u) > POOL.deadband
    assert np.all(np.diff(f[outside & (u > 0)]) > 0) and np.all(np.diff(f[outside & (u < 0)]) > 0)
    assert f[-1] == pytest.approx(F_MAX) and f[0] == pytest.approx(F_MIN)
    assert f[-1] > -f[0]
    for x in (0.3, 0.6, 0.9):  # at every command level, not only at full scale
        fw, rv = thrust_from_command(np.array([x, -x]), F_MAX, F_MIN, POOL.deadband, POOL.curve_exponent)
        assert fw > -rv > 0


def test_thrust_is_zero_inside_the_deadband_and_continuous_at_its_edge():
    d = POOL.deadband
    u = np.linspace(-d, d, 101)
    np.testing.assert_array_equal(thrust_from_command(u, F_MAX, F_MIN, d, POOL.curve_exponent), 0.0)
    edge = thrust_from_command(np.array([d + 1e-9, -d - 1e-9]), F_MAX, F_MIN, d, POOL.curve_exponent)
    assert np.all(np.abs(edge) < 1e-6)


def test_linear_curve_without_deadband_inverts_the_driver_map():
    f = np.linspace(F_MIN, F_MAX, 101)
    u = command_from_force(f, F_MIN, F_MAX)
    np.testing.assert_allclose(thrust_from_command(u, F_MAX, F_MIN, 0.0, 1.0), f, rtol=0, atol=1e-12)


def test_driver_map_saturates_beyond_the_limits():
    np.testing.assert_array_equal(command_from_force(np.array([-100.0, 100.0]), F_MIN, F_MAX), [-1.0, 1.0])


@settings(max_examples=200, deadline=None)
@given(x=st.floats(-1e4, 1e4), step=st.sampled_from([0.0025, 0.1, 10.0, 3.7]))
def test_quantisation_error_is_at_most_half_a_step(x, step):
    q = quantise(np.array([x]), step)[0]
    assert abs(q - x) <= 0.5 * step * (1 + 1e-9)
    assert abs(q / step - round(q / step)) < 1e-6  # on the grid
    assert quantise(np.array([q]), step)[0] == q     # idempotent


def test_zero_step_leaves_values_unchanged():
    x = np.array([0.123456789, -3.3])
    np.testing.assert_array_equal(quantise(x, 0.0), x)


def test_esc_quantisation_gives_whole_microseconds():
    u = quantise(np.linspace(-1, 1, 777), POOL.esc_step)
    pwm = 1500.0 + 400.0 * u
    np.testing.assert_allclose(pwm, np.round(pwm), atol=1e-9)


def test_profile_lag_replaces_every_time_constant_and_none_keeps_the_preset():
    th = NOMINAL.thrusters
    assert plant_thrusters(th, IDEAL) is th
    lagged = plant_thrusters(th, PlantProfile(name='x', thruster_lag=0.25))
    np.testing.assert_array_equal(lagged.time_constant, np.full(th.n, 0.25))
    np.testing.assert_array_equal(lagged.f_max, th.f_max)


def test_sample_and_hold_takes_a_new_reading_every_period():
    held, out = 0.0, []
    for k in range(12):
        held = sample_and_hold(held, float(k), k, 4)
        out.append(held)
    assert out == [0.0] * 4 + [4.0] * 4 + [8.0] * 4
    assert all(reading_is_new(k, 1) and reading_is_new(k, 0) for k in range(5))


# --- delay line -------------------------------------------------------------------------

@pytest.mark.parametrize('n', [0, 1, 3, 6])
def test_delay_line_delays_by_exactly_n_samples(n):
    x = np.arange(1.0, 21.0)[:, None] * np.array([1.0, -2.0])
    line = delay_line(n, np.array([0.5, 0.25]))
    out = []
    for xk in x:
        y, line = delay_step(line, xk)
        out.append(y)
    out = np.array(out)
    np.testing.assert_array_equal(out[:n], np.tile([0.5, 0.25], (n, 1)))
    np.testing.assert_array_equal(out[n:], x[:len(x) - n])


def test_delay_step_does_not_mutate_its_input_line():
    line = delay_line(2, np.zeros(1))
    before = line.buffer.copy()
    _, new = delay_step(line, np.array([9.0]))
    np.testing.assert_array_equal(line.buffer, before)
    assert line.head == 0 and new.head == 1


def test_delay_samples_rounds_to_the_nearest_sample():
    assert delay_samples(0.03, 0.01) == 3
    assert delay_samples(0.03, 0.005) == 6
    assert delay_samples(0.0, 0.01) == 0
    with pytest.raises(ConfigError, match='delay'):
        delay_samples(-0.01, 0.01)


def test_delay_sample_of_wrong_width_is_rejected():
    with pytest.raises(ConfigError, match='width'):
        delay_step(delay_line(2, np.zeros(3)), np.zeros(2))


# --- sensors ----------------------------------------------------------------------------

def test_pressure_reading_is_on_the_output_grid_and_near_the_truth():
    p = 101325.0 + 1000.0 * 9.81 * np.linspace(0, 1.2, 50)
    r = pressure_measurement(p, 0.0, POOL.pressure_step, np.zeros(50))
    assert np.all(np.abs(r - p) <= 0.5 * POOL.pressure_step + 1e-9)
    np.testing.assert_allclose(r / POOL.pressure_step, np.round(r / POOL.pressure_step), atol=1e-9)


def test_pressure_noise_scales_the_supplied_normals():
    r = pressure_measurement(np.array([1e5]), 20.0, 0.0, np.array([1.5]))
    assert r[0] == pytest.approx(1e5 + 30.0)


def test_gyro_bias_random_walk_variance_grows_linearly():
    # M independent walks: the sample variance of M normals has relative standard error
    # sqrt(2 / (M - 1)) = 2.2 % for M = 4000; 4 standard errors (9 %) bound it, and the seed
    # is fixed, so the check is deterministic.
    m, sigma, dt = 4000, 0.01, 0.01
    rng = np.random.Generator(np.random.PCG64(2024))
    b = np.zeros(m)
    for k in range(1, 401):
        b = gyro_bias_step(b, sigma, dt, rng.standard_normal(m))
        if k in (25, 100, 400):
            expected = sigma ** 2 * k * dt
            assert np.var(b) == pytest.approx(expected, rel=4 * math.sqrt(2 / (m - 1)))


def test_heading_noise_is_the_yaw_std_and_attitude_noise_the_roll_and_pitch_one():
    # 4000 IMU samples at a level attitude: the sample std of each Euler angle is within
    # 4 standard errors (sqrt(1 / (2 M)) = 1.1 %) of its own level
    from auv_control.model.kinematics import euler_from_quat
    from auv_sim.plant.sensors import NoiseStream, SensorNoise, imu_reading
    noise = SensorNoise(attitude=0.002)
    assert heading_noise(POOL, noise) == POOL.heading_noise and heading_noise(IDEAL, noise) == 0.002
    x = np.zeros(13)
    x[3] = 1.0
    rng = NoiseStream(3)
    m = 4000
    ang = np.array([euler_from_quat(imu_reading(x, np.zeros(3), noise, rng, POOL.heading_noise).orientation)
                    for _ in range(m)])
    tol = 4 * math.sqrt(1 / (2 * m))
    assert np.std(ang[:, 0]) == pytest.approx(0.002, rel=tol) and np.std(ang[:, 1]) == pytest.approx(0.002, rel=tol)
    assert np.std(ang[:, 2]) == pytest.approx(POOL.heading_noise, rel=tol)
    # the draws per step do not depend on the heading level: the stream stays aligned
    a, b = NoiseStream(5), NoiseStream(5)
    imu_reading(x, np.zeros(3), noise, a, 0.03)
    imu_reading(x, np.zeros(3), noise, b)
    assert a.count == b.count == 9


def test_gyro_bias_step_without_noise_keeps_the_bias():
    b = np.array([1e-3, -2e-3, 0.0])
    np.testing.assert_array_equal(gyro_bias_step(b, 0.01, 0.01, np.zeros(3)), b)


# --- selection by scenario ----------------------------------------------------------------

def _scenario_file(tmp_path, extra: str):
    from auv_sim.scenario import load_scenario
    base = (Path(__file__).resolve().parents[3] / 'config' / 'scenarios' / 'nominal.yaml').read_text()
    f = tmp_path / 'sc.yaml'
    f.write_text(base + extra)
    return load_scenario(f)


def test_a_scenario_names_its_profile_and_a_run_may_override_it(tmp_path):
    from auv_sim.scenario import load_scenario
    assert load_scenario('nominal').plant_profile() is IDEAL
    sc = _scenario_file(tmp_path, 'plant_profile: pool\n')
    assert sc.plant_profile() == POOL
    assert sc.plant_profile('ideal') is IDEAL
    (tmp_path / 'tank.yaml').write_text('name: tank\ndeadband: 0.05\n')
    assert _scenario_file(tmp_path, 'plant_profile: tank.yaml\n').plant_profile().deadband == 0.05  # beside the file


def test_a_scenario_with_an_unknown_profile_fails_at_load_naming_the_file(tmp_path):
    with pytest.raises(ConfigError, match=r'sc\.yaml.*plant profile not found'):
        _scenario_file(tmp_path, 'plant_profile: no_such_profile\n')
    with pytest.raises(ConfigError, match='plant_profile'):
        _scenario_file(tmp_path, 'plant_profile: 3\n')


def test_a_scenario_whose_profile_models_another_vehicle_fails_at_load(tmp_path):
    from auv_sim.scenario import load_scenario
    text = (Path(__file__).resolve().parents[3] / 'config' / 'scenarios' / 'nominal.yaml').read_text()
    f = tmp_path / 'other.yaml'
    f.write_text(text.replace('vehicle: leonard', 'vehicle: bluerov2_heavy') + 'plant_profile: pool\n')
    with pytest.raises(ConfigError, match=r"other\.yaml.*models the vehicle 'leonard', not 'bluerov2_heavy'"):
        load_scenario(f)
