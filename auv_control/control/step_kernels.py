"""The controller step as numba kernels: estimation (`auv_control.estimation.estimator_kernels`),
then the control law (`auv_control.control.law_kernels`). `controller_step_t` is what the
controller node runs with one lane (`controller_step_into`, through `auv_control.control.step`)
and the batch core with TILE lanes per control period."""
from __future__ import annotations

from numba import njit

from auv_control.control.law_kernels import control_step_t
from auv_control.estimation.estimator_kernels import estimate_t
from auv_control.runtime.jit import JIT, JIT_INLINE, node_entries


@njit(**JIT_INLINE)
def controller_step_t(law, est, x, ref, sensors, pose, state, nxt, out, dt, adapt, L):
    """One step of the controller of L vehicles: `estimate_t` into pose (estimator state x
    advanced in place), then `control_step_t` from `state` into `nxt` and `out`."""
    estimate_t(est, x, sensors, law.pv, dt, pose.eta, pose.eta_dot, out.trig, L)
    control_step_t(law, ref, pose.eta, pose.eta_dot, state, nxt, out, dt, adapt, True, L)


@njit(**JIT)
def controller_step_into(law, est, x, ref, sensors, pose, state, nxt, out, dt, adapt):
    """`controller_step_t` of one vehicle (what the controller node runs per sample)."""
    controller_step_t(law, est, x, ref, sensors, pose, state, nxt, out, dt, adapt, 1)


# --- node entry points (`auv_control.runtime.jit.node_entries`) ------------------------------------------
node_entries(globals(), ('controller_step_into',))
