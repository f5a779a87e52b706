"""The arena's divergence options (issue 9): each changes exactly what it names."""

import math

import numpy as np
import pytest
from world_scenes import scene

from preference_advice_ros.world.arena import (
    INTERACT,
    MOVE_FORWARD,
    ROBOT_TYPES,
    ROTATE_LEFT,
    ROTATE_RIGHT,
)
from preference_advice_ros.world.config import ArenaConfig
from preference_advice_ros.world.env import ForagingParallelEnv
from preference_advice_ros.world.state import RIGID, angle_sector, decode

PI = math.pi


def _rays(arena, i=0):
    return decode(arena.states[i]).rays


def _trajectory(arena, seed, steps=400):
    """States, rewards and poses of a seeded random run (done robots get None)."""
    rng = np.random.default_rng(seed)
    out = [tuple(arena.reset(seed))]
    for _ in range(steps):
        done = arena.done
        result = arena.step([None if d else int(rng.integers(0, 4)) for d in done])
        out.append((tuple(result.states), tuple(result.rewards), arena.snapshot().robots))
        if result.finished or result.truncated:
            break
    return out


# ---------------------------------------------------------------- what the rays see

def test_rays_detect_items(make_arena):
    states = {}
    for detect in (True, False):
        arena = make_arena(['S-NR', 'S-NR'], ArenaConfig(rays_detect_items=detect))
        # Robot 1's item 0.6 m ahead of robot 0; robot 0's own item behind it.
        scene(arena, [(2.0, 8.5, 0.0), (6.0, 1.0, 0.0)], items=[(1.0, 8.5), (2.6, 8.5)],
              zone=(8.0, 2.0))
        states[detect] = decode(arena.states[0])
    assert states[True].rays[1] == (0, RIGID)  # the item's edge 0.35 m ahead
    assert states[False].rays[1] == (4, RIGID)  # nothing else ahead
    assert states[True][:4] == states[False][:4]  # goal and own item sensed alike


@pytest.mark.parametrize('detect, expected', [(True, (1, RIGID)), (False, (4, RIGID))])
def test_rays_detect_robots(make_arena, detect, expected):
    arena = make_arena(['S-NR', 'S-NR'], ArenaConfig(rays_detect_robots=detect))
    scene(arena, [(2.0, 8.5, 0.0), (2.5, 8.5, PI)], items=[(1.0, 1.0), (9.0, 1.0)],
          zone=(8.0, 2.0))
    assert _rays(arena, 0)[1] == expected  # robot 1's disc 0.4375 m ahead
    assert _rays(arena, 1)[1] == expected


def test_invisible_robots_still_block_moves(make_arena):
    arena = make_arena(['S-NR', 'S-NR'], ArenaConfig(rays_detect_robots=False))
    scene(arena, [(2.0, 2.0, 0.0), (2.25, 2.0, PI / 2)])
    arena.step([MOVE_FORWARD, ROTATE_LEFT])
    assert arena.snapshot().robots[0][0] == 2.0


@pytest.mark.parametrize('option', ['rays_detect_items', 'rays_detect_robots'])
def test_invisibility_changes_only_ray_readings(make_arena, option):
    """Same seed and actions: poses and rewards equal, states differ only in the rays."""
    seen = _trajectory(make_arena(list(ROBOT_TYPES)), 5)
    blind = _trajectory(make_arena(list(ROBOT_TYPES), ArenaConfig(**{option: False})), 5)
    _assert_only_rays_differ(seen, blind)


def _assert_only_rays_differ(plain, other):
    """Two trajectories of the same seed and actions: equal rewards and poses, and states
    that differ somewhere, but only in the rays."""
    assert len(plain) == len(other)
    assert [s[1:] for s in plain[1:]] == [o[1:] for o in other[1:]]  # rewards and poses
    differ = 0
    for s, o in zip(plain[1:], other[1:], strict=True):
        for a, c in zip(s[0], o[0], strict=True):
            assert decode(a)[:4] == decode(c)[:4]
            differ += a != c
    assert differ > 0


