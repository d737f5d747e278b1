"""`auv_sim.batch.cache`: a kernel missing from numba's cache is compiled by another process,
and the caller loads it from the cache (so that no process runs a batch core it compiled)."""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]

PROBE = '''
from numba import njit

from auv_control.runtime.jit import JIT


@njit(**JIT)
def probe(x):
    return x + 1.0
'''

DRIVER = '''
import sys
import probe_mod
from auv_sim.batch.cache import ensure_cached, is_cached
before = is_cached(probe_mod.probe)
ensure_cached(probe_mod.probe, sys.argv[1:] or None)
after = is_cached(probe_mod.probe)
y = probe_mod.probe(1.0)
print(before, after, y, probe_mod.probe.stats.cache_hits.total(), probe_mod.probe.stats.cache_misses.total())
'''

COMPILE = ('import os, probe_mod; assert os.environ["AUV_BATCH_CORE_COMPILING"] == "1"; '
           'probe_mod.probe(1.0)')


def _run(tmp: Path, *command: str) -> tuple[list[str], str]:
    env = {**os.environ, 'PYTHONPATH': os.pathsep.join([str(tmp), str(ROOT)])}
    env.pop('AUV_BATCH_CORE_COMPILING', None)
    res = subprocess.run([sys.executable, str(tmp / 'driver.py'), *command], cwd=tmp, env=env, check=True,
                         capture_output=True, text=True)
    return res.stdout.split(), res.stderr


def test_a_missing_kernel_is_compiled_by_another_process_and_loaded_here(tmp_path):
    (tmp_path / 'probe_mod.py').write_text(PROBE)
    (tmp_path / 'driver.py').write_text(DRIVER)
    compile_cmd = (sys.executable, '-c', COMPILE)
    # not cached: the command compiles it (with the compiling flag set), this process loads it
    assert _run(tmp_path, *compile_cmd)[0] == ['False', 'True', '2.0', '1', '0']
    # cached: no command runs (a failing one would say so), loaded again
    out, err = _run(tmp_path, sys.executable, '-c', 'raise SystemExit(3)')
    assert out == ['True', 'True', '2.0', '1', '0'] and 'failed' not in err


def test_a_failed_compile_process_is_reported_and_the_kernel_compiles_here(tmp_path):
    (tmp_path / 'probe_mod.py').write_text(PROBE)
    (tmp_path / 'driver.py').write_text(DRIVER)
    out, err = _run(tmp_path, sys.executable, '-c', 'raise SystemExit(3)')
    assert out == ['False', 'False', '2.0', '0', '1']
    assert 'compiling probe in a separate process failed (exit 3)' in err


HOLDER = '''
import sys, time
from pathlib import Path
import probe_mod
from auv_sim.batch.cache import compile_lock
held, release = Path(sys.argv[1]), Path(sys.argv[2])
with compile_lock(probe_mod.probe) as locked:
    assert locked
    held.write_text(str(Path(probe_mod.probe._cache._cache_path) / 'batch_core.lock'))
    while not release.exists():
        time.sleep(0.02)
    probe_mod.probe(1.0)  # compiles into the cache while holding the lock
'''


def _waiting_on(lock: Path) -> bool:
    """A process is blocked on the flock of `lock` (Linux /proc/locks: '->' marks a waiter);
    False where that cannot be seen."""
    try:
        ino, text = f':{os.stat(lock).st_ino} ', Path('/proc/locks').read_text()
    except OSError:
        return False
    return any('->' in ln and ino in ln for ln in text.splitlines())


def test_a_process_that_finds_another_compiling_waits_and_loads_its_kernel(tmp_path):
    (tmp_path / 'probe_mod.py').write_text(PROBE)
    (tmp_path / 'driver.py').write_text(DRIVER)
    (tmp_path / 'holder.py').write_text(HOLDER)
    env = {**os.environ, 'PYTHONPATH': os.pathsep.join([str(tmp_path), str(ROOT)])}
    env.pop('AUV_BATCH_CORE_COMPILING', None)
    held, release = tmp_path / 'held', tmp_path / 'release'
    holder = subprocess.Popen([sys.executable, str(tmp_path / 'holder.py'), str(held), str(release)], cwd=tmp_path,
                              env=env)
    driver = None
    try:
        while not held.exists():  # the holder has the lock; it compiles once released
            assert holder.poll() is None, 'the lock holder exited early'
            time.sleep(0.05)
        lock = Path(held.read_text())
        # a failing command: it would only run if the driver did not wait for the holder
        driver = subprocess.Popen([sys.executable, str(tmp_path / 'driver.py'), sys.executable, '-c',
                                   'raise SystemExit(3)'], cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 60.0  # safety net where /proc/locks shows no waiter (then it waits anyway)
        while not _waiting_on(lock) and time.monotonic() < deadline:
            assert driver.poll() is None, f'the driver did not wait: {driver.communicate()}'
            time.sleep(0.05)
        release.write_text('')
        out, err = driver.communicate(timeout=120)
    finally:
        release.write_text('')
        holder.wait(timeout=120)
        if driver is not None and driver.poll() is None:
            driver.kill()
    assert out.split() == ['False', 'True', '2.0', '1', '0'] and 'failed' not in err


WIDTH_PROBE = '''
from numba import njit

from auv_control.runtime.jit import JIT


@njit(**JIT)
def probe(x, lanes):
    return x + len(lanes)
'''

WIDTHS = '''
import sys
from widths_mod import probe
from auv_sim.batch.cache import ensure_cached, is_cached
before = [is_cached(probe, lanes=w) for w in (1, 4)]
ensure_cached(probe, [sys.executable, '-c', 'raise SystemExit(3)'], lanes=1)  # cached: runs nothing
print(before, probe(1.0, (0,)), [is_cached(probe, lanes=w) for w in (1, 4)], is_cached(probe))
'''


def test_the_cache_of_one_tile_width_is_not_taken_for_another(tmp_path):
    # the batch core has one signature per tile width (the length of its tuple `lanes`)
    (tmp_path / 'widths_mod.py').write_text(WIDTH_PROBE)
    (tmp_path / 'widths.py').write_text(WIDTHS)
    env = {**os.environ, 'PYTHONPATH': os.pathsep.join([str(tmp_path), str(ROOT)])}
    env.pop('AUV_BATCH_CORE_COMPILING', None)

    def run() -> str:
        res = subprocess.run([sys.executable, 'widths.py'], cwd=tmp_path, env=env, check=True, capture_output=True,
                             text=True)
        return res.stdout.strip() + res.stderr
    first = run()  # compiles width 1 here, after the failed command (no cache yet)
    assert first.startswith('[False, False] 2.0 [True, False] True') and 'failed (exit 3)' in first
    assert run() == '[True, False] 2.0 [True, False] True'  # loaded: the command did not run
