"""Batch core: N closed loops at once (own plant, model, gains, seed, disturbances each).

Vehicles run in tiles of TILE (16) lanes, or of one for a small batch (below), side by side
in lane arrays (component c of vehicle l at c * L + l in a tile of L lanes,
`auv_sim.plant.kernels`). `auv_sim.batch.kernels.run_tile_k` holds the closed loop's step
order, written once: sensors, the controller step (depth observer or Levant,
IAGSTA / AGSTA / GSTA / PID, eq. 11: `auv_control.control.step_kernels.controller_step_t`, which the
controller node runs with one lane), constrained allocation, thruster lag, pushes, waves,
the Gauss-Markov current and plant RK4 with substeps. The disturbances are the node suite's
(`auv_sim.nodes.disturbance`): evaluated once per control period at t_k from the state at t_k
and held over the period; a parametric change due in (t_{k-1}, t_k] acts from plant period k
on, the sensors of t_k still seeing the plant of period k - 1. The headless loop
(`auv_sim.batch.closed_loop.simulate`) is this core with one vehicle. LLVM compiles the loops
over the lanes to SIMD code. Tiles run in parallel: `threads` Python threads each run the
kernel, which releases the GIL, on a contiguous range of the tiles, chunk by chunk; N is padded to a
multiple of the tile width with copies of the last vehicle, without disturbances, that are
dropped. The width is a compile-time constant of the kernels (one compile of the whole core
per width): TILE lanes for a batch of NARROW_BELOW vehicles or more, one lane below that
(`lane_count`), so that a one-vehicle run computes one vehicle, not a tile of 16 of which 15
are padding. A vehicle's lanes run the same instructions at either width, so its trajectory
is the same bits however many others run with it (test_batch). The one-lane core is compiled
when a process first needs it (`auv_sim.batch.cache.ensure_cached`), so a job of large
batches (the paper's Monte Carlo) never compiles it; where only the 16-lane core is compiled,
a small batch runs on it rather than wait minutes for the other (`_width`).

This module packs the cases into the kernels' records (`auv_sim.batch.kernels`). Sensor
noise is drawn inside the kernel from the counter-based stream of the case's seed
(`auv_sim.plant.kernels.normals_t`, the stream `NoiseStream` draws): draw i of step k is number
k * n_draw + i of the stream, on any thread and chunk. The current's Gauss-Markov noise
comes from the schedule's own numpy generator, two normals per control period after the
first (the disturbance node's draws), drawn per chunk in Python for the vehicles that have a
current.

The plant profile (`LoopConfig.plant_profile`, docs/realism.md) is shared by the batch: its
thruster and sensor stages run in the kernel (`auv_sim.plant.realism_kernels`), its noise levels
replace the config's where set (`realism.sensor_noise`, `realism.heading_noise`), its
thruster lag replaces the preset's (`realism.plant_thrusters`), and a case without an
explicit plant gets the profile's hydrodynamic draw of its seed (`realism.draw_plant(model,
profile, seed)`). A profile that models another vehicle than a case's is refused
(`realism.check_vehicle`).
"""
from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from auv_control.allocation.allocator import Allocator
from auv_control.config.params import ControllerParams, EstimatorParams
from auv_control.control.law_kernels import CONTROLLER_CODES, GAIN_ROWS
from auv_control.control.step import estimator_record
from auv_control.guidance.trajectory import Reference
from auv_control.model.dynamics_kernels import PV_LEN
from auv_control.model.vehicle import VehicleParams
from auv_sim.batch.cache import ensure_cached, is_cached, lane_count_of
from auv_sim.batch.kernels import (
    C_LEN,
    LOG6,
    S_CB,
    S_CV,
    S_FAIL,
    S_LEN,
    Allocation,
    Disturbances,
    Loop,
    Thrusters,
    Tiles,
    Vehicles,
    run_chunk_k,
)
from auv_sim.batch.loop import DEFAULT_LOOP, LoopConfig, LoopResult
from auv_sim.disturbance.schedule import DisturbanceSchedule, pack_pushes
from auv_sim.plant.kernels import stream_key_k
from auv_sim.plant.plant import initial_state as plant_initial_state
from auv_sim.plant.realism import check_vehicle, draw_plant, heading_noise, plant_thrusters, sensor_noise
from auv_sim.plant.realism_kernels import BIAS_ROWS, profile_record, sensor_state_len

