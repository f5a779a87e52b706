"""The robot node's request handling as plain functions (no rclpy, no messages).

The service callbacks in `robot_node.py` only convert a request message to the arguments
below and a result back to a response, so everything that can go wrong with a request is
decided here, where it is tested directly and fuzzed (test/ros/test_handlers_fuzz.py).

Two directions are checked:
    * an adviser checks every incoming advice request (`answer_advice_request`), and
    * an advisee checks every advice it receives (`check_advice_reply`) before the advice
      mechanism may use it, so a malformed or lying answer is treated as unavailable.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from preference_advice_ros.core.advice import check_advice
from preference_advice_ros.core.interfaces import Advice
from preference_advice_ros.world.state import ROBOT_TYPES

#: Names of robots on the graph: robot_<i>, also their namespace (/robot_<i>).
ROBOT_NAME = re.compile(r'^robot_(0|[1-9][0-9]*)$')

# Slack for comparing floats that crossed the wire as float64 after float32 maths.
_TOLERANCE = 1e-9

#: ConfigureRobot.restore_runs of a fresh trial, and of a trial that is over (the robot then
#: removes its checkpoints of that trial and keeps its learner as it is).
FRESH_TRIAL = -1
TRIAL_OVER = -2


def robot_name(index: int) -> str:
    """Return the graph name of robot `index` (robot_0, robot_1, ...)."""
    return f'robot_{index}'


def preference_bounds(n_actions: int) -> tuple[float, float]:
    """Return eq 9's bounds on a preference level: (-eps^2, (1 - eps)^2), eps = 1/n."""
    eps = 1.0 / n_actions
    return -eps * eps, (1.0 - eps) ** 2


def check_robot_type(value: str) -> str | None:
    """Return an error naming the problem if `value` is not a paper robot type, else None."""
    if value not in ROBOT_TYPES:
        return f'robot_type {value!r} is not one of {" ".join(ROBOT_TYPES)}'
    return None


def _bad_vector(name: str, values: Sequence[float], n_actions: int) -> str | None:
    """Return an error if `values` is not n_actions finite preference levels within eq 9."""
    if len(values) != n_actions:
        return f'{name} has {len(values)} values, expected {n_actions} (one per action)'
    low, high = preference_bounds(n_actions)
    for i, value in enumerate(values):
        if not math.isfinite(value):
            return f'{name}[{i}] is {value!r}, not a finite number'
        if not low - _TOLERANCE <= value <= high + _TOLERANCE:
            return (f'{name}[{i}] = {value!r} is outside the preference-level bounds '
                    f'[{low:g}, {high:g}] of eq 9')
    return None


def _bad_state(state: int, n_states: int) -> str | None:
    if not 0 <= state < n_states:
        return f'state {state} is out of range 0..{n_states - 1}'
    return None


def check_restore_runs(restore_runs: int) -> str | None:
    """Return an error if `restore_runs` (ConfigureRobot) means nothing, else None."""
    if restore_runs < TRIAL_OVER:
        return (f'restore_runs {restore_runs} means nothing: {FRESH_TRIAL} starts the trial '
                f'afresh, {TRIAL_OVER} ends it (its checkpoints are removed), k >= 0 restores '
                'the learner after k completed runs')
    return None


def check_tick(adviser: str, tick: int, learned: int, next_known: bool,
               in_trial: bool) -> tuple[bool, str]:
    """Decide at once what becomes of an advice request at lockstep `tick`.

    The coordinator sends every robot each tick before it sends the next, and an advisee
    asks at its own current tick, so an adviser that has learned tick `learned` can be asked
    for `learned` (answer now) or `learned + 1` (its own learn of it may still be on the
    way), never for more. After a configure (a new trial or a rollback) the next tick is not
    known (a new coordinator starts its own count), so any later tick may come; a robot no
    coordinator has configured is in no lockstep at all.

    Args:
        adviser: The answering robot's name (for the messages).
        tick: The request's tick (0: answer from the current table, no lockstep).
        learned: The last tick the adviser has learned (0: none yet).
        next_known: Whether it has learned a tick since its last configure.
        in_trial: Whether a coordinator has configured it for a trial.

    Returns:
        (wait, error): error non-empty: refuse the request now with it; else wait True: wait
        (bounded) until the adviser has learned `tick`; False: answer now.
    """
    if tick == 0 or tick == learned:
        return False, ''
    if tick < learned:
        return False, (f'tick {tick} has passed: {adviser} is at tick {learned}; a late answer '
                       'would be wrong')
    if next_known and tick > learned + 1:
        return False, (f'tick {tick} is out of reach: {adviser} is at tick {learned} and the '
                       f'lockstep brings it one tick at a time, so only ticks {learned} and '
                       f'{learned + 1} can be answered')
    if not next_known and not in_trial:
        return False, (f'tick {tick} is out of reach: {adviser} is in no trial (no coordinator '
                       'has configured it), so it learns no ticks')
    return True, ''


