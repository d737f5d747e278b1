"""The paper's comparison: scenarios 1-3 with IAGSTA and AGSTA on the full node suite (one run
each, recorded to MCAP in lockstep) and as a Monte Carlo over seeds on the batch core, then
tables, figures and a report whose first screen is the claims judged over the seeds.

    paper [--out DIR] [--duration S] [--jobs N] [--separate] [--mc-seeds N] [--plant-profile NAME] [--tune]

Each node-suite run is composed in one process (`bringup --compose`): faster here in every
measurement (on 2 cores a composed run needs one, with no middleware hops between processes;
docs/performance.md, the lockstep graph), and a run's bag is the same either way
(test_compose_bags.py). `--separate` runs one process per node.

Gains: config/params/controller_<law>_tuned.yaml when both laws have one (the node-suite
runs take it as a params file; the Monte Carlo runs once with it and once with the defaults,
"how much tuning matters"), else the defaults. docs/statistics.md describes the statistics.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from auv_control.analysis.bag import read_run
from auv_control.analysis.comparison import PaperTables, load_comparison, load_paper_tables
from auv_control.analysis.figures import figures, save_figures
from auv_control.analysis.report import analyze_run
from auv_control.analysis.statistics import (  # the gain criteria, shared with the Monte Carlo
    GAIN_TAIL,
    push_response,
    push_rises_and_falls,
)
from auv_control.analysis.tables import csv_text, json_text, markdown, paper_tables
from auv_control.config.paths import config_dir
from auv_sim.cli.paper_montecarlo import BESIDE, gain_files, monte_carlo, start_monte_carlo, write_cases

__all__ = ['GAIN_TAIL', 'RUNS', 'beside_paper', 'claims', 'main', 'tuned_files']

#: The plant profile of the Monte Carlo (auv_sim.plant.realism): the batch core runs its
#: hydrodynamic draw and its thruster and sensor hardware (LoopConfig.plant_profile).
DEFAULT_PROFILE = 'pool'
MAX_DOMAIN_ID = 232  # the largest ROS_DOMAIN_ID Fast DDS accepts
RUNS = [(s, c) for s in ('nominal', 'parametric', 'pushes') for c in ('iagsta', 'agsta')]

def tuned_files() -> dict[str, Path] | None:
    """law -> config/params/controller_<law>_tuned.yaml when both laws have one, else None."""
    files = {law: config_dir() / 'params' / f'controller_{law}_tuned.yaml' for law in ('iagsta', 'agsta')}
    return files if all(f.is_file() for f in files.values()) else None


def _run_one(job: tuple[int, str, str], out: Path, duration: float | None,
             compose: bool = False, params: dict[str, Path] | None = None,
             plant_profile: str = '') -> tuple[str, str, int, float]:
    i, scenario, controller = job
    bag = out / 'bags' / f'{scenario}_{controller}'
    args = ['--scenario', scenario, '--controller', controller, '--record', str(bag),
            '--log-dir', str(out / 'logs' / f'{scenario}_{controller}')]
    if plant_profile:
        args += ['--plant-profile', plant_profile]
    if params:
        args += ['--params-file', str(params[controller])]
    if duration is not None:
        args += ['--duration', str(duration)]
    if compose:
        args.append('--compose')
    base = int(os.environ.get('ROS_DOMAIN_ID', '0'))
    t0 = time.monotonic()
    env = dict(os.environ, ROS_DOMAIN_ID=str((base + 1 + i) % (MAX_DOMAIN_ID + 1)),
               ROS_AUTOMATIC_DISCOVERY_RANGE=os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST'))
    code = subprocess.run([sys.executable, '-m', 'auv_sim.cli.bringup', *args], env=env).returncode
    return scenario, controller, code, time.monotonic() - t0


def _axis(result, axis):
    return next((a for a in result.axes if a.axis == axis), None)


def _paper_pair(tables: PaperTables, sc: str, metric: str, axis: str) -> str:
    row = tables.get(sc, metric, axis)
    return f'paper {row.effect()}' if row else 'paper N.C.'


def claims(results, tables: PaperTables | None = None) -> list[str]:
    """Each of the paper's claims (DESIGN.md section 8) checked on these runs (one seed each:
    an ordering, not a test; the gain criteria of config/experiment/comparison.yaml)."""
    tables = tables or load_paper_tables()
    comparison = load_comparison()
    settled_drift, growing_drift = comparison.settled_drift, comparison.growing_drift
    by = {(r.scenario, r.controller): r for r in results}
    lines = []

    def metric(sc, ctrl, axis, name):
        r = by.get((sc, ctrl))
        a = _axis(r, axis) if r else None
        return getattr(a.metrics, name) if a and a.metrics else None

    def gain(sc, ctrl, axis):
        r = by.get((sc, ctrl))
        a = _axis(r, axis) if r else None
        return a.k1 if a else None

    for sc in ('nominal', 'parametric'):
        gi, ga = [gain(sc, 'IAGSTA', ax) for ax in ('z', 'psi')], [gain(sc, 'AGSTA', ax) for ax in ('z', 'psi')]
        r = by.get((sc, 'IAGSTA'))
        if all(gi) and all(ga) and r is not None:
            span = GAIN_TAIL * r.duration

            def drift(g, span=span):  # rise of the line fitted over the tail, relative to max |k1|
                return g.tail_slope * span / max(abs(g.max), 1e-12)

            settled = all(abs(drift(g)) < settled_drift for g in gi)
            growing = all(drift(g) > growing_drift for g in ga)
            lines.append(f'* {sc}: IAGSTA gains settle, AGSTA gains keep growing: '
                         f'**{"holds" if settled and growing else "does not hold"}** '
                         f'(k1 depth/yaw start->final IAGSTA {gi[0].start:.2f}->{gi[0].final:.2f} / '
                         f'{gi[1].start:.2f}->{gi[1].final:.2f}, AGSTA {ga[0].start:.2f}->{ga[0].final:.2f} / '
                         f'{ga[1].start:.2f}->{ga[1].final:.2f}; drift over the last {span:.0f} s, share of max k1: '
                         f'IAGSTA {drift(gi[0]):+.1%} / {drift(gi[1]):+.1%}, AGSTA {drift(ga[0]):+.1%} / '
                         f'{drift(ga[1]):+.1%}; settled means |drift| < {settled_drift:.0%}, '
                         f'growing means drift > {growing_drift:.0%})')
        for axis, label in (('z', 'depth'), ('psi', 'yaw')):
            ii, ia = metric(sc, 'IAGSTA', axis, 'int'), metric(sc, 'AGSTA', axis, 'int')
            if ii is not None and ia is not None:
                lines.append(f'* {sc}: IAGSTA spends less control effort on {label} (INT): '
                             f'**{"holds" if ii < ia else "does not hold"}** ({ii:.0f} vs {ia:.0f}; '
                             f'{_paper_pair(tables, sc, "int", axis)})')
        ri, ra = metric(sc, 'IAGSTA', 'z', 'rmse'), metric(sc, 'AGSTA', 'z', 'rmse')
        if ri is not None and ra is not None:
            lines.append(f'* {sc}: depth tracking better with IAGSTA (RMSE): '
                         f'**{"holds" if ri < ra else "does not hold"}** ({ri:.4f} vs {ra:.4f} m; '
                         f'{_paper_pair(tables, sc, "rmse", "z")})')
        ri, ra = metric(sc, 'IAGSTA', 'psi', 'rmse'), metric(sc, 'AGSTA', 'psi', 'rmse')
        if ri is not None and ra is not None:
            lines.append(f'* {sc}: yaw tracking slightly better with AGSTA (RMSE): '
                         f'**{"holds" if ra < ri else "does not hold"}** ({ri:.4f} vs {ra:.4f} deg; '
                         f'{_paper_pair(tables, sc, "rmse", "psi")})')
    return lines


def beside_paper(results, tables: PaperTables | None = None) -> list[str]:
    """Our RMSE and INT of the node-suite runs beside the paper's Tables I and IV (pool
    numbers, not expected to match), each paper number with its table and row."""
    tables = tables or load_paper_tables()
    by = {(r.scenario, r.controller): r for r in results}
    lines = ['| scenario | metric | axis | ours IAGSTA | ours AGSTA | paper IAGSTA | paper AGSTA | paper table, row |',
             '|---|---|---|---|---|---|---|---|']
    for sc in ('nominal', 'parametric'):
        for name in ('rmse', 'int'):
            for axis in ('z', 'psi'):
                row = tables.get(sc, name, axis)
                if row is None:
                    continue
                ours = []
                for ctrl in ('IAGSTA', 'AGSTA'):
                    r = by.get((sc, ctrl))
                    a = _axis(r, axis) if r else None
                    v = getattr(a.metrics, name) if a and a.metrics else None
                    ours.append('N.C.' if v is None else (f'{v:.4f}' if name == 'rmse' else f'{v:.0f}'))
                lines.append(f'| {sc} | {name.upper()} ({row.unit}) | {"depth" if axis == "z" else "yaw"} | '
                             f'{ours[0]} | {ours[1]} | {row.iagsta:g} | '
                             f'{"N.C." if row.agsta is None else f"{row.agsta:g}"} | {row.cite()} |')
    return lines


def push_claim(runs) -> list[str]:
    """After a push the IAGSTA gains rise and fall again (paper Fig. 10; the push criteria of
    config/experiment/comparison.yaml)."""
    from auv_sim.scenario import load_scenario
    crit = load_comparison().push
    lines = []
    for run in runs:
        if run.scenario != 'pushes' or run.controller.upper() != 'IAGSTA':
            continue
        k1 = run.internals.get('k1', {}).get('z')
        if k1 is None:
            continue
        t, k = k1
        for p in load_scenario('pushes').disturbance_cfg.get('pushes', []):
            t0 = p['start']
            resp = push_response(t, k, t0, crit['peak_within'], crit['after'])
            if resp is None:
                continue
            before, peak, after = resp
            ok = push_rises_and_falls(before, peak, after, crit['rise'])
            lines.append(f'* pushes: depth k1 rises and falls again after the push at {t0:g} s: '
                         f'**{"holds" if ok else "does not hold"}** (k1 {before:.2f} -> peak {peak:.2f} '
                         f'-> {after:.2f} {crit["after"]:g} s later)')
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description='The paper\'s IAGSTA vs AGSTA comparison: node suite and Monte Carlo.')
    ap.add_argument('--out', type=Path, default=Path('out/paper'))
    ap.add_argument('--duration', type=float, default=None, help='override every scenario\'s duration (s)')
    ap.add_argument('--jobs', type=int, default=2, help='runs in parallel (each on its own ROS domain)')
    ap.add_argument('--separate', action='store_true',
                    help='each node of a run its own process (default: composed in one process per run, the '
                    'faster here; the bags are the same)')
    ap.add_argument('--report-only', action='store_true',
                    help='re-analyse the bags already in --out (the Monte Carlo runs again)')
    ap.add_argument('--mc-seeds', type=int, default=100,
                    help='Monte Carlo seeds per scenario and law on the batch core (0: none; default 100)')
    ap.add_argument('--plant-profile', default=DEFAULT_PROFILE,
                    help=f'plant profile of the node-suite runs and the Monte Carlo: ideal, pool, or a YAML '
                    f'path (default {DEFAULT_PROFILE})')
    ap.add_argument('--tune', action='store_true',
                    help='first re-tune the four laws (auv_sim.cli.tune; docs/tuning.md) and rewrite '
                    'config/params/controller_<law>_tuned.yaml, then run the comparison with them')
    args = ap.parse_args(argv)
    if args.mc_seeds < 0:
        ap.error('--mc-seeds must be >= 0')
    from auv_control.errors import ConfigError
    from auv_sim.plant.realism import load_profile
    try:
        load_profile(args.plant_profile)
        from auv_sim.experiment.montecarlo import mc_seeds
        from auv_sim.experiment.seeds import check_seeds
        from auv_sim.scenario import load_scenario
        # every seed of the job (the bags: each scenario's own; the Monte Carlo's) is an evaluation seed
        check_seeds({load_scenario(s).seed for s, _ in RUNS}, 'evaluation', what='node-suite runs')
        if args.mc_seeds:
            mc_seeds(args.mc_seeds)
    except ConfigError as err:
        print(f'paper: {err}', file=sys.stderr)
        return 2
    walls: dict[str, float] = {}
    if args.tune and not args.report_only:
        from auv_sim.experiment.tuning_files import tune_and_write
        t0 = time.monotonic()
        print('paper: re-tuning IAGSTA, AGSTA, GSTA and PID (docs/tuning.md)', file=sys.stderr)
        tune_and_write(args.out / 'tune', params_dir=config_dir() / 'params', progress=True)
        walls['tuning'] = time.monotonic() - t0
    params = tuned_files()
    if args.report_only:
        return write_report(args.out, [], walls, None, args, params)
    if (args.out / 'bags').exists():
        print(f'paper: {args.out / "bags"} exists; choose another --out', file=sys.stderr)
        return 2
    core = _compile_batch_core_beside() if args.mc_seeds else None
    t_start = time.monotonic()
    jobs = [(i, s, c) for i, (s, c) in enumerate(RUNS)]
    print(f'paper: {len(jobs)} runs on the node suite, {args.jobs} at a time, gains: '
          f'{"tuned" if params else "defaults"}', file=sys.stderr)
    failed = []
    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        for n, (sc, ctrl, code, wall) in enumerate(pool.map(
                lambda j: _run_one(j, args.out, args.duration, not args.separate, params, args.plant_profile), jobs),
                1):
            print(f'paper: [{n}/{len(jobs)}] {sc} {ctrl}: {"ok" if code == 0 else f"exit {code}"} ({wall:.1f} s)',
                  file=sys.stderr)
            if code != 0:
                failed.append((sc, ctrl, code))
    walls['node-suite runs'] = time.monotonic() - t_start
    print(f'paper: node-suite runs: {walls["node-suite runs"]:.0f} s', file=sys.stderr)
    return write_report(args.out, failed, walls, not args.separate, args, params, core=core)


def _compile_batch_core_beside() -> subprocess.Popen | None:
    """The Monte Carlo's batch core, when the kernel cache lacks it (a first run after an install
    or a kernel edit: about 130 s of compile), compiled in a process of its own while the
    node-suite runs execute, instead of after them: ``python -m auv_sim.warmup --batch-core``,
    which holds the core's compile lock, so the Monte Carlo waits for it and loads the core from
    the cache (`auv_sim.batch.cache.ensure_cached`). None when the cache holds it."""
    from auv_sim.batch.cache import is_cached
    from auv_sim.batch.kernels import run_chunk_k
    if is_cached(run_chunk_k):
        return None
    print('paper: compiling the batch core beside the node-suite runs (not cached)', file=sys.stderr)
    return subprocess.Popen([sys.executable, '-m', 'auv_sim.warmup', '--batch-core'],
                            env=dict(os.environ, AUV_QUIET_COMPILE='1'))


def write_report(out: Path, failed: list, walls: dict[str, float], compose: bool | None, args=None,
                 params: dict[str, Path] | None = None, core: subprocess.Popen | None = None) -> int:
    """Analyse the bags in out/bags, run the Monte Carlo, write the tables, figures and report.md.

    The Monte Carlo runs in processes of its own beside the bag analysis (`start_monte_carlo`);
    its figures and the node-suite ones are written by `save_figures`' forked writers."""
    from auv_sim.experiment.paper_mc import mc_figure_set, mc_section
    t_start = time.monotonic()
    started = start_monte_carlo(args, params) if args is not None else []
    bad = {(f[0], f[1]) for f in failed}
    runs = [read_run(out / 'bags' / f'{s}_{c}') for s, c in RUNS
            if (s, c) not in bad and (out / 'bags' / f'{s}_{c}').exists()]
    results = [analyze_run(r) for r in runs]
    tables = paper_tables(results)
    workers = min(2, os.cpu_count() or 1)
    save_figures({(n if n.endswith('.png') else f'{n}.png'): f for n, f in figures(runs, results).items()},
                 out / 'figures', workers=workers)
    for t in tables:
        (out / f'table_{t.key}.csv').write_text(csv_text(t))
    (out / 'results.json').write_text(json_text(results, tables))
    walls['bag analysis and node-suite figures'] = time.monotonic() - t_start
    mc, mc_defaults = monte_carlo(args, params, walls, core, started) if args is not None else (None, None)
    t_mc_report = time.monotonic()
    mc_parts: dict = {}
    if mc is not None:
        mc_parts = mc_section(mc, results, mc_defaults)
        mc_figs = mc_figure_set(mc, results)
        write_cases(mc, out / 'montecarlo' / 'cases.csv')
        if mc_defaults is not None:
            mc_figs.update(mc_figure_set(mc_defaults, results, prefix='montecarlo_defaults'))
            write_cases(mc_defaults, out / 'montecarlo' / 'cases_defaults.csv')
        save_figures(mc_figs, out / 'figures', workers=workers)
        walls['Monte Carlo statistics and figures'] = time.monotonic() - t_mc_report
    node_line = ('' if not walls.get('node-suite runs') else
                 f' (gains: {gain_files(params) + ", the same as the Monte Carlo" if params else "defaults"}; '
                 f'plant profile `{args.plant_profile}`, seed: each scenario\'s own, the Monte Carlo\'s first)')
    report = ['# The paper\'s comparison on the auv_control node suite', '']
    if mc_parts:
        report += ['## The paper\'s claims over the seeds (Monte Carlo)', '', *mc_parts['claims'], '']
    report += ['## Wall times', '', *(f'* {k}: {v:.1f} s' for k, v in walls.items()),
               f'* total: {sum(v for k, v in walls.items() if not k.endswith(BESIDE)):.1f} s', '',
               f'{len(runs)} runs (scenarios nominal, parametric, pushes x IAGSTA, AGSTA) in lockstep on the full '
               f'node suite (simulator, trajectory, disturbance, controller, allocator, recorder'
               + {True: ' composed in one process per run', False: ' as separate processes', None: ''}[compose]
               + f'), each recorded to an MCAP bag in `bags/`{node_line}. Vehicle: `leonard` (an estimate: its '
               'coefficients are not published).' + ('' if walls.get('node-suite runs')
                                                      else ' Report re-made from the bags (--report-only).'), '']
    if mc_parts:
        report += ['## Monte Carlo details', '', *mc_parts['detail']]
    report += ['## The paper\'s claims on the node-suite runs (one seed each)', '',
               'On one seed a claim is an ordering ("holds" or "does not hold"), not a verdict: the verdicts are '
               'the Monte Carlo\'s, above.', '', *claims(results),
               *push_claim(runs), '',
               'The pool numbers of the paper (Tables I-IV) are not expected from a simulation; the orderings are.',
               '', '## Beside the paper (Tables I and IV)', '',
               'The bags\' metrics are on the true pose (the recorded odometry); our INT sums |tau| over the 100 Hz '
               'control samples and the paper does not give its rate, so compare the IAGSTA/AGSTA ratio, not the '
               'values (the Monte Carlo details put both signals beside Tables I-IV).', '', *beside_paper(results), '',
               markdown(tables, results), '', '## Figures', '']
    for png in sorted((out / 'figures').rglob('*.png')):
        rel = png.relative_to(out).as_posix()
        report.append(f'![{png.stem}]({rel})')
    if failed:
        report += ['', f'Failed runs: {failed}']
    (out / 'report.md').write_text('\n'.join(report) + '\n')
    print(f'paper: report in {out / "report.md"}; ' + ', '.join(f'{k} {v:.1f} s' for k, v in walls.items()),
          file=sys.stderr)
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
