"""The batch core's kernels: the closed-loop step of one tile of TILE vehicles in lane arrays
(component c of vehicle j at c * TILE + j, viewed as rows: `auv_control.runtime.lanes`),
written once. `run_tile_k`
runs, per control period: sensors (with the plant profile's sensor stages), the controller
step (the one the controller node runs: `auv_control.control.step_kernels.controller_step_t`),
constrained allocation, the log, the profile's thruster chain (`auv_sim.plant.realism_kernels`), and
the plant over the period (disturbances, then `auv_sim.plant.period_kernels.plant_substeps_t`:
thruster lag, RK4 substeps). The disturbances are
those of the node suite's disturbance node (`auv_sim.nodes.disturbance`), which the lockstep
simulator holds over the period: the wrench of pushes and waves at t_k from the state at t_k,
and the current advanced by one period (not at step 0), both held (zero-order hold) over
[t_k, t_k + dt]. `auv_sim.batch.core` packs the cases into the records below.
"""
from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from auv_control.allocation.allocator import SAT_TOL
from auv_control.allocation.allocator_kernels import allocate_bounded_into, allocate_fast_t
from auv_control.control.law_kernels import (
    ControlLaw,
    LawInternals,
    LawOut,
    LawState,
    Pose,
    ReferenceSample,
    gains_of,
)
from auv_control.control.step_kernels import controller_step_t
from auv_control.estimation.estimator_kernels import EST_LEN, Estimator, Sensors
from auv_control.model.dynamics_kernels import PV_G, PV_RHO, depth_from_pressure_k, lane_s
from auv_control.model.kinematics import GIMBAL_TOL
from auv_control.model.kinematics_kernels import euler_s, rotation_from_wxyz_into
from auv_control.runtime.jit import JIT, JIT_INLINE
from auv_control.runtime.lanes import lane_rows
from auv_sim.plant.kernels import (
    current_velocity_s,
    gauss_markov_current_s,
    imu_t,
    lag_gain_k,
    normals_t,
    plant_dynamics_t,
    pressure_k,
    push_wrench_add,
    specific_force_t,
    wave_wrench_add,
)
from auv_sim.plant.period_kernels import plant_substeps_t
from auv_sim.plant.realism_kernels import BIAS_ROWS, sensor_chain_t, thruster_chain_t

GIMBAL_TOL_K = GIMBAL_TOL
SAT_TOL_K = SAT_TOL

# per-vehicle scalar state: the estimator's (EST_LEN rows, `auv_control.estimation.estimator_kernels.estimate_t`),
# failed flag, current speed V and direction beta, gyro bias (3 rows from S_BG)
S_FAIL, S_CV, S_CB, S_BG = EST_LEN, EST_LEN + 1, EST_LEN + 2, EST_LEN + 3
S_LEN = EST_LEN + 6
N_ROWS = BIAS_ROWS[-1] + 1  # rows of a step's noise: attitude, gyro, accel, pressure, gyro bias
# current parameters (CUR rows; mean speed < 0: no current)
(C_SPEED, C_DIRECTION, C_MU, C_SIGMA, C_VMIN, C_VMAX, C_DIRECTION_MU, C_DIRECTION_SIGMA,
 C_VERTICAL) = range(9)
C_LEN = 9
# log columns of one step: 11 blocks of 6 (LoopResult order) then thrust_cmd, thrust (n each)
LOG6 = ('eta', 'nu', 'eta_d', 'eta_hat', 'eta_dot_hat', 'sigma', 'k1', 'k2', 'lambda_', 'tau', 'unmet')

# Records of the batch core's arguments (lane arrays: one row per tile in `run_chunk_k`, that
# row in `run_tile_k`; per vehicle: one row per vehicle, the tile's rows in `run_tile_k`).
Loop = namedtuple('Loop', ('dt', 'substeps', 'mask', 'sd', 'cols', 'depth_mode', 'levant_L', 'bandwidth'))
"""Shared by the batch: control period, plant substeps, axis mask, noise sd (pressure, roll and
pitch, gyro, accel, yaw), the noise rows drawn per step (of N_ROWS), the fields of the `Estimator` record
(flat: numba's parallel loop, which ran the tiles before, took no record of scalars inside a record)."""
Tiles = namedtuple('Tiles', ('X', 'TH', 'TT', 'K1', 'LAM', 'INT', 'ST', 'TD', 'SD'))
"""State (lane arrays): plant x (13), thrusts (n), total wrench (6), k1, lambda, PID integral
(6 each), scalar state (S_LEN), the delay lines of the thruster commands and of the sensor
samples (`auv_sim.plant.realism_kernels`: N n and `sensor_state_len`)."""
Vehicles = namedtuple('Vehicles', ('PVP', 'PVS', 'PVM', 'G', 'LIM', 'CT', 'KEY'))
"""Parameters (lane arrays): plant vector, plant vector the sensors see at a chunk's first
step (the plant of the period before it: a parametric change made at that step acts from its
plant period on, as in the node suite), nominal model vector, gains (16, 6 L), wrench limits,
controller codes, noise stream keys."""
Disturbances = namedtuple('Disturbances', ('HAS', 'CUR', 'CNZ', 'CROW', 'PUSH', 'NPUSH', 'WAVES', 'NWAVES'))
"""Per vehicle: any disturbance, current parameters (C_LEN), the chunk's current noise (rows
CROW; CNZ (M, K, 2) for all: one pair per control period), pushes (rows of 10) and their
count, packed waves and their length."""
Thrusters = namedtuple('Thrusters', ('B', 'f_min', 'f_max', 'time_constant', 'failed'))
"""Shared: allocation matrix (6, n), limits, lag time constants, failed flags."""
Allocation = namedtuple('Allocation', ('P', 'WB', 'w', 'lo', 'hi', 'active', 'N'))
"""Shared: the fields of an `auv_control.allocation.allocator.AllocationPlan`."""


