"""Shared helpers of the bench scripts: timing statistics, one summary line per figure, --json."""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np


def machine() -> str:
    """Short description of this machine."""
    return f'{os.cpu_count()} cpus, {platform.processor() or platform.machine()}, python {platform.python_version()}'


def parser(doc: str) -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=doc)
    ap.add_argument('--json', default='', help='also write the figures to this JSON file')
    return ap


def per_call_us(f, n: int, repeat: int = 50) -> np.ndarray:
    """Microseconds per call of f over `repeat` batches of n calls."""
    out = np.empty(repeat)
    for i in range(repeat):
        t0 = time.perf_counter()
        for _ in range(n):
            f()
        out[i] = (time.perf_counter() - t0) / n * 1e6
    return out


def report(figures: dict, path: str) -> None:
    """Print one line per figure; write JSON when asked."""
    for name, fig in figures.items():
        print(f'{name}: ' + ', '.join(f'{k} {v:.4g}' if isinstance(v, float) else f'{k} {v}' for k, v in fig.items()))
    if path:
        with open(path, 'w') as fh:
            json.dump({'machine': machine(), 'figures': figures}, fh, indent=2)


ROOT = Path(__file__).resolve().parent.parent


def ros_env(domain_id: int) -> dict[str, str]:
    """Own domain, localhost discovery, this tree importable (as test/integration/harness.py)."""
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONPATH=str(ROOT) + os.pathsep + env.get('PYTHONPATH', ''))
    env.setdefault('AMENT_PREFIX_PATH', str(Path(sys.executable).resolve().parent.parent))
    return env
