"""Random placement over many seeds, and the reachability flood fill."""

import itertools
import math

import numpy as np
import pytest

from preference_advice_ros.world.arena import ROBOT_TYPES, robot_traits
from preference_advice_ros.world.config import ArenaConfig
from preference_advice_ros.world.layout import Layout, random_layout, reachable, terrain_centre

CONFIG = ArenaConfig()
SEEDS = range(150)


def _discs(layout, config):
    tx, ty = terrain_centre(config)
    yield 'terrain', (tx, ty), 0.5 * config.terrain_diameter
    yield 'zone', layout.zone, 0.5 * config.zone_diameter
    for k, o in enumerate(layout.obstacles):
        yield f'obstacle {k}', o, 0.5 * config.obstacle_diameter
    for k, t in enumerate(layout.items):
        yield f'item {k}', t, 0.5 * config.item_diameter
    for k, r in enumerate(layout.robots):
        yield f'robot {k}', r[:2], 0.5 * config.robot_diameter


@pytest.mark.parametrize('n_robots', [1, 4])
def test_no_overlaps_padding_grid_and_nothing_inside_the_terrain(n_robots):
    pad = CONFIG.padding
    for seed in SEEDS:
        layout = random_layout(CONFIG, n_robots, np.random.default_rng(seed))
        discs = list(_discs(layout, CONFIG))
        assert len(layout.obstacles) == 4 and len(layout.items) == n_robots
        for name, (x, y), r in discs[1:]:
            assert min(x - r, y - r, CONFIG.size - x - r, CONFIG.size - y - r) >= pad - 1e-9
            for v in (x, y):
                assert abs(v / CONFIG.grid - round(v / CONFIG.grid)) < 1e-9, (seed, name)
        # Every pair (the terrain included) is at least `padding` apart, edge to edge, so
        # nothing but the terrain is inside the terrain.
        for (na, (xa, ya), ra), (nb, (xb, yb), rb) in itertools.combinations(discs, 2):
            assert math.hypot(xa - xb, ya - yb) - ra - rb >= pad - 1e-9, (seed, na, nb)
        assert sorted(layout.assignment) == list(range(n_robots))
        assert all(0.0 <= r[2] < 2 * math.pi for r in layout.robots)


def test_every_item_is_reachable_by_its_robots_type():
    for seed in range(40):
        layout = random_layout(CONFIG, 4, np.random.default_rng(seed))
        for i, robot_type in enumerate(ROBOT_TYPES):
            assert reachable(layout, CONFIG, i, robot_traits(robot_type)[1]), (seed, i)


def test_flood_fill_detects_unreachable_items():
    # An item in the terrain: reachable for a rugged robot only.
    layout = Layout.of(zone=(8.0, 8.0), obstacles=[], items=[(5.0, 5.0)], robots=[(1.0, 1.0)])
    assert reachable(layout, CONFIG, 0, rugged=True)
    assert not reachable(layout, CONFIG, 0, rugged=False)
    # A robot boxed into a corner by obstacles cannot reach anything.
    boxed = Layout.of(zone=(8.0, 8.0), obstacles=[(1.0, 0.5), (0.5, 1.2), (1.3, 1.3)],
                      items=[(3.0, 3.0)], robots=[(0.3, 0.3)])
    assert not reachable(boxed, CONFIG, 0, rugged=True)


def test_small_padding_still_gives_reachable_layouts():
    config = ArenaConfig(padding=0.1)
    for seed in range(10):
        layout = random_layout(config, 4, np.random.default_rng(seed),
                               rugged=[False, False, True, True])
        for i, rugged in enumerate([False, False, True, True]):
            assert reachable(layout, config, i, rugged)


def test_same_seed_same_layout_different_seeds_differ():
    layouts = [random_layout(CONFIG, 4, np.random.default_rng(s)) for s in range(50)]
    assert random_layout(CONFIG, 4, np.random.default_rng(7)) == layouts[7]
    assert len(set(layouts)) == 50
    # Every part varies across seeds, not only one of them.
    for part in ('zone', 'obstacles', 'items', 'robots', 'assignment'):
        assert len({getattr(layout, part) for layout in layouts}) > 10, part


def test_crowded_arena_fails_clearly():
    with pytest.raises(RuntimeError, match='crowded|too small'):
        random_layout(ArenaConfig(obstacle_count=60, max_placement_attempts=200), 4,
                      np.random.default_rng(0))