@njit(**JIT_INLINE)
def sense_t(t_k, tile, par, pv, v_c, loop, prof, scratch, sensors, L):
    """Sensors at t_k, as the period that has just ended leaves the vehicle (the simulator
    node's): specific force from the dynamics of plant pv under the wrench of that period's
    last substep and its current v_c (3 L); IMU and pressure with the noise of draws
    k * n_draw .. of each lane's stream, the profile's sensor stages (`sensor_chain_t`), depth
    from the pressure."""
    XD, FSP, NZ, Z3, PR = scratch
    normals_t(par.KEY, t_k * loop.cols.shape[0], loop.cols, NZ, L)
    plant_dynamics_t(tile.X, pv, tile.TT, v_c, Z3, XD, L)
    specific_force_t(pv, tile.X, XD, FSP, L)
    sd = loop.sd
    imu_t(tile.X, FSP, sd[1], sd[4], sd[2], sd[3], NZ, sensors.q, sensors.omega, sensors.f, L)
    for j in range(L):
        PR[j] = pressure_k(lane_s(tile.X, 2, j, L), lane_s(pv, PV_RHO, j, L), lane_s(pv, PV_G, j, L), sd[0],
                           lane_s(NZ, 9, j, L))
    sensor_chain_t(prof, PR, sensors.q, sensors.omega, sensors.f, NZ[BIAS_ROWS[0] * L:N_ROWS * L],
                   tile.ST[S_BG * L:(S_BG + 3) * L], tile.SD, t_k, L)
    for j in range(L):
        sensors.depth[j] = depth_from_pressure_k(PR[j], lane_s(par.PVM, PV_RHO, j, L), lane_s(par.PVM, PV_G, j, L))


@njit(**JIT_INLINE)
def allocate_t(alloc, alive, tau, u, need, tau1, u1, L):
    """Thrust commands u (n L) for the wrenches tau (6 L): the fast path for every lane, the
    bounded one (`allocate_bounded_into`) for the live lanes that need it."""
    allocate_fast_t(alloc.P, tau, u, alloc.lo, alloc.hi, SAT_TOL_K, need, L)
    T, U = lane_rows(tau, 6, L), lane_rows(u, u1.shape[0], L)
    for j in range(L):
        if need[j] and alive[j]:
            tau1[:] = T[:, j]
            allocate_bounded_into(alloc.WB, alloc.w, alloc.lo, alloc.hi, alloc.active, alloc.N, tau1, u1)
            U[:, j] = u1


@njit(**JIT_INLINE)
def current_velocity_l(dist, ST, j, VC, L):
    """Vehicle j's NED current (lane j of VC, 3 L) from its state: speed V and direction beta
    (`current_velocity_s`, as `auv_sim.disturbance.schedule.GaussMarkovCurrent.velocity`)."""
    V3 = lane_rows(VC, 3, L)
    V3[0, j], V3[1, j], V3[2, j] = current_velocity_s(lane_s(ST, S_CV, j, L), lane_s(ST, S_CB, j, L),
                                                      dist.CUR[j, C_VERTICAL])


