"""Batch core = the plain step-by-step reference loop (test/oracles/reference_loop.py) on the same
inputs (same seeds, params, disturbances), for every lane of full and padded tiles."""
import numpy as np
import pytest
from reference_loop import reference_loop

from auv_control.config.params import params_from_flat
from auv_control.model.vehicle import load_vehicle
from auv_sim.batch.core import BatchCase, simulate_batch
from auv_sim.batch.loop import LoopConfig
from auv_sim.plant.realism import load_profile
from auv_sim.scenario import load_scenario

FIELDS = ('eta', 'nu', 'eta_d', 'eta_hat', 'eta_dot_hat', 'sigma', 'k1', 'k2', 'lambda_', 'tau', 'unmet',
          'thrust_cmd', 'thrust')


def _cases(name, controllers, duration):
    sc = load_scenario(name)
    v = load_vehicle(sc.vehicle)
    cfg = LoopConfig(duration=duration, seed=sc.seed, initial_eta=tuple(sc.initial_eta),
                     failed_thrusters=sc.failed_thrusters)
    cases = []
    for i, ct in enumerate(controllers):
        plant = v.with_changes(buoyancy_offset=0.5 * i, damping_scale=np.full(6, 1.0 + 0.1 * i))
        cases.append(BatchCase(model=v, plant=plant, params=params_from_flat({**sc.controller, 'controller_type': ct}),
                               seed=sc.seed + i, disturbance=sc.disturbance()))
    return sc, cfg, cases


@pytest.mark.parametrize('name', ['nominal', 'current', 'pushes', 'parametric', 'thruster_failure'])
def test_batch_equals_the_reference_loop(name):
    controllers = ('iagsta', 'agsta', 'gsta', 'pid') if name == 'nominal' else ('iagsta', 'pid')
    sc, cfg, cases = _cases(name, controllers, duration=16.0 if name == 'pushes' else 8.0)
    batch = simulate_batch(cases, sc.reference(), cfg, chunk=97)
    for i, c in enumerate(cases):
        one = reference_loop(c.model, c.params, sc.reference(),
                       LoopConfig(**{**cfg.__dict__, 'seed': c.seed}), plant=c.plant,
                       disturbance=load_scenario(name).disturbance())
        got = batch.result(i)
        for f in FIELDS:
            np.testing.assert_allclose(getattr(got, f), getattr(one, f), rtol=0, atol=1e-9, err_msg=f'{name} {i} {f}')


def test_levant_estimator_and_one_vehicle():
    sc, cfg, cases = _cases('nominal', ('iagsta',), duration=5.0)
    cfg = LoopConfig(**{**cfg.__dict__, 'depth_rate': 'levant'})
    batch = simulate_batch(cases, sc.reference(), cfg)
    c = cases[0]
    one = reference_loop(c.model, c.params, sc.reference(), LoopConfig(**{**cfg.__dict__, 'seed': c.seed}),
                   plant=c.plant, disturbance=sc.disturbance())
    np.testing.assert_allclose(batch.result(0).eta, one.eta, rtol=0, atol=1e-9)
    np.testing.assert_allclose(batch.result(0).tau, one.tau, rtol=0, atol=1e-9)


@pytest.mark.parametrize('name, rate', [('nominal', 'observer'), ('nominal', 'levant'), ('current', 'observer'),
                                        ('thruster_failure', 'observer')])
def test_batch_equals_the_loop_of_the_controller_nodes_step_function(name, rate):
    # the controller node steps with auv_control.control.step.controller_step: the same sequence
    sc, cfg, cases = _cases(name, ('iagsta', 'pid'), duration=4.0)
    cfg = LoopConfig(**{**cfg.__dict__, 'depth_rate': rate})
    batch = simulate_batch(cases, sc.reference(), cfg)
    for i, c in enumerate(cases):
        one = reference_loop(c.model, c.params, sc.reference(), LoopConfig(**{**cfg.__dict__, 'seed': c.seed}),
                             plant=c.plant, disturbance=load_scenario(name).disturbance(), node_step=True)
        for f in FIELDS:
            np.testing.assert_allclose(getattr(batch.result(i), f), getattr(one, f), rtol=0, atol=1e-9,
                                       err_msg=f'{name} {rate} {i} {f}')


