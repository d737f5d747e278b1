"""The factor screening's design (docs/screening.md): the factor file, the map from SALib's
unit sample to plant profiles, case fields and gain sets, and the campaign that runs it.

A factor file (config/screening/*.yaml) names the base plant profile, the compared laws and
scenarios, the run length, the Morris design (trajectories, levels, seed), the seeds per
point, the effect and the share of the paper's effect that counts as "the paper's size", and
the factors. A factor is data: its name (a PlantProfile field for target `profile`, a case
field of auv_sim.campaigns.campaign_file.PLANT_FIELDS for target `case`, `gains` for target
`gains`), a range and a distribution (`uniform`, `log`) or `levels`, its unit and a one-line
source for the range. Everything is checked before any case runs: a field the profile or the
case does not have, a range the profile refuses, a level that is not a gain set, is a
ConfigError naming the file and the factor.

Design point p is SALib's Morris point x_p in the unit cube [0, 1]^k (`morris_sample`); factor
i of it takes `Factor.value(x_p[i])`: lo + u (hi - lo) (uniform), lo (hi / lo)^u (log), or
levels[min(floor(u n), n - 1)] (n levels). Each point is a campaign variant (plant profile,
case fields, gains per law) run by both laws on the same K seeds of the `screening` set.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from auv_control.errors import ConfigError

__all__ = ['DISTRIBUTIONS', 'GAIN_SETS', 'TARGETS', 'Factor', 'Screening', 'campaign_config', 'design',
           'gain_set', 'load_screening', 'morris_sample', 'point_values', 'screening_from', 'seeds_of']

TARGETS = ('profile', 'case', 'gains')
DISTRIBUTIONS = ('uniform', 'log', 'levels')
#: gain set -> the params file of a law (config/params/). The paper publishes no gain values;
#: `defaults` (controller.yaml: the same Lambda, mu1, mu2, omega and mu for both laws, as in a
#: comparison of two adaptation laws) stands in for them, `tuned` is each law's own tune.
GAIN_SETS = {'defaults': 'controller_{law}.yaml', 'tuned': 'controller_{law}_tuned.yaml'}
EFFECTS = ('hodges_lehmann_relative',)
KEYS = {'name', 'base_profile', 'scenarios', 'laws', 'duration', 'seeds', 'seed_set', 'trajectories',
        'num_levels', 'design_seed', 'effect', 'paper_fraction', 'gains', 'factors'}
FACTOR_KEYS = {'name', 'target', 'range', 'distribution', 'levels', 'unit', 'source'}


@dataclass(frozen=True)
class Factor:
    """One factor of the screening and its range (see the module docstring)."""

    name: str
    target: str
    distribution: str
    lo: float = math.nan
    hi: float = math.nan
    levels: tuple[Any, ...] = ()
    unit: str = ''
    source: str = ''

    def value(self, u: float) -> Any:
        """The factor's value at u in [0, 1] (SALib's unit sample)."""
        u = float(np.clip(u, 0.0, 1.0))
        if self.distribution == 'levels':
            n = len(self.levels)
            return self.levels[min(int(math.floor(u * n)), n - 1)]
        if self.distribution == 'log':
            return float(self.lo * (self.hi / self.lo) ** u)
        return float(self.lo + u * (self.hi - self.lo))

    def label(self) -> str:
        """`name (unit)` for an axis."""
        return f'{self.name} ({self.unit})' if self.unit else self.name

    def span(self) -> str:
        """The factor's range as text: `5-60 Pa`, `0.5-2 (log)`, `tuned/paper`."""
        if self.distribution == 'levels':
            return '/'.join(str(v) for v in self.levels)
        unit = f' {self.unit}' if self.unit and self.unit != '-' else ''
        return f'{self.lo:g}-{self.hi:g}{unit}' + (' (log)' if self.distribution == 'log' else '')


@dataclass(frozen=True)
class Screening:
    """A checked factor file (see the module docstring)."""

    name: str
    base_profile: str
    factors: tuple[Factor, ...]
    scenarios: tuple[str, ...] = ('nominal', 'parametric')
    laws: tuple[str, str] = ('iagsta', 'agsta')
    duration: float = 60.0
    seeds: int = 8
    seed_set: str = 'screening'
    trajectories: int = 10
    num_levels: int = 4
    design_seed: int = 7
    effect: str = 'hodges_lehmann_relative'
    paper_fraction: float = 0.5
    gains: str = 'tuned'  # the gain set of every point when no factor sets it
    where: str = '<screening>'
    base: Mapping[str, Any] = field(default_factory=dict)  # the base profile's fields

    @property
    def names(self) -> list[str]:
        return [f.name for f in self.factors]

    def factor(self, name: str) -> Factor:
        return next(f for f in self.factors if f.name == name)


