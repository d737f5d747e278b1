"""The tuner (auv_sim.experiment.tuning) on tiny budgets: deterministic, the same evaluations for every
law, gains inside their boxes and the schema, better than a bad default, its seeds inside the
tuning sets; the position of a winner in its box and the widening of a box it sits on the
edge of; and the shipped tuned params files load, validate and name seeds of the tuning sets."""
import csv
import json
import math
import re

import pytest
import yaml

from auv_control.config.params import params_from_flat
from auv_control.config.paths import config_dir
from auv_control.errors import ConfigError
from auv_sim.experiment.seeds import load_seed_sets
from auv_sim.experiment.tuning import (
    SEARCH_SPACES,
    Budget,
    Knob,
    LawResult,
    TuneSpec,
    default_point,
    gain_bounds,
    knobs_of,
    tune_all,
)
from auv_sim.experiment.tuning_boxes import ZERO_FLOOR, box_positions, position, tune_widening, widened_boxes
from auv_sim.experiment.tuning_files import command_for, params_text, write_outputs

TINY = TuneSpec(scenarios=('nominal',), train_seeds=(5001,), test_seeds=(6001,), duration=2.0,
                held_out_duration=2.0, budget=Budget(sobol=4, rounds=1, per_round=2))


@pytest.fixture(scope='module')
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp('tune')
    return out, tune_all(out / 'a', TINY, backend='inline')


def test_the_same_seeds_give_the_same_result(tiny, tmp_path):
    _, first = tiny
    again = tune_all(tmp_path, TINY, backend='inline')
    for law in TINY.laws:
        assert again[law].candidates == first[law].candidates and again[law].scores == first[law].scores
        assert again[law].best == first[law].best and again[law].held_out == first[law].held_out


def test_every_law_gets_the_same_number_of_evaluations(tiny):
    out, res = tiny
    assert {law: len(r.candidates) for law, r in res.items()} == {law: TINY.budget.evaluations for law in TINY.laws}
    for name in ('sobol', 'local1'):
        with open(out / 'a' / name / 'cases.csv') as fh:
            rows = list(csv.DictReader(fh))
        per_law = {law: sum(r['controller'] == law for r in rows) for law in TINY.laws}
        assert len(set(per_law.values())) == 1 and all(r['plant_profile'] == 'pool' for r in rows), per_law


def test_candidates_stay_inside_the_search_box_and_the_schema(tiny):
    _, res = tiny
    for law, r in res.items():
        assert r.candidates[0] == default_point(law) and r.best in r.candidates
        for point in r.candidates:
            assert set(point) == {k.name for k in SEARCH_SPACES[law]}
            assert all(k.lo <= point[k.name] <= k.hi for k in SEARCH_SPACES[law])
            params_from_flat({'controller_type': law, **point})  # raises outside a schema bound


def test_the_tuner_improves_a_bad_default(tmp_path):
    # PID at the low corner of its box: too soft to hold 2 N of net buoyancy or to follow the yaw sinusoid
    bad = {k.name: k.lo for k in SEARCH_SPACES['pid']}
    spec = TuneSpec(laws=('pid',), scenarios=('nominal',), train_seeds=(5001, 5002), test_seeds=(6001,), duration=4.0,
                    held_out_duration=4.0,
                    profile={'buoyancy_range': [2.0, 2.0]}, base=bad, budget=Budget(sobol=8, rounds=1, per_round=4))
    r = tune_all(tmp_path, spec, backend='inline')['pid']
    assert r.default == bad
    assert r.train['tuned'] < 0.5 * r.train['default'] and r.held_out['tuned'] < 0.5 * r.held_out['default']


