"""The seam to pybullet: the only module of the project that imports it.

`PhysicsWorld` holds the arena's bodies in a private pybullet client in DIRECT mode and answers
one question: where rays first enter a body (one `rayTestBatch` for all robots of an
iteration). Bodies are created once, in a fixed order, when the world is built; a new run only
moves them with `resetBasePositionAndOrientation`, so body ids and results never depend on run
history. The arena's move rules are exact circle and wall tests of its own (world/kernels.py):
pybullet is the sensing backend, and the simulation is never stepped.

Geometry in pybullet: the walls are four planes bounding [0, size]^2; obstacles, terrain,
items and robots are round bodies (cylinders, or spheres with `body_shape='sphere'`) centred
on the plane z = `RAY_HEIGHT` in which all rays run, so each is seen as exactly its disc.
Bodies not in use in a run are parked far below, out of every ray's reach.
A ray that starts inside a body does not report it (Bullet's convex ray test): that is how a
robot's own body, the item it carries and the terrain under a rugged robot stay unseen.

Bullet's ray test against round shapes is iterative (GJK): hit distances agree with the exact
circle intersection to about 3e-5 m typically and 2e-3 m at the 99th percentile, up to about
2.5 cm for grazing rays, for cylinders and spheres alike. It is deterministic: the same poses
give the same bits, whatever the history of the world. Spheres cost about half as much per ray
as cylinders (`preference-advice bench world` prints both floors), but they round differently:
about 6e-5 of the ray distance bins differ, so a run with spheres is not bit for bit the same
run as with cylinders. `arena.sensing: exact` answers the same question by exact intersection
instead (exact.py, `ExactWorld`: this class's interface, body numbering and answer format).
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
from collections.abc import Iterator, Sequence
from operator import itemgetter

import numpy as np

from preference_advice_ros.world.bodies import ITEM, OBSTACLE, ROBOT, TERRAIN, WALL
from preference_advice_ros.world.config import BODY_SHAPES


@contextlib.contextmanager
def _quiet_stderr() -> Iterator[None]:
    """File descriptor 2 on /dev/null: pybullet's import prints a build-time banner there.

    It broke into the progress bar (on stderr too). C's stdio is flushed before fd 2 is put
    back. Without an fd 2 (a daemon) nothing is changed.
    """
    sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:
        yield
        return
    try:
        with open(os.devnull, 'wb') as null:
            os.dup2(null.fileno(), 2)
        yield
    finally:
        with contextlib.suppress(AttributeError, OSError):
            ctypes.CDLL(None).fflush(None)
        os.dup2(saved, 2)
        os.close(saved)


with _quiet_stderr():
    import pybullet as p

BODY_HEIGHT = 0.2
RAY_HEIGHT = 0.1
PARK_Z = -100.0
MAX_ITEMS = 30
"""Each item gets its own collision group bit so one robot's rays can ignore its own item."""

_ALL = 0x7FFFFFFF
_HIDDEN = 0
"""The collision group of an invisible body: no ray mask matches it."""
_IDENTITY = (0.0, 0.0, 0.0, 1.0)

Rays = np.ndarray | Sequence[Sequence[float]]
RayHits = tuple[tuple[object, ...], ...]
"""`rayTestBatch`'s rows: (body id, link index, hit fraction, hit position, hit normal)."""


