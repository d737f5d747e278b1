"""The node path's kernels (`auv_control.runtime.jit.node_entries`: compiled without numba's inlining of
the `node_called` helpers, for compile time) round exactly like the fully inlined originals,
and the batch core still gets the inlined originals."""
from __future__ import annotations

import numpy as np

from auv_control.allocation.allocator import allocation_matrix
from auv_control.config.params import AXES, params_from_flat
from auv_control.control import law_kernels as CK
from auv_control.control.law import GainTable, initial_state
from auv_control.estimation import estimator_kernels as EK
from auv_control.model.vehicle import load_vehicle
from auv_control.runtime.jit import _ORIGINAL_GLOBALS, is_node_twin
from auv_sim.batch import core as batch
from auv_sim.batch import kernels as batch_kernels
from auv_sim.plant import kernels as SK
from auv_sim.plant import period_kernels as PK


def _original(module, name):
    return _ORIGINAL_GLOBALS[module.__name__][name]


def test_public_functions_call_the_twins_and_the_batch_core_the_originals():
    assert is_node_twin(SK.plant_step_into) and is_node_twin(CK.control_step_into)
    assert is_node_twin(PK.plant_period_into) and not is_node_twin(PK.plant_substeps_t)
    assert not is_node_twin(_original(SK, 'plant_step_into'))
    for name, value in {**vars(batch), **vars(batch_kernels)}.items():
        if hasattr(value, 'py_func'):
            assert not is_node_twin(value), name
            assert value.py_func.__globals__ is not SK.plant_step_into.py_func.__globals__, name


def _states(rng, n):
    for _ in range(n):
        x = np.concatenate([rng.normal(size=3), rng.normal(size=4), rng.normal(size=6)])
        x[3:7] /= np.linalg.norm(x[3:7])
        yield x, rng.normal(size=6) * 20.0, rng.normal(size=3) * 0.3


def test_plant_step_twin_is_bit_identical_to_the_inlined_kernel():
    v = load_vehicle('bluerov2_heavy')
    rng = np.random.default_rng(7)
    twin, orig = SK.plant_step_into, _original(SK, 'plant_step_into')
    for x, tau, v_c in _states(rng, 200):
        a, b = np.empty(13), np.empty(13)
        twin(x, v.pv, tau, 0.005, v_c, np.zeros(3), a, np.empty(52))
        orig(x, v.pv, tau, 0.005, v_c, np.zeros(3), b, np.empty(52))
        assert a.tobytes() == b.tobytes()


def test_plant_period_twin_is_bit_identical_to_the_inlined_kernel():
    v = load_vehicle('leonard')
    n = v.thrusters.n
    B = np.ascontiguousarray(allocation_matrix(v.thrusters.positions, v.thrusters.directions))
    lim, tc = np.full(n, 50.0), np.full(n, 0.1)
    failed = np.zeros(n, dtype=bool)
    rng = np.random.default_rng(10)
    twin, orig = PK.plant_period_into, _original(PK, 'plant_period_into')
    for x, tau, v_c in _states(rng, 100):
        target, outs = rng.normal(size=n) * 60.0, []
        for f in (twin, orig):
            xs, thrust, total = x.copy(), np.zeros(n), np.empty(6)
            f(0.01, 2, xs, thrust, total, v.pv, B, -lim, lim, tc, failed, target, tau, v_c)
            outs.append((xs, thrust, total))
        assert all(a.tobytes() == b.tobytes() for a, b in zip(*outs, strict=True))


def test_control_step_and_estimation_twins_are_bit_identical_to_the_inlined_kernels():
    v = load_vehicle('leonard')
    rng = np.random.default_rng(8)
    for ctype in ('iagsta', 'agsta', 'gsta', 'pid'):
        p = params_from_flat({'axes': list(AXES), 'controller_type': ctype})
        table, st = GainTable(p), initial_state(p)
        for _ in range(50):
            q = rng.normal(size=4)
            q /= np.linalg.norm(q)
            omega = rng.normal(size=3)
            res = []
            for f in (EK.eta_from_sensors_into, _original(EK, 'eta_from_sensors_into')):
                eta, eta_dot = np.empty(6), np.empty(6)
                f(0.4, 0.1, q, omega, eta, eta_dot, np.empty((3, 3)))
                res.append((eta, eta_dot))
            assert all(a.tobytes() == b.tobytes() for a, b in zip(*res, strict=True))
            eta, eta_dot = res[0]
            ref = (rng.normal(size=6), rng.normal(size=6), rng.normal(size=6))
            outs = []
            for f in (CK.control_step_into, _original(CK, 'control_step_into')):
                nxt = CK.LawState(np.empty(6), np.empty(6), np.empty(6))
                inner = np.empty((6, 6))
                out = CK.LawOut(np.empty(6), CK.LawInternals(*inner), np.empty(6), np.empty(7))
                f(table.law(v), CK.ReferenceSample(*ref), eta, eta_dot, CK.LawState(st.k1, st.lambda_, st.integral),
                  nxt, out, 0.01, True)
                outs.append([out.tau, *nxt, inner])
            assert all(a.tobytes() == b.tobytes() for a, b in zip(*outs, strict=True)), ctype


def test_noise_and_imu_twins_are_bit_identical_to_the_inlined_kernels():
    key = SK.stream_key_k(12345)
    a, b = np.empty(4000), np.empty(4000)
    SK.normals_into(key, 17, a)
    _original(SK, 'normals_into')(key, 17, b)
    assert a.tobytes() == b.tobytes()
    rng = np.random.default_rng(9)
    for x, _tau, _vc in _states(rng, 100):
        f, n = rng.normal(size=3), rng.normal(size=9)
        outs = []
        for fn in (SK.imu_into, _original(SK, 'imu_into')):
            bufs = [np.empty(4), np.empty(3), np.empty(3)]
            fn(x, f, 0.002, 0.003, 0.002, 0.02, n, *bufs)
            outs.append(bufs)
        assert all(p.tobytes() == q.tobytes() for p, q in zip(*outs, strict=True))
