"""Fair tuning of the four control laws (docs/tuning.md).

Every law gets the same search: `Budget.sobol` scrambled Sobol candidates in its search box
(`SEARCH_SPACES`, inside the schema bounds; the law's defaults are candidate 0), then
`Budget.rounds` local rounds of `Budget.per_round` Gaussian steps around the best point so
far (radius halving each round), the same seeds, scenarios, duration and plant profile. Each
round of all laws is one campaign (auv_sim.campaigns.runner: the batch core, rows in
DIR/<round>/cases.csv, a killed tune resumes); a candidate's score is the mean of the
objective `J` (`objective_weights`) over its training cases, a candidate with a failed case
ranks last. The winner and the defaults are then run on held-out seeds. The seeds come from
the experiment's seed sets (config/experiment/seeds.yaml: tuning_train, tuning_held_out), so
no seed that chose the gains judges them in the paper job's evaluation set.

Where each winner lies in its box, and the widening of a box whose winner sits on its edge,
are `auv_sim.experiment.tuning_boxes`.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from auv_control.config.params import CONTROLLER_TYPES, AxisGains, ControllerParams, params_to_flat
from auv_control.errors import ConfigError
from auv_sim.experiment.seeds import check_seeds, load_seed_sets

__all__ = ['SEARCH_SPACES', 'Budget', 'Knob', 'LawResult', 'TuneSpec', 'gain_bounds', 'knobs_of', 'objective_weights',
           'search_points', 'spec_dict', 'tune_all']


@dataclass(frozen=True)
class Knob:
    """One searched gain (flat controller name) on [lo, hi], log-uniform."""

    name: str
    lo: float
    hi: float

    def value(self, u: float) -> float:
        """The gain at u in [0, 1], rounded to 4 significant digits (what ships is what ran)."""
        x = math.exp(math.log(self.lo) + float(np.clip(u, 0.0, 1.0)) * math.log(self.hi / self.lo))
        return float(np.clip(float(f'{x:.4g}'), self.lo, self.hi))

    def unit(self, x: float) -> float:
        """Inverse of value: u of gain x."""
        return math.log(x / self.lo) / math.log(self.hi / self.lo)


def _sta(extra: Sequence[tuple[str, float, float]]) -> tuple[Knob, ...]:
    """Lambda, mu1, mu2 and the law's own knobs, on both controlled axes (z in m, psi in rad)."""
    common = (('Lambda', 0.2, 5.0), ('mu1', 0.01, 2.0), ('mu2', 0.1, 10.0))
    return tuple(Knob(f'{axis}.{n}', lo, hi) for axis in ('z', 'psi') for n, lo, hi in (*common, *extra))


#: The gains searched per law (docs/tuning.md says why these): every box lies inside the
#: schema's bounds (auv_control.config.params.AxisGains) and holds the default.
SEARCH_SPACES: dict[str, tuple[Knob, ...]] = {
    'iagsta': _sta((('omega', 0.1, 20.0), ('mu', 0.001, 0.1))),
    'agsta': _sta((('omega', 0.1, 20.0), ('mu', 0.001, 0.1))),
    'gsta': _sta((('k1_init', 0.2, 20.0), ('beta', 0.01, 20.0))),
    'pid': (Knob('z.kp', 1.0, 1000.0), Knob('z.ki', 0.1, 200.0), Knob('z.kd', 1.0, 500.0),
            Knob('psi.kp', 0.5, 300.0), Knob('psi.ki', 0.05, 50.0), Knob('psi.kd', 0.2, 100.0)),
}


def gain_bounds(name: str) -> tuple[float, float]:
    """The range AxisGains allows for the flat gain `name` ('z.omega'): the schema's [lo, hi],
    k1_init narrowed to [k_min, k_max] of the defaults (GAIN_RULES: k_min <= k1_init <= k_max)."""
    gain = name.split('.')[-1]
    f = {f.name: f for f in dataclasses.fields(AxisGains)}[gain]
    lo, hi = f.metadata['lo'], f.metadata['hi']
    if gain == 'k1_init':
        d = AxisGains()
        lo, hi = max(lo, d.k_min), min(hi, d.k_max)
    return float(lo), float(hi)


