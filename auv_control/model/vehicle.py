"""Vehicle parameters and YAML presets (config/vehicles/*.yaml)."""
from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from auv_control.errors import ConfigError


@dataclass(frozen=True)
class Thrusters:
    """Thruster layout in base_link_fsd: positions (n,3) m, unit directions (n,3), limits N, lag s."""

    names: tuple[str, ...]
    positions: np.ndarray
    directions: np.ndarray
    f_min: np.ndarray
    f_max: np.ndarray
    time_constant: np.ndarray

    @property
    def n(self) -> int:
        return len(self.names)


@dataclass(frozen=True)
class VehicleParams:
    """Rigid body, hydrostatics and hydrodynamics of one vehicle (SI units).

    Added mass and damping are given as positive magnitudes: M_A = diag(added_mass),
    D(nu) = diag(linear_damping) + diag(quadratic_damping * |nu|) (Fossen's sign convention
    folded in so that M > 0 and D > 0).
    """

    name: str
    mass: float
    inertia: np.ndarray            # (3,3) about the CG
    r_g: np.ndarray                # (3,) CG in body frame
    r_b: np.ndarray                # (3,) CB in body frame
    volume: float                  # displaced volume m^3
    rho: float = 1000.0
    gravity: float = 9.81
    added_mass: np.ndarray = field(default_factory=lambda: np.zeros(6))
    linear_damping: np.ndarray = field(default_factory=lambda: np.zeros(6))
    quadratic_damping: np.ndarray = field(default_factory=lambda: np.zeros(6))
    thrusters: Thrusters | None = None
    buoyancy_offset: float = 0.0   # N added to rho g V (floats, parametric scenario)
    damping_scale: np.ndarray = field(default_factory=lambda: np.ones(6))
    added_mass_scale: float = 1.0
    source: str = ''
    hull: np.ndarray | None = None  # (3,) hull box length, width, height (m), for the robot description

    # Derived, read-only, computed once on first use (a dataclass field stays what was given:
    # `with_changes` makes a new vehicle, with its own derived values).
    @functools.cached_property
    def M(self) -> np.ndarray:  # noqa: N802 (Fossen name)
        """Mass matrix M = M_RB + M_A (6, 6)  [P eq. 1]."""
        return _read_only(_mass_matrix(self))

    @functools.cached_property
    def M_inv(self) -> np.ndarray:  # noqa: N802 (Fossen name)
        """M^-1 (6, 6)."""
        return _read_only(np.linalg.inv(self.M))

    @functools.cached_property
    def pv(self) -> np.ndarray:
        """The flat vector of `auv_control.model.dynamics_kernels.vehicle_vector` (what the kernels read)."""
        from auv_control.model.dynamics_kernels import vehicle_vector  # local: kernels import numba
        return _read_only(vehicle_vector(self))

    @property
    def W(self) -> float:
        """Weight m g (N)."""
        return self.mass * self.gravity

    @property
    def B(self) -> float:
        """Buoyancy rho g V plus the run-time offset (N)."""
        return self.rho * self.gravity * self.volume + self.buoyancy_offset

    def with_changes(self, **changes: Any) -> VehicleParams:
        """A copy with fields replaced (e.g. buoyancy_offset, damping_scale); M recomputed."""
        if 'damping_scale' in changes:
            changes['damping_scale'] = np.asarray(changes['damping_scale'], dtype=float)
        return dataclasses.replace(self, **changes)


