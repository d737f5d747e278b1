"""Runs under the `ideal` plant profile are bit for bit those of before the profile was wired
into the plant (commit 73a9ae1): sha256 of every logged array of a batch over every scenario,
recorded by `python test/auv_sim/batch/test_ideal_unchanged.py OUT.json` on that commit's tree.

Bits depend on the CPU's instruction set (FMA contraction, vector width is neutral), so the
digests are compared on a CPU with the recorded features; on every CPU the final plant states
(`final_x`, recorded beside them on the same CPU, equal bit for bit to 73a9ae1's there) must
agree to 1e-9.

`current` was re-recorded (same script, `rerecorded` in the data file) when the batch core came
to hold the disturbances over the control period as the node suite does (docs/realism.md), and
`thruster_failure` when the batch core's helpers came to be inlined by LLVM instead of numba
(`auv_control.runtime.jit.JIT_CALLED`; final states 2e-16 apart, `auv_sim.batch.cache`); the other
scenarios are still 73a9ae1's (the pushes come after these 3 s, the parametric change at t = 0
acts from the first plant period on either way). The GSTA integral's series, recorded under the
key `lam`, is keyed `lambda_` as the log now names it: the same digests."""
from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parents[2] / 'data' / 'ideal_digests.json'
SCENARIOS = ('nominal', 'current', 'pushes', 'parametric', 'thruster_failure')
CONTROLLERS = ('iagsta', 'agsta', 'gsta', 'pid')


def cpu_features() -> str:
    import llvmlite.binding as llvm
    return llvm.get_host_cpu_features().flatten()


def digests(final_x: dict[str, list] | None = None) -> dict[str, str]:
    """sha256 per scenario and logged series of a 3 s batch (4 controllers, own seeds and plants);
    `final_x` receives the final plant states per scenario."""
    from auv_control.config.params import params_from_flat
    from auv_control.model.vehicle import load_vehicle
    from auv_sim.batch.core import BatchCase, simulate_batch
    from auv_sim.batch.loop import LoopConfig
    from auv_sim.scenario import load_scenario
    out = {}
    for name in SCENARIOS:
        sc = load_scenario(name)
        v = load_vehicle(sc.vehicle)
        cfg = LoopConfig(duration=3.0, seed=sc.seed, initial_eta=tuple(sc.initial_eta),
                         failed_thrusters=sc.failed_thrusters)
        cases = [BatchCase(model=v, plant=v.with_changes(buoyancy_offset=0.5 * i) if i else None,
                           params=params_from_flat({**sc.controller, 'controller_type': ct}), seed=sc.seed + i,
                           disturbance=sc.disturbance()) for i, ct in enumerate(CONTROLLERS)]
        res = simulate_batch(cases, sc.reference(), cfg, chunk=97)
        for key in sorted(res.logs):
            out[f'{name}/{key}'] = hashlib.sha256(np.ascontiguousarray(res.logs[key]).tobytes()).hexdigest()
        out[f'{name}/x'] = hashlib.sha256(np.ascontiguousarray(res.x).tobytes()).hexdigest()
        if final_x is not None:
            final_x[name] = np.asarray(res.x).tolist()
    return out


def test_ideal_runs_are_bit_identical_to_before_the_profile():
    rec = json.loads(DATA.read_text())
    final_x: dict[str, list] = {}
    got = digests(final_x)
    assert sorted(got) == sorted(rec['digests'])
    for name in SCENARIOS:
        np.testing.assert_allclose(final_x[name], rec['final_x'][name], rtol=1e-9, atol=1e-12, err_msg=name)
    if rec['cpu_features'] == cpu_features():  # the recorded instruction set: bit for bit
        changed = [k for k in got if got[k] != rec['digests'][k]]
        assert not changed, f'ideal runs changed: {changed}'


if __name__ == '__main__':
    DATA.parent.mkdir(exist_ok=True)
    fx: dict[str, list] = {}
    d = digests(fx)
    Path(sys.argv[1]).write_text(json.dumps({'commit': sys.argv[2] if len(sys.argv) > 2 else '',
                                             'cpu_features': cpu_features(), 'digests': d, 'final_x': fx},
                                            indent=1) + '\n')