#: Tolerances that make each term of J equal to 1 (docs/tuning.md): depth and yaw rms error,
#: mean |tau| (INT / samples) of the depth force and yaw torque, and the chatter targets
#: (rms of tau above 1 Hz; docs/chattering.md).
SCALES = {'rmse_z': 0.01, 'rmse_psi': 1.0, 'int_z': 10.0, 'int_psi': 1.0, 'chatter_z': 2.0, 'chatter_psi': 0.2}
INT_WEIGHT = 0.25  # effort counts a quarter of tracking and chatter


def objective_weights(duration: float, dt: float = 0.01) -> dict[str, float]:
    """Weights of the campaign's weighted-sum objective J:

    J = rmse_z / 1 cm + rmse_psi / 1 deg + 0.25 (mean|tau_z| / 10 N + mean|tau_psi| / 1 N m)
        + chatter_z / 2 N + chatter_psi / 0.2 N m

    (INT [P eq. 48] is a sum over the duration / dt samples, so mean|tau| = INT / samples).
    """
    n = int(round(duration / dt))
    w = {m: 1.0 / s for m, s in SCALES.items()}
    for m in ('int_z', 'int_psi'):
        w[m] *= INT_WEIGHT / n
    return w


@dataclass(frozen=True)
class Budget:
    """Evaluations per law: sobol + rounds x per_round candidates (each on every training case)."""

    sobol: int = 64
    rounds: int = 2
    per_round: int = 32
    radius: float = 0.15   # first local round: std of the steps in the unit box
    seed: int = 14         # Sobol scrambling and local steps (the same for every law)

    @property
    def evaluations(self) -> int:
        return self.sobol + self.rounds * self.per_round


