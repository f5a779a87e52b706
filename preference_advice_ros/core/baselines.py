"""Budgeted action-advising baselines behind the same `Adviser` protocol (experiment 7).

Beside Preference Advice and Advice Exchange (core/advice.py), five mechanisms from the
action-advising literature, each with a communication budget:

- Torrey & Taylor (2013), "Teaching on a budget": a teacher gives its greedy action
  pi_T(s) = argmax_a Q_T(s, a), at most `budget` times in a trial.
  - `EarlyAdvising`: at every step until the budget is spent.
  - `ImportanceAdvising`: only where I(s) = max_a Q_T(s, a) - min_a Q_T(s, a) >=
    `importance_threshold`.
  - `MistakeCorrecting`: only where I(s) >= the threshold AND the student's intended action
    (drawn from its own policy) differs from pi_T(s); otherwise the student does what it
    intended.
- da Silva, Glatt & Costa (2017), ad hoc advising among peers that learn at once: the
  advisee asks with P_ask = (1 + v_a)^-sqrt(n_o(s)) while its asking budget lasts; each
  adviser asked gives its greedy action with P_give = 1 - (1 + v_b)^-Psi(s) while its giving
  budget lasts; the advisee follows the action most advisers gave (ties at random).
  - `AdHocVisit`: Psi(s) = sqrt(n_m(s)).
  - `AdHocTD`: Psi(s) = sqrt(n_m(s)) |max_a Q_m(s, a) - min_a Q_m(s, a)|.
  n_o(s) is the advisee's visits of s before this step (v_t(s) - 1; v_t counts the current
  visit, paper section 3.2), n_m(s) the adviser's (`adviser_visits`).

The mechanism lives in the advisee, as Preference Advice does: advisers are only read, and
every draw comes from the advisee's own generator. So a teacher's budget is the advice this
advisee may receive from its teachers in a trial, and an ad hoc adviser's giving budget is
counted by each advisee for that adviser (one advisee per teacher in experiment 3's set-up,
where this is exactly the papers' rule). Budgets last the whole trial (they are kept across
runs and in checkpoints); the per-run counters are those of every mechanism:
`polls` = advisers asked (one request and one answer each, the same count as Preference
Advice's), `accepts` = advice followed, `requested_steps` / `accepted_steps` the steps with
at least one of each. Communication is compared on these for every method.

Advice is followed by sampling the action from a distribution that puts all its mass on it.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Sequence
from typing import Any

import numpy as np

from preference_advice_ros.core import kernels as _k
from preference_advice_ros.core.advice import Decision, RandomSource, _Counters
from preference_advice_ros.core.interfaces import Advice, Adviser, ExchangeStats
from preference_advice_ros.core.params import BudgetedAdviceParams


def adviser_visits(adviser: Adviser, state: int) -> int | None:
    """n_m(s): the adviser's visits of `state`, or None when it cannot say (a remote one).

    An adviser says through `visit_count(state)`; a `RobotAgent` (or anything with a
    `learner`) through its learner's v_t(s).
    """
    count = getattr(adviser, 'visit_count', None)
    if count is not None:
        visits_said: int | None = count(state)
        return visits_said
    learner = getattr(adviser, 'learner', None)
    visits = getattr(learner, 'temperature_visits', None)
    return None if visits is None else int(visits[state])


def greedy_action(advice: Advice) -> int:
    """pi_T(s): the adviser's greedy action, argmax Q (its levels when it sends no Q).

    Ties go to the first action (deterministic: advisers draw nothing).
    """
    values = advice.q_values if advice.q_values else advice.preferences
    return int(np.argmax(np.asarray(values)))


def importance(advice: Advice, adviser: str) -> float:
    """I(s) = max_a Q(s, a) - min_a Q(s, a) of the adviser's answer (Torrey & Taylor).

    Raises:
        ValueError: If the adviser sent no Q values (importance needs them).
    """
    if not advice.q_values:
        raise ValueError(f'adviser {adviser!r} sent no Q values: importance (max Q - min Q) '
                         'needs them')
    return float(max(advice.q_values) - min(advice.q_values))


def _answers(state: int, advisers: Iterable[Adviser], polled: list[str],
             unavailable: list[str]) -> Iterator[tuple[Adviser, Advice]]:
    """Ask the advisers in order, lazily: yield each answer, noting who answered and who not."""
    for adviser in advisers:
        answer = adviser.advise(state)
        if answer is None:
            unavailable.append(adviser.name)
            continue
        polled.append(adviser.name)
        yield adviser, answer


def _one_hot(n: int, action: int) -> list[float]:
    p = [0.0] * n
    p[action] = 1.0
    return p


class _Budgeted(_Counters):
    """What the budgeted mechanisms share: params, the spent budget, persistence."""

    kind = ''
    needs_stats = False

    def __init__(self, n_actions: int, params: BudgetedAdviceParams | None = None) -> None:
        if isinstance(n_actions, bool) or not isinstance(n_actions, int) or n_actions < 2:
            raise ValueError(f'{self.kind}: n_actions must be an integer >= 2, got '
                             f'{n_actions!r}')
        if params is not None and not isinstance(params, BudgetedAdviceParams):
            raise ValueError(f'{self.kind}: params must be BudgetedAdviceParams, got '
                             f'{type(params).__name__}')
        self.n_actions = n_actions
        self.params = params if params is not None else BudgetedAdviceParams()
        self.relevance: dict[str, float] = {}  # no relevance: the common interface
        self.spent = 0
        self.begin_run()

    @property
    def budget_left(self) -> int:
        """Advice this advisee may still receive in the trial."""
        return self.params.budget - self.spent

    def _extra_state(self) -> dict[str, Any]:
        return {}

    def _load_extra(self, meta: dict[str, Any]) -> None:
        """Restore what `_extra_state` returned."""

    def state_dict(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """Return (metadata, arrays) for a checkpoint: counters, spent budget, params."""
        return {'counters': self.counters(), 'spent': self.spent,
                'params': self.params.to_dict(), **self._extra_state()}, {}

    def load_state(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        """Restore what `state_dict` returned."""
        spent = int(meta['spent'])
        if spent < 0:
            raise ValueError(f'{self.kind}: spent budget {spent} is negative')
        self._set_counters(meta['counters'])
        self.spent = spent
        self._load_extra(meta)

    def _advise(self, polled: list[str], unavailable: list[str], name: str,
                action: int) -> Decision:
        """Follow `name`'s advice `action`: spend one unit and count it."""
        self.spent += 1
        self.requested_steps += 1
        self.polls += len(polled)
        self.accepted_steps += 1
        self.accepts += 1
        return Decision(_one_hot(self.n_actions, action), True, 1, tuple(polled), (name,),
                        tuple(unavailable))

    def _no_advice(self, probs: Sequence[float], polled: list[str],
                   unavailable: list[str]) -> Decision:
        if polled:
            self.requested_steps += 1
            self.polls += len(polled)
        return Decision(probs, bool(polled), 0, tuple(polled), (), tuple(unavailable))


