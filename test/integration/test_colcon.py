"""`colcon build` of the package in a scratch workspace, and the installed package at work.

The package (tracked and untracked, non-ignored files of this checkout) is copied to
tmp/ws/src/auv_control and built with the venv's colcon against the venv as underlay, with
this checkout's numba cache but for the node path's kernels, as in a
clone where `./dev` has compiled and a kernel of the nodes was edited since. The build
carries the cache into the install and compiles what it lacks there (setup.py): the only test
of both, and the first run after it compiles nothing.
The installed executables then run with the environment colcon's setup scripts would
give them (install prefix on AMENT_PREFIX_PATH, its site-packages on PYTHONPATH), from a
directory outside the source tree, so that only the install can be what they use.
"""
from __future__ import annotations

import importlib.util
import os
import py_compile
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from auv_control.runtime.kernel_cache import copy_kernel_cache

ROOT = Path(__file__).resolve().parents[2]
PKG = 'auv_control'
VENV = Path(sys.prefix)
EXECUTABLES = ('simulator', 'trajectory', 'disturbance', 'controller', 'allocator', 'recorder', 'bringup', 'analyze')
LAUNCH_FILE = ROOT / 'launch' / 'suite.launch.py'
IGNORED = shutil.ignore_patterns('.git', '.venv', 'build', 'install', 'log', '__pycache__', '*.egg-info',
                                 '.pytest_cache', '.hypothesis', 'out')


def _copy_package(dst: Path) -> None:
    """The checkout's tracked and untracked non-ignored files (plain copy without git)."""
    try:
        listed = subprocess.run(['git', 'ls-files', '-co', '--exclude-standard', '-z'], cwd=ROOT,
                                capture_output=True, check=True).stdout.decode().split('\0')
    except (OSError, subprocess.CalledProcessError):
        shutil.copytree(ROOT, dst, ignore=IGNORED)
        return
    for rel in filter(None, listed):
        src = ROOT / rel
        if src.is_file():  # tracked but deleted in the working tree: skip
            (dst / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst / rel)


def _build_env(tmp: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith('COLCON_') and k != 'PYTHONPATH'}
    env.update(AMENT_PREFIX_PATH=str(VENV), PATH=f'{VENV / "bin"}{os.pathsep}{env.get("PATH", "")}',
               COLCON_HOME=str(tmp / 'colcon_home'), PYTHONDONTWRITEBYTECODE='1')
    return env


def _run(cmd, timeout: float = 120, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, **kw)


@pytest.fixture(scope='module')
def built(tmp_path_factory):
    """(tmp, workspace, install prefix, environment of the installed package)."""
    if importlib.util.find_spec('colcon_core') is None:
        pytest.fail(f'colcon is not installed in {VENV}: pip install -r requirements.txt')
    tmp = tmp_path_factory.mktemp('colcon')
    ws = tmp / 'ws'
    _copy_package(ws / 'src' / PKG)
    # this checkout's cache but for the node twins (`auv_control.runtime.jit.node_twin`, cached as
    # `<name>__node`): what `./dev test`'s warm-up compiled, the batch core among it
    cached = copy_kernel_cache(ROOT, ws / 'src' / PKG, keep=lambda name: '__node' not in name)
    env = _build_env(tmp)
    listed = _run([sys.executable, '-m', 'colcon', 'list', '--base-paths', 'src'], cwd=ws, env=env)
    assert listed.returncode == 0, listed.stderr
    build = _run([sys.executable, '-m', 'colcon', 'build', '--base-paths', 'src'], cwd=ws, env=env, timeout=1800)
    assert build.returncode == 0, f'colcon build failed:\n{build.stdout[-4000:]}\n{build.stderr[-4000:]}'
    prefix = ws / 'install' / PKG
    # the PYTHONPATH entry colcon's setup scripts prepend (from the package's hook)
    hook = (prefix / 'share' / PKG / 'hook' / 'pythonpath.dsv').read_text().strip()
    kind, var, rel = hook.split(';')
    assert (kind, var) == ('prepend-non-duplicate', 'PYTHONPATH'), hook
    site = prefix / rel
    assert site.is_dir() and site.match('lib/python3.*/site-packages'), site
    run_env = dict(env, AMENT_PREFIX_PATH=f'{prefix}{os.pathsep}{VENV}', PYTHONPATH=str(site))
    log = build.stdout + build.stderr
    return {'tmp': tmp, 'ws': ws, 'prefix': prefix, 'site': site, 'env': run_env, 'list': listed.stdout,
            'cached': cached, 'log': log}


