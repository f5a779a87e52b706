"""A sample of the published claims recomputed from docs/results/*/ with code of its own.

Only the csv module, numpy and scipy: nothing from claims.py, stats.py or data.py. Also checks
that re-rendering does not touch the data it reads.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats as sps

RESULTS = Path(__file__).resolve().parents[2] / 'docs' / 'results'
PROFILES = ('paper', 'rcisl')
CAP = 4000


def _runs(profile, exp, condition, metric='iterations'):
    by_trial = {}
    with open(RESULTS / profile / f'exp{exp}' / 'runs.csv', newline='') as handle:
        for row in csv.DictReader(handle):
            if row['condition'] == condition:
                by_trial.setdefault(int(row['trial']), {})[int(row['run'])] = float(row[metric])
    return np.array([[runs[r] for r in sorted(runs)] for _, runs in sorted(by_trial.items())])


def _claims(profile):
    with open(RESULTS / profile / 'claims.csv', newline='') as handle:
        return {row['claim']: row for row in csv.DictReader(handle)}


def _mwu_less(a, b):
    ties = np.unique(np.concatenate([a, b])).size < a.size + b.size
    return sps.mannwhitneyu(a, b, alternative='less',
                            method='asymptotic' if ties else 'exact').pvalue


@pytest.mark.parametrize('profile', PROFILES)
def test_claim_1_1_and_its_aliases(profile):
    pa = _runs(profile, 1, 'preference_advice')[:, :50]
    na = _runs(profile, 1, 'no_advice')[:, :50]
    capped = max((pa >= CAP).mean(), (na >= CAP).mean())
    # more than 5 % capped: each trial's median over runs 1-50, else its mean
    xa, xb = (np.median(pa, 1), np.median(na, 1)) if capped > 0.05 else (pa.mean(1), na.mean(1))
    row = _claims(profile)['1.1']
    assert float(row['effect']) == pytest.approx(xa.mean() / xb.mean() - 1, rel=1e-5)
    assert float(row['p']) == pytest.approx(_mwu_less(xa, xb), rel=1e-5)
    assert float(row['ci_low']) < float(row['effect']) < float(row['ci_high'])
    assert set(row['aliases'].split()) == {'5.5', '7.team.none'}
    # ... because they are the same data: exp 5's peers_only and exp 7's team PA are exp 1's PA
    np.testing.assert_array_equal(_runs(profile, 5, 'peers_only')[:, :50], pa)
    np.testing.assert_array_equal(_runs(profile, 7, 'team_preference_advice')[:, :50], pa)
    np.testing.assert_array_equal(_runs(profile, 5, 'no_advice')[:, :50], na)
    # three ways: supported needs p < .05 and the interval below 0; contradicted, an interval
    # that rules out -10 %
    low, high, p = float(row['ci_low']), float(row['ci_high']), float(row['p'])
    expected = ('supported' if p < 0.05 and high < 0 else
                'contradicted' if low > -0.10 else 'inconclusive')
    assert row['verdict'] == expected


@pytest.mark.parametrize('profile', PROFILES)
def test_claim_1_10_is_tested_with_the_trial_as_replicate(profile):
    pa, na = _runs(profile, 1, 'preference_advice'), _runs(profile, 1, 'no_advice')
    row = _claims(profile)['1.10']
    ratio = pa.std(axis=0, ddof=1).mean() / na.std(axis=0, ddof=1).mean()
    assert float(row['effect']) == pytest.approx(ratio - 1, rel=1e-5)
    da = np.abs(pa - np.median(pa, axis=0)).mean(axis=1)
    db = np.abs(na - np.median(na, axis=0)).mean(axis=1)
    assert float(row['p']) == pytest.approx(_mwu_less(da, db), rel=1e-5)
    assert row['trials'] == '15 vs 15'


def _relevance(profile, exp, condition):
    out = {}
    with open(RESULTS / profile / f'exp{exp}' / 'relevance.csv', newline='') as handle:
        for row in csv.DictReader(handle):
            if row['condition'] == condition:
                key = (int(row['trial']), int(row['run']))
                out.setdefault(row['adviser'], {}).setdefault(key, []).append(
                    float(row['relevance']))
    return {a: {k: sum(v) / len(v) for k, v in runs.items()} for a, runs in out.items()}


@pytest.mark.parametrize('profile', PROFILES)
def test_claim_3_4_is_the_share_of_runs_the_expert_ranks_first(profile):
    omega = _relevance(profile, 3, 'preference_advice')
    low, mid, high = 'expert_S-NR_10', 'expert_S-NR_50', 'expert_S-NR_100'
    shares = []
    for trial in range(15):
        first = [omega[high][(trial, r)] > max(omega[low][(trial, r)], omega[mid][(trial, r)])
                 for r in range(51, 101)]
        shares.append(sum(first) / len(first))
    row = _claims(profile)['3.4']
    assert float(row['effect']) == pytest.approx(np.mean(shares), rel=1e-5)
    assert row['effect_unit'] == 'share'
    expected = sps.wilcoxon(np.array(shares) - 0.5, alternative='greater').pvalue
    assert float(row['p']) == pytest.approx(expected, rel=1e-5)


@pytest.mark.parametrize('profile', PROFILES)
def test_claim_4_2_is_an_equivalence_test(profile):
    omega = _relevance(profile, 4, 'preference_advice')
    snr, sr = (np.array([np.mean([omega[a][(t, r)] for r in range(51, 101)])
                         for t in range(15)]) for a in ('expert_S-NR_100', 'expert_S-R_100'))
    margin = 0.10 * abs(sr.mean())
    d = snr - sr
    expected = max(sps.ttest_1samp(d + margin, 0, alternative='greater').pvalue,
                   sps.ttest_1samp(d - margin, 0, alternative='less').pvalue)
    row = _claims(profile)['4.2']
    assert float(row['p']) == pytest.approx(expected, rel=1e-5)
    assert row['verdict'] == ('supported' if expected < 0.05 else row['verdict'])


@pytest.mark.parametrize('profile', PROFILES)
def test_holm_over_distinct_tests(profile):
    rows = list(_claims(profile).values())
    distinct = {}
    for row in rows:
        distinct.setdefault(frozenset([row['claim'], *row['aliases'].split()]), float(row['p']))
    ps = sorted(distinct.values())
    m = len(ps)
    adjusted, running = [], 0.0
    for i, p in enumerate(ps):
        running = max(running, min(1.0, (m - i) * p))
        adjusted.append(running)
    got = sorted({frozenset([r['claim'], *r['aliases'].split()]): float(r['p_holm'])
                  for r in rows}.values())
    np.testing.assert_allclose(got, adjusted, rtol=1e-5)
    assert m == 53 and not math.isnan(ps[0])


@pytest.mark.parametrize('profile', PROFILES)
def test_transfer_jumpstart_of_experiment_1(profile):
    pa, na = _runs(profile, 1, 'preference_advice'), _runs(profile, 1, 'no_advice')
    with open(RESULTS / profile / 'exp1' / 'metrics.csv', newline='') as handle:
        rows = {(r['condition'], r['metric']): r for r in csv.DictReader(handle)}
    row = rows[('preference_advice', 'jumpstart')]
    iqm_a = sps.trim_mean(pa[:, :10].mean(axis=1), 0.25)
    iqm_c = sps.trim_mean(na[:, :10].mean(axis=1), 0.25)
    assert float(row['effect']) == pytest.approx(iqm_c - iqm_a, rel=1e-5)
    totals_a, totals_c = pa.sum(axis=1), na.sum(axis=1)
    poi = np.mean([(x < y) + 0.5 * (x == y) for x in totals_a for y in totals_c])
    assert float(rows[('preference_advice', 'probability_of_improvement')]['effect']) == \
        pytest.approx(poi, rel=1e-5)
