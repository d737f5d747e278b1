"""The parameter schemas: every node's numbers have a finite range, the
cross-field rules hold after every accepted set, the order of the names in one set never
matters, a rejected set changes nothing, and config/params/ matches the schemas."""
import itertools
import math
from dataclasses import fields

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auv_control.config.node_params import ControllerNodeParams, TrajectoryParams
from auv_control.config.params import (
    ControllerParams,
    EstimatorParams,
    check_rules,
    gain_field_names,
    params_from_flat,
    params_to_flat,
)
from auv_control.config.schema import from_flat, to_flat
from auv_control.errors import ConfigError
from auv_sim.batch.loop import LoopConfig
from auv_sim.node_params import NODE_SCHEMAS, SimulatorParams, node_params, params_file_findings, thruster_limits
from auv_sim.plant.sensors import SensorNoise


@pytest.mark.parametrize('node', sorted(NODE_SCHEMAS))
def test_every_parameter_of_every_node_has_a_description_and_every_number_a_finite_range(node):
    table = node_params(node, n_thrusters=8)
    assert table
    for name, p in table.items():
        assert p.desc.strip(), name
        if p.kind in (int, float):
            assert p.lo is not None and p.hi is not None, name
            assert math.isfinite(p.lo) and math.isfinite(p.hi) and p.lo < p.hi, name
        assert p.check(p.default) == p.default, name  # every default passes its own range


def test_a_node_narrows_the_thruster_index_range_to_its_vehicle():
    assert node_params('thrust_allocator', n_thrusters=8)['failed_thrusters'].hi == 7
    assert node_params('simulator', n_thrusters=6)['fail_thruster'].hi == 5
    with pytest.raises(ConfigError, match='fail_thruster=6 is outside its range'):
        from_flat(SimulatorParams(), {'fail_thruster': 6}, limits=thruster_limits('simulator', 6))


def test_the_sensor_noise_defaults_are_written_once():
    """The simulator's noise.* parameters are SensorNoise's fields, the closed loop's too."""
    table = node_params('simulator')
    assert {n: table[f'noise.{n}'].default for n in ('pressure', 'attitude', 'gyro', 'accel')} == vars(SensorNoise())
    assert LoopConfig().noise == SensorNoise()


def test_the_estimator_knobs_have_one_name_in_the_node_and_the_closed_loop():
    table = node_params('controller')
    for f in fields(EstimatorParams):
        assert table[f.name].default == getattr(LoopConfig(), f.name)
    assert 'depth_rate_L' not in table and not hasattr(LoopConfig(), 'depth_rate_L')


@pytest.mark.parametrize('flat, match', [
    ({'period': 1}, None),  # an int for a float is a float
    ({'period': 'fast'}, 'period=.fast. must be a number'),
    ({'mode': 'batch'}, 'mode=.batch. is not one of lockstep, realtime'),
    ({'noise.pressure': -1.0}, r'noise.pressure=-1.0 is outside its range \[0, 10000\]'),
    ({'damping_scale': [1.0] * 5}, 'damping_scale=.* must have 6 entries'),
    ({'damping_scale': [1.0, 1.0, 0.0, 1.0, 1.0, 1.0]}, r'damping_scale\[2\]=0.0 is outside'),
    ({'wait_for': ['a', 3]}, r'wait_for\[1\]=3 must be a string'),
    ({'lockstep_disturbance': 1}, 'lockstep_disturbance=1 must be true or false'),
    ({'seed': 1.5}, 'seed=1.5 must be an integer'),
    ({'noise.sonar': 1.0}, "unknown parameter 'noise.sonar'"),
])
def test_simulator_values_are_checked_against_the_schema_naming_the_parameter(flat, match):
    if match is None:
        assert from_flat(SimulatorParams(), flat).period == 1.0
    else:
        with pytest.raises(ConfigError, match=match):
            from_flat(SimulatorParams(), flat)


