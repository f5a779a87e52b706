"""Helpers for the arena tests: constructed scenes and exact ray geometry."""

from __future__ import annotations

import math
from collections.abc import Sequence

from preference_advice_ros.world.arena import ForagingArena
from preference_advice_ros.world.layout import Layout

FAR_ZONE = (8.5, 8.5)


def scene(arena: ForagingArena, robots: Sequence[Sequence[float]],
          items: Sequence[Sequence[float]] | None = None, obstacles: Sequence = (),
          zone: Sequence[float] = FAR_ZONE, assignment: Sequence[int] | None = None
          ) -> list[int]:
    """Reset `arena` to an explicit layout; items default to a far corner row."""
    if items is None:
        items = [(0.5 + 0.6 * k, 9.5) for k in range(len(robots))]
    layout = Layout.of(zone=zone, obstacles=obstacles, items=items, robots=robots,
                       assignment=assignment)
    return arena.reset(0, layout=layout)


def ray_circle(x: float, y: float, angle: float, cx: float, cy: float,
               radius: float) -> float | None:
    """Distance along a ray from (x, y) to where it enters a circle, or None."""
    dx, dy = math.cos(angle), math.sin(angle)
    fx, fy = x - cx, y - cy
    b = fx * dx + fy * dy
    c = fx * fx + fy * fy - radius * radius
    disc = b * b - c
    if disc < 0:
        return None
    t = -b - math.sqrt(disc)
    return t if t >= 0 else None
