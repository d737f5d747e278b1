"""One campaign task: a chunk of cases of one scenario on the batch core, one row per case.

The row of a case depends only on the case (the batch core runs each vehicle in its own
lanes), so rows do not depend on the chunking, the backend or the worker. A case that cannot
run is a failed row with its reason, and the other cases of the chunk still run:
* `error`: building the case raised (a grid value that breaks a gain bound, ...), the batch
  core raised on it (a chunk that raises is re-run case by case to find which), or a metric
  could not be computed;
* `diverged`: the vehicle stopped at the Euler singularity (theta = +-90 deg), or its state
  or a metric is not finite.

The plant of a case is `draw_plant(scenario vehicle, profile, seed)` (auv_sim.plant.realism): the
same for every controller and gain point of that seed. A case may move the plant before the
draw (`buoyancy_offset`, N, the plant's B - W; `damping_scale` and `added_mass_scale`, scalars
on every DOF: a campaign's variants, auv_sim.campaigns.campaign_file); the scenario's parametric
changes then act relative to it (the floats add their buoyancy to the plant's, the sheet
multiplies its damping), and the controller's model stays the vehicle's. Metrics per axis:
RMSE, ISE, IAE, INT [P eq. 48], the chatter, the rms of tau above 1 Hz
(auv_control.analysis.spectrum.rms_above, docs/chattering.md),
and k1's drift over the tail (`gain_drift`).
"""
from __future__ import annotations

import json
import math
from typing import TYPE_CHECKING, Any, Callable, Sequence

import numpy as np

from auv_control.analysis.metrics import iae, int_criterion, ise, rmse
from auv_control.analysis.spectrum import CHATTER_CUTOFF_HZ, rms_above
from auv_control.analysis.statistics import gain_drift

if TYPE_CHECKING:
    from auv_sim.batch.loop import LoopResult

METRIC_AXES = {'z': 2, 'psi': 5}
CASE_COLUMNS = ('case', 'scenario', 'controller', 'seed', 'plant_profile', 'gains')
METRIC_COLUMNS = tuple(f'{m}_{axis}' for axis in METRIC_AXES for m in ('rmse', 'ise', 'iae', 'int', 'chatter'))
#: k1's drift over the tail of the run per axis (auv_control.analysis.statistics.gain_drift, the
#: gain claims' input); not part of the finiteness check of a row
GAIN_COLUMNS = tuple(f'k1_drift_{axis}' for axis in METRIC_AXES)
COLUMNS = CASE_COLUMNS + ('status', 'reason') + METRIC_COLUMNS + GAIN_COLUMNS  # one row per case, in this order


def run_task(cases: Sequence[dict[str, Any]], duration: float | None, threads: int = 1,
             extra: Callable[[dict[str, Any], LoopResult], dict[str, Any]] | None = None) -> list[dict[str, Any]]:
    """Rows (COLUMNS) of cases of one scenario, evaluated together by the batch core on
    `threads` threads (Python threads over ranges of the tiles of 16 cases, `auv_sim.batch.core`).

    The plant profile is the scenario's, or the one the cases name (`plant_profile`, the
    same for every case of the task). `extra(case, result)` adds its own fields to
    the row of each case that ran (the Monte Carlo's chatter and gain trajectories)."""
    from auv_sim.batch.core import simulate_batch
    try:
        batch, reference, cfg = _build(cases, duration)
    except Exception as err:  # noqa: BLE001 (the scenario itself: every case of the chunk fails)
        return [_failed(c, 'error', err) for c in cases]
    rows: dict[int, dict[str, Any]] = {}
    runnable = []
    for c, b in zip(cases, batch, strict=True):
        if isinstance(b, Exception):
            rows[c['case']] = _failed(c, 'error', b)
        else:
            runnable.append((c, b))
    groups = [runnable] if runnable else []
    while groups:
        group = groups.pop()
        try:
            res = simulate_batch([b for _, b in group], reference, cfg, threads=threads)
        except Exception as err:  # noqa: BLE001 (find the case: one by one)
            if len(group) == 1:
                rows[group[0][0]['case']] = _failed(group[0][0], 'error', err)
            else:
                groups.extend([g] for g in group)
            continue
        for i, (c, _) in enumerate(group):
            try:
                rows[c['case']] = _row(c, res, i, extra)
            except Exception as err:  # noqa: BLE001 (a metric that cannot be computed)
                rows[c['case']] = _failed(c, 'error', err)
    return [rows[c['case']] for c in cases]


