"""The batch core's kernels: the closed-loop step of one tile of TILE vehicles in lane arrays
(component c of vehicle l at c * TILE + l, `auv_sim.plant.kernels`), written once. `run_tile_k`
runs, per control period: sensors (with the plant profile's sensor stages), the controller
step (the one the controller node runs: `auv_control.control.step_kernels.controller_step_t`),
constrained allocation, the log, the profile's thruster chain (`auv_sim.plant.realism_kernels`), and
the plant over the period (disturbances, thruster lag, RK4 substeps). The disturbances are
those of the node suite's disturbance node (`auv_sim.nodes.disturbance`), which the lockstep
simulator holds over the period: the wrench of pushes and waves at t_k from the state at t_k,
and the current advanced by one period (not at step 0), both held (zero-order hold) over
[t_k, t_k + dt]. `auv_sim.batch.core` packs the cases into the records below.
"""
from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit, prange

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
from auv_sim.plant.kernels import (
    current_velocity_s,
    gauss_markov_current_s,
    imu_t,
    lag_gain_k,
    normals_t,
    plant_dynamics_t,
    plant_step_t,
    pressure_k,
    push_wrench_add,
    specific_force_t,
    thrust_wrench_t,
    thruster_lag_t,
    wave_wrench_add,
)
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
LOG6 = ('eta', 'nu', 'eta_d', 'eta_hat', 'eta_dot_hat', 'sigma', 'k1', 'k2', 'lam', 'tau', 'unmet')

# Records of the batch core's arguments (lane arrays: one row per tile in `run_chunk_k`, that
# row in `run_tile_k`; per vehicle: one row per vehicle, the tile's rows in `run_tile_k`).
Loop = namedtuple('Loop', ('dt', 'substeps', 'mask', 'sd', 'cols', 'depth_mode', 'levant_L', 'bandwidth'))
"""Shared by the batch: control period, plant substeps, axis mask, noise sd (pressure, roll and
pitch, gyro, accel, yaw), the noise rows drawn per step (of N_ROWS), the fields of the `Estimator` record
(flat: numba's parallel loop takes no record of scalars inside a record)."""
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
    plant_dynamics_t(tile.X, 0, pv, tile.TT, v_c, Z3, XD, 0, L)
    specific_force_t(pv, tile.X, XD, FSP, L)
    sd = loop.sd
    imu_t(tile.X, FSP, sd[1], sd[4], sd[2], sd[3], NZ, sensors.q, sensors.omega, sensors.f, L)
    for l in range(L):
        PR[l] = pressure_k(tile.X[2 * L + l], lane_s(pv, PV_RHO, l, L), lane_s(pv, PV_G, l, L), sd[0],
                           NZ[9 * L + l])
    sensor_chain_t(prof, PR, sensors.q, sensors.omega, sensors.f, NZ[BIAS_ROWS[0] * L:N_ROWS * L],
                   tile.ST[S_BG * L:(S_BG + 3) * L], tile.SD, t_k, L)
    for l in range(L):
        sensors.depth[l] = depth_from_pressure_k(PR[l], lane_s(par.PVM, PV_RHO, l, L), lane_s(par.PVM, PV_G, l, L))


@njit(**JIT_INLINE)
def allocate_t(alloc, alive, tau, u, need, tau1, u1, L):
    """Thrust commands u (n L) for the wrenches tau (6 L): the fast path for every lane, the
    bounded one (`allocate_bounded_into`) for the live lanes that need it."""
    allocate_fast_t(alloc.P, tau, u, alloc.lo, alloc.hi, SAT_TOL_K, need, L)
    for l in range(L):
        if need[l] and alive[l]:
            for i in range(6):
                tau1[i] = tau[i * L + l]
            allocate_bounded_into(alloc.WB, alloc.w, alloc.lo, alloc.hi, alloc.active, alloc.N, tau1, u1)
            for j in range(u1.shape[0]):
                u[j * L + l] = u1[j]


