"""The paper's claims checked on hand-made data where the answer is known."""

from __future__ import annotations

import numpy as np

from preference_advice_ros.experiments import claims
from preference_advice_ros.experiments.data import condition_data
from preference_advice_ros.experiments.loop import RunRecord
from preference_advice_ros.experiments.settings import Settings, StatsSettings
from preference_advice_ros.experiments.specs import build_experiments

SPECS = build_experiments(Settings(runs_team=200, runs_single=100))
RNG = np.random.default_rng(11)


def _data(exp, name, iterations, requested=None, relevance=None):
    """ConditionData of `iterations` [trials, runs]; effort = 3 x iterations."""
    spec = SPECS[exp].condition(name)
    trials, runs = iterations.shape
    records = []
    for t in range(trials):
        trial = []
        for r in range(runs):
            it = int(iterations[t, r])
            req = None if not spec.has_advice else float(requested[t, r])
            rel = tuple(('robot_0', a, float(v[t, r])) for a, v in (relevance or {}).items())
            trial.append(RunRecord(it, 3 * it, 1000.0 / it, req,
                                   None if req is None else req / 2, rel, 3 * it))
        records.append(trial)
    return condition_data(spec, records)


def _curve(start, end, trials=15, runs=200, noise=50.0):
    base = np.linspace(start, end, runs)
    return np.clip(base + RNG.normal(0, noise, (trials, runs)), 1, 4000)


def _by_key(results):
    return {r.key: r for r in results}


def test_a_clear_reduction_holds_and_its_reverse_does_not():
    na = _data(1, 'no_advice', _curve(3500, 1500))
    pa = _data(1, 'preference_advice', _curve(2500, 1000), np.full((15, 200), 0.3))
    ae = _data(1, 'advice_exchange', _curve(3500, 1500), np.full((15, 200), 0.3))
    got = _by_key(claims.exp1_claims({'no_advice': na, 'preference_advice': pa,
                                      'advice_exchange': ae},
                                     claims.Checker(StatsSettings())))
    assert got['1.1'].holds and not got['1.1'].underpowered
    assert 'runs 1-50' in got['1.1'].evidence
    assert got['1.5'].holds  # PA below AE
    assert not got['1.3'].holds  # AE drawn from the same curve as no advice
    assert got['1.7'].holds  # ... so "indistinguishable beyond run 100" holds
    assert got['1.14'].holds  # fewer iterations -> higher reward per iteration here
    reverse = _by_key(claims.exp1_claims({'no_advice': pa, 'preference_advice': na,
                                          'advice_exchange': ae},
                                         claims.Checker(StatsSettings())))
    assert not reverse['1.1'].holds


def test_a_lower_spread_across_trials_holds_as_a_std_reduction():
    na = _data(2, 'no_advice', _curve(3000, 1500, noise=400.0))
    pa = _data(2, 'preference_advice', _curve(3000, 1500, noise=50.0),
               np.full((15, 200), 0.2))
    got = _by_key(claims.exp2_claims({'no_advice': na, 'preference_advice': pa},
                                     claims.Checker(StatsSettings())))
    assert got['2.3'].holds and got['2.4'].holds
    assert not got['2.1'].holds  # same means: no reduction of the mean


def test_relevance_ranked_by_experience_and_falling_requests():
    runs = 100
    requested = np.clip(np.linspace(0.6, 0.05, runs) + RNG.normal(0, 0.02, (15, runs)), 0, 1)
    relevance = {f'expert_S-NR_{k}': np.full((15, runs), k / 200.0) + RNG.normal(0, 0.01,
                                                                               (15, runs))
                 for k in (10, 50, 100)}
    pa = _data(3, 'preference_advice', _curve(2000, 500, runs=runs), requested, relevance)
    na = _data(3, 'no_advice', _curve(3000, 1000, runs=runs))
    got = _by_key(claims.exp3_claims({'no_advice': na, 'preference_advice': pa},
                                     claims.Checker(StatsSettings())))
    assert got['3.1'].holds
    assert got['3.3'].holds and got['3.4'].holds
    assert 'ranks first: 100%' in got['3.4'].evidence
    swapped = {'expert_S-NR_10': relevance['expert_S-NR_100'],
               'expert_S-NR_50': relevance['expert_S-NR_50'],
               'expert_S-NR_100': relevance['expert_S-NR_10']}
    pa2 = _data(3, 'preference_advice', _curve(2000, 500, runs=runs), requested, swapped)
    got2 = _by_key(claims.exp3_claims({'no_advice': na, 'preference_advice': pa2},
                                      claims.Checker(StatsSettings())))
    assert not got2['3.3'].holds and not got2['3.4'].holds


def test_two_trials_are_flagged_as_too_few():
    na = _data(1, 'no_advice', _curve(3500, 1500, trials=2, runs=10))
    pa = _data(1, 'preference_advice', _curve(500, 100, trials=2, runs=10),
               np.full((2, 10), 0.3))
    result = claims.Checker(StatsSettings()).differ('x', 'fig2a', 's', pa, na, 'iterations',
                                                    'transient', 'less')
    # a one-sided Mann-Whitney U test of 2 vs 2 trials cannot go below p = 1/6
    assert not result.holds and result.underpowered and result.power == 0.0
    assert result.verdict == 'inconclusive'


def test_too_few_runs_make_a_claim_untestable_not_a_crash():
    na = _data(1, 'no_advice', _curve(3500, 1500, trials=3, runs=1))
    pa = _data(1, 'preference_advice', _curve(500, 100, trials=3, runs=1), np.full((3, 1), 0.3))
    ae = _data(1, 'advice_exchange', _curve(500, 100, trials=3, runs=1), np.full((3, 1), 0.3))
    got = _by_key(claims.exp1_claims({'no_advice': na, 'preference_advice': pa,
                                      'advice_exchange': ae},
                                     claims.Checker(StatsSettings())))
    assert not got['1.16'].holds and got['1.16'].underpowered
    assert 'not testable' in got['1.16'].evidence
    assert got['1.16'].verdict == 'not testable with these runs'
    assert got['1.1'].testable
