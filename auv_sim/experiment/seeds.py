"""The experiment's seed sets (config/experiment/seeds.yaml): tuning training, tuning
held-out, evaluation and screening seeds, disjoint so that no seed that chose the gains
also judges them.

`load_seed_sets` reads and checks the file; `check_seeds` refuses seeds outside their set.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Mapping

from auv_control.config.paths import load_config_file
from auv_control.errors import ConfigError

__all__ = ['SET_NAMES', 'SeedSets', 'check_seeds', 'load_seed_sets']

SET_NAMES = ('tuning_train', 'tuning_held_out', 'evaluation', 'screening')


@dataclass(frozen=True)
class SeedSets:
    """Inclusive seed ranges per set name; `where` names the file they came from."""

    ranges: Mapping[str, tuple[int, int]]
    where: str = 'config/experiment/seeds.yaml'

    def seeds(self, name: str) -> range:
        lo, hi = self.ranges[name]
        return range(lo, hi + 1)

    def __contains__(self, item: tuple[str, int]) -> bool:
        name, seed = item
        lo, hi = self.ranges[name]
        return lo <= seed <= hi


def _range(where: str, name: str, value) -> tuple[int, int]:
    ok = (isinstance(value, (list, tuple)) and len(value) == 2
          and all(isinstance(v, int) and not isinstance(v, bool) for v in value) and 0 <= value[0] <= value[1])
    if not ok:
        raise ConfigError(f'{where}: {name} must be [first, last], integers with 0 <= first <= last, got {value!r}')
    return int(value[0]), int(value[1])


def seed_sets_from(data: Mapping, where: str) -> SeedSets:
    """SeedSets from a mapping of the file's form; ConfigError on a missing, unknown or
    malformed set, or on two sets that share a seed."""
    if not isinstance(data, Mapping):
        raise ConfigError(f'{where}: must be a mapping of set name -> [first, last]')
    unknown = sorted(set(data) - set(SET_NAMES))
    missing = [n for n in SET_NAMES if n not in data]
    if unknown or missing:
        raise ConfigError(f'{where}: sets must be exactly {", ".join(SET_NAMES)}'
                          f'{"; unknown: " + ", ".join(map(str, unknown)) if unknown else ""}'
                          f'{"; missing: " + ", ".join(missing) if missing else ""}')
    ranges = {n: _range(where, n, data[n]) for n in SET_NAMES}
    for i, a in enumerate(SET_NAMES):
        for b in SET_NAMES[i + 1:]:
            (alo, ahi), (blo, bhi) = ranges[a], ranges[b]
            if alo <= bhi and blo <= ahi:
                raise ConfigError(f'{where}: sets {a} {list(ranges[a])} and {b} {list(ranges[b])} share seeds '
                                  f'{max(alo, blo)}-{min(ahi, bhi)}')
    return SeedSets(ranges, where)


def load_seed_sets(path: str | Path | None = None) -> SeedSets:
    """The seed sets of config/experiment/seeds.yaml (or `path`), checked."""
    data, p = load_config_file(path or 'seeds', 'experiment', 'seed sets')
    return seed_sets_from(data, str(p))


def check_seeds(seeds: Iterable[int], name: str, sets: SeedSets | None = None, what: str = '') -> None:
    """ConfigError unless every seed lies in set `name` (and so in no other set)."""
    sets = sets or load_seed_sets()
    if name not in sets.ranges:
        raise ConfigError(f'no seed set {name!r}: choose from {", ".join(SET_NAMES)}')
    bad = sorted({int(s) for s in seeds if (name, int(s)) not in sets})
    if bad:
        lo, hi = sets.ranges[name]
        shown = ', '.join(map(str, bad[:8])) + (' ...' if len(bad) > 8 else '')
        others = sorted({n for s in bad for n in SET_NAMES if n != name and (n, s) in sets})
        raise ConfigError(f'{what + ": " if what else ""}seeds {shown} are outside the {name} set [{lo}, {hi}] '
                          f'of {sets.where}' + (f' (they belong to {", ".join(others)})' if others else ''))
