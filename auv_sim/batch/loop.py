"""What a headless run is given and what it returns: `LoopConfig` (timing, noise, plant profile,
initial condition) and `LoopResult` (its time series), shared by the batch core
(`auv_sim.batch.core`) and the one-vehicle loop on it (`auv_sim.batch.closed_loop`)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from auv_control.config.params import EstimatorParams
from auv_sim.plant.realism import IDEAL, PlantProfile
from auv_sim.plant.sensors import SensorNoise

_ESTIMATOR = EstimatorParams()


@dataclass(frozen=True)
class LoopConfig:
    """Timing, noise, plant profile and initial condition of a headless run."""

    duration: float = 60.0
    dt: float = 0.01                  # control and sensor period (s)
    substeps: int = 2                 # plant RK4 steps per control period
    noise: SensorNoise = field(default_factory=SensorNoise)
    seed: int = 0
    # the controller node's estimator parameters, same names and defaults (params.EstimatorParams)
    depth_rate: str = _ESTIMATOR.depth_rate
    levant_L: float = _ESTIMATOR.levant_L
    observer_bandwidth: float = _ESTIMATOR.observer_bandwidth
    initial_eta: tuple[float, ...] = (0.0, 0.0, 0.3, 0.0, 0.0, 0.0)
    failed_thrusters: tuple[int, ...] = ()
    # the thruster and sensor hardware and the hydrodynamic bands (docs/realism.md); a run
    # without an explicit plant gets the profile's draw of its seed (auv_sim.plant.realism.draw_plant)
    plant_profile: PlantProfile = IDEAL


DEFAULT_LOOP = LoopConfig()  # the defaults of a run


@dataclass(frozen=True)
class LoopResult:
    """Time series of a run; rows are control steps, stamped at the sensor time t."""

    t: np.ndarray           # (N,)
    eta: np.ndarray         # (N, 6) true pose
    nu: np.ndarray          # (N, 6) true body velocity
    eta_d: np.ndarray       # (N, 6) reference
    eta_hat: np.ndarray     # (N, 6) pose seen by the controller
    eta_dot_hat: np.ndarray  # (N, 6)
    sigma: np.ndarray       # (N, 6)
    k1: np.ndarray          # (N, 6)
    k2: np.ndarray          # (N, 6)
    lambda_: np.ndarray     # (N, 6) GSTA integral lambda [P eq. 12]
    tau: np.ndarray         # (N, 6) commanded body wrench
    unmet: np.ndarray       # (N, 6) wrench the allocator could not achieve
    thrust_cmd: np.ndarray  # (N, n)
    thrust: np.ndarray      # (N, n) actual thrust at t

    @property
    def error(self) -> np.ndarray:
        """eta_d - eta with wrapped angles (N, 6): `auv_control.control.law.tracking_error` on every row."""
        from auv_control.control.law import tracking_error
        return tracking_error(self.eta_d, self.eta)