def _read_only(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


def rigid_body_mass(p: VehicleParams) -> np.ndarray:
    """M_RB about the body origin for CG at r_g."""
    # S(r_g) built as `auv_control.model.kinematics.skew` builds it (same bits): importing kinematics
    # loads numba, which loading a preset (bringup's check, before any node starts) needs not
    r = p.r_g
    S = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
    M = np.zeros((6, 6))
    M[:3, :3] = p.mass * np.eye(3)
    M[:3, 3:] = -p.mass * S
    M[3:, :3] = p.mass * S
    M[3:, 3:] = p.inertia - p.mass * S @ S  # parallel-axis theorem
    return M


def _mass_matrix(p: VehicleParams) -> np.ndarray:
    return rigid_body_mass(p) + p.added_mass_scale * np.diag(p.added_mass)


# --- loading -------------------------------------------------------------------------

def _vec(cfg: Mapping, key: str, n: int, where: str, default: Any = None) -> np.ndarray:
    if key not in cfg:
        if default is not None:
            return np.asarray(default, dtype=float)
        raise ConfigError(f'{where}: missing key {key!r}')
    try:
        a = np.asarray(cfg[key], dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f'{where}: key {key!r} must be a list of {n} numbers, got {cfg[key]!r}') from None
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise ConfigError(f'{where}: key {key!r} must be {n} finite numbers, got {cfg[key]!r}')
    return a


def _num(cfg: Mapping, key: str, where: str, default: float | None = None, positive: bool = False) -> float:
    if key not in cfg:
        if default is None:
            raise ConfigError(f'{where}: missing key {key!r}')
        return default
    v = cfg[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
        raise ConfigError(f'{where}: key {key!r} must be a finite number, got {v!r}')
    if positive and v <= 0:
        raise ConfigError(f'{where}: key {key!r} must be > 0, got {v!r}')
    return float(v)


def _thrusters(items: Any, where: str) -> Thrusters:
    if not isinstance(items, list) or not items:
        raise ConfigError(f'{where}: key \'thrusters\' must be a non-empty list')
    names, pos, dirs, lo, hi, tc = [], [], [], [], [], []
    for i, t in enumerate(items):
        w = f'{where}: thrusters[{i}]'
        if not isinstance(t, Mapping):
            raise ConfigError(f'{w} must be a mapping')
        names.append(str(t.get('name', f't{i}')))
        pos.append(_vec(t, 'position', 3, w))
        d = _vec(t, 'direction', 3, w)
        if np.linalg.norm(d) < 1e-9:
            raise ConfigError(f'{w}: key \'direction\' must be non-zero')
        dirs.append(d / np.linalg.norm(d))
        f_min, f_max = _num(t, 'min', w), _num(t, 'max', w)
        if not f_min <= 0.0 <= f_max or f_min == f_max:
            raise ConfigError(f'{w}: need min <= 0 <= max, got min={f_min!r} max={f_max!r}')
        lo.append(f_min)
        hi.append(f_max)
        tc.append(_num(t, 'time_constant', w, positive=True))
    return Thrusters(tuple(names), np.array(pos), np.array(dirs), np.array(lo), np.array(hi), np.array(tc))


def vehicle_from_config(cfg: Mapping, where: str = '<config>') -> VehicleParams:
    """Build and validate VehicleParams from a preset mapping."""
    if not isinstance(cfg, Mapping):
        raise ConfigError(f'{where}: a vehicle preset must be a mapping')
    inertia_raw = cfg.get('inertia')
    if inertia_raw is None:
        raise ConfigError(f'{where}: missing key \'inertia\'')
    inertia = np.asarray(inertia_raw, dtype=float)
    if inertia.shape == (3,):
        inertia = np.diag(inertia)
    if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
        raise ConfigError(f'{where}: key \'inertia\' must be 3 numbers or a 3x3 matrix, got {inertia_raw!r}')
    p = VehicleParams(
        name=str(cfg.get('name', Path(where).stem)),
        mass=_num(cfg, 'mass', where, positive=True),
        inertia=inertia,
        r_g=_vec(cfg, 'r_g', 3, where, default=np.zeros(3)),
        r_b=_vec(cfg, 'r_b', 3, where, default=np.zeros(3)),
        volume=_num(cfg, 'volume', where, positive=True),
        rho=_num(cfg, 'rho', where, default=1000.0, positive=True),
        gravity=_num(cfg, 'gravity', where, default=9.81, positive=True),
        added_mass=_vec(cfg, 'added_mass', 6, where),
        linear_damping=_vec(cfg, 'linear_damping', 6, where),
        quadratic_damping=_vec(cfg, 'quadratic_damping', 6, where),
        thrusters=_thrusters(cfg.get('thrusters'), where),
        source=str(cfg.get('source', '')),
        hull=_vec(cfg, 'hull', 3, where) if 'hull' in cfg else None,
    )
    if p.hull is not None and np.any(p.hull <= 0):
        raise ConfigError(f'{where}: key \'hull\' must be 3 sizes > 0 (m), got {cfg["hull"]!r}')
    if np.any(p.linear_damping < 0) or np.any(p.quadratic_damping < 0):
        raise ConfigError(f'{where}: keys \'linear_damping\'/\'quadratic_damping\' must be >= 0 (magnitudes)')
    if not np.allclose(p.M, p.M.T, atol=1e-9):
        raise ConfigError(f'{where}: key \'inertia\' gives a non-symmetric mass matrix M')
    if np.min(np.linalg.eigvalsh(0.5 * (p.M + p.M.T))) <= 0:
        raise ConfigError(f'{where}: keys \'inertia\'/\'added_mass\' give a mass matrix M that is not '
                          'positive definite')
    return p


def load_vehicle(name_or_path: str | Path) -> VehicleParams:
    """Load a preset by name (config/vehicles/NAME.yaml) or by path."""
    from auv_control.config.paths import load_config_file
    cfg, path = load_config_file(name_or_path, 'vehicles', 'vehicle preset')
    return vehicle_from_config(cfg, where=str(path))
