"""The control law: sliding surface, GSTA with IAGSTA / AGSTA / fixed gains, PID baseline,
and the model-based wrench of the paper's eq. 11."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from auv_control.config.params import AXES, ControllerParams
from auv_control.control import law_kernels as K
from auv_control.model.kinematics import cos_theta_checked
from auv_control.model.vehicle import VehicleParams


@dataclass(frozen=True)
class ControllerState:
    """Per-axis adaptive gain k1, GSTA integral lambda_ (the paper's lambda of eq. 12, not the
    slope Lambda: `law_kernels.LawState`), PID integral (all (6,))."""

    k1: np.ndarray
    lambda_: np.ndarray
    integral: np.ndarray


@dataclass(frozen=True)
class Internals:
    """What one step computed, per axis (6,): for logging and the internals topics."""

    e: np.ndarray
    sigma: np.ndarray
    k1: np.ndarray
    k2: np.ndarray
    lambda_: np.ndarray
    v: np.ndarray


def _gain_vectors(p: ControllerParams) -> dict[str, np.ndarray]:
    return {name: np.array([getattr(g, name) for g in p.gains]) for name in vars(p.gains[0])}


class GainTable:
    """Per-axis gain arrays of a ControllerParams, computed once per parameter change."""

    def __init__(self, p: ControllerParams) -> None:
        self.params = p
        self.mask = np.array(p.axis_mask())
        self.g = _gain_vectors(p)
        self.limit = np.array(p.wrench_limit)
        self.G = np.array([self.g[name] for name in K.GAIN_ROWS])  # (16, 6)
        self.code = K.CONTROLLER_CODES[p.controller_type]
        self.gains = K.Gains(*self.G)  # the kernels' record: rows of G

    def law(self, model: VehicleParams) -> K.ControlLaw:
        """The kernels' record of this table on the nominal model."""
        return K.ControlLaw(self.gains, self.mask, self.limit, np.array([self.code]), model.pv)


def initial_state(p: ControllerParams) -> ControllerState:
    """Gains at k1_init, integrals at zero."""
    k1 = np.array([g.k1_init for g in p.gains])
    return ControllerState(k1=k1, lambda_=np.zeros(6), integral=np.zeros(6))


_EVERY_AXIS = np.ones(6, dtype=bool)


def tracking_error(eta_d: np.ndarray, eta: np.ndarray) -> np.ndarray:
    """e = eta_d - eta with the angle errors wrapped to (-pi, pi] (`law_kernels.tracking_error_t`
    on every axis); one pose (6,) or a run of poses (N, 6) at once."""
    d, a = np.broadcast_arrays(np.asarray(eta_d, dtype=float), np.asarray(eta, dtype=float))
    rows = d.reshape(-1, 6)
    L = rows.shape[0]
    e = np.empty((6, L))
    K.tracking_error_t(_EVERY_AXIS, np.ascontiguousarray(rows.T).reshape(-1),
                       np.ascontiguousarray(a.reshape(-1, 6).T).reshape(-1), e.reshape(-1), L)
    return np.ascontiguousarray(e.T).reshape(d.shape)


def model_wrench(model: VehicleParams, eta: np.ndarray, eta_dot: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Body wrench making eta_ddot = a on the nominal model  [P eq. 11]:

    tau = J^T M_eta (a - F) = M J^-1 (a - J_dot nu) + C(nu) nu + D(nu) nu + g(eta).
    """
    cos_theta_checked(eta[4])
    out = np.empty(6)
    f = np.ascontiguousarray
    K.model_wrench_into(model.pv, f(eta, dtype=float), f(eta_dot, dtype=float), f(a, dtype=float), out,
                        np.empty(7))
    return out


def control_step(table: GainTable, model: VehicleParams, ref: tuple[np.ndarray, np.ndarray, np.ndarray],
                 eta: np.ndarray, eta_dot: np.ndarray, st: ControllerState, dt: float,
                 adapt: bool = True) -> tuple[np.ndarray, ControllerState, Internals]:
    """One control step: wrench tau (6,) in base_link_fsd, next state, internals.

    ref = (eta_d, eta_d_dot, eta_d_ddot). Uncontrolled axes get zero wrench. With adapt=False
    (failsafe) gains and integrals are frozen.
    """
    cos_theta_checked(eta[4])  # J, J^-1 are singular at theta = +-pi/2 (Assumption 1)
    f = np.ascontiguousarray
    nxt = K.LawState(np.empty(6), np.empty(6), np.empty(6))
    inner = np.empty((6, 6))
    out = K.LawOut(np.empty(6), K.LawInternals(*inner), np.empty(6), np.empty(7))
    K.control_step_into(table.law(model), K.ReferenceSample(*(f(r, dtype=float) for r in ref)), f(eta, dtype=float),
                        f(eta_dot, dtype=float), K.LawState(st.k1, st.lambda_, st.integral), nxt, out, float(dt),
                        bool(adapt))
    nxt_state = ControllerState(*nxt) if adapt else st
    return out.tau, nxt_state, Internals(*inner)


__all__ = ['AXES', 'ControllerState', 'GainTable', 'Internals', 'control_step', 'initial_state',
           'model_wrench', 'tracking_error']
