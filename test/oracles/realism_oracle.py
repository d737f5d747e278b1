"""Test oracle of the plant profile's stages (`auv_sim.plant.realism_kernels`, which the
node suite and the batch core run): the thruster chain (the driver's force-to-command map,
deadband compensation, ESC quantisation, the T200-like thrust curve), the transport delay
line, the pressure sensor's sample-and-hold and MS5837-like readings and the gyro bias
random walk, as small pure numpy functions written apart from the kernels. State goes in and
comes out; noise enters as standard normals `z` supplied by the caller."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from auv_control.errors import ConfigError

# --- thrusters --------------------------------------------------------------------------

def command_from_force(force: np.ndarray, f_min: np.ndarray, f_max: np.ndarray) -> np.ndarray:
    """The vehicle driver's map from commanded force (N) to ESC command u in [-1, 1].

    Linear on each side of zero (u = f / f_max forward, f / |f_min| reverse): the driver does
    not know the deadband or the curve's shape, which is part of the model gap.
    """
    f = np.asarray(force, dtype=float)
    u = np.where(f >= 0.0, f / np.asarray(f_max, dtype=float), f / -np.asarray(f_min, dtype=float))
    return np.clip(u, -1.0, 1.0)


def compensate_deadband(u: np.ndarray, deadband: float) -> np.ndarray:
    """A driver's deadband compensation: a non-zero command u in [-1, 1] moved past the
    deadband, sign(u) (deadband + (1 - deadband) |u|); 0 stays 0. Monotone, odd, and maps
    (0, 1] onto (deadband, 1]."""
    u = np.asarray(u, dtype=float)
    return np.where(u == 0.0, 0.0, np.sign(u) * (deadband + (1.0 - deadband) * np.abs(u)))


def quantise(x: np.ndarray, step: float) -> np.ndarray:
    """x rounded to the nearest multiple of step (step 0: x unchanged); error <= step / 2."""
    if step < 0:
        raise ConfigError(f'quantisation step must be >= 0, got {step!r}')
    x = np.asarray(x, dtype=float)
    return x.copy() if step == 0 else np.round(x / step) * step


def thrust_from_command(u: np.ndarray, f_max: np.ndarray, f_min: np.ndarray,
                        deadband: float, exponent: float) -> np.ndarray:
    """Bollard thrust (N) of a T200-like thruster for ESC command u in [-1, 1].

    s = max(|u| - deadband, 0) / (1 - deadband); thrust = f_max s**p forward and
    f_min s**p reverse (f_min < 0, |f_min| < f_max for a T200). Zero inside the deadband,
    continuous, monotone in u.
    """
    u = np.clip(np.asarray(u, dtype=float), -1.0, 1.0)
    s = np.maximum(np.abs(u) - deadband, 0.0) / (1.0 - deadband)
    mag = s ** exponent
    return np.where(u >= 0.0, np.asarray(f_max, dtype=float) * mag, np.asarray(f_min, dtype=float) * mag)


# --- transport delay --------------------------------------------------------------------

@dataclass(frozen=True)
class DelayLine:
    """Ring buffer of the last N samples; `head` indexes the oldest (the next output)."""

    buffer: np.ndarray  # (N, width)
    head: int

    @property
    def n(self) -> int:
        return int(self.buffer.shape[0])


def delay_line(n_samples: int, initial: np.ndarray) -> DelayLine:
    """A line of n_samples whose first n outputs are `initial` (shape (width,))."""
    if isinstance(n_samples, bool) or not isinstance(n_samples, (int, np.integer)) or n_samples < 0:
        raise ConfigError(f'delay line length must be an integer >= 0, got {n_samples!r}')
    init = np.atleast_1d(np.asarray(initial, dtype=float))
    return DelayLine(np.tile(init, (int(n_samples), 1)), 0)


def delay_step(line: DelayLine, x: np.ndarray) -> tuple[np.ndarray, DelayLine]:
    """Push x, pop the sample of N steps ago: y_k = x_{k-N}. Returns (y, new line)."""
    x = np.atleast_1d(np.asarray(x, dtype=float))
    if line.n == 0:
        return x.copy(), line
    if x.shape != line.buffer.shape[1:]:
        raise ConfigError(f'delay line of width {line.buffer.shape[1]} got a sample of shape {x.shape}')
    y = line.buffer[line.head].copy()
    buf = line.buffer.copy()
    buf[line.head] = x
    return y, DelayLine(buf, (line.head + 1) % line.n)


# --- sensors ----------------------------------------------------------------------------

def reading_is_new(k: int, period_steps: int) -> bool:
    """True if the pressure sensor completes a sample at control step k: every step when
    period_steps <= 1, else at k = 0, period_steps, 2 period_steps, ..."""
    return period_steps <= 1 or k % period_steps == 0


def sample_and_hold(held: float, x: float, k: int, period_steps: int) -> float:
    """Zero-order hold of a sensor read every period_steps control steps: x at a sampling
    step (`reading_is_new`), the held value otherwise."""
    return float(x) if reading_is_new(k, period_steps) else float(held)


def pressure_measurement(p: np.ndarray, noise: float, step: float, z: np.ndarray) -> np.ndarray:
    """MS5837-like reading (Pa): true pressure plus noise * z, on the output grid of `step`."""
    return quantise(np.asarray(p, dtype=float) + noise * np.asarray(z, dtype=float), step)


def gyro_bias_step(b: np.ndarray, sigma_rw: float, dt: float, z: np.ndarray) -> np.ndarray:
    """Gyro bias random walk b_{k+1} = b_k + sigma_rw sqrt(dt) z_k (rad/s); Var(b) = sigma_rw^2 t."""
    if not dt > 0:
        raise ConfigError(f'dt must be > 0, got {dt!r}')
    return np.asarray(b, dtype=float) + sigma_rw * math.sqrt(dt) * np.asarray(z, dtype=float)
