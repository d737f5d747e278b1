"""Compile and cache the controller's numba kernels once (``python -m auv_control.runtime.warmup``).

What a vehicle runs: the public core functions of the controller (kinematics, the model
M, C, D, g, the control laws, estimation and allocation) on the argument types its nodes
pass. ``cache=True`` keeps compiled kernels next to their sources, so only the first
process after an install (or a kernel edit) pays the compile time. The lab's warm-up,
``python -m auv_sim.warmup [--batch] [--suite]``, runs this one and adds the plant, the
headless loop, the batch core and composed suite runs.

It prints one line at the start, then one line per kernel group with the number of kernels
compiled and their compile seconds (`auv_control.runtime.jit.compile_log`). A stamp (a hash of the
package sources, Python and numba versions) next to the cache skips the warm-up when nothing
changed since the last one.
"""
from __future__ import annotations

import hashlib
import os
import sys
import time
from collections import defaultdict
from pathlib import Path

import numba
import numpy as np

from auv_control.runtime.jit import compile_log  # numba's set-up only: compiles nothing

# kernel groups of the report, by the kernel's module, then (where a module holds several) by a
# fragment of its name: the first row that matches
GROUPS = (('batch core', 'auv_sim.batch.kernels', ('',)),
          ('controller step (estimation, then the law)', 'auv_control.control.step_kernels', ('',)),
          ('estimation', 'auv_control.estimation.estimator_kernels', ('',)),
          ('control law', 'auv_control.control.law_kernels', ('',)),
          ('allocation', 'auv_control.allocation.allocator_kernels', ('',)),
          ('kinematics', 'auv_control.model.kinematics_kernels', ('',)),
          ('model (M, C, D, g)', 'auv_control.model.dynamics_kernels', ('',)),
          ('sensors', 'auv_sim.plant.kernels',
           ('imu', 'normal', 'ndtri', 'stream_key', 'mix64', 'uniform', 'pressure')),
          ('disturbance', 'auv_sim.plant.kernels', ('push', 'wave', 'ou_step', 'gauss_markov')),
          ('thrusters', 'auv_sim.plant.kernels', ('thrust', 'lag')),
          ('plant', 'auv_sim.plant.kernels', ('',)),
          ('plant period (thruster lag, B u + d, RK4 substeps)', 'auv_sim.plant.period_kernels', ('',)),
          ('plant profile (sensor and thruster chains)', 'auv_sim.plant.realism_kernels', ('',)),
          ('elementary functions', 'auv_control.model.vecmath', ('',)),
          ('lane views', 'auv_control.runtime.lanes', ('',)))
ROOT = Path(__file__).resolve().parents[2]  # the directory holding the packages


def kernel_group(name: str) -> str:
    """The report group of a compiled kernel (qualified name ``module.function``); 'other' for
    a kernel of no listed module."""
    module, short = name.rsplit('.', 1)
    return next((g for g, mod, frags in GROUPS if mod == module and any(f in short for f in frags)), 'other')


class Phase:
    """Context manager: wall seconds of one warm-up phase, then one line per kernel group it
    compiled: the kernels and their own compile seconds (`CompileReporter.own`: a kernel that
    the batch core compiles on its way counts in its own group, not in the batch core's)."""

    def __init__(self, title: str) -> None:
        self.title = title

    def __enter__(self) -> None:
        self.t0 = time.monotonic()
        self.n0 = len(compile_log.own)
        print(f'warmup: {self.title} ...', file=sys.stderr, flush=True)

    def __exit__(self, *exc) -> None:
        groups: dict[str, list[float]] = defaultdict(list)
        for name, sec in compile_log.own[self.n0:]:
            groups[kernel_group(name)].append(sec)
        for g, secs in sorted(groups.items(), key=lambda kv: -sum(kv[1])):
            print(f'warmup:   {g}: {len(secs)} kernel(s) compiled in {sum(secs):.1f} s', file=sys.stderr, flush=True)
        print(f'warmup:   {self.title}: {time.monotonic() - self.t0:.1f} s', file=sys.stderr, flush=True)


