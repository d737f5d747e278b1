"""The control law's equations, written once as numba kernels on plain float64 arrays: GSTA
and its gain laws, the sliding surface, PID, the model-based wrench of eq. 11, J^T and the
saturation, one function each, composed into one control step (`control_step_t`).

`auv_control.control.gsta` and `auv_control.control.law` delegate here (keeping their signatures); the
controller step (`auv_control.control.step_kernels.controller_step_t`: estimation, then this
law) is what the controller node and the batch core run. Estimation kernels:
`auv_control.estimation.estimator_kernels`; allocation: `auv_control.allocation.allocator_kernels`. Conventions
as in `auv_control.model.dynamics_kernels`: ``*_into`` kernels write into their output arguments, ``*_t``
kernels work on lane arrays, ``*_s`` helpers return scalars or tuples.
"""
from __future__ import annotations

import math
from collections import namedtuple

from numba import njit

from auv_control.model.dynamics_kernels import (
    PV_M,
    coriolis_force_s,
    damping_force_s,
    lane6_s,
    lane_s,
    mat_vec_s,
    restoring_s,
)
from auv_control.model.kinematics_kernels import (
    euler_trig_s,
    j_dot_s,
    j_inv_s,
    rzyx_s,
    t_inv_s,
    tzyx_s,
    wrap_in_range_s,
    wrap_s,
    wraps_plainly_s,
)
from auv_control.model.vecmath import sgn
from auv_control.runtime.jit import JIT, JIT_CALLED, JIT_INLINE, lazy_vectorize, node_called, node_entries
from auv_control.runtime.lanes import lane_rows

# controller_type codes, and the gains in the order of the rows of a gain array G (16, 6 L)
IAGSTA, AGSTA, GSTA, PID = 0, 1, 2, 3
CONTROLLER_CODES = {'iagsta': IAGSTA, 'agsta': AGSTA, 'gsta': GSTA, 'pid': PID}

# Records (namedtuples of lane arrays; numba passes them by field, at no cost) name the
# arguments of the kernels of one step.
Gains = namedtuple('Gains', ('Lambda', 'mu1', 'mu2', 'k1_init', 'k_min', 'k_max', 'omega', 'varsigma', 'mu',
                             'eta_bar', 'eps', 'beta', 'kp', 'ki', 'kd', 'i_max'))
"""Every gain of `auv_control.config.params.AxisGains`, one lane array (6 L) each (`gains_of`)."""
GAIN_ROWS = Gains._fields  # the rows of a gain array G
ControlLaw = namedtuple('ControlLaw', ('gains', 'mask', 'limit', 'code', 'pv'))
"""`Gains`, axis mask (6), wrench limit (6 L), controller codes (L, `CONTROLLER_CODES`),
nominal model vector pv (PV_LEN L)."""
ReferenceSample = namedtuple('ReferenceSample', ('eta_d', 'eta_d_dot', 'eta_d_ddot'))
"""The reference at the sample time (6 L each)."""
Pose = namedtuple('Pose', ('eta', 'eta_dot'))
"""eta and eta_dot (6 L each) as the controller sees them."""
LawState = namedtuple('LawState', ('k1', 'lambda_', 'integral'))
"""Adaptive gain k1, GSTA integral lambda_, PID integral (6 L each).

lambda_ is the paper's lambda of eq. 12 (v = -K1 Phi1 + lambda, lambda_dot = -K2 Phi2), the
integral term of the GSTA; not the surface slope Lambda = diag(lambda_i) of eq. 15 (gain
`Lambda`). The trailing underscore because `lambda` is a Python keyword; the controller's
internals topic and its bags carry it as ``lambda.<axis>``."""
LawInternals = namedtuple('LawInternals', ('e', 'sigma', 'k1', 'k2', 'lambda_', 'v'))
"""What a step computed, per axis (6 L each): e, sigma, k1, k2, lambda_ (`LawState`), GSTA output v."""
LawOut = namedtuple('LawOut', ('tau', 'inner', 'a', 'trig'))
"""Wrench tau (6 L), `LawInternals`; scratch a (6 L) and trig (7 L: `euler_trig_s` of eta
after the step)."""


