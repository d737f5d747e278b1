"""Campaign files (config/campaigns/*.yaml, format in docs/campaigns.md): checked at once, then
expanded into cases.

Every check runs before the first case: a malformed file fails with one line naming the file
and the key (`...: seeds[1]: must be a non-negative integer, got 'x'`). What only a case can
tell (a grid value that breaks a gain bound, a plant draw the core cannot run) is that case's
failed row instead (auv_sim.campaigns.campaign_task).

Plants are drawn one way: the plant of a seed is `auv_sim.plant.realism.draw_plant(scenario
vehicle, plant_profile, seed)`, the same for every controller. The older `perturbations`
block is refused with the plant_profile that replaces it.
"""
from __future__ import annotations

import hashlib
import itertools
import json
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from auv_control.config.params import AXES, CONTROLLER_TYPES, gain_field_names
from auv_control.config.paths import load_config_file
from auv_control.errors import ConfigError

KEYS = {'name', 'duration', 'scenarios', 'seeds', 'controllers', 'plant_profile', 'objective', 'variants'}
#: what a variant may set (docs/campaigns.md, Variants): its plant profile, the plant's trim
#: and scales (the case fields that auv_sim.campaigns.campaign_task applies) and gains per law
VARIANT_KEYS = ('plant_profile', 'buoyancy_offset', 'damping_scale', 'added_mass_scale', 'gains')
PLANT_FIELDS = ('buoyancy_offset', 'damping_scale', 'added_mass_scale')
OBJECTIVE_MODES = ('min', 'max')
METRICS = tuple(f'{m}_{axis}' for axis in ('z', 'psi') for m in ('rmse', 'ise', 'iae', 'int', 'chatter'))
TOP_PARAMS = ('wrench_limit',)  # flat controller names without an axis that a grid may sweep


def load_campaign(path: str | Path) -> dict[str, Any]:
    """Read and check a campaign file (a path, or a name in config/campaigns).

    Raises ConfigError (one line: file, key, rule, value) on the first problem found.
    """
    cfg, path = load_config_file(path, 'campaigns', 'campaign')
    check_campaign(cfg, str(path))
    return dict(cfg)


def check_campaign(cfg: Any, where: str = '<campaign>') -> None:
    """Check a campaign mapping; ConfigError naming the key otherwise."""
    def bad(key: str, rule: str, value: Any) -> ConfigError:
        return ConfigError(f'{where}: {key}: {rule}, got {value!r}')

    if not isinstance(cfg, Mapping):
        raise ConfigError(f'{where}: a campaign must be a mapping of the keys {sorted(KEYS)}')
    if 'perturbations' in cfg:
        raise ConfigError(f'{where}: perturbations: replaced by plant_profile (plants are drawn one way, '
                          'draw_plant(vehicle, profile, seed), one plant per seed), e.g. plant_profile: '
                          '{added_mass_band: 0.2, linear_damping_band: 0.2, quadratic_damping_band: 0.2, '
                          'buoyancy_range: [-2.0, 2.0]} or plant_profile: pool (docs/campaigns.md)')
    unknown = sorted(set(cfg) - KEYS)
    if unknown:
        raise ConfigError(f'{where}: {unknown[0]}: unknown key (known: {", ".join(sorted(KEYS))})')
    for key in ('scenarios', 'seeds', 'controllers'):
        if not cfg.get(key):
            raise ConfigError(f'{where}: {key}: missing or empty')
    if 'name' in cfg and not isinstance(cfg['name'], str):
        raise bad('name', 'must be a string', cfg['name'])
    if cfg.get('duration') is not None and not _positive(cfg['duration']):
        raise bad('duration', 'must be a positive number of seconds', cfg['duration'])
    if not isinstance(cfg['scenarios'], list):
        raise bad('scenarios', 'must be a list of scenario names or paths', cfg['scenarios'])
    for i, s in enumerate(cfg['scenarios']):
        if not isinstance(s, str):
            raise bad(f'scenarios[{i}]', 'must be a scenario name or path', s)
        _check_scenario(s, f'{where}: scenarios[{i}]')
    if not isinstance(cfg['seeds'], list):
        raise bad('seeds', 'must be a list of integers', cfg['seeds'])
    for i, s in enumerate(cfg['seeds']):
        if isinstance(s, bool) or not isinstance(s, int) or s < 0:
            raise bad(f'seeds[{i}]', 'must be a non-negative integer', s)
    ctrls = cfg['controllers']
    if not isinstance(ctrls, Mapping):
        raise bad('controllers', 'must map controller types to {grid: ...}', ctrls)
    for ctrl, spec in ctrls.items():
        key = f'controllers.{ctrl}'
        if ctrl not in CONTROLLER_TYPES:
            raise bad(key, f'unknown controller type (known: {", ".join(CONTROLLER_TYPES)})', ctrl)
        if spec is None:
            continue
        if not isinstance(spec, Mapping) or set(spec) - {'grid', 'points'} or len(spec) > 1:
            raise bad(key, 'must be {}, {grid: {flat.param: [values, ...]}} or {points: [{flat.param: value}, ...]}',
                      spec)
        grid = spec.get('grid') or {}
        if not isinstance(grid, Mapping):
            raise bad(f'{key}.grid', 'must map flat parameter names to lists of values', grid)
        for name, values in grid.items():
            _check_grid(name, values, f'{key}.grid.{name}', bad)
        if 'points' in spec:
            points = spec['points']
            if not isinstance(points, list) or not points:
                raise bad(f'{key}.points', 'must be a non-empty list of {flat.param: value} mappings', points)
            for i, point in enumerate(points):
                if not isinstance(point, Mapping):
                    raise bad(f'{key}.points[{i}]', 'must map flat parameter names to values', point)
                for name, value in point.items():
                    _check_grid(name, [value], f'{key}.points[{i}].{name}', bad)
    _check_profile(cfg.get('plant_profile'), where)
    _check_variants(cfg.get('variants'), where, bad)
    _check_objective(cfg.get('objective'), bad)


