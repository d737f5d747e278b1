"""Headless closed loop (no ROS): plant + sensors + estimator + controller + allocation +
thrusters. The step runs in the batch core (`auv_sim.batch.core`), whose controller step
(`auv_control.estimation.estimator_kernels.controller_step_t`) is the one the controller node runs."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from auv_control.config.params import ControllerParams, EstimatorParams
from auv_control.errors import SingularityError
from auv_control.guidance.trajectory import Reference
from auv_control.model.kinematics import GIMBAL_TOL
from auv_control.model.vehicle import VehicleParams
from auv_sim.plant.realism import IDEAL, PlantProfile
from auv_sim.plant.sensors import SensorNoise

if TYPE_CHECKING:
    from auv_sim.disturbance.schedule import DisturbanceSchedule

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
    lam: np.ndarray         # (N, 6)
    tau: np.ndarray         # (N, 6) commanded body wrench
    unmet: np.ndarray       # (N, 6) wrench the allocator could not achieve
    thrust_cmd: np.ndarray  # (N, n)
    thrust: np.ndarray      # (N, n) actual thrust at t

    @property
    def error(self) -> np.ndarray:
        """eta_d - eta with wrapped angles (N, 6): `auv_control.control.law.tracking_error` on every row."""
        from auv_control.control.law import tracking_error
        return tracking_error(self.eta_d, self.eta)


def simulate(model: VehicleParams, params: ControllerParams, reference: Reference,
             cfg: LoopConfig = DEFAULT_LOOP, plant: VehicleParams | None = None,
             disturbance: DisturbanceSchedule | None = None) -> LoopResult:
    """Run the closed loop for cfg.duration; `model` is the controller's nominal model and
    `plant` the simulated vehicle (default: `draw_plant(model, cfg.plant_profile, cfg.seed)`,
    the model itself under `ideal`); `disturbance` a DisturbanceSchedule.

    The batch core with one vehicle (`auv_sim.batch.core.simulate_batch`): the loop's step
    order is written once, in `auv_sim.batch.kernels.run_tile_k`. Raises SingularityError when
    the sensed pitch reaches +-pi/2 (Assumption 1).
    """
    from auv_sim.batch.core import (  # the batch core imports this module
        BatchCase,
        simulate_batch,
    )
    case = BatchCase(model=model, params=params, seed=cfg.seed, plant=plant, disturbance=disturbance,
                     initial_eta=cfg.initial_eta)
    res = simulate_batch([case], reference, cfg, threads=1)
    if res.status[0]:
        raise SingularityError(f'the sensed pitch reached +-pi/2 within {GIMBAL_TOL} (Assumption 1): the run stopped '
                               'there')
    return res.result(0)
