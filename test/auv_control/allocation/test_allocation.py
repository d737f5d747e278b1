"""Thrust allocation (auv_control.allocation.allocator): matrix, limits, exactness, failures."""

from __future__ import annotations

import alloc_oracle
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auv_control.allocation.allocator import AllocationResult, Allocator, allocation_matrix
from auv_control.errors import ConfigError
from auv_control.model.vehicle import load_vehicle

F_MIN, F_MAX = -40.0, 50.0  # N
TOL = 1e-9
S = np.sqrt(0.5)

# Fully actuated 6-thruster layout (base_link_fsd, m): 3 horizontal, 3 vertical.
SIX_POS = np.array([
    [0.0, -0.25, 0.05],
    [0.0, 0.25, 0.05],
    [0.3, 0.0, 0.05],
    [0.3, 0.0, 0.0],
    [-0.2, -0.2, 0.0],
    [-0.2, 0.2, 0.0],
])
SIX_DIR = np.array([
    [1.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [0.0, 0.0, 1.0],
    [0.0, 0.0, 1.0],
])

# BlueROV2 Heavy (base_link_fsd, m): 4 vectored horizontal thrusters at +-45 deg with the
# front pair toed in, then 4 vertical ones. Order: front-right, front-left, rear-right,
# rear-left (y is starboard).
HEAVY_POS = np.array([
    [0.156, 0.111, 0.085],
    [0.156, -0.111, 0.085],
    [-0.156, 0.111, 0.085],
    [-0.156, -0.111, 0.085],
    [0.12, 0.218, 0.0],
    [0.12, -0.218, 0.0],
    [-0.12, 0.218, 0.0],
    [-0.12, -0.218, 0.0],
])
HEAVY_DIR = np.array([
    [S, -S, 0.0],
    [S, S, 0.0],
    [S, S, 0.0],
    [S, -S, 0.0],
    [0.0, 0.0, 1.0],
    [0.0, 0.0, -1.0],
    [0.0, 0.0, -1.0],
    [0.0, 0.0, 1.0],
])

LAYOUTS = {'six': (SIX_POS, SIX_DIR), 'heavy': (HEAVY_POS, HEAVY_DIR)}


def make(layout: str, weights: list[float] | None = None) -> Allocator:
    pos, dirs = LAYOUTS[layout]
    n = len(pos)
    return Allocator(pos, dirs, np.full(n, F_MIN), np.full(n, F_MAX), weights)


def within_limits(u: np.ndarray) -> bool:
    return bool(np.all(np.isfinite(u)) and np.all(u >= F_MIN) and np.all(u <= F_MAX))


def pinv_breaks_limits(B: np.ndarray, tau: np.ndarray) -> bool:
    return not within_limits(np.linalg.pinv(B) @ tau)


def assert_consistent(alloc: Allocator, tau: np.ndarray, res: AllocationResult) -> None:
    assert within_limits(res.thrust)
    np.testing.assert_allclose(res.achieved, alloc.B @ res.thrust, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.unmet, tau - res.achieved, rtol=0, atol=1e-12)


# --- allocation matrix -------------------------------------------------------------------


@pytest.mark.parametrize('layout', LAYOUTS)
def test_column_i_is_direction_over_moment_arm_cross_direction(layout):
    pos, dirs = LAYOUTS[layout]
    B = allocation_matrix(pos, dirs)
    assert B.shape == (6, len(pos))
    for i, (r, d) in enumerate(zip(pos, dirs, strict=True)):
        np.testing.assert_allclose(B[:, i], np.concatenate((d, np.cross(r, d))), atol=1e-15)


def test_column_matches_hand_computed_wrench_of_port_surge_thruster():
    # r = (0, -0.25, 0.05), d = (1, 0, 0): r x d = (0, 0.05, 0.25)
    B = allocation_matrix(SIX_POS[:1], SIX_DIR[:1])
    np.testing.assert_allclose(B[:, 0], [1.0, 0.0, 0.0, 0.0, 0.05, 0.25], atol=1e-15)


def test_directions_are_normalised():
    B = allocation_matrix([[0.0, 0.1, 0.0]], [[0.0, 0.0, -3.0]])
    np.testing.assert_allclose(B[:, 0], [0.0, 0.0, -1.0, -0.1, 0.0, 0.0], atol=1e-15)


@pytest.mark.parametrize('layout', LAYOUTS)
def test_both_layouts_have_full_rank_six(layout):
    assert np.linalg.matrix_rank(make(layout).B) == 6


def test_zero_length_direction_is_rejected():
    dirs = SIX_DIR.copy()
    dirs[1] = 0.0
    with pytest.raises(ConfigError, match='thruster 1: direction must have non-zero length'):
        allocation_matrix(SIX_POS, dirs)


def test_mismatched_position_and_direction_shapes_are_rejected():
    with pytest.raises(ConfigError, match='does not match'):
        allocation_matrix(SIX_POS, SIX_DIR[:5])


def test_positions_that_are_not_n_by_3_are_rejected():
    with pytest.raises(ConfigError, match=r'shape \(n, 3\)'):
        allocation_matrix(SIX_POS[:, :2], SIX_DIR[:, :2])


def test_limit_that_excludes_zero_is_rejected_naming_thruster_and_values():
    f_min = np.full(6, F_MIN)
    f_min[2] = 1.0
    with pytest.raises(ConfigError, match=r'thruster 2: .*f_min=1\.0, f_max=50\.0'):
        Allocator(SIX_POS, SIX_DIR, f_min, np.full(6, F_MAX))


def test_limits_of_the_wrong_length_are_rejected():
    with pytest.raises(ConfigError, match='f_max'):
        Allocator(SIX_POS, SIX_DIR, np.full(6, F_MIN), np.full(5, F_MAX))


@pytest.mark.parametrize('weights', [[1, 1, 1, 1, 1, 0], [1, 1, 1, 1, 1, -2], [1, 1, 1], [1, 1, 1, 1, 1, np.nan]])
def test_weights_must_be_six_positive_finite_values(weights):
    with pytest.raises(ConfigError, match='weights'):
        Allocator(SIX_POS, SIX_DIR, F_MIN, F_MAX, weights)


# --- feasible wrenches -------------------------------------------------------------------


@pytest.mark.parametrize('layout', LAYOUTS)
def test_feasible_wrench_on_the_fast_path_is_met_exactly_by_the_pseudo_inverse(layout):
    alloc = make(layout)
    u_true = np.linspace(-10.0, 12.0, alloc.n)
    tau = alloc.B @ u_true
    res = alloc.allocate(tau)
    assert_consistent(alloc, tau, res)
    np.testing.assert_allclose(res.achieved, tau, rtol=0, atol=TOL)
    np.testing.assert_allclose(res.thrust, np.linalg.pinv(alloc.B) @ tau, rtol=0, atol=TOL)
    assert not res.saturated.any()


def test_heave_the_pseudo_inverse_cannot_reach_is_met_with_least_norm_thrust():
    # pinv puts +-42.5 N on the verticals (-42.5 < f_min); adding c (1,1,1,1), the vertical
    # null vector, is exact for c in [2.5, 7.5] and c = 2.5 has the least norm.
    alloc = make('heavy')
    tau = np.array([0.0, 0.0, 170.0, 0.0, 0.0, 0.0])
    assert pinv_breaks_limits(alloc.B, tau)
    res = alloc.allocate(tau)
    assert_consistent(alloc, tau, res)
    np.testing.assert_allclose(res.unmet, 0.0, atol=TOL)
    np.testing.assert_allclose(res.thrust, [0, 0, 0, 0, 45.0, -40.0, -40.0, 45.0], atol=TOL)
    assert res.saturated.tolist() == [False] * 5 + [True, True, False]


@pytest.mark.parametrize(
    'u_feasible',
    [
        [-29.7, 25.6, 43.5, 47.1, -38.7, 37.7, 48.3, 46.1],
        [39.3, 6.0, -9.0, 49.5, -11.6, -23.6, 39.2, 33.1],
        [50.0, 50.0, 50.0, 50.0, 50.0, -40.0, -40.0, 50.0],
    ],
)
def test_feasible_wrench_whose_pseudo_inverse_breaks_limits_is_met_exactly(u_feasible):
    alloc = make('heavy')
    tau = alloc.B @ np.array(u_feasible)
    assert pinv_breaks_limits(alloc.B, tau)
    res = alloc.allocate(tau)
    assert_consistent(alloc, tau, res)
    np.testing.assert_allclose(res.unmet, 0.0, atol=TOL)
    assert np.linalg.norm(res.thrust) <= np.linalg.norm(u_feasible) + TOL


def test_thrust_does_not_jump_when_the_pseudo_inverse_leaves_the_limits():
    # Heave 160 N puts the pinv exactly on f_min; either side must give nearly equal thrust.
    alloc = make('heavy')
    below = alloc.allocate(np.array([0.0, 0.0, 160.0 - 1e-6, 0.0, 0.0, 0.0]))
    above = alloc.allocate(np.array([0.0, 0.0, 160.0 + 1e-6, 0.0, 0.0, 0.0]))
    np.testing.assert_allclose(above.thrust, below.thrust, atol=1e-5)


# --- infeasible wrenches -----------------------------------------------------------------

BIG = [
    np.array([400.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
    np.array([150.0, 120.0, -200.0, 10.0, -8.0, 30.0]),
    np.array([-300.0, 250.0, 400.0, -40.0, 35.0, -60.0]),
]


@pytest.mark.parametrize('weights', [None, [1.0, 1.0, 1.0, 5.0, 5.0, 2.0], [3.0, 1.0, 0.5, 1.0, 1.0, 10.0]])
@pytest.mark.parametrize('layout', LAYOUTS)
@pytest.mark.parametrize('tau', BIG)
def test_infeasible_wrench_keeps_limits_and_beats_clipping_the_pseudo_inverse(layout, weights, tau):
    alloc = make(layout, weights)
    w = np.ones(6) if weights is None else np.array(weights)
    res = alloc.allocate(tau)
    assert_consistent(alloc, tau, res)
    assert np.linalg.norm(res.unmet) > 1.0  # genuinely out of reach
    assert res.saturated.any()
    clipped = np.clip(np.linalg.pinv(w[:, None] * alloc.B) @ (w * tau), F_MIN, F_MAX)
    err_clip = np.linalg.norm(w * (alloc.B @ clipped - tau))
    assert np.linalg.norm(w * res.unmet) <= err_clip + TOL


def test_infeasible_surge_is_met_in_direction_not_distorted_into_other_axes():
    # Pure surge beyond capacity: the best bounded answer is pure surge at full thrust.
    alloc = make('heavy')
    res = alloc.allocate(np.array([400.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
    # The verticals cancel the pitch moment the raised horizontal thrusters make.
    np.testing.assert_allclose(res.achieved, [4 * F_MAX * S, 0, 0, 0, 0, 0], atol=TOL)


def test_saturated_marks_exactly_the_thrusters_at_a_limit():
    alloc = make('six')
    res = alloc.allocate(np.array([200.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
    at_limit = np.isclose(res.thrust, F_MIN, atol=TOL) | np.isclose(res.thrust, F_MAX, atol=TOL)
    assert res.saturated.tolist() == at_limit.tolist()
    assert res.saturated[:2].all()


# --- failed thrusters --------------------------------------------------------------------


@pytest.mark.parametrize('failed', [(0,), (4,), (1, 6), [2, 5]])
def test_failed_thruster_gets_exactly_zero_and_the_rest_meet_a_feasible_wrench(failed):
    alloc = make('heavy')
    u_true = np.array([12.0, -8.0, 20.0, 5.0, -15.0, 10.0, 7.0, -3.0])
    u_true[list(failed)] = 0.0
    tau = alloc.B @ u_true
    res = alloc.allocate(tau, failed=failed)
    assert_consistent(alloc, tau, res)
    assert all(res.thrust[i] == 0.0 for i in failed)
    assert not res.saturated[list(failed)].any()
    np.testing.assert_allclose(res.unmet, 0.0, atol=TOL)


def test_failed_thruster_on_the_six_layout_leaves_an_honest_unmet_wrench():
    # Without thruster 3 the two verticals left (both at x = -0.2) tie pitch to heave,
    # M = 0.2 Z, so heave 30 N with pitch -6 N m is out of reach.
    alloc = make('six')
    tau = np.array([0.0, 0.0, 30.0, 0.0, -6.0, 0.0])
    res = alloc.allocate(tau, failed=[3])
    assert_consistent(alloc, tau, res)
    assert res.thrust[3] == 0.0
    assert np.linalg.norm(res.unmet) > 1.0


def test_failed_set_may_be_a_numpy_array_with_duplicates():
    alloc = make('heavy')
    tau = np.array([20.0, -10.0, 30.0, 1.0, -2.0, 3.0])
    a = alloc.allocate(tau, failed=np.array([5, 1, 5]))
    b = alloc.allocate(tau, failed=(1, 5))
    np.testing.assert_array_equal(a.thrust, b.thrust)


@pytest.mark.parametrize('failed', [(8,), (-1,), (1.5,), (True,)])
def test_failed_index_outside_the_thrusters_is_rejected(failed):
    with pytest.raises(ValueError, match='failed'):
        make('heavy').allocate(np.zeros(6), failed=failed)


def test_cached_failed_sets_do_not_leak_into_each_other():
    alloc = make('heavy')
    tau = np.array([30.0, 20.0, 10.0, 2.0, 1.0, 4.0])
    first = alloc.allocate(tau).thrust
    alloc.allocate(tau, failed=(0, 4))
    np.testing.assert_array_equal(alloc.allocate(tau).thrust, first)
    assert alloc.allocate(tau, failed=(0, 4)).thrust[[0, 4]].tolist() == [0.0, 0.0]


# --- input handling ----------------------------------------------------------------------


@pytest.mark.parametrize('bad', [np.nan, np.inf, -np.inf])
def test_non_finite_tau_raises_value_error(bad):
    tau = np.zeros(6)
    tau[3] = bad
    with pytest.raises(ValueError, match='tau must be finite'):
        make('six').allocate(tau)


def test_tau_of_the_wrong_shape_raises_value_error():
    with pytest.raises(ValueError, match=r'shape \(6,\)'):
        make('six').allocate(np.zeros(5))


def test_inputs_are_not_mutated():
    pos, dirs = HEAVY_POS.copy(), HEAVY_DIR.copy() * 2.0
    f_min, f_max, w = np.full(8, F_MIN), np.full(8, F_MAX), np.array([1.0, 1, 1, 2, 2, 2])
    tau, failed = np.array([0.0, 0.0, 170.0, 0.0, 0.0, 0.0]), np.array([3])
    saved = [a.copy() for a in (pos, dirs, f_min, f_max, w, tau, failed)]
    alloc = Allocator(pos, dirs, f_min, f_max, w)
    alloc.allocate(tau)
    alloc.allocate(tau * 5.0, failed=failed)
    for a, b in zip((pos, dirs, f_min, f_max, w, tau, failed), saved, strict=True):
        np.testing.assert_array_equal(a, b)


def test_allocator_keeps_its_own_copy_and_exposes_b_read_only():
    pos = HEAVY_POS.copy()
    alloc = Allocator(pos, HEAVY_DIR, F_MIN, F_MAX)
    B0 = alloc.B.copy()
    pos[:] = 0.0
    np.testing.assert_array_equal(alloc.B, B0)
    with pytest.raises(ValueError, match='read-only'):
        alloc.B[0, 0] = 1.0


# --- properties --------------------------------------------------------------------------

finite_tau = st.lists(
    st.floats(min_value=-500.0, max_value=500.0, allow_nan=False, allow_infinity=False),
    min_size=6,
    max_size=6,
)


@settings(deadline=None, max_examples=300)
@given(
    tau=finite_tau,
    layout=st.sampled_from(sorted(LAYOUTS)),
    failed=st.sets(st.integers(min_value=0, max_value=5), max_size=3),
)
def test_any_finite_bounded_tau_gives_finite_thrust_within_limits(tau, layout, failed):
    alloc = make(layout)
    t = np.array(tau)
    res = alloc.allocate(t, failed=sorted(failed))
    assert_consistent(alloc, t, res)
    assert all(res.thrust[i] == 0.0 for i in failed)


@settings(deadline=None, max_examples=200)
@given(u=st.lists(st.floats(min_value=F_MIN, max_value=F_MAX), min_size=8, max_size=8))
def test_any_wrench_made_by_thrusts_within_limits_is_met_exactly(u):
    alloc = make('heavy')
    tau = alloc.B @ np.array(u)
    res = alloc.allocate(tau)
    assert_consistent(alloc, tau, res)
    np.testing.assert_allclose(res.unmet, 0.0, atol=TOL)
    assert np.linalg.norm(res.thrust) <= np.linalg.norm(u) + TOL


@pytest.mark.parametrize('vehicle', ['leonard', 'bluerov2_heavy'])
def test_allocation_matches_the_scipy_oracle(vehicle):
    # BVLS + least-norm are exact active-set methods: the numba solver and scipy's agree to
    # rounding (~1e-11 N on 100 N thrusts over 1e3 random wrenches); 1e-8 N leaves margin
    # for other BLAS builds.
    th = load_vehicle(vehicle).thrusters
    A = Allocator(th.positions, th.directions, th.f_min, th.f_max)
    rng = np.random.default_rng(3)
    n_sat = 0
    for failed in ((), (1,), (0, 2)):
        plan = A.plan(list(failed))
        for _ in range(400):
            tau = rng.normal(0, 1, 6) * np.array([60, 60, 60, 10, 10, 10]) * rng.choice([0.3, 1.0, 3.0])
            got = A.allocate(tau, failed=list(failed))
            np.testing.assert_allclose(got.thrust, alloc_oracle.thrust(plan, tau), rtol=0, atol=1e-8)
            n_sat += bool(got.saturated.any())
    assert n_sat > 100  # the bounded path was exercised
