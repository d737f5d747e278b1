"""The node suite in lockstep over real DDS and the batch core (`auv_sim.closed_loop.simulate`)
run the same closed loop: same scenario, seed, controller parameters (the params files the
bringup passes), noise stream and plant profile give the same ground truth and thrust
commands to 1e-9, under `ideal` and under `pool` (hydrodynamic draw, thruster chain, sensor
stages: docs/realism.md)."""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from harness import Listener, bringup, use_domain
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

from auv_control.nodes.common import stamp_to_ns
from auv_control.params import ControllerParams, params_from_flat, params_to_flat
from auv_control.vehicle import load_vehicle
from auv_sim.closed_loop import LoopConfig, simulate
from auv_sim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]
TOPICS = {'odometry/ground_truth': Odometry, 'thrusters/command': JointState}
DURATION = 4.0


def _flat(d: dict, prefix: str = '') -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f'{prefix}{k}.'))
        else:
            out[f'{prefix}{k}'] = v
    return out


def _node_config(sc, controller: str) -> tuple:
    """The controller's parameters and estimator settings as the bringup gives them to the node
    (config/params/controller.yaml, then the scenario's controller entries)."""
    ros = _flat(yaml.safe_load((ROOT / 'config' / 'params' / 'controller.yaml').read_text())
                ['/**/controller']['ros__parameters'])
    known = set(params_to_flat(ControllerParams()))
    params = params_from_flat({**{k: v for k, v in ros.items() if k in known}, **sc.controller,
                               'controller_type': controller})
    return params, {k: ros[k] for k in ('depth_rate', 'observer_bandwidth', 'levant_L')}


def _by_stamp(msgs, values) -> dict[int, np.ndarray]:
    return {stamp_to_ns(m.header.stamp): np.asarray(values(m), dtype=float) for m in msgs
            if m.header.frame_id != 'failsafe'}


@pytest.mark.parametrize('profile', ['ideal', 'pool'])
def test_lockstep_suite_equals_the_batch_core(tmp_path, profile):
    use_domain(56)
    lis = Listener(TOPICS)
    try:
        res = bringup('--scenario', 'nominal', '--duration', str(DURATION), '--plant-profile', profile,
                      domain_id=56, log_dir=tmp_path)
        time.sleep(0.5)
    finally:
        lis.close()
    assert res.returncode == 0, res.stderr
    log = (tmp_path / 'simulator.log').read_text()
    assert f'plant profile {profile}' in log and '; reproducible' in log

    sc = load_scenario('nominal')
    params, estimator = _node_config(sc, 'iagsta')
    cfg = LoopConfig(duration=DURATION, seed=sc.seed, initial_eta=tuple(sc.initial_eta),
                     plant_profile=sc.plant_profile(profile), **estimator)
    one = simulate(load_vehicle(sc.vehicle), params, sc.reference(), cfg)
    t_ns = np.round(one.t * 1e9).astype(np.int64)

    pos = _by_stamp(lis.get('odometry/ground_truth'), lambda m: [m.pose.pose.position.x, m.pose.pose.position.y,
                                                                  m.pose.pose.position.z])
    cmd = _by_stamp(lis.get('thrusters/command'), lambda m: m.effort)
    for name, got, want in (('position', pos, one.eta[:, :3]), ('thrust command', cmd, one.thrust_cmd)):
        rows = [k for k, t in enumerate(t_ns) if int(t) in got]
        assert len(rows) >= 0.9 * len(t_ns), name  # a starved listener may drop a few
        diff = np.abs(np.array([got[int(t_ns[k])] for k in rows]) - want[rows]).max()
        assert diff <= 1e-9, f'{profile}: {name} differs by {diff:.3g}'
    if profile == 'pool':  # the profile is in effect on both paths: no thrust for 3 periods
        ideal = simulate(load_vehicle(sc.vehicle), params, sc.reference(),
                         LoopConfig(**{**cfg.__dict__, 'plant_profile': sc.plant_profile('ideal')}))
        assert np.abs(ideal.eta[:, 2] - one.eta[:, 2]).max() > 1e-4