def test_cross_field_rules_of_node_schemas_name_the_parameters():
    with pytest.raises(ConfigError, match='window=0.015 must be a positive multiple of period=0.01'):
        TrajectoryParams(window=0.015)
    with pytest.raises(ConfigError, match='depth_min=5.0 must be < depth_max=1.0'):
        from_flat(ControllerNodeParams(), {'depth_min': 5.0, 'depth_max': 1.0})
    with pytest.raises(ConfigError, match=r'psi.k_min=60.0 exceeds k_max=50.0'):
        from_flat(ControllerNodeParams(), {'psi.k_min': 60.0})


def test_node_schema_flat_names_round_trip():
    for node, make in NODE_SCHEMAS.items():
        base = make()
        assert from_flat(base, to_flat(base)) == base, node


@pytest.mark.parametrize('name', gain_field_names())
@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf, 1e9, -1e9])
def test_non_finite_or_out_of_range_gains_are_rejected_naming_the_parameter(name, bad):
    with pytest.raises(ConfigError, match=f'z.{name}'):
        params_from_flat({f'z.{name}': bad})


@pytest.mark.parametrize('value', [True, 'abc', None, [1.0]])
def test_a_non_number_for_a_gain_is_rejected(value):
    with pytest.raises(ConfigError, match='z.k_min'):
        params_from_flat({'z.k_min': value})


@pytest.mark.parametrize('flat, match', [
    ({'z.k_min': 60.0}, 'exceeds k_max'),
    ({'z.k_max': 0.1}, 'exceeds k_max'),
    ({'z.k1_init': 0.1}, r'k1_init=0.1 is outside \[k_min=0.2'),
    ({'z.k1_init': 60.0}, 'k1_init=60.0 is outside'),
    ({'psi.mu': -0.01}, 'psi.mu'),
    ({'z.eps': 0.0}, 'z.eps'),
    ({'z.beta': 0.0}, 'z.beta'),
    ({'z.mu1': 0.0}, 'z.mu1'),
    ({'z.k_max': 0.0}, 'z.k_max'),
    ({'wrench_limit': [1.0] * 5}, 'wrench_limit'),
    ({'wrench_limit': [1.0, 1.0, 1.0, 1.0, 1.0, math.nan]}, 'wrench_limit'),
    ({'wrench_limit': ['a'] * 6}, 'wrench_limit'),
    ({'controller_type': 'lqr'}, 'controller_type'),
    ({'axes': []}, 'axes'),
    ({'axes': ['z', 'q']}, 'axes'),
])
def test_rule_breaking_sets_are_rejected_with_a_reason(flat, match):
    with pytest.raises(ConfigError, match=match):
        params_from_flat(flat)


def test_a_rejected_set_leaves_the_base_unchanged():
    base = ControllerParams()
    before = params_to_flat(base)
    with pytest.raises(ConfigError):
        params_from_flat({'z.k_max': 100.0, 'z.k_min': 60.0, 'psi.mu': -1.0}, base=base)
    assert params_to_flat(base) == before  # frozen: nothing half-applied


def test_a_multi_parameter_set_is_checked_on_the_merged_values_in_any_order():
    """Raising k_min above the old k_max is fine together with a new k_max, in any order."""
    base = ControllerParams()
    changes = {'z.k_max': 100.0, 'z.k_min': 60.0, 'z.k1_init': 70.0}
    results = [params_from_flat(dict(order), base=base) for order in itertools.permutations(changes.items())]
    assert all(r == results[0] for r in results)
    p = params_from_flat(changes, base=base)
    assert (p.gains[2].k_min, p.gains[2].k_max, p.gains[2].k1_init) == (60.0, 100.0, 70.0)


gain_values = st.floats(min_value=-10.0, max_value=200.0) | st.sampled_from([math.nan, math.inf, -math.inf])


@settings(max_examples=300, deadline=None)
@given(sets=st.lists(st.dictionaries(st.sampled_from(['z.k_min', 'z.k_max', 'z.k1_init', 'z.mu', 'z.eps',
                                                        'z.beta', 'psi.k_min', 'psi.k_max']),
                                     gain_values, min_size=1, max_size=4), min_size=1, max_size=8),
       data=st.data())
