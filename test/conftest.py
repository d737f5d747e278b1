"""Session set-up: numba kernels compiled and cached before any test starts node processes,
and the order and company the tests run in (docs/performance.md, "The test suite").

* The node path (`warmup`: every node's kernels for every scenario) at session start, before
  the first test (under pytest-xdist: once, in the controller, before the workers start). A
  no-op when nothing changed since the last warm-up, e.g. right after `./dev test`'s.
* The batch core (`warmup --batch`, the longest compile) only when a collected test runs it
  (BATCH_TESTS) and the cache lacks it (`./dev test` of the whole suite compiles it beside its
  static checks, before pytest starts), and in the background: it compiles while the other tests run, and a batch
  test waits for it at its set-up (`_BatchWarmup`). One compile per checkout even with several
  workers: the compiling process holds a lock that the waiting tests take shared.
* Under pytest-xdist (`./dev test` runs two workers, `--dist loadfile`): a test file stays on
  one worker, and each test gets ROS domains no other test process holds (harness.domain);
  the files run longest first (SLOW_FIRST), so that no long file starts last; a test marked
  `alone` runs with no test of another worker beside it (`_Alone`): it compares runs on an
  idle and on a loaded machine, or scales its load to the machine it measures. Its file runs
  last, when the other worker's tests are short ones.
"""
from __future__ import annotations

import fcntl
import hashlib
import os
import subprocess
import sys
import tempfile
from contextlib import contextmanager
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# the independent implementations the tests compare against (test/oracles/), importable by name
sys.path.insert(0, str(ROOT / 'test' / 'oracles'))
# the tests that run auv_sim.batch.core (the headless loop `closed_loop.simulate` is the batch core)
BATCH_TESTS = ('test_batch', 'test_campaign', 'test_closed_loop', 'test_chatter', 'test_tuning', 'test_ideal_unchanged',
               'test_node_batch')  # file-name prefixes
# the files that took longest (the sums of their tests' times, `pytest --durations=0`, idle;
# docs/performance.md, "The test suite's wall time"), longest first; every other file follows
# in collection order, and the files with an `alone` test come last
SLOW_FIRST = ('test_paper.py', 'test_signals.py', 'test_reliability.py', 'test_batch.py', 'test_lockstep.py',
              'test_node_batch_agreement.py', 'test_colcon.py', 'test_replay.py', 'test_suite.py',
              'test_campaign_ray.py', 'test_batch_montecarlo.py', 'test_startup.py',
              'test_bad_files.py', 'test_compose_bags.py', 'test_recorder.py', 'test_trajectory_disturbance_nodes.py',
              'test_bag_compat.py', 'test_recorder_handshake.py', 'test_properties.py', 'test_jit_cache.py',
              'test_params_roundtrip.py', 'test_viewer.py', 'test_bag.py')
#: cross-process locks of this checkout's test sessions (the numba cache is per checkout too)
LOCKS = Path(tempfile.gettempdir()) / f'auv-tests-{hashlib.sha1(str(ROOT).encode()).hexdigest()[:12]}'


def _is_worker(config) -> bool:
    return hasattr(config, 'workerinput')


def _lock_file(name: str):
    LOCKS.mkdir(exist_ok=True)
    return open(LOCKS / name, 'a+')  # noqa: SIM115 (held across hooks)


@contextmanager
def _terminal(config):
    """The real stdout/stderr (warm-up progress lines), whatever pytest captures."""
    capture = config.pluginmanager.getplugin('capturemanager')
    if capture is None:
        yield
        return
    with capture.global_and_fixture_disabled():
        yield


def _warmup(config) -> None:
    """The node path's warm-up (no DDS: it needs no ROS domain)."""
    with _terminal(config):
        subprocess.run([sys.executable, '-m', 'auv_sim.warmup'], check=False)


class _BatchWarmup:
    """`warmup --batch` in a background process that holds `batch.lock` until it exits."""

    def __init__(self) -> None:
        self.proc: subprocess.Popen | None = None

    def start(self, config) -> None:
        lock = _lock_file('batch.lock')
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:  # another worker's warm-up compiles it: wait() waits for that one
            lock.close()
            return
        with _terminal(config):
            # the session's node path ran already; the stamp keeps both parts
            self.proc = subprocess.Popen([sys.executable, '-m', 'auv_sim.warmup', '--batch'],
                                         pass_fds=(lock.fileno(),), cwd=ROOT)
        lock.close()  # the child's copy of the descriptor keeps the lock until it exits

    def wait(self) -> None:
        if self.proc is not None:
            self.proc.wait()
        with _lock_file('batch.lock') as lock:
            fcntl.flock(lock, fcntl.LOCK_SH)  # blocks while any warm-up of this checkout holds it


class _Alone:
    """A readers-writer lock across the xdist workers of this checkout: every test holds
    `run.lock` shared, an `alone` test holds it exclusively; `gate.lock`, taken by both on
    the way in, stops new shared holders while an `alone` test waits for the running ones."""

    @contextmanager
    def hold(self, alone: bool):
        with _lock_file('gate.lock') as gate, _lock_file('run.lock') as run:
            fcntl.flock(gate, fcntl.LOCK_EX)
            try:
                fcntl.flock(run, fcntl.LOCK_EX if alone else fcntl.LOCK_SH)
            finally:
                if not alone:
                    fcntl.flock(gate, fcntl.LOCK_UN)
            try:
                yield
            finally:
                fcntl.flock(run, fcntl.LOCK_UN)
                fcntl.flock(gate, fcntl.LOCK_UN)


_batch = _BatchWarmup()
_alone = _Alone()


def _is_batch(item) -> bool:
    return Path(str(item.path)).name.startswith(BATCH_TESTS)


def pytest_configure(config):
    os.environ['AUV_TEST_LOCKS'] = str(LOCKS)  # harness.domain's claims
    config.addinivalue_line('markers', 'alone: no test of another xdist worker runs beside this one '
                                       '(it compares idle and loaded runs, or scales its load to the machine)')


def pytest_sessionstart(session):
    if not _is_worker(session.config):
        _warmup(session.config)


def pytest_collection_modifyitems(session, config, items):
    """SLOW_FIRST, then the rest, then the files that hold an `alone` test: such a test waits
    for the test the other worker is running to end, and in the middle of the run that may be one of the
    long ones (test_paper's job: minutes of one idle worker); at the end of the run the
    other worker runs short tests or none."""
    rank = {name: i for i, name in enumerate(SLOW_FIRST)}
    alone = {Path(str(it.path)).name for it in items if it.get_closest_marker('alone') is not None}
    items.sort(key=lambda it: (Path(str(it.path)).name in alone,  # stable: file order kept
                               rank.get(Path(str(it.path)).name, len(rank))))


def pytest_collection_finish(session):
    if any(_is_batch(item) for item in session.items):
        _batch.start(session.config)


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item):
    if _is_batch(item):
        _batch.wait()


@pytest.hookimpl(wrapper=True)
def pytest_runtest_protocol(item, nextitem):
    if not os.environ.get('PYTEST_XDIST_WORKER'):
        return (yield)
    alone = item.get_closest_marker('alone') is not None
    if alone:
        _batch.wait()  # nor the batch-core compile
    with _alone.hold(alone):
        return (yield)
