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

from auv_control.model.dynamics_kernels import PV_M, coriolis_force_s, damping_s, mat_row_s, restoring_s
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
from auv_control.runtime.jit import JIT, JIT_INLINE, lazy_vectorize, node_called, node_entries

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
LawState = namedtuple('LawState', ('k1', 'lam', 'integral'))
"""Adaptive gain k1, GSTA integral lambda, PID integral (6 L each)."""
LawInternals = namedtuple('LawInternals', ('e', 'sigma', 'k1', 'k2', 'lam', 'v'))
"""What a step computed, per axis (6 L each): e, sigma, k1, k2, lambda, GSTA output v."""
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
def gsta_output_s(s, k1, lam, mu1, mu2):
    """v = -k1 phi1(s) + lambda  [P eq. 12]."""
    return -k1 * phi1_s(s, mu1, mu2) + lam


@lazy_vectorize(['float64(float64, float64, float64, float64, float64)'], cache=True)
def gsta_output_k(s, k1, lam, mu1, mu2):
    """`gsta_output_s` as a numpy ufunc."""
    return gsta_output_s(s, k1, lam, mu1, mu2)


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
# vehicle l at c * L + l; the single-vehicle kernels call them with L = 1.

@njit(**JIT_INLINE)
def euler_trig_t(eta, trig, L):
    """trig (7 L) = `euler_trig_s` of the angles of eta (6 L)."""
    for l in range(L):
        (trig[l], trig[L + l], trig[2 * L + l], trig[3 * L + l], trig[4 * L + l], trig[5 * L + l],
         trig[6 * L + l]) = euler_trig_s(eta[3 * L + l], eta[4 * L + l], eta[5 * L + l])


@node_called
@njit(**JIT_INLINE)
def model_wrench_t(pv, eta, eta_dot, a, out, trig, trig_ready, L):
    """tau = M J^-1 (a - J_dot nu) + C(nu) nu + D(nu) nu + g(eta), nu = J^-1 eta_dot  [P eq. 11],
    for lane arrays eta, eta_dot, a, out (6 L); trig (7 L) scratch, or `euler_trig_t` of eta
    already when trig_ready."""
    if not trig_ready:
        euler_trig_t(eta, trig, L)
    for l in range(L):
        cf, sf, ct, st = trig[l], trig[L + l], trig[2 * L + l], trig[3 * L + l]
        cp, sp, ict = trig[4 * L + l], trig[5 * L + l], trig[6 * L + l]
        R = rzyx_s(cf, sf, ct, st, cp, sp)
        Ti = t_inv_s(cf, sf, ct, st)
        nu = j_inv_s(R, Ti, eta_dot[l], eta_dot[L + l], eta_dot[2 * L + l], eta_dot[3 * L + l],
                     eta_dot[4 * L + l], eta_dot[5 * L + l])
        rs, td = j_dot_s(cf, sf, st, ict, R, nu[3], nu[4], nu[5])
        y0 = a[l] - (0.0 + rs[0] * nu[0] + rs[1] * nu[1] + rs[2] * nu[2])    # a - J_dot nu
        y1 = a[L + l] - (0.0 + rs[3] * nu[0] + rs[4] * nu[1] + rs[5] * nu[2])
        y2 = a[2 * L + l] - (0.0 + rs[6] * nu[0] + rs[7] * nu[1] + rs[8] * nu[2])
        y3 = a[3 * L + l] - (td[0] * nu[4] + td[1] * nu[5])
        y4 = a[4 * L + l] - (td[2] * nu[4] + td[3] * nu[5])
        y5 = a[5 * L + l] - (td[4] * nu[4] + td[5] * nu[5])
        z = j_inv_s(R, Ti, y0, y1, y2, y3, y4, y5)
        f = coriolis_force_s(pv, l, L, nu[0], nu[1], nu[2], nu[3], nu[4], nu[5])
        g = restoring_s(pv, l, L, R[6], R[7], R[8])
        z0, z1, z2, z3, z4, z5 = z   # unrolled: a tuple indexed by a loop variable is a switch
        out[l] = mat_row_s(pv, PV_M, l, L, 0, z0, z1, z2, z3, z4, z5) + f[0] + damping_s(pv, l, L, 0, nu[0]) * nu[0] + g[0]
        out[L + l] = mat_row_s(pv, PV_M, l, L, 1, z0, z1, z2, z3, z4, z5) + f[1] + damping_s(pv, l, L, 1, nu[1]) * nu[1] + g[1]
        out[2 * L + l] = (mat_row_s(pv, PV_M, l, L, 2, z0, z1, z2, z3, z4, z5) + f[2]
                          + damping_s(pv, l, L, 2, nu[2]) * nu[2] + g[2])
        out[3 * L + l] = (mat_row_s(pv, PV_M, l, L, 3, z0, z1, z2, z3, z4, z5) + f[3]
                          + damping_s(pv, l, L, 3, nu[3]) * nu[3] + g[3])
        out[4 * L + l] = (mat_row_s(pv, PV_M, l, L, 4, z0, z1, z2, z3, z4, z5) + f[4]
                          + damping_s(pv, l, L, 4, nu[4]) * nu[4] + g[4])
        out[5 * L + l] = (mat_row_s(pv, PV_M, l, L, 5, z0, z1, z2, z3, z4, z5) + f[5]
                          + damping_s(pv, l, L, 5, nu[5]) * nu[5] + g[5])


