"""Closed-form checks of auv_control.analysis.metrics [P eqs. 45-48]."""

import math

import numpy as np
import pytest

from auv_control.analysis import metrics as m

T = 10.0  # s
C = -0.3  # constant error, m


def _const(n: int = 101) -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(0.0, T, n)
    return t, np.full(n, C)


def _sine(a: float = 2.0, period: float = 2.5, periods: int = 4, n: int = 200_001):
    t = np.linspace(0.0, periods * period, n)
    return t, a * np.sin(2.0 * np.pi * t / period), a, periods * period


# ------------------------------------------------------------------ constant error


def test_rmse_of_a_constant_error_is_its_magnitude():
    _, e = _const()
    assert m.rmse(e) == pytest.approx(abs(C), rel=1e-12)


def test_ise_of_a_constant_error_is_c_squared_times_duration():
    t, e = _const()
    assert m.ise(t, e) == pytest.approx(C * C * T, rel=1e-12)


def test_iae_of_a_constant_error_is_abs_c_times_duration():
    t, e = _const()
    assert m.iae(t, e) == pytest.approx(abs(C) * T, rel=1e-12)


def test_int_is_a_per_sample_sum_that_scales_with_the_sample_rate():
    n = 101
    assert m.int_criterion(np.full(n, -2.0)) == pytest.approx(2.0 * n)
    assert m.int_criterion(np.full(2 * n, -2.0)) == pytest.approx(2 * m.int_criterion(np.full(n, -2.0)))


def test_itae_of_a_constant_error_is_abs_c_times_half_duration_squared():
    t, e = _const()
    assert m.itae(t, e) == pytest.approx(abs(C) * T * T / 2.0, rel=1e-12)


def test_itae_measures_time_from_the_first_sample():
    t, e = _const()
    assert m.itae(t + 1000.0, e) == pytest.approx(m.itae(t, e), rel=1e-9)


def test_integrals_follow_the_trapezoid_rule_on_uneven_samples():
    t = np.array([0.0, 1.0, 3.0])
    e = np.array([0.0, 2.0, 2.0])
    assert m.iae(t, e) == pytest.approx(0.5 * 2.0 * 1.0 + 2.0 * 2.0)
    assert m.ise(t, e) == pytest.approx(0.5 * 4.0 * 1.0 + 4.0 * 2.0)


# ------------------------------------------------------------------ sinusoid


def test_rmse_of_a_sinusoid_over_whole_periods_is_amplitude_over_root_two():
    _, e, a, _ = _sine()
    assert m.rmse(e[:-1]) == pytest.approx(a / math.sqrt(2.0), abs=1e-4)


def test_ise_of_a_sinusoid_over_whole_periods_is_a_squared_t_over_two():
    t, e, a, dur = _sine()
    assert m.ise(t, e) == pytest.approx(a * a * dur / 2.0, abs=1e-4)


def test_iae_of_a_sinusoid_over_whole_periods_is_two_a_t_over_pi():
    t, e, a, dur = _sine()
    assert m.iae(t, e) == pytest.approx(2.0 * a * dur / math.pi, abs=1e-4)


# ------------------------------------------------------------------ extras


def test_max_error_after_ignores_the_transient_before_t_settle():
    t = np.linspace(0.0, 10.0, 11)
    e = np.where(t < 3.0, 5.0, 0.1)
    e[7] = -0.4
    assert m.max_error_after(t, e, 3.0) == pytest.approx(0.4)
    assert m.max_error_after(t + 50.0, e, 3.0) == pytest.approx(0.4)  # relative to t[0]
    assert m.max_error_after(t, e, 0.0) == pytest.approx(5.0)


