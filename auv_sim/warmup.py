"""Compile and cache the numba kernels of the lab and the controller once
(``python -m auv_sim.warmup [--batch] [--suite]``).

``cache=True`` keeps compiled kernels next to their sources, so only the first process after
a fresh checkout (or a kernel edit) pays the compile time. ``./dev`` and the test session run
this first, so node processes started in parallel by tests and the paper job load cached
kernels instead of compiling them concurrently at start-up (a node compiling for 10-30 s
misses the discovery deadlines of the tests).

Passes: the headless loop over every scenario and controller; every public core function on
node-like inputs (the controller's, `auv_control.runtime.warmup.warm_api`, and the plant's); with
``--batch`` the batch core (16 lanes per tile; ``--batch-core --lanes W ...``: the tile
widths W); and, with ``--suite`` (``./dev setup``), one short composed suite run per scenario
over DDS (a private domain, localhost only), which takes the nodes' own code paths with their
own argument types: a check more than a pass, since the node path covers every node (after it,
a recorded run of every scenario on either plant profile compiles nothing; docs/performance.md).
The batch core, the longest compile, runs in a second process beside the other passes (the
machine's second core), which then start with allocation: the batch core loads that from the
cache (`warm_allocation`). A stamp (a hash of the sources of both packages, Python and numba
versions) next to the cache skips the whole warm-up when nothing changed since the last one,
and the parts an earlier run did (``./dev`` runs the node path and the batch core beside the
rest of a first install, which they do not need, and beside the static checks).

It prints what it does: one line at the start, then one line per kernel group with the
number of kernels compiled and their compile seconds (`auv_control.runtime.jit.compile_log`), so that
a first `./dev test` is never minutes of silence.
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from auv_control.runtime import warmup as vehicle_warmup
from auv_control.runtime.warmup import ROOT, Phase, Stamp, announce, report
from auv_sim.batch.cache import COMPILING_ENV, compile_lock

PACKAGES = ('auv_sim', 'auv_control')

def warm(batch_beside: bool = False) -> float:
    """Run every kernel path once on tiny inputs (all scenarios, controllers and estimators);
    returns the wall seconds taken. With a batch core process beside this one, allocation first
    (`warm_allocation`)."""
    t0 = time.monotonic()
    if batch_beside:
        with Phase('allocation, first: the batch core process loads it from the cache'):
            warm_allocation()
    with Phase('node path (closed loop over every scenario, controller and estimator)'):
        warm_closed_loop()
    return time.monotonic() - t0


def warm_allocation() -> None:
    """Both allocation paths. The batch core calls the bounded path with the node's argument
    types and reaches it about a third into its compile, by when this process has put it in the
    cache; compiled in both processes, it was a fifth of the batch core process's time."""
    from auv_control.allocation.allocator import Allocator
    from auv_control.model.vehicle import load_vehicle
    th = load_vehicle('leonard').thrusters
    Allocator(th.positions, th.directions, th.f_min, th.f_max).allocate(np.full(6, 1e3))