@njit(**JIT_INLINE)
def disturbance_l(dist, j, c, k, dt, tile, R3, dw, DW, VC, L):
    """Vehicle j's disturbances of control period k, as the disturbance node publishes them for
    t_k: the wrench of pushes and waves at t_k from the state at t_k into DW (6 L), and the
    current (Gauss-Markov speed and direction, `gauss_markov_current_s`, advanced by dt with
    noise column c of the chunk; not advanced at step 0) into VC (3 L)."""
    X, S = lane_rows(tile.X, 13, L), lane_rows(tile.ST, S_LEN, L)
    t = k * dt
    rotation_from_wxyz_into(X[3, j], X[4, j], X[5, j], X[6, j], R3)
    dw[:] = 0.0
    push_wrench_add(dist.PUSH[j, :dist.NPUSH[j]], t, R3, dw)
    wave_wrench_add(dist.WAVES[j, :dist.NWAVES[j]], t, R3, X[2, j], dw)
    lane_rows(DW, 6, L)[:, j] = dw
    cur = dist.CUR[j]
    if cur[C_SPEED] >= 0.0:
        if k > 0:
            n2 = dist.CNZ[dist.CROW[j], c]
            S[S_CV, j], S[S_CB, j] = gauss_markov_current_s(
                S[S_CV, j], S[S_CB, j], cur[C_SPEED], cur[C_DIRECTION], cur[C_MU], cur[C_SIGMA],
                cur[C_VMIN], cur[C_VMAX], cur[C_DIRECTION_MU], cur[C_DIRECTION_SIGMA], dt, n2[0], n2[1])
        current_velocity_l(dist, tile.ST, j, VC, L)


@njit(**JIT_INLINE)
def plant_period_t(c, k, loop, tile, par, dist, thr, cmd, gain, alive, scratch, L):
    """The plant over [t_k, t_k + dt]: the period's disturbances (`disturbance_l`, held over
    it), then loop.substeps steps of thruster lag towards cmd, thrust wrench plus the
    disturbance wrench, RK4 with the current (`plant_substeps_t`, the simulator node's plant
    period; a stopped vehicle keeps its state)."""
    THN, VC, Z3, XN, KS, R3, dw, DW = scratch
    VC[:] = 0.0
    for j in range(L):
        if dist.HAS[j]:
            disturbance_l(dist, j, c, k, loop.dt, tile, R3, dw, DW, VC, L)
    plant_substeps_t(loop.dt, loop.substeps, tile.X, tile.TH, tile.TT, par.PVP, thr.B, thr.f_min, thr.f_max, gain,
                     thr.failed, cmd, dist.HAS, DW, VC, alive, (THN, Z3, XN, KS), L)