# --- GSTA and its gain laws [P eqs. 12-14, 43] (scalar kernels, and ufuncs of them for
# `auv_control.control.gsta`, built at their first call: `auv_control.runtime.jit.lazy_vectorize`)

@njit(**JIT_INLINE)
def phi1_s(s, mu1, mu2):
    """phi1 = mu1 |s|^(1/2) sgn(s) + mu2 s  [P eq. 12]."""
    return mu1 * math.sqrt(abs(s)) * sgn(s) + mu2 * s


@lazy_vectorize(['float64(float64, float64, float64)'], cache=True)
def phi1_k(s, mu1, mu2):
    """`phi1_s` as a numpy ufunc."""
    return phi1_s(s, mu1, mu2)


@njit(**JIT_INLINE)
def phi2_s(s, mu1, mu2):
    """phi2 = 1/2 mu1^2 sgn(s) + 3/2 mu1 mu2 |s|^(1/2) sgn(s) + mu2^2 s  [P eq. 12]."""
    return 0.5 * mu1 ** 2 * sgn(s) + 1.5 * mu1 * mu2 * math.sqrt(abs(s)) * sgn(s) + mu2 ** 2 * s


@lazy_vectorize(['float64(float64, float64, float64)'], cache=True)
def phi2_k(s, mu1, mu2):
    """`phi2_s` as a numpy ufunc."""
    return phi2_s(s, mu1, mu2)


@njit(**JIT_INLINE)
def k1_rate_iagsta_s(s, k1, omega, varsigma, mu, k_min, eta_bar):
    """IAGSTA k1_dot: omega sqrt(varsigma/2) sgn(|s| - mu) if k1 > k_min else eta_bar  [P eq. 13]."""
    return omega * math.sqrt(varsigma / 2.0) * sgn(abs(s) - mu) if k1 > k_min else eta_bar


@lazy_vectorize(['float64(float64, float64, float64, float64, float64, float64, float64)'], cache=True)
def k1_rate_iagsta_k(s, k1, omega, varsigma, mu, k_min, eta_bar):
    """`k1_rate_iagsta_s` as a numpy ufunc."""
    return k1_rate_iagsta_s(s, k1, omega, varsigma, mu, k_min, eta_bar)


@njit(**JIT_INLINE)
def k1_rate_agsta_s(s, omega, varsigma, mu):
    """AGSTA k1_dot: omega sqrt(varsigma/2) while |s| > mu, else 0  [P eq. 43]."""
    return omega * math.sqrt(varsigma / 2.0) if abs(s) > mu else 0.0


@lazy_vectorize(['float64(float64, float64, float64, float64)'], cache=True)
def k1_rate_agsta_k(s, omega, varsigma, mu):
    """`k1_rate_agsta_s` as a numpy ufunc."""
    return k1_rate_agsta_s(s, omega, varsigma, mu)


@njit(**JIT_INLINE)
def k2_of_k1_s(k1, eps, beta):
    """k2 = 2 eps k1 + beta + 4 eps^2  [P eq. 14]."""
    return 2.0 * eps * k1 + beta + 4.0 * eps ** 2


@lazy_vectorize(['float64(float64, float64, float64)'], cache=True)
def k2_of_k1_k(k1, eps, beta):
    """`k2_of_k1_s` as a numpy ufunc."""
    return k2_of_k1_s(k1, eps, beta)


@njit(**JIT_INLINE)
def gsta_output_s(s, k1, lambda_, mu1, mu2):
    """v = -k1 phi1(s) + lambda_  [P eq. 12]."""
    return -k1 * phi1_s(s, mu1, mu2) + lambda_


@lazy_vectorize(['float64(float64, float64, float64, float64, float64)'], cache=True)
def gsta_output_k(s, k1, lambda_, mu1, mu2):
    """`gsta_output_s` as a numpy ufunc."""
    return gsta_output_s(s, k1, lambda_, mu1, mu2)


