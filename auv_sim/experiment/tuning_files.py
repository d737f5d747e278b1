"""What a tune writes (auv_sim.experiment.tuning): the tuned params files
config/params/controller_<law>_tuned.yaml (each headed by its objective, seeds, budget, search
boxes and the command that reproduces it) and the summary (summary.json, summary.md) of the
training and held-out objective per law, tuned against the defaults, and of where each tuned
gain lies in its box (flagged on an edge, widened, pinned at the schema's range)."""
from __future__ import annotations

import json
import math
import os
import shlex
import time
from pathlib import Path
from typing import Any, Mapping, Sequence

from auv_control.config.paths import config_dir
from auv_sim.experiment.tuning import (
    INT_WEIGHT,
    SCALES,
    SEARCH_SPACES,
    Budget,
    LawResult,
    TuneSpec,
    knobs_of,
    spec_dict,
)
from auv_sim.experiment.tuning_boxes import EDGE, WIDEN_FACTOR, Widening, box_positions, meaning, tune_widening

__all__ = ['OBJECTIVE_TEXT', 'command_for', 'params_text', 'position_rows', 'positions_markdown', 'summary_markdown',
           'tune_and_write', 'write_outputs']

OBJECTIVE_TEXT = (f'J = rmse_z / {SCALES["rmse_z"] * 100:g} cm + rmse_psi / {SCALES["rmse_psi"]:g} deg'
                  f' + {INT_WEIGHT:g} (mean|tau_z| / {SCALES["int_z"]:g} N + mean|tau_psi| / {SCALES["int_psi"]:g} N m)'
                  f' + chatter_z / {SCALES["chatter_z"]:g} N + chatter_psi / {SCALES["chatter_psi"]:g} N m'
                  ' (chatter: rms of tau above 1 Hz), mean over the cases')


def _seeds(seeds: Sequence[int]) -> str:
    s = sorted(seeds)
    return f'{s[0]}-{s[-1]}' if s == list(range(s[0], s[-1] + 1)) and len(s) > 2 else ', '.join(map(str, s))


def _boxes_text(spec: TuneSpec, law: str) -> str:
    """The law's boxes that differ from SEARCH_SPACES' ('the declared ones' when none does)."""
    declared = {k.name: (k.lo, k.hi) for k in SEARCH_SPACES[law]}
    moved = [f'{k.name} [{k.lo:g}, {k.hi:g}] (declared [{declared[k.name][0]:g}, {declared[k.name][1]:g}])'
             for k in knobs_of(spec, law) if (k.lo, k.hi) != declared[k.name]]
    return ', '.join(moved) if moved else 'the declared ones (auv_sim.experiment.tuning SEARCH_SPACES)'


def _yaml_float(x: float) -> str:
    """repr of x as YAML 1.1 (PyYAML, rcl) reads a float: '1e-05' would be a string, '1.0e-05' is not."""
    r = repr(float(x))
    return r.replace('e', '.0e', 1) if 'e' in r and '.' not in r else r


def params_text(res: LawResult, spec: TuneSpec, command: str, edge: float = EDGE) -> str:
    """A controller params file (ROS format) with the law and its tuned gains; every gain that
    differs from the default says so on its line (test_params_schema checks the files), with
    its box and its position u in it (`auv_sim.experiment.tuning_boxes.position`)."""
    b = spec.budget
    pos = box_positions({res.law: res}, spec, edge)[res.law]
    head = [
        f'# {res.law.upper()} with tuned gains (docs/tuning.md). Use after controller.yaml:',
        f'#   --params-file config/params/controller.yaml --params-file config/params/controller_{res.law}_tuned.yaml',
        f'# objective: {OBJECTIVE_TEXT}',
        f'# plant profile {spec.profile}; scenarios {", ".join(spec.scenarios)}; '
        f'{spec.duration:g} s per training case, '
        f'{spec.held_out_duration:g} s per held-out case',
        f'# training seeds: {_seeds(spec.train_seeds)}; held-out seeds: {_seeds(spec.test_seeds)}',
        f'# budget (the same for every law): {b.sobol} Sobol candidates (the defaults first) + {b.rounds} local '
        f'rounds x {b.per_round} = {b.evaluations} candidates, each on {len(spec.scenarios) * len(spec.train_seeds)}'
        f' training cases (scramble/step seed {b.seed})',
        f'# search boxes (log-uniform): {_boxes_text(spec, res.law)}',
        f'# J training: default {res.train["default"]:.4g} -> tuned {res.train["tuned"]:.4g}; held-out: default '
        f'{res.held_out["default"]:.4g} -> tuned {res.held_out["tuned"]:.4g}',
        f'# reproduce: {command}',
        '/**/controller:',
        '  ros__parameters:',
        f'    controller_type: {res.law}  # the law this file selects',
    ]
    by_axis: dict[str, list[str]] = {}
    for k in knobs_of(spec, res.law):
        axis, name = k.name.split('.')
        v, d, p = res.best[k.name], res.default[k.name], pos[k.name]
        note = 'tuned, = default' if v == d else f'tuned (default {d!r})'
        flag = f', {"pinned at the schema bound" if p.pinned else "on the edge"} ({p.edge})' if p.edge else ''
        by_axis.setdefault(axis, []).append(f'      {name}: {_yaml_float(v)}  # {note}, '
                                            f'searched on [{k.lo:g}, {k.hi:g}], u {p.u:.2f}{flag}')
    for axis, lines in by_axis.items():
        head += [f'    {axis}:', *lines]
    return '\n'.join(head) + '\n'


