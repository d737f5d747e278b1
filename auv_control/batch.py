"""Batch core: N closed loops at once (own plant, model, gains, seed, disturbances each).

Every vehicle runs `run_vehicle_k` below, which calls the same kernels
(`auv_sim.kernels`, `auv_control.kernels`) as the single-vehicle path
(`auv_control.closed_loop.simulate` through the public core functions), in the same order:
plant RK4 with substeps, sensors, depth observer (or Levant), IAGSTA / AGSTA / GSTA / PID,
constrained allocation, thruster lag, pushes, waves and the Gauss-Markov current. There is
no second copy of the maths; N = 1 uses the same kernel.

Sensor noise is drawn inside the kernel from the counter-based stream of the case's seed
(`auv_sim.kernels.normals_into`, the stream `simulate` draws through `NoiseStream`): draw
i of step k is number k * n_draw + i of the stream, on any thread and chunk. The current's
Gauss-Markov noise comes from the schedule's own numpy generator in the same order as
`simulate`, drawn per chunk in Python for the vehicles that have a current. So a batch row
equals the single-vehicle run.
"""
from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np
from numba import njit, prange

from auv_control.allocation import SAT_TOL, Allocator
from auv_control.closed_loop import LoopConfig, LoopResult
from auv_control.kernels import (CONTROLLER_CODES, GAIN_ROWS, allocate_into, control_step_into,
                                 depth_observer_k, eta_from_sensors_into, levant_k,
                                 vertical_acceleration_k)
from auv_control.params import ControllerParams
from auv_sim.disturbance import DisturbanceSchedule, pack_pushes
from auv_sim.kinematics import GIMBAL_TOL
from auv_sim.kernels import (JIT, PV_G, PV_RHO, depth_from_pressure_k, euler_from_quat_into,
                             imu_into, normals_into, ou_step_k, plant_dynamics_into, plant_step_into,
                             pressure_k, push_wrench_add, rotation_from_quat_into, specific_force_into,
                             lag_gain_k, stream_key_k, thrust_wrench_into, thruster_lag_into, wave_wrench_add)
from auv_sim.plant import initial_state as plant_initial_state
from auv_sim.trajectory import Reference
from auv_sim.vehicle import VehicleParams

__all__ = ['BatchCase', 'BatchResult', 'simulate_batch']

GIMBAL_TOL_K = GIMBAL_TOL
SAT_TOL_K = SAT_TOL
Scratch = namedtuple('Scratch', ['w', 'R', 'K', 'SS', 'inner', 'xd', 'fsp', 'q', 'om', 'acc', 'eta', 'eta_dot',
                                 'tau', 'cmd', 'xn', 'k1n', 'lamn', 'intn', 'tt', 'vc', 'zero3', 'dw', 'nz', 'nb'])


@njit(**JIT)
def make_scratch(n):
    """Per-vehicle scratch arrays of `run_vehicle_k` (allocated once per chunk)."""
    return Scratch(np.empty(64), np.empty((3, 3)), np.empty((5, 13)), np.empty((3, 6, 6)), np.empty((6, 6)),
                   np.empty(13), np.empty(3), np.empty(4), np.empty(3), np.empty(3), np.empty(6), np.empty(6),
                   np.empty(6), np.empty(n), np.empty(13), np.empty(6), np.empty(6), np.empty(6), np.empty(n),
                   np.zeros(3), np.zeros(3), np.empty(6), np.zeros(10), np.empty(10))

# log columns of one step: 11 blocks of 6 (LoopResult order) then thrust_cmd, thrust (n each)
LOG6 = ('eta', 'nu', 'eta_d', 'eta_hat', 'eta_dot_hat', 'sigma', 'k1', 'k2', 'lam', 'tau', 'unmet')
# per-vehicle scalar state: observer z, w, levant z0 z1 z2, initialised flag, failed flag, current V, beta
S_Z, S_W, S_L0, S_L1, S_L2, S_INIT, S_FAIL, S_CV, S_CB = range(9)
# current parameters: mean speed, mean direction, mu, sigma, v_min, v_max, direction mu, direction sigma, vertical
C_LEN = 9


