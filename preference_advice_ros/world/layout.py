"""Where things are at a run's start: random placement from a seed, explicit scenes, checks.

Pure Python and numpy (no pybullet), so tests and tools can reason about layouts directly.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from preference_advice_ros.world.config import ArenaConfig

_EPS = 1e-9


@dataclass(frozen=True, slots=True)
class Layout:
    """The placement of a run's objects (the terrain is always at the arena's centre)."""

    zone: tuple[float, float]
    """Centre of the target zone."""
    obstacles: tuple[tuple[float, float], ...]
    """Centres of the obstacles (at most `ArenaConfig.obstacle_count`)."""
    items: tuple[tuple[float, float], ...]
    """Centres of the items, one per robot."""
    robots: tuple[tuple[float, float, float], ...]
    """(x, y, heading) of each robot, heading in radians counter-clockwise from +x."""
    assignment: tuple[int, ...]
    """assignment[i] is the item robot i must return (a permutation)."""

    @classmethod
    def of(cls, zone: Sequence[float], obstacles: Sequence[Sequence[float]],
           items: Sequence[Sequence[float]], robots: Sequence[Sequence[float]],
           assignment: Sequence[int] | None = None) -> Layout:
        """Build a layout from plain sequences; robots may omit the heading (0).

        The default assignment gives item i to robot i.
        """
        robots_ = tuple((float(r[0]), float(r[1]), float(r[2]) if len(r) > 2 else 0.0)
                        for r in robots)
        return cls(zone=(float(zone[0]), float(zone[1])),
                   obstacles=tuple((float(o[0]), float(o[1])) for o in obstacles),
                   items=tuple((float(t[0]), float(t[1])) for t in items),
                   robots=robots_,
                   assignment=tuple(range(len(robots_))) if assignment is None
                   else tuple(int(a) for a in assignment))


def terrain_centre(config: ArenaConfig) -> tuple[float, float]:
    """The rough terrain's centre: the middle of the arena (paper s4)."""
    return (0.5 * config.size, 0.5 * config.size)


def random_layout(config: ArenaConfig, n_robots: int, rng: np.random.Generator,
                  rugged: Sequence[bool] | None = None) -> Layout:
    """Draw a layout: zone, obstacles, items, robots on the grid, headings, assignment.

    Each object's centre is drawn uniformly from the grid points that keep it `padding` clear
    of the walls, and redrawn until it is `padding` clear of everything already placed,
    including the rough terrain (so nothing but the terrain lies inside it). With
    `padding > robot_diameter` a robot fits between any two objects, so every place is
    reachable for every type; otherwise layouts are redrawn until a flood fill says so.

    Args:
        config: The arena's parameters.
        n_robots: Number of robots (and items).
        rng: The run's generator; the draws are a fixed sequence, so a seed fixes the layout.
        rugged: Per robot, whether it crosses the terrain (used only when the reachability
            check is needed).

    Raises:
        RuntimeError: If an object cannot be placed in `max_placement_attempts` draws.
    """
    check_needed = config.padding <= config.robot_diameter
    for _ in range(config.max_placement_attempts if check_needed else 1):
        layout = _draw(config, n_robots, rng)
        if not check_needed or all(
                reachable(layout, config, i, bool(rugged[i]) if rugged else False)
                for i in range(n_robots)):
            return layout
    raise RuntimeError('no layout with every item reachable found in '
                       f'{config.max_placement_attempts} draws; increase ArenaConfig.padding')


def _draw(config: ArenaConfig, n_robots: int, rng: np.random.Generator) -> Layout:
    placed: list[tuple[float, float, float]] = []  # (x, y, radius)
    tx, ty = terrain_centre(config)
    placed.append((tx, ty, 0.5 * config.terrain_diameter))

    def place(radius: float, what: str) -> tuple[float, float]:
        low = math.ceil((radius + config.padding) / config.grid - _EPS)
        high = math.floor((config.size - radius - config.padding) / config.grid + _EPS)
        if high < low:
            raise RuntimeError(f'the arena is too small to place a {what} with the padding')
        for _ in range(config.max_placement_attempts):
            # Rounded so that grid points print as written (0.7, not 0.7000000000000001).
            x = round(int(rng.integers(low, high + 1)) * config.grid, 9)
            y = round(int(rng.integers(low, high + 1)) * config.grid, 9)
            if all(math.hypot(x - ox, y - oy) >= radius + orad + config.padding - _EPS
                   for ox, oy, orad in placed):
                placed.append((x, y, radius))
                return (x, y)
        raise RuntimeError(f'could not place a {what} in {config.max_placement_attempts} '
                           'draws; the arena is too crowded for the padding')

    zone = place(0.5 * config.zone_diameter, 'target zone')
    obstacles = tuple(place(0.5 * config.obstacle_diameter, f'obstacle {k}')
                      for k in range(config.obstacle_count))
    items = tuple(place(0.5 * config.item_diameter, f'item {k}') for k in range(n_robots))
    robots = []
    for k in range(n_robots):
        x, y = place(0.5 * config.robot_diameter, f'robot {k}')
        robots.append((x, y))
    headings = [float(rng.uniform(0.0, 2.0 * math.pi)) for _ in range(n_robots)]
    assignment = tuple(int(a) for a in rng.permutation(n_robots))
    return Layout(zone=zone, obstacles=obstacles, items=items,
                  robots=tuple((x, y, h) for (x, y), h in zip(robots, headings, strict=True)),
                  assignment=assignment)