@njit(**JIT_INLINE)
def current_velocity_l(dist, ST, l, VC, L):
    """Vehicle l's NED current (lane l of VC, 3 L) from its state: speed V and direction beta
    (`current_velocity_s`, as `auv_sim.disturbance.schedule.GaussMarkovCurrent.velocity`)."""
    VC[l], VC[L + l], VC[2 * L + l] = current_velocity_s(ST[S_CV * L + l], ST[S_CB * L + l], dist.CUR[l, C_VERTICAL])


@njit(**JIT_INLINE)
def disturbance_l(dist, l, c, k, dt, tile, R3, dw, DW, VC, L):
    """Vehicle l's disturbances of control period k, as the disturbance node publishes them for
    t_k: the wrench of pushes and waves at t_k from the state at t_k into DW (6 L), and the
    current (Gauss-Markov speed and direction, `gauss_markov_current_s`, advanced by dt with
    noise column c of the chunk; not advanced at step 0) into VC (3 L)."""
    X, ST = tile.X, tile.ST
    t = k * dt
    rotation_from_wxyz_into(X[3 * L + l], X[4 * L + l], X[5 * L + l], X[6 * L + l], R3)
    dw[:] = 0.0
    push_wrench_add(dist.PUSH[l, :dist.NPUSH[l]], t, R3, dw)
    wave_wrench_add(dist.WAVES[l, :dist.NWAVES[l]], t, R3, X[2 * L + l], dw)
    for i in range(6):
        DW[i * L + l] = dw[i]
    cur = dist.CUR[l]
    if cur[C_SPEED] >= 0.0:
        if k > 0:
            n2 = dist.CNZ[dist.CROW[l], c]
            ST[S_CV * L + l], ST[S_CB * L + l] = gauss_markov_current_s(
                ST[S_CV * L + l], ST[S_CB * L + l], cur[C_SPEED], cur[C_DIRECTION], cur[C_MU], cur[C_SIGMA],
                cur[C_VMIN], cur[C_VMAX], cur[C_DIRECTION_MU], cur[C_DIRECTION_SIGMA], dt, n2[0], n2[1])
        current_velocity_l(dist, ST, l, VC, L)


