"""Helpers for integration tests over real DDS: isolated environment, bringup, a listener."""
from __future__ import annotations

import fcntl
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections import defaultdict
from contextlib import contextmanager
from pathlib import Path
from typing import IO

from auv_control.nodes.common import DDS_PROFILE_ENV, dds_profile_path

ROOT = Path(__file__).resolve().parents[2]
#: this test process's own participants announce every 0.2 s (conftest.py; docs/runtime.md)
OBSERVER_PROFILE = str(dds_profile_path('early_observer'))
#: machine-wide: every test process of every checkout claims its ROS domains here
DOMAIN_LOCKS = Path(tempfile.gettempdir()) / 'auv-test-ros-domains'
#: the domain ids a test may get: below 30 are the defaults of a user's own runs (0, the paper
#: job's 1-6, the warm-up's 29), 100-119 the benchmarks'; above 101 a domain's DDS ports reach
#: Linux's ephemeral port range
DOMAIN_POOL = range(30, 100)
#: s a released domain rests before another test takes it (its processes' last packets)
DOMAIN_REST = 5.0

_CLAIMED: dict[int, tuple[int, list[IO[str]]]] = {}  # a test's nominal id -> (its first domain, the locks held)


def _claim(d: int) -> IO[str] | None:
    """The lock of domain d, taken without waiting, or None (held elsewhere, or resting)."""
    claim = open(DOMAIN_LOCKS / f'domain-{d}.lock', 'a+')  # noqa: SIM115 (held until released)
    try:
        fcntl.flock(claim, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        claim.close()
        return None
    claim.seek(0)
    released = claim.read().strip()  # the wall time of its last release
    if released and time.time() - float(released) < DOMAIN_REST:
        claim.close()
        return None
    return claim


def domain(domain_id: int, span: int = 1) -> int:
    """The ROS domain a test's nominal id stands for: a free one, claimed for this process.

    A test names its domains by small nominal ids; the first use of an id claims the first
    ``span`` consecutive domains of DOMAIN_POOL that no other process holds (one lock file per
    domain in DOMAIN_LOCKS, taken without waiting) and returns the first: a job that puts its
    runs on the domains after its own (the paper job: ``ROS_DOMAIN_ID + 1 + i``) asks for them
    all. So two tests of any xdist worker or any checkout never share a domain. The claims are
    released at the end of each test module (`release_domains`, test/integration/conftest.py)."""
    if domain_id in _CLAIMED:
        first, locks = _CLAIMED[domain_id]
        assert len(locks) >= span, f'nominal domain {domain_id} was claimed with a span of {len(locks)}'
        return first
    DOMAIN_LOCKS.mkdir(exist_ok=True)
    for first in range(DOMAIN_POOL.start, DOMAIN_POOL.stop - span + 1):
        locks: list[IO[str]] = []
        for d in range(first, first + span):
            claim = _claim(d)
            if claim is None:
                break
            locks.append(claim)
        if len(locks) == span:
            _CLAIMED[domain_id] = (first, locks)
            return first
        for claim in locks:
            claim.close()
    raise RuntimeError(f'no {span} free ROS domains in {DOMAIN_POOL}: other test processes hold them ({DOMAIN_LOCKS})')


def release_domains() -> None:
    """Give back every domain this process claimed (each rests DOMAIN_REST s before reuse)."""
    for _first, locks in _CLAIMED.values():
        for claim in locks:
            claim.seek(0)
            claim.truncate()
            claim.write(f'{time.time():.3f}')
            claim.close()
    _CLAIMED.clear()


def ros_env(domain_id: int, span: int = 1) -> dict[str, str]:
    """The environment for ROS processes of one test: own domain (`domain`), localhost discovery."""
    env = dict(os.environ)
    if env.get(DDS_PROFILE_ENV) == OBSERVER_PROFILE:
        del env[DDS_PROFILE_ENV]  # the test process's own (conftest.py), not the nodes'
    venv = Path(sys.executable).resolve().parent.parent
    env.update(ROS_DOMAIN_ID=str(domain(domain_id, span)), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONPATH=str(ROOT) + os.pathsep + env.get('PYTHONPATH', ''))
    if 'AMENT_PREFIX_PATH' not in env:
        env['AMENT_PREFIX_PATH'] = str(venv)
    return env


def use_domain(domain_id: int) -> None:
    """Put this test process on its own domain (call before rclpy.init)."""
    os.environ.update(ros_env(domain_id))


def _sigint_default() -> None:
    """In the child before exec: SIGINT to its default. A child inherits an ignored SIGINT, and
    Python then installs no KeyboardInterrupt handler: an earlier test in this worker may have
    left it ignored (`STOP.closing()` ignores it in a process past its clean stop), and a bringup
    started so ignored `stop_bringup`'s SIGINT and ran on past its 30 s."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def bringup(*args: str, domain_id: int, log_dir: Path, timeout: float = 300.0,
            wait: tuple[str, ...] = ('--wait-for', 'test_listener')) -> subprocess.CompletedProcess:
    """Run the bringup to completion; the first step waits for the test's listener node."""
    cmd = [sys.executable, '-m', 'auv_sim.cli.bringup', '--log-dir', str(log_dir), *wait, *args]
    return subprocess.run(cmd, env=ros_env(domain_id), cwd=ROOT, capture_output=True, text=True, timeout=timeout,
                          preexec_fn=_sigint_default)


def start_bringup(*args: str, domain_id: int, log_dir: Path) -> subprocess.Popen:
    cmd = [sys.executable, '-m', 'auv_sim.cli.bringup', '--log-dir', str(log_dir), *args]
    return subprocess.Popen(cmd, env=ros_env(domain_id), cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=_sigint_default)


def stop_bringup(proc: subprocess.Popen, timeout: float = 30.0) -> None:
    """SIGINT a bringup that is still running and wait for it (its children stop with it)."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=timeout)


@contextmanager
def bringup_session(proc: subprocess.Popen, lis: Listener):
    """Stop the bringup and close the listener however the block ends."""
    try:
        yield
    finally:
        stop_bringup(proc)
        lis.close()


def run_to_end(proc: subprocess.Popen, timeout: float = 180.0, drain: float = 0.5) -> int:
    """Wait for the bringup to finish, then let the listener take the last messages."""
    code = proc.wait(timeout=timeout)
    time.sleep(drain)
    return code


LISTENER_DEPTH = 10_000  # samples kept per topic for a listener that falls behind


class Listener:
    """A test-side node spinning in a thread that stores every message of the given topics.

    Its subscriptions live on node ``<name>_sub``; the node ``name`` (what a test passes to
    ``--wait-for``) appears only once every subscription has matched a publisher (or after
    ``ready_timeout``), so a simulator waiting for it starts after discovery, not before.
    """

    def __init__(self, topics: dict[str, type], name: str = 'test_listener', ready_timeout: float = 60.0) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(f'{name}_sub', context=self.context)
        self.name = name
        self.ready_node = None
        self.ready_deadline = time.monotonic() + ready_timeout
        self.msgs: dict[str, list] = defaultdict(list)
        self.lock = threading.Lock()
        self.subs = []
        # deep enough that a listener starved of CPU for seconds drops nothing (a run's length)
        deep = QoSProfile(depth=LISTENER_DEPTH, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)
        # the latched reference as deep too: a depth-1 reader lagging by one window (1 s) under
        # load overwrites the unread one (a CI run lost one of 4 replayed windows so)
        latched = QoSProfile(depth=LISTENER_DEPTH, history=HistoryPolicy.KEEP_LAST,
                             reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        for topic, mtype in topics.items():
            qos = latched if topic == 'reference' else deep
            self.subs.append(self.node.create_subscription(mtype, topic, self._cb(topic), qos))
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.running = True
        self.thread.start()

    def _check_ready(self) -> None:
        import rclpy
        if self.ready_node is not None:
            return
        if all(s.get_publisher_count() > 0 for s in self.subs) or time.monotonic() > self.ready_deadline:
            self.ready_node = rclpy.create_node(self.name, context=self.context)
            self.executor.add_node(self.ready_node)

    def _cb(self, topic):
        def store(msg):
            with self.lock:
                self.msgs[topic].append(msg)
        return store

    def _spin(self):
        while self.running and self.context.ok():
            self._check_ready()
            self.executor.spin_once(timeout_sec=0.05)

    def get(self, topic: str) -> list:
        with self.lock:
            return list(self.msgs[topic])

    def wait_for(self, topic: str, count: int = 1, timeout: float = 20.0) -> list:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if len(self.get(topic)) >= count:
                return self.get(topic)
            time.sleep(0.02)
        raise TimeoutError(f'{topic}: fewer than {count} messages within {timeout} s')

    def drain(self, quiet: float = 0.5, timeout: float = 60.0) -> None:
        """Wait until no message has arrived for `quiet` s (at most `timeout` s): a listener
        starved of CPU while the graph ran takes what its reader still holds before `close`."""
        deadline = time.monotonic() + timeout
        seen, since = -1, time.monotonic()
        while time.monotonic() < deadline:
            with self.lock:
                n = sum(map(len, self.msgs.values()))
            if n != seen:
                seen, since = n, time.monotonic()
            elif time.monotonic() - since >= quiet:
                return
            time.sleep(0.05)

    def close(self) -> None:
        import rclpy
        self.running = False
        self.thread.join(timeout=2)
        self.executor.shutdown()
        if self.ready_node is not None:
            self.ready_node.destroy_node()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
