"""Thruster model: asymmetric saturation and first-order lag."""
from __future__ import annotations

import numpy as np

from auv_control.model.vehicle import Thrusters
from auv_sim.plant import kernels as K


def thruster_step(thrust: np.ndarray, command: np.ndarray, th: Thrusters, dt: float,
                  failed: np.ndarray | None = None) -> np.ndarray:
    """Actual thrust after dt: exact first-order lag towards the saturated command (N)."""
    f = np.ascontiguousarray
    n = th.n
    out = np.empty(n)
    fl = np.zeros(n, dtype=bool) if failed is None else np.broadcast_to(np.asarray(failed, dtype=bool), (n,))
    K.thruster_step_into(f(np.broadcast_to(np.asarray(thrust, dtype=float), (n,))),
                         f(np.broadcast_to(np.asarray(command, dtype=float), (n,))),
                         f(np.broadcast_to(th.f_min, (n,)), dtype=float),
                         f(np.broadcast_to(th.f_max, (n,)), dtype=float),
                         f(np.broadcast_to(th.time_constant, (n,)), dtype=float), float(dt), f(fl), out)
    return out


def thrust_wrench(B: np.ndarray, thrust: np.ndarray) -> np.ndarray:
    """Body wrench tau = B u of thrusts u."""
    out = np.empty(6)
    K.thrust_wrench_into(np.ascontiguousarray(B, dtype=float), np.ascontiguousarray(thrust, dtype=float), out)
    return out
