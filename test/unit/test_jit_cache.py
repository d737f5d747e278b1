"""numba's cache must follow edits of the kernels a cached function calls from another file
(`auv_sim.jit`): run a cached kernel, edit the helper it calls in another module, run again."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

CALLER = '''
from numba import njit
from auv_sim.jit import JIT
from auv_sim._probe_callee import callee


@njit(**JIT)
def caller():
    return callee()


if __name__ == '__main__':
    print(caller(), caller.stats.cache_hits.total(), caller.stats.cache_misses.total())
'''


def _run(root: Path, stderr: list[str] | None = None) -> list[str]:
    env = {**os.environ, 'PYTHONPATH': str(root)}
    env.pop('NUMBA_CACHE_DIR', None)
    env.pop('AUV_QUIET_COMPILE', None)
    res = subprocess.run([sys.executable, '-m', 'auv_control._probe_caller'], cwd=root, env=env, check=True,
                         capture_output=True, text=True)
    if stderr is not None:
        stderr.append(res.stderr)
    return res.stdout.split()


def test_an_edit_of_a_called_kernel_in_another_file_recompiles_the_caller(tmp_path):
    for pkg in ('auv_sim', 'auv_control'):
        shutil.copytree(ROOT / pkg, tmp_path / pkg, ignore=shutil.ignore_patterns('__pycache__'))
    callee = tmp_path / 'auv_sim' / '_probe_callee.py'
    callee.write_text('from numba import njit\nfrom auv_sim.jit import JIT_INLINE\n\n\n'
                      '@njit(**JIT_INLINE)\ndef callee():\n    return 1.0\n')
    (tmp_path / 'auv_control' / '_probe_caller.py').write_text(CALLER)
    assert _run(tmp_path) == ['1.0', '0', '1']          # compiled
    assert _run(tmp_path) == ['1.0', '1', '0']          # from the cache
    callee.write_text(callee.read_text().replace('return 1.0', 'return 2.0'))
    assert _run(tmp_path) == ['2.0', '0', '1']          # numba alone would load 1.0 from the cache
    assert _run(tmp_path) == ['2.0', '1', '0']


def test_a_process_that_compiles_says_so_in_one_line_and_a_cached_one_is_silent(tmp_path):
    for pkg in ('auv_sim', 'auv_control'):
        shutil.copytree(ROOT / pkg, tmp_path / pkg, ignore=shutil.ignore_patterns('__pycache__'))
    (tmp_path / 'auv_sim' / '_probe_callee.py').write_text(
        'from numba import njit\nfrom auv_sim.jit import JIT_INLINE\n\n\n'
        '@njit(**JIT_INLINE)\ndef callee():\n    return 1.0\n')
    (tmp_path / 'auv_control' / '_probe_caller.py').write_text(CALLER)
    err: list[str] = []
    assert _run(tmp_path, err) == ['1.0', '0', '1']
    assert _run(tmp_path, err) == ['1.0', '1', '0']
    compiled = [ln for ln in err[0].splitlines() if 'compiling numba kernels' in ln]
    assert len(compiled) == 1 and '.caller first' in compiled[0]
    assert 'compiling' not in err[1]
