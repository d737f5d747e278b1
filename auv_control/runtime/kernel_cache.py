"""The numba cache files of the two packages, copied from one tree to another (stdlib only:
`setup.py` imports it from the source tree before anything is installed).

numba serves a cache entry only while its stamp, a hash of the kernel's sources by relative
path (`auv_control.runtime.jit.sources_stamp`), matches the sources beside it, so copied
entries that are stale for the target's sources are compiled again there, as in the tree."""
from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

PACKAGES = ('auv_control', 'auv_sim')


def copy_kernel_cache(src: str | Path, dst: str | Path, keep: Callable[[str], bool] = lambda name: True) -> int:
    """Copy the cache files (``*/__pycache__/*.nbi``, ``*.nbc``) of the packages under `src`
    whose file name `keep` accepts to the same places under `dst`, unless the copy there is as
    new; returns how many were copied. numba writes its cache files by rename, so none is
    copied half-written."""
    src, dst = Path(src), Path(dst)
    copied = 0
    for package in PACKAGES:
        for f in sorted((src / package).rglob('__pycache__/*.nb[ic]')):
            to = dst / f.relative_to(src)
            if not keep(f.name) or (to.exists() and to.stat().st_mtime >= f.stat().st_mtime):
                continue
            to.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(f, to)
            copied += 1
    return copied