@dataclass(frozen=True, slots=True)
class AdviceReply:
    """The outcome of one advice request, ready to be copied into a response.

    Attributes:
        success: Whether `advice` is a valid answer.
        error: Why the request was refused; empty on success.
        advice: The adviser's advice for the requested state; None on failure.
    """

    success: bool
    error: str
    advice: Advice | None


def answer_advice_request(
    *,
    own_name: str,
    team: Sequence[str],
    n_states: int,
    n_actions: int,
    requester: str,
    state: int,
    advisee_preferences: Sequence[float],
    advise: Callable[[int], Advice | None],
) -> AdviceReply:
    """Validate an advice request and answer it from the adviser's own learner.

    Args:
        own_name: The answering robot's name.
        team: Names of the robots allowed to ask (the team's members).
        n_states: Number of discrete states of the task.
        n_actions: Number of actions.
        requester: Name of the asking robot, from the request.
        state: The advisee's state, from the request.
        advisee_preferences: The advisee's own preference levels (empty, or one per action).
        advise: The adviser's `advise(state)` (pure: it must not change the adviser).

    Returns:
        A reply with the advice, or with an error naming the first problem found.
    """
    if requester == own_name:
        return AdviceReply(False, f'requester {requester!r} is this robot; a robot does '
                                  'not advise itself', None)
    if requester not in team:
        return AdviceReply(False, f'requester {requester!r} is not on the team '
                                  f'({", ".join(team)})', None)
    error = _bad_state(state, n_states)
    if error is None and len(advisee_preferences) > 0:
        error = _bad_vector('advisee_preferences', advisee_preferences, n_actions)
    if error is not None:
        return AdviceReply(False, error, None)
    advice = advise(state)
    if advice is None:
        return AdviceReply(False, f'{own_name} has no advice to give (not ready)', None)
    return AdviceReply(True, '', advice)


def check_advice_reply(
    *,
    expected_adviser: str,
    n_actions: int,
    adviser: str,
    preferences: Sequence[float],
    confidence: float,
    known: bool,
    probabilities: Sequence[float],
    q_sum: float,
    q_values: Sequence[float] = (),
) -> tuple[Advice | None, str]:
    """Check an adviser's answer before the advice mechanism may use it.

    Args:
        expected_adviser: The robot the request was sent to.
        n_actions: Number of actions.
        adviser: The answering robot's name, from the response.
        preferences: K_m(s), from the response.
        confidence: psi_m(s), from the response.
        known: Whether the adviser visited the state, from the response.
        probabilities: p_m(s), from the response.
        q_sum: sum_a Q_m(s, a), from the response.
        q_values: Q_m(s, .), from the response: empty or one finite value per action.

    Returns:
        (advice, '') for a well-formed answer; (None, error) otherwise.
    """
    if adviser != expected_adviser:
        return None, f'answer from {adviser!r}, expected {expected_adviser!r}'
    error = _bad_vector('preferences', preferences, n_actions)
    if error is not None:
        return None, error
    if not math.isfinite(confidence) or not 0.0 <= confidence <= 1.0:
        return None, f'confidence {confidence!r} is not in [0, 1]'
    if len(probabilities) != n_actions:
        return None, (f'probabilities has {len(probabilities)} values, expected '
                      f'{n_actions}')
    for i, p in enumerate(probabilities):
        if not math.isfinite(p) or not -_TOLERANCE <= p <= 1.0 + _TOLERANCE:
            return None, f'probabilities[{i}] = {p!r} is not a probability'
    if abs(math.fsum(probabilities) - 1.0) > 1e-5:
        return None, f'probabilities sum to {math.fsum(probabilities)!r}, not 1'
    if not math.isfinite(q_sum):
        return None, f'q_sum {q_sum!r} is not finite'
    if len(q_values) not in (0, n_actions) or not all(math.isfinite(q) for q in q_values):
        return None, (f'q_values must be empty or {n_actions} finite values, got '
                      f'{list(q_values)!r}')
    advice = Advice(
        preferences=tuple(float(k) for k in preferences),
        confidence=float(confidence),
        known=bool(known),
        probabilities=tuple(float(p) for p in probabilities),
        q_sum=float(q_sum),
        q_values=tuple(float(q) for q in q_values),
    )
    try:  # the mechanism's own check, so that nothing accepted here can fail there
        check_advice(advice, n_actions, adviser)
    except ValueError as error:
        return None, str(error)
    return advice, ''