@dataclass(frozen=True)
class BatchCase:
    """One vehicle of a batch: nominal model, simulated plant (default: model), gains, sensor
    seed, disturbance schedule (None: none) and initial pose (None: the LoopConfig's)."""

    model: VehicleParams
    params: ControllerParams
    seed: int = 0
    plant: VehicleParams | None = None
    disturbance: DisturbanceSchedule | None = None
    initial_eta: Sequence[float] | None = None


@dataclass
class BatchResult:
    """Logs (N, steps, ...) in `LoopResult` order when recorded, the final plant states and
    per-vehicle status (0 ok, 1 stopped at the Euler singularity theta = +-pi/2)."""

    t: np.ndarray
    logs: dict[str, np.ndarray] = field(default_factory=dict)
    x: np.ndarray | None = None
    status: np.ndarray | None = None

    def result(self, i: int) -> LoopResult:
        """Vehicle i as a LoopResult (needs record=True)."""
        return LoopResult(t=self.t, **{k: v[i] for k, v in self.logs.items()})


@njit(**JIT)
def run_vehicle_k(k0, k1_, dt, substeps, x, thrust, tau_total, k1, lam, integ, st, pv_plant, pv_model,
                  G, mask, limit, ctype, sd, key, cols, REF, cur, cnz, pushes, waves, has_dist, depth_mode,
                  L, bandwidth, P, WB, wA, lo, hi, active, Nn, Bm, f_min, f_max, tc, failed, log, do_log):
    """Control periods k0..k1_-1 of one vehicle (the loop of `closed_loop.simulate`), in place.

    Sensor noise: draws k * n_draw .. of stream `key` into the columns `cols` of a row of 10;
    REF (K, 3, 6) the reference, cnz (K * substeps, 2) the current's noise of the chunk.
    """
    S = make_scratch(thrust.shape[0])
    n = thrust.shape[0]
    w, R3, K5, SS, inner = S.w, S.R, S.K, S.SS, S.inner
    xd, fsp, q, om, acc = S.xd, S.fsp, S.q, S.om, S.acc
    eta, eta_dot, tau, cmd, xn, k1n, lamn, intn, tt, vc, zero3 = (S.eta, S.eta_dot, S.tau, S.cmd, S.xn,
                                                                  S.k1n, S.lamn, S.intn, S.tt, S.vc, S.zero3)
    nz = S.nz
    nd = cols.shape[0]
    nb = S.nb[:nd]
    h = dt / substeps
    gain = np.empty(n)  # thruster lag over h
    for i in range(n):
        gain[i] = lag_gain_k(tc[i], h)
    for k in range(k0, k1_):
        if st[S_FAIL] != 0.0:
            break
        c = k - k0
        t = k * dt
        ref = REF[c]
        normals_into(key, k * nd, nb)
        for i in range(nd):
            nz[cols[i]] = nb[i]
        # sensors at t (specific force from the dynamics of the wrench acting now, no current)
        plant_dynamics_into(x, pv_plant, tau_total, zero3, zero3, xd, R3, w)
        specific_force_into(pv_plant, x, xd, fsp, R3)
        imu_into(x, fsp, sd[1], sd[2], sd[3], nz, q, om, acc, w)
        pr = pressure_k(x[2], pv_plant[PV_RHO], pv_plant[PV_G], sd[0], nz[9])
        depth = depth_from_pressure_k(pr, pv_model[PV_RHO], pv_model[PV_G])
        if depth_mode == 1:
            if st[S_INIT] == 0.0:
                st[S_L0], st[S_L1], st[S_L2] = depth, 0.0, 0.0
            else:
                st[S_L0], st[S_L1], st[S_L2] = levant_k(st[S_L0], st[S_L1], st[S_L2], depth, dt, L)
            z_hat, w_hat = st[S_L0], st[S_L1]
        else:
            a_z = vertical_acceleration_k(q, acc, pv_model[PV_G], R3)
            if st[S_INIT] == 0.0:
                st[S_Z], st[S_W] = depth, 0.0
            else:
                st[S_Z], st[S_W] = depth_observer_k(st[S_Z], st[S_W], depth, a_z, dt, bandwidth)
            z_hat, w_hat = st[S_Z], st[S_W]
        st[S_INIT] = 1.0
        euler_from_quat_into(q, eta[3:6])
        if abs(math.cos(eta[4])) < GIMBAL_TOL_K:
            st[S_FAIL] = 1.0
            break
        eta_from_sensors_into(z_hat, w_hat, q, om, eta, eta_dot, R3)
        control_step_into(G, mask, limit, ctype, pv_model, ref[0], ref[1], ref[2], eta, eta_dot,
                          k1, lam, integ, dt, True, tau, k1n, lamn, intn, inner, SS, w)
        allocate_into(P, WB, wA, lo, hi, active, Nn, tau, cmd, SAT_TOL_K)
        if do_log:
            row = log[k]
            for i in range(3):
                row[i] = x[i]
            euler_from_quat_into(x[3:7], row[3:6])
            for i in range(6):
                row[6 + i] = x[7 + i]
                row[12 + i] = ref[0, i]
                row[18 + i] = eta[i]
                row[24 + i] = eta_dot[i]
                row[30 + i] = inner[1, i]
                row[36 + i] = inner[2, i]
                row[42 + i] = inner[3, i]
                row[48 + i] = inner[4, i]
                row[54 + i] = tau[i]
                s = 0.0
                for j in range(n):
                    s += Bm[i, j] * cmd[j]
                row[60 + i] = tau[i] - s
            for j in range(n):
                row[66 + j] = cmd[j]
                row[66 + n + j] = thrust[j]
        for i in range(6):
            k1[i] = k1n[i]
            lam[i] = lamn[i]
            integ[i] = intn[i]
        # plant over [t, t + dt]
        for j in range(substeps):
            thruster_lag_into(thrust, cmd, f_min, f_max, gain, failed, tt)
            thrust[:] = tt[:n]
            thrust_wrench_into(Bm, thrust, tau_total)
            vc[:] = 0.0
            if has_dist:
                rotation_from_quat_into(x[3:7], R3)
                dw = S.dw
                dw[:] = 0.0
                push_wrench_add(pushes, t + j * h, R3, dw)
                wave_wrench_add(waves, t + j * h, R3, x[2], dw)
                for i in range(6):
                    tau_total[i] = tau_total[i] + dw[i]
                if cur[0] >= 0.0:  # Gauss-Markov current  (Fossen 2011, section 8.3)
                    v = ou_step_k(st[S_CV], cur[0], cur[2], cur[3], h, cnz[c * substeps + j, 0])
                    st[S_CV] = min(max(v, cur[4]), cur[5])
                    st[S_CB] = ou_step_k(st[S_CB], cur[1], cur[6], cur[7], h, cnz[c * substeps + j, 1])
                    vc[0] = st[S_CV] * math.cos(st[S_CB])
                    vc[1] = st[S_CV] * math.sin(st[S_CB])
                    vc[2] = cur[8]
            plant_step_into(x, pv_plant, tau_total, h, vc, zero3, xn, K5, R3, w)
            x[:] = xn


