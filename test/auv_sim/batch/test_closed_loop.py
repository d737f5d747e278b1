"""Headless closed loop on the leonard preset (no ROS)."""
import numpy as np
import pytest

from auv_control.analysis.metrics import rmse
from auv_control.config.params import params_from_flat
from auv_control.model.vehicle import load_vehicle
from auv_sim.batch.closed_loop import simulate
from auv_sim.batch.loop import LoopConfig
from auv_sim.cli.closed_loop import paper_reference
from auv_sim.scenario import load_scenario


@pytest.fixture(scope='module')
def iagsta_run():
    return simulate(load_vehicle('leonard'), params_from_flat({}), paper_reference(), LoopConfig(duration=60.0))


def test_iagsta_tracks_depth_and_yaw_on_leonard(iagsta_run):
    r = iagsta_run
    m = r.t >= 10.0
    e = r.error
    assert np.ptp(r.eta_d[:, 2]) == pytest.approx(0.5)
    assert np.rad2deg(np.ptp(r.eta_d[:, 5])) > 85
    assert rmse(e[m, 2]) < 0.02
    assert np.rad2deg(rmse(e[m, 5])) < 2.0


def test_run_logs_every_series_with_finite_values(iagsta_run):
    r = iagsta_run
    n = len(r.t)
    for name in ('eta', 'nu', 'eta_d', 'sigma', 'k1', 'k2', 'lambda_', 'tau', 'thrust_cmd', 'thrust', 'unmet'):
        a = getattr(r, name)
        assert a.shape[0] == n and np.all(np.isfinite(a)), name
    th = load_vehicle('leonard').thrusters
    assert np.all(r.thrust_cmd <= th.f_max + 1e-9) and np.all(r.thrust_cmd >= th.f_min - 1e-9)


def test_same_seed_gives_identical_runs():
    cfg = LoopConfig(duration=3.0, seed=7)
    a = simulate(load_vehicle('leonard'), params_from_flat({}), paper_reference(), cfg)
    b = simulate(load_vehicle('leonard'), params_from_flat({}), paper_reference(), cfg)
    assert np.array_equal(a.tau, b.tau) and np.array_equal(a.eta, b.eta)


def test_failed_thruster_carries_zero_thrust():
    r = simulate(load_vehicle('leonard'), params_from_flat({}), paper_reference(),
                 LoopConfig(duration=2.0, failed_thrusters=(3,)))
    assert np.all(r.thrust_cmd[:, 3] == 0) and np.all(r.thrust[:, 3] == 0)


def test_the_thruster_failure_scenario_tracks_with_one_thruster_excluded():
    """The scenario's own settings (seed, start, failed thruster v_fwd): the remaining
    thrusters carry depth and yaw from t = 10 s on. The node suite runs this same loop
    (test_node_batch_agreement.py, thruster_failure)."""
    sc = load_scenario('thruster_failure')
    cfg = LoopConfig(duration=30.0, seed=sc.seed, initial_eta=tuple(sc.initial_eta),
                     failed_thrusters=sc.failed_thrusters)
    r = simulate(load_vehicle(sc.vehicle), params_from_flat({**sc.controller, 'controller_type': 'iagsta'}),
                 sc.reference(), cfg, disturbance=sc.disturbance())
    assert sc.failed_thrusters == (3,) and np.all(r.thrust_cmd[:, 3] == 0)
    m = r.t >= 10.0
    assert rmse(r.error[m, 2]) < 0.05 and np.rad2deg(rmse(r.error[m, 5])) < 5.0


def test_run_into_the_euler_singularity_raises():
    import dataclasses

    from auv_control.errors import SingularityError
    cfg = LoopConfig(duration=1.0, initial_eta=(0.0, 0.0, 0.5, 0.0, np.pi / 2, 0.0))
    cfg = dataclasses.replace(cfg, noise=dataclasses.replace(cfg.noise, attitude=0.0))
    with pytest.raises(SingularityError, match='pi/2'):
        simulate(load_vehicle('leonard'), params_from_flat({}), paper_reference(), cfg)


def test_cli_refuses_a_profile_of_another_vehicle_in_one_line(capsys) -> None:
    from auv_sim.cli.closed_loop import main
    assert main(['--vehicle', 'bluerov2_heavy', '--plant-profile', 'pool', '--duration', '1']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "models the vehicle 'leonard', not 'bluerov2_heavy'" in err[0]
