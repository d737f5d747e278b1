"""Tuning boxes that do not decide the result (docs/tuning.md, "Box edges"): where each tuned
gain lies in its search box (`position`, `box_positions`: u in [0, 1] in log units, flagged
within EDGE of an edge), what a gain on an edge means (`meaning`), and `tune_widening`:
widen a box whose winner sits on its edge and tune again (up to a declared number of rounds,
each law with the same budget), until every winner is interior or pinned at a bound of the
schema (`auv_sim.experiment.tuning.gain_bounds`).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping

from auv_control.errors import ConfigError
from auv_sim.experiment.tuning import SEARCH_SPACES, Knob, LawResult, TuneSpec, gain_bounds, knobs_of, tune_all

__all__ = ['EDGE', 'MEANINGS', 'WIDEN_FACTOR', 'ZERO_FLOOR', 'Position', 'Widening', 'box_positions', 'meaning',
           'position', 'range_of', 'tune_widening', 'widened_boxes']

#: A winner within EDGE (log units of its box, u in [0, 1]) of an edge is flagged: the box, not
#: the objective, may have chosen it. 0.1: the last local round steps with std 0.075 of the box
#: (Budget.radius / 2), so closer than that to an edge a fair share of its steps was clipped.
EDGE = 0.1


#: A flagged edge of a box moves out by this factor per widening round (lo / F or hi * F, one
#: decade in log space), clipped at the schema's bound (`gain_bounds`).
WIDEN_FACTOR = 10.0


#: Where a schema bound is 0 (a log box cannot reach it), the widening ends at the declared
#: box's bottom / ZERO_FLOOR: three decades below, the gain is as good as off over a 60 s case
#: (AGSTA's k1 moves by omega sqrt(varsigma / 2) t <= 1e-4 x 0.5 x 60 = 0.003 at omega 1e-4).
ZERO_FLOOR = 1e3


def range_of(law: str, name: str) -> tuple[float, float]:
    """How far a widened box of the law's gain `name` may reach: `gain_bounds`, a bound of 0
    replaced by the declared box's bottom (SEARCH_SPACES) / ZERO_FLOOR."""
    lo, hi = gain_bounds(name)
    declared = {k.name: k for k in SEARCH_SPACES[law]}[name]
    return (lo if lo > 0 else declared.lo / ZERO_FLOOR), hi


@dataclass(frozen=True)
class Position:
    """Where a winner lies in its box: u in [0, 1] in log units, the box, the schema's range
    (`gain_bounds`, with the floor of a widening where the schema allows 0), the flagged edge
    ('low', 'high' or None) and whether that edge already is the end of the range (pinned)."""

    value: float
    u: float
    box: tuple[float, float]
    bounds: tuple[float, float]
    edge: str | None
    pinned: bool

    def text(self) -> str:
        flag = f', {"pinned at the schema bound" if self.pinned else "on the edge"} ({self.edge})' if self.edge else ''
        return (f'u {self.u:.3f} in [{self.box[0]:g}, {self.box[1]:g}] '
                f'(schema [{self.bounds[0]:g}, {self.bounds[1]:g}]){flag}')


def position(law: str, knob: Knob, value: float, edge: float = EDGE) -> Position:
    """The law's winner `value` of knob in its box; flagged when u < edge or u > 1 - edge."""
    u = knob.unit(value)
    lo, hi = range_of(law, knob.name)
    side = 'low' if u < edge else 'high' if u > 1 - edge else None
    pinned = (side == 'low' and knob.lo <= lo) or (side == 'high' and knob.hi >= hi)
    return Position(value=float(value), u=float(u), box=(knob.lo, knob.hi), bounds=(lo, hi), edge=side,
                    pinned=pinned)


def box_positions(results: Mapping[str, LawResult], spec: TuneSpec,
                  edge: float = EDGE) -> dict[str, dict[str, Position]]:
    """law -> flat gain -> Position of the winner in spec's boxes."""
    return {law: {k.name: position(law, k, r.best[k.name], edge) for k in knobs_of(spec, law)}
            for law, r in results.items()}


def widened_boxes(spec: TuneSpec, positions: Mapping[str, Mapping[str, Position]],
                  factor: float = WIDEN_FACTOR) -> dict[str, dict[str, tuple[float, float]]]:
    """Every law's boxes of spec, each flagged and unpinned edge moved out by `factor` in log
    space (lo / factor, hi * factor, 4 significant digits), clipped at the gain's range
    (`Position.bounds`); interior and pinned gains keep their box."""
    if not factor > 1:
        raise ConfigError(f'widening factor must be > 1, got {factor!r}')
    out: dict[str, dict[str, tuple[float, float]]] = {}
    for law in spec.laws:
        out[law] = {}
        for k in knobs_of(spec, law):
            p = positions.get(law, {}).get(k.name)
            lo, hi = k.lo, k.hi
            if p is not None and p.edge == 'low' and not p.pinned:
                lo = max(float(f'{k.lo / factor:.4g}'), p.bounds[0])
            if p is not None and p.edge == 'high' and not p.pinned:
                hi = min(float(f'{k.hi * factor:.4g}'), p.bounds[1])
            out[law][k.name] = (lo, hi)
    return out