def _number(x: Any) -> bool:
    return not isinstance(x, bool) and isinstance(x, (int, float)) and math.isfinite(x)


def _profile_base(name: str, where: str) -> dict[str, Any]:
    """The base profile's fields as a mapping (what profile_from_config reads)."""
    from auv_control.config.paths import load_config_file
    from auv_sim.plant.realism import profile_from_config
    cfg, path = load_config_file(name, 'profiles', 'plant profile')
    try:
        profile_from_config(cfg, where=str(path))
    except ConfigError as err:
        raise ConfigError(f'{where}: base_profile: {err}') from None
    return {k: v for k, v in dict(cfg).items() if k != 'source'}


def _factor(raw: Any, i: int, where: str, base: Mapping[str, Any]) -> Factor:
    from auv_sim.campaigns.campaign_file import PLANT_FIELDS
    from auv_sim.plant.realism import PlantProfile, profile_from_config
    key = f'{where}: factors[{i}]'
    if not isinstance(raw, Mapping):
        raise ConfigError(f'{key}: must be a mapping of {", ".join(sorted(FACTOR_KEYS))}')
    unknown = sorted(set(raw) - FACTOR_KEYS)
    if unknown:
        raise ConfigError(f'{key}: {unknown[0]}: unknown key (known: {", ".join(sorted(FACTOR_KEYS))})')
    name, target = raw.get('name'), raw.get('target')
    if not isinstance(name, str) or not name:
        raise ConfigError(f'{key}: name must be a non-empty string, got {name!r}')
    key = f'{where}: factor {name}'
    if target not in TARGETS:
        raise ConfigError(f'{key}: target must be one of {", ".join(TARGETS)}, got {target!r}')
    source = raw.get('source')
    if not isinstance(source, str) or not source.strip() or '\n' in source.strip():
        raise ConfigError(f'{key}: source must be one line saying where the range comes from, got {source!r}')
    dist = raw.get('distribution', 'levels' if 'levels' in raw else 'uniform')
    if dist not in DISTRIBUTIONS:
        raise ConfigError(f'{key}: distribution must be one of {", ".join(DISTRIBUTIONS)}, got {dist!r}')
    if ('levels' in raw) != (dist == 'levels') or ('range' in raw) == (dist == 'levels'):
        raise ConfigError(f'{key}: give range [lo, hi] with distribution uniform or log, or levels [...] alone')
    unit = raw.get('unit', '')
    if not isinstance(unit, str):
        raise ConfigError(f'{key}: unit must be a string, got {unit!r}')
    lo = hi = math.nan
    levels: tuple[Any, ...] = ()
    if dist == 'levels':
        lv = raw['levels']
        if not isinstance(lv, list) or len(lv) < 2 or len({repr(v) for v in lv}) != len(lv):
            raise ConfigError(f'{key}: levels must be a list of at least two distinct values, got {lv!r}')
        levels = tuple(lv)
        values: list[Any] = list(levels)
    else:
        r = raw['range']
        if not (isinstance(r, list) and len(r) == 2 and all(_number(x) for x in r) and r[0] < r[1]):
            raise ConfigError(f'{key}: range must be [lo, hi], finite numbers with lo < hi, got {r!r}')
        lo, hi = float(r[0]), float(r[1])
        if dist == 'log' and lo <= 0:
            raise ConfigError(f'{key}: a log range needs lo > 0, got {r!r}')
        values = [lo, hi]
    if target == 'profile':
        known = {f.name for f in fields(PlantProfile)} - {'name'}
        if name not in known:
            raise ConfigError(f'{key}: {name!r} is not a PlantProfile field (auv_sim.plant.realism; known: '
                              f'{", ".join(sorted(known))})')
        if isinstance(getattr(PlantProfile(), name), tuple):
            raise ConfigError(f'{key}: {name!r} is a tuple field of PlantProfile; a factor sets one number')
        for v in values:  # the profile itself says whether the range is one it can be
            try:
                profile_from_config({**base, 'name': 'screening', name: v}, where=f'{key} = {v!r}')
            except ConfigError as err:
                raise ConfigError(f'{err}') from None
    elif target == 'case':
        if name not in PLANT_FIELDS:
            raise ConfigError(f'{key}: {name!r} is not a case field (known: {", ".join(PLANT_FIELDS)})')
        if dist == 'levels' and not all(_number(v) for v in values):
            raise ConfigError(f'{key}: levels of a case field must be numbers, got {list(levels)!r}')
        if name != 'buoyancy_offset' and min(values) <= 0:
            raise ConfigError(f'{key}: {name} must be > 0, got {values!r}')
    else:
        bad = [v for v in values if v not in GAIN_SETS]
        if dist != 'levels' or bad:
            raise ConfigError(f'{key}: a gains factor has levels among {", ".join(GAIN_SETS)}, got {values!r}')
    return Factor(name, target, dist, lo, hi, levels, unit, source.strip())


