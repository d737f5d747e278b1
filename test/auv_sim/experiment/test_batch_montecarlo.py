"""The Monte Carlo of the paper job (auv_sim.experiment.montecarlo, paper_mc): pairing of the laws on
each seed's plant, params files as gain sources, one case against the headless loop, and a
short end-to-end of the section (claims table first, figures)."""
import numpy as np
import pytest

from auv_control.errors import ConfigError
from auv_sim.batch.core import case_plant
from auv_sim.campaigns.campaign_task import _build
from auv_sim.experiment.montecarlo import LAWS, MC_SCENARIOS, gains_from_params_file, mc_cases, run_montecarlo
from auv_sim.plant.realism import draw_plant, load_profile


def test_both_laws_of_a_seed_run_the_same_plant_draw_and_seeds_differ():
    cases, seeds = mc_cases(3, 'pool')
    assert len(cases) == len(MC_SCENARIOS) * len(LAWS) * 3 and list(seeds) == list(MC_SCENARIOS)
    for sc in MC_SCENARIOS:
        mine = [c for c in cases if c['scenario'] == sc]
        batch, _, loop = _build(mine, 1.0)
        plant = {(c['controller'], c['seed']): case_plant(b, loop.plant_profile)
                 for c, b in zip(mine, batch, strict=True)}
        for s in seeds[sc]:
            assert np.array_equal(plant[('iagsta', s)].pv, plant[('agsta', s)].pv)
            assert np.array_equal(plant[('iagsta', s)].pv, draw_plant(batch[0].model, load_profile('pool'), s).pv)
        assert not np.array_equal(plant[('iagsta', seeds[sc][0])].pv, plant[('iagsta', seeds[sc][1])].pv)
        assert seeds[sc][0] == batch[0].seed  # seed index 0 is the scenario's own (the bag's)
    ideal, _ = mc_cases(1, 'ideal', scenarios=('nominal',))
    b, _, loop = _build(ideal, 1.0)
    assert np.array_equal(case_plant(b[0], loop.plant_profile).pv, b[0].model.pv)


def test_the_cases_of_one_task_must_name_one_plant_profile():
    from auv_sim.campaigns.campaign_task import run_task
    pool, _ = mc_cases(1, 'pool', scenarios=('nominal',))
    ideal, _ = mc_cases(1, 'ideal', scenarios=('nominal',))
    rows = run_task(pool[:1] + ideal[1:], 1.0)
    assert [r['status'] for r in rows] == ['error', 'error'] and 'one plant profile' in rows[0]['reason']


def _params_file(tmp_path, body):
    f = tmp_path / 'p.yaml'
    f.write_text('/**/controller:\n  ros__parameters:\n' + body)
    return f


def test_a_params_file_gives_the_gains_of_its_law_and_refuses_what_the_batch_cannot_run(tmp_path):
    g = gains_from_params_file(_params_file(tmp_path, '    controller_type: agsta\n    z:\n      k1_init: 2.0\n'),
                               'agsta')
    assert g['z.k1_init'] == 2.0 and g['psi.k1_init'] == 1.0 and g['controller_type'] == 'agsta'
    from auv_control.config.paths import config_dir
    assert gains_from_params_file(config_dir() / 'params' / 'controller_iagsta.yaml', 'iagsta')['z.mu'] == 0.01
    for body, law, match in (('    controller_type: agsta\n', 'iagsta', 'not .iagsta.'),
                             ('    z:\n      k1_innit: 2.0\n', 'iagsta', 'k1_innit'),
                             ('    observer_bandwidth: 3.0\n', 'iagsta', 'estimator'),
                             ('    z:\n      k_min: 5.0\n', 'iagsta', 'k1_init')):
        with pytest.raises(ConfigError, match=match):
            gains_from_params_file(_params_file(tmp_path, body), law)


def test_the_loop_result_error_is_tracking_error_on_every_row():
    from auv_control.control.law import tracking_error
    from auv_sim.batch.loop import LoopResult
    rng = np.random.default_rng(3)
    eta, eta_d = rng.uniform(-7, 7, (50, 6)), rng.uniform(-7, 7, (50, 6))
    z = np.zeros((50, 6))
    r = LoopResult(np.arange(50.0), eta, z, eta_d, z, z, z, z, z, z, z, z, z, z)
    assert np.array_equal(r.error, np.array([tracking_error(a, b) for a, b in zip(eta_d, eta, strict=True)]))


