"""Physics invariants of the vehicle model and plant integration."""
import subprocess
import sys

import numpy as np
import pytest

from auv_control.errors import ConfigError, SingularityError
from auv_control.model.dynamics import damping, kinetic_energy, mass_matrix, restoring
from auv_control.model.dynamics_kernels import coriolis_force_s
from auv_control.model.kinematics import J, Rzyx, Tzyx, euler_from_quat, quat_from_euler, rotation_from_quat
from auv_control.model.kinematics_kernels import euler_trig_s, j_inv_s, rzyx_s, t_inv_s
from auv_control.model.vehicle import load_vehicle, vehicle_from_config
from auv_sim.plant.plant import NU, eta_of, initial_state, plant_step

VEHICLES = ['leonard', 'bluerov2_heavy']
rng = np.random.default_rng(1)


@pytest.mark.parametrize('name', VEHICLES)
def test_mass_matrix_is_symmetric_positive_definite(name):
    M = mass_matrix(load_vehicle(name))
    assert np.allclose(M, M.T)
    assert np.linalg.eigvalsh(M).min() > 0


@pytest.mark.parametrize('name', VEHICLES)
def test_coriolis_force_does_no_work(name):
    """C(nu) is skew-symmetric (Fossen 2011 eq. 6.43), so nu^T C(nu) nu = 0."""
    p = load_vehicle(name)
    for _ in range(50):
        nu = rng.normal(size=6)
        f = np.array(coriolis_force_s(p.pv, 0, 1, tuple(nu)))
        assert abs(nu @ f) < 1e-12 * max(1.0, np.abs(f).max())


def test_damping_is_positive_definite():
    p = load_vehicle('leonard')
    for _ in range(20):
        nu = rng.normal(size=6)
        assert nu @ damping(p, nu) @ nu > 0


def _neutral(name):
    p = load_vehicle(name)
    return p.with_changes(buoyancy_offset=p.W - p.rho * p.gravity * p.volume, r_b=p.r_g.copy())


@pytest.mark.parametrize('name', VEHICLES)
def test_kinetic_energy_never_increases_without_input(name):
    p = _neutral(name)
    x = initial_state(np.array([0, 0, 1, 0.2, -0.1, 0.5]), nu=np.array([0.5, -0.3, 0.2, 0.4, -0.3, 0.6]))
    energy = [kinetic_energy(p, x[NU])]
    for _ in range(2000):
        x = plant_step(x, p, np.zeros(6), 0.005)
        energy.append(kinetic_energy(p, x[NU]))
    assert np.all(np.diff(energy) <= 1e-12)
    assert energy[-1] < 0.1 * energy[0]


def test_positively_buoyant_vehicle_rises_and_neutral_one_stays():
    p = load_vehicle('leonard')
    assert p.B > p.W
    x = initial_state(np.array([0, 0, 1.0, 0, 0, 0]))
    for _ in range(400):
        x = plant_step(x, p, np.zeros(6), 0.01)
    assert eta_of(x)[2] < 1.0 - 1e-3
    n = _neutral('leonard')
    x0 = initial_state(np.array([0, 0, 1.0, 0, 0, 0.3]))
    x = x0
    for _ in range(400):
        x = plant_step(x, n, np.zeros(6), 0.01)
    assert np.allclose(x, x0, atol=1e-12)


def test_restoring_matches_fossen_closed_form():
    p = load_vehicle('bluerov2_heavy')
    phi, theta = 0.3, -0.2
    W, B, (xg, yg, zg), (xb, yb, zb) = p.W, p.B, p.r_g, p.r_b
    expected = np.array([
        (W - B) * np.sin(theta), -(W - B) * np.cos(theta) * np.sin(phi), -(W - B) * np.cos(theta) * np.cos(phi),
        -(yg * W - yb * B) * np.cos(theta) * np.cos(phi) + (zg * W - zb * B) * np.cos(theta) * np.sin(phi),
        (zg * W - zb * B) * np.sin(theta) + (xg * W - xb * B) * np.cos(theta) * np.cos(phi),
        -(xg * W - xb * B) * np.cos(theta) * np.sin(phi) - (yg * W - yb * B) * np.sin(theta)])
    assert np.allclose(restoring(p, np.array([0, 0, 0, phi, theta, 1.0])), expected)


