"""Campaigns end to end on the local backend: rows streamed to the CSV, failed cases as rows,
malformed files refused at once, resume from a torn file, the progress line (Ray:
test_campaign_ray.py; a real kill: test_campaign_resume.py)."""
import csv
import io
import json

import pytest
import yaml

from auv_control.errors import ConfigError
from auv_sim.campaigns import runner as campaign
from auv_sim.campaigns.campaign_file import expand, fingerprint, load_campaign
from auv_sim.campaigns.campaign_store import CaseStore, same_rows
from auv_sim.campaigns.campaign_task import COLUMNS, run_task
from auv_sim.cli import campaign as campaign_cli

CFG = {'name': 't', 'duration': 2.0, 'scenarios': ['nominal'], 'seeds': [1, 2, 3, 4],
       'controllers': {'iagsta': {'grid': {'z.omega': [0.5, 1.0]}}, 'pid': {}},
       'plant_profile': 'pool',
       'objective': {'metric': 'rmse_z', 'mode': 'min'}}
N = (2 + 1) * 4


@pytest.fixture(scope='module')
def local(tmp_path_factory):
    out = tmp_path_factory.mktemp('local')
    return out, campaign.run(CFG, out, 'local', workers=2, batch=3, progress=False)


def test_local_campaign_writes_rows_plots_and_best(local):
    out, res = local
    rows = res.rows
    assert len(rows) == N and [r['case'] for r in rows] == list(range(N)) and (res.resumed, res.ran) == (0, N)
    assert all(r['status'] == 'ok' and r['reason'] == '' and r['rmse_z'] > 0 and r['chatter_z'] > 0 for r in rows)
    assert {r['plant_profile'] for r in rows} == {'pool'}
    with open(out / 'cases.csv') as fh:
        read = list(csv.DictReader(fh))
    assert [list(r) for r in read[:1]] == [list(COLUMNS)] and len(read) == N
    campaign.write(rows, out, CFG['objective'])
    best = json.loads((out / 'best.json').read_text())
    assert set(best) == {'iagsta', 'pid'} and 'z.omega' in best['iagsta']['gains'] and best['pid']['failed'] == 0
    assert (out / 'rmse_z.png').stat().st_size > 0


def test_rows_do_not_depend_on_the_chunking(local):
    _, res = local
    rows = run_task(expand(CFG)[4:9], CFG['duration'])  # another chunk, run in this process
    assert same_rows(rows, res.rows[4:9])


def test_a_case_that_raises_or_diverges_is_a_failed_row_and_the_campaign_goes_on(local, tmp_path):
    _, clean = local
    cfg = dict(CFG, controllers={'iagsta': {'grid': {'z.omega': [0.5, -1.0, 1.0]}}, 'pid': {}})
    res = campaign.run(cfg, tmp_path, 'local', workers=2, batch=5, progress=False)
    bad = [r for r in res.rows if json.loads(r['gains']).get('z.omega') == -1.0]
    good = [r for r in res.rows if r not in bad]
    assert len(res.rows) == N + 4 and len(bad) == 4
    assert all(r['status'] == 'error' and 'z.omega' in r['reason'] and r['rmse_z'] != r['rmse_z'] for r in bad)
    assert same_rows([{k: v for k, v in r.items() if k != 'case'} for r in good],
                     [{k: v for k, v in r.items() if k != 'case'} for r in clean.rows])
    assert campaign.best_gains(res.rows, {})['iagsta']['failed'] == 0
    # a plant the integrator cannot hold (1e9 N of buoyancy): diverged, with its reason
    wild = dict(CFG, plant_profile={'buoyancy_range': [1e9, 1e9]}, controllers={'pid': {}}, seeds=[1])
    rows = run_task(expand(wild), wild['duration'])
    assert [r['status'] for r in rows] == ['diverged'] and 'singularity' in rows[0]['reason']
    # one control step: too short for the metrics
    rows = run_task(expand(dict(wild, plant_profile='ideal')), 0.01)
    assert [r['status'] for r in rows] == ['error'] and 'at least 2 samples' in rows[0]['reason']


def test_a_chunk_whose_core_raises_is_rerun_case_by_case(monkeypatch):
    import auv_sim.batch.core as batch
    real = batch.simulate_batch
    poisoned = expand(CFG)[2]['seed']

    def flaky(cases, *a, **kw):
        if any(c.seed == poisoned for c in cases):
            raise FloatingPointError('boom')
        return real(cases, *a, **kw)

    monkeypatch.setattr(batch, 'simulate_batch', flaky)
    rows = run_task(expand(CFG)[:4], CFG['duration'])
    assert [r['status'] for r in rows] == ['ok', 'ok', 'error', 'ok']
    assert rows[2]['reason'] == 'FloatingPointError: boom'