def test_the_written_files_are_valid_params_files_headed_by_how_they_were_made(tiny, tmp_path):
    from auv_sim.node_params import params_file_findings
    _, res = tiny
    summary = write_outputs(res, TINY, tmp_path, 'python -m auv_sim.cli.tune --out x', tmp_path)
    assert set(summary['laws']) == set(TINY.laws)
    assert json.loads((tmp_path / 'summary.json').read_text())['laws']['pid']['evaluations'] == 6
    for law in TINY.laws:
        text = (tmp_path / f'controller_{law}_tuned.yaml').read_text()
        assert text == params_text(res[law], TINY, 'python -m auv_sim.cli.tune --out x')
        assert params_file_findings(text) == []
        for key in ('# objective: J = ', '# training seeds: 5001; held-out seeds: 6001', '# budget',
                    '# reproduce: python'):
            assert key in text
        _check_file_gains(text, law, res[law].best)


def _check_file_gains(text, law, want=None):
    flat = {'controller_type': law}
    ros = yaml.safe_load(text)['/**/controller']['ros__parameters']
    for axis in ('z', 'psi'):
        flat.update({f'{axis}.{k}': v for k, v in ros.get(axis, {}).items()})
    assert ros['controller_type'] == law
    p = params_from_flat(flat)
    got = {k.name: flat[k.name] for k in SEARCH_SPACES[law]}
    # each gain inside the box its line names (the declared one or a widened one), the box inside the schema
    boxes, axis = {}, None
    for ln in text.splitlines():
        m = re.match(r'^    (\w+):$', ln)
        axis = m.group(1) if m else axis
        m = re.match(r'^      (\w+): \S+  #.*searched on \[([^,]+), ([^\]]+)\]', ln)
        if m:
            boxes[f'{axis}.{m.group(1)}'] = (float(m.group(2)), float(m.group(3)))
    assert set(boxes) == set(got)
    for name, (lo, hi) in boxes.items():
        assert lo <= got[name] <= hi and gain_bounds(name)[0] <= lo < hi <= gain_bounds(name)[1], name
    if want is not None:
        assert got == want
    return p


@pytest.mark.parametrize('law', list(SEARCH_SPACES))
def test_the_shipped_tuned_files_load_and_validate(law):
    from auv_sim.node_params import params_file_findings
    path = config_dir() / 'params' / f'controller_{law}_tuned.yaml'
    text = path.read_text()
    assert params_file_findings(text) == []
    _check_file_gains(text, law)
    for key in ('# objective: J = ', '# training seeds: ', '; held-out seeds: ', '# budget (the same for every law)',
                '# reproduce: python -m auv_sim.cli.tune'):
        assert key in text, key
    assert text.splitlines()[[ln.startswith('# reproduce') for ln in text.splitlines()].index(True)].endswith(
        '--write-params')  # a path-free command: it reproduces the file on any checkout


def test_the_reproduce_command_names_the_shipped_params_dir_without_a_path(tmp_path):
    assert command_for(TuneSpec(), str(config_dir() / 'params')).endswith('--out out/tune --write-params')
    assert command_for(TuneSpec(), 'config/params').endswith('--out out/tune --write-params')
    assert command_for(TuneSpec(), str(tmp_path)).endswith(f'--write-params {tmp_path}')


def test_the_default_seeds_are_the_tuning_sets_and_evaluation_seeds_are_refused():
    sets = load_seed_sets()
    d = TuneSpec()
    assert d.train_seeds == tuple(sets.seeds('tuning_train')) and d.test_seeds == tuple(sets.seeds('tuning_held_out'))
    with pytest.raises(ConfigError, match=r'training seeds: seeds 4 are outside the tuning_train.*evaluation'):
        TuneSpec(train_seeds=(5001, 4))
    with pytest.raises(ConfigError, match=r'held-out seeds: seeds 1001 .*tuning_held_out.*evaluation'):
        TuneSpec(test_seeds=(1001,))
    with pytest.raises(ConfigError, match='tuning_held_out'):
        TuneSpec(test_seeds=(5004,), train_seeds=(5001,))  # a training seed held out
    with pytest.raises(ConfigError, match='are also training seeds'):
        TuneSpec(train_seeds=(5001,), test_seeds=(5001,))


