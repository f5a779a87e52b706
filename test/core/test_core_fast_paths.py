"""The embedded runner's fast paths give the bits of the per-robot path a ROS robot takes.

Local advisers (read from their tables in one compiled call, the relevance kept in the
kernel's buffer between decisions, the Decision built only when asked for) against the same
advisers asked one by one through the Adviser protocol; the compiled learn phase against the
validating `TabularLearner.update`; NoAdvice's compiled act against the learner's policy and
a draw of its own.
"""

from __future__ import annotations

import numpy as np
import pytest

from preference_advice_ros.core.agent import RobotAgent
from preference_advice_ros.core.interfaces import Advice
from preference_advice_ros.core.params import LearnerParams, PreferenceAdviceParams
from preference_advice_ros.core.seeding import RandomStream

N_STATES = 40


class Remote:
    """An adviser seen only through `advise` (as a robot behind a ROS service is)."""

    def __init__(self, agent: RobotAgent) -> None:
        self.name = agent.name
        self._agent = agent

    def advise(self, state: int) -> Advice | None:
        return self._agent.learner.advice(state)


def _team(params: LearnerParams, mechanism: str = 'preference_advice') -> list[RobotAgent]:
    mech = PreferenceAdviceParams(epsilon=0.3) if mechanism == 'preference_advice' else None
    return [RobotAgent(f'robot_{i}', 'S-NR', N_STATES, 4, mechanism, params, seed=10 + i,
                       mechanism_params=mech) for i in range(4)]


def _signature(agent: RobotAgent) -> tuple:
    d = agent.last_decision
    assert d is not None
    return (list(d.probabilities), d.requested, d.accepted, d.polled, d.accepted_by,
            d.unavailable)


@pytest.mark.parametrize('params', [LearnerParams(),
                                    LearnerParams(alpha_visits='rcisl', visit_count='updates'),
                                    LearnerParams(alpha_visits='state_action')])
def test_lockstep_team_with_local_advisers_equals_advisers_asked_one_by_one(
        params: LearnerParams) -> None:
    local, remote = _team(params), _team(params)
    advisers_local = [[a for a in local if a is not b] for b in local]  # as EmbeddedTeam
    advisers_remote = [[Remote(a) for a in remote if a is not b] for b in remote]
    world = np.random.default_rng(1)
    for run in range(3):
        for team in (local, remote):
            for agent in team:
                agent.begin_run()
        states = world.integers(0, N_STATES, 4).tolist()
        rewards: list[float | None] = [None] * 4
        for step in range(300):
            terminal = [bool(world.random() < 0.02) for _ in range(4)]
            for i in range(4):
                local[i].learn(states[i], rewards[i], terminal[i])
                remote[i].learn(states[i], rewards[i], terminal[i])
            if step == 150 and run == 1:  # a write from outside between decisions
                for team in (local, remote):
                    team[0].mechanism.relevance['robot_2'] = 0.25
            for i in range(4):
                a = local[i].act(states[i], advisers_local[i])
                assert a == remote[i].act(states[i], advisers_remote[i])
                if step % 7 == 0:  # some records are built, most never are
                    assert _signature(local[i]) == _signature(remote[i])
                if step % 50 == 0:
                    assert list(local[i].mechanism.relevance.items()) == list(
                        remote[i].mechanism.relevance.items())
            states = world.integers(0, N_STATES, 4).tolist()
            rewards = world.choice([-1.0, 0.0, 0.5, 10.0], 4).tolist()
        for x, y in zip(local, remote, strict=True):
            assert x.end_run() == y.end_run()  # counters, relevance in first-seen order
    for x, y in zip(local, remote, strict=True):
        for name, array in x.learner.state_arrays().items():
            assert array.tobytes() == y.learner.state_arrays()[name].tobytes(), name
        assert x.mechanism.meta_q.tobytes() == y.mechanism.meta_q.tobytes()
        assert x.rng.random() == y.rng.random()


def test_a_relevance_held_across_decisions_reads_the_current_omega() -> None:
    local, remote = _team(LearnerParams()), _team(LearnerParams())
    held = local[0].mechanism.relevance
    proxies = [Remote(a) for a in remote[1:]]
    for s in range(200):
        local[0].act(s % N_STATES, local[1:])
        remote[0].act(s % N_STATES, proxies)
        if s % 40 == 39:
            assert dict(held) == dict(remote[0].mechanism.relevance)
            assert list(held) == list(remote[0].mechanism.relevance)
            assert held.get('robot_1') == remote[0].mechanism.relevance.get('robot_1')


def test_the_compiled_learn_phase_equals_the_validating_update() -> None:
    for params in (LearnerParams(), LearnerParams(alpha_visits='rcisl'),
                   LearnerParams(visit_count='updates')):
        agent = RobotAgent('robot_0', 'S-NR', N_STATES, 4, 'none', params, seed=1)
        twin = RobotAgent('robot_0', 'S-NR', N_STATES, 4, 'none', params, seed=1)
        rng = np.random.default_rng(2)
        state = 0
        agent.learn(state, None, False)
        twin.learner.count_visit(state)
        for _ in range(2000):
            action = agent.act(state)
            nxt, reward = int(rng.integers(0, N_STATES)), float(rng.normal())
            terminal = bool(rng.random() < 0.05)
            agent.learn(nxt, reward, terminal)
            twin.learner.update(state, action, reward, nxt, terminal)
            if not terminal:
                twin.learner.count_visit(nxt)
            state = nxt if not terminal else 0
            if terminal:
                agent.learn(state, None, False)
                twin.learner.count_visit(state)
        for name, array in agent.learner.state_arrays().items():
            assert array.tobytes() == twin.learner.state_arrays()[name].tobytes(), name


def test_no_advice_acts_from_its_policy_with_its_own_next_number() -> None:
    agent = RobotAgent('robot_0', 'S-NR', N_STATES, 4, 'none', seed=5)
    rng = np.random.default_rng(3)
    agent.learner.q[:] = rng.choice([0.0, 0.5, 1.0, 3.0], agent.learner.q.shape)
    agent.learner.visits[:] = rng.integers(0, 30, N_STATES)
    stream = RandomStream(5)
    for s in rng.integers(0, N_STATES, 500).tolist():
        p = agent.learner.probabilities(s)
        u, total, expected = stream.random(), 0.0, 3
        for index, x in enumerate(p):
            total += x
            if u < total:
                expected = index
                break
        assert agent.act(s) == expected
        assert list(agent.last_decision.probabilities) == p