def position_rows(results: Mapping[str, LawResult], spec: TuneSpec,
                  edge: float = EDGE) -> dict[str, dict[str, dict[str, Any]]]:
    """law -> gain -> the winner's position (summary.json): value, u, box, bounds (the range a
    widening may reach), edge, pinned, and for a pinned gain what it means."""
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for law, ps in box_positions(results, spec, edge).items():
        out[law] = {}
        for g, p in ps.items():
            row: dict[str, Any] = {'value': p.value, 'u': p.u, 'box': list(p.box), 'bounds': list(p.bounds),
                                   'edge': p.edge, 'pinned': p.pinned}
            if p.pinned and p.edge:
                row['meaning'] = meaning(law, g, p.edge)
            out[law][g] = row
    return out


def positions_markdown(results: Mapping[str, LawResult], spec: TuneSpec, edge: float = EDGE,
                       widening: Widening | None = None) -> list[str]:
    """The summary's section on where each tuned gain lies in its box."""
    lines = [f'Position of each tuned gain in its box: u in [0, 1] in log units (0 the bottom, 1 the top), '
             f'flagged within {edge:g} of an edge; "range" is how far a widening may reach (the schema\'s bound, '
             f'or the declared bottom / 1000 where the schema allows 0):', '',
             '| law | gain | tuned | u | box | range | flag |', '| --- | --- | --- | --- | --- | --- | --- |']
    pinned: list[str] = []
    for law, ps in box_positions(results, spec, edge).items():
        for g, p in ps.items():
            flag = '' if not p.edge else f'**pinned {p.edge}**' if p.pinned else f'**{p.edge} edge**'
            lines.append(f'| {law} | {g} | {p.value:g} | {p.u:.3f} | [{p.box[0]:g}, {p.box[1]:g}] | '
                         f'[{p.bounds[0]:g}, {p.bounds[1]:g}] | {flag} |')
            if p.pinned and p.edge:
                pinned.append(f'* {law} {g} wants to leave the schema\'s range ({p.edge}): {meaning(law, g, p.edge)}.')
    if widening is not None:
        lines += ['', f'Box widening (each flagged edge moved out by x{widening.factor:g} in log space, then the '
                  'laws with a widened box tuned again with the whole budget):', '']
        if not widening.rounds:
            lines.append('* no round: every gain was interior or pinned after the first tune.')
        for k, changed in enumerate(widening.rounds, 1):
            before = widening.history[k - 1]
            lines.append(f'* round {k}: ' + '; '.join(
                f'{law} ' + ', '.join(f'{g} (u {before[law][g].u:.3f}) [{a[0]:g}, {a[1]:g}] -> [{b[0]:g}, {b[1]:g}]'
                                      for g, (a, b) in c.items())
                for law, c in changed.items()))
        left = [f'{law} {g}' for law, ps in widening.flagged().items() for g, p in ps.items() if not p.pinned]
        if left:
            lines.append(f'* still on an edge after {len(widening.rounds)} round(s): {", ".join(left)}')
    if pinned:
        lines += ['', *pinned]
    return lines


