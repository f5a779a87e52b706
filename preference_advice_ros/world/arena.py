"""The foraging arena of the paper's case study (section 4, Table 1, Fig. 1).

A 10 m x 10 m walled arena with four round obstacles, a target zone, one item per robot and
a circle of rough terrain at the centre. Robots are discs of four types (slow or fast, rugged
or not) with four actions; each must fetch its own item and bring it into the zone. The
rules follow the paper, and the project's notes where the paper is silent:

- move_forward goes one step along the heading unless the end pose would overlap a wall, an
  obstacle, another robot (robots whose centre is inside the target zone do not count) or,
  for a non-rugged robot, the rough terrain; a blocked move leaves the robot in place.
- rotate_left / rotate_right turn by +/- turn_angle.
- interact attaches the robot's own item if its centre is within interact_range and the
  robot is not carrying; the item then sits on the robot's centre and moves with it.
- An item that lies entirely inside the zone is returned and dropped; its robot is done and
  takes no more actions (with `done_robots_act`, as in the authors' code, it goes on acting
  without an item until the run ends). A run ends when all items are returned (finished) or
  after max_iterations iterations (truncated).
- Rewards (Table 1, checked in this order): item returned; carrying (before the action) and
  the item moved >= delta_d towards / away from the zone; not carrying and the robot moved
  >= delta_d towards / away from its item; otherwise. delta_d = 30 % of the step.
- State (see `state.py`): item distance and angle (bin 0 and sector 0 while carrying), goal
  distance and angle, and for each ray (-pi/10, 0, +pi/10 from the heading, 2 m) the hit
  distance bin and type (rigid or terrain); no hit is the last bin, rigid. Rays ignore the
  robot's own item and any body that contains the robot's centre (its own body, the carried
  item, the terrain under a rugged robot); `rays_detect_items` and `rays_detect_robots` make
  the other items and robots invisible.

The per-iteration work (rules, rewards, rays, state codes) is compiled (`kernels.py`) over a
run state held in small numpy arrays; pybullet (behind `physics.py`) casts all robots' rays of
an iteration in one batch, or with `sensing: exact` the exact compiled caster (`exact.py`)
does, with the same answers up to Bullet's error. A robot that stays put (a blocked move,
interact) while no body moves near its rays keeps its last hits instead of casting again: the
first hit along a ray depends only on the bodies near it, so the run is bit for bit the one
casting every ray (test_world_ray_cache.py); `bench world` prints the share of rays cast.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from preference_advice_ros.world import kernels as _k
from preference_advice_ros.world import physics as _physics
from preference_advice_ros.world.bodies import TERRAIN, WALL
from preference_advice_ros.world.config import ArenaConfig
from preference_advice_ros.world.exact import ExactWorld, WorldBodies
from preference_advice_ros.world.layout import Layout, check_layout, random_layout, terrain_centre
from preference_advice_ros.world.state import (
    ACTION_NAMES,
    N_ACTIONS,
    N_STATES,
    ROBOT_TYPES,
    StateSpace,
)

_TYPE_TRAITS = {'S-NR': (False, False), 'F-NR': (True, False), 'S-R': (False, True),
                'F-R': (True, True)}  # name -> (fast, rugged)

n_states = N_STATES
"""States per robot with the default configuration (625,000)."""
n_actions = N_ACTIONS
"""Actions per robot."""
MOVE_FORWARD, ROTATE_LEFT, ROTATE_RIGHT, INTERACT = range(N_ACTIONS)

TWO_PI = 2.0 * math.pi
_hypot = math.hypot


def robot_traits(robot_type: str) -> tuple[bool, bool]:
    """(fast, rugged) of a robot type name.

    Raises:
        ValueError: If the name is not one of `ROBOT_TYPES`.
    """
    try:
        return _TYPE_TRAITS[robot_type]
    except (KeyError, TypeError):
        raise ValueError(f'unknown robot type {robot_type!r}; expected one of '
                         f'{ROBOT_TYPES}') from None


class StepResult(NamedTuple):
    """What one iteration produced (a named tuple: built once per step, cheaply)."""

    states: list[int]
    """Each robot's state after the iteration (a done robot keeps its last state)."""
    rewards: list[float]
    """Each robot's reward for its action (0.0 for robots that did not act)."""
    done: list[bool]
    """Whether each robot is done: it takes no more actions and its last transition was
    terminal. That is 'its item has been returned', or never with `done_robots_act`."""
    finished: bool
    """All items have been returned."""
    truncated: bool
    """The iteration cap was reached with items left."""
    iteration: int
    """Iterations completed in this run (1 after the first step)."""
    returned: list[bool]
    """Whether each robot's item has been returned."""


