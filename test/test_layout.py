"""The import direction of the two packages: `auv_sim` (the lab) imports
`auv_control` (what a vehicle runs), never the reverse; neither imports the other's private
names; and the command-line modules import each other without a cycle.

Every ``import`` and ``from ... import`` of every source file counts, at module level or
inside a function, and so do module names given to ``importlib.import_module`` as string
literals (the node table of `auv_control.runtime.entry`)."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ('auv_control', 'auv_sim')


def sources(package: str) -> list[Path]:
    return sorted((ROOT / package).rglob('*.py'))


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix('').parts)
    return '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)


def imports(path: Path) -> list[tuple[int, str, str | None]]:
    """(line, imported module, imported name or None) of every import in the file; relative
    imports resolved against the file's package."""
    tree = ast.parse(path.read_text(), filename=str(path))
    here = module_name(path).split('.')
    package = here if path.name == '__init__.py' else here[:-1]
    out: list[tuple[int, str, str | None]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name, None) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ''
            if node.level:
                base = '.'.join(package[:len(package) - node.level + 1] + ([base] if base else []))
            for a in node.names:
                out.append((node.lineno, base, a.name))
                out.append((node.lineno, f'{base}.{a.name}', None))  # `from pkg import module`
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
              and node.func.attr == 'import_module' and node.args and isinstance(node.args[0], ast.Constant)
              and isinstance(node.args[0].value, str)):
            out.append((node.lineno, node.args[0].value, None))
    return out


def test_the_helpers_see_every_kind_of_import(tmp_path):
    pkg = tmp_path / 'auv_control'
    pkg.mkdir()
    probe = pkg / 'probe.py'
    probe.write_text('import auv_sim.plant.plant\nfrom auv_sim import sensors\nfrom .. import auv_sim\n'
                     'def f():\n    from auv_sim.kinematics import _private\n')
    found = {(line, mod, name) for line, mod, name in imports_under(probe, tmp_path)}
    assert (1, 'auv_sim.plant.plant', None) in found and (2, 'auv_sim', 'sensors') in found
    assert (5, 'auv_sim.kinematics', '_private') in found


def imports_under(path: Path, root: Path) -> list[tuple[int, str, str | None]]:
    global ROOT
    saved, ROOT = ROOT, root
    try:
        return imports(path)
    finally:
        ROOT = saved


def test_auv_control_imports_nothing_of_auv_sim():
    wrong = [f'{p.relative_to(ROOT)}:{line}: {mod}' for p in sources('auv_control')
             for line, mod, _name in imports(p) if mod.split('.')[0] == 'auv_sim']
    assert not wrong, 'auv_control must run on a vehicle without the lab:\n' + '\n'.join(wrong)


def test_auv_sim_uses_only_public_names_of_auv_control():
    wrong = [f'{p.relative_to(ROOT)}:{line}: {mod} {name}' for p in sources('auv_sim')
             for line, mod, name in imports(p)
             if mod.split('.')[0] == 'auv_control'
             and (any(part.startswith('_') for part in mod.split('.')) or (name or '').startswith('_'))]
    assert not wrong, 'private names across the packages:\n' + '\n'.join(wrong)


@pytest.mark.parametrize('package', PACKAGES)
def test_no_module_imports_the_private_names_of_another_module(package):
    """Within a package too: a private name is its module's (``_cos_theta`` was imported by
    law.py and estimation.py)."""
    wrong = [f'{p.relative_to(ROOT)}:{line}: from {mod} import {name}' for p in sources(package)
             for line, mod, name in imports(p)
             if mod.split('.')[0] in PACKAGES and name is not None and name.startswith('_')
             and name != '__version__']
    assert not wrong, '\n'.join(wrong)


def import_graph(paths: list[Path]) -> dict[str, set[str]]:
    """module -> the modules of ``paths`` it imports."""
    known = {module_name(p) for p in paths}
    return {module_name(p): {mod for _line, mod, _name in imports(p) if mod in known and mod != module_name(p)}
            for p in paths}