def test_chattering_of_a_square_wave_counts_two_amplitudes_per_switch():
    amp, half_period, dur = 1.5, 0.5, 10.0
    t = np.linspace(0.0, dur, 10_001)
    tau = amp * np.where(np.floor(t / half_period + 1e-9) % 2 == 0, 1.0, -1.0)
    # switches at t = 0.5, 1.0, ..., 10.0 (the last sample starts a new half period)
    assert int(np.count_nonzero(np.diff(tau))) == 20
    assert m.chattering(t, tau) == pytest.approx(2.0 * amp * 20 / dur)  # 6 N/s


def test_chattering_of_a_constant_input_is_zero():
    t, _ = _const()
    assert m.chattering(t, np.full(t.size, 7.0)) == 0.0


def test_saturation_time_holds_each_sample_until_the_next():
    t = np.array([0.0, 0.5, 1.0, 2.0, 4.0])
    sat = np.array([True, False, True, True, True])
    assert m.saturation_time(t, sat) == pytest.approx(0.5 + 1.0 + 2.0)


def test_saturation_time_counts_any_thruster_at_a_limit():
    t = np.linspace(0.0, 4.0, 5)
    sat = np.zeros((5, 3), dtype=bool)
    sat[0, 2] = True
    sat[1, 0] = sat[1, 1] = True
    sat[4, :] = True  # last sample holds for no time
    assert m.saturation_time(t, sat) == pytest.approx(2.0)
    assert m.saturation_time(t, sat.astype(int)) == pytest.approx(2.0)
    assert m.saturation_time(t, np.zeros((5, 3), dtype=bool)) == 0.0
    assert m.saturation_time(t, np.ones(5, dtype=bool)) == pytest.approx(4.0)


def test_gain_stats_flags_a_gain_that_keeps_growing():
    t = np.linspace(0.0, 100.0, 1001)
    k = 0.5 + 0.05 * t  # AGSTA-like: monotone growth to the end
    s = m.gain_stats(t, k)
    assert s.growing
    assert (s.start, s.max, s.final) == pytest.approx((0.5, 5.5, 5.5))
    assert s.tail_slope == pytest.approx(0.05)


def test_gain_stats_calls_a_gain_that_settles_with_a_ripple_not_growing():
    t = np.linspace(0.0, 100.0, 10_001)
    k = 3.0 - 2.5 * np.exp(-t / 8.0) + 0.02 * np.sin(2.0 * np.pi * t)  # IAGSTA-like
    s = m.gain_stats(t, k)
    assert not s.growing
    assert s.start == pytest.approx(0.5)
    assert s.final == pytest.approx(k[-1])
    assert s.max == pytest.approx(np.max(k))


def test_gain_stats_calls_a_decreasing_gain_not_growing():
    t = np.linspace(0.0, 10.0, 101)
    assert not m.gain_stats(t, 10.0 - t).growing


def test_axis_metrics_bundles_the_single_metrics():
    t, e, _, _ = _sine(n=2001)
    tau = 3.0 * np.cos(t)
    a = m.axis_metrics(t, e, tau, t_settle=2.0)
    assert a.rmse == m.rmse(e)
    assert a.ise == m.ise(t, e)
    assert a.iae == m.iae(t, e)
    assert a.int == m.int_criterion(tau)
    assert a.itae == m.itae(t, e)
    assert a.max_error_after_settle == m.max_error_after(t, e, 2.0)
    assert a.chattering == m.chattering(t, tau)


def test_axis_metrics_default_settle_time_is_a_fifth_of_the_run():
    t = np.linspace(0.0, 10.0, 101)
    e = np.where(t < 2.0, 9.0, 0.25)
    assert m.axis_metrics(t, e, np.zeros_like(t)).max_error_after_settle == pytest.approx(0.25)


def test_metrics_do_not_mutate_their_inputs():
    t, e = _const()
    t0, e0 = t.copy(), e.copy()
    m.axis_metrics(t, e, e)
    m.gain_stats(t, e)
    np.testing.assert_array_equal(t, t0)
    np.testing.assert_array_equal(e, e0)


# ------------------------------------------------------------------ validation