def summary_markdown(results: Mapping[str, LawResult], spec: TuneSpec, seconds: float | None = None,
                     extra: Mapping[str, Any] | None = None, widening: Widening | None = None) -> str:
    b = spec.budget
    edge = widening.edge if widening is not None else EDGE
    lines = ['# Tuning summary', '', f'Objective: {OBJECTIVE_TEXT}.', '',
             f'Plant profile `{spec.profile}`, scenarios {", ".join(spec.scenarios)}, {spec.duration:g} s per training '
             f'case and {spec.held_out_duration:g} s per held-out case'
             f'{" (J of the two is not comparable)" if spec.duration != spec.held_out_duration else ""}; training '
             f'seeds {_seeds(spec.train_seeds)}, held-out seeds {_seeds(spec.test_seeds)}; budget per law: '
             f'{b.evaluations} candidates ({b.sobol} Sobol + {b.rounds} x {b.per_round} local) x '
             f'{len(spec.scenarios) * len(spec.train_seeds)} cases.', '',
             '| law | J train default | J train tuned | J held-out default | J held-out tuned | change held-out |',
             '| --- | --- | --- | --- | --- | --- |']
    for law, r in results.items():
        d, t = r.held_out['default'], r.held_out['tuned']
        ch = f'{100 * (t - d) / d:+.0f} %' if math.isfinite(d) and d else '-'
        lines.append(f'| {law} | {r.train["default"]:.4g} | {r.train["tuned"]:.4g} | {d:.4g} | {t:.4g} | {ch} |')
    lines += ['', 'Held-out means per metric (default -> tuned):', '',
              '| law | rmse_z (m) | rmse_psi (deg) | chatter_z (N) | chatter_psi (N m) | int_z | int_psi |',
              '| --- | --- | --- | --- | --- | --- | --- |']
    for law, r in results.items():
        m = r.held_out_metrics
        cells = [f'{m["default"][k]:.3g} -> {m["tuned"][k]:.3g}'
                 for k in ('rmse_z', 'rmse_psi', 'chatter_z', 'chatter_psi', 'int_z', 'int_psi')]
        lines.append(f'| {law} | ' + ' | '.join(cells) + ' |')
    lines += ['', 'Tuned gains:', '']
    for law, r in results.items():
        lines.append(f'* {law}: ' + ', '.join(f'{k} {v:g} (default {r.default[k]:g})' for k, v in r.best.items()))
    lines += ['', *positions_markdown(results, spec, edge, widening)]
    if seconds is not None:
        e = extra or {}
        load = ' to '.join(f'{x:.1f}' for x in e.get('load_1min', []))
        lines += ['', f'Wall time: {seconds:.0f} s' + (f' (1-min load {load} on {e.get("cpus")} CPUs)' if load else '')
                  + (f'; CPU {e["cpu_seconds"]:.0f} s, so about {e["idle_wall_estimate_s"]:.0f} s on an idle machine'
                     if 'cpu_seconds' in e else '') + '.']
    return '\n'.join(lines) + '\n'


