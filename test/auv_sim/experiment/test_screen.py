"""The factor screening (auv_sim.cli.screen*): the factor file is checked against the real
PlantProfile and case fields, SALib's unit sample maps to values in closed form, the reason
and paper-region lines follow from the indices, and a tiny design runs end to end."""
import json
import math

import numpy as np
import pytest
import yaml

from auv_control.errors import ConfigError
from auv_sim.cli import screen
from auv_sim.experiment.screen_design import Factor, campaign_config, load_screening, morris_sample, screening_from
from auv_sim.experiment.screen_report import CLAIMS, ClaimIndex, paper_region, reason

TINY = {'name': 'tiny', 'base_profile': 'pool', 'duration': 2.0, 'seeds': 2, 'trajectories': 2,
        'factors': [
            {'name': 'deadband', 'target': 'profile', 'range': [0.0, 0.15], 'unit': '-', 'source': 'T1'},
            {'name': 'damping_scale', 'target': 'case', 'range': [0.5, 2.0], 'distribution': 'log', 'unit': '-',
             'source': 'H2'},
            {'name': 'gains', 'target': 'gains', 'levels': ['tuned', 'defaults'], 'source': 'tuning'}]}


def _with_factor(**f):
    return {**TINY, 'factors': [*TINY['factors'][:2], {'target': 'profile', 'unit': 'x', 'source': 's', **f}]}


def test_the_shipped_factor_file_is_valid_and_names_real_fields():
    s = load_screening('paper_gap')
    assert len(s.factors) >= 8 and {'pressure_noise', 'deadband', 'thruster_delay', 'buoyancy_offset',
                                    'damping_scale', 'gains'} <= set(s.names)
    assert all(f.source for f in s.factors) and s.seed_set == 'screening'


@pytest.mark.parametrize('factor, words', [
    ({'name': 'heading_nois', 'range': [0.0, 1.0]}, 'not a PlantProfile field'),
    ({'name': 'deadband', 'range': [0.0, 1.2]}, 'deadband must be < 1'),      # the profile refuses the value
    ({'name': 'pressure_noise', 'range': [60.0, 5.0]}, 'lo < hi'),
    ({'name': 'pressure_noise', 'range': [0.0, 5.0], 'distribution': 'log'}, 'lo > 0'),
    ({'name': 'r_g_band', 'range': [0.0, 0.1]}, 'tuple field'),
    ({'name': 'thruster_delay', 'range': [0.0, 0.1], 'source': ''}, 'source'),
    ({'name': 'gyro_noise', 'levels': [0.1]}, 'at least two'),
    ({'name': 'gains', 'target': 'gains', 'levels': ['tuned', 'best']}, 'levels among'),
    ({'name': 'mass_scale', 'target': 'case', 'range': [0.5, 2.0]}, 'not a case field'),
    ({'name': 'deadband', 'target': 'profile', 'range': [0.0, 0.1]}, 'appears twice'),
])
def test_a_factor_file_with_an_unknown_field_or_a_bad_range_is_refused(factor, words):
    with pytest.raises(ConfigError, match=words):
        screening_from(_with_factor(**factor), 'f.yaml')


def test_unit_values_map_in_closed_form():
    lin = Factor('p', 'profile', 'uniform', 5.0, 60.0)
    log = Factor('d', 'case', 'log', 0.5, 2.0)
    lv = Factor('g', 'gains', 'levels', levels=('tuned', 'defaults'))
    lv3 = Factor('b', 'profile', 'levels', levels=(1, 2, 3))
    for u in (0.0, 1 / 3, 2 / 3, 1.0):
        assert lin.value(u) == pytest.approx(5.0 + 55.0 * u)
        assert log.value(u) == pytest.approx(0.5 * 4.0 ** u)
        assert math.log(log.value(u)) == pytest.approx((1 - u) * math.log(0.5) + u * math.log(2.0))
    assert [lv.value(u) for u in (0.0, 1 / 3, 2 / 3, 1.0)] == ['tuned', 'tuned', 'defaults', 'defaults']
    assert [lv3.value(u) for u in (0.0, 0.3, 0.34, 0.66, 0.67, 1.0)] == [1, 1, 2, 2, 3, 3]


def test_every_morris_step_of_a_two_level_factor_changes_its_level():
    s = screening_from(TINY, 'tiny')
    X = morris_sample(s)
    k = len(s.factors)
    assert X.shape == (s.trajectories * (k + 1), k)
    g = s.factor('gains')
    for t in range(s.trajectories):
        block = X[t * (k + 1):(t + 1) * (k + 1)]
        steps = np.flatnonzero(np.diff(block[:, 2]) != 0)
        assert steps.size == 1  # one step per factor per trajectory (Morris one-at-a-time)
        i = steps[0]
        assert g.value(block[i, 2]) != g.value(block[i + 1, 2])


def test_the_campaign_gives_each_point_its_profile_case_fields_and_gain_set():
    s = screening_from(TINY, 'tiny')
    pts = [{'deadband': 0.1, 'damping_scale': 1.5, 'gains': 'tuned'},
           {'deadband': 0.0, 'damping_scale': 0.5, 'gains': 'defaults'}]
    cfg = campaign_config(s, pts, [7001, 7002])
    v0, v1 = cfg['variants']
    assert v0['plant_profile']['deadband'] == 0.1 and v0['plant_profile']['thruster_delay'] == 0.03  # pool's
    assert v0['damping_scale'] == 1.5 and v1['damping_scale'] == 0.5
    assert v0['gains']['iagsta'] and v0['gains']['agsta'] and v1['gains'] == {'iagsta': {}, 'agsta': {}}
    from auv_sim.campaigns.campaign_file import check_campaign, expand
    from auv_sim.campaigns.runner import tasks_of
    check_campaign(cfg)
    cases = expand(cfg)
    assert len(cases) == 2 * 2 * 2 * 2
    # a task never mixes plant profiles (the batch core runs one per call)
    assert all(len({json.dumps(c['profile_spec'], sort_keys=True) for c in t}) == 1 for t in tasks_of(cases, 64))