@dataclass(frozen=True)
class TuneSpec:
    """What the laws are tuned on and judged on."""

    laws: tuple[str, ...] = CONTROLLER_TYPES
    scenarios: tuple[str, ...] = ('nominal', 'parametric', 'pushes')
    #: config/experiment/seeds.yaml tuning_train and tuning_held_out (outside them: ConfigError)
    train_seeds: tuple[int, ...] = field(default_factory=lambda: tuple(load_seed_sets().seeds('tuning_train')))
    test_seeds: tuple[int, ...] = field(default_factory=lambda: tuple(load_seed_sets().seeds('tuning_held_out')))
    duration: float = 60.0            # s per training case: the whole scenario (30 s missed 2 of 3 pushes)
    held_out_duration: float = 60.0   # s per held-out case
    profile: str | Mapping[str, Any] = 'pool'  # a campaign's plant_profile (name, path or fields)
    budget: Budget = field(default_factory=Budget)
    base: Mapping[str, Any] = field(default_factory=dict)  # flat gains replacing the defaults (toy cases)
    #: law -> {flat gain: (lo, hi)}: boxes replacing SEARCH_SPACES' (a widened box, `tune_widening`)
    boxes: Mapping[str, Mapping[str, tuple[float, float]]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        unknown = [law for law in self.laws if law not in SEARCH_SPACES]
        if unknown or not self.laws:
            raise ConfigError(f'laws: {unknown or "none"}: choose from {", ".join(SEARCH_SPACES)}')
        if not self.train_seeds or not self.test_seeds:
            raise ConfigError('training and held-out seeds must not be empty')
        if set(self.train_seeds) & set(self.test_seeds):
            raise ConfigError(f'held-out seeds {sorted(set(self.train_seeds) & set(self.test_seeds))} are also '
                              'training seeds')
        sets = load_seed_sets()
        check_seeds(self.train_seeds, 'tuning_train', sets, what='tuning training seeds')
        check_seeds(self.test_seeds, 'tuning_held_out', sets, what='tuning held-out seeds')
        for law, boxes in self.boxes.items():
            names = {k.name for k in SEARCH_SPACES.get(law, ())}
            if law not in SEARCH_SPACES or set(boxes) - names:
                raise ConfigError(f'boxes: {law}: {sorted(set(boxes) - names) or "unknown law"}: a law of '
                                  f'{", ".join(SEARCH_SPACES)} and its searched gains')
            default = default_point(law, self.base)
            for name, (lo, hi) in boxes.items():
                blo, bhi = gain_bounds(name)
                if not (0 < lo < hi and blo <= lo and hi <= bhi and lo <= default[name] <= hi):
                    raise ConfigError(f'boxes: {law} {name} [{lo:g}, {hi:g}] must satisfy 0 < lo < hi, lie in the '
                                      f'schema\'s [{blo:g}, {bhi:g}] and hold the start {default[name]:g}')
        b = self.budget
        if not (self.duration > 0 and self.held_out_duration > 0):
            raise ConfigError(f'durations must be > 0 s, got {self.duration!r}, {self.held_out_duration!r}')
        if b.sobol < 1 or b.rounds < 0 or b.per_round < 1 or not 0 < b.radius <= 1:
            raise ConfigError(f'budget: sobol and per_round >= 1, rounds >= 0, radius in (0, 1], got {b}')


def knobs_of(spec: TuneSpec, law: str) -> tuple[Knob, ...]:
    """The law's searched gains with spec's boxes (SEARCH_SPACES where spec.boxes has none)."""
    mine = spec.boxes.get(law, {})
    return tuple(Knob(k.name, *map(float, mine[k.name])) if k.name in mine else k for k in SEARCH_SPACES[law])


def default_point(law: str, base: Mapping[str, Any] | None = None) -> dict[str, float]:
    """The searched gains of the law's defaults (controller.yaml = the schema's), or of `base`."""
    flat = {**params_to_flat(ControllerParams(controller_type=law)), **(base or {})}
    return {k.name: float(flat[k.name]) for k in SEARCH_SPACES[law]}


def search_points(law: str, n: int, rng_or_seed, centre: Mapping[str, float] | None = None,
                  radius: float = 0.0, knobs: Sequence[Knob] | None = None) -> list[dict[str, float]]:
    """n candidates of the law: scrambled Sobol points of the box (centre None; seed an int),
    or Gaussian steps of std radius (unit box) around centre (rng a numpy Generator); knobs:
    the boxes (default SEARCH_SPACES[law])."""
    knobs = tuple(knobs or SEARCH_SPACES[law])
    if centre is None:
        from scipy.stats import qmc
        m = max(0, math.ceil(math.log2(max(n, 1))))  # the first n of 2^m points (a Sobol block)
        u = qmc.Sobol(len(knobs), scramble=True, seed=rng_or_seed).random_base2(m)[:n]
    else:
        c = np.array([k.unit(centre[k.name]) for k in knobs])
        u = np.clip(c + radius * rng_or_seed.standard_normal((n, len(knobs))), 0.0, 1.0)
    return [{k.name: k.value(x) for k, x in zip(knobs, row, strict=True)} for row in u]


@dataclass
class LawResult:
    """One law's search: every candidate with its training score, the winner, and the
    training and held-out J of the winner and the defaults."""

    law: str
    candidates: list[dict[str, float]]
    scores: list[float]
    best: dict[str, float]
    default: dict[str, float]
    train: dict[str, float] = field(default_factory=dict)      # {'default': J, 'tuned': J}
    held_out: dict[str, float] = field(default_factory=dict)
    held_out_metrics: dict[str, dict[str, float]] = field(default_factory=dict)


def _campaign(spec: TuneSpec, points: Mapping[str, list[dict[str, float]]], seeds: Sequence[int],
              duration: float) -> dict:
    return {'name': 'tune', 'duration': duration, 'scenarios': list(spec.scenarios), 'seeds': list(seeds),
            'plant_profile': spec.profile,
            'controllers': {law: {'points': [{**spec.base, **p} for p in pts]} for law, pts in points.items()},
            'objective': {'weights': objective_weights(duration), 'mode': 'min'}}


def _scores(rows, cfg, points: Mapping[str, list[dict[str, float]]]) -> dict[str, list[float]]:
    """Mean J per candidate (inf if one of its cases failed), in the order of points."""
    import json

    from auv_sim.campaigns.campaign_file import objective_value
    acc: dict[tuple[str, str], list[float]] = {}
    for r in rows:
        j = objective_value(r, cfg['objective']) if r['status'] == 'ok' else math.inf
        acc.setdefault((r['controller'], r['gains']), []).append(j)
    out = {}
    for law, pts in points.items():
        keys = [json.dumps({**cfg['controllers'][law]['points'][i]}, sort_keys=True) for i in range(len(pts))]
        out[law] = [float(np.mean(acc[(law, k)])) for k in keys]
    return out


def _metric_means(rows, law: str, gains: Mapping[str, float]) -> dict[str, float]:
    import json

    from auv_sim.campaigns.campaign_task import METRIC_COLUMNS
    key = json.dumps(dict(gains), sort_keys=True)
    mine = [r for r in rows if r['controller'] == law and r['gains'] == key and r['status'] == 'ok']
    return {m: float(np.mean([r[m] for r in mine])) if mine else math.nan for m in METRIC_COLUMNS}


def tune_all(out_dir: str | Path, spec: TuneSpec | None = None, workers: int | None = None, batch: int = 64,
             progress: bool = False, backend: str = 'local', address: str | None = None) -> dict[str, LawResult]:
    """Tune every law of spec (default: all four on `pool`) and judge winner and defaults on the
    held-out seeds; campaign outputs go under out_dir/<round>/ (started again: resumes).
    Returns {law: LawResult}; write the files with auv_sim.experiment.tuning_files.write_outputs."""
    from auv_sim.campaigns import runner as campaign
    spec = spec or TuneSpec()
    out = Path(out_dir)
    b = spec.budget

    def run(name: str, points, seeds, duration=spec.duration):
        cfg = _campaign(spec, points, seeds, duration)
        res = campaign.run(cfg, out / name, backend=backend, workers=workers, batch=batch, address=address,
                           progress=progress)
        return res.rows, cfg

    defaults = {law: {**default_point(law, spec.base)} for law in spec.laws}
    sobol = {law: [defaults[law], *search_points(law, b.sobol - 1, b.seed, knobs=knobs_of(spec, law))]
             for law in spec.laws}
    rows, cfg = run('sobol', sobol, spec.train_seeds)
    cands = {law: list(pts) for law, pts in sobol.items()}
    scores = _scores(rows, cfg, sobol)
    for r in range(b.rounds):
        rng = {law: np.random.default_rng([b.seed, r]) for law in spec.laws}  # same draws for each law
        local = {law: search_points(law, b.per_round, rng[law], cands[law][int(np.argmin(scores[law]))],
                                    b.radius / 2 ** r, knobs_of(spec, law)) for law in spec.laws}
        rows, cfg = run(f'local{r + 1}', local, spec.train_seeds)
        new = _scores(rows, cfg, local)
        for law in spec.laws:
            cands[law] += local[law]
            scores[law] += new[law]
    results = {}
    for law in spec.laws:
        i = int(np.argmin(scores[law]))
        results[law] = LawResult(law=law, candidates=cands[law], scores=scores[law], best=cands[law][i],
                                 default=defaults[law], train={'default': scores[law][0], 'tuned': scores[law][i]})
    judged = {law: [results[law].default, results[law].best] for law in spec.laws}
    rows, cfg = run('held_out', judged, spec.test_seeds, spec.held_out_duration)
    held = _scores(rows, cfg, judged)
    for law, res in results.items():
        res.held_out = {'default': held[law][0], 'tuned': held[law][1]}
        res.held_out_metrics = {'default': _metric_means(rows, law, {**spec.base, **res.default}),
                                'tuned': _metric_means(rows, law, {**spec.base, **res.best})}
    return results


def spec_dict(spec: TuneSpec) -> dict[str, Any]:
    """spec as plain data (JSON, file headers); boxes: every searched gain's box of the laws."""
    d = asdict(spec)
    d['budget']['evaluations'] = spec.budget.evaluations
    d['boxes'] = {law: {k.name: [k.lo, k.hi] for k in knobs_of(spec, law)} for law in spec.laws}
    return d


