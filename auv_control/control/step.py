"""One controller step on one sensor sample: depth-rate estimation, eta and eta_dot, then the
control law. `auv_control.control.step_kernels.controller_step_into` runs it, the same sequence
(`controller_step_t`) that the batch core (and so the headless loop) runs per control period;
the controller node calls `controller_step` below once per sample."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from auv_control.config.params import EstimatorParams
from auv_control.control import law_kernels as K
from auv_control.control import step_kernels as SK
from auv_control.control.law import ControllerState, GainTable, Internals
from auv_control.estimation import estimator_kernels as EK
from auv_control.model.kinematics import cos_theta_checked, euler_from_quat
from auv_control.model.vehicle import VehicleParams

DEPTH_RATE_MODES = {'observer': EK.DEPTH_OBSERVER, 'levant': EK.DEPTH_LEVANT}


def estimator_record(e: EstimatorParams) -> EK.Estimator:
    """The estimator parameters as the kernels take them."""
    if e.depth_rate not in DEPTH_RATE_MODES:
        raise ValueError(f'depth_rate must be one of {sorted(DEPTH_RATE_MODES)}, got {e.depth_rate!r}')
    return EK.Estimator(DEPTH_RATE_MODES[e.depth_rate], float(e.levant_L), float(e.observer_bandwidth))


@dataclass(frozen=True)
class EstimatorState:
    """The estimator's state vector (`auv_control.estimation.estimator_kernels.E_*`: observer z_hat, w_hat, Levant
    z0..z2, initialised flag); `EstimatorState()` is uninitialised (the next sample starts it)."""

    x: np.ndarray = field(default_factory=lambda: np.zeros(EK.EST_LEN))

    @property
    def depth(self) -> tuple[float, float]:
        """(z_hat, w_hat) of the last step."""
        return float(self.x[EK.E_Z]), float(self.x[EK.E_W])


@dataclass(frozen=True)
class Sample:
    """One paired sensor sample: depth (m, from pressure), IMU orientation [w x y z], body rates,
    specific force."""

    depth: float
    orientation: np.ndarray
    angular_velocity: np.ndarray
    specific_force: np.ndarray


@dataclass(frozen=True)
class StepResult:
    """What one controller step gives: wrench, next states, internals, the estimated eta, eta_dot."""

    tau: np.ndarray
    estimator: EstimatorState
    state: ControllerState
    internals: Internals
    eta: np.ndarray
    eta_dot: np.ndarray


def controller_step(table: GainTable, model: VehicleParams, estimator: EstimatorParams, est: EstimatorState,
                    st: ControllerState, ref: tuple[np.ndarray, np.ndarray, np.ndarray], sample: Sample, dt: float,
                    adapt: bool = True) -> StepResult:
    """Estimate, then one control step (`auv_control.control.law.control_step`) on the estimate.

    With adapt=False (a late sample) gains and integrals are kept; the estimator advances.
    Raises SingularityError at theta = +-pi/2 (Assumption 1), before any state changes.
    """
    f = np.ascontiguousarray
    q = f(sample.orientation, dtype=float)
    cos_theta_checked(euler_from_quat(q)[1])  # J, J^-1 are singular at theta = +-pi/2
    x = est.x.copy()
    sensors = EK.Sensors(np.array([float(sample.depth)]), q, f(sample.angular_velocity, dtype=float),
                        f(sample.specific_force, dtype=float))
    pose = K.Pose(np.empty(6), np.empty(6))
    nxt = K.LawState(np.empty(6), np.empty(6), np.empty(6))
    inner = np.empty((6, 6))
    out = K.LawOut(np.empty(6), K.LawInternals(*inner), np.empty(6), np.empty(7))
    ref_sample = K.ReferenceSample(*(f(r, dtype=float) for r in ref))
    SK.controller_step_into(table.law(model), estimator_record(estimator), x, ref_sample,
                           sensors, pose, K.LawState(st.k1, st.lambda_, st.integral), nxt, out, float(dt), bool(adapt))
    state = ControllerState(*nxt) if adapt else st
    return StepResult(out.tau, EstimatorState(x), state, Internals(*inner), pose.eta, pose.eta_dot)
