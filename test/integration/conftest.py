"""Integration tests: the harness on sys.path, and the test process's own ROS participants
(listeners, probes) on the early-observer Fast DDS profile (docs/runtime.md, "Start-up"): they
exist before the suite they observe, which then discovers them within 0.2 s instead of at
their next 3 s announcement. Set before any participant of this process is made; the node
processes do not inherit it (harness.ros_env). The ROS domains a test module claimed are given
back when it ends (harness.domain)."""
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import pytest  # noqa: E402
from harness import DDS_PROFILE_ENV, OBSERVER_PROFILE, release_domains  # noqa: E402 (found through sys.path)

os.environ.setdefault(DDS_PROFILE_ENV, OBSERVER_PROFILE)


@pytest.fixture(autouse=True, scope='module')
def _module_domains():
    yield
    release_domains()
