"""Pressure and IMU models (SI units; pressure absolute Pa)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from auv_control.config.schema import check_bounds, spec
from auv_sim.plant import kernels as K


@dataclass(frozen=True)
class SensorNoise:
    """Standard deviations of white sensor noise (the simulator's ``noise.*`` parameters)."""

    pressure: float = spec(20.0, 'Pressure noise std (20 Pa: 2 mm of fresh water)', lo=0.0, hi=1e4, units='Pa',
                           read_only=True)
    attitude: float = spec(0.002, 'Attitude noise std per Euler angle', lo=0.0, hi=1.0, units='rad',
                           read_only=True)
    gyro: float = spec(0.002, 'Gyro noise std', lo=0.0, hi=10.0, units='rad/s', read_only=True)
    accel: float = spec(0.02, 'Accelerometer noise std', lo=0.0, hi=100.0, units='m/s^2', read_only=True)

    def __post_init__(self) -> None:
        check_bounds(self)


class NormalSource(Protocol):
    """Where the sensor functions draw their standard normals: ``np.random.Generator`` or a
    `NoiseStream`."""

    def standard_normal(self, size: Any = None) -> Any: ...


class NoiseStream:
    """Counter-based standard normals (`kernels.normals_into`) behind the one method of
    ``np.random.Generator`` the sensor functions use; the batch core draws the same stream
    inside its kernel (draw i of seed s is the same number on either path)."""

    def __init__(self, seed: int) -> None:
        self.key = np.uint64(K.stream_key_k(int(seed)))
        self.count = 0  # draws so far

    def standard_normal(self, size: int | None = None):
        out = np.empty(1 if size is None else int(size))
        K.normals_into(self.key, self.count, out)
        self.count += out.shape[0]
        return float(out[0]) if size is None else out


def pressure_reading(z: float, rho: float, gravity: float, noise: float, rng: NormalSource) -> float:
    """Absolute pressure p_atm + rho g z (+ noise), Pa."""
    return K.pressure_k(float(z), float(rho), float(gravity), float(noise),
                        rng.standard_normal() if noise > 0 else 0.0)


@dataclass(frozen=True)
class ImuReading:
    """Orientation [w x y z] body -> NED, body rates (rad/s), specific force (m/s^2)."""

    orientation: np.ndarray
    angular_velocity: np.ndarray
    linear_acceleration: np.ndarray


def imu_reading(x: np.ndarray, f_specific: np.ndarray, noise: SensorNoise, rng: NormalSource,
                heading: float | None = None) -> ImuReading:
    """IMU sample of plant state x with white noise on attitude (yaw std `heading`, None: the
    roll and pitch one), rates and accelerations."""
    head = noise.attitude if heading is None else float(heading)
    n = np.zeros(9)
    if noise.attitude > 0 or head > 0:
        n[0:3] = rng.standard_normal(3)
    n[3:6] = rng.standard_normal(3)
    n[6:9] = rng.standard_normal(3)
    q, omega, acc = np.empty(4), np.empty(3), np.empty(3)
    K.imu_into(np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(f_specific, dtype=float),
               float(noise.attitude), head, float(noise.gyro), float(noise.accel), n, q, omega, acc)
    return ImuReading(q, omega, acc)