def _header_seeds(text: str, key: str) -> list[int]:
    """The seeds a params file header names after `key` ('1-4' or '1, 2, 5'; tuning_files._seeds)."""
    from auv_sim.cli.tune import _seeds  # the command line's parser of '1-4' and '1,2,5'
    line = next(ln for ln in text.splitlines() if ln.startswith('# training seeds: '))
    return list(_seeds(dict(p.split(': ') for p in line[2:].split('; '))[key]))


@pytest.mark.parametrize('law', list(SEARCH_SPACES))
def test_the_shipped_tuned_files_were_tuned_on_seeds_the_monte_carlo_never_runs(law):
    from auv_sim.experiment.montecarlo import mc_seeds
    text = (config_dir() / 'params' / f'controller_{law}_tuned.yaml').read_text()
    sets = load_seed_sets()
    train, held = _header_seeds(text, 'training seeds'), _header_seeds(text, 'held-out seeds')
    assert set(train) <= set(sets.seeds('tuning_train')), train
    assert set(held) <= set(sets.seeds('tuning_held_out')), held
    mc = {s for seeds in mc_seeds(100).values() for s in seeds}  # the paper job's default --mc-seeds
    assert not (set(train) | set(held)) & (mc | set(sets.seeds('evaluation')))


def _result(law, best):
    d = default_point(law)
    return LawResult(law=law, candidates=[d], scores=[1.0], best={**d, **best}, default=d)


def test_the_position_of_a_winner_is_its_log_unit_place_in_the_box():
    k = Knob('z.omega', 0.1, 20.0)
    for u in (0.0, 0.02, 0.5, 0.97, 1.0):
        x = 0.1 * 200.0 ** u
        assert position('agsta', k, x).u == pytest.approx(u, abs=1e-12)
    res = {'agsta': _result('agsta', {'psi.omega': 0.1, 'z.omega': 0.1 * 200 ** 0.97, 'z.mu': 0.01})}
    pos = box_positions(res, TuneSpec(laws=('agsta',)))['agsta']
    assert pos['z.Lambda'].u == pytest.approx(0.5) and pos['z.Lambda'].edge is None  # 1 = sqrt(0.2 x 5)
    assert pos['z.mu'].u == pytest.approx(0.5) and pos['z.mu'].edge is None          # 0.01 = sqrt(0.001 x 0.1)
    assert (pos['psi.omega'].edge, pos['psi.omega'].pinned, pos['psi.omega'].u) == ('low', False, 0.0)
    assert pos['z.omega'].edge == 'high' and not pos['z.omega'].pinned
    # the range a widening may reach: the schema's, 0 replaced by the declared bottom / ZERO_FLOOR
    assert pos['psi.omega'].bounds == (0.1 / ZERO_FLOOR, 100.0) and pos['z.Lambda'].bounds == (1e-3, 50.0)


def test_a_flagged_box_widens_by_the_factor_and_ends_at_the_schema_bound():
    spec = TuneSpec(laws=('agsta',))
    res = {'agsta': _result('agsta', {'psi.omega': 0.1, 'z.omega': 20.0})}
    boxes = widened_boxes(spec, box_positions(res, spec), factor=10.0)['agsta']
    assert boxes['psi.omega'] == (0.01, 20.0)  # lo / 10
    assert boxes['z.omega'] == (0.1, 100.0)    # 20 x 10 = 200, clipped at the schema's 100
    interior = {k.name: (k.lo, k.hi) for k in SEARCH_SPACES['agsta'] if k.name not in ('psi.omega', 'z.omega')}
    assert {g: boxes[g] for g in interior} == interior  # interior winners keep their box
    # at the end of the range: pinned, the box stays
    wide = TuneSpec(laws=('agsta',), boxes={'agsta': {'z.omega': (0.1, 100.0), 'psi.omega': (1e-4, 20.0)}})
    res = {'agsta': _result('agsta', {'psi.omega': 1e-4, 'z.omega': 100.0})}
    pos = box_positions(res, wide)['agsta']
    assert pos['z.omega'].pinned and pos['psi.omega'].pinned
    again = widened_boxes(wide, pos)['agsta']
    assert again['z.omega'] == (0.1, 100.0) and again['psi.omega'] == (1e-4, 20.0)
    with pytest.raises(ConfigError, match='schema'):
        TuneSpec(laws=('agsta',), boxes={'agsta': {'z.omega': (0.1, 200.0)}})