#: What a winner pinned at the end of the schema's range says about the law (gain, side);
#: laws: the ones it applies to (None: all).
MEANINGS: tuple[tuple[tuple[str, ...] | None, str, str, str], ...] = (
    (('agsta', 'iagsta'), 'omega', 'low', 'omega -> 0 switches the adaptation off [P eqs. 13, 43]: k1 stays at '
     'k1_init, so the law is a GSTA with a fixed k1 = k1_init; the objective prefers no adaptation on this axis'),
    (('agsta', 'iagsta'), 'omega', 'high', 'the fastest adaptation the schema allows: k1 jumps as soon as '
     '|sigma| leaves the boundary mu'),
    (('agsta', 'iagsta'), 'mu', 'low', 'mu -> 0: k1 grows whenever sigma is not exactly 0 [P eqs. 13, 43], '
     'so almost always'),
    (('agsta',), 'mu', 'high', 'a boundary wider than |sigma| ever gets: k1 never grows [P eq. 43], the '
     'adaptation is off'),
    (('iagsta',), 'mu', 'high', 'a boundary wider than |sigma| ever gets: k1 always falls to k_min [P eq. 13]'),
    (('gsta',), 'beta', 'low', 'beta -> 0 leaves k2 = 2 eps k1 + 4 eps^2 alone [P eq. 14]: the lower limit of '
     'the k2 that eq. 14 allows for this k1 and eps'),
    (('gsta',), 'beta', 'high', 'k2 is set by beta alone [P eq. 14], the integral term dominates'),
    (None, 'k1_init', 'low', 'k1 at k_min: the gain cannot be lower without changing the clamps'),
    (None, 'k1_init', 'high', 'k1 at k_max: the gain cannot be higher without changing the clamps'),
    (None, 'mu1', 'low', 'mu1 -> 0 switches the square-root (discontinuous) term off [P eq. 12]: a linear law'),
    (None, 'mu2', 'low', 'mu2 -> 0 switches the linear term off [P eq. 12]: a pure super-twisting law'),
    (None, 'ki', 'low', 'ki -> 0: a PD law without integral action'),
    (None, 'kd', 'low', 'kd -> 0: a PI law without derivative action'),
    (None, 'kp', 'low', 'kp -> 0: no proportional action'),
)


def meaning(law: str, name: str, side: str) -> str:
    """What a winner of law pinned at the `side` end of gain `name`'s range means."""
    gain = name.split('.')[-1]
    for laws, g, s, text in MEANINGS:
        if g == gain and s == side and (laws is None or law in laws):
            return text
    return f'the objective wants {gain} {"lower" if side == "low" else "higher"} than the schema allows'


@dataclass
class Widening:
    """A tune with its box widening: the final results, the spec with the boxes they used, and
    per round the positions and the boxes that changed (law -> gain -> (old, new))."""

    results: dict[str, LawResult]
    spec: TuneSpec
    positions: dict[str, dict[str, Position]]
    rounds: list[dict[str, dict[str, tuple[tuple[float, float], tuple[float, float]]]]]
    edge: float = EDGE
    factor: float = WIDEN_FACTOR
    #: the positions after each tune, the first tune's first (the last is `positions`)
    history: list[dict[str, dict[str, Position]]] = field(default_factory=list)

    def flagged(self) -> dict[str, dict[str, Position]]:
        return {law: {g: p for g, p in ps.items() if p.edge} for law, ps in self.positions.items()
                if any(p.edge for p in ps.values())}


def tune_widening(out_dir: str | Path, spec: TuneSpec | None = None, widen_rounds: int = 0,
                  factor: float = WIDEN_FACTOR, edge: float = EDGE, **run: Any) -> Widening:
    """tune_all, then up to widen_rounds times: widen each flagged box edge (`widened_boxes`)
    and tune again the laws whose boxes changed, each with the whole budget of spec (the
    others would draw the same candidates and scores again, so their result carries over);
    end when every winner is interior or pinned. Round k's campaigns go under
    out_dir/widen<k>/. The final result of a law is its last tune, in the boxes recorded in
    Widening.spec (spec_dict(...)['boxes']). run: tune_all's workers, backend, ..."""
    if isinstance(widen_rounds, bool) or not isinstance(widen_rounds, int) or widen_rounds < 0:
        raise ConfigError(f'widen rounds must be an integer >= 0, got {widen_rounds!r}')
    if not 0 < edge < 0.5:
        raise ConfigError(f'edge must be in (0, 0.5), got {edge!r}')
    spec = spec or TuneSpec()
    out = Path(out_dir)
    results = tune_all(out, spec, **run)
    pos = box_positions(results, spec, edge)
    history = [pos]
    rounds: list[dict[str, dict[str, tuple[tuple[float, float], tuple[float, float]]]]] = []
    for k in range(1, widen_rounds + 1):
        boxes = widened_boxes(spec, pos, factor)
        changed: dict[str, dict[str, tuple[tuple[float, float], tuple[float, float]]]] = {}
        for law in spec.laws:
            for kn in knobs_of(spec, law):
                if boxes[law][kn.name] != (kn.lo, kn.hi):
                    changed.setdefault(law, {})[kn.name] = ((kn.lo, kn.hi), boxes[law][kn.name])
        if not changed:
            break
        rounds.append(changed)
        spec = replace(spec, boxes=boxes)
        again = tune_all(out / f'widen{k}', replace(spec, laws=tuple(changed)), **run)
        results = {law: again.get(law, results[law]) for law in spec.laws}
        pos = box_positions(results, spec, edge)
        history.append(pos)
    return Widening(results=results, spec=spec, positions=pos, rounds=rounds, edge=edge, factor=factor,
                    history=history)