@njit(**JIT_INLINE)
def lambda_rate_s(s, k2, mu1, mu2):
    """lambda_dot = -k2 phi2(s)  [P eq. 12]."""
    return -k2 * phi2_s(s, mu1, mu2)


@lazy_vectorize(['float64(float64, float64, float64, float64)'], cache=True)
def lambda_rate_k(s, k2, mu1, mu2):
    """`lambda_rate_s` as a numpy ufunc."""
    return lambda_rate_s(s, k2, mu1, mu2)


# --- model-based wrench [P eq. 11] and one control step -------------------------------------
# Lane kernels (``*_t``) as in `auv_control.model.dynamics_kernels`: lane arrays hold L vehicles, component c of
# vehicle j at c * L + j (``lane_rows(a, n, L)[c, j]``); the single-vehicle kernels call them
# with L = 1.

@njit(**JIT_INLINE)
def euler_trig_t(eta, trig, L):
    """trig (7 L) = `euler_trig_s` of the angles of eta (6 L)."""
    E, TR = lane_rows(eta, 6, L), lane_rows(trig, 7, L)
    for j in range(L):
        TR[0, j], TR[1, j], TR[2, j], TR[3, j], TR[4, j], TR[5, j], TR[6, j] = euler_trig_s(E[3, j], E[4, j], E[5, j])


@njit(**JIT_CALLED)
def _trig_s(trig, j, L):
    """The `euler_trig_s` 7-tuple (cos phi, sin phi, cos theta, sin theta, cos psi, sin psi,
    1 / cos theta) of vehicle j of the lane array trig (7 L)."""
    c = lane6_s(trig, 0, j, L)
    return c[0], c[1], c[2], c[3], c[4], c[5], lane_s(trig, 6, j, L)


@njit(**JIT_CALLED)
def _j_dot_nu_s(cf, sf, st, ict, R, nu):
    """J_dot(eta, nu) nu (6-tuple) from `j_dot_s`: its R_dot (row-major 9-tuple) and the rows of
    T_dot below the first (which is 0)."""
    rs, td = j_dot_s(cf, sf, st, ict, R, nu[3], nu[4], nu[5])
    return (0.0 + rs[0] * nu[0] + rs[1] * nu[1] + rs[2] * nu[2], 0.0 + rs[3] * nu[0] + rs[4] * nu[1] + rs[5] * nu[2],
            0.0 + rs[6] * nu[0] + rs[7] * nu[1] + rs[8] * nu[2],
            td[0] * nu[4] + td[1] * nu[5], td[2] * nu[4] + td[3] * nu[5], td[4] * nu[4] + td[5] * nu[5])