@njit(**JIT_INLINE)
def plant_period_t(c, k, loop, tile, par, dist, thr, cmd, gain, alive, scratch, L):
    """The plant over [t_k, t_k + dt]: the period's disturbances (`disturbance_l`, held over
    it), then loop.substeps RK4 steps of thruster lag towards cmd, thrust wrench plus the
    disturbance wrench, RK4 with the current (a stopped vehicle keeps its state)."""
    THN, VC, Z3, XN, KS, R3, dw, DW = scratch
    h = loop.dt / loop.substeps
    X = tile.X
    VC[:] = 0.0
    for l in range(L):
        if dist.HAS[l]:
            disturbance_l(dist, l, c, k, loop.dt, tile, R3, dw, DW, VC, L)
    for _ in range(loop.substeps):
        thruster_lag_t(tile.TH, cmd, thr.f_min, thr.f_max, gain, thr.failed, THN, L)
        tile.TH[:] = THN
        thrust_wrench_t(thr.B, tile.TH, tile.TT, L)
        for l in range(L):
            if dist.HAS[l]:
                for i in range(6):
                    tile.TT[i * L + l] = tile.TT[i * L + l] + DW[i * L + l]
        plant_step_t(X, par.PVP, tile.TT, h, VC, Z3, XN, KS, L)
        for i in range(13):
            for l in range(L):
                if alive[l]:
                    X[i * L + l] = XN[i * L + l]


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
    for k in range(k0, k1):
        alive = 0
        for l in range(L):
            ALIVE[l] = ST[S_FAIL * L + l] == 0.0
            alive += ALIVE[l]
        if alive == 0:
            break
        c = k - k0
        for l in range(L):
            if k > 0 and dist.CUR[l, C_SPEED] >= 0.0:
                current_velocity_l(dist, ST, l, VS, L)
        sense_t(k, tile, par, par.PVS if k == k0 else par.PVP, VS, loop, prof, sense_scratch, sensors, L)
        for r in range(18):
            v = REF[c, r // 6, r % 6]
            for l in range(L):
                RF[r * L + l] = v
        controller_step_t(law, est, ST[:EST_LEN * L], ref, sensors, pose, state, nxt, out, loop.dt, True, L)
        for l in range(L):
            if ALIVE[l] and abs(out.trig[2 * L + l]) < GIMBAL_TOL_K:  # cos theta
                ST[S_FAIL * L + l] = 1.0
                ALIVE[l] = False
        allocate_t(alloc, ALIVE, out.tau, CMD, NEED, tau1, u1, L)
        if do_log:
            for l in range(L):
                if ALIVE[l]:
                    _log_row(LOG[l, k], l, L, tile, RF, pose, out, CMD, thr.B)
        state.k1[:] = nxt.k1
        state.lam[:] = nxt.lam
        state.integral[:] = nxt.integral
        thruster_chain_t(prof, CMD, thr.f_min, thr.f_max, tile.TD, k, TGT, L)
        plant_period_t(c, k, loop, tile, par, dist, thr, TGT, gain, ALIVE, plant_scratch, L)


@njit(**JIT_INLINE)
def _log_row(row, l, L, tile, RF, pose, out, CMD, B):
    """One log row of vehicle l (LOG6 blocks, then thrust_cmd and thrust)."""
    n = B.shape[1]
    X, inner, tau = tile.X, out.inner, out.tau
    for i in range(3):
        row[i] = X[i * L + l]
    row[3], row[4], row[5] = euler_s(X[3 * L + l], X[4 * L + l], X[5 * L + l], X[6 * L + l])
    for i in range(6):
        j = i * L + l
        row[6 + i] = X[(7 + i) * L + l]
        row[12 + i] = RF[j]
        row[18 + i] = pose.eta[j]
        row[24 + i] = pose.eta_dot[j]
        row[30 + i] = inner.sigma[j]
        row[36 + i] = inner.k1[j]
        row[42 + i] = inner.k2[j]
        row[48 + i] = inner.lam[j]
        row[54 + i] = tau[j]
        s = 0.0
        for u in range(n):
            s += B[i, u] * CMD[u * L + l]
        row[60 + i] = tau[j] - s
    for u in range(n):
        row[66 + u] = CMD[u * L + l]
        row[66 + n + u] = tile.TH[u * L + l]


@njit(cache=True, error_model='numpy', parallel=True)
def run_chunk_k(k0, k1, loop, prof, tiles, vehicles, dist, alloc, thr, REF, LOG, do_log, lanes):
    """Steps k0..k1-1 of every tile (prange over tiles): `run_tile_k` on row b of the lane
    arrays of `tiles` and `vehicles`, and on the tile's rows of the per-vehicle arrays."""
    L = len(lanes)
    for b in prange(tiles.X.shape[0]):
        a, e = b * L, (b + 1) * L
        tile = Tiles(tiles.X[b], tiles.TH[b], tiles.TT[b], tiles.K1[b], tiles.LAM[b], tiles.INT[b], tiles.ST[b],
                     tiles.TD[b], tiles.SD[b])
        par = Vehicles(vehicles.PVP[b], vehicles.PVS[b], vehicles.PVM[b], vehicles.G[b], vehicles.LIM[b],
                       vehicles.CT[b], vehicles.KEY[b])
        d = Disturbances(dist.HAS[a:e], dist.CUR[a:e], dist.CNZ, dist.CROW[a:e], dist.PUSH[a:e], dist.NPUSH[a:e],
                         dist.WAVES[a:e], dist.NWAVES[a:e])
        run_tile_k(k0, k1, loop, prof, tile, par, d, alloc, thr, REF, LOG[a:e], do_log, lanes)