@pytest.mark.parametrize('method', ['fork', 'spawn'])
def test_a_monte_carlo_in_a_process_of_its_own_gives_the_rows_and_bands_of_one_run_here(method, monkeypatch):
    import json

    from auv_sim.experiment import montecarlo
    monkeypatch.setattr(montecarlo, '_start_method', lambda: method)
    kw = dict(n_seeds=2, profile='pool', duration=16.0, scenarios=('nominal', 'pushes'))  # a push at 15 s
    there = montecarlo.MonteCarloProcess(**kw, threads=1).result()
    here = run_montecarlo(**kw)
    assert json.dumps(there.rows) == json.dumps(here.rows) and there.seeds == here.seeds
    assert there.k1.keys() == here.k1.keys() and all(np.array_equal(there.k1[k], here.k1[k]) for k in here.k1)
    assert np.array_equal(there.t_gain, here.t_gain)


def test_a_monte_carlo_process_that_raises_raises_in_its_caller_with_the_traceback():
    from auv_sim.experiment.montecarlo import MonteCarloProcess
    with pytest.raises(RuntimeError, match='ConfigError: n_seeds must be an integer >= 1'):
        MonteCarloProcess(n_seeds=0).result()


@pytest.fixture(scope='module')
def short_mc():
    # 26 s: the push at 15 s is judged (10 s after it), the later ones are not
    return run_montecarlo(3, 'pool', duration=26.0)


def test_a_monte_carlo_row_is_the_headless_loop_on_that_seed_and_plant(short_mc):
    from auv_control.analysis.metrics import rmse
    from auv_control.config.params import params_from_flat
    from auv_control.model.vehicle import load_vehicle
    from auv_sim.batch.closed_loop import simulate
    from auv_sim.batch.loop import LoopConfig
    from auv_sim.scenario import load_scenario
    assert not short_mc.failed()
    sc = load_scenario('nominal')
    seed = short_mc.seeds['nominal'][1]
    v = load_vehicle(sc.vehicle)
    r = simulate(v, params_from_flat({**sc.controller, 'controller_type': 'agsta'}), sc.reference(),
                 LoopConfig(duration=26.0, seed=seed, initial_eta=tuple(sc.initial_eta),
                            plant_profile=load_profile('pool')),
                 plant=draw_plant(v, load_profile('pool'), seed))
    assert short_mc.metric('nominal', 'agsta', 'rmse_z')[1] == pytest.approx(rmse(r.error[:, 2]), rel=1e-12)
    k1 = short_mc.k1[('nominal', 'agsta')]
    assert k1.shape == (3, len(short_mc.t_gain), 2)
    assert np.array_equal(k1[1, :, 0], r.k1[::10, 2])


def test_the_section_opens_with_the_claims_and_draws_the_boxes_and_bands(short_mc, tmp_path):
    from auv_control.analysis.comparison import CLAIM_IDS
    from auv_control.analysis.statistics import VERDICTS
    from auv_sim.experiment.paper_mc import mc_claims, mc_figures, mc_section
    claims = mc_claims(short_mc)
    # nominal and parametric: settle, grow, 2 INT, 2 RMSE; the push claim (the push at 15 s is judged)
    assert [c.id for c in claims] == list(CLAIM_IDS)
    assert all(c.verdict in VERDICTS for c in claims)
    # 3 pairs: the smallest two-sided signed-rank p is 2 / 2^3 and the smallest one-sided 1 / 2^3
    assert all(c.verdict == 'inconclusive' for c in claims if c.spec.kind == 'metric')
    assert all(c.p_adj >= c.p for c in claims)  # Holm over the claims
    row = short_mc.rows[0]  # the paper's signals beside the campaign metrics
    assert {'rmse_hat_z', 'rmse_hat_psi', 'tau_mean_z', 'tau_mean_psi', 'samples'} <= set(row)
    assert row['tau_mean_z'] == pytest.approx(row['int_z'] / row['samples'])
    parts = mc_section(short_mc, defaults=short_mc, screening=tmp_path / 'absent.json')
    table = parts['claims']
    assert table[2].startswith("| claim | paper's effect (table, row) |") and '| verdict (defaults) |' in table[2]
    assert all(line.endswith('| not screened |') for line in table[4:4 + len(claims)])
    assert 'Table IV, scenario 1, depth: 2824 vs 17295 N, ratio 0.16, -84%' in table[4 + 2]
    assert any(line.startswith('* margin rmse_z: 0.002 m:') for line in table)  # the declared comparison
    detail = '\n'.join(parts['detail'])
    assert 'How much tuning matters (exploratory)' in detail and 'Holm p (this table)' in detail
    assert 'like with like' in detail and 'mean abs tau = INT / N' in detail
    paths = mc_figures(short_mc, tmp_path)
    assert {p.name for p in paths} == {f'box_{m}.png' for m in ('rmse', 'ise', 'iae', 'int', 'rms_above_1hz')} | {
        f'gains_{s}.png' for s in MC_SCENARIOS}
    assert all(p.stat().st_size > 10_000 for p in paths)