@node_called
@njit(**JIT_INLINE)
def model_wrench_t(pv, eta, eta_dot, a, out, trig, trig_ready, L):
    """The wrench tau = J^T M_eta(eta) [a - F(x)] of the nominal model  [P eq. 11], where a is
    the desired eta_ddot = eta_d_ddot + Lambda e_dot - v (`gsta_step_t`). With M_eta, C_eta,
    D_eta, g_eta of [P eq. 3] and F of [P eq. 9], in the body frame:

        tau = M nu_dot_d + C(nu) nu + D(nu) nu + g(eta),   nu_dot_d = J^-1 (a - J_dot nu),
        nu = J^-1 eta_dot,

    for lane arrays eta, eta_dot, a, out (6 L); trig (7 L) scratch, or `euler_trig_t` of eta
    already when trig_ready."""
    if not trig_ready:
        euler_trig_t(eta, trig, L)
    TAU = lane_rows(out, 6, L)
    for j in range(L):
        cf, sf, ct, st, cp, sp, ict = _trig_s(trig, j, L)
        R, Ti = rzyx_s(cf, sf, ct, st, cp, sp), t_inv_s(cf, sf, ct, st)
        e0, e1, e2, e3, e4, e5 = lane6_s(eta_dot, 0, j, L)
        nu = j_inv_s(R, Ti, e0, e1, e2, e3, e4, e5)
        A, Jd_nu = lane6_s(a, 0, j, L), _j_dot_nu_s(cf, sf, st, ict, R, nu)
        nu_dot_d = j_inv_s(R, Ti, A[0] - Jd_nu[0], A[1] - Jd_nu[1], A[2] - Jd_nu[2],
                           A[3] - Jd_nu[3], A[4] - Jd_nu[4], A[5] - Jd_nu[5])
        M_nu_dot = mat_vec_s(pv, PV_M, j, L, nu_dot_d)
        C_nu = coriolis_force_s(pv, j, L, nu)
        D_nu = damping_force_s(pv, j, L, nu)
        g = restoring_s(pv, j, L, R[6], R[7], R[8])
        # one line per axis: a tuple indexed by a loop variable would be a switch
        TAU[0, j] = M_nu_dot[0] + C_nu[0] + D_nu[0] + g[0]
        TAU[1, j] = M_nu_dot[1] + C_nu[1] + D_nu[1] + g[1]
        TAU[2, j] = M_nu_dot[2] + C_nu[2] + D_nu[2] + g[2]
        TAU[3, j] = M_nu_dot[3] + C_nu[3] + D_nu[3] + g[3]
        TAU[4, j] = M_nu_dot[4] + C_nu[4] + D_nu[4] + g[4]
        TAU[5, j] = M_nu_dot[5] + C_nu[5] + D_nu[5] + g[5]


@njit(**JIT_INLINE)
def model_wrench_into(pv, eta, eta_dot, a, out, w):
    """`model_wrench_t` for one vehicle; w (>= 7) scratch."""
    model_wrench_t(pv, eta, eta_dot, a, out, w, False, 1)


# --- the control law, one function per equation --------------------------------------------
# Lane kernels as above: component i of vehicle j at i * L + j (the index ij below).

@njit(**JIT_INLINE)
def gains_of(G):
    """The `Gains` record of a (16, 6 L) gain array (row r: gain GAIN_ROWS[r] of every axis and lane)."""
    return Gains(G[0], G[1], G[2], G[3], G[4], G[5], G[6], G[7], G[8], G[9], G[10], G[11], G[12], G[13], G[14],
                 G[15])


@njit(**JIT_INLINE)
def tracking_error_t(mask, eta_d, eta, e, L):
    """e = eta_d - eta with the angle errors wrapped to (-pi, pi], 0 on uncontrolled axes.

    In range, the wrap is the identity (`wrap_in_range_s`, no fmod call: the lane loop stays
    SIMD); a second pass wraps the rare lanes out of range with `wrap_s`."""
    for i in range(6):
        m = mask[i]
        for j in range(L):
            ij = i * L + j  # axis i of vehicle j
            d = eta_d[ij] - eta[ij] if m else 0.0
            e[ij] = wrap_in_range_s(d) if i >= 3 else d
        if i >= 3 and m:
            for j in range(L):
                ij = i * L + j
                d = eta_d[ij] - eta[ij]
                if not wraps_plainly_s(d):
                    e[ij] = wrap_s(d)


@njit(**JIT_INLINE)
def sliding_surface_s(e, e_dot, Lambda):
    """sigma = e_dot + Lambda e  [P eq. 15]."""
    return e_dot + Lambda * e


@njit(**JIT_INLINE)
def k1_rate_s(code, s, k1, omega, varsigma, mu, k_min, eta_bar):
    """k1_dot of the lane's gain law: IAGSTA [P eq. 13] or AGSTA [P eq. 43]; fixed-gain GSTA
    (and PID) keep k1. Both laws are computed and one selected: no branch in the lane loop."""
    r_iagsta = k1_rate_iagsta_s(s, k1, omega, varsigma, mu, k_min, eta_bar)
    r_agsta = k1_rate_agsta_s(s, omega, varsigma, mu)
    rate = r_iagsta if code == IAGSTA else r_agsta
    return rate if code == IAGSTA or code == AGSTA else 0.0


