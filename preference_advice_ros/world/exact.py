"""Exact ray casting against the arena's bodies (`arena.sensing: exact`), compiled with numba.

The question `physics.PhysicsWorld` asks pybullet, where each ray first enters a body,
answered by exact ray-circle and ray-line intersection in the ray plane, with the same
answer format and the same rules, so that everything downstream (the ray rules, the ray cache,
the state codes in kernels.py) is shared:

- the walls are the four lines bounding [0, size]^2, bodies 0..3 (bodies.py);
- a round body is its disc; a ray that starts inside a disc does not report it (Bullet's
  convex ray test does not either): that is how a robot's own body, the item it carries and
  the terrain under a rugged robot stay unseen;
- invisible bodies (items or robots with `rays_detect_*` false) and parked ones (not in this
  run) are not `solid`: no ray sees them;
- a batch answers [2 * rays]: the body id each ray hits first (-1.0 for none), then its hit
  fraction along the ray (1.0 for none).

Bullet's ray test against round shapes is iterative and only approximately right (about 3e-5 m
typically, more for grazing rays, see physics.py); this is the true intersection, up to the
rounding of a few operations. The functions take plain arrays (centres, radii, a solid mask),
so a compiled loop over a whole run can call `first_hit` per ray as `cast_rays` does.
"""

from __future__ import annotations

import math
from typing import TypedDict

import numpy as np
from numba import njit

from preference_advice_ros.world.bodies import ITEM, N_WALLS, OBSTACLE, ROBOT, TERRAIN, WALL

NO_HIT = math.inf
"""The fraction `ray_disc` and `ray_walls` give a ray that does not reach the body."""


@njit(cache=True)
def ray_disc(x0: float, y0: float, dx: float, dy: float, cx: float, cy: float,
             radius: float) -> float:
    """Where the segment (x0, y0) + t (dx, dy), t in [0, 1], enters a disc.

    A segment that starts inside the disc does not enter it; one that starts on its circle
    heading in enters at 0; a tangent one touches it.

    Returns:
        The fraction t of the entry point, or `NO_HIT`.
    """
    fx = x0 - cx
    fy = y0 - cy
    outside = fx * fx + fy * fy - radius * radius
    if outside < 0.0:
        return NO_HIT
    along = fx * dx + fy * dy  # < 0: the segment heads towards the centre
    if along >= 0.0:
        return NO_HIT
    # The squared half chord times |d|^2, from the perpendicular distance (the cross product)
    # rather than along^2 - |d|^2 outside, which would cancel for a distant start.
    length2 = dx * dx + dy * dy
    cross = fx * dy - fy * dx
    half_chord2 = length2 * radius * radius - cross * cross
    if half_chord2 < 0.0:
        return NO_HIT
    # The nearer root (-along - sqrt) / length2, written without cancellation.
    t = outside / (math.sqrt(half_chord2) - along)
    return t if t <= 1.0 else NO_HIT


@njit(cache=True)
def ray_walls(x0: float, y0: float, dx: float, dy: float, size: float) -> tuple[int, float]:
    """Where the segment from (x0, y0) along (dx, dy), inside [0, size]^2, meets a wall.

    Returns:
        (wall, fraction): wall 0..3 (x = 0, x = size, y = 0, y = size) and the fraction of
        the first wall the segment reaches, or (-1, `NO_HIT`).
    """
    wall = -1
    best = NO_HIT
    if dx < 0.0:
        wall, best = 0, -x0 / dx
    elif dx > 0.0:
        wall, best = 1, (size - x0) / dx
    if dy < 0.0:
        t = -y0 / dy
        if t < best:
            wall, best = 2, t
    elif dy > 0.0:
        t = (size - y0) / dy
        if t < best:
            wall, best = 3, t
    if best > 1.0:
        return -1, NO_HIT
    return wall, best


@njit(cache=True)
def first_hit(x0: float, y0: float, x1: float, y1: float, size: float, centres: np.ndarray,
              radii: np.ndarray, solid: np.ndarray, ignore: int) -> tuple[int, float]:
    """The first body the ray from (x0, y0) to (x1, y1) enters.

    Args:
        x0: The ray's start, x.
        y0: Its start, y.
        x1: Its end, x.
        y1: Its end, y.
        size: Side of the arena, whose walls are bodies 0..3.
        centres: [bodies, 2] centre of every body (rows of the walls unused).
        radii: [bodies] radius of every body (walls unused).
        solid: [bodies] whether rays can hit each round body in this run.
        ignore: A body id these rays do not see (-1: none).

    Returns:
        (body id, fraction along the ray), or (-1, 1.0) when the ray hits nothing.
    """
    dx = x1 - x0
    dy = y1 - y0
    best, t_best = ray_walls(x0, y0, dx, dy, size)
    for body in range(N_WALLS, radii.shape[0]):
        if not solid[body] or body == ignore:
            continue
        t = ray_disc(x0, y0, dx, dy, centres[body, 0], centres[body, 1], radii[body])
        if t < t_best:
            best, t_best = body, t
    if best < 0:
        return -1, 1.0
    return best, t_best


