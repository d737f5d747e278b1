"""Plant profiles: how the simulated vehicle differs from the controller's model.

`ideal` is the plant the controller assumes, for any vehicle; `pool` is Leonard in the paper's
test tank (config/profiles/pool.yaml, `vehicle: leonard`, every value sourced in
docs/realism.md). A profile that names its vehicle is refused for any other
(`check_vehicle`). This module is numpy only and holds small pure functions: per-seed
hydrodynamic draws (uniform or log-uniform factors), the plant's thrusters, the samples of a
transport delay and a run's sensor noise levels. The stages themselves (thruster chain,
delay lines, sensor sample-and-hold and bias) are `auv_sim.plant.realism_kernels`, which the
node suite and the batch core run; they take their noise as standard normals from the same
counter-based streams (plant_kernels.normals_into) and agree sample for sample.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from auv_control.errors import ConfigError
from auv_control.model.vehicle import Thrusters, VehicleParams

__all__ = [
    'DAMPING_DISTRIBUTIONS', 'IDEAL', 'PLANT_STREAM', 'PlantProfile', 'check_vehicle', 'damping_factor',
    'delay_samples', 'draw_plant', 'heading_noise', 'load_profile', 'plant_rng', 'plant_thrusters',
    'pressure_latency', 'profile_from_config', 'sensor_noise',
]

DAMPING_DISTRIBUTIONS = ('uniform', 'loguniform')

# Spawn key of the plant-draw stream: SeedSequence(seed, spawn_key=(PLANT_STREAM,)) is
# independent of every other stream made from the same seed (sensor noise, disturbances).
PLANT_STREAM = 0x706C616E74  # 'plant'

_STR_FIELDS = ('name', 'vehicle', 'damping_distribution')
_BOOL_FIELDS = ('deadband_compensation',)
_NULLABLE = ('vehicle', 'thruster_lag', 'pressure_latency')

# Layout of the unit draws, fixed so that changing one band never reshuffles the others.
_N_UNIT = 6 + 6 + 6 + 3 + 3 + 1  # added mass, linear, quadratic damping, r_g, r_b, buoyancy


@dataclass(frozen=True)
class PlantProfile:
    """How the plant departs from the nominal model (SI units; bands are half-widths).

    Hydrodynamic bands are drawn once per seed (`draw_plant`); thruster and sensor fields are
    fixed properties of the hardware. `None` noise fields keep the scenario's own noise.
    `vehicle` names the preset the profile models (None: any, as `ideal`).
    """

    name: str = 'ideal'
    vehicle: str | None = None             # the vehicle preset this profile models (None: any)
    # hydrodynamics, drawn per seed: value = nominal * (1 + band * U(-1, 1)) per DOF; the
    # damping under `loguniform`: nominal * exp(band * U(-1, 1)), a factor in [1/a, a], a = e^band
    added_mass_band: float = 0.0           # relative, M_A diagonal
    linear_damping_band: float = 0.0       # relative (uniform) or natural log (loguniform), D_l diagonal
    quadratic_damping_band: float = 0.0    # relative (uniform) or natural log (loguniform), D_q diagonal
    damping_distribution: str = 'uniform'  # 'uniform' | 'loguniform': the damping bands' distribution
    r_g_band: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m, CG offset per axis
    r_b_band: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m, CB offset per axis
    buoyancy_range: tuple[float, float] = (0.0, 0.0)        # N, U(lo, hi) added to B - W
    # thrusters (normalised ESC command u in [-1, 1], u = (pwm - 1500 us) / 400 us)
    deadband: float = 0.0                  # |u| <= deadband gives no thrust
    curve_exponent: float = 1.0            # thrust ~ s**p beyond the deadband
    esc_step: float = 0.0                  # command resolution (0: continuous)
    thruster_delay: float = 0.0            # s, transport delay before the first-order lag
    thruster_lag: float | None = None      # s, first-order lag time constant (None: the preset's)
    deadband_compensation: bool = False    # True: the driver shifts a non-zero command past the deadband
    # sensors
    pressure_step: float = 0.0             # Pa, output resolution (0: continuous)
    pressure_noise: float | None = None    # Pa, white noise std (None: scenario's)
    pressure_period: float = 0.0           # s between new pressure readings (0: every control step)
    pressure_latency: float | None = None  # s from the pressure's sampling to its reading (None: sensor_delay)
    attitude_noise: float | None = None    # rad, roll and pitch noise std (None: scenario's)
    heading_noise: float | None = None     # rad, yaw noise std (None: the roll and pitch one)
    gyro_noise: float | None = None        # rad/s, white noise std (None: scenario's)
    gyro_bias_walk: float = 0.0            # rad/s/sqrt(s), bias random walk intensity
    sensor_delay: float = 0.0              # s, latency of the IMU readings (and of the pressure if
                                           # pressure_latency is None)

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in _STR_FIELDS:
                if v is None and f.name == 'vehicle':
                    continue
                if not isinstance(v, str) or not v:
                    raise ConfigError(f'plant profile: {f.name} must be a non-empty string, got {v!r}')
                continue
            if f.name in _BOOL_FIELDS:
                if not isinstance(v, (bool, np.bool_)):
                    raise ConfigError(f'plant profile {self.name!r}: {f.name} must be true or false, got {v!r}')
                continue
            if v is None:
                continue
            a = np.asarray(v, dtype=float)
            if not np.all(np.isfinite(a)):
                raise ConfigError(f'plant profile {self.name!r}: {f.name} must be finite, got {v!r}')
            if f.name != 'buoyancy_range' and np.any(a < 0):
                raise ConfigError(f'plant profile {self.name!r}: {f.name} must be >= 0, got {v!r}')
        if self.damping_distribution not in DAMPING_DISTRIBUTIONS:
            raise ConfigError(f'plant profile {self.name!r}: damping_distribution must be one of '
                              f'{DAMPING_DISTRIBUTIONS}, got {self.damping_distribution!r}')
        relative = ('added_mass_band', 'deadband') + (
            ('linear_damping_band', 'quadratic_damping_band') if self.damping_distribution == 'uniform' else ())
        for key in relative:
            if getattr(self, key) >= 1.0:
                raise ConfigError(f'plant profile {self.name!r}: {key} must be < 1, got {getattr(self, key)!r}')
        if self.curve_exponent <= 0:
            raise ConfigError(f'plant profile {self.name!r}: curve_exponent must be > 0, got {self.curve_exponent!r}')
        lo, hi = self.buoyancy_range
        if lo > hi:
            raise ConfigError(f'plant profile {self.name!r}: buoyancy_range needs lo <= hi, '
                              f'got {self.buoyancy_range!r}')
        if self.thruster_lag is not None and not self.thruster_lag > 0:
            raise ConfigError(f'plant profile {self.name!r}: thruster_lag must be > 0 s (or null), '
                              f'got {self.thruster_lag!r}')

    @property
    def draws_hydrodynamics(self) -> bool:
        """True if any per-seed band is non-zero (else the plant is the nominal model)."""
        return bool(self.added_mass_band or self.linear_damping_band or self.quadratic_damping_band
                    or any(self.r_g_band) or any(self.r_b_band) or any(self.buoyancy_range))


IDEAL = PlantProfile()


def check_vehicle(profile: PlantProfile, vehicle: str) -> None:
    """Refuse a profile for a vehicle it does not model (ConfigError); `vehicle: None` fits any."""
    if profile.vehicle is not None and profile.vehicle != vehicle:
        raise ConfigError(f'plant profile {profile.name!r} models the vehicle {profile.vehicle!r}, not {vehicle!r}: '
                          f"its bands, thrusters and sensors are that vehicle's; use a profile written for "
                          f'{vehicle!r} (config/profiles/, `vehicle: {vehicle}`) or `ideal`')


# --- loading ------------------------------------------------------------------------

_TUPLE_FIELDS = {'r_g_band': 3, 'r_b_band': 3, 'buoyancy_range': 2}


def profile_from_config(cfg: Mapping, where: str = '<config>') -> PlantProfile:
    """Build and validate a PlantProfile from a mapping (keys are the field names)."""
    if not isinstance(cfg, Mapping):
        raise ConfigError(f'{where}: a plant profile must be a mapping')
    known = {f.name for f in fields(PlantProfile)}
    unknown = sorted(set(cfg) - known - {'source'})
    if unknown:
        raise ConfigError(f'{where}: unknown key(s) {unknown!r}; known: {sorted(known)!r}')
    vals: dict[str, Any] = {'name': str(cfg.get('name', Path(where).stem))}
    for key, v in cfg.items():
        if key in ('name', 'source'):
            continue
        if v is None and (key.endswith('_noise') or key in _NULLABLE):
            vals[key] = None
        elif key in _STR_FIELDS or key in _BOOL_FIELDS:
            vals[key] = v  # checked by PlantProfile
        elif key in _TUPLE_FIELDS:
            n = _TUPLE_FIELDS[key]
            if not isinstance(v, (list, tuple)) or len(v) != n or not all(_is_number(x) for x in v):
                raise ConfigError(f'{where}: key {key!r} must be a list of {n} numbers, got {v!r}')
            vals[key] = tuple(float(x) for x in v)
        elif _is_number(v):
            vals[key] = float(v)
        else:
            raise ConfigError(f'{where}: key {key!r} must be a number, got {v!r}')
    try:
        return PlantProfile(**vals)
    except ConfigError as err:
        raise ConfigError(f'{where}: {err}') from None


def load_profile(name_or_path: str | Path) -> PlantProfile:
    """`ideal` (built in), a name under config/profiles/, or a path to a YAML file."""
    if str(name_or_path) == 'ideal':
        return IDEAL
    from auv_control.config.paths import load_config_file
    cfg, path = load_config_file(name_or_path, 'profiles', 'plant profile')
    return profile_from_config(cfg, where=str(path))


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


# --- hydrodynamics, drawn per seed ----------------------------------------------------

def plant_rng(seed: int) -> np.random.Generator:
    """The plant-draw generator of one seed: PCG64 on its own SeedSequence spawn key."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError(f'plant seed must be an integer >= 0, got {seed!r}')
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(int(seed), spawn_key=(PLANT_STREAM,))))


