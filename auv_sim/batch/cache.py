"""The batch core as every process runs it: loaded from numba's on-disk cache.

The batch core runs different machine code in the process that compiled it than in the
processes that load it from the cache. Its kernel (`auv_sim.batch.kernels.run_chunk_k`) calls
the tile function `run_tile_k`, a kernel of its own: the cached object holds a copy of it
(linked in as a weak ``linkonce_odr`` definition, called, not inlined), which LLVM optimised a
second time in the kernel's module; in the compiling process the tile function's own library
is loaded first, and the kernel's call resolves to that one. Both are correct; their last bits
differ where the second pass contracts other products into FMAs: 32 of the 154 digests of
test_ideal_unchanged's batches and of pool-profile batches at both tile widths differed
between a compiling and a loading process, none between two loading ones, and a loading
process that had loaded the tile function's own cached library first ran the compiling
process's bits. (Before, a numba parallel loop over the tiles compiled the tile function a
third time, for its parallel region, with the same consequence.) So that a run's bits do not
depend on whether its process was the first after a kernel edit, no process runs a batch
core it compiled itself: `ensure_cached` compiles it in a separate process (``python -m
auv_sim.warmup --batch-core``) when the cache does not hold it, and the caller then loads it
(docs/performance.md). Every compile of it into one cache, the warm-up's too, holds
`compile_lock`: a process that needs the core while another compiles it waits and loads it
instead of compiling it a second time (the paper job beside the test suite's background
warm-up did).
"""
from __future__ import annotations

import fcntl
import os
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO

#: set in the compiling process itself (``warmup --batch-core``): it compiles in-process
COMPILING_ENV = 'AUV_BATCH_CORE_COMPILING'


def _cache(dispatcher):
    """numba's FunctionCache of a ``cache=True`` dispatcher, or None without a cache (private
    attributes: numba is pinned, and test_batch_cache runs every one used here)."""
    cache = getattr(dispatcher, '_cache', None)
    return cache if cache is not None and hasattr(cache, '_cache_file') else None


def lane_count_of(sig) -> int | None:
    """The tile width of a batch core signature: the length of its last argument, the tuple
    `lanes` (None for a kernel without one)."""
    args = getattr(sig, 'args', sig)
    return getattr(args[-1], 'count', None) if isinstance(args, tuple) and args else None


def is_cached(dispatcher, lanes: int | None = None) -> bool:
    """True if the on-disk cache holds an entry of `dispatcher` for this CPU and source: its
    index is fresh (the package stamp, `auv_control.runtime.jit.sources_stamp`) and a key carries this
    codegen's magic tuple and the function's bytecode hash (numba's index key), and, with
    `lanes`, the signature of that tile width (the batch core has one signature per width)."""
    cache = _cache(dispatcher)
    if cache is None:
        return False
    want = cache._index_key(None, dispatcher.targetctx.codegen())[1:]
    return any(key[1:] == want and (lanes is None or lane_count_of(key[0]) == lanes)
               for key in cache._cache_file._load_index())


def _open_lock(cache) -> IO[str] | None:
    """The lock file beside `cache` (a numba cache or None), or None if there is none to write."""
    if cache is None:
        return None
    path = Path(cache._cache_path)
    try:
        path.mkdir(parents=True, exist_ok=True)
        return open(path / 'batch_core.lock', 'a+')  # noqa: SIM115 (the caller holds it)
    except OSError:
        return None


@contextmanager
def compile_lock(dispatcher) -> Iterator[bool]:
    """Hold the compile lock of `dispatcher`'s cache (a file beside it) in the block: the
    processes that compile the batch core into one cache (`ensure_cached`'s, the warm-up's)
    take turns, and the later ones find it cached. Yields False without a writable cache; a
    process started by `ensure_cached` (COMPILING_ENV set: its parent holds the lock) yields
    True at once."""
    if os.environ.get(COMPILING_ENV):
        yield True
        return
    lock = _open_lock(_cache(dispatcher))
    if lock is None:
        yield False
        return
    with lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        yield True


def ensure_cached(dispatcher, command: list[str] | None = None, lanes: int | None = None) -> None:
    """Make `dispatcher` (of tile width `lanes`, if given) load from the cache at its first call
    in this process: if the cache does not hold it, run `command` (default ``python -m
    auv_sim.warmup --batch-core [--lanes L]``), which compiles it into the cache, with
    COMPILING_ENV set; under `compile_lock`, so that a process that finds another compiling
    waits for it and loads. No-op if it has run in this process, inside the compiling process,
    or without a writable cache; if the command fails, it compiles here at its first call."""
    loaded = any(lanes is None or lane_count_of(sig) == lanes for sig in dispatcher.signatures)
    if loaded or os.environ.get(COMPILING_ENV) or is_cached(dispatcher, lanes):
        return
    with compile_lock(dispatcher) as locked:
        if not locked or is_cached(dispatcher, lanes):  # no cache; or compiled while this one waited
            return
        env = dict(os.environ, **{COMPILING_ENV: '1'})
        width = [] if lanes is None else ['--lanes', str(lanes)]
        cmd = command or [sys.executable, '-m', 'auv_sim.warmup', '--batch-core', *width]
        res = subprocess.run(cmd, env=env, check=False)
    if res.returncode != 0 or not is_cached(dispatcher, lanes):
        print(f'auv_sim: compiling {dispatcher.py_func.__qualname__} in a separate process failed '
              f'(exit {res.returncode}); it compiles in this one', file=sys.stderr)
