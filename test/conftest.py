"""Session set-up: numba kernels compiled and cached before any test starts node processes
(a no-op when nothing changed since the last warm-up, e.g. right after `./dev test`'s).

The node path (`warmup --suite`) at session start; the batch core (`--batch`, the longest
compile) only when a collected test runs it (BATCH_TESTS), so that a run of other tests does
not wait for it."""
import subprocess
import sys
from pathlib import Path

# the tests that run auv_sim.batch (the headless loop `closed_loop.simulate` is the batch core)
BATCH_TESTS = ('test_batch', 'test_campaign', 'test_closed_loop', 'test_chatter', 'test_tuning')  # file-name prefixes


def _warmup(config, *parts: str) -> None:
    cmd = [sys.executable, '-m', 'auv_sim.warmup', *parts]
    capture = config.pluginmanager.getplugin('capturemanager')
    if capture is None:
        subprocess.run(cmd, check=False)
        return
    with capture.global_and_fixture_disabled():  # its progress lines reach the terminal
        subprocess.run(cmd, check=False)


def pytest_sessionstart(session):
    _warmup(session.config, '--suite')


def pytest_collection_finish(session):
    if any(Path(str(item.path)).name.startswith(BATCH_TESTS) for item in session.items):
        _warmup(session.config, '--batch', '--suite')
