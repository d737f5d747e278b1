"""Input validation, sensor-staleness supervision and output guards (ROS-free).

The node shells call these so that nothing non-finite, implausible or out of limit passes
from a sensor to the law, or from the law to a thruster:

* `check_pressure`, `check_imu`: one sample -> cleaned value or the reason it is rejected;
  `imu_reason` is the same IMU test on plain floats (no numpy: a rejection costs about a
  microsecond, and no value, however large, raises a numpy warning).
* `Supervisor`: last accepted stamp (ROS clock) and arrival (steady clock) per sensor; the
  failsafe is active while any sensor is older than the timeout on either clock.
* `hold_wrench`: the failsafe "hold" wrench, buoyancy compensation g(eta) of the nominal model.
* `guard_wrench`, `guard_thrust`, `check_command`: the final guards before publishing.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from auv_control.config.params import SampleLimits
from auv_control.estimation.estimator import depth_from_pressure
from auv_control.model.dynamics import restoring
from auv_control.model.vehicle import VehicleParams

# Why a sample was rejected (counter keys); 'malformed': bytes that are not the message type.
REASONS = ('non_finite', 'quaternion', 'depth', 'range', 'stamp', 'malformed')
SENSORS = ('pressure', 'imu')


def check_pressure(pressure: float, rho: float, gravity: float,
                   limits: SampleLimits) -> tuple[float | None, str | None]:
    """Depth (m) from an absolute pressure (Pa), or (None, reason)."""
    pressure = float(pressure)
    if not math.isfinite(pressure):
        return None, 'non_finite'
    depth = depth_from_pressure(pressure, rho, gravity)
    if not limits.depth_min <= depth <= limits.depth_max:
        return None, 'depth'
    return depth, None


def imu_reason(qw: float, qx: float, qy: float, qz: float, wx: float, wy: float, wz: float,
               fx: float, fy: float, fz: float, limits: SampleLimits) -> tuple[str | None, float]:
    """(why the IMU sample is rejected or None, |q|) on plain floats; see `check_imu`."""
    isfinite = math.isfinite
    if not (isfinite(qw) and isfinite(qx) and isfinite(qy) and isfinite(qz) and isfinite(wx) and isfinite(wy)
            and isfinite(wz) and isfinite(fx) and isfinite(fy) and isfinite(fz)):
        return 'non_finite', 0.0
    n = math.hypot(qw, qx, qy, qz)  # no overflow for huge components
    if abs(n - 1.0) > limits.quat_tolerance:
        return 'quaternion', n
    r, f = limits.max_angular_rate, limits.max_specific_force
    if abs(wx) > r or abs(wy) > r or abs(wz) > r or abs(fx) > f or abs(fy) > f or abs(fz) > f:
        return 'range', n
    return None, n


def check_imu(q: np.ndarray, omega: np.ndarray, f_sp: np.ndarray,
              limits: SampleLimits) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray] | None, str | None]:
    """(unit quaternion [w x y z], body rates (3,), specific force (3,)), or (None, reason).

    A quaternion whose norm is within `quat_tolerance` of 1 is renormalised; a zero or
    non-unit one is rejected.
    """
    q, omega, f_sp = (np.asarray(a, dtype=float) for a in (q, omega, f_sp))
    if q.shape != (4,) or omega.shape != (3,) or f_sp.shape != (3,):
        raise ValueError(f'check_imu: shapes {q.shape}, {omega.shape}, {f_sp.shape} must be (4,), (3,), (3,)')
    why, n = imu_reason(float(q[0]), float(q[1]), float(q[2]), float(q[3]), float(omega[0]), float(omega[1]),
                        float(omega[2]), float(f_sp[0]), float(f_sp[1]), float(f_sp[2]), limits)
    if why is not None:
        return None, why
    return (q / n, omega, f_sp), None


@dataclass
class Supervisor:
    """Sensor freshness and the failsafe state.

    A sensor is stale when its last accepted stamp is older than `timeout` on the ROS clock
    the node uses (sim time in the suite), or when nothing from it arrived for `timeout` on
    the steady clock (the source stopped entirely, so the ROS clock may have stopped too).
    The supervisor arms on the first accepted sample; before that nothing is stale. While
    `hold_steady` is set (the node is itself holding an unanswered sample, e.g. waiting for
    a reference window), the steady-clock test is suspended: in lockstep no new sample can
    arrive until the node answers.

    Attributes:
        timeout: staleness limit (s) on both clocks.
    """

    timeout: float
    last_stamp: dict[str, int] = field(default_factory=dict)      # ns, ROS clock
    last_arrival: dict[str, float] = field(default_factory=dict)  # s, steady clock
    accepted: dict[str, int] = field(default_factory=dict)        # ns, last accepted stamp per sensor
    active: bool = False
    since: float = 0.0          # steady time of the last transition
    entries: int = 0
    stale: tuple[str, ...] = ()

    @property
    def armed(self) -> bool:
        return bool(self.last_stamp)

    def order(self, key: str, t_ns: int) -> str:
        """'new', 'duplicate' (same stamp again: the lockstep handshake) or 'old'."""
        last = self.accepted.get(key)
        if last is None or t_ns > last:
            return 'new'
        return 'duplicate' if t_ns == last else 'old'

    def accept(self, key: str, t_ns: int, steady: float) -> None:
        """Record an accepted sample (arms the supervisor for every sensor)."""
        if not self.armed:
            for k in SENSORS:
                self.last_stamp[k], self.last_arrival[k] = t_ns, steady
        self.last_stamp[key] = max(t_ns, self.last_stamp[key])
        self.accepted[key] = max(t_ns, self.accepted.get(key, t_ns))
        self.last_arrival[key] = steady

    def alive(self, key: str, steady: float) -> None:
        """A duplicate arrived: the source is alive (steady clock only)."""
        if self.armed:
            self.last_arrival[key] = steady

    def ages(self, now_ns: int, steady: float) -> dict[str, tuple[float, float]]:
        """Per sensor (age on the ROS clock, age on the steady clock), s."""
        return {k: ((now_ns - self.last_stamp[k]) * 1e-9, steady - self.last_arrival[k])
                for k in SENSORS if k in self.last_stamp}

    def stale_on_ros_clock(self, now_ns: int) -> tuple[str, ...]:
        """Sensors whose last accepted stamp is older than the timeout at ROS time now_ns."""
        return tuple(k for k, (ros, _) in self.ages(now_ns, 0.0).items() if ros > self.timeout)

    def update(self, now_ns: int, steady: float, hold_steady: bool = False) -> str | None:
        """Re-evaluate; returns 'enter', 'leave' or None."""
        if not self.armed:
            return None
        self.stale = tuple(k for k, (ros, wall) in self.ages(now_ns, steady).items()
                           if ros > self.timeout or (wall > self.timeout and not hold_steady))
        if self.stale and not self.active:
            self.active, self.since = True, steady
            self.entries += 1
            return 'enter'
        if not self.stale and self.active:
            self.active, self.since = False, steady
            return 'leave'
        return None


def hold_wrench(model: VehicleParams, eta: np.ndarray, mask: np.ndarray, limit: np.ndarray) -> np.ndarray:
    """Failsafe 'hold' wrench: the nominal model's gravity and buoyancy g(eta) on the
    controlled axes (so the nominal vehicle neither sinks nor rises), within the limits."""
    tau = np.where(mask, restoring(model, eta), 0.0)
    return np.clip(tau, -limit, limit)


def guard_wrench(tau: np.ndarray, limit: np.ndarray, fallback: np.ndarray | None = None) -> tuple[np.ndarray, bool]:
    """Final guard: (a finite wrench within +-limit, True if it was already one).

    A non-finite wrench becomes `fallback` (zero by default); an out-of-limit one is clipped.
    """
    # the arrays' own methods and minimum/maximum (what np.clip computes): a third of numpy's
    # functions' cost on these 6 and 8 element arrays, at every step of the loop
    tau = np.asarray(tau, dtype=float)
    finite = bool(np.isfinite(tau).all())
    ok = finite and bool((np.abs(tau) <= limit).all())
    if not finite:
        tau = np.zeros(6) if fallback is None else np.asarray(fallback, dtype=float)
    return np.minimum(np.maximum(tau, -limit), limit), ok


def guard_thrust(u: np.ndarray, f_min: np.ndarray, f_max: np.ndarray,
                 failed: tuple[int, ...] = ()) -> tuple[np.ndarray, bool]:
    """Final guard: (thrusts within [f_min, f_max], exactly 0 for failed ones; True if u was
    already so). A non-finite u becomes all zeros."""
    u = np.asarray(u, dtype=float)
    out = np.zeros_like(f_min, dtype=float) if u.shape != np.shape(f_min) or not np.isfinite(u).all() \
        else np.minimum(np.maximum(u, f_min), f_max)
    if failed:
        out[list(failed)] = 0.0
    ok = out.shape == u.shape and bool((out == u).all())
    return out, ok


def check_command(u: np.ndarray, f_min: np.ndarray, f_max: np.ndarray, rel_tol: float = 0.01) -> str | None:
    """Why a thrust command must not reach the thrusters ('shape', 'non_finite', 'oversize':
    beyond a limit by more than rel_tol of it), or None."""
    u = np.asarray(u, dtype=float)
    if u.shape != np.shape(f_min):
        return 'shape'
    if not np.isfinite(u).all():
        return 'non_finite'
    if (u > f_max * (1 + rel_tol) + 1e-9).any() or (u < f_min * (1 + rel_tol) - 1e-9).any():
        return 'oversize'
    return None


__all__ = ['REASONS', 'SENSORS', 'Supervisor', 'check_command', 'check_imu',
           'check_pressure', 'guard_thrust', 'guard_wrench', 'hold_wrench', 'imu_reason']
