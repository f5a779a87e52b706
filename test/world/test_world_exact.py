"""`arena.sensing: exact`: the exact ray caster, on hand-worked geometry and against pybullet.

The hand-worked cases give each function's answer by a line of arithmetic; the ray tests of
test_world_rules.py run again on exact arenas (imported below, with this module's
`make_arena`); the agreement test casts a million rays from real arena states both ways.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from test_world_rules import (  # noqa: F401 - collected again here, on exact arenas
    test_rays_from_inside_the_terrain_see_other_bodies,
    test_rays_ignore_own_item_but_see_others,
    test_rays_no_hit_is_last_bin_rigid,
    test_rays_obstacle_close,
    test_rays_obstacle_in_the_middle_ray_only,
    test_rays_see_other_robots_and_not_the_carried_item,
    test_rays_see_through_own_item_to_an_obstacle,
    test_rays_terrain,
    test_rays_wall,
)

from preference_advice_ros.world import bench_sensing
from preference_advice_ros.world.bodies import ITEM, OBSTACLE, ROBOT, TERRAIN, WALL
from preference_advice_ros.world.config import ArenaConfig
from preference_advice_ros.world.exact import (
    NO_HIT,
    ExactWorld,
    first_hit,
    ray_disc,
    ray_walls,
)
from preference_advice_ros.world.physics import PhysicsWorld


@pytest.fixture
def make_arena(make_arena):
    """Arenas with exact sensing (for the ray tests imported from test_world_rules)."""

    def make(types, config=None):
        return make_arena(types, dataclasses.replace(config or ArenaConfig(), sensing='exact'))

    return make


# ---------------------------------------------------------------- hand-worked geometry

def test_a_ray_enters_a_disc_where_the_circle_is():
    # From (1, 1) along +x, 2 m: the disc of radius 0.5 at (3, 1) is entered at x = 2.5.
    assert ray_disc(1.0, 1.0, 2.0, 0.0, 3.0, 1.0, 0.5) == 0.75  # 1.5 m of 2
    # Along the diagonal, from (0, 0) to (3, 4) (5 m): the unit disc at (3, 4) is entered 4 m
    # along, at (2.4, 3.2).
    assert ray_disc(0.0, 0.0, 3.0, 4.0, 3.0, 4.0, 1.0) == pytest.approx(0.8, abs=1e-15)


def test_a_tangent_ray_touches_and_a_ray_just_outside_misses():
    # y = 1.5 touches the disc at (3, 1.5): 2 m along a 4 m ray.
    assert ray_disc(1.0, 1.5, 4.0, 0.0, 3.0, 1.0, 0.5) == 0.5
    assert ray_disc(1.0, 1.5 + 1e-9, 4.0, 0.0, 3.0, 1.0, 0.5) == NO_HIT
    # 1e-9 inside: the half chord is sqrt(2 * 0.5 * 1e-9) = 3.2e-5 m, entered that much early.
    t = ray_disc(1.0, 1.5 - 1e-9, 4.0, 0.0, 3.0, 1.0, 0.5)
    assert 4.0 * t == pytest.approx(2.0 - math.sqrt(1e-9), abs=1e-9)


def test_a_ray_starting_inside_a_disc_does_not_report_it():
    assert ray_disc(3.0, 1.0, 2.0, 0.0, 3.0, 1.0, 0.5) == NO_HIT  # at the centre
    assert ray_disc(2.6, 1.0, -2.0, 0.0, 3.0, 1.0, 0.5) == NO_HIT  # inside, heading out
    assert ray_disc(2.6, 1.0, 2.0, 0.0, 3.0, 1.0, 0.5) == NO_HIT  # inside, heading across
    # On the circle heading in: entered at once; heading out: not.
    assert ray_disc(2.5, 1.0, 2.0, 0.0, 3.0, 1.0, 0.5) == 0.0
    assert ray_disc(2.5, 1.0, -2.0, 0.0, 3.0, 1.0, 0.5) == NO_HIT


def test_a_disc_behind_or_beyond_the_ray_is_not_hit():
    assert ray_disc(1.0, 1.0, -2.0, 0.0, 3.0, 1.0, 0.5) == NO_HIT  # behind
    assert ray_disc(1.0, 1.0, 1.0, 0.0, 3.0, 1.0, 0.5) == NO_HIT  # ends 0.5 m short of it
    assert ray_disc(1.0, 1.0, 1.5, 0.0, 3.0, 1.0, 0.5) == 1.0  # ends on the circle


def test_walls_are_the_four_lines_bounding_the_arena():
    assert ray_walls(9.0, 9.0, 2.0, 0.0, 10.0) == (1, 0.5)  # x = 10, 1 m along
    assert ray_walls(1.0, 9.5, -2.0, 0.0, 10.0) == (0, 0.5)  # x = 0
    assert ray_walls(5.0, 0.5, 0.0, -2.0, 10.0) == (2, 0.25)  # y = 0
    assert ray_walls(5.0, 9.0, 0.0, 2.0, 10.0) == (3, 0.5)  # y = 10
    assert ray_walls(9.0, 8.0, 2.0, 2.0, 10.0) == (1, 0.5)  # x = 10 before y = 10
    assert ray_walls(5.0, 5.0, 2.0, 1.0, 10.0) == (-1, NO_HIT)  # ends inside


def test_first_hit_is_the_nearest_solid_body_not_ignored():
    world = ExactWorld(10.0, 2, 0.5, (5.0, 5.0), 2.0, 1, 0.25, 1, 0.0625)
    near, far = world.obstacles
    world.move(near, 2.0, 8.0)
    world.move(far, 3.0, 8.0)  # overlapping the near one: rays do not care
    world.move(world.items[0], 1.2, 9.0)
    world.move(world.robots[0], 1.0, 8.0)  # the caster itself: the rays start at its centre
    args = (world.size, world.centres, world.radii, world.solid)
    assert first_hit(1.0, 8.0, 3.0, 8.0, *args, -1) == (near, 0.25)  # x = 1.5
    assert first_hit(1.0, 8.0, 3.0, 8.0, *args, near) == (far, 0.75)  # x = 2.5
    world.park(near)
    assert first_hit(1.0, 8.0, 3.0, 8.0, *args, -1) == (far, 0.75)
    assert first_hit(1.0, 8.0, 1.0, 10.0, *args, -1)[0] == world.items[0]  # passes 0.2 from it
    assert first_hit(1.0, 8.0, 1.0, 10.0, *args, world.items[0]) == (3, 1.0)  # y = 10 at 2 m
    assert first_hit(1.0, 8.0, 1.0, 6.0, *args, -1) == (-1, 1.0)  # nothing within 2 m
    hits = world.cast(np.array([[1.0, 8.0, 0.1], [1.0, 8.0, 0.1]]),
                      np.array([[3.0, 8.0, 0.1], [1.0, 6.0, 0.1]]))
    assert hits.tolist() == [far, -1.0, 0.75, 1.0]


def test_invisible_bodies_are_never_hit():
    world = ExactWorld(10.0, 0, 0.5, (5.0, 5.0), 2.0, 1, 0.25, 1, 0.0625,
                       items_visible=False, robots_visible=False)
    world.move(world.items[0], 2.0, 8.0)
    world.move(world.robots[0], 3.0, 8.0)
    assert world.cast(np.array([[1.0, 8.0]]), np.array([[3.5, 8.0]])).tolist() == [-1.0, 1.0]


@pytest.mark.parametrize('visible', [True, False])
def test_bodies_are_numbered_as_pybullet_numbers_them(visible):
    sizes = (10.0, 3, 0.5, (5.0, 5.0), 2.0, 4, 0.25, 4, 0.0625)
    exact = ExactWorld(*sizes, items_visible=visible, robots_visible=visible)
    bullet = PhysicsWorld(*sizes, items_visible=visible, robots_visible=visible)
    try:
        for name in ('kind', 'index', 'obstacles', 'terrain', 'items', 'robots'):
            assert getattr(exact, name) == getattr(bullet, name), name
        assert exact.kind[:4] == [WALL] * 4 and exact.kind[4:] == (
            [OBSTACLE] * 3 + [TERRAIN] + [ITEM] * 4 + [ROBOT] * 4)
        # The same scene, the same answers up to Bullet's error (3e-5 m typically).
        for caster in (exact, bullet):
            caster.move(caster.obstacles[0], 3.0, 1.0)
            for body in caster.obstacles[1:] + caster.items + caster.robots:
                caster.park(body)
        starts = np.array([[1.0, 1.0, 0.1], [7.5, 5.0, 0.1], [9.0, 9.0, 0.1]])
        ends = np.array([[3.0, 1.0, 0.1], [5.5, 5.0, 0.1], [11.0, 9.0, 0.1]])
        a, b = exact.cast(starts, ends), bullet.cast(starts, ends)
        assert a[:3].tolist() == b[:3].tolist() == [exact.obstacles[0], exact.terrain, 1]
        assert a[3:].tolist() == [0.75, 0.25, 0.5]
        np.testing.assert_allclose(b[3:], a[3:], atol=1e-5)
    finally:
        bullet.close()


# ---------------------------------------------------------------- the configuration key

def test_sensing_is_checked_and_set_like_every_arena_key():
    from preference_advice_ros.profiles import load_configuration

    assert ArenaConfig().sensing == 'pybullet'
    with pytest.raises(ValueError, match='sensing'):
        ArenaConfig(sensing='bullet')
    for profile in ('paper', 'rcisl'):
        config = load_configuration(profile, ['arena.sensing=exact'])
        assert config.build('arena').sensing == 'exact'
        assert config.manifest()['values']['arena.sensing'] == {'value': 'exact',
                                                                'source': '--set'}
        assert load_configuration(profile).build('arena').sensing == 'pybullet'


def test_the_node_parameter_offers_the_two_values():
    from preference_advice_ros.core.params import describe

    assert describe(ArenaConfig)['sensing'].allowed == ('pybullet', 'exact')


def test_an_exact_arena_runs_the_same_moves_and_rewards(make_arena):
    """Sensing changes readings only; the rules never read the rays."""
    from preference_advice_ros.world.arena import ForagingArena

    types = ['S-NR', 'F-NR', 'S-R', 'F-R']
    rng = np.random.default_rng(3)
    bullet = ForagingArena(types)
    exact = make_arena(types)
    try:
        assert bullet.reset(4) == exact.reset(4)
        for _ in range(300):
            acts = [None if d else int(a) for d, a in zip(bullet.done, rng.integers(0, 4, 4),
                                                          strict=True)]
            a, b = bullet.step(acts), exact.step(acts)
            assert (a.rewards, a.done, a.iteration) == (b.rewards, b.done, b.iteration)
            assert bullet.snapshot().robots == exact.snapshot().robots
            if a.finished or a.truncated:
                break
    finally:
        bullet.close()


# ---------------------------------------------------------------- agreement with pybullet

TEAMS = (('S-NR',) * 4, ('S-NR', 'F-NR', 'S-R', 'F-R'), ('S-NR',), ('F-NR',), ('S-R',),
         ('F-R',))
"""Every team of experiments/specs.py: experiment 1's four S-NR, experiment 2's mixed team, the
lone S-NR of experiments 3-7 and the expert trainings' lone robots of every type."""
SURFACE_M = 2e-3
"""Bullet's ray test decides hit or miss to about this much of a circle (measured: rays passing
up to 0.9 mm outside a cylinder hit it; rays starting up to 1-2 mm inside hit it at once)."""
DISTANCE_M = 0.025
"""Bullet's distance error for grazing rays (physics.py)."""
ITERATIONS = 15_000
"""Per team and profile: about 1.0e6 rays in all."""