__all__ = ['BatchCase', 'BatchResult', 'lane_count', 'simulate_batch']

TILE = 16  # vehicles per lane array: 2 SIMD words of 8 doubles, or 4 of 4; 8 lanes defeat LLVM's vectorizer
# The lane count reaches the kernels as the length of a tuple `lanes`, so that it is a
# compile-time constant there (one compiled kernel per lane count: TILE and 1).
NARROW_BELOW = 5  # fewer vehicles run one lane each: a 16-lane tile costs about 4.5 one-lane vehicles (AVX2)


def lane_count(n: int) -> int:
    """The tile width of a batch of n vehicles: 1 below NARROW_BELOW, else TILE."""
    return 1 if n < NARROW_BELOW else TILE


@dataclass(frozen=True)
class BatchCase:
    """One vehicle of a batch: nominal model, simulated plant (None: the plant profile's draw
    of the seed, `draw_plant(model, cfg.plant_profile, seed)`, which is the model under
    `ideal`), gains, sensor and plant seed, disturbance schedule (None: none) and initial pose
    (None: the LoopConfig's)."""

    model: VehicleParams
    params: ControllerParams
    seed: int = 0
    plant: VehicleParams | None = None
    disturbance: DisturbanceSchedule | None = None
    initial_eta: Sequence[float] | None = None


def case_plant(case: BatchCase, profile) -> VehicleParams:
    """The plant a case starts with: its own, or the plant profile's draw of its seed."""
    return draw_plant(case.model, profile, case.seed) if case.plant is None else case.plant


@dataclass
class BatchResult:
    """Logs (N, steps, ...) in `LoopResult` order when recorded, the final plant states and
    per-vehicle status (0 ok, 1 stopped at the Euler singularity theta = +-pi/2)."""

    t: np.ndarray
    logs: dict[str, np.ndarray] = field(default_factory=dict)
    x: np.ndarray | None = None
    status: np.ndarray | None = None

    def result(self, i: int) -> LoopResult:
        """Vehicle i as a LoopResult (needs record=True)."""
        return LoopResult(t=self.t, **{k: v[i] for k, v in self.logs.items()})


def to_lanes(A: np.ndarray, L: int = TILE) -> np.ndarray:
    """Per-vehicle rows (L * tiles, c, ...) as lane arrays (tiles, c * L): component j of
    vehicle l of a tile at j * L + l."""
    A = A.reshape(A.shape[0], -1)
    nt = A.shape[0] // L
    return np.ascontiguousarray(A.reshape(nt, L, -1).transpose(0, 2, 1).reshape(nt, -1))


def from_lanes(A: np.ndarray, L: int = TILE) -> np.ndarray:
    """Inverse of `to_lanes`: (tiles, c * L) -> (L * tiles, c)."""
    nt = A.shape[0]
    return A.reshape(nt, -1, L).transpose(0, 2, 1).reshape(nt * L, -1)


def _compiled(width: int) -> bool:
    """The batch core of this tile width is loaded in this process or held by the cache."""
    return any(lane_count_of(sig) == width for sig in run_chunk_k.signatures) or is_cached(run_chunk_k, width)


def _width(n: int) -> int:
    """`lane_count(n)`, except that where only the TILE-wide core is compiled a small batch
    runs at TILE lanes instead of compiling the one-lane core for it (a minute or two, for a
    run of milliseconds); the same bits either way."""
    L = lane_count(n)
    return TILE if L == 1 and not _compiled(1) and _compiled(TILE) else L


def _rows(objs: Sequence[Any], fn, key=id) -> np.ndarray:
    """np.array([fn(o) for o in objs]) computing fn once per distinct object (a campaign's
    cases share their models and gain tables)."""
    memo: dict[Any, int] = {}
    uniq: list[Any] = []
    idx = np.empty(len(objs), dtype=np.int64)
    for i, o in enumerate(objs):
        k = key(o)
        j = memo.get(k)
        if j is None:
            j = memo[k] = len(uniq)
            uniq.append(fn(o))
        idx[i] = j
    return np.asarray(uniq, dtype=float)[idx]