@njit(cache=True)
def cast_rays(starts: np.ndarray, ends: np.ndarray, size: float, centres: np.ndarray,
              radii: np.ndarray, solid: np.ndarray, ignore: int, hits: np.ndarray) -> None:
    """`first_hit` of every ray, written as `PhysicsWorld.cast` answers.

    Args:
        starts: [rays, 2 or 3] ray starts (a z column is ignored: every ray is in the plane).
        ends: [rays, 2 or 3] ray ends.
        size: As `first_hit` takes it, and the next four likewise.
        centres: Body centres.
        radii: Body radii.
        solid: Which bodies rays can hit.
        ignore: A body id these rays do not see (-1: none).
        hits: [2 * rays], written: the body ids (-1.0 for none), then the fractions.
    """
    n = starts.shape[0]
    for k in range(n):
        body, t = first_hit(starts[k, 0], starts[k, 1], ends[k, 0], ends[k, 1], size,
                            centres, radii, solid, ignore)
        hits[k] = body
        hits[n + k] = t


class WorldBodies(TypedDict):
    """The bodies both ray casters are built with (`ExactWorld` and `PhysicsWorld`)."""

    size: float
    obstacle_count: int
    obstacle_radius: float
    terrain_centre: tuple[float, float]
    terrain_radius: float
    n_items: int
    item_radius: float
    n_robots: int
    robot_radius: float
    items_visible: bool
    robots_visible: bool


class ExactWorld:
    """The arena's bodies as arrays, cast against exactly; `PhysicsWorld`'s interface.

    Args:
        size: Side of the square arena (m).
        obstacle_count: Obstacle bodies to create.
        obstacle_radius: Their radius (m).
        terrain_centre: Centre of the rough terrain (x, y).
        terrain_radius: Its radius (m).
        n_items: Item bodies to create (as many as robots).
        item_radius: Their radius (m).
        n_robots: Robot bodies to create.
        robot_radius: Their radius (m).
        items_visible: Whether rays see items (a robot's own item never).
        robots_visible: Whether rays see other robots.
    """

    def __init__(self, size: float, obstacle_count: int, obstacle_radius: float,
                 terrain_centre: tuple[float, float], terrain_radius: float, n_items: int,
                 item_radius: float, n_robots: int, robot_radius: float,
                 items_visible: bool = True, robots_visible: bool = True) -> None:
        self.size = float(size)
        # Bodies in PhysicsWorld's order, so that body ids (and the kernels' body numbers)
        # are the same with either caster.
        groups = ((WALL, N_WALLS, 0.0, True), (OBSTACLE, obstacle_count, obstacle_radius, True),
                  (TERRAIN, 1, terrain_radius, True), (ITEM, n_items, item_radius, items_visible),
                  (ROBOT, n_robots, robot_radius, robots_visible))
        self.kind: list[int] = []
        """Kind of each body, indexed by body id."""
        self.index: list[int] = []
        """Index of each body within its kind (obstacle k, item k, robot k), by body id."""
        radii: list[float] = []
        visible: list[bool] = []
        for kind, count, radius, seen in groups:
            for k in range(count):
                self.kind.append(kind)
                self.index.append(k)
                radii.append(radius)
                visible.append(seen)
        ids = list(range(len(self.kind)))
        self.obstacles = [b for b in ids if self.kind[b] == OBSTACLE]
        self.terrain = self.kind.index(TERRAIN)
        self.items = [b for b in ids if self.kind[b] == ITEM]
        self.robots = [b for b in ids if self.kind[b] == ROBOT]
        self.centres = np.zeros((len(ids), 2))
        self.radii = np.array(radii)
        self._visible = np.array(visible)
        self.solid = np.zeros(len(ids), dtype=np.bool_)
        """Whether rays can hit each round body now: visible and not parked."""
        self.move(self.terrain, terrain_centre[0], terrain_centre[1])

    def move(self, body: int, x: float, y: float) -> None:
        """Put a round body's centre at (x, y) (and in play, if it was parked)."""
        self.centres[body, 0] = x
        self.centres[body, 1] = y
        self.solid[body] = self._visible[body]

    def park(self, body: int) -> None:
        """Take a body out of every query for this run."""
        self.solid[body] = False

    def cast(self, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
        """First hit of each ray, as `PhysicsWorld.cast` answers.

        Args:
            starts: [rays, 2 or 3] ray starts.
            ends: [rays, 2 or 3] ray ends.
        """
        return self._cast(starts, ends, -1)

    def cast_ignoring_item(self, item: int, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
        """Like `cast`, but item number `item` (not body id) is invisible to these rays."""
        return self._cast(starts, ends, self.items[item])

    def _cast(self, starts: np.ndarray, ends: np.ndarray, ignore: int) -> np.ndarray:
        starts = np.asarray(starts, dtype=np.float64)
        ends = np.asarray(ends, dtype=np.float64)
        hits = np.empty(2 * starts.shape[0])
        cast_rays(starts, ends, self.size, self.centres, self.radii, self.solid, ignore, hits)
        return hits

    def close(self) -> None:
        """Nothing to release (there for `PhysicsWorld`'s interface)."""
