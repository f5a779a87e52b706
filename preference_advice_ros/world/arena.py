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
  takes no more actions. A run ends when all items are returned (finished) or after
  max_iterations iterations (truncated).
- Rewards (Table 1, checked in this order): item returned; carrying (before the action) and
  the item moved >= delta_d towards / away from the zone; not carrying and the robot moved
  >= delta_d towards / away from its item; otherwise. delta_d = 30 % of the step.
- State (see `state.py`): item distance and angle (bin 0 and sector 0 while carrying), goal
  distance and angle, and for each ray (-pi/10, 0, +pi/10 from the heading, 2 m) the hit
  distance bin and type (rigid or terrain); no hit is the last bin, rigid. Rays ignore the
  robot's own item and any body that contains the robot's centre (its own body, the carried
  item, the terrain under a rugged robot).

Geometry is plain Python floats; pybullet (behind `physics.py`) holds the bodies, gives the
broad phase of the move test and casts all robots' rays of an iteration in one batch.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from preference_advice_ros.world import physics as _physics
from preference_advice_ros.world.config import ArenaConfig
from preference_advice_ros.world.layout import Layout, check_layout, random_layout, terrain_centre
from preference_advice_ros.world.state import N_STATES, TERRAIN, StateSpace

ROBOT_TYPES = ('S-NR', 'F-NR', 'S-R', 'F-R')
"""The paper's four robot types: Slow/Fast, Non-Rugged/Rugged."""
_TYPE_TRAITS = {'S-NR': (False, False), 'F-NR': (True, False), 'S-R': (False, True),
                'F-R': (True, True)}  # name -> (fast, rugged)

n_states = N_STATES
"""States per robot with the default configuration (625,000)."""
n_actions = 4
"""Actions per robot."""
MOVE_FORWARD, ROTATE_LEFT, ROTATE_RIGHT, INTERACT = range(4)
ACTION_NAMES = ('move_forward', 'rotate_left', 'rotate_right', 'interact')
"""The actions in the paper's order (section 4)."""

TWO_PI = 2.0 * math.pi
_cos, _sin, _hypot, _atan2 = math.cos, math.sin, math.hypot, math.atan2
_WALL, _OBSTACLE, _TERRAIN_BODY, _ROBOT = (_physics.WALL, _physics.OBSTACLE,
                                          _physics.TERRAIN, _physics.ROBOT)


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