def warm_closed_loop() -> None:
    """The nodes' step functions over every scenario's vehicle, controller and estimator: the
    controller step (`auv_control.control.step`), allocation (both paths), the plant and sensors, the
    disturbance node's wrench and current, the simulator's plant period
    (`auv_sim.plant.plant.plant_period`; the headless loop `simulate` is the batch core: `warm_batch`)."""
    from auv_control.allocation.allocator import Allocator
    from auv_control.config.params import CONTROLLER_TYPES, EstimatorParams, params_from_flat
    from auv_control.control.law import GainTable
    from auv_control.control.law import initial_state as law_initial_state
    from auv_control.control.step import EstimatorState, Sample, controller_step
    from auv_control.estimation.estimator import depth_from_pressure
    from auv_control.model.vehicle import load_vehicle
    from auv_sim.plant.plant import initial_state, plant_dynamics, plant_period, plant_step, specific_force
    from auv_sim.plant.sensors import NoiseStream, SensorNoise, imu_reading, pressure_reading
    from auv_sim.scenario import load_scenario
    noise, rng = SensorNoise(), NoiseStream(0)
    for name in ('nominal', 'pushes', 'current', 'parametric', 'thruster_failure'):
        sc = load_scenario(name)
        v = load_vehicle(sc.vehicle)
        th = v.thrusters
        alloc = Allocator(th.positions, th.directions, th.f_min, th.f_max)
        ref = sc.reference().sample(0.0)
        x = initial_state(np.array(sc.initial_eta, dtype=float))
        for ctype in CONTROLLER_TYPES:
            params = params_from_flat({**sc.controller, 'controller_type': ctype})
            table, st = GainTable(params), law_initial_state(params)
            for rate in ('observer', 'levant') if name == 'nominal' else ('observer',):
                est = EstimatorState()
                for _ in range(3):
                    imu = imu_reading(x, specific_force(v, x, plant_dynamics(0.0, x, v, np.zeros(6))), noise, rng)
                    depth = depth_from_pressure(pressure_reading(x[2], v.rho, v.gravity, noise.pressure, rng),
                                                v.rho, v.gravity)
                    step = controller_step(table, v, EstimatorParams(depth_rate=rate), est, st, ref,
                                           Sample(depth, imu.orientation, imu.angular_velocity,
                                                  imu.linear_acceleration), 0.01)
                    est, st = step.estimator, step.state
                    res = alloc.allocate(step.tau, failed=list(sc.failed_thrusters))
                    x = plant_step(x, v, alloc.B @ res.thrust, 0.005)
        alloc.allocate(np.full(6, 1e3))  # bounded path
        _warm_hardware(th, x, rng)
        _warm_disturbance(sc)
        plant_period(x, np.zeros(th.n), v, alloc.B, th, np.zeros(th.n, dtype=bool), np.ones(th.n), np.zeros(6),
                     np.zeros(3), 0.01, 2)  # the simulator's plant period


def _warm_hardware(th, x, rng) -> None:
    """The simulator's plant-profile stages (`auv_sim.plant.hardware`, one record type for every profile)."""
    from auv_sim.plant.hardware import Hardware
    from auv_sim.plant.realism import load_profile
    from auv_sim.plant.sensors import SensorNoise, imu_reading
    hw = Hardware(load_profile('pool'), 0.01, th)
    for k in range(3):
        hw.thrust_targets(np.zeros(th.n), k)
        hw.readings(101325.0, imu_reading(x, np.zeros(3), SensorNoise(), rng), rng, k)


def _warm_disturbance(sc) -> None:
    """The disturbance node's path (`auv_sim.nodes.disturbance`): the scenario's wrench at a pose, a step of
    its current."""
    from auv_control.model.kinematics import rotation_from_quat
    schedule = sc.disturbance()
    schedule.wrench(0.0, rotation_from_quat(np.array([1.0, 0.0, 0.0, 0.0])), 0.0)
    current = schedule.current_run()
    if current is not None:
        current.advance(0.01)


def warm_batch(widths: tuple[int, ...] | None = None) -> None:
    """The batch core at each tile width in `widths` (default TILE only), set explicitly: the
    width a batch would choose depends on what is compiled already (`auv_sim.batch.core._width`).
    The one-lane core (batches of fewer than `auv_sim.batch.core.NARROW_BELOW` vehicles) is a
    second compile of the core, 0.7-0.9x the first (docs/performance.md): a process compiles
    it when its first batch is a small one (`ensure_cached`), or ``--batch-core --lanes 1``
    here; the 16-lane core serves every batch meanwhile."""
    from auv_control.config.params import CONTROLLER_TYPES, params_from_flat
    from auv_control.model.vehicle import load_vehicle
    from auv_sim.batch.core import TILE, BatchCase, simulate_batch
    from auv_sim.batch.loop import LoopConfig
    from auv_sim.scenario import load_scenario
    sc = load_scenario('nominal')
    v = load_vehicle(sc.vehicle)
    cases = [BatchCase(model=v, plant=v, params=params_from_flat({'controller_type': c}), seed=i,
                       disturbance=sc.disturbance()) for i, c in enumerate(CONTROLLER_TYPES)]
    for width in widths or (TILE,):
        with Phase(f'batch core, {width} lane{"s" if width > 1 else ""} per tile'):
            simulate_batch(cases, sc.reference(), LoopConfig(duration=0.05), lanes=width)


