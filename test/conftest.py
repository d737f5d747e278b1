"""Session set-up: numba kernels compiled and cached before any test starts node processes
(a no-op when nothing changed since the last warm-up, e.g. right after `./dev test`'s)."""
import subprocess
import sys


def pytest_sessionstart(session):
    subprocess.run([sys.executable, '-m', 'auv_control.warmup', '--batch', '--suite'], check=False)
