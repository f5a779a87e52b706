"""The convergence guarantee, shown: on a small stochastic MDP with a known optimal policy a
Q-learning advisee taking advice from an adversarial adviser still ends with the optimal
greedy policy, and a good adviser gets it there in fewer steps than no advice."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from preference_advice_ros.core.agent import RobotAgent
from preference_advice_ros.core.params import LearnerParams
from preference_advice_ros.core.seeding import derive

N_STATES, N_ACTIONS, GOAL = 5, 4, 4
GAMMA = 0.7
# In every state the roles of the 4 actions are shuffled so that ties (argmax -> action 0)
# cannot look optimal by accident: role 0 advances w.p. 0.8, role 1 w.p. 0.4 (else back),
# role 2 stays, role 3 goes back.
ROLES = np.array([np.random.default_rng(derive(0, 'roles', s)).permutation(4)
                  for s in range(N_STATES)])
# sigma = 0.6 (the paper uses 0.9): alpha = 1 / (1 + v(s))^sigma decays per *state*, so with
# 0.9 a rarely tried action's Q moves very slowly and the (asymptotic) guarantee needs far
# more steps than a unit test should take; the guarantee itself does not depend on sigma.
PARAMS = LearnerParams(gamma=GAMMA, sigma=0.6)


def transitions(s: int, a: int) -> list[tuple[float, int]]:
    role = ROLES[s][a]
    up, down = min(s + 1, GOAL), max(s - 1, 0)
    return {0: [(0.8, up), (0.2, s)], 1: [(0.4, up), (0.6, down)], 2: [(1.0, s)],
            3: [(1.0, down)]}[int(role)]


def reward(s_next: int) -> float:
    return 1.0 if s_next == GOAL else 0.0


def optimal_q() -> np.ndarray:
    q = np.zeros((N_STATES, N_ACTIONS))
    for _ in range(2000):
        v = q.max(axis=1)
        v[GOAL] = 0.0
        q = np.array([[sum(p * (reward(s2) + GAMMA * v[s2]) for p, s2 in transitions(s, a))
                       for a in range(N_ACTIONS)] for s in range(N_STATES)])
    return q


Q_STAR = optimal_q()
OPTIMAL = Q_STAR[:GOAL].argmax(axis=1)


def test_the_mdp_has_a_unique_optimal_policy() -> None:
    gaps = np.sort(Q_STAR[:GOAL], axis=1)
    assert np.all(gaps[:, -1] - gaps[:, -2] > 0.01)
    assert [ROLES[s][a] for s, a in enumerate(OPTIMAL)] == [0] * GOAL


def adviser(q: np.ndarray) -> RobotAgent:
    agent = RobotAgent('adviser', 'S-NR', N_STATES, N_ACTIONS, 'none', PARAMS)
    agent.learner.q[:] = q
    agent.learner.visits[:] = 10_000
    agent.freeze()
    return agent


def is_optimal(agent: RobotAgent) -> bool:
    q = agent.learner.q[:GOAL]
    best = q.max(axis=1, keepdims=True)
    unique = (q == best).sum(axis=1) == 1
    return bool(np.all(unique) and np.array_equal(q.argmax(axis=1), OPTIMAL))


def train(mechanism: str, advisers: list[RobotAgent], seed: int,
          max_steps: int) -> tuple[int | None, RobotAgent]:
    """Lockstep episodes from state 0; the step at which the greedy policy became optimal."""
    agent = RobotAgent('advisee', 'S-NR', N_STATES, N_ACTIONS, mechanism, PARAMS,
                       seed=derive(seed, 'advisee'))
    world = np.random.default_rng(derive(seed, 'world'))
    steps, reached = 0, None
    while steps < max_steps:
        agent.begin_run()
        state, r, done = 0, None, False
        for _ in range(100):
            agent.learn(state, r, done)
            if done:
                break
            action = agent.act(state, advisers)
            u, total = world.random(), 0.0
            s2 = transitions(state, action)[-1][1]
            for p, candidate in transitions(state, action):
                total += p
                if u < total:
                    s2 = candidate
                    break
            state, r, done = s2, reward(s2), s2 == GOAL
            steps += 1
            if reached is None and is_optimal(agent):
                reached = steps
        else:
            agent.learn(state, r, done)
        agent.end_run()
    return reached, agent


def test_adversarial_adviser_cannot_prevent_the_optimal_policy() -> None:
    worst = adviser(-Q_STAR)  # prefers the worst action everywhere
    for seed in range(6):
        _, agent = train('preference_advice', [worst], seed, 30_000)
        assert is_optimal(agent), f'seed {seed}: {agent.learner.q[:GOAL].argmax(axis=1)}'


def test_adversarial_advice_was_really_taken() -> None:
    worst = adviser(-Q_STAR)
    agent = RobotAgent('advisee', 'S-NR', N_STATES, N_ACTIONS, 'preference_advice', PARAMS,
                       seed=1)
    agent.begin_run()
    accepted = 0
    for step in range(300):
        agent.learn(0, 0.0 if step else None, False)
        agent.act(0, [worst])
        accepted += agent.last_decision.accepted
    assert accepted > 0


@pytest.mark.slow
def test_good_adviser_reaches_the_optimal_policy_sooner() -> None:
    good = adviser(Q_STAR)
    with_advice, without = [], []
    for seed in range(10):
        reached_good, _ = train('preference_advice', [good], seed, 5_000)
        reached_none, _ = train('none', [], seed, 5_000)
        with_advice.append(reached_good if reached_good is not None else 5_000)
        without.append(reached_none if reached_none is not None else 5_000)
    test = stats.mannwhitneyu(with_advice, without, alternative='less')
    assert test.pvalue < 0.05, (with_advice, without)
    assert np.median(with_advice) < np.median(without)