def test_mismatched_lengths_are_rejected_naming_the_argument():
    t = np.linspace(0.0, 1.0, 5)
    with pytest.raises(ValueError, match=r'e: length 4 does not match t'):
        m.ise(t, np.zeros(4))
    with pytest.raises(ValueError, match=r'tau: length 6'):
        m.axis_metrics(t, np.zeros(5), np.zeros(6))
    with pytest.raises(ValueError, match=r'saturated: length 3'):
        m.saturation_time(t, np.zeros(3, dtype=bool))


def test_single_sample_is_rejected():
    with pytest.raises(ValueError, match=r'e: needs at least 2 samples'):
        m.rmse([1.0])
    with pytest.raises(ValueError, match=r'tau: needs at least 2 samples'):
        m.int_criterion([])


def test_non_finite_values_are_rejected_naming_the_argument():
    t = np.linspace(0.0, 1.0, 3)
    with pytest.raises(ValueError, match=r'e: values must be finite, e\[1\]=nan'):
        m.iae(t, [0.0, np.nan, 0.0])
    with pytest.raises(ValueError, match=r't: values must be finite'):
        m.iae([0.0, np.inf, 2.0], [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r'k: values must be finite'):
        m.gain_stats(t, [0.0, 1.0, -np.inf])


def test_bad_shapes_and_types_are_rejected():
    with pytest.raises(ValueError, match=r'e: expected a 1-D array, got shape \(2, 2\)'):
        m.rmse(np.zeros((2, 2)))
    with pytest.raises(ValueError, match=r'tau: expected a 1-D array of numbers'):
        m.int_criterion(['a', 'b'])
    with pytest.raises(ValueError, match=r'saturated: values must be bool or 0/1'):
        m.saturation_time([0.0, 1.0], [0.5, 1.0])
    with pytest.raises(ValueError, match=r'saturated: expected shape'):
        m.saturation_time([0.0, 1.0], np.zeros((2, 2, 2), dtype=bool))


def test_time_running_backwards_or_standing_still_is_rejected():
    with pytest.raises(ValueError, match=r't: must be non-decreasing'):
        m.iae([0.0, 2.0, 1.0], [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r't: must span a positive duration'):
        m.chattering([1.0, 1.0], [0.0, 1.0])


def test_bad_settle_time_is_rejected():
    t = np.linspace(0.0, 1.0, 3)
    with pytest.raises(ValueError, match=r't_settle: must be finite and >= 0'):
        m.max_error_after(t, t, -1.0)
    with pytest.raises(ValueError, match=r't_settle: 5.0 s is after the last sample'):
        m.axis_metrics(t, t, t, t_settle=5.0)


def test_bad_gain_stats_options_are_rejected():
    t = np.linspace(0.0, 1.0, 3)
    with pytest.raises(ValueError, match=r'tail: must be in \(0, 1\]'):
        m.gain_stats(t, t, tail=0.0)
    with pytest.raises(ValueError, match=r'rel_tol: must be finite and >= 0'):
        m.gain_stats(t, t, rel_tol=-0.1)


def test_rms_above_and_dominant_frequency_of_two_sines():
    from auv_control.analysis.metrics import dominant_frequency, rms_above, saturation_time_per_thruster
    t = np.arange(2000) * 0.01
    x = 3.0 + np.sin(2 * np.pi * 0.25 * t) + 0.5 * np.sin(2 * np.pi * 4.0 * t)
    assert rms_above(t, x, 1.0) == pytest.approx(0.5 / np.sqrt(2), rel=1e-6)
    assert dominant_frequency(t, x, 1.0) == pytest.approx(4.0)
    with pytest.raises(ValueError, match='uniformly'):
        rms_above(np.r_[t[:-1], t[-1] + 1.0], x)
    assert saturation_time_per_thruster([0.0, 1.0, 2.0, 4.0], [[0, 1], [0, 0], [1, 0], [1, 1]]) == (2.0, 1.0)
