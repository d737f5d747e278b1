"""Describing-function prediction of the thruster-lag limit cycle (auv_control.chatter)
against the simulated reduced loop, and the nominal chatter targets on the ideal plant."""
import math

import numpy as np
import pytest
from chatter import (
    C_SQRT,
    ReducedLoop,
    gsta_describing_function,
    k2_of_k1,
    measured_cycle,
    predict_cycle,
    simulate_reduced_loop,
)


def test_sqrt_describing_function_constant_is_the_fundamental_of_a_sampled_sine():
    th = np.linspace(0.0, 2 * np.pi, 20001)[:-1]
    A = 0.3
    y = np.sqrt(np.abs(A * np.sin(th))) * np.sign(np.sin(th))
    b1 = 2 * np.mean(y * np.sin(th))
    assert b1 / A == pytest.approx(C_SQRT / math.sqrt(A), rel=1e-4)


def test_describing_function_of_the_linear_gsta_is_the_pi_gain():
    n = gsta_describing_function(0.1, 5.0, k1=2.0, k2=3.0, mu1=1e-9, mu2=1.5)
    assert n.real == pytest.approx(2.0 * 1.5) and n.imag == pytest.approx(-3.0 * 1.5 ** 2 / 5.0)


@pytest.mark.parametrize('k1, mu1', [(2.17, 1.0), (1.0, 1.0), (4.82, 1.0), (1.0, 0.2)])
def test_prediction_matches_the_simulated_reduced_loop_within_20_percent(k1, mu1):
    loop = ReducedLoop(mu1=mu1, mu2=1.0, k1=k1, k2=k2_of_k1(k1, 0.5, 0.5))
    c = predict_cycle(loop)
    run = simulate_reduced_loop(loop, 40.0)
    m = run.t > 20.0
    w, A = measured_cycle(run.t[m], run.sigma[m])
    _, acc = measured_cycle(run.t[m], run.accel[m])
    assert c.w == pytest.approx(w, rel=0.2)
    assert c.A == pytest.approx(A, rel=0.2)
    assert c.accel == pytest.approx(acc, rel=0.2)


def test_smaller_mu1_shrinks_the_predicted_force_cycle():
    big = predict_cycle(ReducedLoop(mu1=1.0, mu2=1.0, k1=1.0, k2=k2_of_k1(1.0, 0.5, 0.5)))
    small = predict_cycle(ReducedLoop(mu1=0.2, mu2=1.0, k1=1.0, k2=k2_of_k1(1.0, 0.5, 0.5)))
    assert small.accel < 0.1 * big.accel


def test_bad_loop_parameters_are_refused():
    with pytest.raises(ValueError, match='T='):
        ReducedLoop(mu1=1.0, mu2=1.0, k1=1.0, k2=1.0, T=0.0)
    with pytest.raises(ValueError, match='zero crossings'):
        measured_cycle(np.arange(10.0), np.arange(10.0))


# --- nominal chatter and tracking targets on the ideal plant (headless closed loop, default
# gains): depth force rms above 1 Hz <= 2 N, depth RMSE <= 5 mm, yaw moment rms above 1 Hz
# <= 0.2 N m (docs/chattering.md)

def _hf_rms(t, x, f_c=1.0):
    from auv_control.analysis.metrics import rms_above
    return rms_above(t, x, f_c)


@pytest.fixture(scope='module')
def nominal_runs():
    from auv_control.config.params import params_from_flat
    from auv_control.model.vehicle import load_vehicle
    from auv_sim.batch.closed_loop import simulate
    from auv_sim.batch.loop import LoopConfig
    from auv_sim.cli.closed_loop import paper_reference
    from auv_sim.plant.sensors import SensorNoise
    model = load_vehicle('leonard')
    quiet = SensorNoise(pressure=0.0, attitude=0.0, gyro=0.0, accel=0.0)
    return {(ct, noisy): simulate(model, params_from_flat({'controller_type': ct}), paper_reference(),
                                  LoopConfig(duration=60.0, seed=1, noise=SensorNoise() if noisy else quiet))
            for ct in ('iagsta', 'agsta') for noisy in (True, False)}


@pytest.mark.parametrize('noisy', [True, False])
def test_nominal_iagsta_meets_the_chatter_and_tracking_targets(nominal_runs, noisy):
    r = nominal_runs[('iagsta', noisy)]
    m = r.t >= 10.0
    assert _hf_rms(r.t[m], r.tau[m, 2]) <= 2.0
    assert np.sqrt(np.mean(r.error[m, 2] ** 2)) <= 0.005
    assert _hf_rms(r.t[m], r.tau[m, 5]) <= 0.2


def test_nominal_agsta_depth_force_meets_the_same_chatter_target(nominal_runs):
    r = nominal_runs[('agsta', True)]
    m = r.t >= 10.0
    assert _hf_rms(r.t[m], r.tau[m, 2]) <= 2.0
    assert np.sqrt(np.mean(r.error[m, 2] ** 2)) <= 0.005