class EarlyAdvising(_Budgeted):
    """Torrey & Taylor's early advising: the teacher's action at every step while the budget lasts.

    The first available adviser (condition order: peers, then experts) is the teacher.
    """

    kind = 'early_advising'

    def decide(self, state: int, probs: Sequence[float], visits: int,
               advisers: Sequence[Adviser], rng: RandomSource,
               q_row: Sequence[float] | None = None,
               stats: ExchangeStats | None = None) -> Decision:
        """Follow the first available teacher's greedy action until the budget is spent."""
        if self.spent >= self.params.budget:
            return Decision(probs)
        polled: list[str] = []
        unavailable: list[str] = []
        for adviser, answer in _answers(state, advisers, polled, unavailable):
            return self._advise(polled, unavailable, adviser.name, greedy_action(answer))
        return self._no_advice(probs, polled, unavailable)


class ImportanceAdvising(_Budgeted):
    """Torrey & Taylor's importance advising: advise where I(s) >= the threshold.

    Every available adviser is asked; the most important one (largest I(s), the first on
    ties) advises when its I(s) reaches `importance_threshold`.
    """

    kind = 'importance_advising'

    def _best(self, state: int, advisers: Sequence[Adviser], polled: list[str],
              unavailable: list[str]) -> tuple[str, Advice, float] | None:
        best: tuple[str, Advice, float] | None = None
        for adviser, answer in _answers(state, advisers, polled, unavailable):
            value = importance(answer, adviser.name)
            if best is None or value > best[2]:
                best = (adviser.name, answer, value)
        return best

    def decide(self, state: int, probs: Sequence[float], visits: int,
               advisers: Sequence[Adviser], rng: RandomSource,
               q_row: Sequence[float] | None = None,
               stats: ExchangeStats | None = None) -> Decision:
        """Follow the most important teacher's greedy action if I(s) >= the threshold."""
        if self.spent >= self.params.budget:
            return Decision(probs)
        polled: list[str] = []
        unavailable: list[str] = []
        best = self._best(state, advisers, polled, unavailable)
        if best is not None and best[2] >= self.params.importance_threshold:
            return self._advise(polled, unavailable, best[0], greedy_action(best[1]))
        return self._no_advice(probs, polled, unavailable)


class MistakeCorrecting(ImportanceAdvising):
    """Torrey & Taylor's mistake correcting: advise where I(s) >= t and the student errs.

    The student draws its intended action from its own policy (one draw of its generator);
    the teacher sees it and advises only when pi_T(s) differs. Otherwise the student takes
    its intended action.
    """

    kind = 'mistake_correcting'

    def decide(self, state: int, probs: Sequence[float], visits: int,
               advisers: Sequence[Adviser], rng: RandomSource,
               q_row: Sequence[float] | None = None,
               stats: ExchangeStats | None = None) -> Decision:
        """Correct the intended action where it is not the important teacher's."""
        if self.spent >= self.params.budget:
            return Decision(probs)
        intended = int(_k.sample(np.asarray(probs, dtype=np.float64), float(rng.random())))
        polled: list[str] = []
        unavailable: list[str] = []
        best = self._best(state, advisers, polled, unavailable)
        if best is not None and best[2] >= self.params.importance_threshold:
            teacher = greedy_action(best[1])
            if teacher != intended:
                return self._advise(polled, unavailable, best[0], teacher)
        decision = self._no_advice(probs, polled, unavailable)
        decision.probabilities = _one_hot(self.n_actions, intended)
        return decision