# ---------------------------------------------------------------- done robots act

def _returning_scene(arena):
    # Robot 0 carries its item one step from being returned; robot 1 far away.
    scene(arena, [(2.0, 6.9, PI / 2), (6.0, 1.0, 0.0)], items=[(2.0, 6.9), (8.0, 1.0)],
          zone=(2.0, 8.0))
    arena.step([INTERACT, ROTATE_LEFT])
    arena.step([MOVE_FORWARD, ROTATE_LEFT])
    return arena.step([MOVE_FORWARD, ROTATE_LEFT])


def test_done_robots_stop_by_default(make_arena):
    arena = make_arena(['S-NR', 'S-NR'])
    result = _returning_scene(arena)
    assert result.done == [True, False] and result.returned == [True, False]
    with pytest.raises(ValueError, match='robot 0 is done'):
        arena.step([ROTATE_LEFT, ROTATE_LEFT])


def test_done_robots_act(make_arena):
    arena = make_arena(['S-NR', 'S-NR'], ArenaConfig(done_robots_act=True))
    result = _returning_scene(arena)
    assert result.rewards == [50.0, 1.0]
    assert result.returned == [True, False] and result.done == [False, False]
    assert not result.finished
    with pytest.raises(ValueError, match='robot 0 is active and needs an action'):
        arena.step([None, ROTATE_LEFT])
    item = arena.snapshot().items[0]
    # It moves and turns like any robot; interact does nothing; every action earns
    # 'otherwise' (no approach reward towards anything) and counts no effort.
    for action in (MOVE_FORWARD, ROTATE_RIGHT, INTERACT, MOVE_FORWARD):
        result = arena.step([action, ROTATE_LEFT])
        assert result.rewards[0] == 1.0 and result.done == [False, False]
    snap = arena.snapshot()
    assert snap.robots[0][:2] == pytest.approx((2.0 + 0.2 * math.cos(PI / 2 - PI / 5),
                                                7.5 + 0.2 * math.sin(PI / 2 - PI / 5)))
    assert snap.items[0] == item and not snap.carrying[0] and snap.done[0]
    metrics = arena.metrics()
    assert metrics.effort == (3, 7) and metrics.returned == (True, False)
    assert metrics.reward == (56.0 + 4.0, 7.0)
    # It senses the goal where its item was: item bins equal goal bins.
    s = decode(result.states[0])
    assert (s.item_distance, s.item_angle) == (s.goal_distance, s.goal_angle)


def test_done_robots_act_run_still_ends_when_all_items_are_returned(make_arena):
    arena = make_arena(['F-NR'], ArenaConfig(done_robots_act=True))
    scene(arena, [(2.0, 6.9, PI / 2)], items=[(2.0, 6.9)], zone=(2.0, 7.8))
    arena.step([INTERACT])
    result = arena.step([MOVE_FORWARD])
    assert result.finished and result.returned == [True] and result.done == [False]


def test_done_robots_act_in_the_env_terminates_at_the_end(make_arena):
    env = ForagingParallelEnv(['F-NR', 'S-NR'], ArenaConfig(done_robots_act=True))
    try:
        env.reset(seed=1)
        layout = ((2.0, 6.9, PI / 2), (6.0, 1.0, 0.0))
        scene(env.arena, layout, items=[(2.0, 6.9), (8.0, 1.0)], zone=(2.0, 7.8))
        env.step({'robot_0': INTERACT, 'robot_1': ROTATE_LEFT})
        _, _, terminations, _, _ = env.step({'robot_0': MOVE_FORWARD, 'robot_1': ROTATE_LEFT})
        assert terminations == {'robot_0': False, 'robot_1': False}  # robot 0 acts on
        assert env.agents == ['robot_0', 'robot_1']
    finally:
        env.close()


def test_done_robots_act_changes_nothing_before_a_return(make_arena):
    plain = _trajectory(make_arena(list(ROBOT_TYPES)), 7, steps=300)
    acting = _trajectory(make_arena(list(ROBOT_TYPES), ArenaConfig(done_robots_act=True)), 7,
                         steps=300)
    assert plain == acting  # seed 7: no item is returned in 300 random iterations


