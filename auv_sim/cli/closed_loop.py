"""Headless comparison (no ROS): IAGSTA vs AGSTA on the nominal and parametric cases.

Usage: closed_loop [--duration S] [--vehicle NAME] [--plant-profile NAME] [--seed N] [--out DIR]

With a plant profile (docs/realism.md) each case's plant is the profile's hydrodynamic draw of
the seed around that case's plant, and the profile's thruster and sensor stages run.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from auv_control.analysis import metrics, plots
from auv_control.config.params import params_from_flat
from auv_control.errors import ConfigError
from auv_control.guidance.trajectory import Reference, Sinusoid, Waypoints
from auv_control.model.vehicle import load_vehicle
from auv_sim.batch.closed_loop import simulate
from auv_sim.batch.loop import LoopConfig
from auv_sim.plant.realism import check_vehicle, draw_plant, load_profile


def paper_reference() -> Reference:
    """Depth 0.3 -> 0.8 -> 0.5 m waypoints and a +-45 deg yaw sinusoid (period 30 s)."""
    return Reference({2: Waypoints(times=(0.0, 10.0, 25.0, 40.0, 55.0), values=(0.3, 0.3, 0.8, 0.8, 0.5)),
                      5: Sinusoid(offset=0.0, amplitude=np.deg2rad(45.0), period=30.0)})


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--duration', type=float, default=60.0)
    ap.add_argument('--vehicle', default='leonard')
    ap.add_argument('--plant-profile', default='ideal', help="ideal, pool (Leonard's, config/profiles) or a path")
    ap.add_argument('--seed', type=int, default=0, help='sensor noise and plant-draw seed')
    ap.add_argument('--out', type=Path, default=Path('out/closed_loop'))
    args = ap.parse_args(argv)
    try:
        model = load_vehicle(args.vehicle)
        profile = load_profile(args.plant_profile)
        check_vehicle(profile, model.name)
        if args.seed < 0:
            raise ConfigError(f'--seed must be >= 0, got {args.seed}')
    except ConfigError as err:
        print(f'closed_loop: {err}', file=sys.stderr)
        return 2
    cases = {'nominal': model,
             'parametric': model.with_changes(buoyancy_offset=8.0,
                                              damping_scale=[1, 1, 1, 1, 1, 2.5])}
    rows = ['| scenario | controller | RMSE depth (m) | RMSE yaw (deg) | INT depth | INT yaw '
            '| k1 depth final | k1 yaw final |',
            '|---|---|---|---|---|---|---|---|']
    for case, plant in cases.items():
        series_z, series_psi = [], []
        for ctype in ('iagsta', 'agsta'):
            r = simulate(model, params_from_flat({'controller_type': ctype}), paper_reference(),
                         LoopConfig(duration=args.duration, seed=args.seed, plant_profile=profile),
                         plant=draw_plant(plant, profile, args.seed))
            e = r.error
            rows.append(f'| {case} | {ctype.upper()} | {metrics.rmse(e[:, 2]):.4f} | '
                        f'{np.rad2deg(metrics.rmse(e[:, 5])):.4f} | {metrics.int_criterion(r.tau[:, 2]):.0f} | '
                        f'{metrics.int_criterion(r.tau[:, 5]):.0f} | {r.k1[-1, 2]:.2f} | {r.k1[-1, 5]:.2f} |')
            series_z.append(plots.AxisSeries(ctype.upper(), r.t, r.eta_d[:, 2], r.eta[:, 2], r.tau[:, 2],
                                             r.k1[:, 2], r.k2[:, 2]))
            series_psi.append(plots.AxisSeries(ctype.upper(), r.t, np.rad2deg(r.eta_d[:, 5]),
                                               np.rad2deg(r.eta[:, 5]), r.tau[:, 5], r.k1[:, 5], r.k2[:, 5]))
        plots.save(plots.tracking_figure('depth', 'm', 'N', series_z), args.out / f'{case}_depth.png')
        plots.save(plots.tracking_figure('yaw', 'deg', 'N m', series_psi, error_wrap=360.0),
                   args.out / f'{case}_yaw.png')
        plots.save(plots.gains_figure('depth', series_z), args.out / f'{case}_gains_depth.png')
        plots.save(plots.gains_figure('yaw', series_psi), args.out / f'{case}_gains_yaw.png')
        print(f'closed_loop: {case} done', file=sys.stderr)
    table = '\n'.join(rows) + '\n\nINT is summed at the 100 Hz control rate.\n'
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / 'table.md').write_text(table)
    print(table)
    return 0


if __name__ == '__main__':
    sys.exit(main())