@njit(**JIT_INLINE)
def k1_step_s(k1, rate, dt, k_max):
    """Explicit-Euler step of k1, kept in [0, k_max]."""
    return min(max(k1 + dt * rate, 0.0), k_max)


@njit(**JIT_INLINE)
def pid_s(e, e_dot, integral, kp, ki, kd):
    """PID on eta: kp e + ki int(e) + kd e_dot, mapped to the body by J^T  [P eq. 3]."""
    return kp * e + ki * integral + kd * e_dot


@njit(**JIT_INLINE)
def pid_integral_step_s(integral, e, dt, i_max):
    """Explicit-Euler step of int(e), kept in [-i_max, i_max] (anti-windup)."""
    return min(max(integral + dt * e, -i_max), i_max)


@njit(**JIT_INLINE)
def j_transpose_s(R, T, a):
    """tau = J(eta)^T a = [R^T a[:3]; T^T a[3:]]  [P eq. 2] for R, T(Theta) row-major 9-tuples
    (T's first column is e_1) and the 6-tuple a."""
    a0, a1, a2, a3, a4, a5 = a
    return (0.0 + R[0] * a0 + R[3] * a1 + R[6] * a2, 0.0 + R[1] * a0 + R[4] * a1 + R[7] * a2,
            0.0 + R[2] * a0 + R[5] * a1 + R[8] * a2,
            a3, T[1] * a3 + T[4] * a4 + T[7] * a5, T[2] * a3 + T[5] * a4 + T[8] * a5)


@njit(**JIT_INLINE)
def saturate_s(t, limit):
    """The wrench component t clipped to [-limit, limit]."""
    return min(max(t, -limit), limit)


@njit(**JIT_INLINE)
def gsta_step_t(law, ref, eta_dot, state, nxt, inner, a, dt, adapt, L):
    """The GSTA lanes only (IAGSTA, AGSTA, GSTA codes): sliding surface [P eq. 15], GSTA output [P
    eq. 12] with k2 of k1 [P eq. 14], and, when adapt, the k1 law of the lane's controller and the
    lambda integral [P eq. 12]; a = the desired eta_ddot = eta_d_ddot + Lambda e_dot - v (input of
    eq. 11). inner.e holds e. A PID lane's a, internals, next state: untouched (`pid_step_t`)."""
    g, mask, code = law.gains, law.mask, law.code
    for i in range(6):
        m = mask[i]
        for j in range(L):
            if code[j] != PID:
                ij = i * L + j  # axis i of vehicle j
                e = inner.e[ij]
                e_dot = ref.eta_d_dot[ij] - eta_dot[ij] if m else 0.0
                sigma = sliding_surface_s(e, e_dot, g.Lambda[ij])                      # [P eq. 15]
                k1, lambda_ = state.k1[ij], state.lambda_[ij]
                k2 = k2_of_k1_s(k1, g.eps[ij], g.beta[ij])                             # [P eq. 14]
                v = gsta_output_s(sigma, k1, lambda_, g.mu1[ij], g.mu2[ij])            # [P eq. 12]
                k1_next, lambda_next = k1, lambda_
                if adapt:
                    rate = k1_rate_s(code[j], sigma, k1, g.omega[ij], g.varsigma[ij], g.mu[ij], g.k_min[ij],
                                     g.eta_bar[ij])                                    # [P eqs. 13, 43]
                    k1_next = k1_step_s(k1, rate, dt, g.k_max[ij]) if m else k1
                    lambda_next = lambda_ + dt * lambda_rate_s(sigma, k2, g.mu1[ij], g.mu2[ij]) if m else 0.0
                inner.sigma[ij], inner.k1[ij], inner.k2[ij], inner.lambda_[ij], inner.v[ij] = sigma, k1, k2, lambda_, v
                a[ij] = ref.eta_d_ddot[ij] + g.Lambda[ij] * e_dot - v if m else 0.0
                nxt.k1[ij], nxt.lambda_[ij], nxt.integral[ij] = k1_next, lambda_next, state.integral[ij]


