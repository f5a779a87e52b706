"""Backends: who builds a trial's `Team` and `World` (protocols.py) from its `TeamSpec`.

`embedded` (the fast path) builds `RobotAgent`s and a `ForagingArena` in the worker process.
Other backends plug in through `register_backend(name, factory)`; a factory may be given as a
callable or as an import path 'package.module:function', which is what lets worker processes
(started with 'spawn', so they do not inherit the parent's registrations) find it. The ROS
backend of issue 6 is pre-registered by import path:

    preference_advice_ros.ros_backend.backend:make_team_and_world

A factory takes a `TeamSpec` and returns `(team, world)`; the runner closes both when the
trial ends (also on errors). Experts named in the spec are checkpoint files written by
`RobotAgent.save`; a backend loads them frozen.
"""

from __future__ import annotations

import dataclasses
import importlib
from collections.abc import Mapping, Sequence
from operator import call
from typing import Any

from preference_advice_ros.core.corruption import corrupt, corruption_seed
from preference_advice_ros.core.factory import kept_relevance, make_agent, params_from_sections
from preference_advice_ros.experiments.protocols import (
    BackendFactory,
    RobotRun,
    Team,
    TeamSpec,
    World,
)

_REGISTRY: dict[str, BackendFactory | str] = {
    'embedded': 'preference_advice_ros.experiments.backends:embedded_backend',
    'ros': 'preference_advice_ros.ros_backend.backend:make_team_and_world',
}


_MAX_JOBS: dict[str, int] = {}


def register_backend(name: str, factory: BackendFactory | str,
                     max_jobs: int | None = None) -> None:
    """Make a backend available to `--backend name`.

    Args:
        name: The backend's name on the command line.
        factory: A callable `factory(spec) -> (team, world)`, or its import path
            'package.module:function' (needed for worker processes to find it).
        max_jobs: At most this many trials at once (for example 1 for a backend whose
            processes share one ROS domain); None = as many as `--jobs`.

    Raises:
        ValueError: If the name is empty, the import path has no ':' or max_jobs < 1.
    """
    if not name or not isinstance(name, str):
        raise ValueError(f'backend name must be a non-empty string, got {name!r}')
    if isinstance(factory, str) and ':' not in factory:
        raise ValueError(f"backend {name}: import path {factory!r} must be 'module:function'")
    if max_jobs is not None and max_jobs < 1:
        raise ValueError(f'backend {name}: max_jobs must be >= 1, got {max_jobs}')
    _REGISTRY[name] = factory
    if max_jobs is None:
        _MAX_JOBS.pop(name, None)
    else:
        _MAX_JOBS[name] = max_jobs


def max_jobs(name: str, wanted: int) -> int:
    """The number of trials backend `name` may run at once when `wanted` are asked for."""
    return min(wanted, _MAX_JOBS.get(name, wanted))


def backend_names() -> tuple[str, ...]:
    """The registered backends' names."""
    return tuple(_REGISTRY)


def import_path(name: str) -> str | None:
    """The 'module:function' backend `name` is registered by, or None (a callable).

    Jobs carry it, so that a worker process that never saw the registration finds it.
    """
    factory = _REGISTRY.get(name)
    return factory if isinstance(factory, str) else None


def get_backend(name: str, path: str | None = None) -> BackendFactory:
    """Return the factory of backend `name`, importing it if it is given by path.

    Args:
        name: The backend's name.
        path: Its import path as the client registered it (a worker's registry may not
            know it); None = look `name` up.

    Raises:
        ValueError: If the backend is unknown or cannot be imported, saying why.
    """
    if path is None and name not in _REGISTRY:
        raise ValueError(f'unknown backend {name!r}; registered: {", ".join(_REGISTRY)}')
    factory = _REGISTRY[name] if path is None else path
    if isinstance(factory, str):
        module_name, _, attr = factory.partition(':')
        try:
            module = importlib.import_module(module_name)
        except ImportError as error:
            raise ValueError(f'backend {name!r} is not available: cannot import '
                             f'{module_name} ({error})') from error
        try:
            factory = getattr(module, attr)
        except AttributeError:
            raise ValueError(f'backend {name!r}: {module_name} has no {attr}') from None
    if not callable(factory):
        raise ValueError(f'backend {name!r}: {factory!r} is not callable')
    return factory


def is_picklable_backend(name: str) -> bool:
    """Whether worker processes can find backend `name` (it is registered by import path)."""
    return isinstance(_REGISTRY.get(name), str)


# ---------------------------------------------------------------------------------------------
# The embedded backend: RobotAgents and a ForagingArena in this process.


def learning_params(learning: Mapping[str, Mapping[str, Any]] | None = None) -> dict[str, Any]:
    """The core's parameter objects of the effective learning sections.

    Args:
        learning: Section -> key -> value (a `TeamSpec.learning`); None or empty = the
            effective configuration read now (config/learning.yaml, profile `paper`).

    Returns:
        {'learner': LearnerParams, 'preference_advice': ..., 'advice_exchange': ...}.
    """
    if not learning:
        from preference_advice_ros.profiles import load_configuration

        learning = load_configuration().learning()
    return params_from_sections(learning)


