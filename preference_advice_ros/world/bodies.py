"""The kinds of the arena's bodies, numbered alike by both ray casters (physics.py, exact.py).

Both casters create the bodies in one order, so a body id means the same body in either:
the four walls (x = 0, x = size, y = 0, y = size), the obstacles, the terrain, the items,
the robots. This module imports nothing, so the exact caster needs no pybullet.
"""

from __future__ import annotations

WALL, OBSTACLE, TERRAIN, ITEM, ROBOT = range(5)
"""Kinds of bodies, as reported by a caster's `kind` list."""
KIND_NAMES = ('wall', 'obstacle', 'terrain', 'item', 'robot')
N_WALLS = 4
"""The walls are bodies 0..3; the round bodies follow."""