def write_outputs(results: Mapping[str, LawResult], spec: TuneSpec, out_dir: str | Path, command: str,
                  params_dir: str | Path | None = None, seconds: float | None = None,
                  extra: Mapping[str, Any] | None = None, widening: Widening | None = None) -> dict[str, Any]:
    """out_dir/summary.json and summary.md; with params_dir, controller_<law>_tuned.yaml there.
    spec: the one the results ran on (with a widening, its final boxes: spec_dict's boxes)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    edge = widening.edge if widening is not None else EDGE
    pos = position_rows(results, spec, edge)
    summary = {'objective': OBJECTIVE_TEXT, 'spec': spec_dict(spec), 'command': command, 'seconds': seconds,
               **(extra or {}),
               'widening': None if widening is None else {
                   'edge': widening.edge, 'factor': widening.factor,
                   'rounds': [{law: {g: {'from': list(a), 'to': list(b), 'u_before': widening.history[k][law][g].u}
                                     for g, (a, b) in c.items()} for law, c in changed.items()}
                              for k, changed in enumerate(widening.rounds)],
                   # per tune (the first first): the flagged gains and their u
                   'flagged': [{law: {g: {'u': p.u, 'edge': p.edge, 'pinned': p.pinned}
                                      for g, p in ps.items() if p.edge}
                                for law, ps in h.items()} for h in widening.history]},
               'laws': {law: {'train': r.train, 'held_out': r.held_out, 'held_out_metrics': r.held_out_metrics,
                              'tuned': r.best, 'default': r.default, 'evaluations': len(r.candidates),
                              'positions': pos[law]}
                        for law, r in results.items()}}
    (out / 'summary.json').write_text(json.dumps(summary, indent=2, default=str))
    (out / 'summary.md').write_text(summary_markdown(results, spec, seconds, extra, widening))
    if params_dir is not None:
        for law, r in results.items():
            Path(params_dir, f'controller_{law}_tuned.yaml').write_text(params_text(r, spec, command, edge))
    return summary


def tune_and_write(out_dir: str | Path, spec: TuneSpec | None = None, params_dir: str | Path | None = None,
                   workers: int | None = None, progress: bool = False, backend: str = 'local',
                   widen_rounds: int = 0, factor: float = WIDEN_FACTOR, edge: float = EDGE) -> dict[str, Any]:
    """Tune (auv_sim.experiment.tuning_boxes.tune_widening: tune_all, then up to widen_rounds box widenings),
    then write out_dir/summary.{json,md} and, with params_dir, the controller_<law>_tuned.yaml
    files; returns the summary (with the wall seconds and the 1-minute load average before and
    after). The hook of `./dev paper --tune`."""
    import resource
    spec = spec or TuneSpec()

    def cpu() -> float:  # this process and its finished children (the campaign's pool workers)
        return sum(resource.getrusage(w).ru_utime + resource.getrusage(w).ru_stime
                   for w in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN))

    t0, c0, load0 = time.monotonic(), cpu(), os.getloadavg()[0]
    w = tune_widening(out_dir, spec, widen_rounds, factor, edge, workers=workers, progress=progress, backend=backend)
    seconds, cpu_seconds = time.monotonic() - t0, cpu() - c0
    command = command_for(spec, None if params_dir is None else str(params_dir), widen_rounds=widen_rounds,
                          factor=factor, edge=edge)
    # on an idle machine the wall time is about the CPU seconds over the cores the pool uses
    cores = min(workers or os.cpu_count() or 1, os.cpu_count() or 1) if backend == 'local' else 1
    return write_outputs(w.results, w.spec, out_dir, command, params_dir, seconds,
                         {'load_1min': [load0, os.getloadavg()[0]], 'cpus': os.cpu_count(),
                          'cpu_seconds': cpu_seconds, 'idle_wall_estimate_s': cpu_seconds / cores},
                         w if widen_rounds else None)


def command_for(spec: TuneSpec, params_dir: str | None = 'config/params', out: str = 'out/tune',
                widen_rounds: int = 0, factor: float = WIDEN_FACTOR, edge: float = EDGE) -> str:
    """The command that reproduces spec and its widening (options that differ from the
    defaults only; spec: the one the tune started from)."""
    d, b, sb = TuneSpec(), Budget(), spec.budget
    opts = [('--laws', ','.join(spec.laws), ','.join(d.laws)),
            ('--scenarios', ','.join(spec.scenarios), ','.join(d.scenarios)),
            ('--train-seeds', _seeds_text(spec.train_seeds), _seeds_text(d.train_seeds)),
            ('--test-seeds', _seeds_text(spec.test_seeds), _seeds_text(d.test_seeds)),
            ('--duration', f'{spec.duration:g}', f'{d.duration:g}'),
            ('--held-out-duration', f'{spec.held_out_duration:g}', f'{d.held_out_duration:g}'),
            ('--profile', str(spec.profile), d.profile),
            ('--sobol', sb.sobol, b.sobol), ('--rounds', sb.rounds, b.rounds),
            ('--per-round', sb.per_round, b.per_round), ('--seed', sb.seed, b.seed),
            ('--boxes', json.dumps({law: {g: list(v) for g, v in bx.items()} for law, bx in spec.boxes.items()},
                                   sort_keys=True) if spec.boxes else '', ''),
            ('--widen-rounds', widen_rounds, 0), ('--widen-factor', f'{factor:g}', f'{WIDEN_FACTOR:g}'),
            ('--edge', f'{edge:g}', f'{EDGE:g}')]
    parts = ['python -m auv_sim.cli.tune', '--out', out]
    parts += [f'{k} {shlex.quote(str(v))}' for k, v, default in opts if str(v) != str(default)]
    if params_dir is not None:
        shipped = params_dir == 'config/params' or Path(params_dir).resolve() == (config_dir() / 'params').resolve()
        parts += ['--write-params'] if shipped else ['--write-params', shlex.quote(params_dir)]
    return ' '.join(parts)


def _seeds_text(seeds) -> str:
    s = list(seeds)
    return f'{s[0]}-{s[-1]}' if s == list(range(s[0], s[-1] + 1)) else ','.join(map(str, s))