def screening_from(cfg: Any, where: str = '<screening>') -> Screening:
    """Check a factor-file mapping; ConfigError naming the file and the key otherwise."""
    from auv_control.config.params import CONTROLLER_TYPES
    if not isinstance(cfg, Mapping):
        raise ConfigError(f'{where}: a factor file must be a mapping of {", ".join(sorted(KEYS))}')
    unknown = sorted(set(cfg) - KEYS)
    if unknown:
        raise ConfigError(f'{where}: {unknown[0]}: unknown key (known: {", ".join(sorted(KEYS))})')
    for k in ('name', 'base_profile', 'factors'):
        if k not in cfg:
            raise ConfigError(f'{where}: {k}: missing')
    if not isinstance(cfg['name'], str) or not cfg['name']:
        raise ConfigError(f'{where}: name: must be a non-empty string, got {cfg["name"]!r}')
    base = _profile_base(str(cfg['base_profile']), where)
    raw = cfg['factors']
    if not isinstance(raw, list) or len(raw) < 2:
        raise ConfigError(f'{where}: factors: must be a list of at least two factors, got {raw!r}')
    factors = tuple(_factor(f, i, where, base) for i, f in enumerate(raw))
    names = [f.name for f in factors]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ConfigError(f'{where}: factors: {dup[0]} appears twice')
    d = Screening(name=cfg['name'], base_profile=str(cfg['base_profile']), factors=factors, where=where,
                  base=base)
    vals: dict[str, Any] = {}
    for k, check, rule in (
            ('duration', lambda x: _number(x) and x > 0, 'a positive number of seconds'),
            ('seeds', lambda x: isinstance(x, int) and not isinstance(x, bool) and x >= 2, 'an integer >= 2'),
            ('trajectories', lambda x: isinstance(x, int) and not isinstance(x, bool) and x >= 2, 'an integer >= 2'),
            ('num_levels', lambda x: isinstance(x, int) and not isinstance(x, bool) and x >= 2 and x % 2 == 0,
             'an even integer >= 2'),
            ('design_seed', lambda x: isinstance(x, int) and not isinstance(x, bool) and x >= 0, 'an integer >= 0'),
            ('paper_fraction', lambda x: _number(x) and 0 < x <= 1, 'a number in (0, 1]'),
            ('effect', lambda x: x in EFFECTS, f'one of {", ".join(EFFECTS)}'),
            ('seed_set', lambda x: isinstance(x, str), 'a seed set name (config/experiment/seeds.yaml)'),
            ('gains', lambda x: x in GAIN_SETS, f'one of {", ".join(GAIN_SETS)}')):
        if k in cfg:
            if not check(cfg[k]):
                raise ConfigError(f'{where}: {k}: must be {rule}, got {cfg[k]!r}')
            vals[k] = cfg[k]
    if 'scenarios' in cfg:
        sc = cfg['scenarios']
        if not isinstance(sc, list) or not sc or not all(isinstance(s, str) for s in sc):
            raise ConfigError(f'{where}: scenarios: must be a list of scenario names, got {sc!r}')
        vals['scenarios'] = tuple(sc)
    if 'laws' in cfg:
        laws = cfg['laws']
        if not (isinstance(laws, list) and len(laws) == 2 and all(x in CONTROLLER_TYPES for x in laws)
                and laws[0] != laws[1]):
            raise ConfigError(f'{where}: laws: must be two controller types [compared, baseline], got {laws!r}')
        vals['laws'] = tuple(laws)
    from dataclasses import replace
    return replace(d, **vals)


