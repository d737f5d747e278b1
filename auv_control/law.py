"""The control law: sliding surface, GSTA with IAGSTA / AGSTA / fixed gains, PID baseline,
and the model-based wrench of the paper's eq. 11."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from auv_control import gsta
from auv_control.params import AXES, ControllerParams
from auv_sim.kinematics import J, J_dot, J_inv, wrap_angle
from auv_sim.model import coriolis, damping, restoring
from auv_sim.vehicle import VehicleParams


@dataclass(frozen=True)
class ControllerState:
    """Per-axis adaptive gain k1, GSTA integral lambda, PID integral (all (6,))."""

    k1: np.ndarray
    lam: np.ndarray
    integral: np.ndarray


@dataclass(frozen=True)
class Internals:
    """What one step computed, per axis (6,): for logging and the internals topics."""

    e: np.ndarray
    sigma: np.ndarray
    k1: np.ndarray
    k2: np.ndarray
    lam: np.ndarray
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


def initial_state(p: ControllerParams) -> ControllerState:
    """Gains at k1_init, integrals at zero."""
    k1 = np.array([g.k1_init for g in p.gains])
    return ControllerState(k1=k1, lam=np.zeros(6), integral=np.zeros(6))


def tracking_error(eta_d: np.ndarray, eta: np.ndarray) -> np.ndarray:
    """e = eta_d - eta with the angle errors wrapped to (-pi, pi]."""
    e = eta_d - eta
    e[3:] = wrap_angle(e[3:])
    return e


def sliding_surface(e: np.ndarray, e_dot: np.ndarray, Lambda: np.ndarray) -> np.ndarray:
    """sigma = e_dot + Lambda e  [P eq. 15]."""
    return e_dot + Lambda * e


def model_wrench(model: VehicleParams, eta: np.ndarray, eta_dot: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Body wrench making eta_ddot = a on the nominal model  [P eq. 11]:

    tau = J^T M_eta (a - F) = M J^-1 (a - J_dot nu) + C(nu) nu + D(nu) nu + g(eta).
    """
    Ji = J_inv(eta)
    nu = Ji @ eta_dot
    M = model.M
    return (M @ (Ji @ (a - J_dot(eta, nu) @ nu)) + coriolis(M, nu) @ nu
            + damping(model, nu) @ nu + restoring(model, eta))


def control_step(table: GainTable, model: VehicleParams, ref: tuple[np.ndarray, np.ndarray, np.ndarray],
                 eta: np.ndarray, eta_dot: np.ndarray, st: ControllerState, dt: float,
                 adapt: bool = True) -> tuple[np.ndarray, ControllerState, Internals]:
    """One control step: wrench tau (6,) in base_link_fsd, next state, internals.

    ref = (eta_d, eta_d_dot, eta_d_ddot). Uncontrolled axes get zero wrench. With adapt=False
    (failsafe) gains and integrals are frozen.
    """
    p, g, mask = table.params, table.g, table.mask
    eta_d, eta_d_dot, eta_d_ddot = ref
    e = np.where(mask, tracking_error(eta_d, eta), 0.0)
    e_dot = np.where(mask, eta_d_dot - eta_dot, 0.0)
    sigma = sliding_surface(e, e_dot, g['Lambda'])
    if p.controller_type == 'pid':
        integral = np.clip(st.integral + dt * e, -g['i_max'], g['i_max']) if adapt else st.integral
        tau_eta = g['kp'] * e + g['ki'] * integral + g['kd'] * e_dot
        tau = J(eta).T @ np.where(mask, tau_eta, 0.0)  # tau_eta = J^-T tau  [P eq. 3]
        nxt = ControllerState(st.k1, st.lam, integral)
        zeros = np.zeros(6)
        internals = Internals(e, sigma, zeros, zeros, zeros, zeros)
    else:
        k1 = st.k1
        k2 = gsta.k2_of_k1(k1, g['eps'], g['beta'])                       # [P eq. 14]
        v = gsta.gsta_output(sigma, k1, st.lam, g['mu1'], g['mu2'])        # [P eq. 12]
        a = np.where(mask, eta_d_ddot + g['Lambda'] * e_dot - v, 0.0)
        tau = model_wrench(model, eta, eta_dot, a)                        # [P eq. 11]
        if adapt:
            lam = st.lam + dt * gsta.lambda_rate(sigma, k2, g['mu1'], g['mu2'])
            if p.controller_type == 'iagsta':
                rate = gsta.k1_rate_iagsta(sigma, k1, g['omega'], g['varsigma'], g['mu'],
                                           g['k_min'], g['eta_bar'])       # [P eq. 13]
            elif p.controller_type == 'agsta':
                rate = gsta.k1_rate_agsta(sigma, g['omega'], g['varsigma'], g['mu'])  # [P eq. 43]
            else:
                rate = np.zeros(6)
            k1_next = np.where(mask, np.clip(k1 + dt * rate, 0.0, g['k_max']), k1)
            nxt = ControllerState(k1_next, np.where(mask, lam, 0.0), st.integral)
        else:
            nxt = st
        internals = Internals(e, sigma, k1, k2, st.lam, v)
    tau = np.clip(np.where(mask, tau, 0.0), -table.limit, table.limit)
    return tau, nxt, internals


__all__ = ['AXES', 'ControllerState', 'GainTable', 'Internals', 'control_step', 'initial_state',
           'model_wrench', 'sliding_surface', 'tracking_error']
