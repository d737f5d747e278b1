"""The vehicle model's dynamics M nu_dot + C(nu) nu + D(nu) nu + g(eta) = tau  [P eq. 1],
written once as numba kernels on plain float64 arrays: the vehicle vector ``pv`` that holds
M, M^-1, D and the restoring parameters, C(nu) [Fossen 2011 eq. 6.43], D(nu), g(eta), the
body acceleration nu_dot, and the inverted pressure-sensor model (hydrostatics).

`auv_control.model.dynamics` delegates here (keeping its own signatures); the kinematics the model
takes its rotation R from are `auv_control.model.kinematics_kernels`. The controller's kernels
(`auv_control.control.law_kernels`), the plant's (`auv_sim.plant.kernels`) and the batch core
(`auv_sim.batch.core`) build on both, so the controller's nominal model and the simulated plant
share one copy of the maths.

Conventions: ``*_into`` kernels write their result into the last array argument(s) and
allocate nothing (the batch inner loop runs them millions of times); scratch arrays are
passed in. ``*_t`` kernels work on lane arrays, ``*_s`` helpers return scalars or tuples.
A vehicle is a flat vector ``pv`` (layout below, built by `vehicle_vector`).
Fossen (2011) notation; [P eq. N] is the paper's equation N.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from auv_control.runtime.jit import JIT_CALLED, JIT_INLINE, node_called, node_entries  # numba set-up first

# --- vehicle vector layout (VehicleParams -> pv) ----------------------------------------
PV_M, PV_MI, PV_DL, PV_DQ, PV_DS = 0, 36, 72, 78, 84
PV_W, PV_B, PV_RG, PV_RB, PV_RHO, PV_G = 90, 91, 92, 95, 98, 99
PV_MS = 100  # Ms = (M + M^T) / 2 of C(nu)  [Fossen 2011 eq. 6.43]
PV_LEN = 136


def vehicle_vector(p) -> np.ndarray:
    """Flat float64 vector of a VehicleParams: M, M^-1, D_L, D_NL, damping scale, W, B, r_g, r_b, rho, g, Ms."""
    pv = np.empty(PV_LEN)
    pv[PV_M:PV_M + 36] = np.asarray(p.M, dtype=float).ravel()
    pv[PV_MI:PV_MI + 36] = np.asarray(p.M_inv, dtype=float).ravel()
    pv[PV_DL:PV_DL + 6] = p.linear_damping
    pv[PV_DQ:PV_DQ + 6] = p.quadratic_damping
    pv[PV_DS:PV_DS + 6] = np.broadcast_to(np.asarray(p.damping_scale, dtype=float), (6,))
    pv[PV_W] = p.W
    pv[PV_B] = p.B
    pv[PV_RG:PV_RG + 3] = p.r_g
    pv[PV_RB:PV_RB + 3] = p.r_b
    pv[PV_RHO] = p.rho
    pv[PV_G] = p.gravity
    M = pv[PV_M:PV_M + 36].reshape(6, 6)
    pv[PV_MS:PV_MS + 36] = (0.5 * (M + M.T)).ravel()
    return pv


# --- lanes ----------------------------------------------------------------------------------
# The batch core keeps L vehicles side by side: component c of vehicle j is element c * L + j
# of a flat "lane array" (structure of arrays): `lane_s`, `lane3_s` and `lane6_s` below read
# it, and a lane kernel that loops over components views it as rows,
# ``auv_control.runtime.lanes.lane_rows(a, n, L)[c, j]``. Lane kernels (``*_t``, last argument L) loop
# over the vehicles innermost around straight-line code, which LLVM compiles to SIMD
# instructions; scalar helpers (``*_s``) return tuples so that their results stay in
# registers. The single-vehicle kernels (``*_into``) are the same code with L = 1, where a
# lane array is the plain vector: one copy of the maths. The two paths round alike up to
# where LLVM fuses a multiply-add (FMA) in one and not the other (1e-12 N on the wrench).

# --- dynamics [P eq. 1] -------------------------------------------------------------------

# The dynamics below read a vehicle's parameters from the lane array pv (PV_LEN * L): entry c
# of vehicle j is `lane_s(pv, c, j, L)`.

@njit(**JIT_CALLED)
def lane_s(a, c, j, L):
    """Component c of vehicle j of the lane array a (e.g. ``lane_s(pv, PV_W, j, L)``: its weight W)."""
    return a[c * L + j]


@njit(**JIT_CALLED)
def lane3_s(a, c, j, L):
    """Components c, c + 1, c + 2 of vehicle j of the lane array a (a 3-vector such as r_g at PV_RG)."""
    return lane_s(a, c, j, L), lane_s(a, c + 1, j, L), lane_s(a, c + 2, j, L)


@njit(**JIT_CALLED)
def lane6_s(a, c, j, L):
    """Components c .. c + 5 of vehicle j of the lane array a (a 6-vector such as tau, eta or nu)."""
    return (lane_s(a, c, j, L), lane_s(a, c + 1, j, L), lane_s(a, c + 2, j, L), lane_s(a, c + 3, j, L),
            lane_s(a, c + 4, j, L), lane_s(a, c + 5, j, L))


@node_called
@njit(**JIT_CALLED)
def mat_row_s(pv, base, j, L, i, h):
    """Row i of the 6x6 matrix stored row-major at pv[base:] (vehicle j) times the 6-tuple h."""
    b = base + 6 * i
    return (0.0 + lane_s(pv, b, j, L) * h[0] + lane_s(pv, b + 1, j, L) * h[1] + lane_s(pv, b + 2, j, L) * h[2]
            + lane_s(pv, b + 3, j, L) * h[3] + lane_s(pv, b + 4, j, L) * h[4] + lane_s(pv, b + 5, j, L) * h[5])


@njit(**JIT_CALLED)
def mat_vec_s(pv, base, j, L, h):
    """The 6x6 matrix stored row-major at pv[base:] (vehicle j) times the 6-tuple h (a 6-tuple)."""
    return (mat_row_s(pv, base, j, L, 0, h), mat_row_s(pv, base, j, L, 1, h), mat_row_s(pv, base, j, L, 2, h),
            mat_row_s(pv, base, j, L, 3, h), mat_row_s(pv, base, j, L, 4, h), mat_row_s(pv, base, j, L, 5, h))


@njit(**JIT_CALLED)
def coriolis_force_s(pv, j, L, nu):
    """C(nu) nu = [-a x omega; -a x v - b x omega], [a; b] = Ms nu, of C(nu) =
    [[0, -S(a)], [-S(a), -S(b)]]  [Fossen 2011 eq. 6.43], for the 6-tuple nu."""
    u, v, w, p, q, r = nu
    a0, a1, a2, b0, b1, b2 = mat_vec_s(pv, PV_MS, j, L, nu)
    return (-(a1 * r - a2 * q), -(a2 * p - a0 * r), -(a0 * q - a1 * p),
            -(a1 * w - a2 * v) - (b1 * r - b2 * q),
            -(a2 * u - a0 * w) - (b2 * p - b0 * r),
            -(a0 * v - a1 * u) - (b0 * q - b1 * p))


@njit(**JIT_CALLED)
def damping_s(pv, j, L, i, nu_i):
    """Diagonal entry i of D(nu) = damping scale * (D_L + D_NL |nu|)."""
    return lane_s(pv, PV_DS + i, j, L) * (lane_s(pv, PV_DL + i, j, L) + lane_s(pv, PV_DQ + i, j, L) * abs(nu_i))


@njit(**JIT_CALLED)
def damping_force_s(pv, j, L, nu):
    """D(nu) nu (6-tuple) for the 6-tuple nu; D(nu) is diagonal (`damping_s`)."""
    return (damping_s(pv, j, L, 0, nu[0]) * nu[0], damping_s(pv, j, L, 1, nu[1]) * nu[1],
            damping_s(pv, j, L, 2, nu[2]) * nu[2], damping_s(pv, j, L, 3, nu[3]) * nu[3],
            damping_s(pv, j, L, 4, nu[4]) * nu[4], damping_s(pv, j, L, 5, nu[5]) * nu[5])


@njit(**JIT_INLINE)
def damping_k(pv, i, nu_i):
    """`damping_s` of a single vehicle vector pv."""
    return damping_s(pv, 0, 1, i, nu_i)


@njit(**JIT_INLINE)
def damping_diag_into(pv, nu, d):
    """diag of D(nu)."""
    for i in range(6):
        d[i] = damping_k(pv, i, nu[i])


@njit(**JIT_CALLED)
def restoring_s(pv, j, L, r20, r21, r22):
    """g(eta) for the last row (r20, r21, r22) of R body -> NED: weight W at r_g, buoyancy B at r_b  [P eq. 1]."""
    W, B = lane_s(pv, PV_W, j, L), lane_s(pv, PV_B, j, L)
    fg0, fg1, fg2 = r20 * W, r21 * W, r22 * W      # R^T (W e_z)
    fb0, fb1, fb2 = -r20 * B, -r21 * B, -r22 * B   # -R^T (B e_z)
    gx, gy, gz = lane3_s(pv, PV_RG, j, L)   # r_g
    bx, by, bz = lane3_s(pv, PV_RB, j, L)   # r_b
    return (-(fg0 + fb0), -(fg1 + fb1), -(fg2 + fb2),
            -((gy * fg2 - gz * fg1) + (by * fb2 - bz * fb1)),
            -((gz * fg0 - gx * fg2) + (bz * fb0 - bx * fb2)),
            -((gx * fg1 - gy * fg0) + (bx * fb1 - by * fb0)))


@njit(**JIT_INLINE)
def restoring_into(pv, R, g):
    """g(eta) into g (6,) for R (3, 3)."""
    g[0], g[1], g[2], g[3], g[4], g[5] = restoring_s(pv, 0, 1, R[2, 0], R[2, 1], R[2, 2])


@njit(**JIT_INLINE)
def nu_dot_s(pv, tau, v_c, v_c_dot, j, L, R, u, v, w, p, q, r):
    """Body acceleration from M nu_r_dot + C(nu_r) nu_r + D(nu_r) nu_r + g = tau  [P eq. 1] for
    nu = (u, v, w, p, q, r), rotation R (9-tuple) and nu_r = nu - nu_c, NED current v_c (zeros: none);
    vehicle j of the lane arrays tau (6 L), v_c, v_c_dot (3 L)."""
    vc0, vc1, vc2 = lane3_s(v_c, 0, j, L)
    c0 = R[0] * vc0 + R[3] * vc1 + R[6] * vc2   # nu_c = [R^T v_c; 0]
    c1 = R[1] * vc0 + R[4] * vc1 + R[7] * vc2
    c2 = R[2] * vc0 + R[5] * vc1 + R[8] * vc2
    n0, n1, n2 = u - c0, v - c1, w - c2
    f = coriolis_force_s(pv, j, L, (n0, n1, n2, p, q, r))
    g = restoring_s(pv, j, L, R[6], R[7], R[8])
    t0, t1, t2 = lane3_s(tau, 0, j, L)
    t3, t4, t5 = lane3_s(tau, 3, j, L)
    h = (t0 - f[0] - damping_s(pv, j, L, 0, n0) * n0 - g[0],
         t1 - f[1] - damping_s(pv, j, L, 1, n1) * n1 - g[1],
         t2 - f[2] - damping_s(pv, j, L, 2, n2) * n2 - g[2],
         t3 - f[3] - damping_s(pv, j, L, 3, p) * p - g[3],
         t4 - f[4] - damping_s(pv, j, L, 4, q) * q - g[4],
         t5 - f[5] - damping_s(pv, j, L, 5, r) * r - g[5])
    d0, d1, d2 = lane3_s(v_c_dot, 0, j, L)
    a = mat_vec_s(pv, PV_MI, j, L, h)
    # M^-1 rhs + nu_c_dot, nu_c_dot = [-omega x nu_c + R^T v_c_dot; 0]
    return (a[0] + (-(q * c2 - r * c1) + R[0] * d0 + R[3] * d1 + R[6] * d2),
            a[1] + (-(r * c0 - p * c2) + R[1] * d0 + R[4] * d1 + R[7] * d2),
            a[2] + (-(p * c1 - q * c0) + R[2] * d0 + R[5] * d1 + R[8] * d2),
            a[3], a[4], a[5])


@njit(**JIT_INLINE)
def nu_dot_into(pv, R, nu, tau, v_c, v_c_dot, out):
    """nu_dot (6,) of `nu_dot_s` for R (3, 3)."""
    Rt = (R[0, 0], R[0, 1], R[0, 2], R[1, 0], R[1, 1], R[1, 2], R[2, 0], R[2, 1], R[2, 2])
    out[0], out[1], out[2], out[3], out[4], out[5] = nu_dot_s(pv, tau, v_c, v_c_dot, 0, 1, Rt, nu[0], nu[1], nu[2],
                                                              nu[3], nu[4], nu[5])


# --- pressure sensor model, inverted (estimation) --------------------------------------

P_ATM = 101325.0  # Pa, atmospheric pressure at the surface (absolute pressure sensors read p_atm + rho g z)


@njit(**JIT_INLINE)
def depth_from_pressure_k(pressure, rho, gravity):
    """Depth z (m, down) from absolute pressure."""
    return (pressure - P_ATM) / (rho * gravity)


# --- node entry points: what the public core functions call from Python ------------------
# (see `auv_control.runtime.jit.node_entries`; the batch core calls the lane kernels above, inlined)
node_entries(globals(), ('damping_diag_into', 'restoring_into', 'nu_dot_into'))