def _index(mu_star, sigma, mu):
    names = ('deadband', 'damping_scale', 'gains')
    return ClaimIndex('nominal:int_z', names, tuple(mu), tuple(mu_star), tuple(sigma), (0.0,) * 3, 4)


def test_the_reason_names_the_factor_of_largest_mu_star_first_with_its_direction():
    s = screening_from(TINY, 'tiny')
    Y = np.array([-0.1, -0.06, -0.2, 0.0])
    text = reason(s, _index([0.1, 0.4, 0.2], [0.05, 0.5, 0.1], [-0.1, -0.3, 0.2]), Y, paper=-0.84)
    assert text.startswith('median -8% over 4 points (paper -84%)')
    order = [text.index(n) for n in ('damping_scale', 'gains', 'deadband')]
    assert order == sorted(order)
    # damping_scale: mu < 0 with the paper below the median -> towards it; sigma > mu*: interacting
    assert 'damping_scale (mu* 0.40 of effect, sigma 0.50, nonlinear or interacting; towards the paper' in text
    assert 'gains (mu* 0.20, sigma 0.10; away from the paper from tuned to defaults)' in text


def test_the_paper_region_is_the_share_of_points_and_the_ranges_they_have():
    s = screening_from(TINY, 'tiny')
    pts = [{'deadband': d, 'damping_scale': m, 'gains': g}
           for d, m, g in ((0.0, 0.5, 'tuned'), (0.05, 1.0, 'tuned'), (0.1, 2.0, 'defaults'), (0.15, 2.0, 'defaults'))]
    Y = np.array([-0.1, -0.2, -0.5, -0.9])
    text = paper_region(s, 'nominal:int_z', Y, pts, -0.84, 'Table I')
    assert text.startswith('INT depth <= -42% (0.5 of the paper\'s -84%, Table I): 2 of 4 points (50%)')
    assert 'damping_scale 2;' in text and 'gains defaults' in text and 'deadband 0.1-0.15' in text
    none = paper_region(s, 'nominal:int_z', Y * 0.1, pts, -0.84, 'Table I')
    assert 'none of 4 points; closest -9% at deadband 0.15' in none


def test_the_command_runs_a_tiny_design_end_to_end_and_resumes(tmp_path, monkeypatch):
    f = tmp_path / 'tiny.yaml'
    f.write_text(yaml.safe_dump(TINY))
    summary = tmp_path / 'screening-summary.json'
    monkeypatch.setattr(screen, 'SUMMARY', summary)
    out = tmp_path / 'out'
    screen.main(['--out', str(out), '--factors', str(f), '--backend', 'inline', '--write-summary'])
    for name in ('points.csv', 'indices.json', 'summary.md', 'figures/mu_star_sigma.png'):
        assert (out / name).stat().st_size > 0
    d = json.loads(summary.read_text())
    assert set(d) == {'claims', 'command', 'date', 'design'} and set(d['claims']) == set(CLAIMS)
    for c in d['claims'].values():
        assert set(c) == {'reason', 'detail', 'top_factors', 'paper_region'}
        ranked = [t['mu_star'] for t in c['top_factors'] if t['mu_star'] is not None]
        assert ranked == sorted(ranked, reverse=True)
        assert {t['factor'] for t in c['top_factors']} == {'deadband', 'damping_scale', 'gains'}
    lines = (out / 'points.csv').read_text().splitlines()
    assert len(lines) == 1 + 2 * 4 and lines[0].startswith('point,trajectory,deadband,damping_scale,gains')
    # started again on the same --out: every case is found done, nothing runs, same indices
    run = screen.run_screening(load_screening(f), out, backend='inline', progress=False)
    assert run.ran == 0 and run.cases == 2 * 4 * 2 * 2 * 2
    assert json.loads((out / 'indices.json').read_text())['claims']['nominal:int_z']['trajectories'] == \
        run.idx['nominal:int_z'].trajectories


def test_the_headline_names_the_two_top_factors_and_the_narrowest_factor_of_the_paper_region():
    from auv_sim.experiment.screen_report import headline
    s = screening_from(TINY, 'tiny')
    pts = [{'deadband': d, 'damping_scale': m, 'gains': g}
           for d, m, g in ((0.0, 0.5, 'tuned'), (0.05, 1.0, 'tuned'), (0.1, 2.0, 'defaults'), (0.15, 2.0, 'defaults'))]
    idx = _index([0.1, 0.4, 0.2], [0.05, 0.5, 0.1], [-0.1, -0.3, 0.2])
    text = headline(s, idx, np.array([-0.1, -0.2, -0.5, -0.9]), pts, -0.84)
    assert text == ('damping_scale (mu* 0.40) and gains (mu* 0.20) move it most; half the paper\'s size appears '
                    'at 50% of the points, those with damping_scale 2')
    far = headline(s, idx, np.array([-0.1, -0.2, -0.3, -0.05]), pts, -0.84)
    assert far.endswith("half the paper's size is reached at none of 4 points (closest -30%)")