@dataclass(frozen=True, slots=True)
class RunMetrics:
    """Per-run metrics the experiments need (paper section 5)."""

    iterations: int
    """Iterations the run took so far."""
    effort: tuple[int, ...]
    """Per robot, the actions it took while it had an item to deliver."""
    reward: tuple[float, ...]
    """Per robot, the sum of its rewards in the run."""
    returned: tuple[bool, ...]
    """Per robot, whether its item was returned."""

    @property
    def total_effort(self) -> int:
        """Actions taken by all robots while they had an item to deliver."""
        return sum(self.effort)

    @property
    def average_reward(self) -> float:
        """Mean over robots of (reward in the run / iterations) (notes, ref)."""
        if self.iterations == 0:
            return 0.0
        return sum(self.reward) / (len(self.reward) * self.iterations)


@dataclass(frozen=True, slots=True)
class Snapshot:
    """Everything needed to draw or publish the arena at one moment."""

    iteration: int
    """Iterations completed in the run."""
    robot_types: tuple[str, ...]
    """Type of each robot."""
    robots: tuple[tuple[float, float, float], ...]
    """(x, y, heading) of each robot."""
    items: tuple[tuple[float, float], ...]
    """Centre of each item."""
    assignment: tuple[int, ...]
    """assignment[i] is robot i's item."""
    carrying: tuple[bool, ...]
    """Whether each robot carries its item."""
    done: tuple[bool, ...]
    """Whether each robot's item has been returned."""
    layout: Layout
    """The run's starting layout (zone, obstacles, initial items and robots)."""
    terrain: tuple[float, float]
    """Centre of the rough terrain."""
    rays: tuple[tuple[tuple[float | None, str | None], ...], ...]
    """Per robot and ray (from -spacing to +spacing) at the last sensing: (distance from
    the robot's centre, 'rigid' or 'terrain'), or (None, None) when the ray hit nothing."""
    config: ArenaConfig
    """The arena's parameters (sizes of everything)."""


