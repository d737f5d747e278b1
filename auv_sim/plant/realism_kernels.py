"""The plant profile's thruster and sensor stages as numba kernels on lane arrays
(component c of vehicle j at c * L + j, `auv_sim.plant.kernels`), written once: the batch
core inlines the ``*_t`` kernels, the simulator node calls the one-vehicle ``*_into`` ones.

The numpy functions of test/oracles/realism_oracle.py are their specification and test oracle
(test/auv_sim/plant/test_realism_kernels.py); docs/realism.md gives the source of every value.
Every stage is skipped when the profile leaves it neutral (`ideal` leaves all neutral), so
a run under `ideal` is the nominal plant, bit for bit.

Delay lines are ring buffers in the caller's state (N slots of one sample each). All lanes
and both paths step once per control period k, so the slot of step k is k % N: no head
index is kept. Slot k % N holds the sample of step k - N, which is output and replaced.
The sensor state of one lane (`sensor_state_len`) is: the held pressure reading (1), the
pressure's latency line (pressure_latency slots of 1), the IMU's latency line (sensor_delay
slots of IMU_WIDTH).
"""
from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit

from auv_control.runtime.jit import JIT_INLINE, node_entries  # numba set-up first
from auv_sim.plant.realism import PlantProfile, delay_samples, pressure_latency

Profile = namedtuple('Profile', ('deadband', 'exponent', 'esc_step', 'thruster_delay', 'pressure_step', 'bias_sd',
                                 'sensor_delay', 'compensate', 'pressure_period', 'pressure_latency'))
"""The profile's hardware at control period dt: deadband, curve exponent, ESC step (T1-T3),
thruster delay in samples (T4), pressure step in Pa (S1), gyro bias step sd sigma_rw
sqrt(dt) (S4), IMU latency in samples (S6), deadband compensation 1.0 or 0.0 (T6), pressure
period in samples (S7; 0 or 1: every step), pressure latency in samples (S8)."""

IMU_WIDTH = 10  # a delayed IMU sample: q (4), omega (3), specific force (3)
BIAS_ROWS = (10, 11, 12)  # rows of the gyro bias normals in a step's noise row (after the 10 white ones)


def profile_record(profile: PlantProfile, dt: float) -> Profile:
    """The kernels' record of `profile` at control period dt."""
    return Profile(float(profile.deadband), float(profile.curve_exponent), float(profile.esc_step),
                   delay_samples(profile.thruster_delay, dt), float(profile.pressure_step),
                   float(profile.gyro_bias_walk) * math.sqrt(dt), delay_samples(profile.sensor_delay, dt),
                   1.0 if profile.deadband_compensation else 0.0, delay_samples(profile.pressure_period, dt),
                   delay_samples(pressure_latency(profile), dt))


def sensor_state_len(prof: Profile) -> int:
    """Floats of sensor state per lane: held pressure, pressure latency line, IMU latency line."""
    return 1 + prof.pressure_latency + prof.sensor_delay * IMU_WIDTH


# --- thrusters: force -> ESC command (deadband compensation) -> quantise -> delay -> thrust
# [docs/realism.md T1-T4, T6] ---

@njit(**JIT_INLINE)
def curve_active_k(prof):
    """True if the command map, the ESC grid or the thrust curve is not neutral."""
    return prof.deadband > 0.0 or prof.exponent != 1.0 or prof.esc_step > 0.0


@njit(**JIT_INLINE)
def command_from_force_k(f, f_min, f_max):
    """The driver's linear map of force f (N) to ESC command u in [-1, 1] (`realism_oracle.command_from_force`)."""
    u = f / f_max if f >= 0.0 else f / -f_min
    return min(max(u, -1.0), 1.0)


@njit(**JIT_INLINE)
def compensate_deadband_k(u, deadband):
    """u moved past the deadband, sign(u) (deadband + (1 - deadband) |u|); 0 stays 0
    (`realism_oracle.compensate_deadband`)."""
    if u == 0.0:
        return 0.0
    m = deadband + (1.0 - deadband) * abs(u)
    return m if u > 0.0 else -m


@njit(**JIT_INLINE)
def quantise_k(x, step):
    """x on the grid of step, nearest, ties to even (`realism_oracle.quantise`); step 0: x."""
    return x if step == 0.0 else np.rint(x / step) * step


@njit(**JIT_INLINE)
def thrust_from_command_k(u, f_min, f_max, deadband, exponent):
    """T200-like bollard thrust of command u (`realism_oracle.thrust_from_command`): zero within the
    deadband, F s^p beyond, s = (|u| - deadband) / (1 - deadband), F = f_max or f_min."""
    u = min(max(u, -1.0), 1.0)
    mag = (max(abs(u) - deadband, 0.0) / (1.0 - deadband)) ** exponent
    return f_max * mag if u >= 0.0 else f_min * mag


