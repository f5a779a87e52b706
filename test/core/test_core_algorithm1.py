"""The compiled decisions against the executable specification (core/algorithm1.py).

Before every act of a robot, the spec predicts the step from copies of what the robot holds
(its p_o(s) and v_t(s), the meta-MDP table, the relevance, its generator's position); then
the robot acts (the compiled Algorithm 1: local advisers read from their tables in one call,
or advisers asked one by one through the Adviser protocol as over ROS) and every part of the
decision must be the spec's: the action, the advisers polled, accepted and unavailable, the
advisers actually asked, the probabilities, the relevance, each meta-MDP update and the
table after it, the counters and the numbers drawn. The other mechanisms' steps are checked
the same way: their own rule on copies, then the action drawn from its probabilities.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest
import yaml

from preference_advice_ros.core import algorithm1
from preference_advice_ros.core.agent import RobotAgent
from preference_advice_ros.core.corruption import corrupt
from preference_advice_ros.core.interfaces import Advice
from preference_advice_ros.core.mechanisms import make_mechanism
from preference_advice_ros.core.params import (
    BudgetedAdviceParams,
    LearnerParams,
    PreferenceAdviceParams,
)
from preference_advice_ros.core.seeding import RandomStream

N_STATES = 30
PROFILE = yaml.safe_load((Path(__file__).parents[2] / 'config' / 'profiles' / 'rcisl.yaml'
                          ).read_text())
RCISL_LEARNER = LearnerParams.from_mapping(PROFILE['learner'])
RCISL_ADVICE = PreferenceAdviceParams.from_mapping(PROFILE['preference_advice'])
ADVICE_OPTIONS = {
    'paper': PreferenceAdviceParams(),
    'rcisl': RCISL_ADVICE,
    # More exploration, coarse meta states (they repeat within a step) and the other alpha.
    'coarse': PreferenceAdviceParams(epsilon=0.4, psi_bins=3, experience_bins=2,
                                     meta_alpha='including_current', rho=0.5, delta=0.7),
}
LEARNERS = {'paper': LearnerParams(), 'rcisl': RCISL_LEARNER,
            'mix': LearnerParams(temperature='mix', alpha_visits='state_action')}

class Asked:
    """An adviser seen only through `advise`, recording every question (and maybe absent)."""

    def __init__(self, inner: object, absent_every: int = 0) -> None:
        self.name = inner.name  # type: ignore[attr-defined]
        self.inner = inner
        self.absent_every = absent_every
        self.asked: list[int] = []

    def advise(self, state: int) -> Advice | None:
        self.asked.append(state)
        if self.absent_every and state % self.absent_every == 0:
            return None
        return self.inner.advise(state)  # type: ignore[attr-defined]


def _randomise(agent: RobotAgent, rng: np.random.Generator) -> None:
    """A partly learned table with ties, and for Preference Advice a meta-MDP with ties."""
    learner = agent.learner
    learner.q[:] = rng.choice([0.0, 0.5, 1.0, 3.0, 7.5], learner.q.shape)
    learner.visits[:] = rng.integers(0, 40, N_STATES)
    if learner.updates is not None:
        learner.updates[:] = rng.integers(0, 40, N_STATES)
    mech = agent.mechanism
    if hasattr(mech, 'meta_q'):
        mech.meta_q[:] = rng.choice([0.0, 1.0, 2.0, 4.0], mech.meta_q.shape)
        mech.meta_n[:] = rng.integers(0, 5, mech.meta_n.shape)


def _stream_copy(agent: RobotAgent) -> RandomStream:
    stream = RandomStream(0)
    stream.set_state(agent.rng.get_state())
    return stream


def _answer(adviser: object, state: int) -> algorithm1.Answer:
    advice = adviser.advise(state)  # type: ignore[attr-defined]
    return None if advice is None else (np.array(advice.preferences), advice.confidence)


def _check_preference_advice(agent: RobotAgent, state: int, advisers: Sequence[object],
                             spec_advisers: Sequence[object]) -> algorithm1.Step:
    """The spec's step on copies, then the robot's act; every part must agree."""
    mech = agent.mechanism
    names = [a.name for a in advisers]  # type: ignore[attr-defined]
    before = dict(mech.relevance)
    omega = [before.get(name, 0.0) for name in names]
    meta = algorithm1.MetaMDP(mech.meta_q.copy(), mech.meta_n.copy())
    stream = _stream_copy(agent)
    counters = mech.counters()
    spec_asked: list[int] = []

    def ask(j: int) -> algorithm1.Answer:
        spec_asked.append(j)
        return _answer(spec_advisers[j], state)

    learner = agent.learner
    step = algorithm1.decide(learner.probabilities(state),
                             int(learner.temperature_visits[state]), ask, omega, meta,
                             mech.params, stream.random)
    asked_before = [len(getattr(a, 'asked', ())) for a in advisers]
    action = agent.act(state, advisers)
    decision = agent.last_decision
    assert action == step.action
    assert list(decision.probabilities) == step.probabilities
    assert decision.polled == tuple(names[j] for j in step.polled)
    assert decision.accepted_by == tuple(names[j] for j in step.accepted)
    assert decision.unavailable == tuple(names[j] for j in step.unavailable)
    assert decision.requested == bool(step.polled)
    if all(isinstance(a, Asked) for a in advisers):  # lazy: asked only when reached
        asked = [j for j, a in enumerate(advisers) for _ in a.asked[asked_before[j]:]]
        assert sorted(asked) == sorted(spec_asked)
    assert mech.meta_updates() == step.meta_updates
    assert mech.meta_q.tobytes() == meta.q.tobytes()
    assert mech.meta_n.tolist() == meta.n.tolist()
    after = mech.relevance
    for j, name in enumerate(names):
        if j in step.polled or name in before:
            assert after[name] == step.relevance[j], name
        else:
            assert name not in after
    assert mech.counters() == {
        'requested_steps': counters['requested_steps'] + bool(step.polled),
        'accepted_steps': counters['accepted_steps'] + bool(step.accepted),
        'polls': counters['polls'] + len(step.polled),
        'accepts': counters['accepts'] + len(step.accepted)}
    assert agent.rng.random() == stream.random()  # the same numbers drawn
    return step


def _team(mechanism: str, learner: LearnerParams, seed: int, size: int = 5,
          mechanism_params: object = None) -> list[RobotAgent]:
    team = [RobotAgent(f'robot_{i}', 'S-NR', N_STATES, 4, mechanism, learner,
                       seed=seed * 10 + i, mechanism_params=mechanism_params)
            for i in range(size)]
    rng = np.random.default_rng(seed)
    for agent in team:
        _randomise(agent, rng)
    return team


@pytest.mark.parametrize('learner', sorted(LEARNERS))
@pytest.mark.parametrize('options', sorted(ADVICE_OPTIONS))
def test_preference_advice_decides_as_algorithm_1(options: str, learner: str) -> None:
    """Local advisers (one compiled call) and asked ones, 0 to 4 of them, some absent."""
    params = ADVICE_OPTIONS[options]
    polled = accepted = ceased_at_once = 0
    for seed in range(3):
        team = _team('preference_advice', LEARNERS[learner], seed, mechanism_params=params)
        rng = np.random.default_rng(100 + seed)
        for agent in team:  # relevance with ties and without
            agent.mechanism.relevance = {
                a.name: float(rng.choice([0.0, 0.0, 0.5, -0.25, 0.9]))
                for a in team if a is not agent and rng.random() < 0.7}
        for _ in range(60):
            state = int(rng.integers(0, N_STATES))
            for i, agent in enumerate(team):
                others = [a for a in team if a is not agent]
                m = int(rng.integers(0, len(others) + 1))
                chosen = [others[j] for j in rng.permutation(len(others))[:m]]
                if rng.random() < 0.5:  # the embedded runner's local advisers
                    step = _check_preference_advice(agent, state, chosen, chosen)
                else:  # asked one by one; one in three of them absent in some states
                    asked = [Asked(a, 3 if k % 3 == 1 else 0) for k, a in enumerate(chosen)]
                    step = _check_preference_advice(agent, state, asked, asked)
                polled += len(step.polled)
                accepted += len(step.accepted)
                ceased_at_once += not step.meta_updates or (
                    len(step.meta_updates) == 1 and not step.polled)
                agent.learn(int(rng.integers(0, N_STATES)), float(rng.normal()),
                            bool(rng.random() < 0.1))
                if i == 0:  # the meta-MDP's own choices differ across agents and steps
                    agent.mechanism.meta_q[:] += rng.choice([0.0, 1.0], 1)
    # Every branch of Algorithm 1 was taken.
    assert polled > 100 and accepted > 20 and ceased_at_once > 20


@pytest.mark.parametrize('kind', ['liar', 'random', 'frozen'])
def test_preference_advice_with_corrupted_advisers_decides_as_algorithm_1(kind: str) -> None:
    """Twin wrappers of the same advisers: one set for the robot, one for the spec."""
    params = PreferenceAdviceParams(epsilon=0.3)
    team = _team('preference_advice', LearnerParams(), 7, mechanism_params=params)
    advisee, honest = team[0], team[1:]

    def wrapped() -> list[Asked]:
        return [Asked(corrupt(a, kind, 5 + k) if kind == 'random' else corrupt(a, kind))
                for k, a in enumerate(honest)]

    mine, spec = wrapped(), wrapped()
    rng = np.random.default_rng(8)
    for step in range(400):
        state = int(rng.integers(0, N_STATES))
        _check_preference_advice(advisee, state, mine, spec)
        advisee.learn(int(rng.integers(0, N_STATES)), float(rng.normal()), False)
        if step % 50 == 49:  # the frozen snapshot keeps its tables; the advisers learn on
            for a in honest:
                _randomise(a, rng)
    assert [a.asked for a in mine] == [a.asked for a in spec]


def _check_other(agent: RobotAgent, state: int, advisers: Sequence[object]) -> None:
    """A mechanism's own rule on copies, then the action drawn from its probabilities."""
    twin = copy.deepcopy(agent.mechanism)
    stream = _stream_copy(agent)
    learner = agent.learner
    p_o = learner.probabilities(state)
    visits = int(learner.temperature_visits[state])
    if twin.needs_stats:
        decision = twin.decide(state, p_o, visits, advisers, stream, learner.q_row(state),
                               agent.exchange.stats())
    else:
        decision = twin.decide(state, p_o, visits, advisers, stream)
    expected = algorithm1.act(decision.probabilities, stream.random)
    assert agent.act(state, advisers) == expected
    mine = agent.last_decision
    assert (list(mine.probabilities), mine.polled, mine.accepted_by, mine.unavailable) == (
        list(decision.probabilities), decision.polled, decision.accepted_by,
        decision.unavailable)
    assert agent.mechanism.counters() == twin.counters()
    assert agent.rng.random() == stream.random()


