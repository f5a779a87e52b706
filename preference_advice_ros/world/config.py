"""The arena's parameters: a frozen dataclass whose defaults equal `config/arena.yaml`.

Every field is a `core.params.param(default, allowed, doc)` (the ROS parameters' descriptions
come from its metadata; the values are checked in `__post_init__`). Every default either
comes from the paper (section 4, Table 1) or from the project's notes on
where the paper is silent; the YAML file says which for each value, and a test checks that the
dataclass and the YAML agree.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

from preference_advice_ros.core.params import param

CONFIG_FILE = 'arena.yaml'
CONFIG_SECTION = 'arena'
CARRIED_ITEM_ANGLES = ('ahead', 'world_x')
"""Values of `ArenaConfig.carried_item_angle`."""
BODY_SHAPES = ('cylinder', 'sphere')
"""Values of `ArenaConfig.body_shape`: the pybullet primitives a round body can be."""
RAYS_BEHIND_TERRAIN = ('sense', 'blank')
"""Values of `ArenaConfig.rays_behind_terrain`."""
WALL_RANGES = ('exact', 'clipped_end')
"""Values of `ArenaConfig.wall_range`."""
RAYS_IN_TERRAIN = ('see_through', 'terrain')
"""Values of `ArenaConfig.rays_in_terrain`."""
SENSINGS = ('pybullet', 'exact')
"""Values of `ArenaConfig.sensing`: what casts the rays."""


@dataclass(frozen=True, slots=True)
class ArenaConfig:
    """Geometry, motion, sensing and reward parameters of the foraging arena."""

    size: float = param(
        10.0, None,
        """Side of the square arena in metres; walls on all four sides (paper s4).""")
    obstacle_count: int = param(4, None, """Number of rigid round obstacles (paper s4).""")
    obstacle_diameter: float = param(
        1.0, None,
        """Diameter of each obstacle in metres (paper s4).""")
    zone_diameter: float = param(
        2.0, None,
        """Diameter of the single target zone in metres (paper s4).""")
    item_diameter: float = param(
        0.5, None,
        """Diameter of each item in metres; there are as many items as robots (paper s4).""")
    terrain_diameter: float = param(
        4.0, None,
        """Diameter of the rough terrain circle at the arena's centre (paper s4).""")
    robot_diameter: float = param(0.125, None, """Diameter of a robot's disc body (notes, ref).""")
    grid: float = param(0.1, None, """Random placement puts centres on this grid (notes, ref).""")
    padding: float = param(
        0.5, None,
        """Clearance between any two placed objects and from the walls (notes, ref).""")
    slow_step: float = param(
        0.2, None,
        """Distance of move_forward for slow (S-*) robots (paper s4).""")
    fast_step: float = param(
        0.4, None,
        """Distance of move_forward for fast (F-*) robots (paper s4).""")
    turn_angle: float = param(
        math.pi / 5, None,
        """Rotation of rotate_left / rotate_right in radians, the same for every type (paper
        s4).""")
    interact_range: float = param(
        0.5, None,
        """interact attaches the own item if its centre is within this of the robot's (paper
        s4).""")
    max_iterations: int = param(
        4000, None,
        """Iterations after which a run is truncated (paper s4, s5).""")
    sensor_range: float = param(
        2.0, None,
        """Cap of every sensed distance and length of the rays (paper s4).""")
    distance_bins: int = param(
        5, None,
        """Equal distance intervals over [0, sensor_range] (paper s4).""")
    angle_sectors: int = param(
        5, None,
        """Equal angle sectors over [0, 2 pi), sector 0 centred straight ahead (paper s4,
        notes).""")
    ray_count: int = param(
        3, None,
        """Number of detection rays, symmetric about the heading (paper s4).""")
    ray_spacing: float = param(
        math.pi / 10, None,
        """Angle between neighbouring rays: -pi/10, 0, +pi/10 for three (paper s4).""")
    delta_d_fraction: float = param(
        0.3, None,
        """delta_d, the least distance change that earns a movement reward, over the step (s4).""")
    reward_returned: float = param(
        50.0, None,
        """Reward when the robot's item is returned to the target zone (paper Table 1).""")
    reward_closer: float = param(
        5.0, None,
        """Robot moved >= delta_d towards its item, or the item towards the zone (Table 1).""")
    reward_farther: float = param(
        0.1, None,
        """Robot moved >= delta_d away from its item, or the item away from the zone (Table 1).""")
    reward_otherwise: float = param(
        1.0, None,
        """Reward when none of the above occurs (paper s4, Table 1).""")
    zone_robots_block: bool = param(
        False, None,
        """Whether robots inside the target zone block others' moves; they do not (notes, ref).""")
    max_placement_attempts: int = param(
        10000, None,
        """Random draws per object before placement gives up with an error (project choice).""")
    rays_detect_items: bool = param(
        True, None,
        """Whether rays see the items other than the robot's own, as rigid hits (paper s4: "items
        (other than the one the robot is aiming at)"). The authors' code (RCISL) casts its rays
        against obstacles, terrain and walls only: false.""")
    rays_detect_robots: bool = param(
        True, None,
        """Whether rays see other robots, as rigid hits (project choice: the paper is silent, and
        robots block moves). RCISL's rays do not see robots: false.""")
    done_robots_act: bool = param(
        False, None,
        """Whether a robot whose item was returned goes on acting until the run ends (RCISL: its
        simulation loop acts every robot at every iteration). Such a robot moves and turns as any
        other, interact does nothing, every action earns `reward_otherwise` and counts no effort,
        it senses the goal in place of its item, and it is never done (`StepResult.done`), so its
        transitions are not terminal and it goes on learning. The paper and the notes: false.""")
    carried_item_angle: str = param(
        'ahead', None,
        """The item angle a carrying robot senses: 'ahead' (sector 0; the notes) or 'world_x'
        (RCISL: atan2(0, 0) - heading, the world's +x axis seen from the robot).""")
    rays_behind_terrain: str = param(
        'sense', None,
        """What a ray pointing away from the terrain's centre reads, for a robot outside the
        terrain: 'sense' (its first hit, as every other ray; the paper) or 'blank' (RCISL,
        core/IndividualLearning.m getStateVector: a `continue` meant to skip the terrain test
        also skips the wall test and the ray's state, which keeps its initial bin 0, rigid,
        whatever the ray hits).""")
    wall_range: str = param(
        'exact', None,
        """The distance a ray that hits only a wall reads: 'exact' (where it meets the wall;
        the paper) or 'clipped_end' (RCISL: its end point at `sensor_range`, clipped to the
        arena on each axis, which reads farther than the wall for a slanted ray).""")
    rays_in_terrain: str = param(
        'see_through', None,
        """What the rays of a robot whose centre is within the terrain (a rugged one) read:
        'see_through' (the terrain under it is not hit; project choice, the paper is silent) or
        'terrain' (RCISL: bin 0, terrain, on every ray).""")
    body_shape: str = param(
        'cylinder', None,
        """pybullet primitive of the round bodies the rays hit: 'cylinder' or 'sphere' (project
        choice). Both are the same discs in the ray plane and equally accurate; spheres cost about
        half as much per ray but round differently (about 6e-5 of distance bins differ).""")
    sensing: str = param(
        'pybullet', SENSINGS,
        """What casts the rays: 'pybullet' (Bullet's ray test, every published result) or
        'exact' (exact ray-circle and ray-wall intersection compiled with numba, world/exact.py;
        project choice, for speed). Both follow every ray rule; they read differently only where
        Bullet's error decides a distance bin or a hit (its 2 mm of hit-or-miss slack at a
        circle, its distance error at a bin edge): 3e-4 of the rays of random runs.
        `body_shape` only matters to pybullet.""")

    def __post_init__(self) -> None:
        positive = ('size', 'obstacle_diameter', 'zone_diameter', 'item_diameter',
                    'terrain_diameter', 'robot_diameter', 'grid', 'slow_step', 'fast_step',
                    'turn_angle', 'interact_range', 'sensor_range', 'delta_d_fraction')
        for name in positive:
            value = getattr(self, name)
            if not isinstance(value, int | float) or isinstance(value, bool) or not (
                    math.isfinite(value) and value > 0):
                raise ValueError(f'ArenaConfig.{name} must be a positive finite number, '
                                 f'got {value!r}')
        for name in ('padding', 'ray_spacing'):
            value = getattr(self, name)
            if not isinstance(value, int | float) or isinstance(value, bool) or not (
                    math.isfinite(value) and value >= 0):
                raise ValueError(f'ArenaConfig.{name} must be a finite number >= 0, '
                                 f'got {value!r}')
        for name, low in (('obstacle_count', 0), ('max_iterations', 1), ('distance_bins', 1),
                          ('angle_sectors', 1), ('ray_count', 1),
                          ('max_placement_attempts', 1)):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < low:
                raise ValueError(f'ArenaConfig.{name} must be an integer >= {low}, '
                                 f'got {value!r}')
        for name in ('reward_returned', 'reward_closer', 'reward_farther', 'reward_otherwise'):
            value = getattr(self, name)
            if not isinstance(value, int | float) or isinstance(value, bool) or not math.isfinite(
                    value):
                raise ValueError(f'ArenaConfig.{name} must be a finite number, got {value!r}')
        for name in ('zone_robots_block', 'rays_detect_items', 'rays_detect_robots',
                     'done_robots_act'):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f'ArenaConfig.{name} must be true or false, '
                                 f'got {getattr(self, name)!r}')
        for name, choices in (('carried_item_angle', CARRIED_ITEM_ANGLES),
                              ('rays_behind_terrain', RAYS_BEHIND_TERRAIN),
                              ('wall_range', WALL_RANGES), ('rays_in_terrain', RAYS_IN_TERRAIN),
                              ('body_shape', BODY_SHAPES), ('sensing', SENSINGS)):
            if getattr(self, name) not in choices:
                raise ValueError(f'ArenaConfig.{name} must be one of {choices}, '
                                 f'got {getattr(self, name)!r}')
        if self.terrain_diameter >= self.size:
            raise ValueError(f'ArenaConfig.terrain_diameter ({self.terrain_diameter}) must be '
                             f'smaller than the arena size ({self.size})')
        if self.item_diameter >= self.zone_diameter:
            raise ValueError(f'ArenaConfig.item_diameter ({self.item_diameter}) must be smaller '
                             f'than zone_diameter ({self.zone_diameter}) or no item can be '
                             'returned')

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> ArenaConfig:
        """Build a config from a mapping such as the YAML section, rejecting unknown keys.

        Integers are accepted for float fields (YAML writes `10` for 10.0).

        Raises:
            ValueError: On an unknown key or an out-of-range value, naming it.
        """
        known = {f.name: f for f in fields(cls)}
        unknown = sorted(set(mapping) - set(known))
        if unknown:
            raise ValueError(f'unknown arena config keys {unknown}; known: {sorted(known)}')
        values: dict[str, Any] = {}
        for key, value in mapping.items():
            default = known[key].default
            if isinstance(default, float) and isinstance(value, int) and not isinstance(
                    value, bool):
                value = float(value)
            values[key] = value
        return cls(**values)

    @classmethod
    def from_yaml(cls) -> ArenaConfig:
        """Read `config/arena.yaml` (section `arena`)."""
        from preference_advice_ros.config import load_section

        return cls.from_mapping(load_section(CONFIG_FILE, CONFIG_SECTION))

    @property
    def delta_d_slow(self) -> float:
        """delta_d of slow robots."""
        return self.delta_d_fraction * self.slow_step

    @property
    def delta_d_fast(self) -> float:
        """delta_d of fast robots."""
        return self.delta_d_fraction * self.fast_step