@njit(**JIT)
def run_tile_k(k0, k1, loop, prof, tile, par, dist, alloc, thr, REF, LOG, do_log, lanes):
    """Control periods k0..k1-1 of the len(lanes) vehicles of one tile, in place (records
    above; prof the plant profile's `auv_sim.plant.realism_kernels.Profile`). REF (K, 3, 6) the
    reference of the chunk; LOG per vehicle of the tile. A vehicle stopped at the Euler
    singularity keeps its state and is no longer logged."""
    L = len(lanes)
    n = thr.B.shape[1]
    h = loop.dt / loop.substeps
    gain = np.empty(n)  # thruster lag over h
    for i in range(n):
        gain[i] = lag_gain_k(thr.time_constant[i], h)
    Z3 = np.zeros(3 * L)
    sense_scratch = (np.zeros(13 * L), np.zeros(3 * L), np.zeros(N_ROWS * L), Z3, np.zeros(L))
    plant_scratch = (np.zeros(n * L), np.zeros(3 * L), Z3, np.zeros(13 * L), np.zeros(52 * L), np.zeros((3, 3)),
                     np.zeros(6), np.zeros(6 * L))
    VS = np.zeros(3 * L)  # the current the sensors see: that of the period before
    sensors = Sensors(np.zeros(L), np.zeros(4 * L), np.zeros(3 * L), np.zeros(3 * L))
    RF = np.zeros(18 * L)
    ref = ReferenceSample(RF[:6 * L], RF[6 * L:12 * L], RF[12 * L:])
    law = ControlLaw(gains_of(par.G), loop.mask, par.LIM, par.CT, par.PVM)
    est = Estimator(loop.depth_mode, loop.levant_L, loop.bandwidth)
    state = LawState(tile.K1, tile.LAM, tile.INT)
    nxt = LawState(np.zeros(6 * L), np.zeros(6 * L), np.zeros(6 * L))
    pose = Pose(np.zeros(6 * L), np.zeros(6 * L))
    INNER = np.zeros((6, 6 * L))
    out = LawOut(np.zeros(6 * L), LawInternals(INNER[0], INNER[1], INNER[2], INNER[3], INNER[4], INNER[5]),
                 np.zeros(6 * L), np.zeros(7 * L))
    CMD, TGT = np.zeros(n * L), np.zeros(n * L)  # commanded forces, thrust targets of the lag
    NEED, ALIVE = np.zeros(L, np.bool_), np.zeros(L, np.bool_)
    tau1, u1 = np.zeros(6), np.zeros(n)
    ST = tile.ST
    S, RF18 = lane_rows(ST, S_LEN, L), lane_rows(RF, 18, L)
    for k in range(k0, k1):
        alive = 0
        for j in range(L):
            ALIVE[j] = S[S_FAIL, j] == 0.0
            alive += ALIVE[j]
        if alive == 0:
            break
        c = k - k0
        for j in range(L):
            if k > 0 and dist.CUR[j, C_SPEED] >= 0.0:
                current_velocity_l(dist, ST, j, VS, L)
        sense_t(k, tile, par, par.PVS if k == k0 else par.PVP, VS, loop, prof, sense_scratch, sensors, L)
        for r in range(18):
            v = REF[c, r // 6, r % 6]
            for j in range(L):
                RF18[r, j] = v
        controller_step_t(law, est, ST[:EST_LEN * L], ref, sensors, pose, state, nxt, out, loop.dt, True, L)
        for j in range(L):
            if ALIVE[j] and abs(lane_s(out.trig, 2, j, L)) < GIMBAL_TOL_K:  # cos theta
                S[S_FAIL, j] = 1.0
                ALIVE[j] = False
        allocate_t(alloc, ALIVE, out.tau, CMD, NEED, tau1, u1, L)
        if do_log:
            for j in range(L):
                if ALIVE[j]:
                    _log_row(LOG[j, k], j, L, tile, RF, pose, out, CMD, thr.B)
        state.k1[:] = nxt.k1
        state.lambda_[:] = nxt.lambda_
        state.integral[:] = nxt.integral
        thruster_chain_t(prof, CMD, thr.f_min, thr.f_max, tile.TD, k, TGT, L)
        plant_period_t(c, k, loop, tile, par, dist, thr, TGT, gain, ALIVE, plant_scratch, L)


@njit(**JIT_INLINE)
def _log_row(row, j, L, tile, RF, pose, out, CMD, B):
    """One log row of vehicle j (LOG6 blocks, then thrust_cmd and thrust)."""
    n = B.shape[1]
    X, inner = lane_rows(tile.X, 13, L), out.inner
    U, TH = lane_rows(CMD, n, L), lane_rows(tile.TH, n, L)
    for i in range(3):
        row[i] = X[i, j]
    row[3], row[4], row[5] = euler_s(X[3, j], X[4, j], X[5, j], X[6, j])
    for i in range(6):
        row[6 + i] = X[7 + i, j]
        row[12 + i] = lane_s(RF, i, j, L)
        row[18 + i] = lane_s(pose.eta, i, j, L)
        row[24 + i] = lane_s(pose.eta_dot, i, j, L)
        row[30 + i] = lane_s(inner.sigma, i, j, L)
        row[36 + i] = lane_s(inner.k1, i, j, L)
        row[42 + i] = lane_s(inner.k2, i, j, L)
        row[48 + i] = lane_s(inner.lambda_, i, j, L)
        tau = lane_s(out.tau, i, j, L)
        row[54 + i] = tau
        s = 0.0
        for u in range(n):
            s += B[i, u] * U[u, j]
        row[60 + i] = tau - s
    for u in range(n):
        row[66 + u] = U[u, j]
        row[66 + n + u] = TH[u, j]


@njit(cache=True, error_model='numpy', nogil=True)
def run_chunk_k(b0, b1, k0, k1, loop, prof, tiles, vehicles, dist, alloc, thr, REF, LOG, do_log, lanes):
    """Steps k0..k1-1 of tiles b0..b1-1, one after another: `run_tile_k` on row b of the lane
    arrays of `tiles` and `vehicles`, and on the tile's rows of the per-vehicle arrays. Without
    the GIL, so that threads run disjoint ranges of tiles side by side (`auv_sim.batch.core`).
    Not a numba parallel loop (prange): that had LLVM compile the tile function once more, for
    its parallel region (16-22 % of the core's compile CPU, docs/performance.md)."""
    L = len(lanes)
    for b in range(b0, b1):
        a, e = b * L, (b + 1) * L
        tile = Tiles(tiles.X[b], tiles.TH[b], tiles.TT[b], tiles.K1[b], tiles.LAM[b], tiles.INT[b], tiles.ST[b],
                     tiles.TD[b], tiles.SD[b])
        par = Vehicles(vehicles.PVP[b], vehicles.PVS[b], vehicles.PVM[b], vehicles.G[b], vehicles.LIM[b],
                       vehicles.CT[b], vehicles.KEY[b])
        d = Disturbances(dist.HAS[a:e], dist.CUR[a:e], dist.CNZ, dist.CROW[a:e], dist.PUSH[a:e], dist.NPUSH[a:e],
                         dist.WAVES[a:e], dist.NWAVES[a:e])
        run_tile_k(k0, k1, loop, prof, tile, par, d, alloc, thr, REF, LOG[a:e], do_log, lanes)
