"""The discrete state of section 4 and its bijection onto 0 .. n_states - 1.

A robot senses (item distance, item angle, goal distance, goal angle) and, for each ray, the
hit distance and hit type. Distances are capped at the sensor range and cut into equal bins;
angles are taken relative to the heading and cut into equal sectors over [0, 2 pi) with sector
0 centred straight ahead. With the paper's 5 bins, 5 sectors, 3 rays and 2 hit types that is
5^4 * (5 * 2)^3 = 625,000 states.

Pure Python (no numpy, no pybullet): the encoding is used by learners and ROS nodes too.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

RIGID = 0
"""Hit type of walls, obstacles, other robots and items other than the robot's own."""
TERRAIN = 1
"""Hit type of the rough terrain (also for rugged robots, which cross it)."""
HIT_TYPE_NAMES = ('rigid', 'terrain')

TWO_PI = 2.0 * math.pi


class DiscreteState(NamedTuple):
    """A decoded state: bins and sectors, and one (distance bin, hit type) per ray."""

    item_distance: int
    item_angle: int
    goal_distance: int
    goal_angle: int
    rays: tuple[tuple[int, int], ...]


@dataclass(frozen=True, slots=True)
class StateSpace:
    """Sizes of the discrete state and the mixed-radix encoding over them.

    The code of a state is, most significant first: item distance, item angle, goal distance,
    goal angle, then per ray (distance bin * hit_types + hit type).
    """

    distance_bins: int = 5
    """Distance intervals over [0, sensor range] (paper s4)."""
    angle_sectors: int = 5
    """Angle sectors over [0, 2 pi) (paper s4)."""
    ray_count: int = 3
    """Detection rays (paper s4)."""
    hit_types: int = 2
    """Rigid or rough terrain (paper s4)."""

    def __post_init__(self) -> None:
        for name in ('distance_bins', 'angle_sectors', 'ray_count', 'hit_types'):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ValueError(f'StateSpace.{name} must be an integer >= 1, got {value!r}')

    @property
    def size(self) -> int:
        """Number of distinct states."""
        # An int: int ** int is typed Any (a negative exponent would give a float).
        size: int = (self.distance_bins * self.angle_sectors) ** 2 * (
            self.distance_bins * self.hit_types) ** self.ray_count
        return size

    def encode(self, item_distance: int, item_angle: int, goal_distance: int, goal_angle: int,
               rays: Sequence[tuple[int, int]]) -> int:
        """Return the code in 0 .. size - 1 of a state given by its bins.

        Raises:
            ValueError: If a bin is out of range or the number of rays is wrong.
        """
        d, a, h = self.distance_bins, self.angle_sectors, self.hit_types
        for name, value, top in (('item_distance', item_distance, d),
                                 ('item_angle', item_angle, a),
                                 ('goal_distance', goal_distance, d),
                                 ('goal_angle', goal_angle, a)):
            if not isinstance(value, int) or not 0 <= value < top:
                raise ValueError(f'{name} must be an integer in [0, {top}), got {value!r}')
        if len(rays) != self.ray_count:
            raise ValueError(f'expected {self.ray_count} rays, got {len(rays)}')
        code = ((item_distance * a + item_angle) * d + goal_distance) * a + goal_angle
        for k, (bin_, kind) in enumerate(rays):
            if not isinstance(bin_, int) or not 0 <= bin_ < d:
                raise ValueError(f'ray {k} distance bin must be in [0, {d}), got {bin_!r}')
            if not isinstance(kind, int) or not 0 <= kind < h:
                raise ValueError(f'ray {k} hit type must be in [0, {h}), got {kind!r}')
            code = code * (d * h) + bin_ * h + kind
        return code

    def decode(self, code: int) -> DiscreteState:
        """Invert `encode`.

        Raises:
            ValueError: If `code` is not an integer in 0 .. size - 1.
        """
        if not isinstance(code, int) or isinstance(code, bool) or not 0 <= code < self.size:
            raise ValueError(f'state must be an integer in [0, {self.size}), got {code!r}')
        d, a, h = self.distance_bins, self.angle_sectors, self.hit_types
        rays = []
        for _ in range(self.ray_count):
            code, ray = divmod(code, d * h)
            rays.append(divmod(ray, h))
        rays.reverse()
        code, goal_angle = divmod(code, a)
        code, goal_distance = divmod(code, d)
        item_distance, item_angle = divmod(code, a)
        return DiscreteState(item_distance, item_angle, goal_distance, goal_angle, tuple(rays))


PAPER_SPACE = StateSpace()
"""The paper's state space: 5 bins, 5 sectors, 3 rays, 2 hit types."""
N_STATES = PAPER_SPACE.size
"""625,000, the paper's number of states per robot."""

# The task's other two facts, here beside N_STATES (this module is light: the robot nodes and
# the experiment specs read them without importing the arena, pybullet or numba).
ROBOT_TYPES = ('S-NR', 'F-NR', 'S-R', 'F-R')
"""The paper's four robot types: Slow/Fast, Non-Rugged/Rugged (section 4)."""
ACTION_NAMES = ('move_forward', 'rotate_left', 'rotate_right', 'interact')
"""The actions in the paper's order (section 4)."""
N_ACTIONS = len(ACTION_NAMES)
"""Actions per robot."""


def distance_bin(distance: float, sensor_range: float = 2.0, bins: int = 5) -> int:
    """Bin of a distance: equal intervals over [0, sensor_range]; farther is the last bin."""
    if distance >= sensor_range:
        return bins - 1
    return min(int(distance * bins / sensor_range), bins - 1) if distance > 0.0 else 0


def angle_sector(relative_angle: float, sectors: int = 5) -> int:
    """Sector of an angle relative to the heading; sector 0 is centred straight ahead.

    Sectors are numbered counter-clockwise (towards rotate_left).
    """
    width = TWO_PI / sectors
    return min(int(((relative_angle + 0.5 * width) % TWO_PI) / width), sectors - 1)


def encode(item_distance: int, item_angle: int, goal_distance: int, goal_angle: int,
           rays: Sequence[tuple[int, int]]) -> int:
    """Encode a state of the paper's space (see `StateSpace.encode`)."""
    return PAPER_SPACE.encode(item_distance, item_angle, goal_distance, goal_angle, rays)


def decode(code: int) -> DiscreteState:
    """Decode a state of the paper's space (see `StateSpace.decode`)."""
    return PAPER_SPACE.decode(code)