def cycle(graph: dict[str, set[str]]) -> list[str]:
    """One import cycle of the graph, or []."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> list[str]:
        state[m] = 1
        stack.append(m)
        for n in sorted(graph[m]):
            if state.get(n) == 1:
                return stack[stack.index(n):] + [n]
            if n not in state:
                found = visit(n)
                if found:
                    return found
        state[m] = 2
        stack.pop()
        return []

    for m in sorted(graph):
        if m not in state:
            found = visit(m)
            if found:
                return found
    return []


def test_cycle_finds_a_cycle_and_only_a_cycle():
    assert cycle({'a': {'b'}, 'b': {'c'}, 'c': {'a'}}) == ['a', 'b', 'c', 'a']
    assert cycle({'a': {'b', 'c'}, 'b': {'c'}, 'c': set()}) == []


def test_no_two_modules_import_each_other_even_through_others():
    paths = [p for pkg in PACKAGES for p in sources(pkg)]
    found = cycle(import_graph(paths))
    assert not found, 'import cycle: ' + ' -> '.join(found)


_CORE = {'errors', 'config', 'runtime', 'model', 'estimation', 'control', 'allocation', 'guidance'}
#: what each subpackage (or top-level module) may import, bottom up; a name of the other package
#: is written in full. `runtime.jit` and `runtime.stop` import nothing of the package, and
#: `runtime.lanes` only `runtime.jit`, so any module may import them (`RUNTIME_SHARED`); the rest
#: of `runtime` (entry points, warm-up) imports the core to start or warm it up.
ALLOWED: dict[str, set[str]] = {
    'auv_control.errors': set(),
    'auv_control.config': {'errors'},
    'auv_control.model': {'errors', 'config'},
    'auv_control.allocation': {'errors'},
    'auv_control.estimation': {'errors', 'config', 'model'},
    'auv_control.control': {'errors', 'config', 'model', 'estimation'},
    'auv_control.guidance': {'errors', 'config', 'model'},
    'auv_control.runtime': _CORE,
    'auv_control.analysis': {'errors', 'config', 'model', 'guidance'},
    'auv_control.nodes': _CORE | {'analysis', 'nodes'},
    'auv_control.cli': {'errors', 'analysis'},
    'auv_sim.plant': {'auv_control.errors', 'auv_control.config', 'auv_control.model'},
    'auv_sim.disturbance': {'plant', 'auv_control.errors'},
    'auv_sim.scenario': {'plant', 'disturbance', 'auv_control.errors', 'auv_control.guidance'},
    'auv_sim.node_params': {'plant', 'auv_control.config'},
    'auv_sim.batch': {'plant', 'disturbance', 'scenario'} | {f'auv_control.{s}' for s in _CORE},
    'auv_sim.nodes': {'plant', 'disturbance', 'scenario', 'node_params'}
                     | {f'auv_control.{s}' for s in _CORE | {'analysis', 'nodes'}},
    'auv_sim.campaigns': {'auv_sim', 'plant', 'disturbance', 'scenario', 'batch', 'auv_control',
                          'auv_control.errors', 'auv_control.config', 'auv_control.model', 'auv_control.analysis'},
    'auv_sim.experiment': {'plant', 'disturbance', 'scenario', 'batch', 'campaigns', 'auv_control.errors',
                           'auv_control.config', 'auv_control.model', 'auv_control.control', 'auv_control.analysis'},
}
RUNTIME_SHARED = {'auv_control.runtime.jit', 'auv_control.runtime.lanes', 'auv_control.runtime.stop'}
#: modules at a package's root and the command lines, which start things: any import of their package
#: or of auv_control
FREE = {'auv_sim.cli', 'auv_sim.entry', 'auv_sim.warmup'}


def unit(module: str) -> str:
    """The subpackage (or top-level module) a module belongs to: ``auv_control.model``."""
    return '.'.join(module.split('.')[:2])


def test_every_subpackage_imports_only_what_the_table_allows():
    wrong, seen = [], set()
    for pkg in PACKAGES:
        for p in sources(pkg):
            me = unit(module_name(p))
            if me == pkg or me in FREE:
                continue
            seen.add(me)
            allowed = {a if '.' in a or a in PACKAGES else f'{pkg}.{a}' for a in ALLOWED[me]} | {me}
            for line, mod, _name in imports(p):
                if mod.split('.')[0] not in PACKAGES or mod in RUNTIME_SHARED or mod.startswith(tuple(RUNTIME_SHARED)):
                    continue
                target = mod if mod in PACKAGES else unit(mod)
                if target not in allowed:
                    wrong.append(f'{p.relative_to(ROOT)}:{line}: {me} imports {mod}')
    assert not wrong, 'imports the table (ALLOWED) does not allow:\n' + '\n'.join(wrong)
    assert seen == set(ALLOWED), f'subpackages without a row, or rows without a subpackage: {seen ^ set(ALLOWED)}'


def test_the_table_check_sees_a_wrong_import(tmp_path):
    sub = tmp_path / 'auv_control' / 'model'
    sub.mkdir(parents=True)
    (sub / 'probe.py').write_text('from auv_control.control.law import GainTable\n'
                                  'from auv_control.runtime.jit import JIT\n')
    found = [mod for _l, mod, _n in imports_under(sub / 'probe.py', tmp_path)]
    assert unit('auv_control.control.law') not in {f'auv_control.{a}' for a in ALLOWED['auv_control.model']}
    assert 'auv_control.runtime.jit' in found and 'auv_control.runtime.jit' in RUNTIME_SHARED




MAX_LINES = 400  # a module above this is split along its seams
#: modules over the limit, each with the reason it stays for now (the test fails once one of
#: them is back under the limit, so the list cannot go stale)
LONG_MODULES: dict[str, str] = {}


@pytest.mark.parametrize('package', PACKAGES)
def test_no_module_exceeds_the_line_limit(package):
    lengths = {p.relative_to(ROOT).as_posix(): len(p.read_text().splitlines()) for p in sources(package)}
    long = {f: n for f, n in lengths.items() if n > MAX_LINES and f not in LONG_MODULES}
    assert not long, f'split along their seams (over {MAX_LINES} lines): {long}'
    stale = [f for f in LONG_MODULES if f.startswith(f'{package}/') and lengths.get(f, 0) <= MAX_LINES]
    assert not stale, f'no longer over the limit, drop from LONG_MODULES: {stale}'
