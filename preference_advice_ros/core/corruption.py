"""Adversarial and unreliable advisers: wrappers that corrupt an honest adviser's answers.

Experiment 6 (issue 15) asks whether Preference Advice survives a teammate whose answers are
wrong. The corruption is a wrapper around any `Adviser` (a peer in this process, a frozen
expert, a remote robot behind the ROS advice service), so it works the same in both backends:
a robot node gets it through its `advice_corruption` parameter and corrupts its own answers.

- `liar`: the adviser's preference levels negated in rank. Eq 9's levels lie in
  [-eps^2, (1 - eps)^2], so the plain negation -K leaves that range whenever the adviser
  prefers an action by more than eps (p > 2 eps); instead each action gets the level of its
  mirror in the adviser's ranking (the best action gets the worst action's level and so on),
  which is -K's order within eq 9's bounds. The liar recommends its worst action with the
  confidence of its honest answer (eq 19 depends only on the multiset of levels), so only
  relevance (eqs 21-22) can tell it apart. Its probabilities and Q values are mirrored the
  same way (Advice Exchange follows the mirrored policy); q_sum and its exchange statistics
  stay honest, as a lying teammate's would.
- `random`: fresh random levels at every answer: p drawn uniformly from the simplex
  (Dirichlet(1, ..., 1)), then eq 9 and eq 19 of it, from the wrapper's own generator
  (seeded explicitly; no other generator is touched). Its draws follow the order in which it
  is asked, which the lockstep loop fixes (robot order), so a run is reproducible.
- `frozen`: the adviser as it was when wrapped, forever: for a novice, a table of zeros
  (uniform policy, confidence 0, state unknown). It needs an adviser with a `learner`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from preference_advice_ros.core import kernels
from preference_advice_ros.core.interfaces import Advice, Adviser, ExchangeStats
from preference_advice_ros.core.seeding import derive

#: The corruptions a wrapper (and a robot node's `advice_corruption`) can apply.
CORRUPTIONS = ('none', 'liar', 'random', 'frozen')


def _mirror(values: tuple[float, ...], order: list[int]) -> tuple[float, ...]:
    """values[a] <- values of a's mirror in `order` (best first)."""
    out = list(values)
    n = len(order)
    for rank, action in enumerate(order):
        out[action] = values[order[n - 1 - rank]]
    return tuple(out)


class _Wrapper:
    """Forwards everything but `advise` to the wrapped adviser (name, exchange statistics)."""

    kind = 'none'

    def __init__(self, adviser: Adviser) -> None:
        if not isinstance(adviser, Adviser):
            raise ValueError(f'{self.kind} corruption: {adviser!r} is not an Adviser '
                             '(it needs a name and advise(state))')
        self.inner = adviser
        self.name = adviser.name

    def exchange_stats(self) -> ExchangeStats | None:
        """The wrapped adviser's Advice Exchange statistics (honest)."""
        get = getattr(self.inner, 'exchange_stats', None)
        return get() if get is not None else None

    def visit_count(self, state: int) -> int | None:
        """The wrapped adviser's visits of `state`, or None (`baselines.adviser_visits`)."""
        from preference_advice_ros.core.baselines import adviser_visits

        return adviser_visits(self.inner, state)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)

    def __repr__(self) -> str:
        return f'{type(self).__name__}({self.inner!r})'


class LiarAdviser(_Wrapper):
    """Answers with the honest advice mirrored in rank: it recommends its worst action."""

    kind = 'liar'

    def advise(self, state: int) -> Advice | None:
        """The honest answer with levels, probabilities and Q values mirrored in rank."""
        honest = self.inner.advise(state)
        if honest is None:
            return None
        k = honest.preferences
        # Ties keep action order (stable), so the mirror of an all-equal answer is itself.
        order = sorted(range(len(k)), key=lambda a: -k[a])
        q = _mirror(honest.q_values, order) if len(honest.q_values) == len(k) else ()
        return Advice(_mirror(k, order), honest.confidence, honest.known,
                      _mirror(honest.probabilities, order), honest.q_sum, q)


class RandomAdviser(_Wrapper):
    """Answers with fresh random levels each time, from its own seeded generator.

    Args:
        adviser: The wrapped adviser (its answers only say whether it is available).
        seed: Seed of the wrapper's own generator (derive it from the experiment seed).
    """

    kind = 'random'

    def __init__(self, adviser: Adviser, seed: int) -> None:
        super().__init__(adviser)
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f'random corruption: seed must be an integer >= 0, got {seed!r}')
        self.rng = np.random.default_rng(int(seed))

    def advise(self, state: int) -> Advice | None:
        """Random preference levels (eq 9 of a uniform draw from the simplex) and eq 19."""
        honest = self.inner.advise(state)
        if honest is None:
            return None
        n = len(honest.preferences)
        p = self.rng.dirichlet(np.ones(n))
        k = np.empty(n)
        kernels.preference_levels(p, k)
        psi = min(1.0, max(0.0, float(kernels.confidence(p))))
        q = tuple(self.rng.permutation(np.asarray(honest.q_values)).tolist()) \
            if len(honest.q_values) == n else ()
        return Advice(tuple(k.tolist()), psi, honest.known, tuple(p.tolist()), honest.q_sum, q)


class FrozenAdviser(_Wrapper):
    """Answers as the wrapped adviser's learner did when it was wrapped (a frozen novice)."""

    kind = 'frozen'

    def __init__(self, adviser: Adviser) -> None:
        super().__init__(adviser)
        learner = getattr(adviser, 'learner', None)
        if learner is None or not hasattr(learner, 'advice'):
            raise ValueError(f'frozen corruption: adviser {adviser.name!r} has no learner to '
                             'freeze (a remote adviser is frozen by its own node)')
        import copy

        self.snapshot = copy.deepcopy(learner)
        self._visits = self.snapshot.temperature_visits

    def advise(self, state: int) -> Advice | None:
        """The snapshot's advice, if the wrapped adviser is available at all."""
        if self.inner.advise(state) is None:
            return None
        advice: Advice | None = self.snapshot.advice(state)
        return advice

    def visit_count(self, state: int) -> int | None:
        """The snapshot's visits of `state`."""
        return int(self._visits[state])


def corruption_seed(adviser_seed: int) -> int:
    """The random adviser's seed, from the corrupted adviser's own seed (both backends)."""
    return derive(adviser_seed, 'corruption')


def corrupt(adviser: Adviser, kind: str, seed: int | None = None) -> Adviser:
    """`adviser` with its answers corrupted by `kind` (`CORRUPTIONS`); 'none' returns it.

    Args:
        adviser: The honest adviser.
        kind: 'none', 'liar', 'random' or 'frozen'.
        seed: The random adviser's seed (required for 'random', refused otherwise).

    Raises:
        ValueError: On an unknown kind, a missing or unwanted seed, or an adviser the
            corruption cannot wrap; the message names the problem.
    """
    if kind not in CORRUPTIONS:
        raise ValueError(f'advice corruption: unknown {kind!r}; expected one of '
                         f'{", ".join(CORRUPTIONS)}')
    if kind == 'random':
        if seed is None:
            raise ValueError('advice corruption random: needs a seed')
        return RandomAdviser(adviser, seed)
    if seed is not None:
        raise ValueError(f'advice corruption {kind}: takes no seed (only random draws)')
    if kind == 'liar':
        return LiarAdviser(adviser)
    if kind == 'frozen':
        return FrozenAdviser(adviser)
    return adviser