@njit(**JIT_INLINE)
def thruster_chain_t(prof, cmd, f_min, f_max, buf, k, target, L):
    """Thrust targets of the first-order lag (n L) for the commanded forces cmd (n L) at step
    k: ESC command (moved past the deadband if prof.compensate) on its grid, delayed by
    prof.thruster_delay steps in buf (N n L; zero commands at the start), thrust curve. A
    neutral stage is skipped (ideal: target = cmd)."""
    curve = curve_active_k(prof)
    N = prof.thruster_delay
    o = (k % N) * f_min.shape[0] * L if N > 0 else 0
    for i in range(f_min.shape[0]):
        for j in range(L):
            ij = i * L + j  # thruster i of vehicle j
            x = cmd[ij]
            if curve:
                x = command_from_force_k(x, f_min[i], f_max[i])
                if prof.compensate > 0.0:
                    x = compensate_deadband_k(x, prof.deadband)
                x = quantise_k(x, prof.esc_step)
            if N > 0:  # transport delay: out x_{k-N}, in x_k
                x, buf[o + ij] = buf[o + ij], x
            if curve:
                x = thrust_from_command_k(x, f_min[i], f_max[i], prof.deadband, prof.exponent)
            target[ij] = x


@njit(**JIT_INLINE)
def thruster_chain_into(prof, cmd, f_min, f_max, buf, k, target):
    """`thruster_chain_t` for one vehicle."""
    thruster_chain_t(prof, cmd, f_min, f_max, buf, k, target, 1)


# --- sensors: pressure grid, gyro bias random walk, pressure hold and latency, IMU latency
# [docs/realism.md S1, S4, S6-S8] ---

@njit(**JIT_INLINE)
def _swap(a, buf, o):
    """a and buf[o:o + len(a)] exchanged."""
    for c in range(a.shape[0]):
        a[c], buf[o + c] = buf[o + c], a[c]


@njit(**JIT_INLINE)
def _store(a, buf, o):
    """buf[o:o + len(a)] = a."""
    for c in range(a.shape[0]):
        buf[o + c] = a[c]


@njit(**JIT_INLINE)
def sensor_chain_t(prof, p, q, omega, f, n_bias, bias, buf, k, L):
    """In place, the samples of step k (lane arrays: pressure p (L), attitude q (4 L), rates
    omega (3 L), specific force f (3 L)): p on the ADC grid prof.pressure_step (S1); omega plus
    the gyro bias b_k, then b_{k+1} = b_k + sigma_rw sqrt(dt) z_k with z = n_bias (3 L) (S4,
    `realism_oracle.gyro_bias_step`); p held between the sensor's readings, a new one at every
    prof.pressure_period-th step (S7, `realism_oracle.sample_and_hold`: the noise of the reading is
    that of its own step), then delayed by prof.pressure_latency steps (S8); the IMU sample
    delayed by prof.sensor_delay steps (S6). State in buf (`sensor_state_len` L); a latency
    line is filled with the sample of step 0 at k = 0."""
    if prof.pressure_step > 0.0:
        for j in range(L):
            p[j] = quantise_k(p[j], prof.pressure_step)
    if prof.bias_sd > 0.0:
        for j in range(3 * L):
            omega[j] = omega[j] + bias[j]
            bias[j] = bias[j] + prof.bias_sd * n_bias[j]
    P = prof.pressure_period
    if P > 1:  # zero-order hold: buf[0:L] holds the last completed reading
        if k % P == 0:
            for j in range(L):
                buf[j] = p[j]
        else:
            for j in range(L):
                p[j] = buf[j]
    N = prof.pressure_latency
    if N > 0:
        if k == 0:
            for s in range(N):
                _store(p, buf, (1 + s) * L)
        _swap(p, buf, (1 + k % N) * L)
    N = prof.sensor_delay
    if N > 0:
        o0 = (1 + prof.pressure_latency) * L
        if k == 0:
            for s in range(N):
                o = o0 + s * IMU_WIDTH * L
                _store(q, buf, o)
                _store(omega, buf, o + 4 * L)
                _store(f, buf, o + 7 * L)
        o = o0 + (k % N) * IMU_WIDTH * L
        _swap(q, buf, o)
        _swap(omega, buf, o + 4 * L)
        _swap(f, buf, o + 7 * L)


@njit(**JIT_INLINE)
def sensor_chain_into(prof, p, q, omega, f, n_bias, bias, buf, k):
    """`sensor_chain_t` for one vehicle (p of shape (1,))."""
    sensor_chain_t(prof, p, q, omega, f, n_bias, bias, buf, k, 1)


node_entries(globals(), ('thruster_chain_into', 'sensor_chain_into'))
