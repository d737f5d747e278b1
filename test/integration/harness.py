"""Helpers for integration tests over real DDS: isolated environment, bringup, a listener."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from collections import defaultdict
from contextlib import contextmanager
from pathlib import Path

from auv_control.nodes.common import DDS_PROFILE_ENV, dds_profile_path

ROOT = Path(__file__).resolve().parents[2]
#: this test process's own participants announce every 0.2 s (conftest.py; docs/runtime.md)
OBSERVER_PROFILE = str(dds_profile_path('early_observer'))
#: Added to every test's domain id, so that two checkouts can run their suites side by side.
DOMAIN_OFFSET = int(os.environ.get('AUV_TEST_DOMAIN_OFFSET', '0'))


_CLAIMED: dict[int, object] = {}


def domain(domain_id: int) -> int:
    """The ROS domain a test's nominal id maps to (see DOMAIN_OFFSET).

    Each test file owns its domains, and pytest-xdist runs a file on one worker
    (`--dist loadfile`, test/conftest.py), so two workers never share a domain. Under xdist a
    domain used in a test is claimed for this worker's life (a lock file per domain): another
    worker using it fails at once, naming it, rather than mixing two tests' messages."""
    d = domain_id + DOMAIN_OFFSET
    if os.environ.get('PYTEST_XDIST_WORKER') and os.environ.get('PYTEST_CURRENT_TEST') and d not in _CLAIMED:
        import fcntl
        locks = Path(os.environ['AUV_TEST_LOCKS'])  # test/conftest.py
        locks.mkdir(exist_ok=True)
        claim = open(locks / f'domain-{d}.lock', 'a+')  # noqa: SIM115 (held until the worker exits)
        try:
            fcntl.flock(claim, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise RuntimeError(f'ROS domain {d} is in use by a test of another xdist worker: give each test '
                               'file its own domains') from None
        _CLAIMED[d] = claim
    return d


def ros_env(domain_id: int) -> dict[str, str]:
    """The environment for ROS processes of one test: own domain, localhost discovery."""
    env = dict(os.environ)
    if env.get(DDS_PROFILE_ENV) == OBSERVER_PROFILE:
        del env[DDS_PROFILE_ENV]  # the test process's own (conftest.py), not the nodes'
    venv = Path(sys.executable).resolve().parent.parent
    env.update(ROS_DOMAIN_ID=str(domain(domain_id)), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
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

    def close(self) -> None:
        import rclpy
        self.running = False
        self.thread.join(timeout=2)
        self.executor.shutdown()
        if self.ready_node is not None:
            self.ready_node.destroy_node()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