@njit(**JIT_INLINE)
def pid_step_t(law, ref, eta_dot, state, nxt, inner, a, dt, adapt, L):
    """The PID lanes only: sliding surface [P eq. 15] (logged), a = `pid_s`, the PID integral advanced
    when adapt; GSTA internals 0, k1 and lambda kept. A GSTA lane's outputs: untouched (`gsta_step_t`)."""
    g, mask, code = law.gains, law.mask, law.code
    for i in range(6):
        m = mask[i]
        for j in range(L):
            if code[j] == PID:
                ij = i * L + j  # axis i of vehicle j
                e = inner.e[ij]
                e_dot = ref.eta_d_dot[ij] - eta_dot[ij] if m else 0.0
                integral = state.integral[ij]
                if adapt:
                    integral = pid_integral_step_s(integral, e, dt, g.i_max[ij])
                a[ij] = pid_s(e, e_dot, integral, g.kp[ij], g.ki[ij], g.kd[ij]) if m else 0.0
                inner.sigma[ij] = sliding_surface_s(e, e_dot, g.Lambda[ij])            # [P eq. 15]
                inner.k1[ij], inner.k2[ij], inner.lambda_[ij], inner.v[ij] = 0.0, 0.0, 0.0, 0.0
                nxt.k1[ij], nxt.lambda_[ij], nxt.integral[ij] = state.k1[ij], state.lambda_[ij], integral


@njit(**JIT_INLINE)
def control_step_t(law, ref, eta, eta_dot, state, nxt, out, dt, adapt, trig_ready, L):
    """One control step of L vehicles, per axis masked (records: `ControlLaw`, `ReferenceSample`,
    `LawState` state -> nxt, `LawOut` out; trig_ready: out.trig holds `euler_trig_t` of eta):

    e (`tracking_error_t`) -> the lane's law: GSTA with the lane's gain law (`gsta_step_t`) or
    PID (`pid_step_t`), each writing a, the internals and the next state of its own lanes only
    (the lane's controller code picks it: the calls commute) -> wrench: eq. 11 on every lane,
    branch-free, then J^T a in its place on a PID lane (a per-lane choice inside eq. 11's loop
    cost 7-10 % of the one-vehicle step) -> `saturate_s`."""
    inner, tau, a, trig = out.inner, out.tau, out.a, out.trig
    tracking_error_t(law.mask, ref.eta_d, eta, inner.e, L)
    gsta_step_t(law, ref, eta_dot, state, nxt, inner, a, dt, adapt, L)
    pid_step_t(law, ref, eta_dot, state, nxt, inner, a, dt, adapt, L)
    model_wrench_t(law.pv, eta, eta_dot, a, tau, trig, trig_ready, L)                  # [P eq. 11]
    TAU = lane_rows(tau, 6, L)
    for j in range(L):
        if law.code[j] == PID:
            cf, sf, ct, st, cp, sp, ict = _trig_s(trig, j, L)
            R, T = rzyx_s(cf, sf, ct, st, cp, sp), tzyx_s(cf, sf, st, ict)
            TAU[0, j], TAU[1, j], TAU[2, j], TAU[3, j], TAU[4, j], TAU[5, j] = j_transpose_s(R, T, lane6_s(a, 0, j, L))
    for i in range(6):
        m = law.mask[i]
        for j in range(L):
            ij = i * L + j  # axis i of vehicle j
            tau[ij] = saturate_s(tau[ij] if m else 0.0, law.limit[ij])


@njit(**JIT)
def control_step_into(law, ref, eta, eta_dot, state, nxt, out, dt, adapt):
    """`control_step_t` for one vehicle (out.trig computed here)."""
    control_step_t(law, ref, eta, eta_dot, state, nxt, out, dt, adapt, False, 1)


# --- node entry points: what the public core functions call from Python ------------------
# (see `auv_control.runtime.jit.node_entries`; the batch core calls the lane kernels above, inlined)
node_entries(globals(), ('model_wrench_into', 'control_step_into'))
