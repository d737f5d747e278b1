"""Core step benchmarks: IAGSTA controller step (6 axes) and plant RK4 step, us per step.

Two figures each: the public Python function (what the ROS nodes call: argument checks and
array allocation around the kernel) and the bare numba kernel in a compiled loop.
Usage: .venv/bin/python bench/core.py [--json out.json]
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
from numba import njit

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import parser, per_call_us, report  # noqa: E402

from auv_control.config.params import AXES, params_from_flat  # noqa: E402
from auv_control.control import law_kernels as CK  # noqa: E402
from auv_control.control.law import GainTable, control_step, initial_state  # noqa: E402
from auv_control.model.vehicle import load_vehicle  # noqa: E402
from auv_sim.plant import kernels as SK  # noqa: E402
from auv_sim.plant.plant import initial_state as plant_initial_state  # noqa: E402
from auv_sim.plant.plant import plant_step  # noqa: E402


@njit  # not cached: a cache here would not see edits of the kernels it calls
def _plant_loop(n, x, pv, tau, h):
    out, K, z = np.empty(13), np.empty(52), np.zeros(3)
    for _ in range(n):
        SK.plant_step_into(x, pv, tau, h, z, z, out, K)
    return out


@njit  # not cached: a cache here would not see edits of the kernels it calls
def _ctrl_loop(n, law, ref, eta, eta_dot):
    state = CK.LawState(np.ones(6), np.zeros(6), np.zeros(6))
    nxt = CK.LawState(np.empty(6), np.empty(6), np.empty(6))
    inner = np.empty((6, 6))
    out = CK.LawOut(np.empty(6), CK.LawInternals(inner[0], inner[1], inner[2], inner[3], inner[4], inner[5]),
                    np.empty(6), np.empty(7))
    for _ in range(n):
        CK.control_step_into(law, ref, eta, eta_dot, state, nxt, out, 0.01, True)
    return out.tau


def _kernel_us(f, n, *args, repeat=50):
    f(10, *args)
    out = np.empty(repeat)
    for i in range(repeat):
        t0 = time.perf_counter()
        f(n, *args)
        out[i] = (time.perf_counter() - t0) / n * 1e6
    return out


def main() -> None:
    args = parser(__doc__).parse_args()
    v = load_vehicle('leonard')
    p = params_from_flat({'axes': list(AXES)})
    table, st = GainTable(p), initial_state(p)
    eta = np.array([0.1, -0.1, 0.4, 0.02, -0.03, 0.5])
    eta_dot = np.array([0.05, 0.01, -0.02, 0.01, 0.02, 0.1])
    ref = (np.array([0.0, 0.0, 0.5, 0.0, 0.0, 0.6]), np.zeros(6), np.zeros(6))
    x = plant_initial_state(eta, eta_dot)
    tau = np.array([5.0, -2.0, 3.0, 0.5, -0.3, 0.8])
    control_step(table, v, ref, eta, eta_dot, st, 0.01)
    plant_step(x, v, tau, 0.005)
    figs = {}
    for name, us in (
        ('controller step IAGSTA 6 axes, Python API',
         per_call_us(lambda: control_step(table, v, ref, eta, eta_dot, st, 0.01), 200)),
        ('controller step IAGSTA 6 axes, kernel', _kernel_us(_ctrl_loop, 20000, table.law(v),
                                                              CK.ReferenceSample(*ref), eta, eta_dot)),
        ('plant RK4 step, Python API', per_call_us(lambda: plant_step(x, v, tau, 0.005), 200)),
        ('plant RK4 step, kernel', _kernel_us(_plant_loop, 20000, x, v.pv, tau, 0.005)),
    ):
        figs[name] = {'median_us': float(np.median(us)), 'p99_us': float(np.percentile(us, 99))}
    report(figs, args.json)


if __name__ == '__main__':
    main()