def test_J_inverse_undoes_J_away_from_gimbal_lock():
    for _ in range(200):
        eta = np.concatenate([rng.normal(size=3), rng.uniform(-np.pi, np.pi, 1),
                              rng.uniform(-1.5, 1.5, 1), rng.uniform(-np.pi, np.pi, 1)])
        y = rng.normal(size=6)
        cf, sf, ct, st, cp, sp, _ = euler_trig_s(*eta[3:])
        z = np.array(j_inv_s(rzyx_s(cf, sf, ct, st, cp, sp), t_inv_s(cf, sf, ct, st), *y))
        assert np.allclose(J(eta) @ z, y, atol=1e-9)


def test_T_is_singular_at_gimbal_lock():
    with pytest.raises(SingularityError, match='theta'):
        Tzyx(0.1, np.pi / 2)


def test_quaternion_round_trips_euler_angles():
    for _ in range(100):
        att = np.array([rng.uniform(-3, 3), rng.uniform(-1.5, 1.5), rng.uniform(-3, 3)])
        q = quat_from_euler(*att)
        assert np.allclose(euler_from_quat(q), att)
        assert np.allclose(rotation_from_quat(q), Rzyx(*att))


def test_rk4_converges_at_fourth_order():
    p = load_vehicle('leonard')
    x0 = initial_state(np.array([0, 0, 0.5, 0.1, 0.05, 0.2]), nu=np.array([0.3, 0.1, -0.1, 0.2, 0.1, 0.3]))
    tau = np.array([5.0, -2.0, 3.0, 0.5, -0.3, 0.8])

    def run(dt):
        x = x0
        for _ in range(int(round(2.0 / dt))):
            x = plant_step(x, p, tau, dt)
        return x

    ref = run(0.2 / 64)
    errors = [np.linalg.norm(run(dt) - ref) for dt in (0.2, 0.1, 0.05)]
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    assert all(12 < r < 20 for r in ratios), ratios


def _preset():
    return {'mass': 10.0, 'inertia': [1, 1, 1], 'volume': 0.01, 'added_mass': [1] * 6,
            'linear_damping': [1] * 6, 'quadratic_damping': [1] * 6,
            'thrusters': [{'position': [0, 0, 0], 'direction': [1, 0, 0], 'min': -1, 'max': 1,
                           'time_constant': 0.1}]}


@pytest.mark.parametrize('change, key', [
    ({'mass': -1.0}, 'mass'),
    ({'inertia': [1, 2]}, 'inertia'),
    ({'added_mass': [1, 2, 3]}, 'added_mass'),
    ({'added_mass': [-100, 1, 1, 1, 1, 1]}, 'added_mass'),
    ({'inertia': [[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]}, 'inertia'),
    ({'thrusters': []}, 'thrusters'),
])
def test_malformed_preset_fails_naming_the_file_and_key(change, key):
    cfg = _preset() | change
    with pytest.raises(ConfigError, match=f'leo.yaml.*{key}'):
        vehicle_from_config(cfg, where='leo.yaml')


def test_missing_key_is_named():
    cfg = _preset()
    del cfg['volume']
    with pytest.raises(ConfigError, match="missing key 'volume'"):
        vehicle_from_config(cfg, where='x.yaml')


def test_unknown_preset_is_a_config_error():
    with pytest.raises(ConfigError, match='not found'):
        load_vehicle('no_such_vehicle')


def test_core_is_ros_free():
    code = ('import sys, auv_sim.batch.closed_loop, auv_control.control.law, auv_control.allocation.allocator, '
            'auv_sim.plant.plant; '
            'assert "rclpy" not in sys.modules')
    subprocess.run([sys.executable, '-c', code], check=True)
