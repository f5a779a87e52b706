"""The advice mechanisms: Preference Advice, Advice Exchange and NoAdvice.

Preference Advice is section 3.3 / Algorithm 1 of the paper; Advice Exchange the baseline as
the notes define it; NoAdvice the control.

Every mechanism has `decide(state, probs, visits, advisers, rng, q_row=None, stats=None) ->
Decision`: given the advisee's own action probabilities p_o(s) and visit count v_t(s) it
polls advisers (only reading them) and returns the probabilities to sample the action from,
with a record of what happened. `rng` is the advisee's own `RandomStream`; no other
randomness is used. Each
mechanism also keeps per-run counters (`requested_steps`, `accepted_steps`, `polls`,
`accepts`), reset by `begin_run`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence
from typing import Any, Protocol

import numpy as np

from preference_advice_ros.core import kernels as _k
from preference_advice_ros.core.interfaces import Advice, Adviser, ExchangeAdviser, ExchangeStats
from preference_advice_ros.core.kernels import ACCEPT, CEASE, SKIP
from preference_advice_ros.core.params import AdviceExchangeParams, PreferenceAdviceParams

__all__ = ['ACCEPT', 'CEASE', 'SKIP']
META_ACTIONS = ('accept', 'skip', 'cease')
_EMPTY: tuple[str, ...] = ()
LocalTables = tuple[tuple[np.ndarray, ...], list[float]]
"""Local advisers' tables for the kernel: the learners' `tables` arrays (the advisee's first),
then [p_min, modified, fill] per table."""


class RandomSource(Protocol):
    """What a mechanism draws from: the advisee's own generator."""

    def random(self) -> float:
        """Return a uniform number in [0, 1)."""
        ...


class Decision:
    """What a mechanism decided at one step.

    Attributes:
        probabilities: The probabilities to sample the action from (p_hat of eq 11 when
            advice was accepted, the adviser's policy for Advice Exchange, else p_o).
        requested: True when at least one adviser was polled.
        accepted: Number of advisers whose advice was accepted.
        polled: Names of the advisers polled, in polling order.
        accepted_by: Names of the advisers whose advice was accepted, in polling order.
        unavailable: Names of the advisers that returned no advice.
        adviser_q: Advice Exchange with `q_ep_source: adviser` and advice used: the adviser's
            Q(s, .), whose value at the chosen action enters the advisee's q_ep; else None.
    """

    __slots__ = ('accepted', 'accepted_by', 'adviser_q', 'polled', 'probabilities',
                 'requested', 'unavailable')

    def __init__(self, probabilities: Sequence[float], requested: bool = False,
                 accepted: int = 0, polled: tuple[str, ...] = _EMPTY,
                 accepted_by: tuple[str, ...] = _EMPTY,
                 unavailable: tuple[str, ...] = _EMPTY,
                 adviser_q: Sequence[float] | None = None) -> None:
        self.probabilities = probabilities
        self.requested = requested
        self.accepted = accepted
        self.polled = polled
        self.accepted_by = accepted_by
        self.unavailable = unavailable
        self.adviser_q = adviser_q

    def __repr__(self) -> str:
        return (f'Decision(probabilities={list(self.probabilities)!r}, '
                f'requested={self.requested}, accepted={self.accepted}, '
                f'polled={self.polled}, accepted_by={self.accepted_by}, '
                f'unavailable={self.unavailable})')


def check_advice(advice: Advice, n: int, adviser: str) -> None:
    """Raise ValueError naming the adviser if `advice` is malformed for n actions."""
    prefs = advice.preferences
    eps = 1.0 / n
    if len(prefs) != n:
        raise ValueError(f'adviser {adviser!r}: {len(prefs)} preference levels, expected {n}')
    total = sum(prefs)
    if total != total or min(prefs) < -eps * eps - 1e-9 or max(prefs) > (1 - eps) ** 2 + 1e-9:
        raise ValueError(f'adviser {adviser!r}: preference levels outside eq 9 bounds '
                         f'or not finite: {list(prefs)}')
    if not 0.0 <= advice.confidence <= 1.0:
        raise ValueError(f'adviser {adviser!r}: confidence {advice.confidence!r} not in [0, 1]')


class Relevance(dict[str, float]):
    """The relevance omega per adviser name (eq 22), first-seen order, counting its writes.

    Preference Advice keeps its local advisers' omega in the kernel's buffer between
    decisions: `writes` tells it when its copy went stale, and `sync` (the mechanism's) copies
    the buffer's newer values in before anything reads or writes this dict.
    """

    __slots__ = ('sync', 'writes')

    def __init__(self, *args: Any, sync: Callable[[], None] | None = None,
                 **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.writes = 0
        self.sync = sync if sync is not None else _nothing

    def __getitem__(self, key: str) -> float:
        self.sync()
        return super().__getitem__(key)

    def get(self, key: str, default: Any = None) -> Any:  # noqa: D102
        self.sync()
        return super().get(key, default)

    def items(self) -> Any:  # noqa: D102
        self.sync()
        return super().items()

    def values(self) -> Any:  # noqa: D102
        self.sync()
        return super().values()

    def __iter__(self) -> Iterator[str]:  # also makes dict(relevance) read through here
        self.sync()
        return super().__iter__()

    def copy(self) -> dict[str, float]:  # noqa: D102
        self.sync()
        return dict(super().items())

    def __eq__(self, other: object) -> bool:
        self.sync()
        return super().__eq__(other)

    __hash__ = None

    def __repr__(self) -> str:
        self.sync()
        return super().__repr__()

    def __setitem__(self, key: str, value: float) -> None:
        self.sync()
        self.writes += 1
        super().__setitem__(key, value)

    def __delitem__(self, key: str) -> None:
        self.sync()
        self.writes += 1
        super().__delitem__(key)

    def __ior__(self, other: Any) -> Relevance:  # type: ignore[override,misc]
        self.update(other)
        return self

    def update(self, *args: Any, **kwargs: Any) -> None:  # noqa: D102
        self.sync()
        self.writes += 1
        super().update(*args, **kwargs)

    def pop(self, *args: Any) -> Any:  # noqa: D102
        self.sync()
        self.writes += 1
        return super().pop(*args)

    def popitem(self) -> tuple[str, float]:  # noqa: D102
        self.sync()
        self.writes += 1
        return super().popitem()

    def clear(self) -> None:  # noqa: D102
        self.writes += 1
        super().clear()

    def setdefault(self, key: str, default: float = 0.0) -> float:  # noqa: D102
        self.sync()
        self.writes += 1
        return super().setdefault(key, default)

    def __reduce__(self) -> Any:
        return (dict, (self.copy(),))


def _nothing() -> None:
    """No buffer to copy from."""


class _Counters:
    """Per-run counters shared by the mechanisms."""

    requested_steps: int
    accepted_steps: int
    polls: int
    accepts: int

    def begin_run(self) -> None:
        """Reset the per-run counters."""
        self.requested_steps = 0
        self.accepted_steps = 0
        self.polls = 0
        self.accepts = 0

    def end_run(self) -> None:
        """Close the run (nothing to learn here; Advice Exchange overrides nothing)."""

    def counters(self) -> dict[str, int]:
        """Return the per-run counters."""
        return {'requested_steps': self.requested_steps, 'accepted_steps': self.accepted_steps,
                'polls': self.polls, 'accepts': self.accepts}

    def _set_counters(self, values: dict[str, Any]) -> None:
        self.requested_steps = int(values['requested_steps'])
        self.accepted_steps = int(values['accepted_steps'])
        self.polls = int(values['polls'])
        self.accepts = int(values['accepts'])


class NoAdvice(_Counters):
    """The control: the advisee always follows its own policy."""

    kind = 'none'
    needs_stats = False

    def __init__(self, n_actions: int, params: None = None) -> None:
        self.n_actions = n_actions
        self.params = None
        self.relevance: dict[str, float] = {}
        self.begin_run()

    def decide(self, state: int, probs: Sequence[float], visits: int,
               advisers: Sequence[Adviser], rng: RandomSource,
               q_row: Sequence[float] | None = None,
               stats: ExchangeStats | None = None) -> Decision:
        """Return the advisee's own probabilities; no adviser is polled."""
        return Decision(probs)

    def state_dict(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """Return (metadata, arrays) for a checkpoint."""
        return {'counters': self.counters()}, {}

    def load_state(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        """Restore what `state_dict` returned."""
        self._set_counters(meta['counters'])


def _in_buffer(slot: int, doc: str) -> property:
    """A per-run counter kept in the kernel's int buffer (the kernel counts)."""

    def get(self: PreferenceAdvice) -> int:
        return int(self._iw[slot])

    def put(self: PreferenceAdvice, value: int) -> None:
        self._iw[slot] = value

    return property(get, put, doc=doc)


class PreferenceAdvice(_Counters):
    """The Preference Advice mechanism (paper section 3, Algorithm 1).

    The meta-MDP state is (psi_o bin, psi_m > psi_o, 1/v bin); its actions accept / skip /
    cease are chosen epsilon-greedily (greedy ties at random) from a Q-table learned by
    Q-learning with gamma_A and alpha = 1 / (1 + n(s_A, a_A)), n counting the earlier updates
    of the pair (`meta_alpha`). Relevance omega (eq 22) is kept per adviser name. The options
    of `PreferenceAdviceParams` select the paper's or the authors' code's reading of eqs 11,
    20 and 21 and of the confidence bit (docs/profiles.md).

    Algorithm 1 itself is `kernels.preference_advice` (eqs 9, 10, 11, 17, 19, 20, 21, 22,
    compiled); this class owns its buffers, the meta-MDP tables `meta_q` and `meta_n` among
    them, polls the advisers the kernel asks for and records the decision.

    Args:
        n_actions: Number of actions n of the advisee.
        params: Hyperparameters; defaults to `PreferenceAdviceParams()`.
    """

    kind = 'preference_advice'
    needs_stats = False

    def __init__(self, n_actions: int, params: PreferenceAdviceParams | None = None) -> None:
        if n_actions < 2:
            raise ValueError(f'n_actions: must be >= 2, got {n_actions}')
        self.n_actions = n_actions
        self.params = params if params is not None else PreferenceAdviceParams()
        p = self.params
        self._pb = p.psi_bins
        self._eb = p.experience_bins
        self._n_meta_states = self._pb * 2 * self._eb
        self._relevance = Relevance(sync=self._sync)
        self._omega_tables: LocalTables | None = None
        self._omega_writes = 0
        self._omega_names: list[str] = []
        self._omega_unknown = 0  # of those names, how many the relevance does not hold yet
        self._omega_newer = False  # the buffer holds omega newer than the relevance's
        self._decisions = 0  # decisions so far: the last one's buffers are its record
        self._local_advisers: Sequence[Adviser] = ()
        self._capacity = 0
        self._allocate(8, np.zeros(self._n_meta_states * 3),
                       np.zeros(self._n_meta_states * 3, dtype=np.int64))
        self._no_tables: LocalTables = ((np.zeros(0, dtype=np.uint32),), [])  # none is read
        self.begin_run()

    requested_steps = _in_buffer(_k.I_REQUESTED_STEPS, 'Steps at which advisers were polled.')
    accepted_steps = _in_buffer(_k.I_ACCEPTED_STEPS, 'Steps at which advice was accepted.')
    polls = _in_buffer(_k.I_POLLS, 'Advisers polled in the run.')
    accepts = _in_buffer(_k.I_ACCEPTS, 'Advice accepted in the run.')

    def _allocate(self, capacity: int, meta_q: np.ndarray, meta_n: np.ndarray) -> None:
        """Lay out the kernel's two buffers for up to `capacity` advisers."""
        n, size, m = self.n_actions, self._n_meta_states * 3, capacity
        p = self.params
        at: dict[int, int] = {}
        f = _k.F_HEADER
        for slot, length in ((_k.I_AT_META_Q, size), (_k.I_AT_P, n), (_k.I_AT_P_OUT, n),
                             (_k.I_AT_TAB_PAR, 3 * (m + 1)), (_k.I_AT_K_ANS, m * n),
                             (_k.I_AT_PSI_ANS, m), (_k.I_AT_OMEGA, m),
                             (_k.I_AT_UNDO_F, m + 1), (_k.I_AT_TRACE_R, m + 1),
                             (_k.I_AT_SCRATCH, _k.SCRATCH_VECTORS * n + 2 * m)):
            at[slot], f = f, f + length
        i = _k.I_HEADER
        for slot, length in ((_k.I_AT_META_N, size), (_k.I_AT_ANS, m), (_k.I_AT_LOG, m),
                             (_k.I_AT_UNDO, m + 1), (_k.I_AT_TRACE, 3 * (m + 1)),
                             (_k.I_AT_ORDER, m), (_k.I_AT_POLLED, m)):
            at[slot], i = i, i + length
        fw, iw = np.zeros(f), np.zeros(i, dtype=np.int64)
        if self._capacity:  # growing: the run's counters carry over
            iw[_k.I_REQUESTED_STEPS:_k.I_ACCEPTS + 1] = self._iw[
                _k.I_REQUESTED_STEPS:_k.I_ACCEPTS + 1]
        for slot, offset in at.items():
            iw[slot] = offset
        fw[_k.F_EPSILON], fw[_k.F_GAMMA] = p.epsilon, p.gamma_a
        fw[_k.F_DELTA], fw[_k.F_RHO] = p.delta, p.rho
        for slot, value in ((_k.I_N, n), (_k.I_PSI_BINS, self._pb),
                            (_k.I_EXP_BINS, self._eb), (_k.I_STRICT, p.strict_confidence),
                            (_k.I_FLATTEN, p.flatten_eq11),
                            (_k.I_META_OFFSET, 1 if p.meta_alpha == 'earlier' else 2),
                            (_k.I_INITIAL_BASELINE, p.reward_baseline == 'initial'),
                            (_k.I_K_HAT_PSI, p.psi_hat == 'k_hat'),
                            (_k.I_CLIP, p.clip_similarity)):
            iw[slot] = value
        fw[at[_k.I_AT_META_Q]:at[_k.I_AT_META_Q] + size] = meta_q
        iw[at[_k.I_AT_META_N]:at[_k.I_AT_META_N] + size] = meta_n
        self._fw: np.ndarray = fw
        self._iw: np.ndarray = iw
        self._capacity = capacity
        self._at = at
        self._at_p, self._at_p_out = at[_k.I_AT_P], at[_k.I_AT_P_OUT]
        self._at_omega, self._at_ans = at[_k.I_AT_OMEGA], at[_k.I_AT_ANS]
        self._at_k, self._at_psi = at[_k.I_AT_K_ANS], at[_k.I_AT_PSI_ANS]
        self._at_log, self._at_polled = at[_k.I_AT_LOG], at[_k.I_AT_POLLED]
        self._tab_par: list[float] | None = None
        self._omega_tables = None  # a new buffer holds no omega yet

    @property
    def relevance(self) -> Relevance:
        """The relevance omega (eq 22) of every adviser polled so far, in first-seen order."""
        self._sync()
        return self._relevance

    @relevance.setter
    def relevance(self, values: dict[str, float]) -> None:
        self._relevance = Relevance(values, sync=self._sync)
        self._omega_tables = None
        self._omega_newer = False

    def _sync(self) -> None:
        """Copy the omega the kernel changed since the last copy into the relevance."""
        if self._omega_newer:
            self._omega_newer = False
            relevance, store = self._relevance, dict.__setitem__  # not an outside write
            names = self._omega_names
            omega = self._fw[self._at_omega:self._at_omega + len(names)].tolist()
            for name, value in zip(names, omega, strict=True):
                if dict.__contains__(relevance, name):  # the others were never polled
                    store(relevance, name, value)

    @property
    def meta_q(self) -> np.ndarray:
        """The meta-MDP's Q table, [states * 3] (a view: writes go to the table)."""
        at = self._at[_k.I_AT_META_Q]
        return self._fw[at:at + self._n_meta_states * 3]

    @meta_q.setter
    def meta_q(self, values: Sequence[float] | np.ndarray) -> None:
        self.meta_q[:] = values

    @property
    def meta_n(self) -> np.ndarray:
        """Updates of each meta (state, action) pair so far, [states * 3] (a view)."""
        at = self._at[_k.I_AT_META_N]
        return self._iw[at:at + self._n_meta_states * 3]

    @meta_n.setter
    def meta_n(self, values: Sequence[int] | np.ndarray) -> None:
        self.meta_n[:] = values

    def meta_updates(self) -> list[tuple[int, int, float, int]]:
        """The meta-MDP updates (s_A, a_A, reward, s_A') of the last decision, in order."""
        iw, fw, at = self._iw, self._fw, self._at
        count = int(iw[_k.I_N_UPDATES])
        trace = iw[at[_k.I_AT_TRACE]:at[_k.I_AT_TRACE] + 3 * count].tolist()
        rewards = fw[at[_k.I_AT_TRACE_R]:at[_k.I_AT_TRACE_R] + count].tolist()
        return [(trace[3 * u], trace[3 * u + 1], rewards[u], trace[3 * u + 2])
                for u in range(count)]

    def learn_meta(self, s_a: int, a_a: int, reward: float, s_next: int) -> None:
        """Apply one meta-MDP update (Q-learning, alpha = 1 / (1 + n)) outside a decision."""
        _k.learn_meta(self._fw, self._iw, s_a, a_a, reward, s_next)

    def meta_state(self, psi_o: float, adviser_more_confident: bool, visits: int) -> int:
        """Return the index of the meta state (psi_o, psi_m > psi_o, 1 / v)."""
        exp_bin = _k.experience_bin(float(visits if visits >= 1 else 1), self._eb)
        return int(_k.meta_state(psi_o, adviser_more_confident, exp_bin, self._pb, self._eb))

    # --- Algorithm 1 -------------------------------------------------------------------

    def decide(self, state: int, probs: Sequence[float], visits: int,
               advisers: Sequence[Adviser], rng: RandomSource,
               q_row: Sequence[float] | None = None,
               stats: ExchangeStats | None = None) -> Decision:
        """Run Algorithm 1 for one step and return the advised probabilities.

        Args:
            state: The advisee's state s (passed to the advisers).
            probs: The advisee's own probabilities p_o(s) (eqs 6, 16 with the floor).
            visits: v_t(s); v = max(1, visits) is used in eq 17 and the meta state.
            advisers: The advisers available at this step.
            rng: The advisee's own `RandomStream`.
            q_row: Unused (the common signature).
            stats: Unused (the common signature).
        """
        fw = self._fw
        at = self._at_p
        fw[at:at + self.n_actions] = probs
        fw[_k.F_VISITS] = visits
        return self._run(state, advisers, rng, probs, self._no_tables, 0)[0]

    def decide_local(self, state: int, tables: tuple[tuple[np.ndarray, ...], list[float]],
                     advisers: Sequence[Adviser], rng: RandomSource) -> tuple[Decision, int]:
        """`decide` for an advisee and advisers whose tables are at hand; samples the action.

        Args:
            state: The advisee's state.
            tables: (the learners' `tables` arrays, [p_min, modified, fill] per table),
                the advisee's first, then one per adviser in `advisers` order.
            advisers: The advisers (their names; their answers come from the tables).
            rng: The advisee's own `RandomStream` (the action's draw is the last).

        Returns:
            The decision and the sampled action.
        """
        action = self.act_local(state, tables, advisers, rng)[0]
        return self._decision(advisers, None), action

    def act_local(self, state: int, tables: LocalTables,
                  advisers: Sequence[Adviser], rng: RandomSource) -> tuple[int, int]:
        """`decide_local` without the record: returns the action and the decision's serial.

        The lockstep loop's fast path: the counters and the relevance are kept as
        `decide_local` keeps them; `local_decision(serial)` builds the record if asked for.
        """
        # The buffer's omega of these advisers stands for the relevance's as long as the same
        # tables (the same advisers, in order) come back and nothing else wrote the
        # relevance: the kernel only changes the omega of the advisers it polls, `_sync`
        # copies them when the relevance is read, and a new adviser joins it at once.
        if tables is not self._omega_tables or self._relevance.writes != self._omega_writes:
            self._set_local_tables(tables, advisers)
        buffer, start = rng.window(self._window)  # type: ignore[attr-defined]
        # Every answer comes from a table: one call, which always completes.
        result = self._decide(self._fw, self._iw, buffer, state, start, *self._arguments)
        rng.advance((result >> 16) & 0xFFFF)  # type: ignore[attr-defined]
        polled = (result >> 32) & 0xFFFF
        if polled:
            if self._omega_tables is None:
                self._store_polled(polled, self._omega_names, False)
            else:
                self._omega_newer = True
                if self._omega_unknown:
                    self._store_polled(polled, self._omega_names, True)
        self._decisions = serial = self._decisions + 1
        self._local_advisers = advisers
        return (result & 0xFFFF) - 1, serial

    def _set_local_tables(self, tables: LocalTables,
                          advisers: Sequence[Adviser]) -> None:
        """Lay the tables' parameters and the advisers' omega out in the kernel's buffers."""
        m = len(advisers)
        if tables[1] is not self._tab_par:  # new tables: their policies' parameters
            if m > self._capacity:
                self._grow(m)
            at = self._at[_k.I_AT_TAB_PAR]
            self._fw[at:at + len(tables[1])] = tables[1]
            self._tab_par = tables[1]
        fw, relevance = self._fw, self._relevance
        self._sync()  # the omega of the advisers before
        names = self._omega_names = [a.name for a in advisers]
        at_omega = self._at_omega
        get = dict.get
        fw[at_omega:at_omega + m] = [get(relevance, name, 0.0) for name in names]
        unique = len(set(names)) == m  # one name twice: each decision stores its omega
        self._omega_tables = tables if unique else None
        self._omega_writes = relevance.writes
        self._omega_unknown = sum(not dict.__contains__(relevance, x) for x in names)
        self._window = 3 * m + 3  # numbers enough for any decision
        arrays = tables[0]
        # The kernels differ in arity: the call passes the arguments laid out for the one chosen.
        self._decide: Callable[..., int]
        self._arguments: tuple[object, ...]
        kernels: tuple[tuple[Callable[..., int], int], ...] = (
            (_k.decide_with_tables, 4), (_k.decide_with_six_tables, 6))
        for kernel, count in kernels:
            if len(arrays) <= count:
                self._decide = kernel
                self._arguments = (m, *arrays, *(_k.NO_TABLE,) * (count - len(arrays)))
                break
        else:
            self._decide = _k.decide_with_table_tuple
            self._arguments = (arrays,)

    def local_decision(self, serial: int) -> Decision:
        """The Decision of the `act_local` that returned `serial`.

        Raises:
            RuntimeError: If a later decision has overwritten its record.
        """
        if serial != self._decisions:
            raise RuntimeError('the decision asked for was overwritten by a later one')
        return self._decision(self._local_advisers, None)

    def _grow(self, m: int) -> None:
        self._sync()  # the buffer's omega go with it
        self._allocate(max(m, 2 * self._capacity), self.meta_q.copy(), self.meta_n.copy())

    def _run(self, state: int, advisers: Sequence[Adviser], rng: RandomSource,
             probs: Sequence[float] | None, tables: LocalTables,
             count: int) -> tuple[Decision, int]:
        m = len(advisers)
        if m > self._capacity:
            self._grow(m)
        fw, iw = self._fw, self._iw
        self._sync()
        relevance = self._relevance
        omega = [dict.get(relevance, a.name, 0.0) for a in advisers]
        self._omega_tables = None  # the buffer's omega are these advisers' now
        at_omega = self._at_omega
        window = getattr(rng, 'window', None)
        drawn: list[float] = []
        if window is not None:  # a RandomStream: enough numbers for any decision
            buffer, start = window(3 * m + 3)
        else:  # another generator: numbers are drawn one by one, as the kernel needs them
            buffer, start = np.empty(0), 0
        kernel, tabs = _k.preference_advice, tables[0]
        own = count > 0
        fresh = True
        while True:
            fw[at_omega:at_omega + m] = omega
            slot = kernel(fw, iw, buffer, tabs, m, state, own, start, len(buffer), count,
                          fresh)
            fresh = False
            if slot < 0:
                if slot == _k.DONE:
                    break
                drawn.append(float(rng.random()))  # SHORT: one more number
                buffer = np.array(drawn)
                continue
            adviser = advisers[slot]  # the next adviser in relevance order: poll it
            answer = adviser.advise(state)
            if answer is None:
                iw[self._at_ans + slot] = _k.UNAVAILABLE
                continue
            check_advice(answer, self.n_actions, adviser.name)
            k_at = self._at_k + slot * self.n_actions
            fw[k_at:k_at + self.n_actions] = answer.preferences
            fw[self._at_psi + slot] = answer.confidence
            iw[self._at_ans + slot] = _k.GIVEN
        return self._record(advisers, rng if window is not None else None, probs)

    def _record(self, advisers: Sequence[Adviser], stream: RandomSource | None,
                probs: Sequence[float] | None) -> tuple[Decision, int]:
        """The kernel's outcome as a Decision (and the sampled action); counts and omega."""
        self._decisions += 1
        iw = self._iw
        used, action, polled = int(iw[_k.I_USED]), int(iw[_k.I_ACTION]), int(iw[_k.I_N_POLLED])
        if stream is not None:
            stream.advance(used)  # type: ignore[attr-defined]
        if polled:
            self._store_polled(polled, [a.name for a in advisers], False)
        return self._decision(advisers, probs), action

    def _store_polled(self, polled: int, names: Sequence[str], new_only: bool) -> None:
        """Copy the polled advisers' omega (the new ones' only if new_only) to the relevance.

        In polling order, so that a new adviser joins the relevance where it was first seen.
        """
        relevance = self._relevance
        store = dict.__setitem__  # the buffer holds these values already: not a stale write
        omega = self._fw[self._at_omega:self._at_omega + len(names)].tolist()
        at = self._at_polled
        for j in self._iw[at:at + polled].tolist():
            name = names[j]
            if not new_only or not dict.__contains__(relevance, name):
                store(relevance, name, omega[j])
                if new_only:
                    self._omega_unknown -= 1

    def _decision(self, advisers: Sequence[Adviser], probs: Sequence[float] | None
                  ) -> Decision:
        """The last decision's record, from the kernel's buffers (probs: p_o, if unchanged)."""
        fw, iw = self._fw, self._iw
        count_log = int(iw[_k.I_N_LOG])
        if iw[_k.I_CHANGED] or probs is None:
            probs = fw[self._at_p_out:self._at_p_out + self.n_actions].tolist()
        if not count_log:
            return Decision(probs)
        polled: list[str] = []
        accepted: list[str] = []
        unavailable: list[str] = []
        for entry in iw[self._at_log:self._at_log + count_log].tolist():
            name = advisers[entry >> 2].name
            kind = entry & 3
            if kind == _k.LOG_UNAVAILABLE:
                unavailable.append(name)
                continue
            polled.append(name)
            if kind == _k.LOG_ACCEPTED:
                accepted.append(name)
        return Decision(probs, bool(polled), len(accepted), tuple(polled), tuple(accepted),
                        tuple(unavailable))

    # --- persistence -------------------------------------------------------------------

    def state_dict(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """Return (metadata, arrays) for a checkpoint: meta-MDP table, relevance, counters."""
        meta = {'relevance': dict(self.relevance), 'counters': self.counters(),
                'params': self.params.to_dict()}
        arrays = {'meta_q': self.meta_q.copy(), 'meta_n': self.meta_n.copy()}
        return meta, arrays

    def load_state(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        """Restore what `state_dict` returned (validated by the caller's checkpoint)."""
        size = self._n_meta_states * 3
        meta_q, meta_n = arrays.get('meta_q'), arrays.get('meta_n')
        if meta_q is None or meta_n is None or meta_q.shape != (size,) or meta_n.shape != (
                size,):
            raise ValueError(f'meta-MDP tables missing or not of size {size} '
                             f'(psi_bins={self._pb}, experience_bins={self._eb})')
        if not np.all(np.isfinite(meta_q)) or np.any(meta_n < 0):
            raise ValueError('meta-MDP tables hold non-finite values or negative counts')
        relevance = {str(k): float(x) for k, x in meta['relevance'].items()}
        if not all(math.isfinite(x) for x in relevance.values()):
            raise ValueError('relevance holds non-finite values')
        self._set_counters(meta['counters'])
        self.meta_q = meta_q
        self.meta_n = meta_n
        self.relevance = relevance


class ExchangeTracker:
    """An agent's Advice Exchange statistics q_ep, cq, bq (Nunes & Oliveira; notes).

    q_ep is the mean of Q(s, a_chosen) over the current run; after each run
    cq <- cq_decay cq + (1 - cq_decay) q_ep and bq <- q_ep if q_ep > bq else bq_decay bq; after
    the first run cq = bq = q_ep.
    """

    __slots__ = ('_bq_decay', '_cq_decay', '_stats', 'bq', 'count', 'cq', 'q_total', 'runs')

    def __init__(self, params: AdviceExchangeParams | None = None) -> None:
        params = params if params is not None else AdviceExchangeParams()
        self._cq_decay = params.cq_decay
        self._bq_decay = params.bq_decay
        self.q_total = 0.0
        self.count = 0
        self.cq = 0.0
        self.bq = 0.0
        self.runs = 0
        # The last `stats()`, until the statistics change (teammates ask for them every step).
        self._stats: ExchangeStats | None = None

    @property
    def q_ep(self) -> float:
        """Mean of Q(s, a_chosen) over the current run (0 before the first step)."""
        return self.q_total / self.count if self.count else 0.0

    def record(self, q_value: float) -> None:
        """Record Q(s, a_chosen) of one step."""
        self.q_total += q_value
        self.count += 1
        self._stats = None

    def begin_run(self) -> None:
        """Start a new run's q_ep."""
        self.q_total = 0.0
        self.count = 0
        self._stats = None

    def end_run(self) -> None:
        """Fold the run's q_ep into cq and bq."""
        q_ep = self.q_ep
        if self.runs == 0:
            self.cq = self.bq = q_ep
        else:
            self.cq = self._cq_decay * self.cq + (1.0 - self._cq_decay) * q_ep
            self.bq = q_ep if q_ep > self.bq else self._bq_decay * self.bq
        self.runs += 1
        self.q_total = 0.0
        self.count = 0
        self._stats = None

    def stats(self) -> ExchangeStats:
        """Return the statistics as an `ExchangeStats` (frozen: one object until they change)."""
        stats = self._stats
        if stats is None:
            stats = self._stats = ExchangeStats(self.q_ep, self.cq, self.bq, self.runs)
        return stats

    def get_state(self) -> dict[str, float | int]:
        """Return a JSON-serialisable snapshot."""
        return {'q_total': self.q_total, 'count': self.count, 'cq': self.cq, 'bq': self.bq,
                'runs': self.runs}

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a snapshot from `get_state`."""
        self.q_total = float(state['q_total'])
        self.count = int(state['count'])
        self.cq = float(state['cq'])
        self.bq = float(state['bq'])
        self.runs = int(state['runs'])
        self._stats = None


class AdviceExchange(_Counters):
    """The Advice Exchange baseline (Nunes & Oliveira) as the paper's authors ran it (notes).

    At every step the adviser is the teammate with the highest cq (none when the advisee's own
    cq is at least as high; ties between teammates go to the first in `advisers`). Advice is
    used only if q_ep_i < delta q_ep_k, bq_i < bq_k and sum_a Q_i(s, a) < rho sum_a Q_k(s, a);
    the advisee then samples this step's action from the adviser's probabilities p_k(s).
    No advice is given before both have finished a run. Deterministic: it draws nothing.

    Args:
        n_actions: Number of actions n of the advisee.
        params: Hyperparameters; defaults to `AdviceExchangeParams()`.
    """

    kind = 'advice_exchange'
    needs_stats = True

    def __init__(self, n_actions: int, params: AdviceExchangeParams | None = None) -> None:
        self.n_actions = n_actions
        self.params = params if params is not None else AdviceExchangeParams()
        self._adviser_q = self.params.q_ep_source == 'adviser'
        self.relevance: dict[str, float] = {}
        self.begin_run()

    def decide(self, state: int, probs: Sequence[float], visits: int,
               advisers: Sequence[Adviser], rng: RandomSource,
               q_row: Sequence[float] | None = None,
               stats: ExchangeStats | None = None) -> Decision:
        """Apply the three acceptance conditions with the best-cq teammate.

        Args:
            state: The advisee's state s.
            probs: The advisee's own probabilities p_i(s).
            visits: Unused (the common signature).
            advisers: The teammates; they must be `ExchangeAdviser`s.
            rng: Unused: Advice Exchange is deterministic.
            q_row: The advisee's Q_i(s, .) (required).
            stats: The advisee's own `ExchangeStats` (required).
        """
        if stats is None or q_row is None:
            raise ValueError('AdviceExchange.decide needs the advisee q_row and stats')
        if stats.runs < 1:
            return Decision(probs)
        best: ExchangeAdviser | None = None
        best_stats: ExchangeStats | None = None
        unavailable: list[str] = []
        for adviser in advisers:
            get_stats = getattr(adviser, 'exchange_stats', None)
            other = get_stats() if get_stats is not None else None
            if other is None:
                unavailable.append(adviser.name)
                continue
            if other.runs >= 1 and (best_stats is None or other.cq > best_stats.cq):
                best, best_stats = adviser, other  # type: ignore[assignment]
        if best is None or best_stats is None or best_stats.cq <= stats.cq:
            return Decision(probs, unavailable=tuple(unavailable))
        answer = best.advise(state)
        if answer is None:
            unavailable.append(best.name)
            return Decision(probs, unavailable=tuple(unavailable))
        self.requested_steps += 1
        self.polls += 1
        p = self.params
        if (stats.q_ep < p.delta * best_stats.q_ep and stats.bq < best_stats.bq
                and math.fsum(q_row) < p.rho * answer.q_sum):
            advised = answer.probabilities
            if len(advised) != self.n_actions or not abs(sum(advised) - 1.0) < 1e-6 or min(
                    advised) < 0.0:
                raise ValueError(f'adviser {best.name!r}: probabilities are not a '
                                 f'distribution over {self.n_actions} actions: {advised}')
            self.accepted_steps += 1
            self.accepts += 1
            return Decision(advised, True, 1, (best.name,), (best.name,), tuple(unavailable),
                            answer.q_values if self._adviser_q else None)
        return Decision(probs, True, 0, (best.name,), _EMPTY, tuple(unavailable))

    def state_dict(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """Return (metadata, arrays) for a checkpoint."""
        return {'counters': self.counters(), 'params': self.params.to_dict()}, {}

    def load_state(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        """Restore what `state_dict` returned."""
        self._set_counters(meta['counters'])


Mechanism = PreferenceAdvice | AdviceExchange | NoAdvice

MECHANISMS: dict[str, type[PreferenceAdvice] | type[AdviceExchange] | type[NoAdvice]] = {
    'preference_advice': PreferenceAdvice,
    'advice_exchange': AdviceExchange,
    'none': NoAdvice,
}