def _check_variants(variants: Any, where: str, bad) -> None:
    if variants is None:
        return
    if not isinstance(variants, list) or not variants:
        raise bad('variants', 'must be a non-empty list of {plant_profile, buoyancy_offset, damping_scale, '
                  'added_mass_scale, gains} mappings', variants)
    for i, v in enumerate(variants):
        key = f'variants[{i}]'
        if not isinstance(v, Mapping):
            raise bad(key, f'must be a mapping of {", ".join(VARIANT_KEYS)}', v)
        unknown = sorted(set(v) - set(VARIANT_KEYS))
        if unknown:
            raise bad(f'{key}.{unknown[0]}', f'unknown key (known: {", ".join(VARIANT_KEYS)})', unknown[0])
        if 'buoyancy_offset' in v and not _number(v['buoyancy_offset']):
            raise bad(f'{key}.buoyancy_offset', 'must be a finite number of N', v['buoyancy_offset'])
        for name in ('damping_scale', 'added_mass_scale'):
            if name in v and not (_number(v[name]) and v[name] > 0):
                raise bad(f'{key}.{name}', 'must be a positive number', v[name])
        if 'plant_profile' in v:
            _check_profile(v['plant_profile'], f'{where}: {key}')
        gains = v.get('gains') or {}
        if not isinstance(gains, Mapping):
            raise bad(f'{key}.gains', 'must map controller types to {flat.param: value}', gains)
        for ctrl, point in gains.items():
            if ctrl not in CONTROLLER_TYPES:
                raise bad(f'{key}.gains.{ctrl}', f'unknown controller type (known: {", ".join(CONTROLLER_TYPES)})',
                          ctrl)
            if not isinstance(point, Mapping):
                raise bad(f'{key}.gains.{ctrl}', 'must map flat parameter names to values', point)
            for name, value in point.items():
                _check_grid(name, [value], f'{key}.gains.{ctrl}.{name}', bad)


def _positive(x: Any) -> bool:
    return not isinstance(x, bool) and isinstance(x, (int, float)) and 0 < x < 1e6


def _number(x: Any) -> bool:
    return not isinstance(x, bool) and isinstance(x, (int, float)) and bool(np.isfinite(x))


def _check_scenario(name: str, where: str) -> None:
    from auv_sim.scenario import load_scenario
    try:
        load_scenario(name)
    except ConfigError as err:
        raise ConfigError(f'{where}: {err}') from None


def _check_grid(name: Any, values: Any, key: str, bad) -> None:
    if not isinstance(name, str):
        raise bad(key, 'must be a flat parameter name like z.omega', name)
    axis, _, field = name.partition('.')
    if name not in TOP_PARAMS and not (axis in AXES and field in gain_field_names()):
        raise bad(key, 'unknown controller parameter (axis.gain, e.g. z.omega, psi.k1_init)', name)
    if not isinstance(values, list) or not values:
        raise bad(key, 'must be a non-empty list of values', values)
    for i, v in enumerate(values):
        ok = (isinstance(v, list) and len(v) == 6 and all(_number(x) for x in v)) if name in TOP_PARAMS \
            else _number(v)
        if not ok:
            raise bad(f'{key}[{i}]', 'must be 6 finite numbers' if name in TOP_PARAMS else 'must be a finite number',
                      v)


