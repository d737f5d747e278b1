"""The IAGSTA controller step as a bare numba kernel at one lane (bench/core.py's `_ctrl_loop`),
timed in CPU time of this thread (``time.thread_time``), which moves less with other jobs'
load than the wall time bench/core.py prints: 40 rounds of 50,000 steps, the best and the
median round in us per step. Run it in each checkout in turn to compare two.
Usage: .venv/bin/python bench/controller_cpu.py
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import core as C  # noqa: E402


def main() -> None:
    law = C.GainTable(C.params_from_flat({'axes': list(C.AXES)})).law(C.load_vehicle('leonard'))
    eta = np.array([0.1, -0.1, 0.4, 0.02, -0.03, 0.5])
    eta_dot = np.array([0.05, 0.01, -0.02, 0.01, 0.02, 0.1])
    ref = C.CK.ReferenceSample(np.array([0.0, 0.0, 0.5, 0.0, 0.0, 0.6]), np.zeros(6), np.zeros(6))
    C._ctrl_loop(10, law, ref, eta, eta_dot)  # compile
    n, rounds = 50_000, []
    for _ in range(40):
        t0 = time.thread_time()
        C._ctrl_loop(n, law, ref, eta, eta_dot)
        rounds.append((time.thread_time() - t0) / n * 1e6)
    print(json.dumps({'cpu_us_best': round(min(rounds), 4), 'cpu_us_median': round(float(np.median(rounds)), 4)}))


if __name__ == '__main__':
    main()