def test_the_widening_loop_ends_when_every_gain_is_interior_or_pinned(tmp_path):
    # only the defaults are candidates (sobol 1), so the winner is the start: GSTA's z.beta at the
    # bottom of its box (flagged, widened once to [0.001, 20], then interior) and its z.k1_init at
    # k_min (pinned: the end of its range); PID's defaults are interior, its result carries over
    base = {'z.beta': 0.01, 'z.k1_init': 0.2}
    spec = TuneSpec(laws=('gsta', 'pid'), scenarios=('nominal',), train_seeds=(5001,), test_seeds=(6001,),
                    duration=2.0, held_out_duration=2.0, base=base, budget=Budget(sobol=1, rounds=0, per_round=1))
    w = tune_widening(tmp_path, spec, widen_rounds=3, factor=10.0, backend='inline')
    assert w.rounds == [{'gsta': {'z.beta': ((0.01, 20.0), (0.001, 20.0))}}]
    assert {law: len(r.candidates) for law, r in w.results.items()} == {'gsta': 1, 'pid': 1}
    with open(tmp_path / 'widen1' / 'sobol' / 'cases.csv') as fh:
        assert {r['controller'] for r in csv.DictReader(fh)} == {'gsta'}
    beta, k1 = w.positions['gsta']['z.beta'], w.positions['gsta']['z.k1_init']
    assert beta.edge is None and beta.u == pytest.approx(math.log(10) / math.log(20000))
    assert k1.edge == 'low' and k1.pinned and not any(p.edge for p in w.positions['pid'].values())
    assert {k.name: (k.lo, k.hi) for k in knobs_of(w.spec, 'gsta')}['z.beta'] == (0.001, 20.0)
    summary = write_outputs(w.results, w.spec, tmp_path, 'python -m auv_sim.cli.tune --out x', tmp_path, widening=w)
    assert summary['spec']['boxes']['gsta']['z.beta'] == [0.001, 20.0]
    assert summary['widening']['rounds'][0]['gsta']['z.beta']['u_before'] == 0.0
    flagged = [sorted(f.get('gsta', {})) for f in summary['widening']['flagged']]
    assert flagged == [['z.beta', 'z.k1_init'], ['z.k1_init']]
    assert summary['laws']['gsta']['positions']['z.k1_init']['meaning'].startswith('k1 at k_min')
    text = (tmp_path / 'controller_gsta_tuned.yaml').read_text()
    assert '# search boxes (log-uniform): z.beta [0.001, 20] (declared [0.01, 20])' in text
    assert 'pinned at the schema bound (low)' in text
    assert 'wants to leave the schema' in (tmp_path / 'summary.md').read_text()
    assert tune_widening(tmp_path / 'none', spec, widen_rounds=0, backend='inline').rounds == []


def test_a_tiny_tuned_gain_is_written_as_a_number_yaml_reads(tmp_path):
    from auv_sim.node_params import params_file_findings
    spec = TuneSpec(laws=('agsta',), boxes={'agsta': {'psi.mu': (1e-5, 0.1)}})
    res = _result('agsta', {'psi.mu': 1e-5})
    res.train = res.held_out = {'default': 2.0, 'tuned': 1.0}
    text = params_text(res, spec, 'python -m auv_sim.cli.tune --out x')
    assert params_file_findings(text) == [] and 'mu: 1.0e-05  #' in text
    assert _check_file_gains(text, 'agsta', res.best) is not None