def plant_profile(cfg: Mapping[str, Any]):
    """The campaign's PlantProfile: a name under config/profiles/ (`pool`), `ideal`, a path, or
    an inline mapping of PlantProfile fields (without the key: `ideal`; a campaign without it
    runs each scenario's own profile, see expand)."""
    from auv_sim.plant.realism import load_profile, profile_from_config
    spec = cfg.get('plant_profile', 'ideal')
    if isinstance(spec, Mapping):
        return profile_from_config({'name': 'inline', **spec}, where='plant_profile')
    return load_profile(spec)


def _check_profile(spec: Any, where: str) -> None:
    if spec is None:
        return
    if not isinstance(spec, (str, Mapping)):
        raise ConfigError(f'{where}: plant_profile: must be ideal, pool, a profile path or a mapping of profile '
                          f'fields, got {spec!r}')
    try:
        plant_profile({'plant_profile': spec})
    except ConfigError as err:
        raise ConfigError(f'{where}: plant_profile: {err}') from None


def _check_objective(obj: Any, bad) -> None:
    if obj is None:
        return
    if not isinstance(obj, Mapping) or set(obj) - {'metric', 'weights', 'mode'} or {'metric', 'weights'} <= set(obj):
        raise bad('objective', 'must be {metric: rmse_z, mode: min} or {weights: {metric: weight, ...}, mode: min}',
                  obj)
    if 'weights' in obj:
        w = obj['weights']
        if not isinstance(w, Mapping) or not w:
            raise bad('objective.weights', 'must map metric names to weights', w)
        for m, v in w.items():
            if m not in METRICS:
                raise bad(f'objective.weights.{m}', f'unknown metric (known: {", ".join(METRICS)})', m)
            if not _number(v):
                raise bad(f'objective.weights.{m}', 'must be a finite number', v)
    elif obj.get('metric', 'rmse_z') not in METRICS:
        raise bad('objective.metric', f'must be one of {", ".join(METRICS)}', obj.get('metric'))
    if obj.get('mode', 'min') not in OBJECTIVE_MODES:
        raise bad('objective.mode', 'must be min or max', obj.get('mode'))


def objective_value(row: Mapping[str, Any], obj: Mapping[str, Any]) -> float:
    """The objective of one row: its metric, or the weighted sum sum_m w_m row[m]."""
    if 'weights' in obj:
        return float(sum(float(w) * float(row[m]) for m, w in obj['weights'].items()))
    return float(row[obj.get('metric', 'rmse_z')])


def gain_points(spec: Mapping[str, Any] | None) -> list[dict[str, Any]]:
    """The gain points of one controller: its `points`, or the cartesian product of its grid
    ({} runs the defaults: one empty point)."""
    spec = spec or {}
    if 'points' in spec:
        return [dict(p) for p in spec['points']]
    grid = dict(spec.get('grid') or {})
    names = sorted(grid)
    return [dict(zip(names, point, strict=True)) for point in itertools.product(*(grid[n] for n in names))]


def expand(cfg: Mapping[str, Any]) -> list[dict[str, Any]]:
    """All cases: dicts of case (index), variant (index), scenario, controller, gains (flat
    params), seed and plant_profile (its name: the variant's, else the campaign's, else the
    scenario's own), and the variant's plant fields (PLANT_FIELDS) where it sets them; they
    depend only on the campaign mapping and the files it names. The plant of a case is drawn
    from its seed (auv_sim.campaigns.campaign_task), so every controller meets the same plants.
    Order: variant, scenario, controller, gain point, seed (without `variants`: one variant,
    the campaign itself)."""
    from auv_sim.scenario import load_scenario
    cases = []
    for iv, variant in enumerate(cfg.get('variants') or [{}]):
        # what the task loads (None: each scenario's own profile)
        profile_spec = variant.get('plant_profile', cfg.get('plant_profile'))
        plant = {k: float(variant[k]) for k in PLANT_FIELDS if k in variant}
        for scenario in cfg['scenarios']:
            profile = (load_scenario(scenario).plant_profile() if profile_spec is None
                       else plant_profile({'plant_profile': profile_spec})).name
            for ctrl, spec in cfg['controllers'].items():
                base = dict((variant.get('gains') or {}).get(ctrl) or {})
                for gains in gain_points(spec):
                    for seed in cfg['seeds']:
                        cases.append({'variant': iv, 'scenario': scenario, 'controller': ctrl,
                                      'gains': {**base, **gains}, 'seed': int(seed), 'plant_profile': profile,
                                      'profile_spec': profile_spec, **plant})
    for i, c in enumerate(cases):
        c['case'] = i
    return cases


def fingerprint(cfg: Mapping[str, Any]) -> str:
    """sha256 of what the rows depend on (every key but name and objective): an output
    directory resumes only the campaign that started it."""
    rows_cfg = {k: v for k, v in cfg.items() if k not in ('name', 'objective')}
    return hashlib.sha256(json.dumps(rows_cfg, sort_keys=True, default=str).encode()).hexdigest()
