"""The profile's numba stages (auv_sim.plant.realism_kernels) against their numpy oracle
(test/oracles/realism_oracle.py), lane kernels against the one-vehicle ones, and `ideal` as no stage at all."""
from __future__ import annotations

import numpy as np
import pytest
import realism_oracle as O

from auv_control.model.vehicle import load_vehicle
from auv_sim.plant import realism as R
from auv_sim.plant import realism_kernels as RK
from auv_sim.plant.realism import IDEAL, load_profile
from auv_sim.plant.sensors import SensorNoise

POOL = load_profile('pool')
DT = 0.01
TH = load_vehicle('bluerov2_heavy').thrusters


def _oracle_thrust_targets(profile, forces):
    """command_from_force -> (compensate_deadband) -> quantise -> delay line ->
    thrust_from_command, step by step."""
    n_d = R.delay_samples(profile.thruster_delay, DT)
    line = O.delay_line(n_d, np.zeros(TH.n))
    out = []
    for f in forces:
        u = O.command_from_force(f, TH.f_min, TH.f_max)
        if profile.deadband_compensation:
            u = O.compensate_deadband(u, profile.deadband)
        u = O.quantise(u, profile.esc_step)
        u, line = O.delay_step(line, u)
        out.append(O.thrust_from_command(u, TH.f_max, TH.f_min, profile.deadband, profile.curve_exponent))
    return np.array(out)


def _forces(seed, steps):
    rng = np.random.default_rng(seed)
    f = rng.uniform(1.2 * TH.f_min.min(), 1.2 * TH.f_max.max(), (steps, TH.n))
    f[::7] *= 0.02  # inside and around the deadband too
    f[::11] = 0.0
    return f


def test_pool_record_has_the_documented_samples():
    rec = RK.profile_record(POOL, DT)
    assert (rec.thruster_delay, rec.sensor_delay) == (3, 2)  # T4 30 ms, S6 20 ms at 10 ms
    assert (rec.pressure_period, rec.pressure_latency) == (4, 3)  # S7 41 ms, S8 33 ms at 10 ms
    assert rec.compensate == 0.0  # T6: the linear driver map
    assert rec.bias_sd == pytest.approx(POOL.gyro_bias_walk * 0.1)
    # a profile without pressure_latency keeps the pressure on the IMU's latency
    assert RK.profile_record(R.PlantProfile(name='x', sensor_delay=0.05), DT).pressure_latency == 5


def test_thruster_chain_kernel_equals_the_numpy_chain():
    forces = _forces(1, 200)
    rec = RK.profile_record(POOL, DT)
    buf = np.zeros(rec.thruster_delay * TH.n)
    got = np.empty_like(forces)
    for k, f in enumerate(forces):
        RK.thruster_chain_into(rec, np.ascontiguousarray(f), TH.f_min, TH.f_max, buf, k, got[k])
    want = _oracle_thrust_targets(POOL, forces)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    assert np.all(got[:3] == 0.0)  # three samples of delay: the zero commands of the start
    assert np.any(got[3:] != forces[3:])  # the curve is not the identity


def test_thruster_chain_lanes_equal_one_vehicle_each():
    L = 4
    rec = RK.profile_record(POOL, DT)
    per = [_forces(s, 50) for s in range(L)]
    lane_buf = np.zeros(rec.thruster_delay * TH.n * L)
    one_bufs = [np.zeros(rec.thruster_delay * TH.n) for _ in range(L)]
    for k in range(50):
        cmd = np.stack([p[k] for p in per], axis=1).reshape(-1)  # component i of lane j at i L + j
        out = np.empty(TH.n * L)
        RK.thruster_chain_t(rec, cmd, TH.f_min, TH.f_max, lane_buf, k, out, L)
        for j in range(L):
            one = np.empty(TH.n)
            RK.thruster_chain_into(rec, np.ascontiguousarray(per[j][k]), TH.f_min, TH.f_max, one_bufs[j], k, one)
            assert out[j::L].tobytes() == one.tobytes()


def test_ideal_thruster_chain_passes_the_command_through_bit_for_bit():
    rec = RK.profile_record(IDEAL, DT)
    f = _forces(2, 1)[0] * np.pi
    out = np.empty(TH.n)
    RK.thruster_chain_into(rec, f, TH.f_min, TH.f_max, np.zeros(0), 5, out)
    assert out.tobytes() == f.tobytes()