@njit(cache=True, error_model='numpy', parallel=True)
def run_chunk_k(k0, k1_, dt, substeps, X, TH, TT, K1, LAM, INT, ST, PVP, PVM, G, mask, LIM, CT, SD, KEY, COLS,
                REF, CUR, CNZ, CIDX, PUSH, NPUSH, WAVES, NWAVES, HASD, depth_mode, L, bandwidth, P, WB, wA, lo, hi,
                active, Nn, Bm, f_min, f_max, tc, failed, LOG, do_log):
    """Steps k0..k1_-1 of every vehicle (prange over vehicles); KEY (N,) noise stream keys,
    CNZ (M, K*substeps, 2) the current's noise of the vehicles with one (row CIDX[v])."""
    for v in prange(X.shape[0]):
        run_vehicle_k(k0, k1_, dt, substeps, X[v], TH[v], TT[v], K1[v], LAM[v], INT[v], ST[v], PVP[v], PVM[v],
                      G[v], mask, LIM[v], CT[v], SD[v], KEY[v], COLS, REF, CUR[v], CNZ[CIDX[v]], PUSH[v, :NPUSH[v]],
                      WAVES[v, :NWAVES[v]], HASD[v], depth_mode, L, bandwidth, P, WB, wA, lo, hi, active, Nn,
                      Bm, f_min, f_max, tc, failed, LOG[v], do_log)


