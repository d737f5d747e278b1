"""Thruster model: asymmetric saturation and first-order lag."""
from __future__ import annotations

import numpy as np

from auv_sim.vehicle import Thrusters


def thruster_step(thrust: np.ndarray, command: np.ndarray, th: Thrusters, dt: float,
                  failed: np.ndarray | None = None) -> np.ndarray:
    """Actual thrust after dt: exact first-order lag towards the saturated command (N)."""
    target = np.clip(command, th.f_min, th.f_max)
    a = 1.0 - np.exp(-dt / th.time_constant)
    out = thrust + a * (target - thrust)
    if failed is not None:
        out = np.where(failed, 0.0, out)
    return out


def thrust_wrench(B: np.ndarray, thrust: np.ndarray) -> np.ndarray:
    """Body wrench tau = B u of thrusts u."""
    return B @ thrust