@njit(**JIT_INLINE)
def model_wrench_into(pv, eta, eta_dot, a, out, w):
    """`model_wrench_t` for one vehicle; w (>= 7) scratch."""
    model_wrench_t(pv, eta, eta_dot, a, out, w, False, 1)


# --- the control law, one function per equation --------------------------------------------
# Lane kernels (``*_t``) as in `auv_control.model.dynamics_kernels`: lane arrays hold L vehicles, component i of
# vehicle l at i * L + l (the index j below); the single-vehicle kernels call them with L = 1.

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
        for l in range(L):
            j = i * L + l
            d = eta_d[j] - eta[j] if m else 0.0
            e[j] = wrap_in_range_s(d) if i >= 3 else d
        if i >= 3 and m:
            for l in range(L):
                j = i * L + l
                d = eta_d[j] - eta[j]
                if not wraps_plainly_s(d):
                    e[j] = wrap_s(d)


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
def j_transpose_s(R, T, a0, a1, a2, a3, a4, a5):
    """tau = J(eta)^T a = [R^T a[:3]; T^T a[3:]]  [P eq. 2] for R, T(Theta) row-major 9-tuples
    (T's first column is e_1)."""
    return (0.0 + R[0] * a0 + R[3] * a1 + R[6] * a2, 0.0 + R[1] * a0 + R[4] * a1 + R[7] * a2,
            0.0 + R[2] * a0 + R[5] * a1 + R[8] * a2,
            a3, T[1] * a3 + T[4] * a4 + T[7] * a5, T[2] * a3 + T[5] * a4 + T[8] * a5)


@njit(**JIT_INLINE)
def saturate_s(t, limit):
    """The wrench component t clipped to [-limit, limit]."""
    return min(max(t, -limit), limit)


@njit(**JIT_INLINE)
def gsta_step_t(law, ref, eta_dot, state, nxt, inner, a, dt, adapt, L):
    """Sliding surface [P eq. 15], GSTA output [P eq. 12] with k2 of k1 [P eq. 14], and, when
    adapt, the k1 law of the lane's controller and the lambda integral [P eq. 12]; a = the
    desired eta_ddot = eta_d_ddot + Lambda e_dot - v (input of eq. 11). inner.e holds e."""
    g, mask, code = law.gains, law.mask, law.code
    for i in range(6):
        m = mask[i]
        for l in range(L):
            j = i * L + l
            e = inner.e[j]
            e_dot = ref.eta_d_dot[j] - eta_dot[j] if m else 0.0
            sigma = sliding_surface_s(e, e_dot, g.Lambda[j])                           # [P eq. 15]
            k1, lam = state.k1[j], state.lam[j]
            k2 = k2_of_k1_s(k1, g.eps[j], g.beta[j])                                    # [P eq. 14]
            v = gsta_output_s(sigma, k1, lam, g.mu1[j], g.mu2[j])                       # [P eq. 12]
            k1_next, lam_next = k1, lam
            if adapt:
                rate = k1_rate_s(code[l], sigma, k1, g.omega[j], g.varsigma[j], g.mu[j], g.k_min[j],
                                 g.eta_bar[j])                                         # [P eqs. 13, 43]
                k1_next = k1_step_s(k1, rate, dt, g.k_max[j]) if m else k1
                lam_next = lam + dt * lambda_rate_s(sigma, k2, g.mu1[j], g.mu2[j]) if m else 0.0
            inner.sigma[j], inner.k1[j], inner.k2[j], inner.lam[j], inner.v[j] = sigma, k1, k2, lam, v
            a[j] = ref.eta_d_ddot[j] + g.Lambda[j] * e_dot - v if m else 0.0
            nxt.k1[j], nxt.lam[j], nxt.integral[j] = k1_next, lam_next, state.integral[j]


