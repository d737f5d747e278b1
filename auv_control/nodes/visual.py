"""Visualisation geometry, ROS-free: thrust arrows and the reference path ahead."""
from __future__ import annotations

import numpy as np

ARROW_SCALE = 0.01  # m of arrow per N of thrust (51.5 N: 0.515 m)


def thrust_arrows(positions: np.ndarray, directions: np.ndarray, thrust: np.ndarray,
                  scale: float = ARROW_SCALE) -> np.ndarray:
    """(n, 2, 3) arrow start and end points in base_link_fsd: from each thruster's position
    along the force it exerts on the vehicle, f_i = u_i d_i (a negative thrust points back)."""
    positions = np.asarray(positions, dtype=float)
    u = np.asarray(thrust, dtype=float)
    if u.shape != (len(positions),):
        raise ValueError(f'thrust has shape {u.shape}, expected ({len(positions)},)')
    return np.stack([positions, positions + scale * u[:, None] * np.asarray(directions, dtype=float)], axis=1)


def path_times(t0_ns: int, horizon_ns: int, step_ns: int) -> np.ndarray:
    """Grid times t0, t0 + step, ..., t0 + horizon (int ns) of the path ahead."""
    if step_ns <= 0 or horizon_ns < 0:
        raise ValueError(f'path step {step_ns} ns must be > 0 and horizon {horizon_ns} ns >= 0')
    return t0_ns + np.arange(horizon_ns // step_ns + 1, dtype=np.int64) * step_ns