def _explain(run, j, config):
    """Why ray j reads differently, or None: the disagreements Bullet's error decides."""
    x0, y0, x1, y1 = run.rays[j]
    length = math.hypot(x1 - x0, y1 - y0)
    ux, uy = (x1 - x0) / length, (y1 - y0) / length
    radius = {OBSTACLE: config.obstacle_diameter, TERRAIN: config.terrain_diameter,
              ITEM: config.item_diameter, ROBOT: config.robot_diameter}
    a, b = int(run.pybullet[j, 0]), int(run.exact[j, 0])
    for body in {a, b} - {-1}:
        if run.kind[body] == WALL:
            continue
        cx, cy = run.centres[run.scene[j], body]
        fx, fy = cx - x0, cy - y0
        r = 0.5 * radius[run.kind[body]]
        if fx * ux + fy * uy > 0.0 and abs(abs(fx * uy - fy * ux) - r) <= SURFACE_M:
            return 'grazing'
        if abs(math.hypot(fx, fy) - r) <= SURFACE_M:
            return 'starts on a circle'
    da, db = run.pybullet[j, 1] * length, run.exact[j, 1] * length
    low, high = min(da, db), max(da, db)
    edges = [k * config.sensor_range / config.distance_bins
             for k in range(1, config.distance_bins)]
    if a == b and high - low <= DISTANCE_M and any(low <= e <= high for e in edges):
        return 'bin edge'
    hit = da if a >= 0 else db
    if (a < 0) != (b < 0) and abs(hit - config.sensor_range) <= DISTANCE_M:
        return 'sensor range'
    return None