@pytest.mark.parametrize('kind', ['none', 'advice_exchange', 'early_advising',
                                  'importance_advising', 'mistake_correcting', 'adhoc_td',
                                  'adhoc_visit'])
def test_every_other_mechanism_acts_as_its_rule_then_the_draw(kind: str) -> None:
    params = BudgetedAdviceParams(budget=150, importance_threshold=2.0) if kind not in (
        'none', 'advice_exchange') else None
    team = [RobotAgent(f'robot_{i}', 'S-NR', N_STATES, 4, make_mechanism(kind, 4, params),
                       LearnerParams(), seed=40 + i) for i in range(4)]
    rng = np.random.default_rng(9)
    for agent in team:
        _randomise(agent, rng)
    advised = 0
    for _run in range(4):  # Advice Exchange advises from the second run on
        for agent in team:
            agent.begin_run()
        for _ in range(60):
            state = int(rng.integers(0, N_STATES))
            for agent in team:
                agent.learn(state, float(rng.normal()) if agent.steps else None, False)
            for agent in team:
                _check_other(agent, state, [a for a in team if a is not agent])
                advised += bool(agent.last_decision.accepted)
        for agent in team:
            agent.end_run()
    assert advised > 0 or kind == 'none'



def test_more_local_advisers_than_table_arguments_decide_as_algorithm_1() -> None:
    """Seven local advisers: beyond `decide_with_tables`' arguments, the tuple entry point."""
    params = PreferenceAdviceParams(epsilon=0.2)
    team = _team('preference_advice', LearnerParams(), 11, size=8, mechanism_params=params)
    rng = np.random.default_rng(12)
    polled = 0
    for _ in range(150):
        state = int(rng.integers(0, N_STATES))
        for agent in team[:3]:
            others = [a for a in team if a is not agent]
            polled += len(_check_preference_advice(agent, state, others, others).polled)
            agent.learn(int(rng.integers(0, N_STATES)), float(rng.normal()), False)
    assert polled > 300


def test_a_deep_copied_learner_has_tables_of_its_own() -> None:
    agent = _team('none', RCISL_LEARNER, 13, size=1)[0]
    learner = agent.learner
    snapshot = copy.deepcopy(learner)
    before = {name: a.copy() for name, a in learner.state_arrays().items()}
    for name, array in snapshot.state_arrays().items():
        assert array.tobytes() == before[name].tobytes()
        assert not np.shares_memory(array, learner.tables)
    for _ in range(50):  # the copy learns; the original does not change
        snapshot.update(3, 1, 2.0, 4, False)
        snapshot.count_visit(4)
    for name, array in learner.state_arrays().items():
        assert array.tobytes() == before[name].tobytes(), name
    assert snapshot.q[3, 1] != learner.q[3, 1]
    assert snapshot.advice(3).preferences != learner.advice(3).preferences