class PhysicsWorld:
    """The arena's bodies in a private pybullet DIRECT client.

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
        body_shape: 'cylinder' or 'sphere', the primitive of every round body.
        items_visible: Whether rays see items (a robot's own item never).
        robots_visible: Whether rays see other robots.
        filters: False builds the bare scene of the benchmark's floor: the same bodies with
            pybullet's default collision groups, for `cast` only.

    Raises:
        ValueError: If there are more than `MAX_ITEMS` items or the shape is unknown.
    """

    def __init__(self, size: float, obstacle_count: int, obstacle_radius: float,
                 terrain_centre: tuple[float, float], terrain_radius: float, n_items: int,
                 item_radius: float, n_robots: int, robot_radius: float,
                 body_shape: str = 'cylinder', items_visible: bool = True,
                 robots_visible: bool = True, filters: bool = True) -> None:
        if n_items > MAX_ITEMS:
            raise ValueError(f'at most {MAX_ITEMS} items (robots) are supported, got {n_items}')
        if body_shape not in BODY_SHAPES:
            raise ValueError(f'body_shape must be one of {BODY_SHAPES}, got {body_shape!r}')
        self._shape = body_shape
        self._client = p.connect(p.DIRECT)
        cid = self._client
        self.kind: list[int] = []
        """Kind of each body, indexed by pybullet body id."""
        self.index: list[int] = []
        """Index of each body within its kind (obstacle k, item k, robot k), by body id."""
        # Walls: half-spaces (planes) bounding [0, size]^2; Bullet's ray test against a
        # plane is exact (no GJK iterations), and cheaper than against a box.
        for normal, point in (((1.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
                              ((-1.0, 0.0, 0.0), (size, 0.0, 0.0)),
                              ((0.0, 1.0, 0.0), (0.0, 0.0, 0.0)),
                              ((0.0, -1.0, 0.0), (0.0, size, 0.0))):
            shape = p.createCollisionShape(p.GEOM_PLANE, planeNormal=normal,
                                           physicsClientId=cid)
            self._add(p.createMultiBody(0.0, shape, -1, point, physicsClientId=cid), WALL,
                      len(self.kind))
        self.obstacles = [self._disc(obstacle_radius, OBSTACLE, k)
                          for k in range(obstacle_count)]
        self.terrain = self._disc(terrain_radius, TERRAIN, 0)
        self.items = [self._disc(item_radius, ITEM, k) for k in range(n_items)]
        self.robots = [self._disc(robot_radius, ROBOT, k) for k in range(n_robots)]
        self._item_masks = [_ALL & ~(1 << (k + 1)) for k in range(n_items)]
        if filters:
            # Explicit groups: bit 0 for every visible non-item body, bit k + 1 for item k,
            # so that a ray mask can drop exactly one item; invisible bodies match no mask.
            for body in range(len(self.kind)):
                kind = self.kind[body]
                if kind == ITEM:
                    group = 1 << (self.index[body] + 1) if items_visible else _HIDDEN
                elif kind == ROBOT:
                    group = 1 if robots_visible else _HIDDEN
                else:
                    group = 1
                p.setCollisionFilterGroupMask(body, -1, group, _ALL, physicsClientId=cid)
        self.move(self.terrain, terrain_centre[0], terrain_centre[1])

    def _add(self, body: int, kind: int, index: int) -> None:
        # Body ids are 0, 1, ... in creation order within this client.
        if body != len(self.kind):
            raise RuntimeError(f'pybullet gave body id {body}, expected {len(self.kind)}')
        self.kind.append(kind)
        self.index.append(index)

    def _disc(self, radius: float, kind: int, index: int) -> int:
        if self._shape == 'sphere':
            shape = p.createCollisionShape(p.GEOM_SPHERE, radius=radius,
                                           physicsClientId=self._client)
        else:
            shape = p.createCollisionShape(p.GEOM_CYLINDER, radius=radius, height=BODY_HEIGHT,
                                           physicsClientId=self._client)
        body: int = p.createMultiBody(0.0, shape, -1, [0.0, 0.0, PARK_Z],
                                      physicsClientId=self._client)
        self._add(body, kind, index)
        return body

    def move(self, body: int, x: float, y: float) -> None:
        """Put a round body's centre at (x, y) on the ray plane."""
        p.resetBasePositionAndOrientation(body, (x, y, RAY_HEIGHT), _IDENTITY,
                                          physicsClientId=self._client)

    def park(self, body: int) -> None:
        """Take a body out of every query (below the floor) for this run."""
        p.resetBasePositionAndOrientation(body, (0.0, 0.0, PARK_Z), _IDENTITY,
                                          physicsClientId=self._client)

    def cast(self, starts: Rays, ends: Rays) -> np.ndarray:
        """First hit of each ray (one `rayTestBatch`).

        Args:
            starts: Ray starts, one (x, y, z) row per ray (an array or a sequence).
            ends: Ray ends, likewise.

        Returns:
            A float array [2 * rays]: the body id each ray hits first (-1.0 for no hit), then
            each ray's hit fraction along it in [0, 1] (1.0 for no hit).
        """
        return _first_hits(p.rayTestBatch(starts, ends, physicsClientId=self._client))

    def ray_test_batch(self, starts: Rays, ends: Rays) -> RayHits:
        """The raw `rayTestBatch` result, unconverted (for the benchmark's floor)."""
        hits: RayHits = p.rayTestBatch(starts, ends, physicsClientId=self._client)
        return hits

    def cast_ignoring_item(self, item: int, starts: Rays, ends: Rays) -> np.ndarray:
        """Like `cast`, but item number `item` (not body id) is invisible to these rays."""
        return _first_hits(p.rayTestBatch(starts, ends,
                                          collisionFilterMask=self._item_masks[item],
                                          physicsClientId=self._client))

    def close(self) -> None:
        """Disconnect the pybullet client (idempotent)."""
        if self._client is not None and self._client >= 0:
            try:
                p.disconnect(physicsClientId=self._client)
            finally:
                self._client = -1

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # noqa: BLE001 - interpreter shutdown may have removed pybullet
            pass


_BODY, _FRACTION = itemgetter(0), itemgetter(2)


def _first_hits(hits: RayHits) -> np.ndarray:
    # One flat list through fromiter converts faster than a list of pairs through np.array,
    # and map with itemgetter faster than comprehensions (the conversion is about a tenth
    # of an arena step).
    return np.fromiter([*map(_BODY, hits), *map(_FRACTION, hits)], np.float64, 2 * len(hits))