def test_unrecorded_batch_keeps_final_state_only():
    sc, cfg, cases = _cases('nominal', ('iagsta', 'pid'), duration=2.0)
    rec = simulate_batch(cases, sc.reference(), cfg)
    bare = simulate_batch(cases, sc.reference(), cfg, record=False)
    assert bare.logs == {} and np.array_equal(bare.x, rec.x) and not bare.status.any()


@pytest.mark.parametrize('name', ['current', 'parametric', 'pushes'])
def test_full_tiles_equal_the_reference_loop(name):
    # 18 vehicles: one full tile of 16 lanes and one padded tile (the cases above run 1 lane per tile)
    controllers = ('iagsta', 'agsta', 'gsta', 'pid') * 4 + ('iagsta', 'agsta')
    sc, cfg, cases = _cases(name, controllers, duration=6.0)
    batch = simulate_batch(cases, sc.reference(), cfg, chunk=97)
    assert batch.logs['eta'].shape[0] == len(cases) and not batch.status.any()
    for i in (0, 7, 15, 16, 17):
        c = cases[i]
        one = reference_loop(c.model, c.params, sc.reference(), LoopConfig(**{**cfg.__dict__, 'seed': c.seed}),
                       plant=c.plant, disturbance=load_scenario(name).disturbance())
        got = batch.result(i)
        for f in FIELDS:
            np.testing.assert_allclose(getattr(got, f), getattr(one, f), rtol=0, atol=1e-9, err_msg=f'{name} {i} {f}')


def test_vehicle_at_the_euler_singularity_stops_alone():
    import dataclasses

    from auv_sim.plant.plant import initial_state
    sc, cfg, cases = _cases('nominal', ('iagsta',) * 17, duration=2.0)
    cfg = dataclasses.replace(cfg, noise=dataclasses.replace(cfg.noise, attitude=0.0))  # theta sensed exactly
    bad = (0.0, 0.0, 0.5, 0.0, np.pi / 2, 0.0)
    cases[5] = dataclasses.replace(cases[5], initial_eta=bad)
    batch = simulate_batch(cases, sc.reference(), cfg)
    assert batch.status.tolist() == [0] * 5 + [1] + [0] * 11
    np.testing.assert_array_equal(batch.x[5], initial_state(np.array(bad)))  # stopped at step 0
    assert not batch.logs['tau'][5].any()  # nothing logged after the stop
    ref = simulate_batch([cases[6]] * 16, sc.reference(), cfg)  # a full tile without it
    np.testing.assert_allclose(batch.result(6).eta, ref.result(0).eta, rtol=0, atol=1e-12)


def test_a_batch_leaves_its_cases_as_they_were():
    # the current's state and noise belong to the run, not to the schedule: a second batch on
    # the same cases repeats the first
    sc, cfg, cases = _cases('current', ('iagsta',), duration=2.0)
    a, b = (simulate_batch(cases, sc.reference(), cfg) for _ in range(2))
    assert np.array_equal(a.logs['eta'], b.logs['eta']) and np.array_equal(a.logs['nu'], b.logs['nu'])


@pytest.mark.parametrize('name', ['nominal', 'pushes', 'parametric', 'current', 'thruster_failure'])
def test_batch_equals_the_reference_loop_under_the_pool_profile(name):
    # the profile's stages in the kernel = the numpy functions of auv_sim.plant.realism in the
    # reference loop; cases without a plant get the profile's hydrodynamic draw of their seed
    # (drawn again around the changed parameters after a parametric change)
    pool = load_profile('pool')
    sc = load_scenario(name)
    v = load_vehicle(sc.vehicle)
    cfg = LoopConfig(duration=6.0, seed=sc.seed, initial_eta=tuple(sc.initial_eta),
                     failed_thrusters=sc.failed_thrusters, plant_profile=pool)
    cases = [BatchCase(model=v, params=params_from_flat({**sc.controller, 'controller_type': ct}), seed=sc.seed + i,
                       disturbance=sc.disturbance()) for i, ct in enumerate(('iagsta', 'pid', 'agsta'))]
    batch = simulate_batch(cases, sc.reference(), cfg, chunk=97)
    assert not batch.status.any()
    for i, c in enumerate(cases):
        one = reference_loop(c.model, c.params, sc.reference(), LoopConfig(**{**cfg.__dict__, 'seed': c.seed}),
                             disturbance=load_scenario(name).disturbance())
        got = batch.result(i)
        for f in FIELDS:
            np.testing.assert_allclose(getattr(got, f), getattr(one, f), rtol=0, atol=1e-9, err_msg=f'{name} {i} {f}')