@pytest.mark.parametrize('text, key', [
    ('scenarios: [nominal]\nseeds: [1]\ncontrollers: {pid: {}}\nbogus: 1\n', 'bogus'),
    ('scenarios: [nominal]\nseeds: [1, x]\ncontrollers: {pid: {}}\n', 'seeds[1]'),
    ('scenarios: [nowhere]\nseeds: [1]\ncontrollers: {pid: {}}\n', 'scenarios[0]'),
    ('scenarios: [nominal]\nseeds: [1]\ncontrollers: {lqr: {}}\n', 'controllers.lqr'),
    ('scenarios: [nominal]\nseeds: [1]\ncontrollers: {pid: {grid: {z.omegaa: [1]}}}\n',
     'controllers.pid.grid.z.omegaa'),
    ('scenarios: [nominal]\nseeds: [1]\ncontrollers: {pid: {grid: {z.kp: [1, a]}}}\n', 'controllers.pid.grid.z.kp[1]'),
    ('scenarios: [nominal]\nseeds: [1]\ncontrollers: {pid: {}}\nperturbations: {draws: 2}\n', 'perturbations'),
    ('scenarios: [nominal]\nseeds: [1]\ncontrollers: {pid: {}}\nplant_profile: {added_mass_band: 1.5}\n',
     'plant_profile'),
    ('scenarios: [nominal]\nseeds: [1]\ncontrollers: {pid: {}}\nplant_profile: nowhere\n', 'plant_profile'),
    ('scenarios: [nominal]\nseeds: [1]\ncontrollers: {pid: {points: [{z.kp: x}]}}\n',
     'controllers.pid.points[0].z.kp[0]'),
    ('scenarios: [nominal]\nseeds: [1]\ncontrollers: {pid: {}}\nobjective: {metric: speed}\n', 'objective.metric'),
    ('scenarios: [nominal]\nseeds: [1]\ncontrollers: {pid: {}}\nobjective: {weights: {speed: 1}}\n',
     'objective.weights.speed'),
    ('scenarios: [nominal]\nseeds: [1]\ncontrollers: {pid: {}}\nduration: -2\n', 'duration'),
    ('seeds: [1]\ncontrollers: {pid: {}}\n', 'scenarios'),
])
def test_a_malformed_campaign_file_fails_at_once_with_one_line_naming_the_key(tmp_path, text, key):
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(SystemExit) as exc:
        campaign_cli.main([str(path), '--out', str(tmp_path / 'out')])
    msg = str(exc.value.code)
    assert msg.startswith(f'campaign: error: {path}: {key}:') and '\n' not in msg
    assert not (tmp_path / 'out').exists()


def test_example_campaign_file_is_valid():
    cfg = load_campaign('example')
    assert len(expand(cfg)) == 20


def test_resume_keeps_complete_rows_drops_a_torn_one_and_runs_the_rest(local, tmp_path):
    out, full = local
    text = (out / 'cases.csv').read_text()
    lines = text.splitlines(keepends=True)
    # what a kill leaves: header, some rows in completion order, half a row
    (tmp_path / 'cases.csv').write_text(lines[0] + lines[7] + lines[2] + lines[5][:40])
    (tmp_path / 'campaign.json').write_text((out / 'campaign.json').read_text())
    res = campaign.run(CFG, tmp_path, 'local', workers=2, batch=4, progress=False)
    assert (res.resumed, res.ran) == (2, N - 2)
    assert (tmp_path / 'cases.csv').read_text() == text
    again = campaign.run(CFG, tmp_path, 'local', workers=2, progress=False)
    assert (again.resumed, again.ran) == (N, 0) and same_rows(again.rows, full.rows)


def test_an_output_directory_of_another_campaign_is_refused(local):
    out, _ = local
    other = dict(CFG, seeds=[1, 2, 3])
    with pytest.raises(ConfigError, match='another campaign'):
        CaseStore(out, fingerprint(other), len(expand(other)))


def test_progress_line_shows_rate_and_time_left():
    now = [100.0]
    buf = io.StringIO()
    bar = campaign.Progress(400, done=100, stream=buf, clock=lambda: now[0])
    assert bar.line().endswith('100/400 cases  - cases/s  ETA -')
    now[0] += 10.0
    bar.update(50)  # 50 cases of this run in 10 s: 5 cases/s, 250 left
    assert buf.getvalue().endswith('150/400 cases  5 cases/s  ETA 0:00:50')
    now[0] += 50.0
    bar.update(250)
    assert buf.getvalue().endswith('400/400 cases  5 cases/s  ETA 0:00:00\n')


def test_campaign_file_round_trips_through_yaml(tmp_path):
    path = tmp_path / 'c.yaml'
    path.write_text(yaml.safe_dump(CFG))
    assert fingerprint(load_campaign(path)) == fingerprint(CFG)
