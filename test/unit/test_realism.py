"""Plant profiles (auv_sim.realism): per-seed draws, thruster and sensor models."""
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auv_control.errors import ConfigError
from auv_control.vehicle import load_vehicle
from auv_sim.realism import (
    IDEAL,
    PlantProfile,
    command_from_force,
    delay_line,
    delay_samples,
    delay_step,
    draw_plant,
    gyro_bias_step,
    load_profile,
    pressure_measurement,
    profile_from_config,
    quantise,
    thrust_from_command,
)

NOMINAL = load_vehicle('bluerov2_heavy')
POOL = load_profile('pool')
F_MAX, F_MIN = 51.5, -40.2


def _hydro(p):
    return np.concatenate([p.added_mass, p.linear_damping, p.quadratic_damping, p.r_g, p.r_b,
                           [p.buoyancy_offset]])


# --- profiles ---------------------------------------------------------------------------

def test_pool_profile_loads_and_differs_from_ideal():
    assert POOL.name == 'pool'
    assert POOL.draws_hydrodynamics and not IDEAL.draws_hydrodynamics
    assert 0 < POOL.deadband < 0.2 and POOL.esc_step > 0 and POOL.thruster_delay > 0
    assert load_profile('ideal') is IDEAL


def test_profile_loads_from_a_path_and_keeps_null_noise(tmp_path):
    path = tmp_path / 'tank.yaml'
    path.write_text('name: tank\nsource: "test"\ndeadband: 0.05\ngyro_noise: null\nr_b_band: [0.001, 0.001, 0.002]\n')
    prof = load_profile(path)
    assert prof.name == 'tank' and prof.deadband == 0.05 and prof.gyro_noise is None
    assert prof.r_b_band == (0.001, 0.001, 0.002) and prof.draws_hydrodynamics


def test_realism_is_ros_free():
    code = 'import sys, auv_sim.realism; assert "rclpy" not in sys.modules'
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
        for got, nom, band in ((p.added_mass, NOMINAL.added_mass, POOL.added_mass_band),
                               (p.linear_damping, NOMINAL.linear_damping, POOL.linear_damping_band),
                               (p.quadratic_damping, NOMINAL.quadratic_damping, POOL.quadratic_damping_band)):
            assert np.all(np.abs(got - nom) <= band * nom + 1e-12)
        assert np.all(np.abs(p.r_g - NOMINAL.r_g) <= np.asarray(POOL.r_g_band) + 1e-15)
        assert np.all(np.abs(p.r_b - NOMINAL.r_b) <= np.asarray(POOL.r_b_band) + 1e-15)
        assert lo <= p.buoyancy_offset - NOMINAL.buoyancy_offset <= hi
        assert np.min(np.linalg.eigvalsh(0.5 * (p.M + p.M.T))) > 0


def test_draws_fill_their_bands():
    w = np.array([(draw_plant(NOMINAL, POOL, s).added_mass / NOMINAL.added_mass - 1) / POOL.added_mass_band
                  for s in range(300)])
    assert w.min() < -0.9 and w.max() > 0.9  # uniform on [-1, 1]: P(miss) ~ 0.95**300


def test_each_quantity_has_its_own_draw():
    # the unit draws behind M_A, D_l, D_q, r_g, r_b: pairwise different within one seed
    units = []
    for seed in range(20):
        p = draw_plant(NOMINAL, POOL, seed)
        units.append(np.concatenate([
            (p.added_mass / NOMINAL.added_mass - 1) / POOL.added_mass_band,
            (p.quadratic_damping / NOMINAL.quadratic_damping - 1) / POOL.quadratic_damping_band,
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


def test_gyro_bias_step_without_noise_keeps_the_bias():
    b = np.array([1e-3, -2e-3, 0.0])
    np.testing.assert_array_equal(gyro_bias_step(b, 0.01, 0.01, np.zeros(3)), b)


# --- selection by scenario ----------------------------------------------------------------

def _scenario_file(tmp_path, extra: str):
    from auv_sim.scenario import load_scenario
    base = (Path(__file__).resolve().parents[2] / 'config' / 'scenarios' / 'nominal.yaml').read_text()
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
