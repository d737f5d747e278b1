"""Scenario files (config/scenarios/*.yaml): vehicle, references, duration, seed, and the
lab's part (disturbances, failed thrusters, plant profile), kept here as raw values.

This is the mission side that a vehicle needs (the reference the trajectory node plays);
`auv_sim.scenario` adds the plant's side: it validates and builds the disturbance schedule.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from auv_control.errors import ConfigError
from auv_control.guidance.reference_config import reference_from_config
from auv_control.guidance.trajectory import Reference

KNOWN_KEYS = {'name', 'description', 'vehicle', 'duration', 'seed', 'initial', 'reference',
              'disturbance', 'failed_thrusters', 'controller', 'plant_profile'}


@dataclass(frozen=True)
class Scenario:
    """A validated scenario; `raw` keeps the file's mapping for provenance."""

    name: str
    path: Path | None
    vehicle: str
    duration: float
    seed: int
    initial_eta: np.ndarray
    reference_cfg: Mapping[str, Any]
    disturbance_cfg: Mapping[str, Any]
    failed_thrusters: tuple[int, ...] = ()
    controller: Mapping[str, Any] = field(default_factory=dict)
    raw: Mapping[str, Any] = field(default_factory=dict)

    def reference(self) -> Reference:
        base = self.path.parent if self.path else None
        return reference_from_config(self.reference_cfg, base_dir=base)

    def check(self) -> None:
        """Build what the scenario describes once, so that errors surface at load time."""
        self.reference()


def scenario_from_config(cfg: Any, where: str = '<config>', path: Path | None = None,
                         cls: type[Scenario] = Scenario) -> Scenario:
    """Validate a scenario mapping into a `cls`; errors name the file and the key."""
    if not isinstance(cfg, Mapping):
        raise ConfigError(f'{where}: a scenario must be a mapping')
    unknown = set(cfg) - KNOWN_KEYS
    if unknown:
        raise ConfigError(f'{where}: unknown key(s) {sorted(unknown)}')
    for key in ('vehicle', 'duration', 'reference'):
        if key not in cfg:
            raise ConfigError(f'{where}: missing key {key!r}')
    duration = cfg['duration']
    if isinstance(duration, bool) or not isinstance(duration, (int, float)) or not 0 < duration < 1e6:
        raise ConfigError(f'{where}: key \'duration\' must be a positive number of seconds, got {duration!r}')
    seed = cfg.get('seed', 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f'{where}: key \'seed\' must be a non-negative integer, got {seed!r}')
    init = cfg.get('initial', {}) or {}
    if not isinstance(init, Mapping):
        raise ConfigError(f'{where}: key \'initial\' must be a mapping like {{z: 0.3, psi_deg: 0}}')
    eta0 = np.zeros(6)
    names = {'x': 0, 'y': 1, 'z': 2, 'phi_deg': 3, 'theta_deg': 4, 'psi_deg': 5}
    for k, v in init.items():
        if k not in names or isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ConfigError(f'{where}: initial.{k}={v!r}: expected keys {sorted(names)} with numbers')
        eta0[names[k]] = np.deg2rad(v) if k.endswith('_deg') else v
    failed = cfg.get('failed_thrusters', []) or []
    if not isinstance(failed, list) or not all(isinstance(i, int) and i >= 0 for i in failed):
        raise ConfigError(f'{where}: key \'failed_thrusters\' must be a list of thruster indices, got {failed!r}')
    ctrl = cfg.get('controller', {}) or {}
    if not isinstance(ctrl, Mapping):
        raise ConfigError(f'{where}: key \'controller\' must be a mapping of controller parameters')
    sc = cls(name=str(cfg.get('name', Path(where).stem)), path=path, vehicle=str(cfg['vehicle']),
                  duration=float(duration), seed=seed, initial_eta=eta0,
                  reference_cfg=cfg['reference'], disturbance_cfg=cfg.get('disturbance', {}) or {},
                  failed_thrusters=tuple(failed), controller=dict(ctrl), raw=dict(cfg))
    try:
        sc.check()
    except ConfigError as err:
        raise ConfigError(f'{where}: {err}') from None
    return sc


def load_scenario(name_or_path: str | Path, cls: type[Scenario] = Scenario) -> Scenario:
    """Load by name (config/scenarios/NAME.yaml) or path."""
    from auv_control.config.paths import load_config_file
    cfg, path = load_config_file(name_or_path, 'scenarios', 'scenario')
    return scenario_from_config(cfg, where=str(path), path=path, cls=cls)
