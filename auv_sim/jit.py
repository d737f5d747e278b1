"""numba set-up shared by every kernel module; imported before anything is compiled.

* JIT options: `JIT` for kernels, `JIT_INLINE` for the small helpers of their hot loops.
* 512-bit vectors on AVX-512 CPUs (`prefer_512_bit_vectors`).
* Cache invalidation: numba's on-disk cache checks only the source file of the cached
  function, not the kernels and constants it takes from other files (numba issue #1833), so
  an edit of `auv_sim/kernels.py` would leave the cached batch core running the old maths.
  The locators below stamp every cache entry of the two packages with a hash of all their
  numeric sources, so any edit there recompiles all kernels.
"""
from __future__ import annotations

import functools
import hashlib
from pathlib import Path

from numba.core import caching, config

# 'contract' lets LLVM fuse a * b + c into one FMA instruction (one rounding instead of two):
# 1.2x on the batch core. No other fast-math flag: no reassociation, NaN and Inf kept.
JIT = dict(cache=True, error_model='numpy', fastmath={'contract'})
JIT_INLINE = dict(JIT, inline='always')  # numba IR-level inlining

_ROOT = Path(__file__).resolve().parents[1]
_PACKAGES = ('auv_sim', 'auv_control')
_NOT_NUMERIC = ('nodes', 'cli', 'analysis')  # ROS shells, command lines, bag analysis: no kernels


def prefer_512_bit_vectors() -> None:
    """On AVX-512 CPUs LLVM uses 256-bit vectors unless told otherwise; the lane kernels run
    1.09x faster with 512-bit ones. Applies only if numba has compiled nothing yet in this
    process and NUMBA_CPU_FEATURES is not set; vector width changes no result."""
    import llvmlite.binding as llvm
    from numba.core.registry import cpu_target
    if config.CPU_FEATURES is not None or '_toplevel_target_context' in vars(cpu_target):
        return
    features = llvm.get_host_cpu_features().flatten()
    if '+avx512f' in features.split(','):
        config.CPU_FEATURES = features + ',-prefer-256-bit'


@functools.lru_cache(maxsize=None)
def sources_stamp() -> bytes:
    """sha256 of the numeric sources of both packages (paths relative, contents)."""
    h = hashlib.sha256()
    for pkg in _PACKAGES:
        for f in sorted((_ROOT / pkg).rglob('*.py')):
            rel = f.relative_to(_ROOT)
            if rel.parts[1] not in _NOT_NUMERIC:
                h.update(rel.as_posix().encode() + b'\0' + f.read_bytes())
    return h.digest()


class _PackageStamp:
    """Locator mixin: serves only functions of the two packages, stamped with `sources_stamp`."""

    @classmethod
    def from_function(cls, py_func, py_file):
        path = Path(py_file).resolve()
        if not path.is_relative_to(_ROOT) or path.relative_to(_ROOT).parts[0] not in _PACKAGES:
            return None
        return super().from_function(py_func, py_file)

    def get_source_stamp(self):
        return sources_stamp()


class PackageUserProvidedLocator(_PackageStamp, caching.UserProvidedCacheLocator):
    """NUMBA_CACHE_DIR, when set."""


class PackageInTreeLocator(_PackageStamp, caching.InTreeCacheLocator):
    """__pycache__ next to the sources."""


class PackageUserWideLocator(_PackageStamp, caching.UserWideCacheLocator):
    """The user's cache directory, when the sources are not writable."""


def use_package_locators() -> None:
    """Put the locators above first in numba's list, unless NUMBA_CACHE_LOCATOR_CLASSES is set."""
    if config.CACHE_LOCATOR_CLASSES:
        return
    ours = [f'{__name__}.{c.__name__}' for c in (PackageUserProvidedLocator, PackageInTreeLocator,
                                                  PackageUserWideLocator)]
    numba_default = [c.__name__ for c in caching.CacheImpl._locator_classes]
    config.CACHE_LOCATOR_CLASSES = ','.join(ours + numba_default)


prefer_512_bit_vectors()
use_package_locators()