class _AdHoc(_Budgeted):
    """da Silva et al.'s ad hoc advising: ask and give with probabilities that fall with visits.

    `spent` is the asking budget spent; `given[name]` the advice adviser `name` gave this
    advisee (its giving budget, counted here).
    """

    def __init__(self, n_actions: int, params: BudgetedAdviceParams | None = None) -> None:
        super().__init__(n_actions, params)
        self.given: dict[str, int] = {}

    def _extra_state(self) -> dict[str, Any]:
        return {'given': dict(self.given)}

    def _load_extra(self, meta: dict[str, Any]) -> None:
        given = {str(k): int(v) for k, v in meta.get('given', {}).items()}
        if any(v < 0 for v in given.values()):
            raise ValueError(f'{self.kind}: a negative giving budget spent in {given}')
        self.given = given

    def ask_probability(self, visits: int) -> float:
        """P_ask = (1 + v_a)^-sqrt(n_o(s)), n_o(s) = visits - 1 (the earlier visits)."""
        n = max(int(visits) - 1, 0)
        p: float = (1.0 + self.params.v_a) ** -math.sqrt(n)  # float ** float is typed Any
        return p

    def give_probability(self, psi: float) -> float:
        """P_give = 1 - (1 + v_b)^-Psi(s)."""
        p: float = 1.0 - (1.0 + self._v_b()) ** -psi
        return p

    def _v_b(self) -> float:
        raise NotImplementedError

    def confidence(self, advice: Advice, visits: int, adviser: str) -> float:
        """Psi(s) of an adviser."""
        raise NotImplementedError

    def decide(self, state: int, probs: Sequence[float], visits: int,
               advisers: Sequence[Adviser], rng: RandomSource,
               q_row: Sequence[float] | None = None,
               stats: ExchangeStats | None = None) -> Decision:
        """Ask (P_ask) while the asking budget lasts; follow the advisers' majority action."""
        p = self.params
        if self.spent >= p.budget or not advisers:
            return Decision(probs)
        if not rng.random() < self.ask_probability(visits):
            return Decision(probs)
        self.spent += 1  # an ask is spent whether or not anyone answers with advice
        polled: list[str] = []
        unavailable: list[str] = []
        votes: dict[int, list[str]] = {}
        # An adviser whose giving budget for this advisee is spent is not asked.
        askable = (a for a in advisers if self.given.get(a.name, 0) < p.budget)
        for adviser, answer in _answers(state, askable, polled, unavailable):
            name = adviser.name
            n_m = adviser_visits(adviser, state)
            if not n_m:  # unknown or never visited: it cannot be confident
                continue
            if rng.random() < self.give_probability(self.confidence(answer, n_m, name)):
                self.given[name] = self.given.get(name, 0) + 1
                votes.setdefault(greedy_action(answer), []).append(name)
        if polled:
            self.requested_steps += 1
            self.polls += len(polled)
        if not votes:
            return Decision(probs, bool(polled), 0, tuple(polled), (), tuple(unavailable))
        top = max(len(v) for v in votes.values())
        tied = sorted(a for a, v in votes.items() if len(v) == top)
        action = tied[min(int(rng.random() * len(tied)), len(tied) - 1)] if len(tied) > 1 \
            else tied[0]
        givers = tuple(n for a in sorted(votes) for n in votes[a])
        self.accepted_steps += 1
        self.accepts += len(givers)
        return Decision(_one_hot(self.n_actions, action), True, len(givers), tuple(polled),
                        givers, tuple(unavailable))


class AdHocVisit(_AdHoc):
    """AdHocVisit: Psi(s) = sqrt(n_m(s)), the adviser's visits of s."""

    kind = 'adhoc_visit'

    def _v_b(self) -> float:
        return self.params.v_b_visit

    def confidence(self, advice: Advice, visits: int, adviser: str) -> float:
        """Psi_visit(s) = sqrt(n_m(s))."""
        return math.sqrt(visits)


class AdHocTD(_AdHoc):
    """AdHocTD: Psi(s) = sqrt(n_m(s)) |max_a Q_m(s, a) - min_a Q_m(s, a)|."""

    kind = 'adhoc_td'

    def _v_b(self) -> float:
        return self.params.v_b_td

    def confidence(self, advice: Advice, visits: int, adviser: str) -> float:
        """Psi_TD(s) = sqrt(n_m(s)) I(s)."""
        return math.sqrt(visits) * importance(advice, adviser)


#: The budgeted mechanisms by their core name.
BASELINES: dict[str, type[_Budgeted]] = {
    cls.kind: cls for cls in (EarlyAdvising, ImportanceAdvising, MistakeCorrecting, AdHocTD,
                              AdHocVisit)}