@njit(**JIT_INLINE)
def pid_step_t(law, ref, eta_dot, state, nxt, inner, a, dt, adapt, L):
    """For the PID lanes: a = `pid_s` (in place of the GSTA's), the PID integral advanced when
    adapt; the GSTA internals zeroed, k1 and lambda kept."""
    g, mask, code = law.gains, law.mask, law.code
    for i in range(6):
        m = mask[i]
        for l in range(L):
            if code[l] == PID:
                j = i * L + l
                e = inner.e[j]
                e_dot = ref.eta_d_dot[j] - eta_dot[j] if m else 0.0
                integral = state.integral[j]
                if adapt:
                    integral = pid_integral_step_s(integral, e, dt, g.i_max[j])
                a[j] = pid_s(e, e_dot, integral, g.kp[j], g.ki[j], g.kd[j]) if m else 0.0
                inner.k1[j], inner.k2[j], inner.lam[j], inner.v[j] = 0.0, 0.0, 0.0, 0.0
                nxt.k1[j], nxt.lam[j], nxt.integral[j] = state.k1[j], state.lam[j], integral


@njit(**JIT_INLINE)
def control_step_t(law, ref, eta, eta_dot, state, nxt, out, dt, adapt, trig_ready, L):
    """One control step of L vehicles, per axis masked (records: `ControlLaw`, `ReferenceSample`,
    `LawState` state -> nxt, `LawOut` out; trig_ready: out.trig holds `euler_trig_t` of eta):

    e (`tracking_error_t`) -> GSTA with the lane's gain law (`gsta_step_t`) or PID (`pid_step_t`)
    -> wrench: tau = eq. 11 on the nominal model (GSTA) or J^T a (PID) -> `saturate_s`.
    """
    inner, tau, a, trig = out.inner, out.tau, out.a, out.trig
    tracking_error_t(law.mask, ref.eta_d, eta, inner.e, L)
    gsta_step_t(law, ref, eta_dot, state, nxt, inner, a, dt, adapt, L)
    pid_step_t(law, ref, eta_dot, state, nxt, inner, a, dt, adapt, L)
    model_wrench_t(law.pv, eta, eta_dot, a, tau, trig, trig_ready, L)                  # [P eq. 11]
    for l in range(L):
        if law.code[l] == PID:
            cf, sf, ct, st = trig[l], trig[L + l], trig[2 * L + l], trig[3 * L + l]
            R = rzyx_s(cf, sf, ct, st, trig[4 * L + l], trig[5 * L + l])
            T = tzyx_s(cf, sf, st, trig[6 * L + l])
            (tau[l], tau[L + l], tau[2 * L + l], tau[3 * L + l], tau[4 * L + l],
             tau[5 * L + l]) = j_transpose_s(R, T, a[l], a[L + l], a[2 * L + l], a[3 * L + l], a[4 * L + l],
                                             a[5 * L + l])
    for i in range(6):
        m = law.mask[i]
        for l in range(L):
            j = i * L + l
            tau[j] = saturate_s(tau[j] if m else 0.0, law.limit[j])


@njit(**JIT)
def control_step_into(law, ref, eta, eta_dot, state, nxt, out, dt, adapt):
    """`control_step_t` for one vehicle (out.trig computed here)."""
    control_step_t(law, ref, eta, eta_dot, state, nxt, out, dt, adapt, False, 1)


# --- node entry points: what the public core functions call from Python ------------------
# (see `auv_control.runtime.jit.node_entries`; the batch core calls the lane kernels above, inlined)
node_entries(globals(), ('model_wrench_into', 'control_step_into'))