class ForagingArena:
    """The foraging arena for a team of robots.

    Args:
        robot_types: One type name per robot (from `ROBOT_TYPES`); robot i is the i-th.
        config: The arena's parameters; defaults to `ArenaConfig()` (= config/arena.yaml).

    Raises:
        ValueError: On an unknown robot type, no robots, too many robots or a bad config.
    """

    ROBOT_TYPES = ROBOT_TYPES
    n_actions = n_actions

    def __init__(self, robot_types: Sequence[str], config: ArenaConfig | None = None) -> None:
        if isinstance(robot_types, str) or not isinstance(robot_types, Sequence):
            raise ValueError('robot_types must be a sequence of type names such as '
                             f"['S-NR', 'F-R'], got {robot_types!r}")
        if not robot_types:
            raise ValueError('robot_types must name at least one robot')
        traits = [robot_traits(t) for t in robot_types]
        if len(robot_types) > _physics.MAX_ITEMS:
            raise ValueError(f'at most {_physics.MAX_ITEMS} robots are supported, '
                             f'got {len(robot_types)}')
        if config is None:
            config = ArenaConfig()
        if not isinstance(config, ArenaConfig):
            raise ValueError(f'config must be an ArenaConfig, got {type(config).__name__}')
        self.config = config
        self.robot_types: tuple[str, ...] = tuple(robot_types)
        self.n_robots = n = len(robot_types)
        self.space = StateSpace(config.distance_bins, config.angle_sectors, config.ray_count)
        self.n_states = self.space.size
        c = config
        self._rugged = [r for _, r in traits]
        self._range = c.sensor_range
        self._return_r = 0.5 * c.zone_diameter - 0.5 * c.item_diameter
        self._terrain = terrain_centre(c)
        bodies: WorldBodies = {'size': c.size, 'obstacle_count': c.obstacle_count,
                               'obstacle_radius': 0.5 * c.obstacle_diameter,
                               'terrain_centre': self._terrain,
                               'terrain_radius': 0.5 * c.terrain_diameter, 'n_items': n,
                               'item_radius': 0.5 * c.item_diameter, 'n_robots': n,
                               'robot_radius': 0.5 * c.robot_diameter,
                               'items_visible': c.rays_detect_items,
                               'robots_visible': c.rays_detect_robots}
        # The ray caster (named _physics for either): both number the bodies alike and answer
        # in one format, so the kernels, the ray cache and the own-item recast are shared.
        self._physics: _physics.PhysicsWorld | ExactWorld = (
            ExactWorld(**bodies) if c.sensing == 'exact'
            else _physics.PhysicsWorld(**bodies, body_shape=c.body_shape))
        ph = self._physics
        self._kind = ph.kind
        if ph.items != list(range(ph.items[0], ph.items[0] + n)) or ph.robots != list(
                range(ph.robots[0], ph.robots[0] + n)):
            raise RuntimeError('pybullet did not number the items and robots consecutively')
        # The run state and parameters the kernels work on, in two buffers (kernels.py
        # names the columns) with named views into them.
        at, world_size, ints_size = _k.layout(n, c.obstacle_count, c.ray_count)
        self._world = world = np.zeros(world_size)
        self._ints = ints = np.zeros(ints_size, dtype=np.int64)
        self._robots = world[at['robots']:at['items']].reshape(n, _k.ROBOT_COLUMNS)
        self._items = world[at['items']:at['obstacles']].reshape(n, 2)
        self._obstacles = world[at['obstacles']:at['rewards']].reshape(-1, 2)
        self._rewards = world[at['rewards']:at['rewards'] + n]
        self._flags = ints[at['flags']:at['actions']].reshape(n, _k.FLAG_COLUMNS)
        self._actions = ints[at['actions']:at['states']]
        self._states = ints[at['states']:at['states'] + n]
        self._robots[:, _k.STEP] = [c.fast_step if f else c.slow_step for f, _ in traits]
        self._robots[:, _k.DELTA_D] = [c.delta_d_fraction * (c.fast_step if f else c.slow_step)
                                       for f, _ in traits]
        self._flags[:, _k.RUGGED] = self._rugged
        world[_k.G_SIZE] = c.size
        world[_k.G_ROBOT_R] = 0.5 * c.robot_diameter
        world[_k.G_OBSTACLE_R] = 0.5 * c.obstacle_diameter
        world[_k.G_ZONE_R] = 0.5 * c.zone_diameter
        world[_k.G_RETURN_R] = self._return_r  # an item centre within this is returned
        world[_k.G_TERRAIN_X], world[_k.G_TERRAIN_Y] = self._terrain
        world[_k.G_TERRAIN_R] = 0.5 * c.terrain_diameter
        world[_k.G_ITEM_R] = 0.5 * c.item_diameter
        world[_k.G_TURN] = c.turn_angle
        world[_k.G_INTERACT_R] = c.interact_range
        world[_k.G_RANGE] = c.sensor_range
        world[_k.G_BINS_PER_M] = c.distance_bins / c.sensor_range
        world[_k.G_SECTORS_PER_RAD] = c.angle_sectors / TWO_PI
        world[_k.G_HALF_SECTOR] = 0.5 * (TWO_PI / c.angle_sectors)
        world[_k.G_RAY_Z] = _physics.RAY_HEIGHT
        world[_k.G_REWARD_RETURNED] = c.reward_returned
        world[_k.G_REWARD_CLOSER] = c.reward_closer
        world[_k.G_REWARD_FARTHER] = c.reward_farther
        world[_k.G_REWARD_OTHERWISE] = c.reward_otherwise
        world[_k.G_OFFSETS:at['robots']] = [(k - 0.5 * (c.ray_count - 1)) * c.ray_spacing
                                            for k in range(c.ray_count)]
        ints[_k.S_N] = n
        ints[_k.S_BINS] = c.distance_bins
        ints[_k.S_SECTORS] = c.angle_sectors
        ints[_k.S_RAYS] = c.ray_count
        ints[_k.S_ZONE_ROBOTS_BLOCK] = c.zone_robots_block
        ints[_k.S_DONE_ROBOTS_ACT] = c.done_robots_act
        ints[_k.S_CARRIED_AHEAD] = c.carried_item_angle == 'ahead'
        ints[_k.S_ITEM_BODY0] = ph.items[0]
        ints[_k.S_ROBOT_BODY0] = ph.robots[0]
        ints[_k.S_TERRAIN_BODY] = ph.terrain
        ints[_k.S_ITEMS_VISIBLE] = c.rays_detect_items
        ints[_k.S_ROBOTS_VISIBLE] = c.rays_detect_robots
        ints[_k.S_RAY_RULES] = (
            (_k.RAY_BLANK_BEHIND_TERRAIN if c.rays_behind_terrain == 'blank' else 0)
            | (_k.RAY_WALL_CLIPPED_END if c.wall_range == 'clipped_end' else 0)
            | (_k.RAY_IN_TERRAIN if c.rays_in_terrain == 'terrain' else 0))
        ints[_k.S_WALLS_END] = ph.kind.index(next(k for k in ph.kind if k != WALL))
        for name, slot in (('robots', _k.S_ROBOTS_AT), ('items', _k.S_ITEMS_AT),
                           ('obstacles', _k.S_OBSTACLES_AT), ('rewards', _k.S_REWARDS_AT),
                           ('flags', _k.S_FLAGS_AT), ('actions', _k.S_ACTIONS_AT),
                           ('states', _k.S_STATES_AT)):
            ints[slot] = at[name]
        self._rays = np.zeros((2, n * c.ray_count, 3))
        self._moves = np.zeros((2 * n, _k.MOVE_COLUMNS))
        self._seen = np.zeros((n, c.ray_count, 2))  # also the kernels' cache of hits
        self._no_hits = np.zeros(0)
        self._n_rays = c.ray_count
        self._done_act = c.done_robots_act
        # Run state outside the kernels (set by reset).
        self._layout: Layout | None = None
        self._running = False
        self._over_reason = 'no run has started; call reset(seed) first'
        self._iteration = 0
        self._returned = [False] * n
        self._done = [False] * n
        self._n_done = 0
        self._n_returned = 0

    # ------------------------------------------------------------------ run control

    def reset(self, seed: int, layout: Layout | None = None) -> list[int]:
        """Start a new run.

        Args:
            seed: The run's seed (an integer >= 0); it alone fixes the random layout.
            layout: An explicit scene instead of a random one (tests, demos); the seed is
                then unused but still checked.

        Returns:
            Each robot's initial state.

        Raises:
            ValueError: On a bad seed or a layout the arena cannot run.
        """
        if isinstance(seed, bool):
            raise ValueError(f'seed must be an integer >= 0, got {seed!r}')
        try:
            seed = operator.index(seed)
        except TypeError:
            raise ValueError(f'seed must be an integer >= 0, got {seed!r}') from None
        if seed < 0:
            raise ValueError(f'seed must be an integer >= 0, got {seed}')
        if layout is None:
            layout = random_layout(self.config, self.n_robots, np.random.default_rng(seed),
                                   rugged=self._rugged)
        else:
            check_layout(layout, self.config, self.n_robots)
        self._apply_layout(layout)
        states: list[int] = self._states.tolist()
        return states

    def _apply_layout(self, layout: Layout) -> None:
        n = self.n_robots
        ph = self._physics
        robots, items, flags = self._robots, self._items, self._flags
        self._layout = layout
        zx, zy = layout.zone
        self._world[_k.G_ZONE_X] = zx
        self._world[_k.G_ZONE_Y] = zy
        self._ints[_k.S_OBSTACLES] = len(layout.obstacles)
        for k, body in enumerate(ph.obstacles):
            if k < len(layout.obstacles):
                x, y = layout.obstacles[k]
                self._obstacles[k] = (x, y)
                ph.move(body, x, y)
            else:
                ph.park(body)
        for i, (x, y, heading) in enumerate(layout.robots):
            robots[i, _k.X], robots[i, _k.Y], robots[i, _k.HEADING] = x, y, heading % TWO_PI
            ph.move(ph.robots[i], x, y)
        for k, (x, y) in enumerate(layout.items):
            items[k] = (x, y)
            ph.move(ph.items[k], x, y)
        flags[:, _k.ASSIGN] = layout.assignment
        flags[:, (_k.CARRYING, _k.RETURNED, _k.EFFORT, _k.CACHED)] = 0  # every body moved
        self._states[:] = 0
        robots[:, _k.REWARD_SUM] = 0.0
        self._rewards[:] = 0.0
        self._iteration = 0
        self._running = True
        self._actions[:] = 0  # every robot senses
        self._sense(_k.rays_of_actors(self._world, self._ints, self._rays))
        # A constructed scene may start with an item already in the zone: that robot is done.
        for i in range(n):
            k = layout.assignment[i]
            ix, iy = layout.items[k]
            if _hypot(ix - zx, iy - zy) <= self._return_r:
                flags[i, _k.RETURNED] = 1
        self._update_done()
        if self._n_returned == n:
            self._running = False
            self._over_reason = 'every item was already returned at the start'

    def _update_done(self) -> None:
        self._returned = [bool(r) for r in self._flags[:, _k.RETURNED].tolist()]
        self._n_returned = sum(self._returned)
        self._done = [False] * self.n_robots if self._done_act else list(self._returned)
        self._n_done = sum(self._done)

    # ------------------------------------------------------------------ stepping

    def _check_actions(self, actions: Sequence[int | None]) -> list[int]:
        """Validate actions; returns them with -1 for the robots that do not act."""
        if not self._running:
            raise ValueError(f'cannot step: {self._over_reason}')
        try:
            count = len(actions)
        except TypeError:
            raise ValueError(f'actions must be a sequence with one entry per robot, got '
                             f'{actions!r}') from None
        if count != self.n_robots:
            raise ValueError(f'{count} actions for {self.n_robots} robots: expected '
                             f'{self.n_robots} actions (one per robot, None for done robots)')
        checked: list[int] = []
        for i, a in enumerate(actions):
            if self._done[i]:
                if a is not None:
                    raise ValueError(f'robot {i} is done (its item was returned) and takes no '
                                     f'more actions; pass None, got {a!r}')
                checked.append(-1)
                continue
            if type(a) is not int:
                if a is None:
                    raise ValueError(f'robot {i} is active and needs an action, got None')
                if isinstance(a, bool):
                    raise ValueError(f'action of robot {i} must be an integer in '
                                     f'0..{n_actions - 1}, got {a!r}')
                try:
                    a = operator.index(a)
                except TypeError:
                    raise ValueError(f'action of robot {i} must be an integer in '
                                     f'0..{n_actions - 1}, got {a!r}') from None
            if not 0 <= a < n_actions:
                raise ValueError(f'action {a} of robot {i} is not in 0..{n_actions - 1} '
                                 f'({", ".join(ACTION_NAMES)})')
            checked.append(a)
        return checked

    def step(self, actions: Sequence[int | None]) -> StepResult:
        """Apply one iteration's actions in robot order 0, 1, ... and sense.

        Args:
            actions: One action per robot (0 move_forward, 1 rotate_left, 2 rotate_right,
                3 interact); None for robots that are done.

        Raises:
            ValueError: Before changing anything, on a wrong number of actions, an invalid
                action, an action for a done robot, or stepping without a running run.
        """
        # Fast paths: a list of valid ints (None exactly for the done robots); anything else
        # is checked one entry at a time, for the error message.
        if type(actions) is list and self._running and len(actions) == self.n_robots:
            if self._n_done == 0:
                valid = True
                for a in actions:  # a plain loop: cheaper than all() over a generator
                    if type(a) is not int or not 0 <= a < n_actions:
                        valid = False
                        break
            else:
                valid = all(a is None if d else type(a) is int and 0 <= a < n_actions
                            for a, d in zip(actions, self._done, strict=True))
                if valid:
                    actions = [-1 if a is None else a for a in actions]
            if not valid:
                actions = self._check_actions(actions)
        else:
            actions = self._check_actions(actions)
        # Checked above: ints only, -1 for a robot that does not act (mypy cannot narrow the
        # elements of a list by these checks, and a cast would cost a call every step).
        self._actions[:] = actions  # type: ignore[assignment]
        n_rays, n_moves, returned_now = _k.step(self._world, self._ints, self._rays,
                                                self._moves)
        if n_moves:
            move = self._physics.move
            for body, x, y in self._moves[:n_moves, :3].tolist():
                move(int(body), x, y)
        self._sense(n_rays)
        if returned_now:
            self._update_done()
        self._iteration += 1
        finished = self._n_returned == self.n_robots
        truncated = not finished and self._iteration >= self.config.max_iterations
        if finished:
            self._running = False
            self._over_reason = f'the run finished at iteration {self._iteration}; call reset'
        elif truncated:
            self._running = False
            self._over_reason = (f'the run was truncated at iteration {self._iteration}; '
                                 'call reset')
        return StepResult(self._states.tolist(), self._rewards.tolist(), list(self._done),
                          finished, truncated, self._iteration, list(self._returned))

    # ------------------------------------------------------------------ sensing

    def _sense(self, n_rays: int) -> None:
        """Cast the `n_rays` rays the kernels wrote (one batch) and encode the states.

        Robots whose hits the kernels kept (nothing moved near their rays) cast nothing; with
        no ray to cast there is no batch at all.
        """
        if not n_rays:
            _k.sense(self._no_hits, self._world, self._ints, self._seen)
            return
        starts, ends = self._rays[0, :n_rays], self._rays[1, :n_rays]
        hits = self._physics.cast(starts, ends)
        recast = _k.sense(hits, self._world, self._ints, self._seen)
        if recast:  # a ray's first hit is the robot's own item: look through it
            per = self._n_rays
            flags = self._flags
            for i in range(self.n_robots):
                if recast >> i & 1:
                    first = int(flags[i, _k.SLOT])
                    rows = slice(first, first + per)
                    again = self._physics.cast_ignoring_item(
                        int(flags[i, _k.ASSIGN]), starts[rows], ends[rows])
                    hits[rows] = again[:per]
                    hits[n_rays + first:n_rays + first + per] = again[per:]
            _k.sense(hits, self._world, self._ints, self._seen)

    # ------------------------------------------------------------------ inspection

    @property
    def iteration(self) -> int:
        """Iterations completed in the current run."""
        return self._iteration

    @property
    def running(self) -> bool:
        """Whether the current run accepts steps (reset, not finished, not truncated)."""
        return self._running

    @property
    def states(self) -> list[int]:
        """Each robot's current state."""
        states: list[int] = self._states.tolist()
        return states

    @property
    def done(self) -> list[bool]:
        """Whether each robot is done (takes no more actions; see `StepResult.done`)."""
        return list(self._done)

    @property
    def returned(self) -> list[bool]:
        """Whether each robot's item has been returned."""
        return list(self._returned)

    def metrics(self) -> RunMetrics:
        """The current run's metrics (complete once the run has finished or truncated)."""
        return RunMetrics(self._iteration, tuple(self._flags[:, _k.EFFORT].tolist()),
                          tuple(self._robots[:, _k.REWARD_SUM].tolist()),
                          tuple(self._returned))

    def snapshot(self) -> Snapshot:
        """Poses, headings, items, carrying and layout, for rendering and the world node.

        Raises:
            ValueError: If no run has been started.
        """
        if self._layout is None:
            raise ValueError('no run has started; call reset(seed) first')
        robots = self._robots[:, (_k.X, _k.Y, _k.HEADING)].tolist()
        return Snapshot(
            iteration=self._iteration, robot_types=self.robot_types,
            robots=tuple(tuple(r) for r in robots),
            items=tuple((x, y) for x, y in self._items.tolist()),
            assignment=tuple(self._flags[:, _k.ASSIGN].tolist()),
            carrying=tuple(bool(c) for c in self._flags[:, _k.CARRYING].tolist()),
            done=tuple(self._returned), layout=self._layout, terrain=self._terrain,
            rays=tuple(tuple(self._ray_report(body, fraction) for body, fraction in seen)
                       for seen in self._seen.tolist()),
            config=self.config)

    def _ray_report(self, body: float, fraction: float) -> tuple[float | None, str | None]:
        if body < 0:
            return (None, None)
        kind = 'terrain' if self._kind[int(body)] == TERRAIN else 'rigid'
        return (fraction * self._range, kind)

    def close(self) -> None:
        """Release the pybullet client (idempotent); the arena cannot be used afterwards."""
        self._running = False
        self._over_reason = 'the arena was closed'
        self._physics.close()

    def __enter__(self) -> ForagingArena:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
