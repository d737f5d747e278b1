"""The declared comparison (config/experiment/comparison.yaml), the paper's tables
(paper_tables.yaml), the claim ids, the screening reasons of the first screen and the
paper's metrics on the controller's pose."""
import json
import math
import re

import numpy as np
import pytest
import yaml

from auv_control.analysis.comparison import (
    CLAIM_IDS,
    CLAIMED_METRICS,
    CLAIMS,
    Margin,
    load_comparison,
    load_paper_tables,
    screening_reasons,
)
from auv_control.config.paths import config_dir
from auv_control.errors import ConfigError


def _write(tmp_path, data):
    f = tmp_path / 'comparison.yaml'
    f.write_text(yaml.safe_dump(data))
    return f


def _declared():
    return yaml.safe_load((config_dir() / 'experiment' / 'comparison.yaml').read_text())


def test_the_declared_comparison_has_a_margin_and_a_reason_for_every_claimed_metric():
    c = load_comparison()
    assert set(c.margins) == set(CLAIMED_METRICS) == {'int_z', 'int_psi', 'rmse_z', 'rmse_psi'}
    assert all(m.value > 0 and m.reason for m in c.margins.values())
    assert 0 < c.alpha < 1 and c.signal == 'estimate'
    lines = c.lines()  # what the report prints: every margin with its reason
    assert all(any(f'margin {m}:' in line and c.margins[m].reason in line for line in lines) for m in c.margins)


def test_a_comparison_whose_metric_lacks_a_margin_is_refused_naming_the_file_and_key(tmp_path):
    data = _declared()
    del data['margins']['rmse_z']
    f = _write(tmp_path, data)
    with pytest.raises(ConfigError, match=re.escape(f'{f}: margins.rmse_z missing')):
        load_comparison(f)


@pytest.mark.parametrize('value', [-0.1, 0.0, float('nan'), 'ten'])
def test_a_negative_or_zero_margin_is_refused_naming_the_file_and_key(tmp_path, value):
    data = _declared()
    data['margins']['int_z']['value'] = value
    f = _write(tmp_path, data)
    with pytest.raises(ConfigError, match=re.escape(f'{f}: margins.int_z.value')):
        load_comparison(f)


@pytest.mark.parametrize('edit, key', [
    (lambda d: d['margins']['rmse_psi'].pop('reason'), 'margins.rmse_psi.reason'),
    (lambda d: d['margins']['rmse_psi'].pop('unit'), 'margins.rmse_psi.unit'),
    (lambda d: d['margins'].update(ise_z=d['margins']['rmse_z']), 'margins.ise_z'),
    (lambda d: d['tests']['equivalence'].update(method='ttost'), 'tests.equivalence.method'),
    (lambda d: d['correction'].update(method='bonferroni'), 'correction.method'),
    (lambda d: d['alpha'].update(value=1.5), 'alpha.value'),
    (lambda d: d['gains']['share_threshold'].update(value=1.0), 'gains.share_threshold.value'),
])
def test_other_malformed_entries_are_refused_with_their_key(tmp_path, edit, key):
    data = _declared()
    edit(data)
    with pytest.raises(ConfigError, match=re.escape(key)):
        load_comparison(_write(tmp_path, data))


def test_a_relative_margin_is_a_share_of_the_baselines_median_and_an_absolute_one_is_itself():
    assert Margin('int_z', 'relative', 0.1, '', '').absolute(-17295.0) == pytest.approx(1729.5)
    assert Margin('rmse_z', 'absolute', 0.002, 'm', '').absolute(5.0) == 0.002


def test_the_paper_tables_carry_table_row_and_unit_and_give_the_effect_as_ratio_and_change():
    t = load_paper_tables()
    row = t.get('nominal', 'int', 'z')
    assert (row.table, row.scenario, row.iagsta, row.agsta, row.unit) == ('IV', 1, 2824.0, 17295.0, 'N')
    assert row.effect() == 'Table IV, scenario 1, depth: 2824 vs 17295 N, ratio 0.16, -84%'
    assert t.get('parametric', 'rmse', 'psi').cite() == 'Table I, scenario 2, yaw'
    assert t.get('pushes', 'rmse', 'z').agsta is None  # N.C.
    assert t.get('pushes', 'int', 'z').repeats == 'Table I'
    for spec in CLAIMS:  # every metric claim has its paper number
        if spec.kind == 'metric':
            base, axis = spec.metric.rsplit('_', 1)
            r = t.get(spec.scenario, base, axis)
            assert r is not None and r.agsta is not None and spec.source == f'Table {r.table}, scenario {r.scenario}'


