"""Monte Carlo of the paper's comparison on the batch core.

Scenarios 1-3 x IAGSTA/AGSTA on n seeds each, paired: seed i of a scenario is
scenario.seed + i for both laws, so both see the same plant draw
(`auv_sim.plant.realism.draw_plant(vehicle, profile, seed)`), the same sensor noise and the same
disturbance schedule. Seed index 0 is the scenario's own seed: the node-suite run (the bag)
of that case. Every seed lies in the evaluation set of config/experiment/seeds.yaml
(`mc_seeds` refuses others), disjoint from the seeds that tuned the gains. The cases are
campaign cases (`auv_sim.campaigns.campaign_task`, which builds and runs them and computes the
campaign metrics, the chatter and k1's drift over the tail among them); this module adds, per
case, the paper's metrics on the controller's pose and INT / N (`auv_sim.experiment.paper_signals`),
k1 around each push and the k1 trajectories, kept every GAIN_STEP control steps for the bands.

`MonteCarloProcess` runs `run_montecarlo` in a process of its own, so that a caller's
other work (the paper job's bag analysis and figures, the other gain set's Monte Carlo) runs
beside it: the rows are those of a run in the caller's process, since a row depends only on its
case (`auv_sim.campaigns.campaign_task`), not on the process or the numba threads.

Gains per law: the defaults, or a ROS params file (`gains_from_params_file`, e.g.
config/params/controller_<law>_tuned.yaml), validated by the controller node's schema.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Mapping, Sequence

import numpy as np

from auv_control.analysis.statistics import push_response
from auv_control.config.params import params_to_flat
from auv_control.errors import ConfigError
from auv_sim.experiment.paper_signals import paper_signal_metrics

__all__ = ['LAWS', 'MC_SCENARIOS', 'MonteCarlo', 'MonteCarloProcess', 'gains_from_params_file', 'mc_cases', 'mc_seeds',
           'run_montecarlo']

MC_SCENARIOS = ('nominal', 'parametric', 'pushes')
LAWS = ('iagsta', 'agsta')
GAIN_STEP = 10  # k1 trajectories for the bands: every 10th control step (10 Hz at dt = 0.01 s)
CHUNK = 32      # cases per batch-core call: 2 tiles; the logs of a call are ~130 MB at 60 s
AXES_IDX = {'z': 2, 'psi': 5}
#: a bag metric's name (auv_control.analysis.metrics) -> the campaign column holding the same
#: value: the chatter, rms of tau above 1 Hz, is the campaign's ``chatter_<axis>``
COLUMN_OF = {'rms_above_1hz': 'chatter'}


def gains_from_params_file(path: str | Path, law: str) -> dict[str, Any]:
    """The controller parameters (flat names, `auv_control.config.params.params_from_flat`) that a
    ROS params file sets for the controller node (`/**/controller`, `controller`, `/**`),
    checked by the node's schema (`auv_control.config.node_params.ControllerNodeParams`).

    Raises ConfigError naming the file when it cannot be read, sets a name the controller
    does not have, or selects another law than `law`."""
    import yaml

    from auv_control.config.node_params import ControllerNodeParams
    from auv_control.config.params_file import check_params_file
    from auv_control.config.schema import from_flat
    check_params_file(str(path))
    data = yaml.safe_load(Path(path).read_text())
    flat: dict[str, Any] = {}

    def take(values: Mapping[str, Any], prefix: str) -> None:
        for k, v in values.items():
            if isinstance(v, dict):
                take(v, f'{prefix}{k}.')
            else:
                flat[f'{prefix}{k}'] = v

    for key in ('/**', 'controller', '/controller', '/**/controller'):  # rcl: the specific entry wins
        entry = data.get(key)
        if isinstance(entry, dict) and isinstance(entry.get('ros__parameters'), dict):
            take(entry['ros__parameters'], '')
    if not flat:
        raise ConfigError(f'{path}: no ros__parameters for the controller node')
    try:
        node = from_flat(ControllerNodeParams(), flat, what=f'{path}: controller')
    except ConfigError as err:
        raise ConfigError(f'{path}: {err}') from None
    if node.estimator != ControllerNodeParams().estimator:
        raise ConfigError(f'{path}: sets estimator parameters; the Monte Carlo runs the default estimator '
                          '(the batch core takes them from its LoopConfig)')
    if node.control.controller_type != law:
        raise ConfigError(f'{path}: selects controller_type {node.control.controller_type!r}, not {law!r}')
    out = params_to_flat(node.control)
    out.pop('axes', None)  # read-only, the scenario's
    return out


@dataclass
class MonteCarlo:
    """Rows (campaign rows plus this module's fields) per case, k1 bands per (scenario, law)."""

    rows: list[dict[str, Any]]
    seeds: dict[str, list[int]]
    profile: str
    gains_label: str
    duration: float | None
    wall: float
    t_gain: np.ndarray = field(default_factory=lambda: np.zeros(0))
    #: (scenario, law) -> k1 per seed (n_seeds, samples, 2 axes z, psi); nan rows for failed cases
    k1: dict[tuple[str, str], np.ndarray] = field(default_factory=dict)

    def metric(self, scenario: str, law: str, name: str) -> np.ndarray:
        """One metric column of (scenario, law) in seed order (nan where the case failed);
        ``name`` is a row column or a bag metric's name with its axis (`COLUMN_OF`)."""
        base, _, axis = name.rpartition('_')
        name = f'{COLUMN_OF[base]}_{axis}' if base in COLUMN_OF else name
        by_seed = {r['seed']: r for r in self.rows if r['scenario'] == scenario and r['controller'] == law}
        return np.array([float(by_seed[s].get(name, np.nan)) if by_seed[s]['status'] == 'ok' else np.nan
                         for s in self.seeds[scenario]])

    def failed(self) -> list[dict[str, Any]]:
        return [r for r in self.rows if r['status'] != 'ok']


def mc_seeds(n_seeds: int, scenarios: Sequence[str] = MC_SCENARIOS) -> dict[str, list[int]]:
    """scenario -> its seeds scenario.seed + 0..n_seeds-1; ConfigError before any run when
    n_seeds is not an integer >= 1 or a seed leaves the evaluation set (auv_sim.experiment.seeds)."""
    from auv_sim.experiment.seeds import check_seeds, load_seed_sets
    from auv_sim.scenario import load_scenario
    if isinstance(n_seeds, bool) or not isinstance(n_seeds, int) or n_seeds < 1:
        raise ConfigError(f'n_seeds must be an integer >= 1, got {n_seeds!r}')
    sets = load_seed_sets()
    seeds: dict[str, list[int]] = {}
    for sc_name in scenarios:
        first = load_scenario(sc_name).seed  # once: a scenario file is parsed in about 40 ms
        seeds[sc_name] = [first + i for i in range(n_seeds)]
        check_seeds(seeds[sc_name], 'evaluation', sets, what=f'Monte Carlo of {sc_name} with {n_seeds} seeds')
    return seeds


def mc_cases(n_seeds: int, profile: str = 'ideal', gains: Mapping[str, Mapping[str, Any]] | None = None,
             scenarios: Sequence[str] = MC_SCENARIOS) -> tuple[list[dict[str, Any]], dict[str, list[int]]]:
    """Campaign cases: per scenario and law, seeds scenario.seed + 0..n_seeds-1; both laws of
    a seed share plant draw, noise and disturbances. gains: law -> flat params (default: none).
    The seeds are `mc_seeds`' (checked against the evaluation set)."""
    from auv_control.model.vehicle import load_vehicle
    from auv_sim.scenario import load_scenario
    seeds = mc_seeds(n_seeds, scenarios)
    cases: list[Any] = []
    for sc_name in scenarios:
        v = load_vehicle(load_scenario(sc_name).vehicle)
        for law in LAWS:
            g = dict((gains or {}).get(law) or {})
            g.pop('controller_type', None)
            for s in seeds[sc_name]:
                cases.append({'case': len(cases), 'scenario': sc_name, 'controller': law, 'seed': s, 'draw': 0,
                              'added_mass_scale': 1.0, 'damping_scale': 1.0,
                              'buoyancy_offset': float(v.buoyancy_offset), 'gains': g,
                              'plant_profile': profile, 'profile_spec': profile})
    return cases, seeds


def _extra(pushes: Mapping[str, list[float]]):
    from auv_control.analysis.comparison import load_comparison
    crit = load_comparison().push  # the push criteria of config/experiment/comparison.yaml

    def extra(c: dict[str, Any], r) -> dict[str, Any]:
        out: dict[str, Any] = dict(paper_signal_metrics(r))  # the chatter and k1_drift_<axis> are the campaign row's
        out['push_k1'] = [push_response(r.t, r.k1[:, 2], t0, crit['peak_within'], crit['after'])
                          for t0 in pushes.get(c['scenario'], [])]
        out['_k1'] = r.k1[::GAIN_STEP][:, [AXES_IDX['z'], AXES_IDX['psi']]].copy()
        return out
    return extra


def run_montecarlo(n_seeds: int = 100, profile: str = 'ideal', gains: Mapping[str, Mapping[str, Any]] | None = None,
                   gains_label: str = 'defaults', duration: float | None = None,
                   scenarios: Sequence[str] = MC_SCENARIOS, threads: int | None = None,
                   progress=None) -> MonteCarlo:
    """The Monte Carlo: every case of `mc_cases` on the batch core, CHUNK at a time."""
    import numba

    from auv_sim.campaigns.campaign_task import run_task
    from auv_sim.campaigns.runner import tasks_of
    from auv_sim.plant.realism import load_profile
    from auv_sim.scenario import load_scenario
    load_profile(profile)  # a bad name fails here, not as one failed row per case
    for law in gains or {}:
        if law not in LAWS:
            raise ConfigError(f'gains: {law!r} is not one of the compared laws {LAWS}')
    t0 = time.monotonic()
    cases, seeds = mc_cases(n_seeds, profile, gains, scenarios)
    pushes = {s: [float(p['start']) for p in load_scenario(s).disturbance_cfg.get('pushes', [])] for s in scenarios}
    threads = threads or numba.get_num_threads()
    rows: list[dict[str, Any]] = []
    tasks = tasks_of(cases, CHUNK)
    extra = _extra(pushes)  # one read of the push criteria, not one per task
    for n, task in enumerate(tasks, 1):
        rows += run_task(task, duration, threads=threads, extra=extra)
        if progress:
            progress(n, len(tasks))
    mc = MonteCarlo(rows=rows, seeds=seeds, profile=profile, gains_label=gains_label, duration=duration,
                    wall=0.0)
    for sc in scenarios:
        for law in LAWS:
            by_seed = {r['seed']: r for r in rows if r['scenario'] == sc and r['controller'] == law}
            ok = [r['_k1'] for r in by_seed.values() if '_k1' in r]
            if not ok:
                continue
            k1 = np.full((len(seeds[sc]), *ok[0].shape), np.nan)
            for i, s in enumerate(seeds[sc]):
                if '_k1' in by_seed[s]:
                    k1[i] = by_seed[s]['_k1']
            mc.k1[(sc, law)] = k1
    for r in rows:
        r.pop('_k1', None)
    from auv_sim.batch.loop import DEFAULT_LOOP  # campaign_task's LoopConfig keeps its dt
    dt = DEFAULT_LOOP.dt
    steps = next(iter(mc.k1.values())).shape[1] if mc.k1 else 0
    mc.t_gain = np.arange(steps) * GAIN_STEP * dt
    mc.wall = time.monotonic() - t0
    return mc


def _run_in_child(conn, kwargs: dict[str, Any]) -> None:
    import traceback
    try:
        result: tuple[str, Any] = ('ok', run_montecarlo(**kwargs))
    except BaseException:  # noqa: BLE001 (the parent raises it, with this traceback)
        result = ('error', traceback.format_exc())
    try:
        conn.send(result)
    finally:
        conn.close()


def _start_method() -> Literal['fork', 'spawn']:
    """fork where it is safe: fork available, no other thread in this process and numba's
    thread pool not started (its OpenMP layer does not survive a fork); the child then starts
    with this process's imports (about 3 s CPU less than a fresh interpreter). Else spawn."""
    import multiprocessing as mp
    import threading

    import numba
    try:
        numba.threading_layer()  # ValueError while no parallel kernel has run in this process
        return 'spawn'
    except ValueError:
        pass
    return 'fork' if 'fork' in mp.get_all_start_methods() and threading.active_count() == 1 else 'spawn'


class MonteCarloProcess:
    """`run_montecarlo(**kwargs)` in a process of its own (`_start_method`: forked where safe,
    else spawned), started at construction; `result()` waits for it and returns its
    MonteCarlo. The process is a daemon: it ends with its caller."""

    def __init__(self, **kwargs: Any) -> None:
        import multiprocessing as mp
        ctx = mp.get_context('fork') if _start_method() == 'fork' else mp.get_context('spawn')
        self._conn, send = ctx.Pipe(duplex=False)
        self._proc = ctx.Process(target=_run_in_child, args=(send, kwargs), daemon=True,
                                 name=f'monte carlo ({kwargs.get("gains_label", "defaults")})')
        self._proc.start()
        send.close()  # the child's end: recv() then sees EOF when the child dies without a result

    def result(self) -> MonteCarlo:
        """The Monte Carlo's result; RuntimeError when it raised (with its traceback) or died."""
        try:
            status, value = self._conn.recv()
        except EOFError:
            self._proc.join()
            raise RuntimeError(f'the Monte Carlo process exited {self._proc.exitcode} without a result') from None
        finally:
            self._conn.close()
        self._proc.join()
        if status != 'ok':
            raise RuntimeError(f'the Monte Carlo process failed:\n{value}')
        return value
