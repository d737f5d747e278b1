"""auv_control.analysis.statistics against answers worked out by hand or from published tables."""
import math

import numpy as np
import pytest
from scipy import stats

from auv_control.analysis.statistics import (
    VERDICTS,
    gain_drift,
    holm,
    judge_metric,
    judge_share,
    paired_test,
    percentile_of,
    push_response,
    push_rises_and_falls,
    share_against,
    share_test,
    spread,
    tost_paired,
)

ALPHA = 0.05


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


def _judge(a, b, margin, claim='less'):
    """The verdict of one claim (a family of one: the raw p-values are the corrected ones)."""
    return judge_metric(paired_test(a, b), paired_test(a, b).p, tost_paired(a, b, margin).p, margin, claim, ALPHA)


@pytest.fixture
def base():
    return np.random.default_rng(7).lognormal(3.0, 0.3, 100)  # AGSTA's metric on 100 seeds, median ~20


def test_a_halved_metric_with_a_ten_percent_margin_reads_reproduced(base):
    lower = 0.5 * base + np.random.default_rng(8).normal(0.0, 0.05, base.size)
    margin = 0.1 * np.median(base)
    t = paired_test(lower, base)
    assert t.p < 1e-10 and t.hl_hi < -margin  # the whole interval beyond the margin
    assert _judge(lower, base, margin) == 'reproduced'
    assert _judge(lower, base, margin, 'greater') == 'opposite'  # the same data against the other claim


def test_a_two_percent_significant_effect_inside_a_ten_percent_margin_reads_same_sign_negligible(base):
    lower = 0.98 * base + np.random.default_rng(9).normal(0.0, 0.01, base.size)
    margin = 0.1 * np.median(base)
    t = paired_test(lower, base)
    assert t.p < 1e-10 and -margin < t.hl < 0
    assert _judge(lower, base, margin) == 'same sign, negligible'
    # the other direction: significant but inside the margin, and the TOST shows it within it
    assert _judge(lower, base, margin, 'greater') == 'equivalent'


def test_a_zero_effect_with_a_tight_spread_reads_equivalent(base):
    e = np.random.default_rng(10).uniform(0.0, 0.01, 50)
    d = np.concatenate([e, -e])  # symmetric: the Hodges-Lehmann shift is 0, no signed-rank effect
    t = paired_test(base + d, base)
    assert t.hl == pytest.approx(0.0, abs=1e-12) and t.p > 0.99  # 1 but for the continuity correction
    assert tost_paired(base + d, base, 0.5).p < 1e-10
    assert _judge(base + d, base, 0.5) == 'equivalent'


def test_a_flipped_sign_reads_opposite(base):
    higher = 1.5 * base + np.random.default_rng(11).normal(0.0, 0.05, base.size)
    assert _judge(higher, base, 0.1 * np.median(base)) == 'opposite'
    assert _judge(higher, base, 0.1 * np.median(base), 'greater') == 'reproduced'


def test_pure_noise_on_five_seeds_reads_inconclusive():
    rng = np.random.default_rng(12)
    a, b = rng.normal(10.0, 1.0, 5), rng.normal(10.0, 1.0, 5)
    # 5 pairs: the smallest two-sided signed-rank p is 2 / 2^5 > alpha, whatever the data
    assert paired_test(a, b).p >= 2 / 2 ** 5 > ALPHA
    assert _judge(a, b, 0.1) == 'inconclusive' and _judge(a, b, 0.1, 'greater') == 'inconclusive'


def test_a_significant_shift_whose_interval_crosses_the_margin_is_not_reproduced():
    d = -1.2 + 0.6 * np.random.default_rng(13).standard_normal(30)
    t = paired_test(d, np.zeros(30))
    margin = 0.5 * (abs(t.hl) + abs(t.hl_hi))  # the shift beyond it, the interval's near end inside
    assert t.p < ALPHA and t.hl < -margin < t.hl_hi < 0
    assert _judge(d, np.zeros(30), margin) == 'inconclusive'


