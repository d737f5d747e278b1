"""The tuner (auv_sim.cli.tuning) on tiny budgets: deterministic, the same evaluations for every
law, gains inside their boxes and the schema, better than a bad default; and the shipped
tuned params files load and validate."""
import csv
import json

import pytest
import yaml

from auv_control.params import params_from_flat
from auv_control.paths import config_dir
from auv_sim.cli.tuning import SEARCH_SPACES, Budget, TuneSpec, default_point, tune_all
from auv_sim.cli.tuning_files import command_for, params_text, write_outputs

TINY = TuneSpec(scenarios=('nominal',), train_seeds=(1,), test_seeds=(2,), duration=2.0, held_out_duration=2.0,
                budget=Budget(sobol=4, rounds=1, per_round=2))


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
    spec = TuneSpec(laws=('pid',), scenarios=('nominal',), train_seeds=(1, 2), test_seeds=(3,), duration=4.0,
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
        for key in ('# objective: J = ', '# training seeds: 1; held-out seeds: 2', '# budget', '# reproduce: python'):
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
    assert all(k.lo <= got[k.name] <= k.hi for k in SEARCH_SPACES[law])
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
