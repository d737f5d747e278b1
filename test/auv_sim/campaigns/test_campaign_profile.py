"""Campaign extensions for tuning: plants drawn from a plant profile per seed,
gain points as a list, the chatter columns and a weighted-sum objective."""
import json
import math

import numpy as np
import pytest

from auv_control.analysis.spectrum import rms_above
from auv_control.errors import ConfigError
from auv_control.model.vehicle import load_vehicle
from auv_sim.batch.core import case_plant
from auv_sim.campaigns import runner as campaign
from auv_sim.campaigns.campaign_file import check_campaign, expand, objective_value
from auv_sim.campaigns.campaign_task import _build, run_task
from auv_sim.plant.realism import draw_plant, load_profile

CFG = {'duration': 2.0, 'scenarios': ['nominal'], 'seeds': [3, 4], 'plant_profile': 'pool',
       'controllers': {'gsta': {'points': [{'z.mu1': 0.2}, {'z.mu1': 0.5, 'psi.Lambda': 2.0}]}, 'pid': {}}}


def test_each_seed_meets_the_plant_draw_plant_gives_it_whatever_the_controller():
    cases = expand(CFG)
    assert len(cases) == (2 + 1) * 2 and [c['gains'] for c in cases[:4:2]] == [{'z.mu1': 0.2},
                                                                             {'z.mu1': 0.5, 'psi.Lambda': 2.0}]
    batch, _, loop = _build(cases, CFG['duration'])
    nominal, pool = load_vehicle('leonard'), load_profile('pool')
    assert loop.plant_profile == pool  # the batch core runs its thrusters and sensors too
    plants = [case_plant(b, loop.plant_profile) for b in batch]  # what the batch core runs
    for c, b, plant in zip(cases, batch, plants, strict=True):
        want = draw_plant(nominal, pool, c['seed'])
        assert np.array_equal(plant.added_mass, want.added_mass) and plant.buoyancy_offset == want.buoyancy_offset
        assert b.model is nominal or np.array_equal(b.model.added_mass, nominal.added_mass)
        assert b.plant is None  # drawn by the batch core, and drawn again at a parametric change
    assert not np.array_equal(plants[0].added_mass, plants[1].added_mass)  # seeds 3 and 4 differ
    ideal, _, loop = _build(expand(dict(CFG, plant_profile='ideal')), CFG['duration'])
    assert np.array_equal(case_plant(ideal[0], loop.plant_profile).added_mass, nominal.added_mass)
    assert loop.plant_profile == load_profile('ideal')


def test_without_the_key_each_scenario_runs_its_own_profile(tmp_path):
    sc = tmp_path / 'pooled.yaml'
    sc.write_text('name: pooled\nvehicle: leonard\nduration: 2.0\nseed: 1\nplant_profile: pool\n'
                  'reference:\n  z: {type: constant, value: 0.3}\n')
    cfg = {k: v for k, v in CFG.items() if k != 'plant_profile'}
    cases = expand(dict(cfg, scenarios=[str(sc), 'nominal']))
    assert {c['plant_profile'] for c in cases if c['scenario'] == str(sc)} == {'pool'}
    assert {c['plant_profile'] for c in cases if c['scenario'] == 'nominal'} == {'ideal'}
    _, _, loop = _build([c for c in cases if c['scenario'] == str(sc)], 2.0)
    assert loop.plant_profile == load_profile('pool')


def test_the_chatter_column_is_the_rms_of_tau_above_1_hz_of_the_case():
    from auv_sim.batch.core import simulate_batch
    cases = expand(CFG)[:1]
    row = run_task(cases, CFG['duration'])[0]
    batch, ref, cfg = _build(cases, CFG['duration'])
    res = simulate_batch(batch, ref, cfg)
    r = res.result(0)
    assert row['status'] == 'ok'
    assert row['chatter_z'] == rms_above(res.t, r.tau[:, 2], 1.0) > 0
    assert row['chatter_psi'] == rms_above(res.t, r.tau[:, 5], 1.0) > 0


def test_a_weighted_objective_ranks_the_gain_points_by_the_weighted_mean():
    rows = [{'controller': 'pid', 'gains': json.dumps(g), 'status': 'ok', 'rmse_z': z, 'chatter_z': c}
            for g, z, c in [({'z.kp': 1.0}, 0.01, 10.0), ({'z.kp': 1.0}, 0.03, 10.0), ({'z.kp': 2.0}, 0.05, 1.0)]]
    obj = {'weights': {'rmse_z': 100.0, 'chatter_z': 1.0}}
    assert objective_value(rows[0], obj) == pytest.approx(11.0)
    best = campaign.best_gains(rows, obj)['pid']
    assert best['gains'] == {'z.kp': 2.0} and best['mean'] == pytest.approx(6.0) and best['metric'] == 'weighted_sum'
    assert campaign.best_gains(rows, {'metric': 'rmse_z'})['pid']['gains'] == {'z.kp': 1.0}


def test_the_older_perturbations_block_is_refused_with_its_replacement():
    with pytest.raises(ConfigError, match=r'perturbations: replaced by plant_profile .*added_mass_band'):
        check_campaign({**CFG, 'perturbations': {'draws': 2, 'added_mass': 0.2}}, 'c.yaml')
    with pytest.raises(ConfigError, match=r'controllers.pid: must be'):
        check_campaign({**CFG, 'controllers': {'pid': {'grid': {'z.kp': [1.0]}, 'points': [{'z.kp': 2.0}]}}})
    check_campaign({**CFG, 'plant_profile': {'added_mass_band': 0.2, 'buoyancy_range': [-1.0, 1.0]}})
    assert math.isfinite(objective_value({'rmse_z': 0.1}, {}))
