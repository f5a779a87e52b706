"""The seam to pybullet: the only module of the project that imports it.

`PhysicsWorld` holds the arena's bodies in a private pybullet client in DIRECT mode and answers
two questions: which bodies' bounding boxes overlap a box (the broad phase of the move test)
and where rays first enter a body (one `rayTestBatch` for all robots of an iteration). Bodies
are created once, in a fixed order, when the world is built; a new run only moves them with
`resetBasePositionAndOrientation`, so body ids and results never depend on run history.

Everything is static (mass 0) and the simulation is never stepped: the arena's rules are
kinematic, pybullet is the collision and sensing backend.

Geometry in pybullet: the walls are four planes bounding [0, size]^2; obstacles, terrain,
items and robots are spheres centred on the plane z = `RAY_HEIGHT` in which all rays run, so
each is seen as exactly its disc. Overlap queries look at z in [0, `BODY_HEIGHT`]. Bodies not
in use in a run are parked far below, out of every query.
A ray that starts inside a body does not report it (Bullet's convex ray test): that is how a
robot's own body, the item it carries and the terrain under a rugged robot stay unseen.

Bullet's ray test against round shapes is iterative (GJK): hit distances agree with the exact
circle intersection to about 3e-5 m typically and 2e-3 m at the 99th percentile, up to about
1 cm for grazing rays. It is deterministic: the same poses give the same bits, whatever the
history of the world.
"""

from __future__ import annotations

import pybullet as p

WALL, OBSTACLE, TERRAIN, ITEM, ROBOT = range(5)
"""Kinds of bodies, as reported by `PhysicsWorld.kind`."""
KIND_NAMES = ('wall', 'obstacle', 'terrain', 'item', 'robot')

BODY_HEIGHT = 0.2
RAY_HEIGHT = 0.1
PARK_Z = -100.0
MAX_ITEMS = 30
"""Each item gets its own collision group bit so one robot's rays can ignore its own item."""

_ALL = 0x7FFFFFFF
_IDENTITY = (0.0, 0.0, 0.0, 1.0)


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

    Raises:
        ValueError: If there are more than `MAX_ITEMS` items.
    """

    def __init__(self, size: float, obstacle_count: int, obstacle_radius: float,
                 terrain_centre: tuple[float, float], terrain_radius: float, n_items: int,
                 item_radius: float, n_robots: int, robot_radius: float) -> None:
        if n_items > MAX_ITEMS:
            raise ValueError(f'at most {MAX_ITEMS} items (robots) are supported, got {n_items}')
        self._client = p.connect(p.DIRECT)
        cid = self._client
        self.kind: list[int] = []
        """Kind of each body, indexed by pybullet body id."""
        self.index: list[int] = []
        """Index of each body within its kind (obstacle k, item k, robot k), by body id."""
        # Walls: half-spaces (planes) bounding [0, size]^2; Bullet's ray test against a
        # plane is much cheaper than against a box.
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
        # Explicit groups (pybullet would put static bodies in group 2): bit 0 for every
        # non-item body, bit k + 1 for item k, so a ray mask can drop exactly one item.
        items = set(self.items)
        for body in range(len(self.kind)):
            group = 1 << (self.index[body] + 1) if body in items else 1
            p.setCollisionFilterGroupMask(body, -1, group, _ALL, physicsClientId=cid)
        self._item_masks = [_ALL & ~(1 << (k + 1)) for k in range(n_items)]
        self.move(self.terrain, terrain_centre[0], terrain_centre[1])

    def _add(self, body: int, kind: int, index: int) -> None:
        # Body ids are 0, 1, ... in creation order within this client.
        if body != len(self.kind):
            raise RuntimeError(f'pybullet gave body id {body}, expected {len(self.kind)}')
        self.kind.append(kind)
        self.index.append(index)

    def _disc(self, radius: float, kind: int, index: int) -> int:
        shape = p.createCollisionShape(p.GEOM_CYLINDER, radius=radius, height=BODY_HEIGHT,
                                       physicsClientId=self._client)
        body = p.createMultiBody(0.0, shape, -1, [0.0, 0.0, PARK_Z],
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

    def overlapping(self, x_min: float, y_min: float, x_max: float,
                    y_max: float) -> tuple[tuple[int, int], ...]:
        """(body id, link) pairs whose bounding boxes overlap an axis-aligned box.

        Bounding boxes include Bullet's margin: this is a conservative broad phase and the
        caller makes the exact test.
        """
        return p.getOverlappingObjects((x_min, y_min, 0.0), (x_max, y_max, BODY_HEIGHT),
                                       physicsClientId=self._client) or ()

    def cast(self, starts: list[tuple[float, float, float]],
             ends: list[tuple[float, float, float]]) -> tuple[tuple, ...]:
        """First hit of each ray, as pybullet reports it.

        Returns:
            Per ray a tuple whose [0] is the body id (-1 for no hit) and [2] the hit fraction
            along the ray in [0, 1] (the rest is pybullet's hit position and normal).
        """
        return p.rayTestBatch(starts, ends, physicsClientId=self._client)

    def cast_ignoring_item(self, item: int, starts: list[tuple[float, float, float]],
                           ends: list[tuple[float, float, float]]) -> tuple[tuple, ...]:
        """Like `cast`, but item number `item` (not body id) is invisible to these rays."""
        return p.rayTestBatch(starts, ends, collisionFilterMask=self._item_masks[item],
                              physicsClientId=self._client)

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