def _distinct(objs: Sequence[Any], fn) -> list[Any]:
    """fn of each distinct object (by identity)."""
    return [fn(o) for o in {id(o): o for o in objs}.values()]


def _noise_counts(noise, bias_walk: bool = False, heading: float | None = None) -> tuple[int, list[int]]:
    """Columns drawn per step by the sensors, in order, and where they go in a row of N_ROWS:
    attitude (if its roll-pitch or its yaw noise is > 0; heading None: the roll-pitch one),
    gyro, accel, pressure (white noise), then the gyro bias walk's normals."""
    att = noise.attitude > 0 or (heading is not None and heading > 0)
    cols = ([0, 1, 2] if att else []) + [3, 4, 5, 6, 7, 8] + ([9] if noise.pressure > 0 else [])
    cols += list(BIAS_ROWS) if bias_walk else []
    return len(cols), cols


def simulate_batch(cases: Sequence[BatchCase], reference: Reference, cfg: LoopConfig = DEFAULT_LOOP,
                   record: bool = True, chunk: int = 250, threads: int | None = None,
                   lanes: int | None = None) -> BatchResult:
    """Run every case for cfg.duration (cfg.seed and cfg.initial_eta are per case here).

    Shared by the batch: the reference, timing, noise levels, plant profile, depth-rate
    estimator, failed thrusters and the thruster layout (of the first case's plant). With record=False only the
    final state is kept (memory O(N)); logs are (N, steps, ...) otherwise. `lanes` sets the
    tile width (1 or TILE; default `lane_count(N)`, or TILE where only that core is compiled:
    `_width`); the results are the same bits at either. `threads` (default numba's thread count,
    `numba.get_num_threads`) run the tiles side by side, at most one per 16 vehicles; the same
    bits however many.
    """
    import numba
    L = _width(len(cases)) if lanes is None else lanes
    if L not in (1, TILE):
        raise ValueError(f'lanes must be 1 or {TILE}, got {L}')
    ensure_cached(run_chunk_k, lanes=L)  # every process runs the cached core (auv_sim.batch.cache)
    # no more threads than 16-lane tiles' worth of vehicles: a batch of up to 16 runs on the
    # calling thread (under the prange before, 2 to 4 one-lane tiles on 2 threads cost 2-3x
    # their CPU on one)
    work = -(-len(cases) // TILE)
    workers = max(1, min(numba.get_num_threads() if threads is None else threads, work))
    if workers == 1:
        return _simulate_batch(cases, reference, cfg, record, chunk, L, run_chunk_k)
    with ThreadPoolExecutor(workers, thread_name_prefix='batch_core') as pool:
        return _simulate_batch(cases, reference, cfg, record, chunk, L, _threaded(pool, workers))


def _threaded(pool: ThreadPoolExecutor, workers: int):
    """`run_chunk_k` over all tiles, split into `workers` contiguous ranges that the threads of
    `pool` run side by side (the kernel releases the GIL); a tile's result does not depend on
    which thread runs it, nor on the split."""
    def run(b0, b1, *args):
        cuts = np.linspace(b0, b1, workers + 1).round().astype(int)
        futures = [pool.submit(run_chunk_k, int(lo), int(hi), *args)
                   for lo, hi in zip(cuts[:-1], cuts[1:], strict=True) if hi > lo]
        for f in futures:
            f.result()
    return run


def _simulate_batch(cases: Sequence[BatchCase], reference: Reference, cfg: LoopConfig, record: bool,
                    chunk: int, L: int, run_chunk) -> BatchResult:
    N = len(cases)
    Np = -(-N // L) * L
    pad = np.minimum(np.arange(Np), N - 1)  # padded vehicle -> case
    profile = cfg.plant_profile
    for name in {c.model.name for c in cases}:  # a profile for another vehicle is refused
        check_vehicle(profile, name)
    # a case's plant before the profile's draw (the draw applies to a case without an explicit
    # plant): parametric changes act on it, and the draw is made again, as the simulator node does
    bases = [c.model if c.plant is None else c.plant for c in cases]
    plants = [case_plant(c, profile) for c in cases]
    th = plants[0].thrusters
    n = th.n
    alloc = Allocator(th.positions, th.directions, th.f_min, th.f_max)
    failed = np.zeros(n, dtype=bool)
    failed[list(cfg.failed_thrusters)] = True
    plan = alloc.plan(np.flatnonzero(failed))
    n_steps = int(round(cfg.duration / cfg.dt))
    t_log = np.arange(n_steps) * cfg.dt

    etas = [tuple(cfg.initial_eta if c.initial_eta is None else c.initial_eta) for c in cases]
    X = _rows(etas, lambda e: plant_initial_state(np.array(e, dtype=float)), key=lambda e: e)[pad]
    tables = [c.params for c in cases]
    G = _rows(tables, lambda p: [[getattr(g, name) for g in p.gains] for name in GAIN_ROWS])[pad]
    K1 = G[:, GAIN_ROWS.index('k1_init'), :].copy()
    mask = np.array(tables[0].axis_mask())
    if any(m != tables[0].axis_mask() for m in _distinct(tables, lambda p: p.axis_mask())):
        raise ValueError('all cases of a batch must control the same axes')
    LIM = _rows(tables, lambda p: p.wrench_limit)[pad]
    CT = np.array([CONTROLLER_CODES[p.controller_type] for p in tables], dtype=np.int64)[pad]
    ST = np.zeros((Np, S_LEN))
    PVM = _rows([c.model for c in cases], lambda v: v.pv)[pad]
    sdv = sensor_noise(profile, cfg.noise)
    sd_head = heading_noise(profile, cfg.noise)
    sd = np.array([sdv.pressure, sdv.attitude, sdv.gyro, sdv.accel, sd_head], dtype=float)
    KEY = np.array([stream_key_k(int(c.seed)) for c in cases], dtype=np.uint64)[pad]
    prof = profile_record(profile, cfg.dt)
    COLS = np.array(_noise_counts(sdv, prof.bias_sd > 0, sd_head)[1], dtype=np.int64)

    dists = [c.disturbance for c in cases] + [None] * (Np - N)  # padding: no disturbance
    HASD = np.array([d is not None for d in dists])
    CUR = np.full((Np, C_LEN), -1.0)
    push_rows = [pack_pushes(d.pushes) if d is not None else np.zeros((0, 10)) for d in dists]
    wave_vecs = [d.waves.packed() if d is not None and d.waves is not None else np.zeros(0) for d in dists]
    NPUSH = np.array([len(r) for r in push_rows], dtype=np.int64)
    NWAVES = np.array([len(w) for w in wave_vecs], dtype=np.int64)
    PUSH = np.zeros((Np, max(1, NPUSH.max()), 10))
    WAVES = np.zeros((Np, max(1, NWAVES.max())))
    cur_rngs: list[Any] = [None] * Np
    for i, d in enumerate(dists):
        PUSH[i, :NPUSH[i]] = push_rows[i]
        WAVES[i, :NWAVES[i]] = wave_vecs[i]
        if d is not None and d.current_model is not None:
            cm = d.current_model
            CUR[i] = [cm.mean_speed, cm.mean_direction, cm.mu, cm.sigma, cm.v_min, cm.v_max,
                      cm.direction_mu, cm.direction_sigma, cm.vertical]
            s0 = cm.initial()
            ST[i, S_CV], ST[i, S_CB] = s0.speed, s0.direction
            cur_rngs[i] = cm.noise()  # the run's own generator: the schedule stays as it is
    with_current = [i for i in range(Np) if cur_rngs[i] is not None]
    CROW = np.zeros(Np, dtype=np.int64)
    CROW[with_current] = np.arange(len(with_current))
    # chunk boundaries: every step at which a parametric change falls due starts a chunk; due
    # at step k if its time is in (t_{k-1}, t_k], on the simulator node's stamps (integer ns)
    t_due = np.arange(n_steps) * int(round(cfg.dt * 1e9)) / 1e9
    cuts = set(range(0, n_steps, chunk))
    for d in dists:
        if d is not None:
            for tc_, _ in d.parametric:
                k = int(np.searchsorted(t_due, tc_, side='left'))
                if k < n_steps:
                    cuts.add(k)
    bounds = sorted(cuts) + [n_steps]
    R_all = np.ascontiguousarray(np.stack(reference.sample_many(t_log), axis=1)) if n_steps else np.zeros((0, 3, 6))
    width = 66 + 2 * n
    LOG = np.zeros((Np, n_steps if record else 1, width))

    # lane arrays, one row per tile
    nt = Np // L
    XL, PVPL, PVML, GL, KL = (to_lanes(a, L) for a in (X, _rows(plants, lambda v: v.pv)[pad], PVM, G, K1))
    LIML, STL, CTL, KEYL = to_lanes(LIM, L), to_lanes(ST, L), to_lanes(CT, L), to_lanes(KEY, L)
    tiles = Tiles(XL, np.zeros((nt, n * L)), np.zeros((nt, 6 * L)), KL, np.zeros((nt, 6 * L)), np.zeros((nt, 6 * L)),
                  STL, np.zeros((nt, prof.thruster_delay * n * L)), np.zeros((nt, sensor_state_len(prof) * L)))
    # the plant the sensors see at a chunk's first step: the plant before the chunk's changes
    PVSL = PVPL.copy() if any(d is not None and d.parametric for d in dists) else PVPL
    vehicles = Vehicles(PVPL, PVSL, PVML, GL.reshape(nt, len(GAIN_ROWS), 6 * L), LIML, CTL, KEYL)
    loop = Loop(float(cfg.dt), int(cfg.substeps), mask, sd, COLS,
                *estimator_record(EstimatorParams(depth_rate=cfg.depth_rate, levant_L=cfg.levant_L,
                                                   observer_bandwidth=cfg.observer_bandwidth)))
    alloc_rec = Allocation(plan.P, plan.WB, plan.w, plan.lo, plan.hi, plan.active, plan.N)
    thr = Thrusters(alloc.B, np.asarray(th.f_min, float), np.asarray(th.f_max, float),
                    np.asarray(plant_thrusters(th, profile).time_constant, float), failed)
    pv_cols = np.arange(PV_LEN) * L
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        if a == b:
            continue
        if PVSL is not PVPL:
            PVSL[:] = PVPL
        for i, d in enumerate(dists):  # parametric changes due at step a
            if d is not None and d.parametric:
                for change in d.parametric_due(t_due[a - 1] if a else -math.inf, t_due[a]):
                    bases[i] = bases[i].with_changes(**change)
                    plants[i] = draw_plant(bases[i], profile, cases[i].seed) if cases[i].plant is None else bases[i]
                    PVPL[i // L, pv_cols + i % L] = plants[i].pv
        K = b - a
        first = 1 if a == 0 else 0  # the current is not advanced at step 0
        CNZ = np.zeros((max(1, len(with_current)), K if with_current else 1, 2))
        for m, i in enumerate(with_current):
            if STL[i // L, S_FAIL * L + i % L] == 0.0:
                CNZ[m, first:] = cur_rngs[i].standard_normal((K - first, 2))
        dist = Disturbances(HASD, CUR, CNZ, CROW, PUSH, NPUSH, WAVES, NWAVES)
        run_chunk(0, nt, a, b, loop, prof, tiles, vehicles, dist, alloc_rec, thr, np.ascontiguousarray(R_all[a:b]),
                  LOG, record, (0,) * L)
    logs: dict[str, np.ndarray] = {}
    if record:
        LOG = LOG[:N]
        for j, name in enumerate(LOG6):
            logs[name] = LOG[:, :, 6 * j:6 * j + 6]
        logs['thrust_cmd'] = LOG[:, :, 66:66 + n]
        logs['thrust'] = LOG[:, :, 66 + n:66 + 2 * n]
    return BatchResult(t=t_log, logs=logs, x=from_lanes(XL, L)[:N].copy(),
                       status=from_lanes(STL, L)[:N, S_FAIL].astype(int))
