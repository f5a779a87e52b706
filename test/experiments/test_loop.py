"""The lockstep loop against scripted Team/World doubles, the metrics, the backend registry."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from preference_advice_ros.experiments import backends, loop
from preference_advice_ros.experiments.protocols import RobotRun, Team, World


@dataclass
class Step:
    states: list[int]
    rewards: list[float]
    done: list[bool]
    finished: bool
    truncated: bool
    iteration: int


@dataclass
class Metrics:
    iterations: int
    effort: tuple[int, ...]
    reward: tuple[float, ...]


class ScriptedWorld:
    """Two robots; robot 0 is done after iteration 2, the run finishes at iteration 3."""

    def __init__(self, log: list, cap: int = 100) -> None:
        self.log = log
        self.cap = cap

    def reset(self, seed: int) -> list[int]:
        self.log.append(('reset', seed))
        self.i = 0
        self.done = [False, False]
        self.effort = [0, 0]
        self.reward = [0.0, 0.0]
        return [0, 0]

    def step(self, actions):
        self.log.append(('step', tuple(actions)))
        self.i += 1
        rewards = [0.0, 0.0]
        for r, a in enumerate(actions):
            if a is not None:
                self.effort[r] += 1
                rewards[r] = 1.0 + r
                self.reward[r] += rewards[r]
        if self.i == 2:
            self.done[0] = True
        if self.i == 3:
            self.done[1] = True
        finished = all(self.done)
        return Step([self.i, self.i + 10], rewards, list(self.done), finished,
                    self.i >= self.cap and not finished, self.i)

    def metrics(self):
        return Metrics(self.i, tuple(self.effort), tuple(self.reward))

    def close(self):
        pass


class RecordingTeam:
    def __init__(self, log: list) -> None:
        self.log = log
        self.steps = [0, 0]

    def begin_run(self, run):
        self.log.append(('begin', run))
        self.steps = [0, 0]

    def learn(self, states, rewards, done):
        self.log.append(('learn', tuple(states), tuple(rewards), tuple(done)))

    def act(self, states, done):
        self.log.append(('act', tuple(states), tuple(done)))
        actions = []
        for r, d in enumerate(done):
            actions.append(None if d else 0)
            self.steps[r] += 0 if d else 1
        return actions

    def end_run(self, states, rewards, done):
        self.log.append(('end', tuple(states), tuple(rewards), tuple(done)))
        return [RobotRun(self.steps[0], 1, 0, 3.0, (('robot_1', 0.5),)),
                RobotRun(self.steps[1], 3, 3, 6.0, (('robot_0', 0.25),))]

    def close(self):
        pass


def test_doubles_satisfy_the_protocols():
    log: list = []
    assert isinstance(RecordingTeam(log), Team)
    assert isinstance(ScriptedWorld(log), World)


def test_one_run_follows_the_lockstep_contract():
    log: list = []
    record = loop.run_once(RecordingTeam(log), ScriptedWorld(log), 4, 99,
                           ('robot_0', 'robot_1'), True)
    assert log == [
        ('reset', 99),
        ('begin', 4),
        ('learn', (0, 0), (0.0, 0.0), (False, False)),
        ('act', (0, 0), (False, False)),
        ('step', (0, 0)),
        ('learn', (1, 11), (1.0, 2.0), (False, False)),
        ('act', (1, 11), (False, False)),
        ('step', (0, 0)),
        # robot 0 is done: it learns its terminal transition, then takes no action
        ('learn', (2, 12), (1.0, 2.0), (True, False)),
        ('act', (2, 12), (True, False)),
        ('step', (None, 0)),
        # final learn at the run's end
        ('end', (3, 13), (0.0, 2.0), (True, True)),
    ]
    assert record.iterations == 3
    assert record.effort == 2 + 3
    assert record.avg_reward == pytest.approx((2.0 / 3 + 6.0 / 3) / 2)
    assert record.advice_requested == pytest.approx((1 / 2 + 3 / 3) / 2)
    assert record.advice_accepted == pytest.approx((0 / 2 + 3 / 3) / 2)
    assert record.relevance == (('robot_0', 'robot_1', 0.5), ('robot_1', 'robot_0', 0.25))
    assert record.robot_steps == 5


def test_without_advice_the_fractions_are_none():
    log: list = []
    record = loop.run_once(RecordingTeam(log), ScriptedWorld(log), 0, 1,
                           ('robot_0', 'robot_1'), False)
    assert record.advice_requested is None and record.advice_accepted is None


def test_a_truncated_run_stops_at_the_cap():
    log: list = []
    world = ScriptedWorld(log, cap=1)
    record = loop.run_once(RecordingTeam(log), world, 0, 1, ('robot_0', 'robot_1'), False)
    assert record.iterations == 1
    assert sum(1 for entry in log if entry[0] == 'step') == 1


def test_trial_run_seeds_derive_from_the_trial_seed():
    log: list = []
    records = loop.run_trial(RecordingTeam(log), ScriptedWorld(log), 123, 3,
                             ('robot_0', 'robot_1'), False)
    assert len(records) == 3
    seeds = [entry[1] for entry in log if entry[0] == 'reset']
    assert seeds == [loop.run_seed(123, r) for r in range(3)]
    assert len(set(seeds)) == 3
    assert loop.trial_seed(1, 1, 'x', 0) != loop.trial_seed(1, 1, 'x', 1)


def test_a_mismatched_team_is_an_error_naming_it():
    with pytest.raises(RuntimeError, match='3 robots'):
        log: list = []
        loop.run_once(RecordingTeam(log), ScriptedWorld(log), 0, 1, ('a', 'b', 'c'), False)


def test_backend_registry():
    with pytest.raises(ValueError, match='unknown backend'):
        backends.get_backend('nope')

    def factory(spec):
        return RecordingTeam([]), ScriptedWorld([])

    backends.register_backend('test-double', factory)
    assert backends.get_backend('test-double') is factory
    assert not backends.is_picklable_backend('test-double')
    backends.register_backend('by-path', 'preference_advice_ros.experiments.backends:'
                                         'embedded_backend')
    assert backends.get_backend('by-path') is backends.embedded_backend
    assert backends.is_picklable_backend('by-path')
    backends.register_backend('missing', 'no_such_module_xyz:factory')
    with pytest.raises(ValueError, match='not available'):
        backends.get_backend('missing')
    with pytest.raises(ValueError, match='module:function'):
        backends.register_backend('bad', 'no_colon')
    backends.register_backend('one-at-a-time', factory, max_jobs=1)
    assert backends.max_jobs('one-at-a-time', 8) == 1
    assert backends.max_jobs('embedded', 8) == 8
