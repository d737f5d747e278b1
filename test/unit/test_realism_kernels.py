"""The profile's numba stages (auv_sim.realism_kernels) against their numpy oracle
(auv_sim.realism), lane kernels against the one-vehicle ones, and `ideal` as no stage at all."""
from __future__ import annotations

import numpy as np
import pytest

from auv_control.vehicle import load_vehicle
from auv_sim import realism as R
from auv_sim import realism_kernels as RK
from auv_sim.realism import IDEAL, load_profile
from auv_sim.sensors import SensorNoise

POOL = load_profile('pool')
DT = 0.01
TH = load_vehicle('bluerov2_heavy').thrusters


def _oracle_thrust_targets(profile, forces):
    """command_from_force -> quantise -> delay line -> thrust_from_command, step by step."""
    n_d = R.delay_samples(profile.thruster_delay, DT)
    line = R.delay_line(n_d, np.zeros(TH.n))
    out = []
    for f in forces:
        u = R.quantise(R.command_from_force(f, TH.f_min, TH.f_max), profile.esc_step)
        u, line = R.delay_step(line, u)
        out.append(R.thrust_from_command(u, TH.f_max, TH.f_min, profile.deadband, profile.curve_exponent))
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
    assert rec.bias_sd == pytest.approx(POOL.gyro_bias_walk * 0.1)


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
        cmd = np.stack([p[k] for p in per], axis=1).reshape(-1)  # component i of lane l at i L + l
        out = np.empty(TH.n * L)
        RK.thruster_chain_t(rec, cmd, TH.f_min, TH.f_max, lane_buf, k, out, L)
        for l in range(L):
            one = np.empty(TH.n)
            RK.thruster_chain_into(rec, np.ascontiguousarray(per[l][k]), TH.f_min, TH.f_max, one_bufs[l], k, one)
            assert out[l::L].tobytes() == one.tobytes()


def test_ideal_thruster_chain_passes_the_command_through_bit_for_bit():
    rec = RK.profile_record(IDEAL, DT)
    f = _forces(2, 1)[0] * np.pi
    out = np.empty(TH.n)
    RK.thruster_chain_into(rec, f, TH.f_min, TH.f_max, np.zeros(0), 5, out)
    assert out.tobytes() == f.tobytes()


def test_each_thruster_stage_alone_matches_the_oracle():
    for change in ({'deadband': 0.1}, {'curve_exponent': 1.5}, {'esc_step': 0.01}, {'thruster_delay': 0.05}):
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


def test_sensor_chain_kernel_equals_the_numpy_stages():
    steps = 120
    p, q, omega, f, z = _sensor_samples(4, steps)
    rec = RK.profile_record(POOL, DT)
    buf, bias = np.zeros(rec.sensor_delay * RK.SENSOR_WIDTH), np.zeros(3)
    got = np.empty((steps, RK.SENSOR_WIDTH))
    for k in range(steps):
        pk, qk, wk, fk = np.array([p[k]]), q[k].copy(), omega[k].copy(), f[k].copy()
        RK.sensor_chain_into(rec, pk, qk, wk, fk, np.ascontiguousarray(z[k]), bias, buf, k)
        got[k] = np.concatenate([pk, qk, wk, fk])
    # oracle: pressure on its grid, gyro plus bias b_k, bias walk, delay line filled with sample 0
    line, b = None, np.zeros(3)
    want = np.empty_like(got)
    for k in range(steps):
        pk = R.pressure_measurement(p[k], 0.0, POOL.pressure_step, np.zeros(1))
        sample = np.concatenate([np.atleast_1d(pk), q[k], omega[k] + b, f[k]])
        b = R.gyro_bias_step(b, POOL.gyro_bias_walk, DT, z[k])
        if line is None:
            line = R.delay_line(rec.sensor_delay, sample)
        want[k], line = R.delay_step(line, sample)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    np.testing.assert_allclose(bias, b, rtol=0, atol=1e-15)
    assert np.all(np.abs(got[:, 0] / POOL.pressure_step - np.round(got[:, 0] / POOL.pressure_step)) < 1e-9)
    assert np.all(got[1:3] == got[0]) and np.any(got[3] != got[0])  # y_k = x_{k-2}, x_0 before the line fills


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