def warm_api() -> None:
    """The controller's public core functions, then the plant's, on the argument types the nodes pass."""
    vehicle_warmup.warm_api()
    from auv_control.allocation.allocator import Allocator
    from auv_control.estimation.estimator import depth_from_pressure
    from auv_control.model import kinematics as k
    from auv_control.model.vehicle import load_vehicle
    from auv_sim.plant.plant import initial_state, plant_dynamics, plant_step, specific_force
    from auv_sim.plant.sensors import SensorNoise, imu_reading, pressure_reading
    from auv_sim.plant.thrusters import thrust_wrench, thruster_step
    eta = np.array([0.1, -0.2, 0.5, 0.05, -0.03, 0.7])
    nu = np.array([0.1, 0.0, 0.05, 0.01, 0.02, 0.03])
    rng = np.random.default_rng(0)
    for name in ('leonard', 'bluerov2_heavy'):
        v = load_vehicle(name)
        x = initial_state(eta, nu)
        plant_step(x, v, np.zeros(6), 0.005), plant_step(x, v, np.zeros(6), 0.005, np.array([0.1, 0.0, 0.0]))
        f = specific_force(v, x, plant_dynamics(0.0, x, v, np.zeros(6)))
        imu_reading(x, f, SensorNoise(), rng)
        p = pressure_reading(0.5, v.rho, v.gravity, 20.0, rng)
        depth_from_pressure(p, v.rho, v.gravity)
        th = v.thrusters
        u = thruster_step(np.zeros(th.n), np.ones(th.n), th, 0.005, np.zeros(th.n, dtype=bool))
        thrust_wrench(Allocator(th.positions, th.directions, th.f_min, th.f_max).B, u)
        k.quat_from_euler(0.1, 0.2, 0.3)


SUITE_RUNS = (('nominal', 'iagsta'), ('pushes', 'agsta'), ('current', 'gsta'), ('parametric', 'pid'),
              ('thruster_failure', 'iagsta'))
#: the ROS domain of the warm-up's suite runs (``--suite``; a caller may pass one it claimed)
SUITE_DOMAIN = int(os.environ.get('AUV_WARMUP_DOMAIN', '29'))


def warm_suite() -> None:
    """One short composed, recorded suite run per scenario (the nodes' own code paths)."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(SUITE_DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    with tempfile.TemporaryDirectory(prefix='auv_warmup_') as tmp:
        for scenario, controller in SUITE_RUNS:
            cmd = [sys.executable, '-m', 'auv_sim.cli.bringup', '--compose', '--scenario', scenario,
                   '--controller', controller, '--duration', '0.3', '--record', f'{tmp}/{scenario}']
            res = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
            if res.returncode != 0:
                print(f'warmup: suite run {scenario}/{controller} exited {res.returncode}: '
                      f'{res.stderr.strip().splitlines()[-1:]}', file=sys.stderr)


def start_batch_core() -> subprocess.Popen:
    """`warm_batch` in a process of its own (``--batch-core``), compiling beside this one."""
    return subprocess.Popen([sys.executable, '-m', 'auv_sim.warmup', '--batch-core'])


def main() -> int:
    if '--batch-core' in sys.argv:  # the second process of `start_batch_core`, or of `ensure_cached`
        from auv_sim.batch.kernels import run_chunk_k
        with compile_lock(run_chunk_k):  # a process that needs the core meanwhile waits, then loads it
            os.environ[COMPILING_ENV] = '1'  # compiles the batch core here (auv_sim.batch.cache)
            announce(ROOT, quiet=True)
            lanes = sys.argv[sys.argv.index('--lanes') + 1:] if '--lanes' in sys.argv else []
            warm_batch(tuple(int(w) for w in lanes) or None)
        return 0
    suite = '--suite' in sys.argv
    batch = '--batch' in sys.argv
    parts = {'batch'} if batch else set()
    parts |= {'suite'} if suite else set()
    stamp = Stamp(ROOT / 'auv_sim', PACKAGES)
    force = '--force' in sys.argv
    if stamp.covers(parts) and not force:
        return 0  # this cache holds every kernel already
    done = set() if force or stamp.done is None else stamp.done | {'node'}  # a part of an earlier run is kept
    t0 = announce(ROOT)
    core = start_batch_core() if batch and 'batch' not in done else None
    if 'node' not in done:
        warm(batch_beside=core is not None)
        with Phase('public core functions on node argument types'):
            warm_api()
    if suite and 'suite' not in done:
        with Phase('one short composed suite run per scenario over DDS'):
            warm_suite()
    if core is not None and core.wait() != 0:
        print(f'warmup: the batch core process exited {core.returncode}', file=sys.stderr)
        return 1
    stamp.write(parts)
    report(t0)
    return 0


if __name__ == '__main__':
    sys.exit(main())
