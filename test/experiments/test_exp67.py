"""Experiments 6 (adversarial advisers) and 7 (budgeted baselines): specs, refusals, and a
small embedded run of their conditions (issue 15)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pins
import pytest

from preference_advice_ros.experiments import cli, results, specs
from preference_advice_ros.experiments.claims import difference_interval
from preference_advice_ros.experiments.settings import load_settings


@pytest.fixture(scope='module')
def paper() -> dict[int, specs.ExperimentSpec]:
    return specs.build_experiments(load_settings())


def test_experiment_6_corrupts_one_teammate_or_the_single_expert(paper) -> None:  # noqa: ANN001
    e = paper[6]
    names = [c.name for c in e.conditions]
    assert len(names) >= 3 and len(set(names)) == len(names)
    for mechanism in ('preference', 'exchange'):
        for kind in ('liar', 'random', 'frozen'):
            c = e.condition(f'{mechanism}_{kind}')
            assert c.corrupt == (('robot_3', kind),) and c.robot_types == ('S-NR',) * 4
            assert c.mechanism == mechanism and c.peers_advise and c.runs == 200
    single = e.condition('single_liar_expert')
    assert single.robot_types == ('S-NR',) and single.runs == 100
    assert single.corrupt == (('expert_S-NR_100', 'liar'),)
    # The honest baselines are experiment 1's and 3's trials, computed once.
    assert e.condition('preference_advice').source == (1, 'preference_advice')
    assert specs.resolve(paper, 6, 'single_no_advice') == (3, paper[3].condition('no_advice'))


def test_experiment_7_sweeps_three_budgets_of_five_baselines_in_two_setups(paper) -> None:  # noqa: ANN001
    e = paper[7]
    budgets = specs.experiment7_budgets()
    assert len(budgets) >= 3 and list(budgets) == sorted(budgets)
    assert len(e.conditions) == 2 * (2 + len(specs.BASELINE_LABELS) * len(budgets))
    for mechanism in specs.BASELINE_LABELS:
        for b in budgets:
            single = e.condition(f'single_{mechanism}_b{b}')
            assert single.budget == b and single.mechanism == mechanism
            assert [x.name for x in single.experts] == ['expert_S-NR_100']
            team = e.condition(f'team_{mechanism}_b{b}')
            assert team.peers_advise and team.robot_types == ('S-NR',) * 4
    pa = e.condition('single_preference_advice')
    assert pa.mechanism == 'preference' and pa.budget is None


def test_conditions_refuse_bad_corruptions_and_learning_values() -> None:
    base = dict(name='c', label='c', robot_types=('S-NR',) * 2, mechanism='preference',
                peers_advise=True, experts=(), runs=3)
    with pytest.raises(ValueError, match='corruption'):
        specs.ConditionSpec(**base, corrupt=(('robot_1', 'saboteur'),))
    with pytest.raises(ValueError, match='not an adviser'):
        specs.ConditionSpec(**base, corrupt=(('robot_7', 'liar'),))
    with pytest.raises(ValueError, match='twice'):
        specs.ConditionSpec(**base, corrupt=(('robot_1', 'liar'), ('robot_1', 'random')))
    with pytest.raises(ValueError, match='section.key'):
        specs.ConditionSpec(**base, learning=(('budget', 3),))
    with pytest.raises(ValueError, match='budget'):
        specs.ConditionSpec(**base, learning=(('budgeted_advice.budget', -3),))
    none = dict(base, mechanism='none', peers_advise=False)
    with pytest.raises(ValueError, match='not an adviser'):
        specs.ConditionSpec(**none, corrupt=(('robot_1', 'liar'),))


def test_a_shared_condition_must_match_corruptions_too(paper) -> None:  # noqa: ANN001
    e = paper[6]
    liar = dataclasses.replace(e.condition('preference_liar'), source=(1, 'preference_advice'))
    broken = dict(paper)
    broken[6] = dataclasses.replace(e, conditions=(liar,))
    with pytest.raises(ValueError, match='differ'):
        specs.resolve(broken, 6, 'preference_liar')


def test_the_command_line_knows_experiments_6_and_7() -> None:
    assert cli.EXPERIMENTS == (1, 2, 3, 4, 5, 6, 7)
    args = cli.parser().parse_args(['--exp', '6', '7'])
    assert args.exp == [6, 7]
    with pytest.raises(SystemExit):
        cli.parser().parse_args(['--exp', '8'])


def test_difference_interval_is_welchs() -> None:
    a, b = np.array([10.0, 12.0, 14.0]), np.array([5.0, 6.0, 7.0, 8.0])
    mean, low, high = difference_interval(a, b, 0.95)
    assert mean == pytest.approx(12.0 - 6.5)
    assert low < mean < high
    import scipy.stats as sps

    ci = sps.ttest_ind(a, b, equal_var=False).confidence_interval(0.95)
    assert (low, high) == pytest.approx((ci.low, ci.high))


def test_a_small_run_of_experiments_6_and_7(tmp_path: Path) -> None:
    """One trial of a few conditions, embedded: the budget is spent exactly, communication is
    recorded, and a corrupted trial differs from its honest twin only through the answers."""
    the_plan = pins.run_small_67(tmp_path)
    assert pins.small_67_digest(the_plan) == pins.pinned_small_67(), (
        f'experiments 6 and 7 moved; if meant, regenerate: {pins.REGEN}')

    def records(exp: int, name: str) -> list:
        job = the_plan.trial_jobs[(exp, name, 0)]
        return results.records_from_trial(results.read_trial(Path(job.path), job.fingerprint))

    early = records(7, 'single_early_b100')
    given = [r.advice_given for r in early]
    assert sum(given) == 100  # exactly the budget: 3 runs of up to 150 steps have more
    spent_at = int(np.searchsorted(np.cumsum(given), 100))
    assert all(r.advice_polls == 0 for r in early[spent_at + 1:])
    assert all(r.advice_polls == r.advice_given for r in early)  # one teacher, one answer
    pa = records(7, 'single_preference_advice')
    assert all(r.advice_polls is not None and r.advice_polls >= r.advice_given for r in pa)
    assert sum(r.advice_polls for r in pa) > 0
    # The liar's trial keys on its corruption; the honest expert's does not.
    liar_job = the_plan.trial_jobs[(6, 'single_liar_expert', 0)]
    assert liar_job.fingerprint['corrupt'] == [['expert_S-NR_3', 'liar']]
    assert 'corrupt' not in the_plan.trial_jobs[(6, 'single_expert', 0)].fingerprint
    assert the_plan.trial_jobs[(7, 'single_early_b100', 0)].fingerprint['learning'] == [
        ['budgeted_advice.budget', 100]]
