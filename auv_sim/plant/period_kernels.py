"""The plant over one control period, written once for the simulator node and the batch core:
substeps of thruster lag towards the period's thrust targets, thrust wrench B u plus the
disturbance wrench, RK4 with the current, the disturbances held over the period (zero-order
hold). `plant_substeps_t` runs it on lane arrays (`auv_sim.plant.kernels` conventions); the
batch core inlines it into its plant period (`auv_sim.batch.kernels.plant_period_t`, which
draws the disturbances first), the simulator node calls `plant_period_into`, its entry for one
vehicle, through `auv_sim.plant.plant.plant_period` with the wrench and current it received.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from auv_control.runtime.jit import JIT, JIT_INLINE, node_entries  # numba set-up first
from auv_control.runtime.lanes import lane_rows
from auv_sim.plant.kernels import lag_gain_k, plant_step_t, thrust_wrench_t, thruster_lag_t


@njit(**JIT_INLINE)
def plant_substeps_t(dt, substeps, x, thrust, tau, pv, B, f_min, f_max, gain, failed, target, has, dist, v_c,
                     alive, scratch, L):
    """``substeps`` steps of h = dt / substeps, in place: the thrusts (n L) by the exact lag
    towards the targets (gain: lag_gain_k(time_constant, h) per thruster), the total wrench
    tau (6 L) = B thrust plus the disturbance wrench dist (6 L) of the lanes with ``has``, the
    plant states x (13 L) by one RK4 step with the NED current v_c (3 L), where ``alive``
    (a stopped vehicle keeps its state). scratch: thrusts (n L), zeros (3 L), states (13 L),
    RK4 stages (52 L)."""
    THN, Z3, XN, KS = scratch
    h = dt / substeps
    X, Y = lane_rows(x, 13, L), lane_rows(XN, 13, L)
    TT, D6 = lane_rows(tau, 6, L), lane_rows(dist, 6, L)
    for _ in range(substeps):
        thruster_lag_t(thrust, target, f_min, f_max, gain, failed, THN, L)
        thrust[:] = THN
        thrust_wrench_t(B, thrust, tau, L)
        for j in range(L):
            if has[j]:
                for i in range(6):
                    TT[i, j] = TT[i, j] + D6[i, j]
        plant_step_t(x, pv, tau, h, v_c, Z3, XN, KS, L)
        for i in range(13):
            for j in range(L):
                if alive[j]:
                    X[i, j] = Y[i, j]


@njit(**JIT)
def plant_period_into(dt, substeps, x, thrust, tau, pv, B, f_min, f_max, time_constant, failed, target, dist, v_c):
    """`plant_substeps_t` for one vehicle, in place on x (13), thrust (n) and tau (6): the
    lag gains from the time constants, the disturbance wrench dist (6) always added."""
    n = f_min.shape[0]
    gain = np.empty(n)
    for i in range(n):
        gain[i] = lag_gain_k(time_constant[i], dt / substeps)
    one = np.ones(1, np.bool_)
    scratch = (np.empty(n), np.zeros(3), np.empty(13), np.empty(52))
    plant_substeps_t(dt, substeps, x, thrust, tau, pv, B, f_min, f_max, gain, failed, target, one, dist, v_c, one,
                     scratch, 1)


# --- node entry point (`auv_control.runtime.jit.node_entries`); the batch core inlines the lane kernel
node_entries(globals(), ('plant_period_into',))