def _build(cases, duration):
    """BatchCases (or the exception building one raised), the scenario's reference and LoopConfig."""
    from auv_control.config.params import params_from_flat
    from auv_control.model.vehicle import load_vehicle
    from auv_sim.batch.core import BatchCase
    from auv_sim.batch.loop import LoopConfig
    from auv_sim.campaigns.campaign_file import plant_profile
    from auv_sim.disturbance.config import schedule_from_config
    from auv_sim.scenario import load_scenario
    sc = load_scenario(cases[0]['scenario'])
    v = load_vehicle(sc.vehicle)
    specs = {repr(c.get('profile_spec')) for c in cases}
    if len(specs) > 1:
        raise ValueError(f'the cases of one task must name one plant profile, got {sorted(specs)}')
    spec = cases[0].get('profile_spec')  # the campaign's plant_profile, else the scenario's (docs/realism.md)
    profile = sc.plant_profile() if spec is None else plant_profile({'plant_profile': spec})
    cfg = LoopConfig(duration=duration or sc.duration, initial_eta=tuple(sc.initial_eta),
                     failed_thrusters=sc.failed_thrusters, plant_profile=profile)
    batch: list[Any] = []
    for c in cases:
        try:
            params = params_from_flat({**sc.controller, 'controller_type': c['controller'], **c['gains']})
            plant, dist_cfg = _moved_plant(c, v, profile, sc.disturbance_cfg)
            # the scenario's own seed gives its own disturbance (Scenario.disturbance)
            dist = schedule_from_config(dist_cfg, seed=c['seed'])
            # plant None: the batch core draws it (`draw_plant(v, profile, seed)`) and draws it again
            # around a parametric change, as the simulator node does
            batch.append(BatchCase(model=v, params=params, seed=c['seed'], plant=plant, disturbance=dist))
        except Exception as err:  # noqa: BLE001 (this case's row says why)
            batch.append(err)
    return batch, sc.reference(), cfg


def _moved_plant(c: dict[str, Any], v, profile, dist_cfg):
    """(plant, disturbance config) of a case that moves the plant (buoyancy_offset,
    damping_scale, added_mass_scale), else (None, the scenario's): the plant is the profile's
    draw of the moved vehicle, and the scenario's parametric changes are rebased on it, so that
    they give what drawing again around the change gives (draw_plant adds its buoyancy draw and
    scales the damping and added-mass vectors, not the scales)."""
    from auv_sim.plant.realism import draw_plant
    b = float(c.get('buoyancy_offset', v.buoyancy_offset))
    ds, ms = float(c.get('damping_scale', 1.0)), float(c.get('added_mass_scale', 1.0))
    if b == v.buoyancy_offset and ds == 1.0 and ms == 1.0:
        return None, dist_cfg
    plant = draw_plant(v.with_changes(buoyancy_offset=b, damping_scale=np.asarray(v.damping_scale) * ds,
                                      added_mass_scale=v.added_mass_scale * ms), profile, c['seed'])
    moved = dict(dist_cfg or {})
    changes = []
    for ch in moved.get('parametric') or []:
        new = dict(ch.get('set') or {})
        if 'buoyancy_offset' in new:  # the floats' buoyancy on top of the plant's
            new['buoyancy_offset'] = float(new['buoyancy_offset']) + plant.buoyancy_offset - v.buoyancy_offset
        if 'damping_scale' in new:
            new['damping_scale'] = (np.asarray(new['damping_scale'], dtype=float) * ds).tolist()
        if 'added_mass_scale' in new:
            new['added_mass_scale'] = float(new['added_mass_scale']) * ms
        changes.append({**ch, 'set': new})
    if changes:
        moved['parametric'] = changes
    return plant, moved


def _case_part(c: dict[str, Any]) -> dict[str, Any]:
    row = {k: c[k] for k in CASE_COLUMNS if k != 'gains'}
    row['gains'] = json.dumps(c['gains'], sort_keys=True)
    return row


def _failed(c: dict[str, Any], status: str, why: Exception | str) -> dict[str, Any]:
    reason = why if isinstance(why, str) else f'{type(why).__name__}: {why}'
    row = _case_part(c)
    row.update(status=status, reason=' '.join(reason.split()))  # one line
    row.update({m: math.nan for m in METRIC_COLUMNS + GAIN_COLUMNS})
    return {k: row[k] for k in COLUMNS}


def _row(c: dict[str, Any], res, i: int, extra=None) -> dict[str, Any]:
    if int(res.status[i]) == 1:
        return _failed(c, 'diverged', 'stopped at the Euler singularity (theta = +-90 deg)')
    if not np.all(np.isfinite(res.x[i])):
        return _failed(c, 'diverged', 'non-finite plant state')
    r = res.result(i)
    t = res.t
    row = _case_part(c)
    row.update(status='ok', reason='')
    for axis, j in METRIC_AXES.items():
        ej = np.degrees(r.error[:, j]) if j >= 3 else r.error[:, j]
        row[f'rmse_{axis}'] = float(rmse(ej))
        row[f'ise_{axis}'] = float(ise(t, ej))
        row[f'iae_{axis}'] = float(iae(t, ej))
        row[f'int_{axis}'] = float(int_criterion(r.tau[:, j]))
        row[f'chatter_{axis}'] = float(rms_above(t, r.tau[:, j], CHATTER_CUTOFF_HZ))
        row[f'k1_drift_{axis}'] = float(gain_drift(t, r.k1[:, j]))
    if not all(math.isfinite(row[m]) for m in METRIC_COLUMNS):
        return _failed(c, 'diverged', 'non-finite metric')
    return {**{k: row[k] for k in COLUMNS}, **(extra(c, r) if extra else {})}