def warm_api() -> None:
    """Every public core function of the controller once, on the argument types the nodes pass."""
    from auv_control.allocation.allocator import Allocator
    from auv_control.control import gsta
    from auv_control.control.law import model_wrench, tracking_error
    from auv_control.estimation.estimator import (
        DepthObserverState,
        depth_from_pressure,
        depth_observer_step,
        differentiator_init,
        eta_from_sensors,
        levant_step,
        vertical_acceleration,
    )
    from auv_control.model import dynamics as m
    from auv_control.model import kinematics as k
    from auv_control.model.dynamics_kernels import P_ATM
    from auv_control.model.vehicle import load_vehicle
    eta = np.array([0.1, -0.2, 0.5, 0.05, -0.03, 0.7])
    nu = np.array([0.1, 0.0, 0.05, 0.01, 0.02, 0.03])
    q = k.quat_from_euler(float(eta[3]), float(eta[4]), float(eta[5]))
    for name in ('leonard', 'bluerov2_heavy'):
        v = load_vehicle(name)
        R = k.Rzyx(float(eta[3]), float(eta[4]), float(eta[5]))
        k.wrap_angle(3.5), k.wrap_angle(eta), k.skew(nu[:3]), k.Tzyx(0.1, 0.2), k.J(eta)
        k.J_dot(eta, nu), k.euler_from_quat(q), k.rotation_from_quat(q), k.quat_multiply(q, q), k.quat_rate(q, nu[3:])
        m.damping(v, nu), m.restoring_R(v, R), m.restoring(v, eta), m.kinetic_energy(v, nu)
        m.nu_dot(v, R, nu, np.zeros(6)), m.nu_dot(v, R, nu, np.zeros(6), np.array([0.1, 0.0, 0.0]), np.zeros(3))
        p = P_ATM + v.rho * v.gravity * 0.5
        depth_from_pressure(p, v.rho, v.gravity), depth_from_pressure(np.float64(p), v.rho, v.gravity)
        th = v.thrusters
        Allocator(th.positions, th.directions, th.f_min, th.f_max).allocate(np.full(6, 1e3))  # bounded path
        model_wrench(v, eta, nu, np.zeros(6))
        tracking_error(eta, eta)
        a_z = vertical_acceleration(q, np.array([0.0, 0.0, -v.gravity]), v.gravity)
        o = depth_observer_step(DepthObserverState(), 0.5, a_z, 0.01, 2.0)
        d = levant_step(differentiator_init(), 0.5, 0.01, 5.0)
        eta_from_sensors(o.z, o.w, q, nu[3:]), eta_from_sensors(d.z[0], d.z[1], q, nu[3:])
    from auv_control.config.params import CONTROLLER_TYPES, EstimatorParams, params_from_flat
    from auv_control.control.law import GainTable, initial_state
    from auv_control.control.step import EstimatorState, Sample, controller_step
    v = load_vehicle('leonard')
    ref = (np.array([0.0, 0.0, 0.6, 0.0, 0.0, 0.3]), np.zeros(6), np.zeros(6))
    for ctype in CONTROLLER_TYPES:  # the controller node's step, both estimators
        params = params_from_flat({'controller_type': ctype})
        for rate in ('observer', 'levant'):
            est, st = EstimatorState(), initial_state(params)
            for _ in range(2):
                step = controller_step(GainTable(params), v, EstimatorParams(depth_rate=rate), est, st, ref,
                                       Sample(0.5, q, nu[3:], np.array([0.0, 0.0, -v.gravity])), 0.01)
                est, st = step.estimator, step.state
    s, one = np.array([0.1, -0.2]), np.ones(2)
    for args in ((0.1, 1.0, 1.0), (s, one, one)):
        gsta.phi1(*args), gsta.phi2(*args)
    gsta.k1_rate_iagsta(s, one, 2.0, 0.5, 0.01, 0.2, 0.5), gsta.k1_rate_agsta(s, 2.0, 0.5, 0.01)
    gsta.k2_of_k1(one, 0.5, 0.5), gsta.gsta_output(s, one, s, 1.0, 1.0), gsta.lambda_rate(s, one, 1.0, 1.0)


def stamp_file(package_dir: Path) -> Path:
    """Next to the cache it describes: NUMBA_CACHE_DIR, else the package's __pycache__ (numba's
    in-tree cache) when writable, else the venv."""
    name = f'.{package_dir.name}-warmup'
    if os.environ.get('NUMBA_CACHE_DIR'):
        return Path(os.environ['NUMBA_CACHE_DIR']) / name
    cache = package_dir / '__pycache__'
    try:
        cache.mkdir(exist_ok=True)
        if os.access(cache, os.W_OK):
            return cache / name
    except OSError:
        pass
    return Path(sys.prefix) / name


def sources_hash(packages: tuple[str, ...]) -> str:
    """sha1 of Python and numba versions and the sources of ``packages`` (under ROOT)."""
    h = hashlib.sha1(f'{sys.version} numba {numba.__version__}'.encode())
    for pkg in packages:
        for f in sorted((ROOT / pkg).rglob('*.py')):
            h.update(f.as_posix().encode() + f.read_bytes())
    return h.hexdigest()


class Stamp:
    """Which warm-up parts this cache holds for these sources (a file of one line: the
    sources hash, then the parts done)."""

    def __init__(self, package_dir: Path, packages: tuple[str, ...]) -> None:
        self.path = stamp_file(package_dir)
        self.key = sources_hash(packages)
        done = self.path.read_text().split() if self.path.is_file() else []
        self.done = set(done[1:]) if done[:1] == [self.key] else None

    def covers(self, parts: set[str]) -> bool:
        return self.done is not None and parts <= self.done

    def write(self, parts: set[str]) -> None:
        self.path.write_text(' '.join([self.key, *sorted(parts | (self.done or set()))]))


def announce(tree: Path, quiet: bool = False) -> float:
    """The warm-up's first line (none if quiet); returns the start time."""
    compile_log.announce = False  # reported here, per group
    if not quiet:
        print(f'warmup: compiling the numba kernels of {tree} into their cache (once per install or kernel edit)',
              file=sys.stderr, flush=True)
    return time.monotonic()


def report(t0: float) -> None:
    """The warm-up's last line."""
    total = sum(sec for _name, sec in compile_log.log)
    print(f'warmup: numba kernels ready ({time.monotonic() - t0:.1f} s, {len(compile_log.log)} kernels compiled '
          f'in {total:.1f} s)', file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    unknown = [a for a in argv if a != '--force']
    if unknown:
        lab = ' (the lab\'s warm-up: python -m auv_sim.warmup)' if set(unknown) <= {'--batch', '--suite'} else ''
        print(f'auv_control.runtime.warmup: unknown option(s) {" ".join(unknown)}{lab}', file=sys.stderr)
        return 2
    stamp = Stamp(ROOT / 'auv_control', ('auv_control',))
    if stamp.covers({'api'}) and '--force' not in argv:
        return 0
    t0 = announce(ROOT / 'auv_control')
    with Phase("the controller's public core functions on node argument types"):
        warm_api()
    stamp.write({'api'})
    report(t0)
    return 0


if __name__ == '__main__':
    sys.exit(main())
