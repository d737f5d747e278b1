"""Campaign variants: each variant its own plant profile, plant trim and scales and gains per
law, crossed with the scenarios, controllers and seeds; tasks never mix plant profiles; a
moved plant meets the scenario's parametric changes as a redraw around them would; the k1
drift columns."""
import json

import numpy as np
import pytest

from auv_control.analysis.statistics import gain_drift
from auv_control.errors import ConfigError
from auv_control.model.vehicle import load_vehicle
from auv_sim.campaigns.campaign_file import check_campaign, expand
from auv_sim.campaigns.campaign_task import GAIN_COLUMNS, _moved_plant, run_task
from auv_sim.campaigns.runner import tasks_of
from auv_sim.plant.realism import draw_plant, load_profile
from auv_sim.scenario import load_scenario

CFG = {'duration': 2.0, 'scenarios': ['nominal', 'parametric'], 'seeds': [3, 4], 'plant_profile': 'pool',
       'controllers': {'iagsta': {}, 'agsta': {}},
       'variants': [{}, {'plant_profile': {'deadband': 0.0}, 'buoyancy_offset': 3.0, 'damping_scale': 1.5,
                         'gains': {'iagsta': {'z.omega': 1.5}}}]}


def test_variants_cross_scenarios_controllers_and_seeds_and_tasks_keep_one_profile():
    check_campaign(CFG)
    cases = expand(CFG)
    assert len(cases) == 2 * 2 * 2 * 2 and [c['case'] for c in cases] == list(range(16))
    v0, v1 = cases[:8], cases[8:]
    assert {c['variant'] for c in v0} == {0} and {c['variant'] for c in v1} == {1}
    assert all(c['profile_spec'] == 'pool' and 'damping_scale' not in c for c in v0)
    assert all(c['profile_spec'] == {'deadband': 0.0} and c['plant_profile'] == 'inline' for c in v1)
    assert all(c['buoyancy_offset'] == 3.0 and c['damping_scale'] == 1.5 for c in v1)
    assert [c['gains'] for c in v1 if c['controller'] == 'iagsta'] == [{'z.omega': 1.5}] * 4
    assert [c['gains'] for c in v1 if c['controller'] == 'agsta'] == [{}] * 4
    tasks = tasks_of(cases, 64)
    assert len(tasks) == 4  # 2 scenarios x 2 profiles
    assert all(len({(c['scenario'], json.dumps(c['profile_spec'], sort_keys=True)) for c in t}) == 1 for t in tasks)
    # without variants: the campaign's own cases, in the order they always had
    plain = expand({k: v for k, v in CFG.items() if k != 'variants'})
    assert [(c['scenario'], c['controller'], c['seed']) for c in plain] == \
        [(c['scenario'], c['controller'], c['seed']) for c in v0]


@pytest.mark.parametrize('variants, key', [
    ([{'plant': 'pool'}], 'variants[0].plant'),
    ([{'damping_scale': 0.0}], 'variants[0].damping_scale'),
    ([{'buoyancy_offset': 'x'}], 'variants[0].buoyancy_offset'),
    ([{'gains': {'iagsta': {'z.omegaa': 1.0}}}], 'variants[0].gains.iagsta.z.omegaa'),
    ([{'gains': {'lqr': {}}}], 'variants[0].gains.lqr'),
    ([{'plant_profile': {'deadband': 2.0}}], 'variants[0]: plant_profile'),
    ([], 'variants'),
])
def test_a_malformed_variant_is_refused_naming_the_key(variants, key):
    with pytest.raises(ConfigError, match=f'c.yaml: {key}'.replace('[', r'\[').replace(']', r'\]')):
        check_campaign(dict(CFG, variants=variants), 'c.yaml')


def test_a_moved_plant_meets_the_parametric_change_as_a_redraw_around_it():
    v, pool = load_vehicle('leonard'), load_profile('pool')
    sc = load_scenario('parametric')
    case = {'seed': 7001, 'buoyancy_offset': 3.0, 'damping_scale': 1.5}
    plant, dist_cfg = _moved_plant(case, v, pool, sc.disturbance_cfg)
    moved = v.with_changes(buoyancy_offset=3.0, damping_scale=np.full(6, 1.5))
    want = draw_plant(moved, pool, 7001)
    assert plant.buoyancy_offset == want.buoyancy_offset and np.array_equal(plant.linear_damping, want.linear_damping)
    (change,) = [p['set'] for p in dist_cfg['parametric']]
    after = plant.with_changes(**change)  # what the batch core applies to an explicit plant
    # the node's way: change the vehicle (the floats add 8 N, the sheet 2.5x yaw damping), then draw
    redraw = draw_plant(moved.with_changes(buoyancy_offset=3.0 + 8.0,
                                           damping_scale=[1.5, 1.5, 1.5, 1.5, 1.5, 1.5 * 2.5]), pool, 7001)
    assert after.buoyancy_offset == pytest.approx(redraw.buoyancy_offset, abs=1e-12)
    assert np.allclose(after.damping_scale, redraw.damping_scale) and np.array_equal(after.added_mass,
                                                                                      redraw.added_mass)
    assert sc.disturbance_cfg['parametric'][0]['set']['buoyancy_offset'] == 8.0  # the scenario is untouched
    # a case at the vehicle's own values keeps the batch core's draw (plant None), as before
    assert _moved_plant({'seed': 1, 'buoyancy_offset': v.buoyancy_offset, 'damping_scale': 1.0}, v, pool,
                        sc.disturbance_cfg) == (None, sc.disturbance_cfg)


def test_the_k1_drift_columns_are_gain_drift_of_the_case():
    from auv_sim.batch.core import simulate_batch
    from auv_sim.campaigns.campaign_task import _build
    cases = expand(CFG)[8:9]
    row = run_task(cases, CFG['duration'])[0]
    batch, ref, cfg = _build(cases, CFG['duration'])
    r = simulate_batch(batch, ref, cfg).result(0)
    assert row['status'] == 'ok' and GAIN_COLUMNS == ('k1_drift_z', 'k1_drift_psi')
    assert row['k1_drift_z'] == gain_drift(r.t, r.k1[:, 2]) and row['k1_drift_psi'] == gain_drift(r.t, r.k1[:, 5])
