"""Plant state and its RK4 step; attitude integrated as a unit quaternion.

State x (13,) = [p (3, odom_ned), q (4, [w x y z] body -> NED), nu (6, base_link_fsd)].
"""
from __future__ import annotations

import numpy as np

from auv_control.model.kinematics import euler_from_quat, quat_from_euler
from auv_control.model.vehicle import Thrusters, VehicleParams
from auv_sim.plant import kernels as K
from auv_sim.plant import period_kernels as PK

P, Q, NU = slice(0, 3), slice(3, 7), slice(7, 13)


def initial_state(eta: np.ndarray, nu: np.ndarray | None = None) -> np.ndarray:
    """Plant state from eta = [x y z phi theta psi] and nu."""
    x = np.zeros(13)
    x[P] = eta[:3]
    x[Q] = quat_from_euler(eta[3], eta[4], eta[5])
    x[NU] = np.zeros(6) if nu is None else nu
    return x


def eta_of(x: np.ndarray) -> np.ndarray:
    """eta = [x y z phi theta psi] of a plant state."""
    return np.concatenate([x[P], euler_from_quat(x[Q])])


_ZERO3 = np.zeros(3)


def _f(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=float)


def _own(a, dtype=float) -> np.ndarray:
    """A writable C copy (the one argument type of `plant_period`'s kernel, which the warm-up compiles)."""
    return np.array(a, dtype=dtype)


def plant_dynamics(t: float, x: np.ndarray, p: VehicleParams, tau: np.ndarray,
                   v_c: np.ndarray | None = None, v_c_dot: np.ndarray | None = None) -> np.ndarray:
    """x_dot for total body wrench tau (thrust + disturbance) and NED current v_c  [P eqs. 1-2]."""
    out = np.empty(13)
    K.plant_dynamics_into(_f(x), p.pv, _f(tau), _ZERO3 if v_c is None else _f(v_c),
                          _ZERO3 if v_c_dot is None else _f(v_c_dot), out)
    return out


def plant_step(x: np.ndarray, p: VehicleParams, tau: np.ndarray, dt: float,
               v_c: np.ndarray | None = None, v_c_dot: np.ndarray | None = None) -> np.ndarray:
    """One RK4 step of the plant (wrench held over the step); quaternion renormalised."""
    out = np.empty(13)
    K.plant_step_into(_f(x), p.pv, _f(tau), float(dt), _ZERO3 if v_c is None else _f(v_c),
                      _ZERO3 if v_c_dot is None else _f(v_c_dot), out, np.empty(52))
    return out


def plant_period(x: np.ndarray, thrust: np.ndarray, p: VehicleParams, B: np.ndarray, th: Thrusters,
                 failed: np.ndarray, target: np.ndarray, dist: np.ndarray, v_c: np.ndarray | None, dt: float,
                 substeps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The plant over one control period dt, the batch core's (`auv_sim.plant.period_kernels`):
    ``substeps`` steps of thruster lag (th's time constants, failed thrusters 0) towards the
    thrust targets, total wrench B thrust + dist, RK4 with the NED current v_c, the wrench
    and current held. Returns the state, the thrusts and the total wrench of the last substep."""
    n = th.n
    x, thrust, tau = _own(x), _own(thrust), np.empty(6)
    PK.plant_period_into(float(dt), int(substeps), x, thrust, tau, p.pv, _own(B), *(
        _own(np.broadcast_to(a, (n,))) for a in (th.f_min, th.f_max, th.time_constant)), _own(failed, bool),
        _own(target), _own(dist), _ZERO3 if v_c is None else _own(v_c))
    return x, thrust, tau


def specific_force(p: VehicleParams, x: np.ndarray, x_dot: np.ndarray) -> np.ndarray:
    """What an accelerometer at the body origin measures: a_body - R^T g (m/s^2)."""
    out = np.empty(3)
    K.specific_force_into(p.pv, _f(x), _f(x_dot), out)
    return out
