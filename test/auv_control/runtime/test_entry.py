"""The node entry points hide an unused coverage package from numba's import, and leave a
running measurement alone (auv_control.runtime.entry.hide_unused_coverage)."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
PROBE = '''
import sys
if sys.argv[1] == 'measuring':
    import coverage  # what coverage's start-up does before any code of the package runs
from auv_control.runtime.entry import hide_unused_coverage
hide_unused_coverage()
import numba.misc.coverage_support as support
print(support.coverage_available, sys.modules.get('coverage') is not None)
'''


@pytest.mark.parametrize(('case', 'seen'), [('plain', 'False False'), ('measuring', 'True True')])
def test_numba_sees_coverage_only_when_it_measures(case, seen):
    pytest.importorskip('coverage')  # without it there is nothing to hide
    env = {**os.environ, 'PYTHONPATH': str(ROOT)}
    env.pop('COVERAGE_PROCESS_START', None)
    res = subprocess.run([sys.executable, '-c', PROBE, case], cwd=ROOT, env=env, capture_output=True,
                         text=True, check=True)
    assert res.stdout.split() == seen.split()
