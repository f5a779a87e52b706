"""Algorithm 1 of the paper in plain Python: the executable specification of a decision.

The compiled `kernels.preference_advice` is what runs; this module says what it must do,
step by step as section 3.3 describes Algorithm 1, with Python control flow over the same
small compiled equations (kernels.py: eqs 9-11, 17, 19-22, the meta state, the
epsilon-greedy choice and the meta-MDP's Q-learning). test/core/test_core_algorithm1.py
checks the compiled path against it decision for decision. Nothing here runs in a trial.

Where the paper is silent, the rules are those of ../shared/notes/where-the-paper-is-silent.md
(marked "notes" below) and the options of `PreferenceAdviceParams` (docs/profiles.md).

Draws come from `draw()`, the advisee's own generator, in the order the compiled path takes
them: the meta-MDP's choices, the tie-breaking draws of the adviser order, the action last.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from preference_advice_ros.core import kernels as eq
from preference_advice_ros.core.kernels import ACCEPT, CEASE
from preference_advice_ros.core.params import PreferenceAdviceParams

Answer = tuple[np.ndarray, float] | None
"""An adviser's advice for s: (K_m(s), psi_m(s)) (eqs 9 and 19), or None if unavailable."""


@dataclass
class MetaMDP:
    """The advice mechanism's Q_A table and update counts, [states * 3] each (section 3.3)."""

    q: np.ndarray
    n: np.ndarray


@dataclass
class Step:
    """What Algorithm 1 did at one step.

    Attributes:
        probabilities: The probabilities the action is drawn from.
        action: The action drawn (None when the caller samples elsewhere).
        polled: Adviser slots polled, in polling order.
        accepted: Slots whose advice was accepted, in polling order.
        unavailable: Slots asked that gave no advice.
        relevance: omega (eq 22) after the step, per slot.
        meta_updates: (s_A, a_A, R_A, s_A') of every meta-MDP update, in order.
        draws: Numbers drawn from the advisee's generator.
    """

    probabilities: list[float]
    action: int | None = None
    polled: list[int] = field(default_factory=list)
    accepted: list[int] = field(default_factory=list)
    unavailable: list[int] = field(default_factory=list)
    relevance: list[float] = field(default_factory=list)
    meta_updates: list[tuple[int, int, float, int]] = field(default_factory=list)
    draws: int = 0


def epsilon_greedy(meta: MetaMDP, s_a: int, epsilon: float, draw: Callable[[], float]) -> int:
    """pi_A(s_A): a random meta action with probability epsilon, else the greedy one.

    Section 4: "actions are selected via a epsilon-greedy policy"; greedy ties at random
    (notes).
    """
    if draw() < epsilon:
        return eq.random_meta_action(draw())
    q0, q1, q2 = (float(x) for x in meta.q[3 * s_a:3 * s_a + 3])
    greedy = eq.greedy_meta_action(q0, q1, q2)
    return greedy if greedy >= 0 else eq.tied_meta_action(q0, q1, q2, draw())


def learn(meta: MetaMDP, params: PreferenceAdviceParams, s_a: int, a_a: int, reward: float,
          s_next: int, step: Step) -> None:
    """pi_A is learnt by Q-learning, eq 4 (section 3.3), alpha = 1 / (offset + n) (notes)."""
    i = 3 * s_a + a_a
    offset = 1 if params.meta_alpha == 'earlier' else 2
    best_next = max(meta.q[3 * s_next], max(meta.q[3 * s_next + 1], meta.q[3 * s_next + 2]))
    meta.q[i] = eq.meta_q_learning(float(meta.q[i]), reward, params.gamma_a, float(best_next),
                                   int(offset + meta.n[i]))
    meta.n[i] += 1
    step.meta_updates.append((s_a, a_a, reward, s_next))


def polling_order(omega: Sequence[float], draw: Callable[[], float]) -> list[int]:
    """"Advisers are then selected in the order of most to least similar" (omega, eq 22).

    Ties are broken at random (notes): one draw per adviser when any two omega are equal.
    """
    m = len(omega)
    tied = any(omega[i] == omega[j] for j in range(m) for i in range(j))
    draws = [draw() for _ in range(m)] if tied and m > 1 else [0.0] * m
    return sorted(range(m), key=lambda j: (-omega[j], draws[j], j))