def load_screening(path: str | Path = 'paper_gap', **overrides: Any) -> Screening:
    """Read and check a factor file (a path, or a name in config/screening); `overrides`
    replace checked values (trajectories, seeds, duration from the command line)."""
    from dataclasses import replace

    from auv_control.config.paths import load_config_file
    cfg, p = load_config_file(path, 'screening', 'factor file')
    s = screening_from(cfg, str(p))
    for k, v in overrides.items():
        if v is not None:
            ok = (_number(v) and v > 0) if k == 'duration' else (isinstance(v, int) and v >= 2)
            if not ok:
                raise ConfigError(f'{k} must be {"> 0" if k == "duration" else "an integer >= 2"}, got {v!r}')
            s = replace(s, **{k: v})
    return s


def morris_sample(s: Screening) -> np.ndarray:
    """SALib's Morris design in the unit cube: (trajectories (k + 1), k) points."""
    from SALib.sample import morris
    problem = {'num_vars': len(s.factors), 'names': s.names, 'bounds': [[0.0, 1.0]] * len(s.factors)}
    return np.asarray(morris.sample(problem, N=s.trajectories, num_levels=s.num_levels, seed=s.design_seed))


def point_values(s: Screening, x: Sequence[float]) -> dict[str, Any]:
    """factor name -> its value at the unit point x."""
    return {f.name: f.value(u) for f, u in zip(s.factors, x, strict=True)}


def gain_set(name: str, law: str) -> dict[str, Any]:
    """The flat controller parameters of gain set `name` for `law` that differ from the
    defaults (montecarlo.gains_from_params_file reads and checks the file)."""
    from auv_control.config.params import ControllerParams, params_to_flat
    from auv_control.config.paths import config_dir
    from auv_sim.experiment.montecarlo import gains_from_params_file
    flat = gains_from_params_file(config_dir() / 'params' / GAIN_SETS[name].format(law=law), law)
    flat.pop('controller_type', None)
    defaults = params_to_flat(ControllerParams(controller_type=law))
    return {k: v for k, v in flat.items() if k in defaults and defaults[k] != v}


def design(s: Screening) -> tuple[np.ndarray, list[dict[str, Any]]]:
    """The unit sample and the factor values of every design point."""
    X = morris_sample(s)
    return X, [point_values(s, x) for x in X]


def seeds_of(s: Screening) -> list[int]:
    """The first `s.seeds` seeds of the screening set, checked (auv_sim.experiment.seeds)."""
    from auv_sim.experiment.seeds import check_seeds, load_seed_sets
    sets = load_seed_sets()
    if s.seed_set not in sets.ranges:
        raise ConfigError(f'{s.where}: seed_set: no seed set {s.seed_set!r} in {sets.where}')
    pool = sets.seeds(s.seed_set)
    if s.seeds > len(pool):
        raise ConfigError(f'{s.seeds} seeds asked, the {s.seed_set} set has {len(pool)}')
    seeds = list(pool[:s.seeds])
    check_seeds(seeds, s.seed_set, sets, what='screening')
    return seeds


def campaign_config(s: Screening, points: Sequence[Mapping[str, Any]], seeds: Sequence[int]) -> dict[str, Any]:
    """The campaign of the screening: one variant per design point (its plant profile, case
    fields and gains per law), both laws, every scenario, the same seeds."""
    gains = {g: {law: gain_set(g, law) for law in s.laws} for g in GAIN_SETS}
    variants = []
    for vals in points:
        prof = {**s.base, 'name': s.name}
        v: dict[str, Any] = {}
        g = s.gains
        for f in s.factors:
            x = vals[f.name]
            if f.target == 'profile':
                prof[f.name] = x
            elif f.target == 'case':
                v[f.name] = float(x)
            else:
                g = str(x)
        v['plant_profile'] = prof
        v['gains'] = {law: dict(gains[g][law]) for law in s.laws}
        variants.append(v)
    return {'name': f'screening-{s.name}', 'duration': float(s.duration), 'scenarios': list(s.scenarios),
            'seeds': [int(x) for x in seeds], 'controllers': {law: {} for law in s.laws}, 'variants': variants}