def _noise_counts(noise) -> tuple[int, list[int]]:
    """Columns drawn per step by simulate's sensors, in order, and where they go in a row of 10."""
    cols = ([0, 1, 2] if noise.attitude > 0 else []) + [3, 4, 5, 6, 7, 8] + ([9] if noise.pressure > 0 else [])
    return len(cols), cols


def simulate_batch(cases: Sequence[BatchCase], reference: Reference, cfg: LoopConfig = LoopConfig(),
                   record: bool = True, chunk: int = 250, threads: int | None = None) -> BatchResult:
    """Run every case for cfg.duration (cfg.seed and cfg.initial_eta are per case here).

    Shared by the batch: the reference, timing, noise levels, depth-rate estimator, failed
    thrusters and the thruster layout (of the first case's plant). With record=False only the
    final state is kept (memory O(N)); logs are (N, steps, ...) otherwise.
    """
    import numba
    before = numba.get_num_threads()
    # no more threads than vehicles: an idle worker of the prange spins and, on a busy
    # machine, takes CPU from the one that works (N = 1 ran 7x slower with 2 threads)
    numba.set_num_threads(max(1, min(before if threads is None else threads, len(cases))))
    try:
        return _simulate_batch(cases, reference, cfg, record, chunk)
    finally:
        numba.set_num_threads(before)