def damping_factor(band: float, w: np.ndarray, distribution: str) -> np.ndarray:
    """Factors of the damping draws for unit draws w in [-1, 1]: 1 + band w (`uniform`, in
    [1 - band, 1 + band]) or exp(band w) (`loguniform`: log-uniform in [1/a, a], a = e^band,
    median 1)."""
    w = np.asarray(w, dtype=float)
    if distribution == 'loguniform':
        return np.exp(band * w)
    if distribution == 'uniform':
        return 1.0 + band * w
    raise ConfigError(f'damping_distribution must be one of {DAMPING_DISTRIBUTIONS}, got {distribution!r}')


def draw_plant(nominal: VehicleParams, profile: PlantProfile, seed: int) -> VehicleParams:
    """The true plant of one seed: nominal parameters moved within the profile's bands.

    M_A is scaled by 1 + band * U(-1, 1) per DOF, D_l and D_q by `damping_factor` of their
    band; r_g and r_b move by band * U(-1, 1) per axis; U(lo, hi) N is added to
    buoyancy_offset (B - W). A profile without hydrodynamic bands returns `nominal` itself.
    A profile for another vehicle is refused (`check_vehicle`).
    """
    check_vehicle(profile, nominal.name)
    if not profile.draws_hydrodynamics:
        return nominal
    w = plant_rng(seed).uniform(-1.0, 1.0, _N_UNIT)
    lo, hi = profile.buoyancy_range
    dist = profile.damping_distribution
    return nominal.with_changes(
        added_mass=nominal.added_mass * (1.0 + profile.added_mass_band * w[0:6]),
        linear_damping=nominal.linear_damping * damping_factor(profile.linear_damping_band, w[6:12], dist),
        quadratic_damping=nominal.quadratic_damping * damping_factor(profile.quadratic_damping_band, w[12:18], dist),
        r_g=nominal.r_g + np.asarray(profile.r_g_band) * w[18:21],
        r_b=nominal.r_b + np.asarray(profile.r_b_band) * w[21:24],
        buoyancy_offset=nominal.buoyancy_offset + 0.5 * (lo + hi) + 0.5 * (hi - lo) * w[24],
    )


