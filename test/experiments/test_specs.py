"""The five experiments as specified in the paper (sections 4.1-4.5, 5) and the settings."""

from __future__ import annotations

import pytest

from preference_advice_ros.experiments import specs
from preference_advice_ros.experiments.settings import (
    Settings,
    StatsSettings,
    load_settings,
    load_stats_settings,
)


@pytest.fixture(scope='module')
def paper():
    return specs.build_experiments(load_settings())


def test_defaults_are_the_papers():
    s = load_settings()
    assert (s.trials, s.max_iterations, s.runs_team, s.runs_single) == (15, 4000, 200, 100)
    assert s.expert_runs == (10, 50, 100)
    st = load_stats_settings()
    assert (st.moving_average, st.transient_runs) == (10, 50)
    quick = load_settings(quick=True)
    assert quick.trials < s.trials and quick.runs_team < s.runs_team


def test_experiment_1_homogeneous_peers(paper):
    e = paper[1]
    assert [c.name for c in e.conditions] == ['no_advice', 'preference_advice',
                                              'advice_exchange']
    for c in e.conditions:
        assert c.robot_types == ('S-NR',) * 4 and c.runs == 200 and not c.experts
    pa = e.condition('preference_advice')
    assert pa.advisers_of(0) == ('robot_1', 'robot_2', 'robot_3')
    assert pa.advisers_of(2) == ('robot_0', 'robot_1', 'robot_3')
    assert e.condition('no_advice').advisers_of(0) == ()
    assert e.condition('advice_exchange').mechanism == 'exchange'
    assert e.figures == ('fig2a', 'fig2b', 'fig3a', 'fig3b', 'fig4')


def test_experiment_2_one_robot_of_each_type(paper):
    e = paper[2]
    assert [c.name for c in e.conditions] == ['no_advice', 'preference_advice']
    assert set(e.conditions[1].robot_types) == {'S-NR', 'F-NR', 'S-R', 'F-R'}
    assert e.conditions[1].runs == 200


def test_experiment_3_one_novice_and_experts_of_varying_skill(paper):
    pa = paper[3].condition('preference_advice')
    assert pa.robot_types == ('S-NR',) and pa.runs == 100 and not pa.peers_advise
    assert [(x.robot_type, x.runs) for x in pa.experts] == [('S-NR', 10), ('S-NR', 50),
                                                            ('S-NR', 100)]
    assert pa.advisers_of(0) == ('expert_S-NR_10', 'expert_S-NR_50', 'expert_S-NR_100')
    na = paper[3].condition('no_advice')  # Fig. 11's baseline
    assert na.robot_types == ('S-NR',) and na.mechanism == 'none'


def test_experiment_4_experts_of_every_type_trained_100_runs(paper):
    pa = paper[4].condition('preference_advice')
    assert [(x.robot_type, x.runs) for x in pa.experts] == [
        ('S-NR', 100), ('F-NR', 100), ('S-R', 100), ('F-R', 100)]
    assert specs.resolve(paper, 4, 'no_advice')[0] == 3  # shared baseline
    assert specs.figure_sources(4) == ((3, 'preference_advice'),)
    assert paper[4].figures == ('fig10', 'fig11')


def test_experiment_5_peers_plus_a_supplementary_expert(paper):
    e = paper[5]
    names = [c.name for c in e.conditions]
    assert names == ['peers_expert_10', 'peers_expert_50', 'peers_expert_100', 'peers_only',
                     'no_advice']
    c = e.condition('peers_expert_50')
    assert c.robot_types == ('S-NR',) * 4 and c.peers_advise and c.runs == 200
    assert c.advisers_of(1) == ('robot_0', 'robot_2', 'robot_3', 'expert_S-NR_50')
    # "peer only advice (identical to experiment 1)"
    assert specs.resolve(paper, 5, 'peers_only') == (1, paper[1].condition('preference_advice'))
    assert specs.resolve(paper, 5, 'no_advice')[0] == 1


def test_sharing_can_be_switched_off():
    separate = specs.build_experiments(Settings(share_identical_conditions=False))
    assert specs.resolve(separate, 5, 'peers_only')[0] == 5


def test_runs_override_reaches_every_condition():
    e = specs.build_experiments(Settings(runs_team=7, runs_single=3, expert_runs=(1, 2, 3)))
    assert e[1].conditions[0].runs == 7 and e[3].conditions[1].runs == 3
    assert e[5].conditions[0].experts[0].name == 'expert_S-NR_1'


def test_bad_settings_are_refused_naming_the_problem():
    with pytest.raises(ValueError, match='trials'):
        Settings(trials=0)
    with pytest.raises(ValueError, match='expert_runs'):
        Settings(expert_runs=(50, 10, 100))
    with pytest.raises(ValueError, match='experts_per'):
        Settings(experts_per='run')
    with pytest.raises(ValueError, match='seed'):
        Settings(seed=-1)
    with pytest.raises(ValueError, match='moving_average_mode'):
        StatsSettings(moving_average_mode='forward')
    with pytest.raises(ValueError, match='mechanism'):
        specs.ConditionSpec('x', 'x', ('S-NR',), 'magic', False, (), 1)
    with pytest.raises(ValueError, match='robot type'):
        specs.ConditionSpec('x', 'x', ('Q-NR',), 'none', False, (), 1)


def test_a_shared_condition_must_really_be_identical():
    e = specs.build_experiments(Settings())
    broken = specs.ConditionSpec('peers_only', 'x', ('S-NR',) * 4, 'preference', True, (), 5,
                                 (1, 'preference_advice'))
    e[5] = specs.ExperimentSpec(5, 't', (broken,))
    with pytest.raises(ValueError, match='differ'):
        specs.resolve(e, 5, 'peers_only')