def test_batch_equals_the_reference_loop_under_a_profile_variant():
    # the other branches of the profile's stages: deadband compensation, uniform damping,
    # the pressure on the IMU's latency (pressure_latency None), another pressure period and
    # thruster lag, and the yaw noise of the roll and pitch one (heading_noise None)
    import dataclasses
    prof = dataclasses.replace(load_profile('pool'), deadband_compensation=True, damping_distribution='uniform',
                               linear_damping_band=0.3, quadratic_damping_band=0.3, pressure_latency=None,
                               pressure_period=0.03, thruster_lag=0.15, heading_noise=None, sensor_delay=0.04)
    sc = load_scenario('parametric')
    v = load_vehicle(sc.vehicle)
    cfg = LoopConfig(duration=4.0, seed=sc.seed, initial_eta=tuple(sc.initial_eta), plant_profile=prof)
    cases = [BatchCase(model=v, params=params_from_flat({**sc.controller, 'controller_type': 'iagsta'}), seed=sc.seed,
                       disturbance=sc.disturbance())]
    got = simulate_batch(cases, sc.reference(), cfg, chunk=113).result(0)
    one = reference_loop(v, cases[0].params, sc.reference(), cfg, disturbance=load_scenario('parametric').disturbance())
    for f in FIELDS:
        np.testing.assert_allclose(getattr(got, f), getattr(one, f), rtol=0, atol=1e-9, err_msg=f)


def test_batch_refuses_a_profile_for_another_vehicle():
    from auv_control.errors import ConfigError
    sc, cfg, cases = _cases('nominal', ('iagsta',), duration=0.1)
    other = [BatchCase(model=load_vehicle('bluerov2_heavy'), params=c.params, seed=c.seed) for c in cases]
    with pytest.raises(ConfigError, match="models the vehicle 'leonard'"):
        simulate_batch(other, sc.reference(), LoopConfig(**{**cfg.__dict__, 'plant_profile': load_profile('pool')}))


def test_pool_profile_changes_the_run_and_ideal_does_not():
    sc, cfg, cases = _cases('nominal', ('iagsta',), duration=3.0)
    ideal = simulate_batch(cases, sc.reference(), cfg)
    same = simulate_batch(cases, sc.reference(), LoopConfig(**{**cfg.__dict__, 'plant_profile': load_profile('ideal')}))
    pool = simulate_batch(cases, sc.reference(), LoopConfig(**{**cfg.__dict__, 'plant_profile': load_profile('pool')}))
    for f in FIELDS:
        assert ideal.logs[f].tobytes() == same.logs[f].tobytes(), f
    assert np.abs(pool.logs['eta'] - ideal.logs['eta']).max() > 1e-4
    # 30 ms of thruster delay: the first 3 periods produce no thrust, whatever is commanded
    assert not pool.logs['thrust'][0, :4].any() and pool.logs['thrust_cmd'][0, :3].any()


@pytest.mark.parametrize('name, profile', [('current', 'ideal'), ('parametric', 'ideal'), ('pushes', 'ideal'),
                                           ('thruster_failure', 'ideal'), ('nominal', 'pool')])
