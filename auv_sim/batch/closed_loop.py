"""Headless closed loop (no ROS): plant + sensors + estimator + controller + allocation +
thrusters. The step runs in the batch core (`auv_sim.batch.core`), whose controller step
(`auv_control.control.step_kernels.controller_step_t`) is the one the controller node runs."""
from __future__ import annotations

from typing import TYPE_CHECKING

from auv_control.config.params import ControllerParams
from auv_control.errors import SingularityError
from auv_control.guidance.trajectory import Reference
from auv_control.model.kinematics import GIMBAL_TOL
from auv_control.model.vehicle import VehicleParams
from auv_sim.batch.core import BatchCase, simulate_batch
from auv_sim.batch.loop import DEFAULT_LOOP, LoopConfig, LoopResult

if TYPE_CHECKING:
    from auv_sim.disturbance.schedule import DisturbanceSchedule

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
    case = BatchCase(model=model, params=params, seed=cfg.seed, plant=plant, disturbance=disturbance,
                     initial_eta=cfg.initial_eta)
    res = simulate_batch([case], reference, cfg, threads=1)
    if res.status[0]:
        raise SingularityError(f'the sensed pitch reached +-pi/2 within {GIMBAL_TOL} (Assumption 1): the run stopped '
                               'there')
    return res.result(0)
