"""Bad configuration files on the real executables: each case runs the
entry point as a process and asserts a non-zero exit, exactly one line on stderr naming the
file (and the problem), and no traceback."""
from __future__ import annotations

import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import pytest
import yaml
from harness import ROOT, ros_env

DOMAIN = 95
VALID_VEHICLE = yaml.safe_load((ROOT / 'config' / 'vehicles' / 'leonard.yaml').read_text())
FILES = {
    'broken.yaml': 'mass: [1,\n',
    'empty.yaml': '',
    'list.yaml': '- 1\n- 2\n',
    'no_inertia.yaml': 'name: x\nmass: 10.0\nvolume: 0.01\n',
    'neg_mass.yaml': yaml.safe_dump({**VALID_VEHICLE, 'mass': -1.0}),
    'bad_ref.yaml': 'vehicle: leonard\nduration: 5\nreference: 3\n',
    'no_ref.yaml': 'vehicle: leonard\nduration: 5\n',
    'typo_key.yaml': 'vehicle: leonard\nduration: 5\nreference: {}\nduraton: 3\n',
    'no_vehicle.yaml': 'vehicle: nosuchvehicle\nduration: 5\nreference: {}\n',
    'bad_thruster.yaml': 'vehicle: leonard\nduration: 5\nreference: {}\nfailed_thrusters: [9]\n',
    'params_no_ros.yaml': 'controller:\n  gains: 1\n',
    'params_rule.yaml': 'controller:\n  ros__parameters:\n    z.k_min: 100.0\n    z.k_max: 1.0\n',
    'params_range.yaml': '/**:\n  ros__parameters:\n    observer_bandwidth: -1.0\n',
    'params_mixed.yaml': 'controller:\n  ros__parameters:\n    wrench_limit: [1.0, a, 3]\n',
    'a_file': 'not a directory\n',
    'garbage_bag/x.mcap': 'not an mcap file at all',
}

