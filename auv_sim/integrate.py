"""Generic fixed-step integrator."""
from __future__ import annotations

from typing import Any, Callable

import numpy as np

Dynamics = Callable[..., np.ndarray]  # f(t, x, *args) -> x_dot


def rk4_step(f: Dynamics, t: float, x: np.ndarray, dt: float, *args: Any) -> np.ndarray:
    """One classical Runge-Kutta 4 step; returns a new state (x is not mutated)."""
    k1 = f(t, x, *args)
    k2 = f(t + 0.5 * dt, x + 0.5 * dt * k1, *args)
    k3 = f(t + 0.5 * dt, x + 0.5 * dt * k2, *args)
    k4 = f(t + dt, x + dt * k3, *args)
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
