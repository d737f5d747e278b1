"""Vehicle dynamics M nu_dot + C(nu) nu + D(nu) nu + g(eta) = tau + w  [P eq. 1].

Fossen (2011) notation; all functions are pure (numpy in, numpy out).
"""
from __future__ import annotations

import numpy as np

from auv_control.model import dynamics_kernels as K
from auv_control.model.kinematics import Rzyx
from auv_control.model.vehicle import VehicleParams


def mass_matrix(p: VehicleParams) -> np.ndarray:
    """M = M_RB + M_A (6x6, symmetric positive definite)."""
    return p.M


def damping(p: VehicleParams, nu: np.ndarray) -> np.ndarray:
    """D(nu) = D_L + D_NL |nu| (diagonal, positive), times the plant's damping scale."""
    d = np.empty(6)
    K.damping_diag_into(p.pv, np.ascontiguousarray(nu, dtype=float), d)
    return np.diag(d)


def restoring_R(p: VehicleParams, R: np.ndarray) -> np.ndarray:
    """g for rotation body -> NED R: weight at r_g, buoyancy at r_b."""
    g = np.empty(6)
    K.restoring_into(p.pv, np.ascontiguousarray(R, dtype=float), g)
    return g


def restoring(p: VehicleParams, eta: np.ndarray) -> np.ndarray:
    """Gravity and buoyancy vector g(eta)  [P eq. 1]."""
    return restoring_R(p, Rzyx(eta[3], eta[4], eta[5]))


_ZERO3 = np.zeros(3)


def nu_dot(p: VehicleParams, R: np.ndarray, nu: np.ndarray, tau: np.ndarray,
           v_c: np.ndarray | None = None, v_c_dot: np.ndarray | None = None) -> np.ndarray:
    """Body acceleration for total wrench tau (control + disturbance) and NED current v_c.

    With a current the hydrodynamic terms act on nu_r = nu - nu_c (Fossen 2011, relative-velocity
    form M nu_r_dot + C(nu_r) nu_r + D(nu_r) nu_r + g = tau); nu_c_dot follows from the
    current's NED velocity and rate.
    """
    out = np.empty(6)
    f = np.ascontiguousarray
    K.nu_dot_into(p.pv, f(R, dtype=float), f(nu, dtype=float), f(tau, dtype=float),
                  _ZERO3 if v_c is None else f(v_c, dtype=float),
                  _ZERO3 if v_c_dot is None else f(v_c_dot, dtype=float), out)
    return out


def kinetic_energy(p: VehicleParams, nu: np.ndarray) -> float:
    """1/2 nu^T M nu (J)."""
    return 0.5 * float(nu @ p.M @ nu)
