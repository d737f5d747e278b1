"""auv_control.analysis.statistics against answers worked out by hand or from published tables."""
import math

import numpy as np
import pytest

from auv_control.analysis.statistics import (
    ALPHA,
    gain_drift,
    holm,
    paired_test,
    percentile_of,
    push_response,
    push_rises_and_falls,
    share_test,
    spread,
    verdict,
)


def test_the_signed_rank_p_of_six_positive_differences_is_the_exact_two_over_two_to_the_sixth():
    # every one of the 2^6 sign patterns is equally likely under H0; only "all +" and "all -"
    # are as extreme as this one
    t = paired_test([2.0, 3.0, 5.0, 7.0, 11.0, 13.0], [1.0, 1.0, 1.0, 1.0, 1.0, 1.0])
    assert t.p == pytest.approx(2 / 2 ** 6)
    assert t.statistic == 0.0


def test_the_hodges_lehmann_shift_is_the_median_of_the_walsh_averages():
    # d = 1, 2, 3: averages 1, 1.5, 2, 2, 2.5, 3 -> 2; d = 0, 1, 5: 0, .5, 1, 2.5, 3, 5 -> 1.75
    assert paired_test([1.0, 2.0, 3.0], [0.0, 0.0, 0.0]).hl == 2.0
    assert paired_test([0.0, 1.0, 5.0], [0.0, 0.0, 0.0]).hl == 1.75
    assert paired_test([0.0, 1.0, 5.0], [0.0, 0.0, 0.0]).median_diff == 1.0


def test_the_shift_interval_of_ten_pairs_is_the_ninth_walsh_average_from_each_end():
    # Hollander & Wolfe Table A.4: n = 10, P(T+ >= 47) = 0.0244, so C = 55 + 1 - 47 = 9: the
    # 95 % interval runs from the 9th smallest to the 9th largest of the 55 Walsh averages
    d = np.array([0.3, -1.2, 2.5, 0.8, 1.9, -0.4, 3.1, 1.1, 0.2, 2.2])
    walsh = sorted((d[i] + d[j]) / 2 for i in range(10) for j in range(i, 10))
    t = paired_test(d, np.zeros(10))
    assert (t.hl_lo, t.hl_hi) == (walsh[8], walsh[-9])


def test_a_shifted_distribution_is_reproduced_the_same_one_is_not_and_the_reverse_is_refuted():
    rng = np.random.default_rng(7)
    base = rng.lognormal(0.0, 0.5, 100)
    lower = base * 0.8 + rng.normal(0.0, 0.01, 100)  # 20 % lower on every seed, plus noise
    t = paired_test(lower, base)
    assert t.p < 1e-10 and t.hl < 0 and t.hl_lo < t.hl < t.hl_hi < 0
    assert verdict(t, 'less').startswith('reproduced (p = ')
    assert verdict(t, 'greater').startswith('not reproduced (p = ')
    same = paired_test(base, base)
    assert same.p == 1.0 and verdict(same, 'less') == 'no significant difference (p = 1)'
    other = rng.lognormal(0.0, 0.5, 100)  # an independent draw of the same distribution
    assert verdict(paired_test(other, base), 'less').startswith('no significant difference')
    assert paired_test(other, base).p >= ALPHA


def test_a_verdict_needs_a_claim_direction():
    with pytest.raises(ValueError, match='less'):
        verdict(paired_test([1.0, 2.0], [0.0, 0.0]), 'smaller')


def test_the_spread_is_the_median_its_bootstrap_interval_and_the_sample_quantiles():
    x = np.arange(1.0, 10.0)
    s = spread(x)
    assert (s.n, s.median) == (9, 5.0)
    assert (s.q_lo, s.q_hi) == tuple(np.percentile(x, [2.5, 97.5]))
    assert s.ci_lo <= 5.0 <= s.ci_hi and 1.0 <= s.ci_lo and s.ci_hi <= 9.0
    assert spread(x) == s  # the same resamples every time
    with pytest.raises(ValueError, match='finite'):
        spread([1.0, math.nan])


def test_shares_have_wilson_intervals_and_the_exact_mcnemar_p():
    s = share_test([True] * 20, [False] * 20)
    assert (s.share_a, s.share_b, s.only_a, s.only_b) == (1.0, 0.0, 20, 0)
    assert s.p == pytest.approx(2 * 0.5 ** 20)
    z2 = 1.959963984540054 ** 2
    assert s.b_hi == pytest.approx(z2 / (20 + z2))  # Wilson upper limit of 0 of 20
    assert s.a_lo == pytest.approx(20 / (20 + z2))
    assert share_test([True, False], [True, False]).p == 1.0  # they never disagree


def test_the_percentile_is_mid_rank_and_holm_adjusts_in_input_order():
    assert percentile_of(5.0, np.arange(1.0, 10.0)) == pytest.approx(100 * 4.5 / 9)
    assert percentile_of(0.0, [1.0, 2.0]) == 0.0 and percentile_of(3.0, [1.0, 2.0]) == 100.0
    assert holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])


def test_the_gain_drift_is_the_tail_rise_as_a_share_of_the_largest_gain():
    t = np.linspace(0.0, 10.0, 101)
    assert gain_drift(t, t) == pytest.approx(2.0 / 10.0)  # slope 1 over the last 2 s, max 10
    assert gain_drift(t, np.full(101, 3.0)) == 0.0


def test_the_push_response_reads_k1_at_the_push_its_peak_and_ten_seconds_later():
    t = np.linspace(0.0, 30.0, 3001)
    k = 1.0 + np.where((t > 5) & (t < 8), 0.5, 0.0)  # a bump of 0.5 over 3 s after a push at 5 s
    before, peak, after = push_response(t, k, 5.0)
    assert (before, peak, after) == (1.0, 1.5, 1.0)
    assert push_rises_and_falls(before, peak, after)
    assert not push_rises_and_falls(1.0, 1.5, 1.48)  # still up: it did not fall
    assert push_response(t, k, 25.0) is None  # the run ends before 35 s