def check_layout(layout: Layout, config: ArenaConfig, n_robots: int) -> None:
    """Reject a layout the arena cannot run.

    Checks counts, finite coordinates, that every disc lies inside the walls, that no robot
    starts overlapping an obstacle, and that the assignment is a permutation. Overlaps that
    the rules allow (a robot on an item, robots together in the zone, a robot on the
    terrain) are accepted so that tests can build such scenes.

    Raises:
        ValueError: Naming the first problem found.
    """
    if not isinstance(layout, Layout):
        raise ValueError(f'layout must be a Layout, got {type(layout).__name__}')
    if len(layout.robots) != n_robots:
        raise ValueError(f'layout has {len(layout.robots)} robots, the arena {n_robots}')
    if len(layout.items) != n_robots:
        raise ValueError(f'layout has {len(layout.items)} items, need one per robot '
                         f'({n_robots})')
    if len(layout.obstacles) > config.obstacle_count:
        raise ValueError(f'layout has {len(layout.obstacles)} obstacles, the arena holds at '
                         f'most {config.obstacle_count} (ArenaConfig.obstacle_count)')
    if sorted(layout.assignment) != list(range(n_robots)):
        raise ValueError(f'layout assignment {layout.assignment} is not a permutation of '
                         f'0..{n_robots - 1}')
    discs = [('zone', layout.zone, 0.5 * config.zone_diameter)]
    discs += [(f'obstacle {k}', o, 0.5 * config.obstacle_diameter)
              for k, o in enumerate(layout.obstacles)]
    discs += [(f'item {k}', t, 0.5 * config.item_diameter) for k, t in enumerate(layout.items)]
    discs += [(f'robot {k}', r[:2], 0.5 * config.robot_diameter)
              for k, r in enumerate(layout.robots)]
    for name, (x, y), radius in discs:
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ValueError(f'layout {name} has a non-finite position ({x}, {y})')
        if x - radius < -_EPS or y - radius < -_EPS or x + radius > config.size + _EPS or (
                y + radius > config.size + _EPS):
            raise ValueError(f'layout {name} at ({x}, {y}) does not fit inside the walls')
    for k, (x, y, heading) in enumerate(layout.robots):
        if not math.isfinite(heading):
            raise ValueError(f'layout robot {k} has a non-finite heading {heading}')
        for j, (ox, oy) in enumerate(layout.obstacles):
            if math.hypot(x - ox, y - oy) < 0.5 * (config.robot_diameter
                                                   + config.obstacle_diameter) - _EPS:
                raise ValueError(f'layout robot {k} at ({x}, {y}) overlaps obstacle {j}')


def free_space(layout: Layout, config: ArenaConfig, rugged: bool,
               resolution: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """Cells whose centre a robot's centre may occupy, ignoring the other robots.

    Returns:
        (free, centres): a boolean grid [ny, nx] and the cell-centre coordinates along one
        axis (the grid is square).
    """
    n = int(round(config.size / resolution))
    centres = (np.arange(n) + 0.5) * resolution
    xs, ys = np.meshgrid(centres, centres)
    r = 0.5 * config.robot_diameter
    free = (xs >= r) & (ys >= r) & (xs <= config.size - r) & (ys <= config.size - r)
    for ox, oy in layout.obstacles:
        free &= np.hypot(xs - ox, ys - oy) >= 0.5 * config.obstacle_diameter + r
    if not rugged:
        tx, ty = terrain_centre(config)
        free &= np.hypot(xs - tx, ys - ty) >= 0.5 * config.terrain_diameter + r
    return free, centres


def reachable(layout: Layout, config: ArenaConfig, robot: int, rugged: bool,
              resolution: float = 0.05) -> bool:
    """Whether robot `robot` can reach its item and then bring it into the zone.

    A 4-connected flood fill over `free_space` (terrain blocked unless `rugged`) from the
    robot's start cell must contain a cell within `interact_range` of the item's centre and a
    cell where the carried item would lie entirely inside the target zone.
    """
    from scipy import ndimage

    free, centres = free_space(layout, config, rugged, resolution)
    labels, _ = ndimage.label(free)
    x, y, _ = layout.robots[robot]
    col = min(int(x / resolution), len(centres) - 1)
    row = min(int(y / resolution), len(centres) - 1)
    label = labels[row, col]
    if label == 0:
        return False
    xs, ys = np.meshgrid(centres, centres)
    region = labels == label
    ix, iy = layout.items[layout.assignment[robot]]
    near_item = np.hypot(xs - ix, ys - iy) <= config.interact_range
    zx, zy = layout.zone
    returns = np.hypot(xs - zx, ys - zy) <= 0.5 * (config.zone_diameter - config.item_diameter)
    return bool((region & near_item).any() and (region & returns).any())
