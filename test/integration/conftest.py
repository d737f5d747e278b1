"""Integration tests: the harness on sys.path, and the test process's own ROS participants
(listeners, probes) on the early-observer Fast DDS profile (docs/runtime.md, "Start-up"): they
exist before the suite they observe, which then discovers them within 0.2 s instead of at
their next 3 s announcement. Set before any participant of this process is made; the node
processes do not inherit it (harness.ros_env)."""
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from harness import DDS_PROFILE_ENV, OBSERVER_PROFILE  # noqa: E402 (the harness is found through sys.path)

os.environ.setdefault(DDS_PROFILE_ENV, OBSERVER_PROFILE)
