"""The experiment's seed sets never meet: the shipped file is disjoint, an overlapping file is
refused, and a run whose seeds leave their set is refused with the set they belong to (the
Monte Carlo and the paper job here; the tuner in test_tuning)."""
from __future__ import annotations

import pytest

from auv_control.errors import ConfigError
from auv_sim.experiment.seeds import SET_NAMES, check_seeds, load_seed_sets, seed_sets_from

GOOD = {'tuning_train': [10, 13], 'tuning_held_out': [20, 29], 'evaluation': [1, 9], 'screening': [30, 40]}


def test_shipped_sets_are_disjoint() -> None:
    sets = load_seed_sets()
    seen: dict[int, str] = {}
    for name in SET_NAMES:
        for s in sets.seeds(name):
            assert s not in seen, f'seed {s} is in {seen[s]} and {name}'
            seen[s] = name


@pytest.mark.parametrize('a, b', [('tuning_train', 'evaluation'), ('tuning_held_out', 'tuning_train'),
                                  ('screening', 'evaluation')])
def test_overlapping_sets_are_refused(a: str, b: str) -> None:
    data = dict(GOOD)
    data[a] = [GOOD[b][1], GOOD[b][1]]  # the last seed of b, alone
    with pytest.raises(ConfigError, match=f'share seeds {GOOD[b][1]}-{GOOD[b][1]}'):
        seed_sets_from(data, 'x.yaml')


@pytest.mark.parametrize('bad', [{'evaluation': [5, 1]}, {'evaluation': [1.0, 9]}, {'evaluation': 3},
                                 {'extra': [50, 60]}])
def test_malformed_files_are_refused(bad: dict) -> None:
    with pytest.raises(ConfigError, match='x.yaml'):
        seed_sets_from({**GOOD, **bad}, 'x.yaml')


def test_missing_set_is_refused() -> None:
    data = dict(GOOD)
    del data['screening']
    with pytest.raises(ConfigError, match='missing: screening'):
        seed_sets_from(data, 'x.yaml')


def test_check_seeds_names_the_set_a_stray_seed_belongs_to() -> None:
    sets = seed_sets_from(GOOD, 'x.yaml')
    check_seeds(range(1, 10), 'evaluation', sets)
    with pytest.raises(ConfigError, match=r'seeds 11 are outside the evaluation set \[1, 9\].*tuning_train'):
        check_seeds([3, 11], 'evaluation', sets, what='Monte Carlo')
    with pytest.raises(ConfigError, match='no seed set'):
        check_seeds([1], 'training', sets)


def test_the_monte_carlo_seeds_stay_in_the_evaluation_set():
    from auv_sim.experiment.montecarlo import MC_SCENARIOS, mc_cases, mc_seeds
    from auv_sim.scenario import load_scenario
    hi = load_seed_sets().ranges['evaluation'][1]
    first = {s: load_scenario(s).seed for s in MC_SCENARIOS}
    most = hi - max(first.values()) + 1  # the largest count whose last seed is still an evaluation seed
    seeds = mc_seeds(most)
    assert {s: (v[0], v[-1]) for s, v in seeds.items()} == {s: (f, f + most - 1) for s, f in first.items()}
    check_seeds([x for v in seeds.values() for x in v], 'evaluation')
    with pytest.raises(ConfigError, match=rf'Monte Carlo of .* with {most + 1} seeds: seeds {hi + 1} .*evaluation'):
        mc_cases(most + 1, 'pool')


def test_the_paper_job_refuses_a_monte_carlo_that_leaves_the_evaluation_set(tmp_path, capsys):
    from auv_sim.cli import paper
    assert paper.main(['--out', str(tmp_path / 'p'), '--mc-seeds', '5000']) == 2
    assert 'outside the evaluation set' in capsys.readouterr().err and not (tmp_path / 'p').exists()