def test_the_five_verdicts_are_the_only_answers_and_the_judge_needs_a_direction_and_a_margin():
    assert set(VERDICTS) == {'reproduced', 'same sign, negligible', 'equivalent', 'opposite', 'inconclusive'}
    t = paired_test([1.0, 2.0], [0.0, 0.0])
    with pytest.raises(ValueError, match='less'):
        judge_metric(t, 0.01, 0.5, 1.0, 'smaller', ALPHA)
    with pytest.raises(ValueError, match='margin'):
        judge_metric(t, 0.01, 0.5, -1.0, 'less', ALPHA)
    with pytest.raises(ValueError, match='margin'):
        tost_paired([1.0, 2.0], [0.0, 0.0], 0.0)


def test_the_tost_p_values_are_scipys_one_sided_signed_rank_tests_of_d_plus_and_minus_the_margin():
    rng = np.random.default_rng(14)
    a, b = rng.normal(0.2, 1.0, 40), rng.normal(0.0, 1.0, 40)
    d, m = a - b, 0.7
    t = tost_paired(a, b, m)
    assert t.p_lower == stats.wilcoxon(d + m, alternative='greater').pvalue
    assert t.p_upper == stats.wilcoxon(d - m, alternative='less').pvalue
    assert t.p == max(t.p_lower, t.p_upper)


def test_the_tost_p_of_five_differences_inside_the_margin_is_one_over_two_to_the_fifth():
    # every d + m > 0 and every d - m < 0: each one-sided exact p is P(T+ = 15) = 1 / 2^5
    t = tost_paired([0.01, -0.02, 0.03, -0.01, 0.02], np.zeros(5), 0.1)
    assert t.p_lower == pytest.approx(1 / 32) and t.p_upper == pytest.approx(1 / 32)


def test_a_share_against_its_threshold_is_the_exact_binomial_test():
    all10 = share_against([True] * 10, 0.5)
    assert all10.p == pytest.approx(2 * 0.5 ** 10) and all10.share == 1.0
    assert judge_share(all10, all10.p, ALPHA) == 'reproduced'
    one = share_against([True] + [False] * 99, 0.5)
    assert judge_share(one, one.p, ALPHA) == 'opposite'
    few = share_against([True, True, True, False, False], 0.5)
    assert judge_share(few, few.p, ALPHA) == 'inconclusive'
    with pytest.raises(ValueError, match='threshold'):
        share_against([True], 1.0)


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
    # sorted 0.01, 0.03, 0.04: 3 x 0.01, max(2 x 0.03, 0.03), max(1 x 0.04, 0.06)
    assert holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    assert holm([0.5, 0.9]) == pytest.approx([1.0, 1.0]) and holm([]).size == 0


def test_the_gain_drift_is_the_tail_rise_as_a_share_of_the_largest_gain():
    t = np.linspace(0.0, 10.0, 101)
    assert gain_drift(t, t) == pytest.approx(2.0 / 10.0)  # slope 1 over the last 2 s, max 10
    assert gain_drift(t, np.full(101, 3.0)) == 0.0


def test_the_push_response_reads_k1_at_the_push_its_peak_and_ten_seconds_later():
    t = np.linspace(0.0, 30.0, 3001)
    k = 1.0 + np.where((t > 5) & (t < 8), 0.5, 0.0)  # a bump of 0.5 over 3 s after a push at 5 s
    before, peak, after = push_response(t, k, 5.0, peak_within=5.0, after=10.0)
    assert (before, peak, after) == (1.0, 1.5, 1.0)
    assert push_rises_and_falls(before, peak, after, rise=0.05)
    assert not push_rises_and_falls(1.0, 1.5, 1.48, rise=0.05)  # still up: it did not fall
    assert not push_rises_and_falls(before, peak, after, rise=0.5)  # a 0.5 rise is not more than 0.5
    assert push_response(t, k, 25.0, peak_within=5.0, after=10.0) is None  # the run ends before 35 s
    assert push_response(t, k, 5.0, peak_within=1.0, after=2.0) == (1.0, 1.5, 1.5)  # 7 s: still up