def test_the_paper_tables_imply_no_single_run_length():
    from auv_sim.experiment.paper_mc_tables import implied_lengths
    lengths = implied_lengths(load_paper_tables())
    assert len(lengths) == 8
    assert 0.0897 / 0.0005 ** 2 in lengths  # Table II / Table I^2, scenario 1, depth, IAGSTA
    assert max(lengths) / min(lengths) > 10


def test_the_claim_ids_follow_their_pattern_are_unique_and_documented():
    pattern = re.compile(r'^(nominal|parametric|pushes):((int|rmse)_(z|psi)|gains_settle|gains_grow|gains_react)$')
    assert all(pattern.match(i) for i in CLAIM_IDS) and len(set(CLAIM_IDS)) == len(CLAIM_IDS)
    assert {'nominal:int_z', 'parametric:rmse_psi', 'nominal:gains_settle', 'parametric:gains_grow'} <= set(CLAIM_IDS)
    docs = (config_dir().parent / 'docs' / 'statistics.md').read_text()
    assert all(f'`{i}`' in docs for i in CLAIM_IDS)


def test_the_first_screen_shows_the_screenings_reason_or_not_screened(tmp_path):
    from auv_sim.experiment.paper_mc import NOT_SCREENED, Claim, claims_table
    assert screening_reasons(tmp_path / 'absent.json') == {}
    f = tmp_path / 'screening-summary.json'
    f.write_text(json.dumps({'claims': {'nominal:int_z': {'reason': 'heading noise | drives it',
                                                          'top_factors': []}}, 'command': 'x', 'date': 'y'}))
    reasons = screening_reasons(f)
    assert reasons == {'nominal:int_z': 'heading noise | drives it'}
    claims = [Claim(s, 'paper', 'a', 'b', 'effect', 'margin', 'inconclusive', 0.5, 1.0, math.nan, math.nan)
              for s in CLAIMS[2:4]]
    rows = claims_table(claims, reasons=reasons)[2:]
    assert rows[0].endswith('| heading noise \\| drives it |') and rows[1].endswith(f'| {NOT_SCREENED} |')
    f.write_text('[1, 2]')
    with pytest.raises(ConfigError, match='claims'):
        screening_reasons(f)


def test_the_paper_metrics_on_the_controllers_pose_wrap_yaw_and_divide_int_by_the_samples():
    from auv_sim.batch.loop import LoopResult
    from auv_sim.experiment.paper_signals import paper_signal_metrics
    n = 200
    z = np.zeros((n, 6))
    eta_d, eta_hat, tau = z.copy(), z.copy(), z.copy()
    eta_d[:, 2], eta_hat[:, 2] = 1.0, 1.0 - 0.003  # a 3 mm offset in what the controller sees
    eta_d[:, 5], eta_hat[:, 5] = math.pi - 0.01, -math.pi + 0.01  # 0.02 rad across the wrap
    tau[:, 2], tau[:, 5] = -4.0, np.where(np.arange(n) % 2, 1.0, -1.0)
    r = LoopResult(np.arange(n) * 0.01, eta_d.copy(), z, eta_d, eta_hat, z, z, z, z, z, tau, z, z, z)
    m = paper_signal_metrics(r)
    assert m['samples'] == n
    assert m['rmse_hat_z'] == pytest.approx(0.003) and m['iae_hat_z'] == pytest.approx(0.003 * (n - 1) * 0.01)
    assert m['rmse_hat_psi'] == pytest.approx(math.degrees(0.02))
    assert m['tau_mean_z'] == 4.0 and m['tau_mean_psi'] == 1.0
    assert np.all(r.error == 0.0)  # the true pose is on the reference: only the estimate is off
