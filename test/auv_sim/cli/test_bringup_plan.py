"""bringup's plan: one run length for every node."""
import pytest

from auv_sim.cli import bringup


def _duration(args: list[str]) -> float:
    i = max(j for j, a in enumerate(args) if a.startswith('duration:='))
    return float(args[i].split(':=')[1])


@pytest.mark.parametrize('argv, expected', [(['--scenario', 'pushes'], 60.0),
                                            (['--scenario', 'pushes', '--duration', '75'], 75.0),
                                            (['--scenario', 'nominal', '--duration', '0'], 0.0)])
def test_every_node_gets_the_same_run_length_after_its_params_files(argv, expected):
    from auv_sim.scenario import load_scenario
    if '--duration' not in argv:
        expected = load_scenario(argv[1]).duration
    plan = bringup.plan(bringup.parser().parse_args(argv))
    assert set(plan.ros_args) >= {'simulator', 'trajectory', 'controller', 'allocator'}
    assert ('disturbance' in plan.ros_args) == (argv[1] == 'pushes')
    for exe, args in plan.ros_args.items():
        if exe == 'recorder':
            continue
        assert _duration(args) == expected, exe
        files = [j for j, a in enumerate(args) if a == '--params-file']
        last = max(j for j, a in enumerate(args) if a.startswith('duration:='))
        assert all(j < last for j in files), f'{exe}: a params file after the run length would override it'


def test_plant_profile_goes_to_the_simulator_and_a_bad_one_fails_in_the_plan(tmp_path):
    from auv_control.errors import ConfigError
    plan = bringup.plan(bringup.parser().parse_args(['--scenario', 'nominal', '--plant-profile', 'pool']))
    assert 'plant_profile:=pool' in plan.ros_args['simulator']
    assert not any(a.startswith('plant_profile:=') for a in bringup.plan(
        bringup.parser().parse_args(['--scenario', 'nominal'])).ros_args['simulator'])  # the scenario's
    with pytest.raises(ConfigError, match='plant profile not found'):
        bringup.plan(bringup.parser().parse_args(['--scenario', 'nominal', '--plant-profile', 'no_such']))
    f = tmp_path / 'tank.yaml'
    f.write_text('name: tank\ndeadband: 0.05\n')
    plan = bringup.plan(bringup.parser().parse_args(['--scenario', 'nominal', '--plant-profile', str(f)]))
    assert f'plant_profile:={f.resolve()}' in plan.ros_args['simulator']


@pytest.mark.parametrize('argv, expected', [([], None), (['--mode', 'realtime'], 50),
                                            (['--mode', 'realtime', '--rt-priority', '7'], 7),
                                            (['--mode', 'realtime', '--rt-priority', '0'], None),
                                            (['--rt-priority', '7'], None)])
def test_realtime_mode_puts_the_sensor_to_thrust_chain_alone_on_sched_fifo(argv, expected):
    plan = bringup.plan(bringup.parser().parse_args(['--scenario', 'pushes', *argv]))
    for exe, args in plan.ros_args.items():
        got = [int(a.split(':=')[1]) for a in args if a.startswith('thread_priority:=')]
        chain = exe in ('simulator', 'controller', 'allocator')
        assert got == ([expected] if chain and expected is not None else []), exe


@pytest.mark.parametrize('value', ['-1', '100', 'high'])
def test_an_rt_priority_outside_0_99_is_refused(value, capsys):
    with pytest.raises(SystemExit):
        bringup.parser().parse_args(['--rt-priority', value])
    assert '--rt-priority' in capsys.readouterr().err
