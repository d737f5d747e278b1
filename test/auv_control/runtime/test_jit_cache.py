"""numba's cache must follow edits of the kernels a cached function calls from another file
(`auv_control.runtime.jit`): run a cached kernel, edit the helper it calls in another module, run again."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]

CALLER = '''
from numba import njit
from auv_control.runtime.jit import JIT
from auv_control._probe_callee import callee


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
    res = subprocess.run([sys.executable, '-m', 'auv_sim._probe_caller'], cwd=root, env=env, check=True,
                         capture_output=True, text=True)
    if stderr is not None:
        stderr.append(res.stderr)
    return res.stdout.split()


def _probe_tree(root: Path, options: str = 'JIT_INLINE') -> Path:
    """A copy of both packages with a callee kernel (decorated with `options`) and its caller;
    the callee's file."""
    for pkg in ('auv_sim', 'auv_control'):
        shutil.copytree(ROOT / pkg, root / pkg, ignore=shutil.ignore_patterns('__pycache__'))
    callee = root / 'auv_control' / '_probe_callee.py'
    callee.write_text(f'from numba import njit\nfrom auv_control.runtime.jit import {options}\n\n\n'
                      f'@njit(**{options})\ndef callee():\n    return 1.0\n')
    (root / 'auv_sim' / '_probe_caller.py').write_text(CALLER)
    return callee


def test_an_edit_of_a_called_kernel_in_another_file_recompiles_the_caller(tmp_path):
    callee = _probe_tree(tmp_path)
    assert _run(tmp_path) == ['1.0', '0', '1']          # compiled
    assert _run(tmp_path) == ['1.0', '1', '0']          # from the cache
    callee.write_text(callee.read_text().replace('return 1.0', 'return 2.0'))
    assert _run(tmp_path) == ['2.0', '0', '1']          # numba alone would load 1.0 from the cache
    assert _run(tmp_path) == ['2.0', '1', '0']


def test_an_edit_of_a_module_no_kernel_imports_keeps_the_cache(tmp_path):
    _probe_tree(tmp_path, 'JIT_CALLED')
    assert _run(tmp_path) == ['1.0', '0', '1']          # compiled
    for other in ('auv_control/runtime/stop.py', 'auv_control/nodes/controller.py', 'auv_sim/batch/core.py'):
        with open(tmp_path / other, 'a') as f:
            f.write('\n# an edit\n')
    assert _run(tmp_path) == ['1.0', '1', '0']          # from the cache
    with open(tmp_path / 'auv_control' / 'runtime' / 'jit.py', 'a') as f:  # imported by the caller
        f.write('\n# an edit\n')
    assert _run(tmp_path) == ['1.0', '0', '1']


def test_a_process_that_compiles_says_so_in_one_line_and_a_cached_one_is_silent(tmp_path):
    _probe_tree(tmp_path)
    err: list[str] = []
    assert _run(tmp_path, err) == ['1.0', '0', '1']
    assert _run(tmp_path, err) == ['1.0', '1', '0']
    compiled = [ln for ln in err[0].splitlines() if 'compiling numba kernels' in ln]
    assert len(compiled) == 1 and '.caller first' in compiled[0]
    assert 'compiling' not in err[1]


NODE_PATH_IMPORTS = '''
import sys
import auv_control.allocation.allocator, auv_control.estimation.estimator, auv_control.control.law
import auv_control.guidance.reference_window, auv_control.estimation.validation, auv_control.model.vehicle
import auv_sim.plant.plant, auv_sim.scenario, auv_sim.plant.sensors, auv_sim.plant.thrusters
from auv_control.runtime.jit import LazyUfunc
import numpy as np
from auv_control.control import law_kernels as CK
from auv_control.model import kinematics_kernels as KK
from auv_control.model import dynamics_kernels as MK
from auv_sim.plant import kernels as SK
lazy = [k for m in (CK, KK, MK, SK) for k, v in vars(m).items() if isinstance(v, LazyUfunc)]
built = [k for m in (CK, KK, MK, SK) for k, v in vars(m).items() if isinstance(v, np.ufunc)
         or (isinstance(v, LazyUfunc) and v._ufunc is not None)]
print(len(lazy), built, sorted(m for m in ('scipy.optimize', 'scipy.interpolate') if m in sys.modules))
'''


def test_importing_the_node_path_builds_no_ufunc_and_leaves_scipy_optimize_and_interpolate_out():
    env = {**os.environ, 'PYTHONPATH': str(ROOT)}
    res = subprocess.run([sys.executable, '-c', NODE_PATH_IMPORTS], cwd=ROOT, env=env, check=True,
                         capture_output=True, text=True)
    assert res.stdout.split() == ['7', '[]', '[]']


def test_lazy_ufuncs_are_numba_ufuncs_of_the_scalar_kernels():
    import numpy as np

    from auv_control.control import gsta
    from auv_control.control import law_kernels as K
    s = np.array([-2.0, -1e-3, 0.0, 1e-3, 0.7])
    expected = [K.phi1_s.py_func(float(v), 1.3, 0.4) for v in s]
    np.testing.assert_array_equal(gsta.phi1(s, 1.3, 0.4), expected)  # ufunc without fastmath: no FMA
    assert K.phi1_k.ufunc is K.phi1_k.ufunc and K.phi1_k.nin == 3 and K.phi1_k.__doc__ == K.phi1_k.py_func.__doc__


def test_wrap_angle_kernel_is_bit_identical_to_the_ufunc_it_replaced():
    import math

    import numpy as np
    from numba import njit, vectorize

    from auv_control.model.kinematics import wrap_angle
    from auv_control.model.kinematics_kernels import wrap_s

    ufunc = vectorize(['float64(float64)'])(njit(lambda a: wrap_s(a)))  # the former wrap_angle_k
    rng = np.random.default_rng(3)
    a = np.concatenate((rng.uniform(-40.0, 40.0, 5000), [0.0, -0.0, math.pi, -math.pi, 2 * math.pi, 1e300,
                                                          np.inf, np.nan]))
    with np.errstate(invalid='ignore'):
        np.testing.assert_array_equal(wrap_angle(a), ufunc(a))
        grid = a[:600].reshape(20, 30)
        np.testing.assert_array_equal(wrap_angle(grid[:, ::3]), ufunc(grid[:, ::3]))  # strided 2-D
    one = wrap_angle(3.5)
    assert isinstance(one, np.float64) and one == ufunc(3.5)
    assert wrap_angle([4.0, -4.0]).tolist() == ufunc(np.array([4.0, -4.0])).tolist()


PLAN_IMPORTS = '''
import sys
from auv_sim.cli import bringup
for name in ('nominal', 'pushes', 'current', 'parametric', 'thruster_failure'):
    bringup.plan(bringup.parser().parse_args(['--scenario', name, '--record', '/tmp/never-written']))
watched = ('numba', 'llvmlite', 'auv_control.model.kinematics', 'auv_sim.plant.kernels')
print(sorted(m for m in watched if m in sys.modules))
'''


def test_planning_a_bringup_run_loads_no_numba():
    """bringup checks the scenario and the vehicle preset before it starts any node: that
    serial part of every start must not pay numba's import."""
    env = {**os.environ, 'PYTHONPATH': str(ROOT)}
    res = subprocess.run([sys.executable, '-c', PLAN_IMPORTS], cwd=ROOT, env=env, check=True,
                         capture_output=True, text=True)
    assert res.stdout.split() == ['[]']
