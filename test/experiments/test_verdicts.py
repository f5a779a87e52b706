"""Three-way verdicts, equivalence, power, Holm and the transfer metrics on worked examples.

Every expectation is worked out by hand or with scipy on shifted data, not with the code
under test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats as sps

from preference_advice_ros.experiments import claims, stats, transfer
from preference_advice_ros.experiments.data import condition_data
from preference_advice_ros.experiments.loop import RunRecord
from preference_advice_ros.experiments.settings import Settings, StatsSettings
from preference_advice_ros.experiments.specs import build_experiments

SPECS = build_experiments(Settings(runs_team=200, runs_single=100))
VERDICTS = claims.VerdictSettings(
    smallest_effect={k: 0.10 for k in ('iterations', 'effort', 'avg_reward', 'advice_share',
                                       'relevance', 'std', 'cost_ratio')},
    bootstrap=2000, seed=7, cap=4000)


def _data(exp, name, iterations):
    spec = SPECS[exp].condition(name)
    records = [[RunRecord(int(it), 3 * int(it), 1000.0 / it,
                          0.3 if spec.has_advice else None, 0.1 if spec.has_advice else None,
                          (), 3 * int(it)) for it in row] for row in iterations]
    return condition_data(spec, records)


def _checker():
    return claims.Checker(StatsSettings(), VERDICTS)


def test_holm_by_hand():
    # sorted 0.005, 0.01, 0.03, 0.04 -> x4 0.02, x3 0.03, x2 0.06, x1 0.04 -> running max
    got = stats.holm([0.01, 0.04, 0.03, 0.005, math.nan])
    np.testing.assert_allclose(got[:4], [0.03, 0.06, 0.06, 0.02])
    assert math.isnan(got[4])


def test_tost_is_the_larger_of_two_shifted_welch_tests():
    rng = np.random.default_rng(3)
    a, b = rng.normal(100, 5, 12), rng.normal(101, 6, 15)
    margin = 4.0
    lower = sps.ttest_ind(a + margin, b, equal_var=False, alternative='greater').pvalue
    upper = sps.ttest_ind(a - margin, b, equal_var=False, alternative='less').pvalue
    assert stats.tost(a, b, margin) == pytest.approx(max(lower, upper), rel=1e-9)
    d = a[:12] - b[:12]
    paired = max(sps.ttest_1samp(d + margin, 0, alternative='greater').pvalue,
                 sps.ttest_1samp(d - margin, 0, alternative='less').pvalue)
    assert stats.tost(a, b[:12], margin, paired=True) == pytest.approx(paired, rel=1e-9)


def test_t_power_matches_cohens_table_and_a_simulation():
    # G*Power (t tests, two independent means, one tail, d = 0.5, alpha .05, power .80):
    # 51 per group (Cohen's 1988 normal-approximation table says 50)
    assert stats.trials_for_power(lambda n: stats.power_shift(0.5, 1.0, n, n)) == 51
    rng = np.random.default_rng(5)
    hits = 0
    for _ in range(4000):
        x, y = rng.normal(0.5, 1, 15), rng.normal(0, 1, 15)
        hits += sps.ttest_ind(x, y, alternative='greater').pvalue < 0.05
    assert stats.power_shift(0.5, 1.0, 15, 15) == pytest.approx(hits / 4000, abs=0.025)


def test_tost_power_by_simulation():
    rng = np.random.default_rng(6)
    hits = sum(stats.tost(rng.normal(0, 1, 20), rng.normal(0, 1, 20), 1.0) < 0.05
               for _ in range(3000))
    assert stats.power_tost(1.0, 1.0, 20, 20) == pytest.approx(hits / 3000, abs=0.04)


def test_iqm_probability_of_improvement_and_dispersion_by_hand():
    assert stats.iqm(np.arange(1.0, 9.0)) == pytest.approx(4.5)  # mean of 3, 4, 5, 6
    # lower is better: 1<2, 1<3, 2=2 (half), 2<3 -> 3.5 / 4
    assert stats.probability_of_improvement([1, 2], [2, 3]) == pytest.approx(0.875)
    x = np.array([[1.0, 10.0], [3.0, 20.0], [8.0, 60.0]])  # per-run medians 3 and 20
    np.testing.assert_allclose(stats.trial_dispersion(x), [(2 + 10) / 2, 0.0, (5 + 40) / 2])


def test_time_to_threshold_by_hand():
    x = np.array([[100.0, 80, 60, 40, 20], [100.0, 100, 100, 100, 100]])
    # trailing 2-run means: 100, 90, 70, 50, 30 -> first below 75 at run 3; never -> 6
    np.testing.assert_array_equal(transfer.time_to_threshold(x, 75.0, 2), [3.0, 6.0])


def test_bootstraps_are_seeded():
    a, b = np.arange(10.0) + 50, np.arange(10.0) + 60
    one = stats.bootstrap_relative_change(a, b, paired=False, draws=500,
                                          rng=stats.rng_for(1, 'x'))
    two = stats.bootstrap_relative_change(a, b, paired=False, draws=500,
                                          rng=stats.rng_for(1, 'x'))
    assert one == two
    assert one[0] < (a.mean() - b.mean()) / b.mean() < one[1]


def _curves(mean, trials=15, runs=200, noise=80.0, seed=0):
    rng = np.random.default_rng(seed)
    return np.clip(np.linspace(mean, mean * 0.5, runs) + rng.normal(0, noise, (trials, runs)),
                   1, 3999)


def test_three_ways_to_end():
    na = _data(1, 'no_advice', _curves(2000, seed=1))
    better = _data(1, 'preference_advice', _curves(1500, seed=2))
    worse = _data(1, 'preference_advice', _curves(2400, seed=3))
    check = _checker()
    got = check.differ('k', 'f', 's', better, na, 'iterations', 'transient', 'less')
    assert got.verdict == 'supported' and got.ci_high < 0 and got.p < 0.05
    assert got.effect == pytest.approx(
        _stage(better).mean() / _stage(na).mean() - 1)  # trial means of runs 1-50
    got = check.differ('k', 'f', 's', worse, na, 'iterations', 'transient', 'less')
    assert got.verdict == 'contradicted' and got.ci_low > -0.10
    # 3 noisy trials a side, a 5 % gain: neither shown nor ruled out
    few_a = _data(1, 'preference_advice', _curves(1900, trials=3, noise=600.0, seed=4))
    few_b = _data(1, 'no_advice', _curves(2000, trials=3, noise=600.0, seed=5))
    got = check.differ('k', 'f', 's', few_a, few_b, 'iterations', 'transient', 'less')
    assert got.verdict == 'inconclusive' and got.ci_low < -0.10


def _stage(data):
    return data.metrics['iterations'][:, :50].mean(axis=1)


def test_no_difference_is_an_equivalence_test():
    na = _data(1, 'no_advice', _curves(2000, seed=1, noise=30.0))
    same = _data(1, 'advice_exchange', _curves(2000, seed=8, noise=30.0))
    far = _data(1, 'advice_exchange', _curves(1400, seed=9, noise=30.0))
    check = _checker()
    got = check.same('k', 'f', 's', same, na, 'iterations', 'second_half')
    xa = same.metrics['iterations'][:, 100:].mean(axis=1)
    xb = na.metrics['iterations'][:, 100:].mean(axis=1)
    margin = 0.10 * xb.mean()
    expected = max(sps.ttest_ind(xa + margin, xb, equal_var=False,
                                 alternative='greater').pvalue,
                   sps.ttest_ind(xa - margin, xb, equal_var=False, alternative='less').pvalue)
    assert got.verdict == 'supported' and got.p == pytest.approx(expected)
    assert check.same('k', 'f', 's', far, na, 'iterations', 'second_half').verdict == \
        'contradicted'


def test_capped_runs_switch_a_claim_to_medians():
    x = _curves(2000, seed=1)
    x[:, :5] = 4000  # 10 % of runs 1-50 capped
    na = _data(1, 'no_advice', x)
    pa = _data(1, 'preference_advice', _curves(1500, seed=2))
    got = _checker().differ('k', 'f', 's', pa, na, 'iterations', 'transient', 'less')
    assert got.measure.startswith('per-trial median') and '10.0%' in got.measure
    medians = np.median(na.metrics['iterations'][:, :50], axis=1)
    assert got.effect == pytest.approx(
        np.median(pa.metrics['iterations'][:, :50], axis=1).mean() / medians.mean() - 1)


def test_std_claims_use_trials_as_replicates():
    na = _data(2, 'no_advice', _curves(2000, noise=400.0, seed=1))
    pa = _data(2, 'preference_advice', _curves(2000, noise=50.0, seed=2))
    got = _checker().std_lower('k', 'f', 's', pa, na, 'iterations', 'all', True)
    assert got.verdict == 'supported' and got.trials == '15 vs 15'
    sa = pa.metrics['iterations'].std(axis=0, ddof=1).mean()
    sb = na.metrics['iterations'].std(axis=0, ddof=1).mean()
    assert got.effect == pytest.approx(sa / sb - 1)
    da = np.abs(pa.metrics['iterations'] - np.median(pa.metrics['iterations'], axis=0)).mean(1)
    db = np.abs(na.metrics['iterations'] - np.median(na.metrics['iterations'], axis=0)).mean(1)
    assert got.p == pytest.approx(sps.mannwhitneyu(da, db, alternative='less',
                                                   method='exact').pvalue)


def test_the_same_test_is_one_test_with_aliases_and_holm_counts_it_once():
    na = _data(1, 'no_advice', _curves(2000, seed=1))
    pa = _data(1, 'preference_advice', _curves(1800, seed=2))
    ae = _data(1, 'advice_exchange', _curves(1500, seed=3))
    check = _checker()
    one = check.differ('1.1', 'f', 's', pa, na, 'iterations', 'transient', 'less')
    alias = check.differ('5.5', 'f', 's', pa, na, 'iterations', 'transient', 'less')
    other = check.differ('1.3', 'f', 's', ae, na, 'iterations', 'transient', 'less')
    firsts = claims.finalize([one, alias, other], 0.05)
    assert [c.key for c in firsts] == ['1.1', '1.3']
    assert one.aliases == ['5.5'] and alias.aliases == ['1.1'] and other.aliases == []
    ps = sorted([one.p, other.p])
    assert min(one.p_holm, other.p_holm) == pytest.approx(min(1.0, 2 * ps[0]))
    assert claims.counts([one, alias, other])['supported'] + \
        claims.counts([one, alias, other])['inconclusive'] + \
        claims.counts([one, alias, other])['contradicted'] == 2


def test_transfer_metrics_by_hand():
    # advised trials: totals 10, 20; control: 30, 40 -> every advised trial beats every control
    adv = np.array([[4.0, 3, 2, 1], [8.0, 6, 4, 2]])
    ctl = np.array([[12.0, 9, 6, 3], [16.0, 12, 8, 4]])
    settings = {**transfer.DEFAULTS, 'jumpstart_runs': 2, 'asymptotic_runs': 2,
                'moving_average': 1, 'threshold_factor': 1.0, 'bootstrap': 200}
    rows = {r.metric: r for r in transfer.compare(
        1, 'preference_advice', _data(1, 'preference_advice', adv), _data(1, 'no_advice', ctl),
        'no_advice', settings, 3)}
    # jumpstart: advised trials 3.5, 7 -> IQM of two values = their mean 5.25; control 10.5, 14
    assert rows['jumpstart'].advised == pytest.approx(5.25)
    assert rows['jumpstart'].effect == pytest.approx(12.25 - 5.25)
    assert rows['total'].effect == pytest.approx(35 - 15)
    assert rows['transfer_ratio'].effect == pytest.approx(20 / 35)
    assert rows['probability_of_improvement'].effect == 1.0
    # threshold = control's asymptotic IQM (4.5 and 6 -> 5.25); first run below it: advised
    # run 1 (4) and run 3 (4); control run 4 (3) and run 4 (4)
    assert rows['time_to_threshold'].threshold == pytest.approx(5.25)
    assert rows['time_to_threshold'].advised == pytest.approx(2.0)
    assert rows['time_to_threshold'].control_value == pytest.approx(4.0)