def test_each_thruster_stage_alone_matches_the_oracle():
    for change in ({'deadband': 0.1}, {'curve_exponent': 1.5}, {'esc_step': 0.01}, {'thruster_delay': 0.05},
                   {'deadband': 0.1, 'deadband_compensation': True},
                   {'deadband': 0.075, 'esc_step': 0.0025, 'deadband_compensation': True}):
        prof = R.PlantProfile(name='one', **change)
        rec = RK.profile_record(prof, DT)
        forces = _forces(3, 40)
        buf = np.zeros(rec.thruster_delay * TH.n)
        got = np.empty_like(forces)
        for k, f in enumerate(forces):
            RK.thruster_chain_into(rec, np.ascontiguousarray(f), TH.f_min, TH.f_max, buf, k, got[k])
        # a delay alone delays the force itself: the lag saturates it (thruster_lag_t) as the
        # driver's map does here
        np.testing.assert_allclose(np.clip(got, TH.f_min, TH.f_max), _oracle_thrust_targets(prof, forces), rtol=0,
                                   atol=1e-12, err_msg=str(change))


def _sensor_samples(seed, steps):
    rng = np.random.default_rng(seed)
    p = 101325.0 + rng.uniform(0, 2e4, steps)
    q = rng.normal(size=(steps, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return p, q, rng.normal(size=(steps, 3)) * 0.3, rng.normal(size=(steps, 3)) * 2.0, rng.normal(size=(steps, 3))


WIDTH = 11  # a logged sample: pressure, q (4), omega (3), specific force (3)


def _run_sensor_chain(rec, p, q, omega, f, z, L=1):
    """The kernel's output samples (steps, WIDTH) of one vehicle, and the final bias."""
    steps = p.shape[0]
    buf, bias = np.zeros(RK.sensor_state_len(rec)), np.zeros(3)
    got = np.empty((steps, WIDTH))
    for k in range(steps):
        pk, qk, wk, fk = np.array([p[k]]), q[k].copy(), omega[k].copy(), f[k].copy()
        RK.sensor_chain_into(rec, pk, qk, wk, fk, np.ascontiguousarray(z[k]), bias, buf, k)
        got[k] = np.concatenate([pk, qk, wk, fk])
    return got, bias


def _oracle_sensor_chain(prof, p, q, omega, f, z):
    """Pressure on its grid, held between readings (sample_and_hold) and delayed by its
    latency; gyro plus bias b_k, bias walk; IMU delayed by sensor_delay; lines filled with
    the sample of step 0."""
    n_period = R.delay_samples(prof.pressure_period, DT)
    imu_line = p_line = None
    b, held = np.zeros(3), 0.0
    out = np.empty((p.shape[0], WIDTH))
    for k in range(p.shape[0]):
        pk = float(O.pressure_measurement(p[k], 0.0, prof.pressure_step, np.zeros(1))[0])
        held = O.sample_and_hold(held, pk, k, n_period)
        sample = np.concatenate([q[k], omega[k] + b, f[k]])
        b = O.gyro_bias_step(b, prof.gyro_bias_walk, DT, z[k])
        if imu_line is None:
            imu_line = O.delay_line(R.delay_samples(prof.sensor_delay, DT), sample)
            p_line = O.delay_line(R.delay_samples(R.pressure_latency(prof), DT), np.array([held]))
        imu, imu_line = O.delay_step(imu_line, sample)
        pr, p_line = O.delay_step(p_line, np.array([held]))
        out[k] = np.concatenate([pr, imu])
    return out, b


@pytest.mark.parametrize('change', [{}, {'pressure_latency': None}, {'pressure_period': 0.0},
                                    {'pressure_period': 0.07, 'pressure_latency': 0.0, 'sensor_delay': 0.0},
                                    {'pressure_period': 0.02, 'pressure_latency': 0.05}])
def test_sensor_chain_kernel_equals_the_numpy_stages(change):
    import dataclasses
    prof = dataclasses.replace(POOL, **change)
    rec = RK.profile_record(prof, DT)
    p, q, omega, f, z = _sensor_samples(4, 120)
    got, bias = _run_sensor_chain(rec, p, q, omega, f, z)
    want, b = _oracle_sensor_chain(prof, p, q, omega, f, z)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    np.testing.assert_allclose(bias, b, rtol=0, atol=1e-15)
    assert np.all(np.abs(got[:, 0] / prof.pressure_step - np.round(got[:, 0] / prof.pressure_step)) < 1e-9)


def test_imu_latency_fills_with_the_first_sample():
    p, q, omega, f, z = _sensor_samples(4, 20)
    got, _ = _run_sensor_chain(RK.profile_record(POOL, DT), p, q, omega, f, z)
    assert np.all(got[1:3, 1:] == got[0, 1:]) and np.any(got[3, 1:] != got[0, 1:])  # y_k = x_{k-2}, x_0 first


@pytest.mark.parametrize(('period', 'latency'), [(4, 3), (4, 0), (3, 7), (1, 2), (5, 5)])
def test_held_pressure_changes_every_period_and_lags_by_the_latency(period, latency):
    # closed form: y_k = x_{P floor((k - N) / P)} for k >= N, x_0 before; every sample differs
    prof = R.PlantProfile(name='hold', pressure_period=period * DT, pressure_latency=latency * DT)
    rec = RK.profile_record(prof, DT)
    assert (max(rec.pressure_period, 1), rec.pressure_latency) == (period, latency)
    steps = 60
    p = 101325.0 + np.arange(steps) * 7.0  # distinct readings, so a change shows
    q = np.tile([1.0, 0.0, 0.0, 0.0], (steps, 1))
    zero = np.zeros((steps, 3))
    got, _ = _run_sensor_chain(rec, p, q, zero, zero, zero)
    want = np.array([p[period * ((k - latency) // period)] if k >= latency else p[0] for k in range(steps)])
    np.testing.assert_array_equal(got[:, 0], want)
    changes = np.flatnonzero(np.diff(got[:, 0])) + 1
    assert np.all(np.diff(changes) == period) and changes[0] == latency + period


def test_sensor_chain_lanes_equal_one_vehicle_each():
    L = 3
    rec = RK.profile_record(POOL, DT)
    per = [_sensor_samples(10 + j, 30) for j in range(L)]
    buf, bias = np.zeros(RK.sensor_state_len(rec) * L), np.zeros(3 * L)
    ones = [_run_sensor_chain(rec, *s)[0] for s in per]
    def lanes(i, k, w):  # component c of lane j at c L + j
        return np.stack([per[j][i][k].reshape(w) for j in range(L)], axis=1).reshape(-1).copy()

    for k in range(30):
        pk, qk, wk, fk, zk = lanes(0, k, 1), lanes(1, k, 4), lanes(2, k, 3), lanes(3, k, 3), lanes(4, k, 3)
        RK.sensor_chain_t(rec, pk, qk, wk, fk, zk, bias, buf, k, L)
        for j in range(L):
            row = np.concatenate([pk[j::L], qk[j::L], wk[j::L], fk[j::L]])
            assert row.tobytes() == ones[j][k].tobytes()


def test_deadband_compensation_moves_the_smallest_command_just_past_the_deadband():
    d = 0.075
    u = np.linspace(-1.0, 1.0, 4001)
    c = O.compensate_deadband(u, d)
    assert np.all(np.diff(c) > 0)  # strictly monotone: 0 jumps to +-d from either side
    assert O.compensate_deadband(np.array([0.0]), d)[0] == 0.0
    tiny = np.array([1e-9, -1e-9])
    np.testing.assert_allclose(O.compensate_deadband(tiny, d), [d + (1 - d) * 1e-9, -d - (1 - d) * 1e-9], rtol=0,
                               atol=1e-15)
    assert np.all(np.abs(O.thrust_from_command(O.compensate_deadband(tiny, d), 30.0, -25.0, d, 1.3)) > 0)
    np.testing.assert_array_equal(O.compensate_deadband(np.array([-1.0, 1.0]), d), [-1.0, 1.0])
    k = np.array([RK.compensate_deadband_k(x, d) for x in u])
    np.testing.assert_allclose(k, c, rtol=0, atol=1e-15)


def test_ideal_sensor_chain_changes_nothing():
    p, q, omega, f, z = _sensor_samples(5, 1)
    rec = RK.profile_record(IDEAL, DT)
    pk, qk, wk, fk = p.copy(), q[0].copy(), omega[0].copy(), f[0].copy()
    bias = np.zeros(3)
    RK.sensor_chain_into(rec, pk, qk, wk, fk, z[0].copy(), bias, np.zeros(0), 0)
    assert pk.tobytes() == p.tobytes() and qk.tobytes() == q[0].tobytes()
    assert wk.tobytes() == omega[0].tobytes() and fk.tobytes() == f[0].tobytes() and not bias.any()


def test_profile_noise_levels_replace_the_configured_ones_only_where_set():
    base = SensorNoise(pressure=5.0, attitude=0.01, gyro=0.02, accel=0.3)
    assert R.sensor_noise(IDEAL, base) is base
    got = R.sensor_noise(POOL, base)
    assert (got.pressure, got.attitude, got.gyro, got.accel) == (POOL.pressure_noise, POOL.attitude_noise,
                                                                 POOL.gyro_noise, 0.3)