def decide(p_o: Sequence[float], visits: float, ask: Callable[[int], Answer],
           omega: list[float], meta: MetaMDP, params: PreferenceAdviceParams,
           draw: Callable[[], float], sample: bool = True) -> Step:
    """One step of Algorithm 1 for an advisee in state s.

    Args:
        p_o: The advisee's own probabilities p_o(s) (eqs 6, 16 with the floor).
        visits: v_t(s).
        ask: Polls adviser slot j for its advice at s (only when the algorithm goes on to
            it: polling is lazy).
        omega: The relevance of each adviser slot (eq 22), updated in place.
        meta: The meta-MDP's table, updated in place.
        params: The mechanism's options.
        draw: The advisee's generator.
        sample: Draw the action from the final probabilities (the last draw).

    Returns:
        The step's record.
    """
    drawn = [0]

    def counted() -> float:
        drawn[0] += 1
        return draw()

    step = Step(list(p_o))
    n = len(p_o)
    pb, eb = params.psi_bins, params.experience_bins
    v = max(1.0, float(visits))  # eq 17 needs v_t(s) >= 1 (notes)
    exp_bin = eq.experience_bin(v, eb)  # gamma = 1 / v_t(s)
    # The advisee's preference levels K_o (eq 9) and confidence psi_o (eq 19).
    p_cur = np.asarray(p_o, dtype=np.float64).copy()
    k_cur = np.empty(n)
    psi_cur = eq.preference_levels(p_cur, k_cur)

    def more(psi_m: float, psi_o: float) -> bool:  # the meta state's psi_m bit
        return psi_m > psi_o if params.strict_confidence else psi_m >= psi_o

    # "the first state consists of s_A = {psi_o, 1, gamma}": optimistic, an adviser with
    # stronger confidence is assumed available; "If the selected action is cease, then the
    # agent does not request any advice at the current time step."
    s_a = eq.meta_state(psi_cur, True, exp_bin, pb, eb)
    if epsilon_greedy(meta, s_a, params.epsilon, counted) == CEASE:
        learn(meta, params, s_a, CEASE, eq.advice_reward(False, psi_cur, psi_cur, 1.0), s_a,
              step)  # eq 20 for cease; it stays in s_A (notes)
        return _finish(step, p_cur, k_cur, omega, params, counted, sample, drawn)
    order = polling_order(omega, counted)
    answers: dict[int, tuple[np.ndarray, float]] = {}

    def next_adviser(position: int) -> tuple[int, int]:
        """The next available adviser in the order from `position` on (-1: none left)."""
        while position < len(order):
            j = order[position]
            position += 1
            answer = ask(j)
            if answer is None:
                step.unavailable.append(j)
                continue
            answers[j] = (np.asarray(answer[0], dtype=np.float64), float(answer[1]))
            step.polled.append(j)
            return j, position
        return -1, position

    # "Otherwise, an adviser is polled for its advice, a new state s_A is formed".
    slot, position = next_adviser(0)
    if slot < 0:
        return _finish(step, p_cur, k_cur, omega, params, counted, sample, drawn)
    psi_first = psi_cur  # the baseline of eq 20 with reward_baseline 'initial'
    s_a = eq.meta_state(psi_cur, more(answers[slot][1], psi_cur), exp_bin, pb, eb)
    while True:
        k_m, psi_m = answers[slot]
        # "the mechanism chooses between accept, skip, and cease".
        a_a = epsilon_greedy(meta, s_a, params.epsilon, counted)
        # "The similarity measure is updated ... each time the adviser is polled" (eqs 21, 22).
        beta = eq.similarity(k_m, k_cur, params.clip_similarity)
        omega[slot] = eq.relevance(omega[slot], beta, params.rho)
        psi_base = psi_first if params.reward_baseline == 'initial' else psi_cur
        if a_a == ACCEPT:
            # "the advisee's preference levels are updated with (10)", lambda of eq 17.
            k_hat = np.empty(n)
            eq.combine(k_cur, k_m, eq.influence(k_cur, v), k_hat)
            p_hat = np.empty(n)
            eq.advised_probabilities(k_hat, False, p_hat)  # eq 11
            psi_hat = (eq.level_confidence(k_hat) if params.psi_hat == 'k_hat'
                       else eq.confidence(p_hat))  # "psi_hat is found with (19)"
            reward = eq.advice_reward(True, psi_base, psi_hat, params.delta)  # eq 20
            step.accepted.append(slot)
        else:  # skip ignores the advice, cease rejects it: eq 20's "otherwise"
            k_hat, p_hat, psi_hat = k_cur, p_cur, psi_cur
            reward = eq.advice_reward(False, psi_base, psi_base, 1.0)
        # accept and skip ask the next adviser; cease asks no more this step.
        following = -1
        if a_a != CEASE:
            following, position = next_adviser(position)
        psi_next = answers[following][1] if following >= 0 else psi_m
        s_next = eq.meta_state(psi_hat, more(psi_next, psi_hat), exp_bin, pb, eb)
        learn(meta, params, s_a, a_a, reward, s_next, step)
        k_cur, p_cur, psi_cur = k_hat, p_hat, psi_hat
        # "until either the cease action is selected or there are no more available
        # advisers".
        if following < 0:
            break
        s_a, slot = s_next, following
    return _finish(step, p_cur, k_cur, omega, params, counted, sample, drawn)


def _finish(step: Step, p: np.ndarray, k: np.ndarray, omega: list[float],
            params: PreferenceAdviceParams, draw: Callable[[], float], sample: bool,
            drawn: list[int]) -> Step:
    """The probabilities to act from (eq 11 flattened at every step, if so), the action."""
    if params.flatten_eq11:
        p = np.empty(len(p))
        eq.advised_probabilities(k, True, p)
    step.probabilities = p.tolist()
    if sample:
        step.action = eq.sample(p, draw())
    step.relevance = list(omega)
    step.draws = drawn[0]
    return step


def act(p_o: Sequence[float], draw: Callable[[], float]) -> int:
    """An advisee without advice: the action drawn from p_o(s) (eqs 6 and 16)."""
    return eq.sample(np.asarray(p_o, dtype=np.float64), draw())
