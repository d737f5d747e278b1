"""The node suite in lockstep over real DDS and the batch core (`auv_sim.batch.closed_loop.simulate`)
run the same closed loop: same scenario, seed, controller parameters (the params files the
bringup passes), noise stream, plant profile and disturbances give the same ground truth and
thrust commands to 1e-9, under `ideal` and under `pool` (hydrodynamic draw, thruster chain,
sensor stages: docs/realism.md), on every scenario of config/scenarios and on waves.

Both paths hold the disturbance node's outputs over a control period (pushes and waves at t_k
from the state at t_k, the current advanced by one period) and apply a parametric change due
in (t_{k-1}, t_k] from plant period k on. The runs are 3 s long, so each scenario is run from a
test-only copy whose disturbances fall inside them: the pushes moved to 0.3-2.5 s, a second
parametric change between two control steps, and `waves` (no scenario has waves) is nominal
with a three-component wave field.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from harness import Listener, bringup, use_domain
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

from auv_control.config.params import ControllerParams, params_from_flat, params_to_flat
from auv_control.model.vehicle import load_vehicle
from auv_control.nodes.common import stamp_to_ns
from auv_sim.batch.closed_loop import simulate
from auv_sim.batch.loop import LoopConfig
from auv_sim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]
TOPICS = {'odometry/ground_truth': Odometry, 'thrusters/command': JointState}
DURATION = 3.0
WAVES = {'amplitude': 6.0, 'period': 1.5, 'direction_deg': 40.0, 'surge_amplitude': 3.0, 'components': 3}
# (scenario, profile): every scenario under ideal, those the paper runs (and the current) under pool too
CASES = [('nominal', 'ideal'), ('nominal', 'pool'), ('parametric', 'ideal'), ('parametric', 'pool'),
         ('pushes', 'ideal'), ('pushes', 'pool'), ('current', 'ideal'), ('current', 'pool'),
         ('thruster_failure', 'ideal'), ('waves', 'ideal')]
#: the cases run composed in one process (`bringup --compose`), the others as separate processes:
#: the pool runs, as the paper job runs them, and waves. nominal, parametric, pushes and current
#: run both ways, thruster_failure separate; a composed run is the same bag as separate processes
#: (test_compose_bags.py) and starts one interpreter instead of one per node
COMPOSED = {('nominal', 'pool'), ('parametric', 'pool'), ('pushes', 'pool'), ('current', 'pool'), ('waves', 'ideal')}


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


def _scenario_file(name: str, out: Path) -> Path:
    """The scenario, as a test-only copy whose disturbances happen within DURATION."""
    src = ROOT / 'config' / 'scenarios' / f'{"nominal" if name == "waves" else name}.yaml'
    cfg = yaml.safe_load(src.read_text())
    dist = cfg.get('disturbance') or {}
    for i, push in enumerate(dist.get('pushes', [])):
        push['start'] = 0.3 + 0.9 * i
    if dist.get('parametric'):  # off the control grid: due at the first step after it
        dist['parametric'].append({'time': 1.2345, 'set': {'buoyancy_offset': 3.0}})
    if name == 'waves':
        dist['waves'] = WAVES
    if dist:
        cfg['disturbance'] = dist
    path = out / f'{name}.yaml'
    path.write_text(yaml.safe_dump(cfg))
    return path


def _by_stamp(msgs, values) -> dict[int, np.ndarray]:
    return {stamp_to_ns(m.header.stamp): np.asarray(values(m), dtype=float) for m in msgs
            if m.header.frame_id != 'failsafe'}


@pytest.mark.parametrize(('scenario', 'profile'), CASES)
def test_lockstep_suite_equals_the_batch_core(tmp_path, scenario, profile):
    """Stays, one run per case: the only link between the node suite and the batch core that the
    tracking, Monte Carlo and tuning tests run; each case is its own scenario path or plant profile."""
    path = _scenario_file(scenario, tmp_path)
    sc = load_scenario(path)
    schedule = sc.disturbance()
    assert all(p.start + p.duration < DURATION for p in schedule.pushes)
    use_domain(56)
    lis = Listener(TOPICS)
    try:
        res = bringup('--scenario', str(path), '--duration', str(DURATION), '--plant-profile', profile,
                      *(['--compose'] if (scenario, profile) in COMPOSED else []), domain_id=56,
                      log_dir=tmp_path / 'logs')
        time.sleep(0.5)
    finally:
        lis.close()
    assert res.returncode == 0, res.stderr
    # separate processes log into the log directory, a composed run onto its own stderr
    log = res.stderr + ''.join(f.read_text() for f in (tmp_path / 'logs').glob('simulator.log'))
    assert f'plant profile {profile}' in log and '; reproducible' in log

    params, estimator = _node_config(sc, 'iagsta')
    cfg = LoopConfig(duration=DURATION, seed=sc.seed, initial_eta=tuple(sc.initial_eta),
                     failed_thrusters=tuple(sc.failed_thrusters), plant_profile=sc.plant_profile(profile), **estimator)
    for t_change, _ in schedule.parametric:  # applied at the first step at or after its time
        assert f'plant changed at t={np.ceil(round(t_change / cfg.dt, 6)) * cfg.dt:.2f} s' in log, log
    one = simulate(load_vehicle(sc.vehicle), params, sc.reference(), cfg, disturbance=schedule)
    t_ns = np.round(one.t * 1e9).astype(np.int64)

    pos = _by_stamp(lis.get('odometry/ground_truth'), lambda m: [m.pose.pose.position.x, m.pose.pose.position.y,
                                                                  m.pose.pose.position.z])
    cmd = _by_stamp(lis.get('thrusters/command'), lambda m: m.effort)
    for name, got, want in (('position', pos, one.eta[:, :3]), ('thrust command', cmd, one.thrust_cmd)):
        rows = [k for k, t in enumerate(t_ns) if int(t) in got]
        assert len(rows) >= 0.9 * len(t_ns), name  # a starved listener may drop a few
        diff = np.abs(np.array([got[int(t_ns[k])] for k in rows]) - want[rows]).max()
        print(f'{scenario} / {profile}: {name} max |node - batch| = {diff:.3g}')
        assert diff <= 1e-9, f'{scenario} / {profile}: {name} differs by {diff:.3g}'
    if scenario == 'thruster_failure':  # the failure is in effect on both paths
        intact = simulate(load_vehicle(sc.vehicle), params, sc.reference(),
                          LoopConfig(**{**cfg.__dict__, 'failed_thrusters': ()}), disturbance=schedule)
        assert np.abs(intact.thrust_cmd - one.thrust_cmd).max() > 1e-3
    elif scenario != 'nominal':  # the disturbances are in effect on both paths
        calm = simulate(load_vehicle(sc.vehicle), params, sc.reference(), cfg)
        assert np.abs(calm.eta[:, :3] - one.eta[:, :3]).max() > 1e-4
    elif profile == 'pool':  # the profile is in effect on both paths: no thrust for 3 periods
        ideal = simulate(load_vehicle(sc.vehicle), params, sc.reference(),
                         LoopConfig(**{**cfg.__dict__, 'plant_profile': sc.plant_profile('ideal')}))
        assert np.abs(ideal.eta[:, 2] - one.eta[:, 2]).max() > 1e-4