# ---------------------------------------------------------------- carried item angle

@pytest.mark.parametrize('heading', [0.0, 1.0, 2.5, 4.0, 5.9])
def test_carried_item_angle(make_arena, heading):
    ahead = make_arena(['S-NR'])
    world_x = make_arena(['S-NR'], ArenaConfig(carried_item_angle='world_x'))
    for arena in (ahead, world_x):
        scene(arena, [(2.0, 2.0, heading)], items=[(2.0, 2.0)], zone=(8.0, 8.0))
        arena.step([INTERACT])
    a, w = decode(ahead.states[0]), decode(world_x.states[0])
    assert (a.item_distance, a.item_angle) == (0, 0)
    assert (w.item_distance, w.item_angle) == (0, angle_sector(0.0 - heading))
    assert a[2:] == w[2:]  # goal and rays alike


def test_carried_item_angle_only_while_carrying(make_arena):
    ahead = make_arena(['S-NR'])
    world_x = make_arena(['S-NR'], ArenaConfig(carried_item_angle='world_x'))
    for arena in (ahead, world_x):
        scene(arena, [(2.0, 2.0, 1.0)], items=[(3.0, 3.0)], zone=(8.0, 8.0))
    assert ahead.states == world_x.states


# ---------------------------------------------------------------- RCISL's ray rules

def _ray_scene(config, robot, obstacles=(), types=('S-NR',)):
    from preference_advice_ros.world.arena import ForagingArena

    arena = ForagingArena(list(types), config)
    scene(arena, [robot], items=[(9.0, 1.0)], obstacles=obstacles, zone=(8.0, 2.0))
    return arena


def test_rays_behind_terrain_blank_reads_bin_0_rigid_whatever_is_hit():
    # Facing away from the terrain (centre (5, 5)), an obstacle edge 0.7 m ahead.
    robot, obstacles = (3.0, 8.5, PI), [(1.8, 8.5)]
    sensed = _ray_scene(ArenaConfig(), robot, obstacles)
    blank = _ray_scene(ArenaConfig(rays_behind_terrain='blank'), robot, obstacles)
    try:
        assert _rays(sensed)[1] == (1, RIGID)
        assert _rays(blank) == ((0, RIGID),) * 3  # every ray points away from the terrain
        assert decode(sensed.states[0])[:4] == decode(blank.states[0])[:4]
    finally:
        sensed.close()
        blank.close()


def test_rays_behind_terrain_blank_leaves_rays_towards_the_terrain_alone():
    robot = (3.0, 8.5, -PI / 4)  # towards the terrain: all three rays' dot products > 0
    sensed = _ray_scene(ArenaConfig(), robot)
    blank = _ray_scene(ArenaConfig(rays_behind_terrain='blank'), robot)
    try:
        assert sensed.states == blank.states
        assert _rays(sensed) != ((0, RIGID),) * 3
    finally:
        sensed.close()
        blank.close()


@pytest.mark.parametrize('heading', [PI / 4, PI / 2, 3 * PI / 4])
def test_wall_range_clipped_end_reads_the_clipped_end_point(heading):
    x, y = 2.0, 9.5  # 0.5 m below the top wall, far from obstacles and terrain
    exact = _ray_scene(ArenaConfig(), (x, y, heading))
    clipped = _ray_scene(ArenaConfig(wall_range='clipped_end'), (x, y, heading))
    try:
        offsets = [(k - 1) * PI / 10 for k in range(3)]
        expected = []
        for offset in offsets:
            ux, uy = math.cos(heading + offset), math.sin(heading + offset)
            ex, ey = min(10.0, max(0.0, x + 2 * ux)), min(10.0, max(0.0, y + 2 * uy))
            expected.append((min(4, int(math.hypot(ex - x, ey - y) * 2.5)), RIGID))
        wall = [(min(4, int((10.0 - y) / math.sin(heading + o) * 2.5)), RIGID)
                for o in offsets]
        assert list(_rays(clipped)) == expected
        assert list(_rays(exact)) == wall
        if heading != PI / 2:
            assert _rays(clipped) != _rays(exact)  # a slanted ray reads farther
    finally:
        exact.close()
        clipped.close()