def test_random_set_sequences_keep_every_rule_and_order_does_not_matter(sets, data):
    current = ControllerParams()
    for changes in sets:
        order = data.draw(st.permutations(list(changes.items())))
        try:
            a = params_from_flat(changes, base=current)
        except ConfigError:
            with pytest.raises(ConfigError):
                params_from_flat(dict(order), base=current)
            continue  # rejected: current stays as it was
        assert params_from_flat(dict(order), base=current) == a
        current = a
        for g in current.gains:
            check_rules(g)
            assert g.k_min <= g.k1_init <= g.k_max
            assert g.mu >= 0 and g.eps > 0 and g.beta > 0
            assert all(math.isfinite(getattr(g, n)) for n in gain_field_names())


def test_the_shipped_params_files_match_the_schemas():
    from auv_control.config.paths import config_dir
    files = sorted((config_dir() / 'params').glob('*.yaml'))
    assert len(files) >= 8
    findings = {f.name: params_file_findings(f.read_text()) for f in files}
    assert not any(findings.values()), findings


GOOD = """/**/simulator:
  ros__parameters:
    # 20 ms: a slower sensor (why)
    period: 0.02
    substeps: 4  # finer RK4 steps
    mode: lockstep
    noise:
      gyro: 0.002
"""


def test_the_params_file_check_accepts_commented_changes_and_defaults():
    assert params_file_findings(GOOD) == []


@pytest.mark.parametrize('edit, finding', [
    (('    # 20 ms: a slower sensor (why)\n', ''), 'line 3: simulator period=0.02 differs from the default 0.01'),
    (('substeps: 4  # finer RK4 steps', 'substeps: 4'), 'simulator substeps=4 differs from the default 2 without'),
    (('      gyro: 0.002', '      gyro: 0.004'), 'line 8: simulator noise.gyro=0.004 differs'),
    (('      gyro: 0.002', '      sonar: 1.0'), 'line 8: simulator noise.sonar: unknown parameter'),
    (('    mode: lockstep', '    levant_L: 5.0'), 'simulator levant_L: unknown parameter'),
    (('    mode: lockstep', '    mode: batch  # why'), "mode='batch' is not one of"),
    (('    period: 0.02', '    period: 1'), 'period=1: write a float'),
    (('/**/simulator:', '/**/simulater:'), "unknown node '/**/simulater'"),
])
def test_the_params_file_check_finds_an_undocumented_change_or_an_unknown_key(edit, finding):
    text = GOOD.replace(*edit)
    assert text != GOOD
    found = params_file_findings(text)
    assert len(found) == 1 and finding in found[0], found


def test_the_parameter_reference_in_the_docs_is_the_schemas():
    from pathlib import Path

    from auv_sim.node_params import markdown_tables
    doc = (Path(__file__).resolve().parents[3] / 'docs' / 'interfaces.md').read_text()
    begin = '<!-- parameters: generated by python -m auv_sim.node_params -->\n'
    shown = doc[doc.index(begin) + len(begin):doc.index('<!-- end parameters -->')]
    assert shown.strip() == markdown_tables().strip(), 'regenerate with python -m auv_sim.node_params'


def test_names_a_node_does_not_declare_in_its_own_params_file_entry_are_found(tmp_path):
    from auv_control.nodes.common import unknown_file_params
    f = tmp_path / 'p.yaml'
    f.write_text('/**/controller:\n  ros__parameters:\n    levant_l: 3.0\n    period: 0.01\n    z:\n'
                 '      mu: 0.01\n      muu: 1.0\n/**:\n  ros__parameters:\n    foo: 1\n'
                 'ns:\n  controller:\n    ros__parameters:\n      bar: 2\n')
    declared = set(node_params('controller'))
    assert unknown_file_params(str(f), 'controller', declared) == ['levant_l', 'z.muu', 'bar']
    assert unknown_file_params(str(f), 'simulator', set(node_params('simulator'))) == []  # /** is for all
