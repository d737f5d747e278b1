"""Reference windows received over ROS, sampled at sensor stamps (ROS-free)."""
from __future__ import annotations

import numpy as np

from auv_control.model.kinematics import wrap_angle


class ReferenceWindows:
    """Keeps the last few windows (times in integer ns) and samples them exactly on the grid,
    with cubic Hermite interpolation between grid points."""

    def __init__(self, keep: int = 4) -> None:
        self.keep = keep
        self.windows: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []

    def add(self, times: np.ndarray, eta: np.ndarray, eta_dot: np.ndarray, eta_ddot: np.ndarray) -> None:
        if len(times) < 1:
            return
        self.windows.append((times, eta, eta_dot, eta_ddot))
        self.windows.sort(key=lambda w: int(w[0][0]))
        del self.windows[:-self.keep]

    def sample(self, t_ns: int) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """(eta_d, eta_d_dot, eta_d_ddot) at t, or None when no window covers t."""
        for times, eta, eta_dot, eta_ddot in reversed(self.windows):
            if not times[0] <= t_ns <= times[-1]:
                continue
            i = int(np.searchsorted(times, t_ns))
            if times[i] == t_ns:
                return eta[i].copy(), eta_dot[i].copy(), eta_ddot[i].copy()
            a, b = i - 1, i
            h = (times[b] - times[a]) * 1e-9
            s = (t_ns - times[a]) * 1e-9 / h
            d = eta[b] - eta[a]
            d[3:] = wrap_angle(d[3:])
            h10, h01, h11 = s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
            pos = eta[a] + h01 * d + h * (h10 * eta_dot[a] + h11 * eta_dot[b])  # cubic Hermite
            vel = (1 - s) * eta_dot[a] + s * eta_dot[b]
            acc = (1 - s) * eta_ddot[a] + s * eta_ddot[b]
            pos[3:] = wrap_angle(pos[3:])
            return pos, vel, acc
        return None