@dataclass(frozen=True, slots=True)
class StepResult:
    """What one iteration produced."""

    states: list[int]
    """Each robot's state after the iteration (a done robot keeps its last state)."""
    rewards: list[float]
    """Each robot's reward for its action (0.0 for robots that did not act)."""
    done: list[bool]
    """Whether each robot's item has been returned (it takes no more actions)."""
    finished: bool
    """All items have been returned."""
    truncated: bool
    """The iteration cap was reached with items left."""
    iteration: int
    """Iterations completed in this run (1 after the first step)."""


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
        self.n_robots = len(robot_types)
        self.space = StateSpace(config.distance_bins, config.angle_sectors, config.ray_count)
        self.n_states = self.space.size
        n = self.n_robots
        c = config
        self._fast = [f for f, _ in traits]
        self._rugged = [r for _, r in traits]
        self._step_len = [c.fast_step if f else c.slow_step for f in self._fast]
        self._delta_d = [c.delta_d_fraction * s for s in self._step_len]
        self._size = c.size
        self._r = 0.5 * c.robot_diameter
        self._obstacle_r = 0.5 * c.obstacle_diameter
        self._item_r = 0.5 * c.item_diameter
        self._zone_r = 0.5 * c.zone_diameter
        self._return_r = self._zone_r - self._item_r  # item centre within this => returned
        self._terrain = terrain_centre(c)
        self._terrain_r = 0.5 * c.terrain_diameter
        self._turn = c.turn_angle
        self._interact_r = c.interact_range
        self._range = c.sensor_range
        self._d_bins = c.distance_bins
        self._bins_per_m = c.distance_bins / c.sensor_range
        self._sectors = c.angle_sectors
        self._sector_w = TWO_PI / c.angle_sectors
        self._sectors_per_rad = c.angle_sectors / TWO_PI
        self._ray_offsets = [(k - 0.5 * (c.ray_count - 1)) * c.ray_spacing
                             for k in range(c.ray_count)]
        self._ray_radix = c.distance_bins * 2
        self._rewards = (c.reward_returned, c.reward_closer, c.reward_farther,
                         c.reward_otherwise)
        self._physics = _physics.PhysicsWorld(
            size=c.size, obstacle_count=c.obstacle_count, obstacle_radius=self._obstacle_r,
            terrain_centre=self._terrain, terrain_radius=self._terrain_r, n_items=n,
            item_radius=self._item_r, n_robots=n, robot_radius=self._r)
        self._kind = self._physics.kind
        self._index = self._physics.index
        self._robot_bodies = self._physics.robots
        self._item_bodies = self._physics.items
        # Run state (set by reset).
        self._layout: Layout | None = None
        self._running = False
        self._over_reason = 'no run has started; call reset(seed) first'
        self._iteration = 0
        self._x = [0.0] * n
        self._y = [0.0] * n
        self._h = [0.0] * n
        self._ix = [0.0] * n
        self._iy = [0.0] * n
        self._assign = list(range(n))
        self._carrying = [False] * n
        self._done = [False] * n
        self._n_done = 0
        self._effort = [0] * n
        self._reward_sum = [0.0] * n
        self._states = [0] * n
        self._ray_hits: list[tuple] = [()] * n
        self._ox: list[float] = []
        self._oy: list[float] = []
        self._zx = self._zy = 0.0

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
        return list(self._states)

    def _apply_layout(self, layout: Layout) -> None:
        n = self.n_robots
        ph = self._physics
        self._layout = layout
        self._zx, self._zy = layout.zone
        self._ox = [o[0] for o in layout.obstacles]
        self._oy = [o[1] for o in layout.obstacles]
        for k, body in enumerate(ph.obstacles):
            if k < len(layout.obstacles):
                ph.move(body, self._ox[k], self._oy[k])
            else:
                ph.park(body)
        for i, (x, y, heading) in enumerate(layout.robots):
            self._x[i], self._y[i], self._h[i] = x, y, heading % TWO_PI
            ph.move(self._robot_bodies[i], x, y)
        for k, (x, y) in enumerate(layout.items):
            self._ix[k], self._iy[k] = x, y
            ph.move(self._item_bodies[k], x, y)
        self._assign = list(layout.assignment)
        self._carrying = [False] * n
        self._done = [False] * n
        self._n_done = 0
        self._effort = [0] * n
        self._reward_sum = [0.0] * n
        self._iteration = 0
        self._running = True
        self._sense(range(n))
        # A constructed scene may start with an item already in the zone: that robot is done.
        for i in range(n):
            k = self._assign[i]
            if _hypot(self._ix[k] - self._zx, self._iy[k] - self._zy) <= self._return_r:
                self._done[i] = True
                self._n_done += 1
        if self._n_done == n:
            self._running = False
            self._over_reason = 'every item was already returned at the start'

    # ------------------------------------------------------------------ stepping

    def _check_actions(self, actions: Sequence[int | None]) -> list[int | None]:
        if not self._running:
            raise ValueError(f'cannot step: {self._over_reason}')
        try:
            count = len(actions)
        except TypeError:
            raise ValueError(f'actions must be a sequence with one entry per robot, got '
                             f'{actions!r}') from None
        if count != self.n_robots:
            raise ValueError(f'expected {self.n_robots} actions (one per robot, None for done '
                             f'robots), got {count}')
        checked: list[int | None] = list(actions)
        for i, a in enumerate(checked):
            if self._done[i]:
                if a is not None:
                    raise ValueError(f'robot {i} is done (its item was returned) and takes no '
                                     f'more actions; pass None, got {a!r}')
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
                checked[i] = a
            if not 0 <= a < n_actions:
                raise ValueError(f'action of robot {i} must be in 0..{n_actions - 1} '
                                 f'({", ".join(ACTION_NAMES)}), got {a}')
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
        # Fast path: a list of valid ints with every robot active needs no copy.
        if not (type(actions) is list and self._running and self._n_done == 0
                and len(actions) == self.n_robots
                and all(type(a) is int and 0 <= a < n_actions for a in actions)):
            actions = self._check_actions(actions)
        n = self.n_robots
        xs, ys, hs, ixs, iys = self._x, self._y, self._h, self._ix, self._iy
        carrying, done, assign = self._carrying, self._done, self._assign
        zx, zy = self._zx, self._zy
        r_returned, r_closer, r_farther, r_otherwise = self._rewards
        move = self._physics.move
        rewards = [0.0] * n
        acted: list[int] = []
        for i in range(n):
            a = actions[i]
            if a is None:
                continue
            acted.append(i)
            reward = r_otherwise
            was_carrying = carrying[i]
            if a == MOVE_FORWARD:
                x, y, h = xs[i], ys[i], hs[i]
                step_len = self._step_len[i]
                nx = x + step_len * _cos(h)
                ny = y + step_len * _sin(h)
                if not self._blocked(i, nx, ny):
                    xs[i] = nx
                    ys[i] = ny
                    move(self._robot_bodies[i], nx, ny)
                    k = assign[i]
                    returned = False
                    if was_carrying:
                        ixs[k] = nx
                        iys[k] = ny
                        move(self._item_bodies[k], nx, ny)
                        d1 = _hypot(nx - zx, ny - zy)
                        gain = _hypot(x - zx, y - zy) - d1
                        if d1 <= self._return_r:
                            returned = True
                            reward = r_returned
                            self._drop(i)
                    else:
                        ix, iy = ixs[k], iys[k]
                        gain = _hypot(x - ix, y - iy) - _hypot(nx - ix, ny - iy)
                    if not returned:  # Table 1's order: returned, then movement
                        delta_d = self._delta_d[i]
                        if gain >= delta_d:
                            reward = r_closer
                        elif gain <= -delta_d:
                            reward = r_farther
            elif a == ROTATE_LEFT:
                hs[i] = (hs[i] + self._turn) % TWO_PI
            elif a == ROTATE_RIGHT:
                hs[i] = (hs[i] - self._turn) % TWO_PI
            elif not was_carrying:  # interact
                k = assign[i]
                x, y = xs[i], ys[i]
                if _hypot(ixs[k] - x, iys[k] - y) <= self._interact_r:
                    carrying[i] = True
                    ixs[k] = x
                    iys[k] = y
                    move(self._item_bodies[k], x, y)
                    if _hypot(x - zx, y - zy) <= self._return_r:
                        reward = r_returned
                        self._drop(i)
            rewards[i] = reward
            self._effort[i] += 1
            self._reward_sum[i] += reward
        self._sense(acted)
        self._iteration += 1
        finished = self._n_done == n
        truncated = not finished and self._iteration >= self.config.max_iterations
        if finished:
            self._running = False
            self._over_reason = f'the run finished at iteration {self._iteration}; call reset'
        elif truncated:
            self._running = False
            self._over_reason = (f'the run was truncated at iteration {self._iteration}; '
                                 'call reset')
        return StepResult(list(self._states), rewards, list(done), finished, truncated,
                          self._iteration)

    def _drop(self, i: int) -> None:
        self._carrying[i] = False
        self._done[i] = True
        self._n_done += 1

    def _blocked(self, i: int, nx: float, ny: float) -> bool:
        """Whether robot i's disc at (nx, ny) would overlap something that stops it."""
        r = self._r
        kinds, index = self._kind, self._index
        for body, _ in self._physics.overlapping(nx - r, ny - r, nx + r, ny + r):
            kind = kinds[body]
            if kind == _WALL:
                if nx < r or ny < r or nx > self._size - r or ny > self._size - r:
                    return True
            elif kind == _OBSTACLE:
                k = index[body]
                if _hypot(nx - self._ox[k], ny - self._oy[k]) < self._obstacle_r + r:
                    return True
            elif kind == _TERRAIN_BODY:
                if not self._rugged[i] and _hypot(nx - self._terrain[0], ny - self._terrain[1]
                                                  ) < self._terrain_r + r:
                    return True
            elif kind == _ROBOT:
                j = index[body]
                if j != i and _hypot(nx - self._x[j], ny - self._y[j]) < 2.0 * r and (
                        self.config.zone_robots_block or _hypot(
                            self._x[j] - self._zx, self._y[j] - self._zy) > self._zone_r):
                    return True
        return False

    # ------------------------------------------------------------------ sensing

    def _sense(self, robots: Sequence[int]) -> None:
        """Recompute the states of `robots`: one ray batch for all of them."""
        if not robots:
            return
        xs, ys, hs = self._x, self._y, self._h
        z = _physics.RAY_HEIGHT
        reach = self._range
        offsets = self._ray_offsets
        starts = []
        ends = []
        for i in robots:
            x, y, h = xs[i], ys[i], hs[i]
            start = (x, y, z)
            for off in offsets:
                angle = h + off
                starts.append(start)
                ends.append((x + reach * _cos(angle), y + reach * _sin(angle), z))
        hits = self._physics.cast(starts, ends)
        n_rays = len(offsets)
        d_bins = self._d_bins
        last = d_bins - 1
        radix = self._ray_radix
        kinds = self._kind
        sectors = self._sectors
        last_sector = sectors - 1
        half_w = 0.5 * self._sector_w
        per_rad = self._sectors_per_rad
        per_m = self._bins_per_m
        zx, zy = self._zx, self._zy
        for slot, i in enumerate(robots):
            x, y, h = xs[i], ys[i], hs[i]
            if self._carrying[i]:
                code = 0
            else:
                k = self._assign[i]
                dx = self._ix[k] - x
                dy = self._iy[k] - y
                d = _hypot(dx, dy) * per_m
                sector = int(((_atan2(dy, dx) - h + half_w) % TWO_PI) * per_rad)
                code = (int(d) if d < last else last) * sectors + (
                    sector if sector < last_sector else last_sector)
            dx = zx - x
            dy = zy - y
            d = _hypot(dx, dy) * per_m
            sector = int(((_atan2(dy, dx) - h + half_w) % TWO_PI) * per_rad)
            code = (code * d_bins + (int(d) if d < last else last)) * sectors + (
                sector if sector < last_sector else last_sector)
            base = slot * n_rays
            ray_hits = hits[base:base + n_rays]
            own = self._item_bodies[self._assign[i]]
            for hit in ray_hits:
                if hit[0] == own:
                    break
            else:
                own = -1
            if own >= 0:  # a ray's first hit is the robot's own item: look through it
                ray_hits = self._physics.cast_ignoring_item(
                    self._assign[i], starts[base:base + n_rays], ends[base:base + n_rays])
            self._ray_hits[i] = ray_hits
            for hit in ray_hits:
                body = hit[0]
                if body < 0:
                    code = code * radix + last * 2
                else:
                    b = int(hit[2] * d_bins)
                    code = code * radix + (b if b < last else last) * 2 + (
                        TERRAIN if kinds[body] == _TERRAIN_BODY else 0)
            self._states[i] = code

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
        return list(self._states)

    @property
    def done(self) -> list[bool]:
        """Whether each robot's item has been returned."""
        return list(self._done)

    def metrics(self) -> RunMetrics:
        """The current run's metrics (complete once the run has finished or truncated)."""
        returned = tuple(self._done)
        return RunMetrics(self._iteration, tuple(self._effort), tuple(self._reward_sum),
                          returned)

    def snapshot(self) -> Snapshot:
        """Poses, headings, items, carrying and layout, for rendering and the world node.

        Raises:
            ValueError: If no run has been started.
        """
        if self._layout is None:
            raise ValueError('no run has started; call reset(seed) first')
        n = self.n_robots
        return Snapshot(
            iteration=self._iteration, robot_types=self.robot_types,
            robots=tuple((self._x[i], self._y[i], self._h[i]) for i in range(n)),
            items=tuple((self._ix[k], self._iy[k]) for k in range(n)),
            assignment=tuple(self._assign), carrying=tuple(self._carrying),
            done=tuple(self._done), layout=self._layout, terrain=self._terrain,
            rays=tuple(tuple(self._ray_report(hit) for hit in self._ray_hits[i])
                       for i in range(n)),
            config=self.config)

    def _ray_report(self, hit: tuple) -> tuple[float | None, str | None]:
        if hit[0] < 0:
            return (None, None)
        kind = 'terrain' if self._kind[hit[0]] == _TERRAIN_BODY else 'rigid'
        return (hit[2] * self._range, kind)

    def close(self) -> None:
        """Release the pybullet client (idempotent); the arena cannot be used afterwards."""
        self._running = False
        self._over_reason = 'the arena was closed'
        self._physics.close()

    def __enter__(self) -> ForagingArena:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
