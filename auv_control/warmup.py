"""Compile and cache the numba kernels once (``python -m auv_control.warmup``).

``cache=True`` keeps compiled kernels next to their sources, so only the first process after
a fresh checkout (or a kernel edit) pays the compile time. ``./dev`` and the test session run
this first, so node processes started in parallel by tests and the paper job load cached
kernels instead of compiling them concurrently at start-up.
"""
from __future__ import annotations

import sys
import time

import numpy as np

from auv_control.allocation import Allocator
from auv_control.closed_loop import LoopConfig, simulate
from auv_control.params import CONTROLLER_TYPES, params_from_flat
from auv_sim.scenario import load_scenario


def warm(batch: bool = False) -> float:
    """Run every kernel path once on tiny inputs (all scenarios, controllers and estimators);
    returns the wall seconds taken."""
    t0 = time.monotonic()
    for name in ('nominal', 'pushes', 'current', 'parametric', 'thruster_failure'):
        sc = load_scenario(name)
        from auv_sim.vehicle import load_vehicle
        v = load_vehicle(sc.vehicle)
        for ctype in CONTROLLER_TYPES:
            for rate in ('observer', 'levant') if name == 'nominal' else ('observer',):
                cfg = LoopConfig(duration=0.05, seed=sc.seed, initial_eta=tuple(sc.initial_eta),
                                 failed_thrusters=sc.failed_thrusters, depth_rate=rate)
                simulate(v, params_from_flat({**sc.controller, 'controller_type': ctype}), sc.reference(),
                         cfg, disturbance=sc.disturbance())
        th = v.thrusters
        Allocator(th.positions, th.directions, th.f_min, th.f_max).allocate(np.full(6, 1e3))  # bounded path
    if batch:
        from auv_control.batch import BatchCase, simulate_batch
        sc = load_scenario('nominal')
        v = load_vehicle(sc.vehicle)
        cases = [BatchCase(model=v, plant=v, params=params_from_flat({'controller_type': c}), seed=i,
                           disturbance=sc.disturbance()) for i, c in enumerate(CONTROLLER_TYPES)]
        simulate_batch(cases, sc.reference(), LoopConfig(duration=0.05))
    return time.monotonic() - t0


def main() -> int:
    seconds = warm(batch='--batch' in sys.argv)
    print(f'warmup: numba kernels ready ({seconds:.1f} s)', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