@pytest.mark.slow
def test_exact_and_pybullet_read_the_same_rays_but_where_bullets_error_decides():
    from preference_advice_ros.profiles import load_configuration

    rays = differ = 0
    differences = []
    kinds: dict[str, int] = {}
    unexplained = []
    for p, profile in enumerate(('paper', 'rcisl')):
        config = load_configuration(profile).build('arena')
        for t, team in enumerate(TEAMS):
            run = bench_sensing.lockstep(team, config, ITERATIONS, seed=100 * p + t)
            rays += run.rays.shape[0]
            differences.append(bench_sensing.distance_differences(run, config))
            for j in bench_sensing.disagreeing(run, config):
                differ += 1
                why = _explain(run, j, config)
                kinds[str(why)] = kinds.get(str(why), 0) + 1
                if why is None:
                    unexplained.append((profile, team, run.rays[j].tolist(),
                                        run.pybullet[j].tolist(), run.exact[j].tolist()))
    differences = np.concatenate(differences)
    print(f'rays {rays}, disagreeing {differ} ({differ / rays:.2e}), |distance difference| '
          f'median {np.median(differences):.1e} m, max {differences.max():.4f} m, {kinds}')
    assert rays >= 1_000_000
    assert not unexplained, unexplained
    # Measured 2.8e-4 (285 rays: 149 grazing, 112 bin edges, 16 at the sensor range, 8
    # starting on a circle): Bullet's 2 mm of hit-or-miss slack, not the hoped-for 1e-4.
    assert differ / rays <= 5e-4, kinds
    # Bullet's error (physics.py): 3e-5 m typically, centimetres for grazing rays (measured
    # here: median 5e-5 m, at most 4.3 cm).
    assert np.median(differences) <= 1e-4
    assert differences.max() <= 0.05