def test_the_paper_job_writes_the_monte_carlo_claims_first_and_its_wall_time(tmp_path):
    from auv_sim.cli import paper
    out = tmp_path / 'paper'
    (out / 'bags').mkdir(parents=True)
    assert paper.main(['--out', str(out), '--report-only', '--mc-seeds', '2', '--duration', '5',
                       '--plant-profile', 'pool']) == 0
    report = (out / 'report.md').read_text()
    first = report.split('\n## ')[1]
    assert first.startswith("The paper's claims over the seeds (Monte Carlo)") and 'plant profile `pool`' in first
    assert '* Monte Carlo' in report and (out / 'figures' / 'montecarlo' / 'box_rmse.png').is_file()
    assert (out / 'montecarlo' / 'cases.csv').read_text().count('\n') == 1 + 2 * 2 * 3
    assert paper.main(['--out', str(out), '--report-only', '--plant-profile', 'nowhere']) == 2


def test_with_tuned_files_the_paper_job_also_runs_the_defaults_and_says_how_much_tuning_matters(tmp_path,
                                                                                                monkeypatch):
    from auv_sim.cli import paper
    files = {}
    for law in LAWS:
        (tmp_path / law).mkdir()
        files[law] = _params_file(tmp_path / law, f'    controller_type: {law}\n    z:\n      omega: 1.0\n')
    monkeypatch.setattr(paper, 'tuned_files', lambda: files)
    out = tmp_path / 'paper'
    (out / 'bags').mkdir(parents=True)
    assert paper.main(['--out', str(out), '--report-only', '--mc-seeds', '2', '--duration', '3']) == 0
    report = (out / 'report.md').read_text()
    claims = report.split('\n## ')[1]
    assert 'gains: tuned (' in claims and '| verdict (defaults) |' in claims
    assert '### How much tuning matters' in report and '* Monte Carlo (tuned gains)' in report
    assert (out / 'montecarlo' / 'cases_defaults.csv').is_file()
    rows = (out / 'montecarlo' / 'cases.csv').read_text()
    assert '""z.omega"": 1.0' in rows or '"z.omega": 1.0' in rows


def test_a_first_paper_job_compiles_the_batch_core_while_its_node_suite_runs_execute(tmp_path, monkeypatch):
    """Uncached, the batch core's compile (a process of its own, holding the core's compile lock)
    starts before the first node-suite run and is waited for before the Monte Carlo; cached, none."""
    from auv_sim.batch import cache as batch_cache
    from auv_sim.cli import paper, paper_montecarlo
    events: list = []

    class Compile:
        def __init__(self, cmd, env):
            events.append(('compile', tuple(cmd[1:])))
            self.returncode = 0

        def wait(self):
            events.append(('waited',))
            return 0

    monkeypatch.setattr(paper.subprocess, 'Popen', Compile)
    monkeypatch.setattr(paper, '_run_one', lambda job, *a: events.append(('run', job[0])) or (job[1], job[2], 0, 0.0))
    monkeypatch.setattr(paper, 'write_report', lambda *a, core=None, **k: events.append(('report', core)) or 0)
    for cached in (False, True):
        events.clear()
        monkeypatch.setattr(batch_cache, 'is_cached', lambda d, cached=cached: cached)
        assert paper.main(['--out', str(tmp_path / str(cached)), '--mc-seeds', '2']) == 0
        runs = [('run', i) for i in range(len(paper.RUNS))]
        assert sorted(events[1:-1] if not cached else events[:-1]) == runs
        if cached:
            assert events[-1] == ('report', None) and not [e for e in events if e[0] == 'compile']
        else:
            assert events[0] == ('compile', ('-m', 'auv_sim.warmup', '--batch-core'))
            assert events[-1][0] == 'report' and isinstance(events[-1][1], Compile)  # waited for there
    walls: dict = {}  # the Monte Carlo waits for it first (here with no seeds to run)
    no_seeds = type('Args', (), {'mc_seeds': 0})()
    assert paper_montecarlo.monte_carlo(no_seeds, None, walls, Compile(['py'], {})) == (None, None)
    assert events[-1] == ('waited',)
    assert list(walls) == ['batch core compile, waited for after the runs and the bag analysis']
