"""One robot: its learner, advice mechanism and generator (`RobotAgent`).

The glue used by both the embedded experiment runner and the ROS robot node.

It follows the lockstep contract of docs/design.md: `learn(state, reward, terminal)` updates
Q from the pending transition and then counts the visit of `state`; `act(state, advisers)`
only reads the advisers and draws only from the agent's own generator. An agent is itself an
`ExchangeAdviser`, so teammates can ask it for advice directly.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from preference_advice_ros.core.advice import (
    AdviceExchange,
    Decision,
    ExchangeTracker,
    LocalTables,
    Mechanism,
    NoAdvice,
    PreferenceAdvice,
)
from preference_advice_ros.core.checkpoint import (
    CheckpointError,
    read_checkpoint,
    write_checkpoint,
)
from preference_advice_ros.core.interfaces import Advice, Adviser, ExchangeStats
from preference_advice_ros.core.kernels import learn_step, own_action
from preference_advice_ros.core.learner import TabularLearner
from preference_advice_ros.core.mechanisms import make_mechanism
from preference_advice_ros.core.params import (
    AdviceExchangeParams,
    LearnerParams,
    PreferenceAdviceParams,
)
from preference_advice_ros.core.seeding import RandomStream

KIND = 'robot_agent'


@dataclass(frozen=True)
class RunStats:
    """What one robot did in one run.

    Attributes:
        run: Index of the run (how many runs this agent had finished before it).
        steps: Actions the robot took.
        requested_steps: Steps at which at least one adviser was polled.
        accepted_steps: Steps at which at least one advice was accepted.
        requested_fraction: requested_steps / steps (0 when no steps).
        accepted_fraction: accepted_steps / steps (0 when no steps).
        polls: Advisers polled in total.
        accepts: Advice accepted in total.
        relevance: Relevance omega (eq 22) of every adviser known so far, at the run's end.
        total_reward: Sum of the rewards learned from in the run.
    """

    run: int
    steps: int
    requested_steps: int
    accepted_steps: int
    requested_fraction: float
    accepted_fraction: float
    polls: int
    accepts: int
    relevance: dict[str, float] = field(default_factory=dict)
    total_reward: float = 0.0


class RobotAgent:
    """A robot: its tabular learner, its advice mechanism and its own generator.

    Args:
        name: Unique name on the team (advisers are told apart by name), e.g. 'robot_0'.
        robot_type: The robot's type, e.g. 'S-NR' (recorded in checkpoints).
        n_states: Number of discrete states.
        n_actions: Number of actions.
        mechanism: 'preference_advice', 'advice_exchange', 'none', or a mechanism object.
        params: Learner hyperparameters; defaults to `LearnerParams()`.
        seed: Seed of the agent's generator (derive it with `seeding.derive`).
        mechanism_params: Hyperparameters of the mechanism when it is given by name.
        exchange_params: Hyperparameters of the Advice Exchange statistics this agent keeps
            as an adviser (cq and bq decays); defaults to the mechanism's or the YAML's.
    """

    def __init__(self, name: str, robot_type: str, n_states: int, n_actions: int,
                 mechanism: str | Mechanism = 'preference_advice',
                 params: LearnerParams | None = None, seed: int = 0, *,
                 mechanism_params: PreferenceAdviceParams | AdviceExchangeParams | None = None,
                 exchange_params: AdviceExchangeParams | None = None) -> None:
        if not isinstance(name, str) or not name:
            raise ValueError(f'name: expected a non-empty string, got {name!r}')
        self.name = name
        self.robot_type = str(robot_type)
        self.learner = TabularLearner(n_states, n_actions, params)
        if isinstance(mechanism, str):
            mechanism = make_mechanism(mechanism, n_actions, mechanism_params)
        elif mechanism_params is not None:
            raise ValueError('mechanism_params: only when the mechanism is given by name')
        if mechanism.n_actions != n_actions:
            raise ValueError(f'mechanism: built for {mechanism.n_actions} actions, '
                             f'the agent has {n_actions}')
        self.mechanism: Mechanism = mechanism
        if exchange_params is None and isinstance(mechanism, AdviceExchange):
            exchange_params = mechanism.params
        self.exchange = ExchangeTracker(exchange_params)
        self.rng = RandomStream(seed)
        self.frozen = False
        self.runs = 0
        self._decision: Decision | None = None
        # > 0: the record is the mechanism's of its decision with this serial; -1: NoAdvice's
        self._decision_serial = 0
        self._n = self.learner.n_actions
        self._n_states = self.learner.n_states
        self._qa = self.learner._qa  # the learner's buffers, read directly on the hot path
        self._va = self.learner._va
        self._tva = self.learner._tva  # v_t(s) of the temperature and eq 17 (visit_count)
        self._sarsa = self.learner.params.method == 'sarsa'
        self._arrays = self.learner.tables  # every table, the kernels' argument
        self._kernel_floats = self.learner.kernel_floats
        self._learn_step = learn_step
        self._needs_stats = self.mechanism.needs_stats
        # Preference Advice with advisers in this process reads their tables in the kernel.
        self._local = type(self.mechanism) is PreferenceAdvice  # a subclass may override decide
        # Without advice the policy and the draw are one compiled call.
        self._plain = type(self.mechanism) is NoAdvice
        self._policy_floats = self.learner.policy_floats
        self._probs = np.empty(self._n)
        self._row = np.empty(self._n)  # own_action's scratch
        self._tables_of: tuple[tuple[Adviser, ...], LocalTables | tuple[()]] = ((), ())
        self._reset_run()

    # --- the lockstep loop -------------------------------------------------------------

    def _reset_run(self) -> None:
        self.steps = 0
        self.total_reward = 0.0
        self._pending: tuple[int, int] | None = None
        self._chosen_q: float | None = None  # Q(s, a) of the last act, not yet in q_ep
        # SARSA(0) needs a_{t+1}: the last non-terminal transition waits for it.
        self._deferred: tuple[int, int, float, int] | None = None

    def begin_run(self) -> None:
        """Start a run: no pending transition, per-run counters at zero."""
        self._reset_run()
        self.mechanism.begin_run()
        self.exchange.begin_run()
        self.last_decision = None

    def _check_state(self, state: int) -> None:
        if not 0 <= state < self._n_states:
            raise ValueError(f'{self.name}: state {state!r} is outside 0..{self._n_states - 1}')

    def learn(self, state: int, reward: float | None, terminal: bool) -> None:
        """Learn phase: update Q from the pending transition, then count the visit of `state`.

        Args:
            state: The robot's state now (after the last world step, or the initial state).
            reward: The reward for the pending action; None when nothing is pending (the
                first learn of a run).
            terminal: The last action ended the robot's task: no bootstrap, no visit counted.

        Raises:
            ValueError: On an out-of-range state, a missing or non-finite reward.
        """
        if not 0 <= state < self._n_states:
            raise ValueError(f'{self.name}: state {state!r} is outside 0..{self._n_states - 1}')
        chosen = self._chosen_q
        if chosen is not None:
            self.exchange.record(chosen)
            self._chosen_q = None
        pending = self._pending
        if pending is not None:
            if reward is None:
                raise ValueError(f'{self.name}: a transition is pending, reward is required')
            if reward - reward != 0.0:
                raise ValueError(f'{self.name}: reward must be finite, got {reward!r}')
            self.total_reward += reward
            self._pending = None
            if not self.frozen:
                s, a = pending
                if not self._sarsa:  # the update and the visit count in one compiled call
                    self._learn_step(self._arrays, self._kernel_floats, s, a, reward,
                                     state, terminal)
                    return
                learner = self.learner
                deferred = self._deferred
                if deferred is not None:  # its a_next is the pending action
                    learner.update(deferred[0], deferred[1], deferred[2], deferred[3], False,
                                   a)
                    self._deferred = None
                if terminal:
                    learner.update(s, a, reward, None, True)
                else:
                    self._deferred = (s, a, reward, state)
        elif reward is not None and reward - reward != 0.0:
            raise ValueError(f'{self.name}: reward must be finite, got {reward!r}')
        if not terminal and not self.frozen:
            v = self._va[state]
            if v < 4294967295:
                self._va[state] = v + 1

    def _fold_chosen_q(self) -> None:
        chosen = self._chosen_q
        if chosen is not None:
            self.exchange.record(chosen)
            self._chosen_q = None

    def act(self, state: int, advisers: Sequence[Adviser] = ()) -> int:
        """Act phase: ask the mechanism (advisers are only read) and sample an action.

        Args:
            state: The robot's current state.
            advisers: The advisers available at this step (the agent itself is skipped).

        Returns:
            The action index; `last_decision` records what the mechanism did.
        """
        if not 0 <= state < self._n_states:
            raise ValueError(f'{self.name}: state {state!r} is outside 0..{self._n_states - 1}')
        n = self._n
        if self in advisers:
            advisers = [x for x in advisers if x is not self]
        rng = self.rng
        tables = None
        if self._local:  # the same advisers as at the last act, mostly: no call for that
            key, tables = self._tables_of
            if not tables or tuple(advisers) != key:
                tables = self._tables(advisers)
        if self._plain or tables:
            if self._plain:  # NoAdvice.decide would return p_o(s) as it is
                action = own_action(self._arrays, self._policy_floats, state, rng.random(),
                                    self._probs, self._row)
                serial = -1  # the record is Decision(p_o(s)), p_o(s) in self._probs
            else:
                # Only PreferenceAdvice is local, and then `tables` is set (else: the slow path).
                action, serial = self.mechanism.act_local(  # type: ignore[union-attr]
                    state, tables, advisers, rng)  # type: ignore[arg-type]
            # Neither sends Q values; the record is built if asked for.
            self._chosen_q = self._qa[state * n + action]
            self.steps += 1
            self._pending = (state, action)
            self._decision = None
            self._decision_serial = serial
            return action
        else:
            learner = self.learner
            i = state * n
            row = self._qa[i:i + n].tolist()
            probs = learner.probabilities(state)
            visits = self._tva[state]
            if self._needs_stats:
                decision = self.mechanism.decide(state, probs, visits, advisers, rng, row,
                                                 self.exchange.stats())
            else:
                decision = self.mechanism.decide(state, probs, visits, advisers, rng)
            u = rng.random()
            action = n - 1
            total = 0.0
            for index, p in enumerate(decision.probabilities):
                total += p
                if u < total:
                    action = index
                    break
        self.steps += 1
        # Advice Exchange's q_ep counts this choice from the next learn phase on, so that
        # teammates reading it in this act phase see the same value whatever their order.
        adviser_q = decision.adviser_q
        if adviser_q is None:
            self._chosen_q = row[action] if row is not None else self._qa[state * n + action]
        elif len(adviser_q) == n:  # q_ep_source 'adviser': the adviser's Q(s, a) (RCISL)
            self._chosen_q = adviser_q[action]
        else:
            raise ValueError(f'{self.name}: adviser {decision.accepted_by} sent no Q values; '
                             "Advice Exchange with q_ep_source 'adviser' needs them")
        self._pending = (state, action)
        self._decision = decision
        self._decision_serial = 0
        return action

    @property
    def last_decision(self) -> Decision | None:
        """What the mechanism did at the last act (None before the run's first)."""
        serial = self._decision_serial
        if serial:
            self._decision = Decision(self._probs.tolist()) if serial < 0 else (
                self.mechanism.local_decision(serial))  # type: ignore[union-attr]
            self._decision_serial = 0
        return self._decision

    @last_decision.setter
    def last_decision(self, decision: Decision | None) -> None:
        self._decision = decision
        self._decision_serial = 0

    def _tables(self, advisers: Sequence[Adviser]) -> LocalTables | None:
        """The kernel's tables of this agent and of `advisers`, when all are local agents."""
        # Keyed on the advisers themselves, not their ids: the cache holds them, so a freed
        # adviser's id can never come back as another agent's and hit stale tables.
        key = tuple(advisers)
        cached_key, tables = self._tables_of
        if key == cached_key and tables:
            return tables
        if not all(type(a) is RobotAgent and a._n == self._n for a in advisers):
            return None
        learners = [self.learner, *(a.learner for a in advisers)]  # type: ignore[attr-defined]
        # The tables themselves (the kernel reads them through the tuple) and the policies'
        # parameters.
        tables = (tuple(x.tables for x in learners),
                  [v for x in learners for v in x.policy_params])
        self._tables_of = (key, tables)
        return tables

    def end_run(self) -> RunStats:
        """Close the run and return its `RunStats`.

        Flushes a waiting SARSA(0) update and folds the Advice Exchange statistics.

        A pending transition that was not learned (the runner skipped the final learn) is
        dropped. A SARSA(0) transition still waiting for its next action (a truncated run)
        bootstraps with an action sampled from the robot's own policy.
        """
        deferred = self._deferred
        if deferred is not None and not self.frozen:
            s0, a0, r0, s1 = deferred
            p = self.learner.probabilities(s1)
            u = self.rng.random()
            a1, total = self._n - 1, 0.0
            for index, prob in enumerate(p):
                total += prob
                if u < total:
                    a1 = index
                    break
            self.learner.update(s0, a0, r0, s1, False, a1)
        self._deferred = None
        self._pending = None
        self._fold_chosen_q()
        self.mechanism.end_run()
        self.exchange.end_run()
        steps = self.steps
        counts = self.mechanism.counters()
        requested, accepted = counts['requested_steps'], counts['accepted_steps']
        stats = RunStats(
            run=self.runs, steps=steps, requested_steps=requested, accepted_steps=accepted,
            requested_fraction=requested / steps if steps else 0.0,
            accepted_fraction=accepted / steps if steps else 0.0,
            polls=counts['polls'], accepts=counts['accepts'],
            relevance=dict(self.mechanism.relevance), total_reward=self.total_reward)
        self.runs += 1
        return stats

    # --- being an adviser --------------------------------------------------------------

    def advise(self, state: int) -> Advice | None:
        """Return this robot's advice for `state` (never changes the robot)."""
        return self.learner.advice(state)

    def exchange_stats(self) -> ExchangeStats | None:
        """Return this robot's Advice Exchange statistics."""
        return self.exchange.stats()

    def freeze(self) -> None:
        """Stop learning: no Q updates, no visit counts (an expert while it advises)."""
        self.frozen = True

    def relevance(self) -> dict[str, float]:
        """Return the relevance omega of every adviser known so far (first-seen order)."""
        return dict(self.mechanism.relevance)

    # --- persistence -------------------------------------------------------------------

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write everything needed to resume this robot to `path`, atomically.

        Q, visits, the mechanism (meta-MDP table, relevance, counters), the Advice Exchange
        statistics, the generator's exact position, the run counter and any in-run state.
        """
        mech_meta, mech_arrays = self.mechanism.state_dict()
        meta: dict[str, Any] = {
            'name': self.name, 'robot_type': self.robot_type,
            'learner': self.learner.meta(), 'mechanism': self.mechanism.kind,
            'mechanism_state': mech_meta, 'exchange': self.exchange.get_state(),
            'rng': self.rng.get_state(), 'runs': self.runs, 'frozen': self.frozen,
            'run_state': {
                'steps': self.steps, 'total_reward': self.total_reward,
                **self.mechanism.counters(),
                'pending': list(self._pending) if self._pending is not None else None,
                'chosen_q': self._chosen_q,
                'deferred': list(self._deferred) if self._deferred is not None else None,
            },
        }
        arrays = dict(self.learner.state_arrays())
        for key, value in mech_arrays.items():
            arrays['mechanism.' + key] = value
        write_checkpoint(path, KIND, meta, arrays)

    def load(self, path: str | os.PathLike[str], *, check_name: bool = True) -> None:
        """Restore this robot from a file written by `save`.

        Everything is validated before anything changes: a bad file leaves the agent as it
        was.

        Args:
            path: The checkpoint.
            check_name: Refuse a checkpoint of a robot with another name.

        Raises:
            CheckpointError: Naming the file and what is wrong or does not match.
        """
        meta, arrays = read_checkpoint(path, KIND)
        try:
            if check_name and meta['name'] != self.name:
                raise CheckpointError(
                    f'{path}: checkpoint of robot {meta["name"]!r}, this is {self.name!r}')
            if meta['mechanism'] != self.mechanism.kind:
                raise CheckpointError(f'{path}: mechanism {meta["mechanism"]!r}, this robot '
                                      f'uses {self.mechanism.kind!r}')
            learner_meta = meta['learner']
            if (learner_meta['n_states'], learner_meta['n_actions']) != (
                    self.learner.n_states, self.learner.n_actions):
                raise CheckpointError(
                    f'{path}: table of {learner_meta["n_states"]} x {learner_meta["n_actions"]}'
                    f', this robot has {self.learner.n_states} x {self.learner.n_actions}')
            learner_arrays = self.learner.check_arrays(path, arrays)
            mech_arrays = {k.split('.', 1)[1]: v for k, v in arrays.items()
                           if k.startswith('mechanism.')}
            # Validate the mechanism, generator and counters on scratch copies first.
            probe = make_mechanism(self.mechanism.kind, self.learner.n_actions,
                                   self.mechanism.params)
            probe.load_state(meta['mechanism_state'], mech_arrays)
            rng = RandomStream(0)
            rng.set_state(meta['rng'])
            exchange = ExchangeTracker()
            exchange.set_state(meta['exchange'])
            run = meta['run_state']
            pending = run['pending']
            deferred = run['deferred']
            chosen_q = run.get('chosen_q')  # absent in checkpoints written before it existed
            chosen_q = None if chosen_q is None else float(chosen_q)
            # The counters are the mechanism's (restored with it); run_state repeats them.
            run_values = (int(run['steps']), float(run['total_reward']))
            runs, frozen = int(meta['runs']), bool(meta['frozen'])
        except CheckpointError:
            raise
        except (KeyError, TypeError, ValueError, IndexError) as error:
            raise CheckpointError(f'{path}: malformed robot checkpoint ({error!r})') from None
        # Nothing can fail from here on.
        self.learner.assign_arrays(learner_arrays)
        self.mechanism.load_state(meta['mechanism_state'], mech_arrays)
        self.rng.set_state(meta['rng'])
        self.exchange.set_state(meta['exchange'])
        self.robot_type = str(meta['robot_type'])
        self.runs, self.frozen = runs, frozen
        self.steps, self.total_reward = run_values
        self._pending = (int(pending[0]), int(pending[1])) if pending else None
        self._deferred = ((int(deferred[0]), int(deferred[1]), float(deferred[2]),
                           int(deferred[3])) if deferred else None)
        self._chosen_q = chosen_q

    def __repr__(self) -> str:
        return (f'RobotAgent(name={self.name!r}, robot_type={self.robot_type!r}, '
                f'mechanism={self.mechanism.kind!r}, runs={self.runs})')


__all__ = ['AdviceExchange', 'NoAdvice', 'PreferenceAdvice', 'RobotAgent', 'RunStats']