def _simulate_batch(cases: Sequence[BatchCase], reference: Reference, cfg: LoopConfig, record: bool,
                    chunk: int) -> BatchResult:
    N = len(cases)
    plants = [c.plant or c.model for c in cases]
    th = plants[0].thrusters
    n = th.n
    alloc = Allocator(th.positions, th.directions, th.f_min, th.f_max)
    failed = np.zeros(n, dtype=bool)
    failed[list(cfg.failed_thrusters)] = True
    plan = alloc._plan(alloc._failed_key(np.flatnonzero(failed))) if failed.any() else alloc._plan0
    Nn = plan.N if plan.N is not None else np.zeros((len(plan.active), 0))
    n_steps = int(round(cfg.duration / cfg.dt))
    t_log = np.arange(n_steps) * cfg.dt

    X = np.array([plant_initial_state(np.array(cfg.initial_eta if c.initial_eta is None else c.initial_eta,
                                               dtype=float)) for c in cases])
    TH, TT = np.zeros((N, n)), np.zeros((N, 6))
    tables = [c.params for c in cases]
    G = np.array([[[getattr(g, name) for g in p.gains] for name in GAIN_ROWS] for p in tables])
    K1 = G[:, GAIN_ROWS.index('k1_init'), :].copy()
    LAM, INT = np.zeros((N, 6)), np.zeros((N, 6))
    mask = np.array(tables[0].axis_mask())
    if any(p.axis_mask() != tables[0].axis_mask() for p in tables):
        raise ValueError('all cases of a batch must control the same axes')
    LIM = np.array([p.wrench_limit for p in tables], dtype=float)
    CT = np.array([CONTROLLER_CODES[p.controller_type] for p in tables], dtype=np.int64)
    ST = np.zeros((N, 9))
    PVP = np.array([p.pv for p in plants])
    PVM = np.array([c.model.pv for c in cases])
    sdv = cfg.noise
    SD = np.tile([sdv.pressure, sdv.attitude, sdv.gyro, sdv.accel], (N, 1)).astype(float)
    KEY = np.array([stream_key_k(int(c.seed)) for c in cases], dtype=np.uint64)
    COLS = np.array(_noise_counts(sdv)[1], dtype=np.int64)

    dists = [c.disturbance for c in cases]
    HASD = np.array([d is not None for d in dists])
    CUR = np.full((N, C_LEN), -1.0)
    push_rows = [pack_pushes(d.pushes) if d is not None else np.zeros((0, 10)) for d in dists]
    wave_vecs = [d.waves.packed() if d is not None and d.waves is not None else np.zeros(0) for d in dists]
    NPUSH = np.array([len(r) for r in push_rows], dtype=np.int64)
    NWAVES = np.array([len(w) for w in wave_vecs], dtype=np.int64)
    PUSH = np.zeros((N, max(1, NPUSH.max()), 10))
    WAVES = np.zeros((N, max(1, NWAVES.max())))
    cur_rngs: list[Any] = [None] * N
    for i, d in enumerate(dists):
        PUSH[i, :NPUSH[i]] = push_rows[i]
        WAVES[i, :NWAVES[i]] = wave_vecs[i]
        if d is not None and d.current_model is not None:
            cm = d.current_model
            CUR[i] = [cm.mean_speed, cm.mean_direction, cm.mu, cm.sigma, cm.v_min, cm.v_max,
                      cm.direction_mu, cm.direction_sigma, cm.vertical]
            ST[i, S_CV], ST[i, S_CB] = cm.speed, cm.direction
            cur_rngs[i] = cm.rng
    with_current = [i for i in range(N) if cur_rngs[i] is not None]
    CIDX = np.zeros(N, dtype=np.int64)
    CIDX[with_current] = np.arange(len(with_current))
    # chunk boundaries: every step at which a parametric change falls due starts a chunk
    bounds = set(range(0, n_steps, chunk))
    for d in dists:
        if d is not None:
            for tc_, _ in d.parametric:
                k = int(np.searchsorted(t_log, tc_, side='left'))
                if k < n_steps:
                    bounds.add(k)
    bounds = sorted(bounds) + [n_steps]
    R_all = np.ascontiguousarray(np.stack(reference.sample_many(t_log), axis=1)) if n_steps else np.zeros((0, 3, 6))
    width = 66 + 2 * n
    LOG = np.zeros((N, n_steps if record else 1, width))
    depth_mode = 1 if cfg.depth_rate == 'levant' else 0
    for a, b in zip(bounds[:-1], bounds[1:]):
        if a == b:
            continue
        for i, d in enumerate(dists):  # parametric changes due at step a
            if d is not None and d.parametric:
                for change in d.parametric_due(t_log[a - 1] if a else -math.inf, t_log[a]):
                    plants[i] = plants[i].with_changes(**change)
                    PVP[i] = plants[i].pv
        K = b - a
        CNZ = np.zeros((max(1, len(with_current)), K * cfg.substeps if with_current else 1, 2))
        for m, i in enumerate(with_current):
            if ST[i, S_FAIL] == 0.0:
                CNZ[m] = cur_rngs[i].standard_normal((K * cfg.substeps, 2))
        run_chunk_k(a, b, cfg.dt, cfg.substeps, X, TH, TT, K1, LAM, INT, ST, PVP, PVM, G, mask, LIM, CT, SD,
                    KEY, COLS, np.ascontiguousarray(R_all[a:b]), CUR, CNZ, CIDX, PUSH, NPUSH, WAVES, NWAVES, HASD, depth_mode,
                    cfg.depth_rate_L, cfg.observer_bandwidth, plan.P, plan.WB, alloc._w, alloc._lo, alloc._hi,
                    plan.active, np.ascontiguousarray(Nn), alloc.B, np.asarray(th.f_min, float),
                    np.asarray(th.f_max, float), np.asarray(th.time_constant, float), failed, LOG, record)
    logs: dict[str, np.ndarray] = {}
    if record:
        for j, name in enumerate(LOG6):
            logs[name] = LOG[:, :, 6 * j:6 * j + 6]
        logs['thrust_cmd'] = LOG[:, :, 66:66 + n]
        logs['thrust'] = LOG[:, :, 66 + n:66 + 2 * n]
    return BatchResult(t=t_log, logs=logs, x=X, status=ST[:, S_FAIL].astype(int))
