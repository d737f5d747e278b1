"""The lab's side of a scenario file: its disturbances and plant profile, validated and built
for the plant.

`auv_control.guidance.scenario` reads the file (vehicle, reference, duration, seed, initial pose) and
keeps the ``disturbance`` mapping and the ``plant_profile`` name raw; a `LabScenario` also
checks them at load time and builds the `DisturbanceSchedule` that the simulator, the
disturbance node and the batch core run, and the `PlantProfile` (``plant_profile: pool``, Leonard's:
a name in config/profiles or a path; default ``ideal``, docs/realism.md). A profile that models
another vehicle than the scenario's is refused at load (`auv_sim.plant.realism.check_vehicle`).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from auv_control.errors import ConfigError
from auv_control.guidance import scenario as mission
from auv_sim.disturbance.config import schedule_from_config
from auv_sim.disturbance.schedule import DisturbanceSchedule
from auv_sim.plant.realism import PlantProfile, check_vehicle, load_profile

__all__ = ['LabScenario', 'load_scenario', 'scenario_from_config']


@dataclass(frozen=True)
class LabScenario(mission.Scenario):
    """A scenario with its disturbance schedule and plant profile."""

    def disturbance(self) -> DisturbanceSchedule:
        """A fresh schedule (its Gauss-Markov current restarts from the scenario's seed)."""
        return schedule_from_config(self.disturbance_cfg, seed=self.seed)

    def plant_profile(self, override: str = '') -> PlantProfile:
        """The profile the file names (``plant_profile``, default ``ideal``), or `override`
        when not empty (the simulator's ``plant_profile`` parameter, ``--plant-profile``)."""
        name = override or self.raw.get('plant_profile', 'ideal')
        if not isinstance(name, str) or not name:
            raise ConfigError(f"key 'plant_profile' must be a profile name or path, got {name!r}")
        base = self.path.parent if self.path and not override else None
        return load_profile(base / name if base and name.endswith(('.yaml', '.yml')) else name)

    def check(self) -> None:
        super().check()
        self.disturbance()
        check_vehicle(self.plant_profile(), self.vehicle)  # the file's profile models the file's vehicle


def scenario_from_config(cfg: Any, where: str = '<config>', path: Path | None = None) -> LabScenario:
    """`auv_control.guidance.scenario.scenario_from_config`, with the disturbances checked too."""
    sc = mission.scenario_from_config(cfg, where=where, path=path, cls=LabScenario)
    assert isinstance(sc, LabScenario)
    return sc


def load_scenario(name_or_path: str | Path) -> LabScenario:
    """Load by name (config/scenarios/NAME.yaml) or path, disturbances checked."""
    sc = mission.load_scenario(name_or_path, cls=LabScenario)
    assert isinstance(sc, LabScenario)
    return sc