def test_colcon_sees_an_ament_python_package(built):
    rows = [line.split() for line in built['list'].splitlines()]
    assert [PKG, 'src/auv_control', '(ros.ament_python)'] in rows, built['list']


def test_install_layout(built):
    prefix = built['prefix']
    lib = prefix / 'lib' / PKG
    for exe in EXECUTABLES:
        assert (lib / exe).is_file() and os.access(lib / exe, os.X_OK), f'missing executable lib/{PKG}/{exe}'
    share = prefix / 'share'
    assert (share / 'ament_index' / 'resource_index' / 'packages' / PKG).is_file()
    assert (share / PKG / 'package.xml').is_file()
    assert (share / PKG / 'config' / 'vehicles' / 'leonard.yaml').is_file()
    assert (share / PKG / 'config' / 'scenarios' / 'nominal.yaml').is_file()
    assert (share / PKG / 'launch' / 'suite.launch.py').is_file()
    # colcon's setup scripts put the prefix on AMENT_PREFIX_PATH (only for ros.* packages)
    assert (share / PKG / 'hook' / 'ament_prefix_path.dsv').is_file()
    assert (built['site'] / PKG / '__init__.py').is_file() and (built['site'] / 'auv_sim' / '__init__.py').is_file()


PROBE = """
import auv_control, auv_sim
from ament_index_python.packages import get_package_share_directory
print(auv_control.__file__)
print(auv_sim.__file__)
print(get_package_share_directory('auv_control'))
"""


def test_installed_package_is_what_runs(built):
    out = _run([sys.executable, '-c', PROBE], cwd=built['tmp'], env=built['env'])
    assert out.returncode == 0, out.stderr
    ctl, sim, share = out.stdout.split()
    assert Path(ctl).is_relative_to(built['site']), ctl
    assert Path(sim).is_relative_to(built['site']), sim
    assert Path(share) == built['prefix'] / 'share' / PKG


def test_installed_controller_fails_cleanly_on_unknown_preset(built):
    exe = built['prefix'] / 'lib' / PKG / 'controller'
    out = _run([str(exe), '--ros-args', '-p', 'vehicle:=no_such'], cwd=built['tmp'], env=built['env'])
    assert out.returncode == 2, (out.stdout, out.stderr)
    lines = [line for line in (out.stdout + out.stderr).splitlines() if line.strip()]
    assert len(lines) == 1 and 'no_such' in lines[0], lines
    assert 'Traceback' not in out.stderr


def test_the_build_carries_the_trees_kernel_cache_and_compiles_the_rest(built):
    site = built['site']
    assert built['cached'] > 0 and f'carried {built["cached"]} numba cache file(s) of the source tree into' \
        in built['log'], built['log'][-3000:]
    carried = {f.relative_to(site) for f in site.rglob('__pycache__/*.nb[ic]') if '__node' not in f.name}
    assert len(carried) >= built['cached']
    # the node path was not in the tree's cache: the build compiled it into the install; the
    # allocation (no node twin: the batch core calls it too) was, and the build compiled none of it
    assert re.search(r'warmup:   controller step \(estimation, then the law\): [1-9]\d* kernel\(s\) compiled',
                     built['log']), built['log'][-3000:]
    assert not re.search(r'warmup:   allocation: \d+ kernel\(s\) compiled', built['log']), built['log'][-3000:]
    assert any('__node' in f.name for f in site.rglob('__pycache__/*.nbi')), 'no node twin compiled into the install'


