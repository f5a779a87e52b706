"""A PettingZoo `ParallelEnv` over the foraging arena, for any multi-agent learner.

Agents are `robot_0`, `robot_1`, ...; an observation is the robot's discrete state (a
`Discrete(n_states)` integer), an action one of the four actions (`Discrete(4)`). A robot
whose item is returned is terminated; the iteration cap truncates every live robot. Finished
agents are removed from `agents`, per PettingZoo's rules.

Seeding: `reset(seed=s)` reseeds the env's own generator, from which each run's seed is
drawn; `reset()` without a seed draws the next run seed from it (a never-seeded env starts
from fresh entropy, as in Gymnasium).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from preference_advice_ros.world.arena import ForagingArena, n_actions
from preference_advice_ros.world.config import ArenaConfig


class ForagingParallelEnv(ParallelEnv):
    """The foraging arena as a PettingZoo parallel environment.

    Args:
        robot_types: One type name per robot (see `arena.ROBOT_TYPES`).
        config: The arena's parameters (defaults to `ArenaConfig()`).
        render_mode: None or 'rgb_array' (a top-down picture like the paper's Fig. 1).
    """

    metadata = {'name': 'preference_advice_foraging_v0', 'render_modes': ['rgb_array'],
                'is_parallelizable': True}

    def __init__(self, robot_types: Sequence[str] = ('S-NR', 'F-NR', 'S-R', 'F-R'),
                 config: ArenaConfig | None = None, render_mode: str | None = None) -> None:
        if render_mode not in (None, 'rgb_array'):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.arena = ForagingArena(robot_types, config)
        self.render_mode = render_mode
        self.possible_agents = [f'robot_{i}' for i in range(self.arena.n_robots)]
        self._index = {name: i for i, name in enumerate(self.possible_agents)}
        self.agents: list[str] = []
        self._observation_spaces = {a: spaces.Discrete(self.arena.n_states)
                                    for a in self.possible_agents}
        self._action_spaces = {a: spaces.Discrete(n_actions) for a in self.possible_agents}
        self.observation_spaces = self._observation_spaces
        self.action_spaces = self._action_spaces
        #: The global state (`state()`): every robot's discrete state, in robot order.
        self.state_space = spaces.Box(0, self.arena.n_states - 1, (self.arena.n_robots,),
                                      dtype=np.int64)
        self._seeds: np.random.Generator | None = None

    def observation_space(self, agent: str) -> spaces.Discrete:
        """The agent's observation space (`Discrete(n_states)`), the same object each time."""
        return self._observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Discrete:
        """The agent's action space (`Discrete(4)`), the same object each time (seeding)."""
        return self._action_spaces[agent]

    def reset(self, seed: int | None = None,
              options: dict[str, Any] | None = None
              ) -> tuple[dict[str, int], dict[str, dict[str, int]]]:
        """Start a run; see the module docstring for seeding. `options` is accepted, unused."""
        if seed is not None:
            if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
                raise ValueError(f'seed must be an integer >= 0 or None, got {seed!r}')
            self._seeds = np.random.default_rng(int(seed))
        elif self._seeds is None:
            self._seeds = np.random.default_rng()
        run_seed = int(self._seeds.integers(0, 2**63 - 1))
        states = self.arena.reset(run_seed)
        self.agents = list(self.possible_agents)
        observations = {a: states[i] for i, a in enumerate(self.agents)}
        infos = {a: {'run_seed': run_seed} for a in self.agents}
        return observations, infos

    def step(self, actions: dict[str, int]) -> tuple[dict[str, int], dict[str, float],
                                                     dict[str, bool], dict[str, bool],
                                                     dict[str, dict[str, int]]]:
        """Apply one action per live agent.

        Raises:
            ValueError: If a live agent has no action, a finished or unknown agent has one,
                or an action is invalid.
        """
        if not self.agents:
            raise ValueError('no live agents: the run is over, call reset()')
        unknown = set(actions) - set(self.agents)
        if unknown:
            raise ValueError(f'actions for agents that are not live: {sorted(unknown)}')
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f'live agents without an action: {missing}')
        per_robot: list[int | None] = [None] * self.arena.n_robots
        for agent, action in actions.items():
            per_robot[self._index[agent]] = int(action)
        result = self.arena.step(per_robot)
        live = self.agents
        observations = {a: result.states[self._index[a]] for a in live}
        rewards = {a: result.rewards[self._index[a]] for a in live}
        # A robot terminates when it is done; with done_robots_act robots are never done,
        # so the run's end (every item returned) terminates them all.
        terminations = {a: result.done[self._index[a]] or result.finished for a in live}
        truncations = {a: result.truncated and not terminations[a] for a in live}
        infos = {a: {'iteration': result.iteration} for a in live}
        self.agents = [a for a in live if not (terminations[a] or truncations[a])]
        return observations, rewards, terminations, truncations, infos

    def render(self) -> np.ndarray | None:
        """An RGB picture of the arena when render_mode is 'rgb_array', else None."""
        if self.render_mode != 'rgb_array':
            return None
        from preference_advice_ros.world.render import render_rgb

        return render_rgb(self.arena.snapshot())

    def state(self) -> np.ndarray:
        """Every robot's current discrete state (a global view for centralised learners).

        An element of `state_space`.
        """
        return np.asarray(self.arena.states, dtype=np.int64)

    def close(self) -> None:
        """Release the arena's pybullet client."""
        self.arena.close()