def make_arena(robot_types: Sequence[str], max_iterations: int,
               arena: Mapping[str, Any] | None = None) -> Any:
    """A `ForagingArena` for the team with the given cap.

    Args:
        robot_types: The team, in robot order.
        max_iterations: The run's iteration cap.
        arena: The effective arena section (a `TeamSpec.arena`); None or empty =
            config/arena.yaml as it is now. `max_iterations` wins over its cap.
    """
    from preference_advice_ros.world.arena import ForagingArena
    from preference_advice_ros.world.config import ArenaConfig

    base = ArenaConfig.from_mapping(arena) if arena else ArenaConfig.from_yaml()
    config = dataclasses.replace(base, max_iterations=max_iterations)
    return ForagingArena(list(robot_types), config)


class EmbeddedTeam:
    """The `Team` protocol over `RobotAgent`s in this process.

    Experts are loaded from their checkpoints and frozen; every robot's advisers are the
    agent objects themselves (advising only reads them).
    """

    def __init__(self, spec: TeamSpec, n_states: int, n_actions: int) -> None:
        """Build the robots and load the experts of `spec`."""
        by_name: dict[str, Any] = {}
        params = learning_params(spec.learning)
        for expert in spec.experts:
            agent = make_agent(expert.name, expert.robot_type, 'none', expert.seed, n_states,
                               n_actions, params)
            agent.load(expert.path, check_name=False)  # trained as robot_0
            agent.freeze()
            by_name[expert.name] = agent
        self.agents = [make_agent(r.name, r.robot_type, r.mechanism, r.seed, n_states,
                                  n_actions, params) for r in spec.robots]
        for robot, agent in zip(spec.robots, self.agents, strict=True):
            by_name[robot.name] = agent
        seeds = {r.name: r.seed for r in spec.robots} | {e.name: e.seed for e in spec.experts}
        for adviser, kind in spec.corruptions:  # its answers, to every advisee
            if adviser not in by_name:
                raise ValueError(f'trial {spec.key}: corrupted adviser {adviser} is not on '
                                 'the team')
            seed = corruption_seed(seeds[adviser]) if kind == 'random' else None
            by_name[adviser] = corrupt(by_name[adviser], kind, seed)
        try:
            self.advisers = [[by_name[a] for a in r.advisers] for r in spec.robots]
        except KeyError as error:
            raise ValueError(f'trial {spec.key}: adviser {error} is not on the team') from None
        self.adviser_names = [r.advisers for r in spec.robots]
        self.mechanisms = [r.mechanism for r in spec.robots]
        # Bound methods resolved once: the two phases below run once per iteration.
        self._learns = [agent.learn for agent in self.agents]
        self._acts = [(agent.act, advisers)
                      for agent, advisers in zip(self.agents, self.advisers, strict=True)]
        self._act_calls = [agent.act for agent in self.agents]

    def begin_run(self, run: int) -> None:
        """Start a run for every robot."""
        for agent in self.agents:
            agent.begin_run()

    def learn(self, states: Sequence[int], rewards: Sequence[float],
              done: Sequence[bool]) -> None:
        """Learn phase, robot 0 first (each robot only touches itself)."""
        n = len(self._learns)
        if len(states) != n or len(rewards) != n or len(done) != n:
            raise ValueError(f'learn: {len(states)} states, {len(rewards)} rewards, '
                             f'{len(done)} flags for {n} robots')
        for _ in map(call, self._learns, states, rewards, done):  # the loop in C
            pass

    def act(self, states: Sequence[int], done: Sequence[bool]) -> list[int | None]:
        """Act phase: advisers are only read."""
        n = len(self._acts)
        if len(states) != n or len(done) != n:
            raise ValueError(f'act: {len(states)} states, {len(done)} flags for {n} robots')
        if not any(done):  # every robot acts: the loop in C
            return list(map(call, self._act_calls, states, self.advisers))
        return [None if finished else act(state, advisers)
                for (act, advisers), state, finished in zip(self._acts, states, done,
                                                            strict=True)]

    def end_run(self, states: Sequence[int], rewards: Sequence[float],
                done: Sequence[bool]) -> list[RobotRun]:
        """Final learn, then each robot's statistics."""
        self.learn(states, rewards, done)
        out = []
        for agent, names, mechanism in zip(self.agents, self.adviser_names, self.mechanisms,
                                           strict=True):
            stats = agent.end_run()
            out.append(RobotRun(stats.steps, stats.requested_steps, stats.accepted_steps,
                                stats.total_reward, kept_relevance(mechanism, stats, names),
                                stats.polls, stats.accepts))
        return out

    def close(self) -> None:
        """Nothing to release in one process."""


def embedded_backend(spec: TeamSpec) -> tuple[Team, World]:
    """The fast path: the team and the arena in this process."""
    world = make_arena(spec.robot_types, spec.max_iterations, spec.arena)
    try:
        team = EmbeddedTeam(spec, world.n_states, world.n_actions)
    except BaseException:
        world.close()
        raise
    return team, world