def test_wall_range_clipped_end_keeps_obstacle_hits():
    robot, obstacles = (2.0, 8.5, 0.0), [(3.8, 8.5)]
    exact = _ray_scene(ArenaConfig(), robot, obstacles)
    clipped = _ray_scene(ArenaConfig(wall_range='clipped_end'), robot, obstacles)
    try:
        assert _rays(exact)[1] == _rays(clipped)[1] == (3, RIGID)
    finally:
        exact.close()
        clipped.close()


def test_rays_in_terrain_reads_bin_0_terrain_on_every_ray():
    from preference_advice_ros.world.state import TERRAIN

    robot = (5.5, 5.0, 0.3)  # a rugged robot within the terrain (centre (5, 5), radius 2)
    through = _ray_scene(ArenaConfig(), robot, types=('S-R',))
    inside = _ray_scene(ArenaConfig(rays_in_terrain='terrain'), robot, types=('S-R',))
    outside = _ray_scene(ArenaConfig(rays_in_terrain='terrain'), (2.0, 8.5, 0.0),
                         types=('S-R',))
    plain_outside = _ray_scene(ArenaConfig(), (2.0, 8.5, 0.0), types=('S-R',))
    try:
        assert _rays(inside) == ((0, TERRAIN),) * 3
        assert all(ray[1] == RIGID for ray in _rays(through))
        assert outside.states == plain_outside.states
    finally:
        for arena in (through, inside, outside, plain_outside):
            arena.close()


@pytest.mark.parametrize('option', [{'rays_behind_terrain': 'blank'},
                                    {'wall_range': 'clipped_end'},
                                    {'rays_in_terrain': 'terrain'}])
def test_ray_rules_change_only_ray_readings(make_arena, option):
    """Same seed and actions: poses and rewards equal, states differ only in the rays."""
    # 1,500 random steps: the rugged robots enter the terrain in every seed tried (5-11).
    plain = _trajectory(make_arena(list(ROBOT_TYPES)), 5, steps=1500)
    ruled = _trajectory(make_arena(list(ROBOT_TYPES), ArenaConfig(**option)), 5, steps=1500)
    _assert_only_rays_differ(plain, ruled)


# ---------------------------------------------------------------- body shape

def test_sphere_bodies_sense_the_same_discs(make_arena):
    cylinders = make_arena(['S-NR'])
    spheres = make_arena(['S-NR'], ArenaConfig(body_shape='sphere'))
    for arena in (cylinders, spheres):
        scene(arena, [(2.0, 8.5, 0.0)], obstacles=[(3.8, 8.5)], items=[(9.0, 1.0)],
              zone=(8.0, 2.0))
    assert _rays(cylinders) == _rays(spheres) == ((4, RIGID), (3, RIGID), (4, RIGID))
    d_cyl = cylinders.snapshot().rays[0][1][0]
    d_sph = spheres.snapshot().rays[0][1][0]
    assert d_cyl == pytest.approx(1.3, abs=0.002) and d_sph == pytest.approx(1.3, abs=0.002)


@pytest.mark.parametrize('mapping, word', [
    ({'rays_detect_items': 'yes'}, 'rays_detect_items'),
    ({'rays_detect_robots': 1}, 'rays_detect_robots'),
    ({'done_robots_act': None}, 'done_robots_act'),
    ({'carried_item_angle': 'behind'}, 'carried_item_angle'),
    ({'body_shape': 'box'}, 'body_shape'),
    ({'rays_behind_terrain': 'skip'}, 'rays_behind_terrain'),
    ({'wall_range': True}, 'wall_range'),
    ({'rays_in_terrain': 'see through'}, 'rays_in_terrain'),
])
def test_bad_option_values_are_named(mapping, word):
    with pytest.raises(ValueError, match=word):
        ArenaConfig.from_mapping(mapping)
