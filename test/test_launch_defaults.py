"""launch/suite.launch.py shows bringup's defaults without importing bringup (which imports
the numba kernels): its DEFAULTS must stay equal to bringup's parser defaults."""
from __future__ import annotations

import ast
from pathlib import Path

from auv_sim.cli.bringup import parser

LAUNCH_FILE = Path(__file__).resolve().parents[1] / 'launch' / 'suite.launch.py'


def _literal(name: str):
    tree = ast.parse(LAUNCH_FILE.read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == name for t in node.targets):
            return ast.literal_eval(node.value)
    raise AssertionError(f'{name} not found in {LAUNCH_FILE}')


def test_launch_defaults_are_bringups():
    arguments, defaults = _literal('ARGUMENTS'), _literal('DEFAULTS')
    ap = parser()
    for key, (option, _help) in arguments.items():
        default = ap.get_default(option.lstrip('-').replace('-', '_'))
        assert defaults.get(key, '') == ('' if default is None else str(default)), key


def test_launch_file_imports_nothing_of_the_package_at_load():
    tree = ast.parse(LAUNCH_FILE.read_text())
    top = [n for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom))]
    modules = [n.module or '' for n in top if isinstance(n, ast.ImportFrom)] + \
              [a.name for n in top if isinstance(n, ast.Import) for a in n.names]
    assert not [m for m in modules if m.split('.')[0] in ('auv_control', 'auv_sim', 'numba')], modules
