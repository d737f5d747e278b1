"""The paper's metrics on the paper's signals, per Monte Carlo case (like with like).

The paper's controller sees depth through its pressure sensor and yaw through its IMU, and no
truth is available in a pool, so its RMSE [P eq. 45] is of the reference minus the pose the
controller sees; its INT [P eq. 48] sums |tau| over the control samples at a rate it does
not state. Beside the campaign metrics on the true pose (`auv_sim.campaigns.campaign_task`) this
adds, from the loop's own logs:

* ``rmse_hat_<axis>``, ``ise_hat_<axis>``, ``iae_hat_<axis>``: RMSE, ISE and IAE
  [P eqs. 45-47] of eta_d - eta_hat (`LoopResult.eta_hat`, the pose the controller sees;
  yaw wrapped, in degrees);
* ``tau_mean_<axis>``: INT / N, the mean |tau| over the N control samples, free of the rate;
* ``samples``: N.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from auv_control.analysis.metrics import iae, int_criterion, ise, rmse
from auv_control.control.law import tracking_error

if TYPE_CHECKING:
    from auv_sim.batch.loop import LoopResult

__all__ = ['SIGNAL_AXES', 'paper_signal_metrics']

SIGNAL_AXES = {'z': 2, 'psi': 5}


def paper_signal_metrics(r: LoopResult) -> dict[str, float]:
    """rmse_hat_, ise_hat_, iae_hat_, tau_mean_<axis> (z, psi) and samples of one run."""
    e_hat = tracking_error(r.eta_d, r.eta_hat)
    n = int(r.tau.shape[0])
    out: dict[str, float] = {'samples': float(n)}
    for axis, j in SIGNAL_AXES.items():
        e = np.degrees(e_hat[:, j]) if j >= 3 else e_hat[:, j]
        out[f'rmse_hat_{axis}'] = float(rmse(e))  # [P eqs. 45-47] on the controller's pose
        out[f'ise_hat_{axis}'] = float(ise(r.t, e))
        out[f'iae_hat_{axis}'] = float(iae(r.t, e))
        out[f'tau_mean_{axis}'] = float(int_criterion(r.tau[:, j])) / n  # [P eq. 48] / N
    return out