def test_first_run_after_the_build_compiles_nothing_and_logs_no_error(built):
    """`colcon build` carried the tree's kernels and compiled the node path into the install: a
    lockstep run of the installed suite (one process per node, as `ros2 launch` starts them)
    loads them all, takes step 0 at once and logs no ERROR and no failsafe."""
    from harness import domain
    logs = built['tmp'] / 'first_run'
    env = dict(built['env'], ROS_DOMAIN_ID=str(domain(68)), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    exe = built['prefix'] / 'lib' / PKG / 'bringup'
    out = _run([str(exe), '--scenario', 'nominal', '--duration', '1.0', '--log-dir', str(logs)], cwd=built['tmp'],
               env=env, timeout=600)
    text = out.stdout + out.stderr + ''.join(f.read_text() for f in sorted(logs.glob('*.log')))
    assert out.returncode == 0, text
    assert 'compiling numba kernels' not in text and 'numba kernel(s)' not in text, text
    assert '[ERROR]' not in text and 'FAILSAFE (' not in text and 'commanded 0' not in text, text  # failsafes
    assert 'Traceback' not in text, text


CONFIG_PROBE = """
import argparse
from auv_sim.cli.bringup import parser, plan
from auv_sim.scenario import load_scenario
from auv_control.model.vehicle import load_vehicle
load_vehicle('leonard')
sc = load_scenario('nominal')
print(sc.path)
print(plan(parser().parse_args(['--scenario', 'nominal'])).scenario_path)
"""


def test_installed_presets_and_scenarios_resolve(built):
    """Named presets and scenarios load from the install's share/auv_control/config."""
    share_cfg = built['prefix'] / 'share' / PKG / 'config'
    exe = built['prefix'] / 'lib' / PKG / 'controller'
    out = _run([str(exe), '--ros-args', '-p', 'vehicle:=no_such'], cwd=built['tmp'], env=built['env'])
    assert str(share_cfg / 'vehicles' / 'no_such.yaml') in out.stderr, out.stderr
    out = _run([sys.executable, '-c', CONFIG_PROBE], cwd=built['tmp'], env=built['env'])
    assert out.returncode == 0, out.stderr
    sc_path, plan_path = out.stdout.split()
    assert Path(sc_path) == Path(plan_path) == share_cfg / 'scenarios' / 'nominal.yaml'


# ---- launch/suite.launch.py (launch itself is not on PyPI) ----

def _load_launch_module(name: str = 'suite_launch'):
    spec = importlib.util.spec_from_file_location(name, LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    dont_write, sys.dont_write_bytecode = sys.dont_write_bytecode, True  # no launch/__pycache__
    try:
        spec.loader.exec_module(module)
    finally:
        sys.dont_write_bytecode = dont_write
    return module


def test_launch_file_compiles(tmp_path):
    py_compile.compile(str(LAUNCH_FILE), cfile=str(tmp_path / 'suite.pyc'), doraise=True)


def test_launch_file_starts_what_bringup_plans(monkeypatch):
    """With launch stubbed out: the launch file's nodes and ROS arguments are bringup's plan()."""
    from unittest import mock

    from auv_sim.cli.bringup import NODES, parser, plan
    for mod in ('launch', 'launch.actions', 'launch.event_handlers', 'launch.events', 'launch.substitutions',
                'launch_ros', 'launch_ros.actions'):
        monkeypatch.setitem(sys.modules, mod, mock.MagicMock())
    suite = _load_launch_module('suite_launch_stubbed')
    for values, argv in [({}, []),
                         ({'scenario': 'pushes', 'controller': 'pid', 'vehicle': 'bluerov2_heavy',
                           'record': '/tmp/bag', 'duration': '5', 'namespace': '/leonard'},
                          ['--scenario', 'pushes', '--controller', 'pid', '--vehicle', 'bluerov2_heavy',
                           '--record', '/tmp/bag', '--duration', '5', '--namespace', '/leonard'])]:
        expected = plan(parser().parse_args(argv)).ros_args
        specs = suite.node_specs(values)
        assert {exe: args for exe, _name, args in specs} == expected
        assert all(name == NODES[exe][1] for exe, name, _args in specs)
        assert specs[-1][0] == 'simulator'


def test_launch_description_generates():
    pytest.importorskip('launch')
    pytest.importorskip('launch_ros')
    from launch import LaunchDescription
    suite = _load_launch_module()
    ld = suite.generate_launch_description()
    assert isinstance(ld, LaunchDescription)
    names = {getattr(a, 'name', None) for a in ld.entities}
    assert {'scenario', 'controller', 'vehicle', 'record'} <= names