# --- thrusters --------------------------------------------------------------------------

def plant_thrusters(thrusters: Thrusters, profile: PlantProfile) -> Thrusters:
    """The plant's thrusters: the preset's, with every lag time constant set to the profile's
    `thruster_lag` when it has one."""
    if profile.thruster_lag is None:
        return thrusters
    return dataclasses.replace(thrusters, time_constant=np.full(thrusters.n, float(profile.thruster_lag)))


# --- transport delay --------------------------------------------------------------------

def delay_samples(delay: float, dt: float) -> int:
    """Samples of a transport delay at period dt, rounded to the nearest (ties up)."""
    if not delay >= 0 or not dt > 0:
        raise ConfigError(f'delay must be >= 0 and dt > 0, got delay={delay!r} dt={dt!r}')
    return int(math.floor(delay / dt + 0.5))


# --- sensors ----------------------------------------------------------------------------

def sensor_noise(profile: PlantProfile, noise: Any) -> Any:
    """The white-noise levels of a run (an `auv_sim.plant.sensors.SensorNoise`): the profile's
    pressure, attitude and gyro noise where set, `noise` otherwise (`noise` itself if none is)."""
    own = {k: v for k, v in (('pressure', profile.pressure_noise), ('attitude', profile.attitude_noise),
                             ('gyro', profile.gyro_noise)) if v is not None}
    return dataclasses.replace(noise, **own) if own else noise


def heading_noise(profile: PlantProfile, noise: Any) -> float:
    """Yaw noise std (rad) of a run: the profile's `heading_noise`, else the roll and pitch one
    of `sensor_noise(profile, noise)` (the same for all three angles, as under `ideal`)."""
    return float(sensor_noise(profile, noise).attitude if profile.heading_noise is None else profile.heading_noise)


def pressure_latency(profile: PlantProfile) -> float:
    """Latency (s) of the pressure readings: `pressure_latency`, else `sensor_delay`."""
    return float(profile.sensor_delay if profile.pressure_latency is None else profile.pressure_latency)
