"""Moving average, std across trials, confidence bands, stages and tests on hand-made data."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats as sps

from preference_advice_ros.experiments import stats


def test_trailing_moving_average_uses_partial_windows_at_the_start():
    x = np.array([10.0, 20.0, 30.0, 40.0, 50.0])
    got = stats.moving_average(x, 3, 'trailing')
    np.testing.assert_allclose(got, [10.0, 15.0, 20.0, 30.0, 40.0])


def test_centered_moving_average_uses_partial_windows_at_both_ends():
    x = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    # window 4: runs r-1 .. r+2
    got = stats.moving_average(x, 4, 'centered')
    np.testing.assert_allclose(got, [2.0, 2.5, 3.5, 4.5, 5.0, 5.5])


def test_moving_average_is_per_row_and_commutes_with_the_mean_over_trials():
    rng = np.random.default_rng(1)
    x = rng.random((5, 30))
    per_trial = stats.moving_average(x, 10)
    assert per_trial.shape == x.shape
    np.testing.assert_allclose(per_trial.mean(axis=0), stats.moving_average(x.mean(axis=0), 10))
    # window 1 is the identity; a 10-run window of a constant is the constant
    np.testing.assert_allclose(stats.moving_average(x, 1), x)
    np.testing.assert_allclose(stats.moving_average(np.full(12, 7.0), 10), 7.0)


def test_moving_average_rejects_bad_arguments():
    with pytest.raises(ValueError, match='window'):
        stats.moving_average(np.ones(3), 0)
    with pytest.raises(ValueError, match='mode'):
        stats.moving_average(np.ones(3), 2, 'forward')


def test_std_over_trials_is_the_sample_std_at_each_run():
    x = np.array([[1.0, 10.0], [3.0, 10.0], [5.0, 16.0]])
    np.testing.assert_allclose(stats.std_over_trials(x), [2.0, math.sqrt(12.0)])
    np.testing.assert_allclose(stats.std_over_trials(x[:1]), [0.0, 0.0])


def test_confidence_band_is_the_t_interval_of_the_mean():
    x = np.array([[1.0], [3.0], [5.0]])
    low, high = stats.confidence_band(x, 0.95)
    half = 4.302652729911275 * 2.0 / math.sqrt(3)  # t(0.975, 2) * s / sqrt(n)
    assert low[0] == pytest.approx(3.0 - half)
    assert high[0] == pytest.approx(3.0 + half)
    narrower = stats.confidence_band(x, 0.5)
    assert narrower[1][0] - narrower[0][0] < high[0] - low[0]


def test_stages_are_the_first_and_last_fifty_runs_and_never_overlap():
    assert stats.window(200, 50, 'transient') == slice(0, 50)
    assert stats.window(200, 50, 'final') == slice(150, 200)
    assert stats.window(100, 50, 'final') == slice(50, 100)
    assert stats.window(6, 50, 'transient') == slice(0, 3)
    assert stats.window(6, 50, 'final') == slice(3, 6)
    assert stats.describe_window(slice(150, 200)) == 'runs 151-200'
    np.testing.assert_allclose(stats.window_means(np.array([[1.0, 2, 3, 4], [0, 0, 4, 4]]),
                                                  slice(2, 4)), [3.5, 4.0])


def test_mann_whitney_on_separated_samples_is_significant_one_way_only():
    a = np.arange(10.0)
    b = np.arange(10.0) + 100.0
    less = stats.mann_whitney(a, b, 'less')
    assert less.significant(0.05)
    assert less.p_value == pytest.approx(1.0 / math.comb(20, 10))  # exact: one ordering
    assert not stats.mann_whitney(a, b, 'greater').significant(0.05)
    assert less.mean_a == pytest.approx(4.5) and less.mean_b == pytest.approx(104.5)
    assert less.relative_change == pytest.approx((4.5 - 104.5) / 104.5)


def test_mann_whitney_with_two_trials_cannot_be_significant_and_says_so():
    result = stats.mann_whitney([1.0, 2.0], [10.0, 11.0], 'less')
    assert result.min_p == pytest.approx(1 / 6)
    assert result.p_value == pytest.approx(1 / 6)
    assert not result.significant(0.05)


def test_identical_samples_give_no_evidence():
    result = stats.mann_whitney([5.0, 5.0, 5.0], [5.0, 5.0, 5.0], 'less')
    assert result.p_value == 1.0
    assert stats.wilcoxon_paired([1.0, 2.0], [1.0, 2.0], 'less').p_value == 1.0


def test_welch_matches_a_hand_computed_t():
    a = np.array([1.0, 2.0, 3.0, 4.0])
    b = np.array([2.0, 4.0, 6.0, 8.0, 10.0])
    result = stats.welch(a, b, 'two-sided')
    va, vb = a.var(ddof=1) / 4, b.var(ddof=1) / 5
    t = (a.mean() - b.mean()) / math.sqrt(va + vb)
    df = (va + vb) ** 2 / (va ** 2 / 3 + vb ** 2 / 4)  # Welch-Satterthwaite
    assert result.statistic == pytest.approx(t)
    assert result.p_value == pytest.approx(2 * sps.t.cdf(t, df))
    assert stats.welch(a, b, 'less').p_value == pytest.approx(sps.t.cdf(t, df))


def test_wilcoxon_paired_detects_a_consistent_shift():
    rng = np.random.default_rng(3)
    base = rng.random(15)
    shifted = base + 1.0 + np.arange(15) * 0.01  # distinct differences: no tied ranks
    result = stats.wilcoxon_paired(shifted, base, 'greater')
    assert result.p_value == pytest.approx(0.5 ** 15)  # exact: every difference positive
    assert result.significant(0.05)
    assert not stats.wilcoxon_paired(shifted, base, 'less').significant(0.05)
    with pytest.raises(ValueError, match='paired'):
        stats.wilcoxon_paired(base, base[:3])


def test_tests_refuse_bad_input():
    with pytest.raises(ValueError, match='NaN'):
        stats.mann_whitney([1.0, math.nan], [1.0, 2.0])
    with pytest.raises(ValueError, match='alternative'):
        stats.welch([1.0, 2.0], [1.0, 2.0], 'smaller')
    with pytest.raises(ValueError, match='at least one'):
        stats.mann_whitney([], [1.0])