# (id, argv after `python -m`, the text the one line must contain: {d} = the files directory)
NODE = 'auv_control.nodes.'
SIM = 'auv_sim.nodes.'
CASES = [
    ('controller vehicle: broken YAML', [NODE + 'controller', '--ros-args', '-p', 'vehicle:={d}/broken.yaml'],
     '{d}/broken.yaml: vehicle preset is not valid YAML'),
    ('controller vehicle: missing', [NODE + 'controller', '--ros-args', '-p', 'vehicle:={d}/missing.yaml'],
     '{d}/missing.yaml: vehicle preset not found'),
    ('controller vehicle: unknown name', [NODE + 'controller', '--ros-args', '-p', 'vehicle:=nosuchvehicle'],
     'nosuchvehicle.yaml: vehicle preset not found'),
    ('controller vehicle: empty', [NODE + 'controller', '--ros-args', '-p', 'vehicle:={d}/empty.yaml'],
     '{d}/empty.yaml: a vehicle preset must be a mapping'),
    ('controller vehicle: key missing', [NODE + 'controller', '--ros-args', '-p', 'vehicle:={d}/no_inertia.yaml'],
     "{d}/no_inertia.yaml: missing key 'inertia'"),
    ('allocator vehicle: negative mass', [NODE + 'allocator', '--ros-args', '-p', 'vehicle:={d}/neg_mass.yaml'],
     "{d}/neg_mass.yaml: key 'mass' must be > 0"),
    ('controller params file: missing', [NODE + 'controller', '--ros-args', '--params-file', '{d}/missing.yaml'],
     '{d}/missing.yaml: params file not found'),
    ('controller params file: broken YAML', [NODE + 'controller', '--ros-args', '--params-file',
                                             '{d}/broken.yaml'], '{d}/broken.yaml: params file is not valid YAML'),
    ('controller params file: a list', [NODE + 'controller', '--ros-args', '--params-file', '{d}/list.yaml'],
     '{d}/list.yaml: params file: the top level must be'),
    ('controller params file: no ros__parameters', [NODE + 'controller', '--ros-args', '--params-file',
                                                    '{d}/params_no_ros.yaml'], "{d}/params_no_ros.yaml: params file"),
    ('controller params file: mixed list', [NODE + 'controller', '--ros-args', '--params-file',
                                            '{d}/params_mixed.yaml'], 'wrench_limit'),
    ('controller params file: k_min > k_max', [NODE + 'controller', '--ros-args', '--params-file',
                                               '{d}/params_rule.yaml'],
     'exceeds k_max=1.0 (parameters from {d}/params_rule.yaml'),
    ('controller params file: out of range', [NODE + 'controller', '--ros-args', '--params-file',
                                              '{d}/params_range.yaml'], 'observer_bandwidth'),
    ('simulator scenario: broken YAML', [SIM + 'simulator', '--ros-args', '-p', 'scenario:={d}/broken.yaml'],
     '{d}/broken.yaml: scenario is not valid YAML'),
    ('simulator scenario: bad reference', [SIM + 'simulator', '--ros-args', '-p', 'scenario:={d}/bad_ref.yaml'],
     '{d}/bad_ref.yaml: reference'),
    ('simulator scenario: unknown key', [SIM + 'simulator', '--ros-args', '-p', 'scenario:={d}/typo_key.yaml'],
     "{d}/typo_key.yaml: unknown key(s) ['duraton']"),
    ('simulator scenario: unknown vehicle', [SIM + 'simulator', '--ros-args', '-p', 'scenario:={d}/no_vehicle.yaml'],
     'nosuchvehicle.yaml: vehicle preset not found'),
    ('simulator scenario: failed thruster 9', [SIM + 'simulator', '--ros-args', '-p',
                                               'scenario:={d}/bad_thruster.yaml'],
     '{d}/bad_thruster.yaml: failed_thrusters'),
    ('simulator params file: missing', [SIM + 'simulator', '--ros-args', '--params-file', '{d}/missing.yaml'],
     '{d}/missing.yaml: params file not found'),
    ('trajectory scenario: missing', [NODE + 'trajectory', '--ros-args', '-p', 'scenario:={d}/missing.yaml'],
     '{d}/missing.yaml: scenario not found'),
    ('trajectory scenario: no reference', [NODE + 'trajectory', '--ros-args', '-p', 'scenario:={d}/no_ref.yaml'],
     "{d}/no_ref.yaml: missing key 'reference'"),
    ('disturbance scenario: broken YAML', [SIM + 'disturbance', '--ros-args', '-p', 'scenario:={d}/broken.yaml'],
     '{d}/broken.yaml: scenario is not valid YAML'),
    ('allocator params file: missing', [NODE + 'allocator', '--ros-args', '--params-file', '{d}/missing.yaml'],
     '{d}/missing.yaml: params file not found'),
    ('allocator failed_thrusters [9]', [NODE + 'allocator', '--ros-args', '-p', 'failed_thrusters:=[9]'],
     'failed_thrusters[0]=9 is outside its range [-1, 5]'),
    ('recorder output under a file', [NODE + 'recorder', '--ros-args', '-p', 'output:={d}/a_file/bag'],
     "'output'='{d}/a_file/bag': cannot create the bag"),
    ('recorder output exists', [NODE + 'recorder', '--ros-args', '-p', 'output:={d}'],
     "'output'='{d}' exists already"),
    ('recorder params file: broken', [NODE + 'recorder', '--ros-args', '--params-file', '{d}/broken.yaml'],
     '{d}/broken.yaml: params file is not valid YAML'),
    ('bringup scenario: bad reference', ['auv_sim.cli.bringup', '--scenario', '{d}/bad_ref.yaml'],
     '{d}/bad_ref.yaml: reference'),
    ('bringup scenario: unknown vehicle', ['auv_sim.cli.bringup', '--scenario', '{d}/no_vehicle.yaml'],
     'nosuchvehicle.yaml: vehicle preset not found'),
    ('bringup vehicle: broken YAML', ['auv_sim.cli.bringup', '--vehicle', '{d}/broken.yaml'],
     '{d}/broken.yaml: vehicle preset is not valid YAML'),
    ('bringup params file: missing', ['auv_sim.cli.bringup', '--params-file', '{d}/missing.yaml'],
     '{d}/missing.yaml: params file not found'),
    ('bringup scenario: failed thruster 9', ['auv_sim.cli.bringup', '--scenario', '{d}/bad_thruster.yaml'],
     '{d}/bad_thruster.yaml: failed_thrusters'),
    ('closed_loop vehicle: broken YAML', ['auv_sim.cli.closed_loop', '--vehicle', '{d}/broken.yaml',
                                          '--out', '{d}/out'], '{d}/broken.yaml: vehicle preset is not valid YAML'),
    ('analyze: missing bag', ['auv_control.cli.analyze', '{d}/nobag', '--out', '{d}/out'], '{d}/nobag'),
    ('analyze: garbage mcap', ['auv_control.cli.analyze', '{d}/garbage_bag', '--out', '{d}/out'],
     '{d}/garbage_bag'),
]


@pytest.fixture(scope='module')
def results(tmp_path_factory):
    """Run every case (4 at a time) once; id -> (argv, expected line, CompletedProcess)."""
    d = tmp_path_factory.mktemp('bad_files')
    for name, text in FILES.items():
        (d / name).parent.mkdir(parents=True, exist_ok=True)
        (d / name).write_text(text)
    env = ros_env(DOMAIN)

    def run(case):
        cid, argv, expect = case
        argv = [a.format(d=d) for a in argv]
        try:
            proc = subprocess.run([sys.executable, '-m', *argv], env=env, cwd=ROOT, capture_output=True,
                                  text=True, timeout=30)
        except subprocess.TimeoutExpired as err:  # it started instead of failing
            proc = subprocess.CompletedProcess(err.cmd, 0, str(err.stdout), f'timed out: {err.stderr}')
        return cid, (argv, expect.format(d=d), proc)

    with ThreadPoolExecutor(max_workers=4) as pool:
        out = dict(pool.map(run, CASES))
    yield out
    print('\n| entry point and bad input | exit | stderr (one line) |\n|---|---|---|')
    for cid, (_argv, _expect, proc) in out.items():
        line = proc.stderr.strip().replace(str(d), '<tmp>')
        print(f'| {cid} | {proc.returncode} | `{line[:150]}` |')


@pytest.mark.parametrize('cid', [c[0] for c in CASES])
def test_a_bad_file_fails_in_one_line_naming_it(results, cid):
    argv, expect, proc = results[cid]
    err = proc.stderr.strip()
    assert proc.returncode != 0, (argv, proc.stdout, err)
    assert 'Traceback' not in proc.stderr + proc.stdout, err
    assert len(err.splitlines()) == 1, err
    assert expect in err, (expect, err)
