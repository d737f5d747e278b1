"""The docstring examples of both packages run (``>>>`` lines), module by module: an example
whose output drifts from the code fails here."""
from __future__ import annotations

import doctest
import importlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def modules_with_examples() -> list[str]:
    out = []
    for pkg in ('auv_control', 'auv_sim'):
        for f in sorted((ROOT / pkg).rglob('*.py')):
            if '>>>' in f.read_text():
                out.append('.'.join(f.relative_to(ROOT).with_suffix('').parts))
    return out


MODULES = modules_with_examples()


def test_there_are_examples_to_run():
    assert 'auv_control.allocation.allocator' in MODULES


@pytest.mark.parametrize('name', MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE, verbose=False)
    assert result.attempted > 0, f'{name}: no example found by doctest'
    assert result.failed == 0, f'{name}: {result.failed} of {result.attempted} examples failed (output above)'
