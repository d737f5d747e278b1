"""The numba internals `auv_control.runtime.jit` relies on, where numba has no public API (numba is
pinned in requirements.txt; these tests say what to fix when a new numba changes them):

* ``config.CPU_FEATURES`` (numba's NUMBA_CPU_FEATURES setting), set after numba's import and
  before the first compile, still reaches the CPU target's machine (its features are part of
  the cache key): `prefer_512_bit_vectors` relies on that.
* ``caching.CacheImpl._locator_classes``: numba's default cache locators, which
  `auv_control.runtime.jit.NUMBA_LOCATORS` repeats behind the package's own locators.
* ``numba.np.arraymath`` asks ``numba.np.linalg.ensure_blas`` at its import whether BLAS is
  there (``_HAVE_BLAS``); `defer_blas_import` answers that from scipy being installed, so a
  kernel without BLAS loads without importing scipy.linalg, and a BLAS call still works.
* ``Dispatcher.get_call_template`` compiles a kernel called from another kernel for the
  argument types the caller's typing gives, constants as Literal types;
  `compile_for_types` passes a package kernel the plain types instead.
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]

FEATURES_PROBE = '''
import llvmlite.binding as llvm
from numba.core import config
from numba.core.registry import cpu_target
from numba import njit
config.CPU_FEATURES = llvm.get_host_cpu_features().flatten() + ',-prefer-256-bit'
njit(lambda x: x + 1)(1)
print(cpu_target.target_context.codegen().magic_tuple()[2].endswith(',-prefer-256-bit'))
'''


def test_cpu_features_set_before_the_first_compile_reach_the_target_machine():
    res = subprocess.run([sys.executable, '-c', FEATURES_PROBE], check=True, capture_output=True, text=True)
    assert res.stdout.split() == ['True']


def test_512_bit_vectors_are_preferred_only_on_avx512_and_never_over_a_user_setting(monkeypatch):
    import llvmlite.binding as llvm

    from auv_control.runtime import jit

    class Features:
        def __init__(self, flat):
            self.flat = flat

        def flatten(self):
            return self.flat

    for host, user, want in (('+avx2,+fma', None, None), ('+avx2,+avx512f', None, '+avx2,+avx512f,-prefer-256-bit'),
                             ('+avx2,+avx512f', '+avx2', '+avx2')):
        monkeypatch.setattr(llvm, 'get_host_cpu_features', lambda host=host: Features(host))
        monkeypatch.setattr(jit.config, 'CPU_FEATURES', user)
        jit.prefer_512_bit_vectors()
        assert jit.config.CPU_FEATURES == want


def test_the_package_repeats_numbas_default_cache_locators_in_numbas_order():
    from numba.core import caching

    from auv_control.runtime import jit
    assert list(jit.NUMBA_LOCATORS) == [c.__name__ for c in caching.CacheImpl._locator_classes]
    assert all(getattr(caching, n) in caching.CacheImpl._locator_classes for n in jit.NUMBA_LOCATORS)


def test_the_package_locators_come_first_in_numbas_locator_setting():
    # in a fresh interpreter without a user setting (NUMBA_CACHE_LOCATOR_CLASSES, when set, wins)
    code = (
        'from numba.core import caching, config\n'
        'from auv_control.runtime import jit\n'
        'names = config.CACHE_LOCATOR_CLASSES.split(",")\n'
        'impl = caching.CompileResultCacheImpl(jit.sources_stamp.__wrapped__)\n'
        'print(",".join(names)); print(type(impl.locator).__name__); print(",".join(jit.NUMBA_LOCATORS))\n')
    env = {k: v for k, v in os.environ.items() if k != 'NUMBA_CACHE_LOCATOR_CLASSES'}
    env['PYTHONPATH'] = str(ROOT)
    out = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True, check=True,
                         cwd=ROOT).stdout.split('\n')
    names, locator, defaults = out[0].split(','), out[1], out[2].split(',')
    assert names[:3] == [f'auv_control.runtime.jit.{c}' for c in ('PackageUserProvidedLocator', 'PackageInTreeLocator',
                                                           'PackageUserWideLocator')]
    assert names[3:] == defaults
    assert locator in ('PackageInTreeLocator', 'PackageUserWideLocator', 'PackageUserProvidedLocator')

BLAS_PROBE = '''
import sys
import numpy as np
from numba import njit
import auv_control.runtime.jit  # noqa: F401 (the deferral)
import numba.np.arraymath as arraymath
import numba.np.linalg as linalg
njit(lambda x: x + 1.0)(1.0)
print(arraymath._HAVE_BLAS, arraymath.ensure_blas is linalg.ensure_blas, 'scipy.linalg' in sys.modules)
a = np.arange(9.0).reshape(3, 3)
print(np.array_equal(njit(lambda m: m @ m)(a), a @ a), 'scipy.linalg.cython_blas' in sys.modules)
'''


def test_a_kernel_without_blas_loads_without_scipy_linalg_and_blas_still_works():
    env = {**os.environ, 'PYTHONPATH': str(ROOT)}
    res = subprocess.run([sys.executable, '-c', BLAS_PROBE], env=env, check=True, capture_output=True, text=True,
                         cwd=ROOT)
    first, second = res.stdout.split('\n')[:2]
    assert first.split() == ['True', 'True', 'False']  # BLAS known there, numba's own check back, no scipy.linalg
    assert second.split() == ['True', 'True']  # the matrix product through BLAS, scipy's BLAS imported for it


def test_a_package_kernel_called_with_constants_is_compiled_for_their_types_once():
    import numpy as np
    from numba import njit

    from auv_control.model.dynamics_kernels import PV_LEN, damping_s

    @njit
    def caller(pv):
        return damping_s(pv, 0, 1, 2, 0.5) + damping_s(pv, 0, 1, 3, -0.5)

    pv = np.ones(PV_LEN)
    assert caller(pv) == damping_s.py_func(pv, 0, 1, 2, 0.5) + damping_s.py_func(pv, 0, 1, 3, -0.5)
    assert damping_s.signatures
    assert not [s for s in damping_s.signatures if 'Literal' in str(s)], damping_s.signatures
