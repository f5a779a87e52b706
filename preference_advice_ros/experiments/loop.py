"""The lockstep loop: one run, one trial (the coordinator's logic, with or without ROS).

Everything here is backend-neutral: it drives a `Team` and a `World` (protocols.py) and turns
what they report into rows. Bookkeeping is per run, never per step; the step loop itself only
calls the three phases and reads the world's flags.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from preference_advice_ros.core.seeding import derive
from preference_advice_ros.experiments.protocols import RobotRun, Team, World

#: Called after every run with (run index from 0, the run's record).
RunCallback = Callable[[int, 'RunRecord'], None]


@dataclass(frozen=True, slots=True)
class RunRecord:
    """The metrics of one run (paper section 5; docs: where-the-paper-is-silent, Metrics).

    Attributes:
        iterations: Iterations the run took (at most the cap).
        effort: Actions taken by all robots while they had an item to deliver.
        avg_reward: Mean over robots of (reward in the run / iterations).
        advice_requested: Mean over robots of the share of its steps at which at least one
            adviser was polled; None without advice.
        advice_accepted: Mean over robots of the share of its steps at which at least one
            advice was accepted; None without advice.
        relevance: (advisee, adviser, omega) at the run's end (Preference Advice only).
        robot_steps: Actions taken by all robots (for throughput).
        advice_polls: Advisers asked by all robots (one request and one answer each); None
            without advice or when the backend does not report it.
        advice_given: Advice followed by all robots; None likewise.
    """

    iterations: int
    effort: int
    avg_reward: float
    advice_requested: float | None
    advice_accepted: float | None
    relevance: tuple[tuple[str, str, float], ...]
    robot_steps: int
    advice_polls: int | None = None
    advice_given: int | None = None


def trial_seed(seed: int, exp: int, condition: str, trial: int) -> int:
    """The seed of one trial (docs/design.md): every run and robot seed derives from it."""
    return derive(seed, 'exp', exp, 'condition', condition, 'trial', trial)


def run_seed(seed_of_trial: int, run: int) -> int:
    """The world's layout seed of run `run` (from 0) of a trial."""
    return derive(seed_of_trial, 'run', run)


def robot_seed(seed_of_trial: int, index: int) -> int:
    """The seed of robot `index` of a trial."""
    return derive(seed_of_trial, 'robot', index)


def run_once(team: Team, world: World, run: int, seed: int, names: tuple[str, ...],
             has_advice: bool) -> RunRecord:
    """Drive one run through the lockstep loop and collect its metrics.

    Args:
        team: The robots (advisers included).
        world: The arena, already built for the team's robot types.
        run: Index of the run within the trial, from 0.
        seed: The world's layout seed for this run.
        names: The robots' names, in robot order (advisees in relevance rows).
        has_advice: Whether the advice fractions are recorded (False: None).

    Raises:
        RuntimeError: If the world's reset or metrics disagree with the team's size.
    """
    states = world.reset(seed)
    n = len(names)
    if len(states) != n:
        raise RuntimeError(f'world reset returned {len(states)} states for {n} robots')
    team.begin_run(run)
    rewards: Sequence[float] = (0.0,) * n
    done: Sequence[bool] = (False,) * n
    learn, act, step = team.learn, team.act, world.step
    while True:
        learn(states, rewards, done)
        result = step(act(states, done))
        states, rewards, done = result.states, result.rewards, result.done
        if result.finished or result.truncated:
            break
    stats = team.end_run(states, rewards, done)
    metrics = world.metrics()
    return make_record(metrics.iterations, metrics.effort, metrics.reward, stats, names,
                       has_advice)


def make_record(iterations: int, effort: Sequence[int], reward: Sequence[float],
                stats: list[RobotRun],
                names: tuple[str, ...], has_advice: bool) -> RunRecord:
    """Turn a run's world metrics and robot statistics into its record.

    Raises:
        RuntimeError: If the numbers of robots disagree or a robot took no step.
    """
    n = len(names)
    if len(stats) != n or len(effort) != n or len(reward) != n:
        raise RuntimeError(f'run end: {len(stats)} robot statistics, {len(effort)} efforts, '
                           f'{len(reward)} rewards for {n} robots')
    if iterations < 1:
        raise RuntimeError(f'run end: the world reports {iterations} iterations')
    avg_reward = sum(float(r) / iterations for r in reward) / n
    requested = accepted = None
    if has_advice:
        if any(s.steps < 1 for s in stats):
            raise RuntimeError('run end: a robot reports no steps in the run')
        requested = sum(s.requested_steps / s.steps for s in stats) / n
        accepted = sum(s.accepted_steps / s.steps for s in stats) / n
    relevance = tuple((name, adviser, float(omega))
                      for name, s in zip(names, stats, strict=True)
                      for adviser, omega in s.relevance)
    polls: int | None = None
    given: int | None = None
    if has_advice and all(s.polls is not None and s.accepts is not None for s in stats):
        # `or 0` only for the type checker: neither is None here.
        polls = sum(int(s.polls or 0) for s in stats)
        given = sum(int(s.accepts or 0) for s in stats)
    return RunRecord(int(iterations), int(sum(int(e) for e in effort)), avg_reward, requested,
                     accepted, relevance, int(sum(s.steps for s in stats)), polls, given)


def run_trial(team: Team, world: World, seed_of_trial: int, runs: int,
              names: tuple[str, ...], has_advice: bool,
              on_run: RunCallback | None = None) -> list[RunRecord]:
    """Run `runs` runs of one trial with the same team (learning carries over between runs).

    Args:
        team: The trial's robots, fresh (novices or loaded experts).
        world: The trial's arena.
        seed_of_trial: The trial seed; run r's layout seed is `run_seed(seed_of_trial, r)`.
        runs: Runs to do.
        names: The robots' names in robot order.
        has_advice: Whether the advice fractions are recorded.
        on_run: Called after each run (progress, expert snapshots).

    Returns:
        One record per run, in order.
    """
    records = []
    for run in range(runs):
        record = run_once(team, world, run, run_seed(seed_of_trial, run), names, has_advice)
        records.append(record)
        if on_run is not None:
            on_run(run, record)
    return records