def test_a_vehicles_bits_do_not_depend_on_the_tile_width(name, profile):
    """Stays, with the suite's only compile of the one-lane core (its first case: 74 s in the
    clean clone of 2026-12-24): the only test that the width a batch runs at changes no bit.
    No warm-up compiles that core (`warmup --batch` compiles the 16-lane one, and a comparison
    needs two widths). Beside pip in `./dev`'s set-up it would start when the node path ends
    (155 s in that clone) and, at 0.7-0.9 of the 16-lane compile (auv_sim.warmup.warm_batch),
    end 70-100 s after the 16-lane core (202 s): as much set-up as it takes off pytest."""
    # 17 vehicles run 16 lanes per tile (one full tile, one padded); 3 (one lane each, as set)
    # and 1 (the width lane_count chooses): every vehicle's logs, final state and status are
    # the same bits in each
    from auv_sim.batch.cache import lane_count_of
    from auv_sim.batch.core import TILE, lane_count
    from auv_sim.batch.kernels import run_chunk_k
    assert lane_count(17) == TILE and lane_count(3) == lane_count(1) == 1
    controllers = ('iagsta', 'agsta', 'gsta', 'pid') * 4 + ('iagsta',)
    sc, cfg, cases = _cases(name, controllers, duration=3.0)
    cfg = LoopConfig(**{**cfg.__dict__, 'plant_profile': load_profile(profile)})
    wide = simulate_batch(cases, sc.reference(), cfg, chunk=97)
    narrow = simulate_batch(cases[:3], sc.reference(), cfg, chunk=97, lanes=1)
    alone = simulate_batch(cases[16:], sc.reference(), cfg, chunk=97)
    assert {lane_count_of(s) for s in run_chunk_k.signatures} == {1, TILE}  # both widths ran
    for i, got, j in [(i, narrow, i) for i in range(3)] + [(16, alone, 0)]:
        for f in FIELDS:
            assert got.logs[f][j].tobytes() == wide.logs[f][i].tobytes(), f'{name} {i} {f}'
        assert got.x[j].tobytes() == wide.x[i].tobytes() and got.status[j] == wide.status[i]


def test_a_small_batch_runs_one_lane_unless_only_the_wide_core_is_compiled(monkeypatch):
    from auv_sim.batch import core as batch
    compiled = {1: True, batch.TILE: True}
    monkeypatch.setattr(batch, '_compiled', lambda width: compiled[width])
    assert [batch._width(n) for n in (1, batch.NARROW_BELOW - 1, batch.NARROW_BELOW, 100)] == [1, 1, 16, 16]
    compiled[1] = False  # the one-lane core is not compiled for a batch that takes milliseconds
    assert [batch._width(n) for n in (1, batch.NARROW_BELOW - 1, 100)] == [16, 16, 16]
    compiled[batch.TILE] = False  # nothing compiled: the width that fits is
    assert batch._width(1) == 1
    with pytest.raises(ValueError, match='lanes must be 1 or 16'):
        simulate_batch([], load_scenario('nominal').reference(), lanes=4)


def test_a_vehicles_bits_do_not_depend_on_the_threads(monkeypatch):
    # 40 vehicles: 3 tiles of 16 lanes (the last padded), run by 1, 2 (tiles split 2 + 1) and 3
    # threads, each running its tiles with the GIL released; a parametric change cuts chunks
    import threading
    from concurrent.futures import ThreadPoolExecutor

    from auv_sim.batch import core as batch
    pools: list[set[tuple[int, int]]] = []  # per pool: the ranges of tiles its threads ran

    class Pool(ThreadPoolExecutor):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self.ran: set[tuple[int, int]] = set()
            pools.append(self.ran)

        def submit(self, fn, *args):
            def run():
                assert threading.current_thread() is not threading.main_thread()
                self.ran.add(args[:2])
                return fn(*args)
            return super().submit(run)
    monkeypatch.setattr(batch, 'ThreadPoolExecutor', Pool)
    sc, cfg, cases = _cases('parametric', ('iagsta', 'agsta', 'gsta', 'pid') * 10, duration=2.0)
    one = simulate_batch(cases, sc.reference(), cfg, chunk=97, threads=1)
    assert not pools  # one thread: the caller's
    many = [simulate_batch(cases, sc.reference(), cfg, chunk=97, threads=t) for t in (2, 3)]
    assert pools == [{(0, 2), (2, 3)}, {(0, 1), (1, 2), (2, 3)}]
    for got in many:
        for f in FIELDS:
            assert got.logs[f].tobytes() == one.logs[f].tobytes(), f
        assert got.x.tobytes() == one.x.tobytes() and (got.status == one.status).all()
