"""Geometry and rules of the arena, each on a constructed scene."""

import math

import numpy as np
import pytest
from world_scenes import ray_circle, scene

from preference_advice_ros.world.arena import (
    INTERACT,
    MOVE_FORWARD,
    ROTATE_LEFT,
    ROTATE_RIGHT,
    ForagingArena,
)
from preference_advice_ros.world.config import ArenaConfig
from preference_advice_ros.world.state import RIGID, TERRAIN, decode

PI = math.pi


def pose(arena, i=0):
    return arena.snapshot().robots[i]


# ---------------------------------------------------------------- moves and collisions

@pytest.mark.parametrize('start', [(0.2, 5.0, PI), (9.8, 5.0, 0.0), (5.0, 0.2, -PI / 2),
                                   (5.0, 9.8, PI / 2)])
def test_move_into_a_wall_is_blocked(make_arena, start):
    arena = make_arena(['S-NR'])
    scene(arena, [start], items=[(1.0, 1.0)], zone=(2.0, 7.0))
    result = arena.step([MOVE_FORWARD])
    assert pose(arena) == (start[0], start[1], start[2] % (2 * PI))
    assert result.rewards == [1.0]
    assert arena.metrics().effort == (1,)  # a blocked move still counts as an action


def test_move_up_to_a_wall_is_made(make_arena):
    arena = make_arena(['F-NR'])
    scene(arena, [(0.47, 5.0, PI)], items=[(1.0, 1.0)], zone=(2.0, 7.0))
    arena.step([MOVE_FORWARD])
    assert pose(arena)[0] == pytest.approx(0.07)
    arena.step([MOVE_FORWARD])
    assert pose(arena)[0] == pytest.approx(0.07)


@pytest.mark.parametrize('x, blocked', [(2.3, True), (2.2, False)])
def test_move_into_an_obstacle_is_blocked(make_arena, x, blocked):
    arena = make_arena(['S-NR'])
    scene(arena, [(x, 8.0, 0.0)], obstacles=[(3.0, 8.0)], items=[(1.0, 1.0)],
          zone=(8.0, 2.0))
    arena.step([MOVE_FORWARD])
    assert pose(arena)[0] == pytest.approx(x if blocked else x + 0.2)


def test_move_into_another_robot_is_blocked_in_robot_order(make_arena):
    arena = make_arena(['S-NR', 'S-NR'])
    # Robot 0 goes first and runs into robot 1, which then moves away.
    scene(arena, [(2.0, 2.0, 0.0), (2.25, 2.0, 0.0)])
    arena.step([MOVE_FORWARD, MOVE_FORWARD])
    assert pose(arena, 0)[0] == 2.0 and pose(arena, 1)[0] == pytest.approx(2.45)
    # Swapped: the front robot (now robot 0) moves first, so the rear one follows.
    scene(arena, [(2.25, 2.0, 0.0), (2.0, 2.0, 0.0)])
    arena.step([MOVE_FORWARD, MOVE_FORWARD])
    assert pose(arena, 0)[0] == pytest.approx(2.45) and pose(arena, 1)[0] == pytest.approx(2.2)


@pytest.mark.parametrize('zone_robots_block', [False, True])
def test_robots_inside_the_zone_are_not_obstacles(make_arena, zone_robots_block):
    arena = make_arena(['S-NR', 'S-NR'], ArenaConfig(zone_robots_block=zone_robots_block))
    scene(arena, [(2.1, 2.0, 0.0), (2.3, 2.0, PI / 2)], zone=(3.2, 2.0))
    arena.step([MOVE_FORWARD, ROTATE_LEFT])
    assert pose(arena, 0)[0] == pytest.approx(2.1 if zone_robots_block else 2.3)


@pytest.mark.parametrize('robot_type, y', [('S-NR', 2.8), ('F-NR', 2.6)])
def test_non_rugged_robot_cannot_enter_the_terrain(make_arena, robot_type, y):
    arena = make_arena([robot_type])
    scene(arena, [(5.0, y, PI / 2)], items=[(1.0, 1.0)], zone=(8.0, 2.0))
    arena.step([MOVE_FORWARD])
    assert pose(arena)[1] == y


@pytest.mark.parametrize('robot_type, y, steps', [('S-R', 2.8, 25), ('F-R', 2.6, 13)])
def test_rugged_robot_crosses_the_terrain(make_arena, robot_type, y, steps):
    arena = make_arena([robot_type])
    scene(arena, [(5.0, y, PI / 2)], items=[(1.0, 1.0)], zone=(8.0, 2.0))
    ys = []
    for _ in range(steps):
        arena.step([MOVE_FORWARD])
        ys.append(pose(arena)[1])
    assert all(b > a for a, b in zip([y] + ys, ys, strict=False))  # never blocked
    assert ys[-1] == pytest.approx(7.8) and min(abs(v - 5.0) for v in ys) < 0.21


def test_rotations(make_arena):
    arena = make_arena(['S-NR'])
    scene(arena, [(2.0, 2.0, 0.0)])
    arena.step([ROTATE_LEFT])
    assert pose(arena)[2] == pytest.approx(PI / 5)
    arena.step([ROTATE_RIGHT])
    arena.step([ROTATE_RIGHT])
    assert pose(arena)[2] == pytest.approx(2 * PI - PI / 5)
    arena.step([MOVE_FORWARD])
    x, y, _ = pose(arena)
    assert (x, y) == pytest.approx((2.0 + 0.2 * math.cos(PI / 5), 2.0 - 0.2 * math.sin(PI / 5)))


# ---------------------------------------------------------------- interact, carry, return

@pytest.mark.parametrize('distance, picks', [(0.3, True), (0.5, True), (0.55, False)])
def test_interact_attaches_own_item_within_range(make_arena, distance, picks):
    arena = make_arena(['S-NR', 'S-NR'])
    scene(arena, [(2.0, 2.0, 0.0), (6.0, 1.0, 0.0)], items=[(2.0 + distance, 2.0), (8.0, 1.0)])
    result = arena.step([INTERACT, ROTATE_LEFT])
    snap = arena.snapshot()
    assert snap.carrying == (picks, False)
    assert result.rewards[0] == 1.0
    if picks:
        assert snap.items[0] == (2.0, 2.0)  # the item sits on the robot
        arena.step([MOVE_FORWARD, ROTATE_LEFT])
        assert arena.snapshot().items[0] == pytest.approx((2.2, 2.0))
        assert decode(arena.states[0])[:2] == (0, 0)  # carrying: item bin 0, sector 0


def test_interact_ignores_other_robots_items(make_arena):
    arena = make_arena(['S-NR', 'S-NR'])
    scene(arena, [(2.0, 2.0, 0.0), (6.0, 1.0, 0.0)], items=[(8.0, 1.0), (2.3, 2.0)])
    arena.step([INTERACT, INTERACT])
    assert arena.snapshot().carrying == (False, False)
    assert arena.snapshot().items == ((8.0, 1.0), (2.3, 2.0))


def test_item_returned_only_when_entirely_inside_the_zone(make_arena):
    arena = make_arena(['S-NR', 'S-NR'])
    scene(arena, [(2.0, 6.9, PI / 2), (6.0, 1.0, 0.0)], items=[(2.0, 6.9), (8.0, 1.0)],
          zone=(2.0, 8.0))
    assert arena.step([INTERACT, ROTATE_LEFT]).rewards[0] == 1.0
    result = arena.step([MOVE_FORWARD, ROTATE_LEFT])  # item centre 0.9 m from the zone's
    assert result.done == [False, False] and result.rewards[0] == 5.0
    assert arena.snapshot().carrying[0]
    result = arena.step([MOVE_FORWARD, ROTATE_LEFT])  # 0.7 m: entirely inside
    assert result.done == [True, False] and result.rewards[0] == 50.0
    assert not result.finished and not result.truncated
    snap = arena.snapshot()
    assert snap.carrying == (False, False) and snap.items[0] == pytest.approx((2.0, 7.3))
    with pytest.raises(ValueError, match='robot 0 is done'):
        arena.step([ROTATE_LEFT, ROTATE_LEFT])
    result = arena.step([None, ROTATE_LEFT])
    assert result.rewards == [0.0, 1.0] and arena.snapshot().items[0] == pytest.approx(
        (2.0, 7.3))
    metrics = arena.metrics()
    assert metrics.effort == (3, 4) and metrics.returned == (True, False)
    assert metrics.reward == (56.0, 4.0)


def test_run_finishes_when_all_items_are_returned(make_arena):
    arena = make_arena(['F-NR'])
    scene(arena, [(2.0, 6.9, PI / 2)], items=[(2.0, 6.9)], zone=(2.0, 7.8))
    arena.step([INTERACT])
    result = arena.step([MOVE_FORWARD])
    assert result.finished and not result.truncated and result.done == [True]
    assert result.iteration == 2 and arena.metrics().iterations == 2
    with pytest.raises(ValueError, match='finished at iteration 2'):
        arena.step([None])


def test_run_is_truncated_at_the_cap(make_arena):
    arena = make_arena(['S-NR', 'F-R'], ArenaConfig(max_iterations=5))
    arena.reset(3)
    for k in range(5):
        result = arena.step([ROTATE_LEFT, ROTATE_RIGHT])
        assert result.iteration == k + 1
    assert result.truncated and not result.finished and result.done == [False, False]
    assert arena.metrics().iterations == 5 and arena.metrics().effort == (5, 5)
    with pytest.raises(ValueError, match='truncated'):
        arena.step([ROTATE_LEFT, ROTATE_LEFT])
    arena.reset(4)  # a new run accepts steps again
    assert arena.step([0, 0]).iteration == 1


# ---------------------------------------------------------------- rewards (Table 1)

def test_reward_cases_not_carrying(make_arena):
    arena = make_arena(['S-NR'])
    for heading, reward in ((0.0, 5.0), (PI, 0.1), (PI / 2, 1.0)):
        scene(arena, [(2.0, 2.0, heading)], items=[(4.0, 2.0)])
        assert arena.step([MOVE_FORWARD]).rewards == [reward], heading
    scene(arena, [(2.0, 2.0, 0.0)], items=[(4.0, 2.0)])
    assert arena.step([ROTATE_LEFT]).rewards == [1.0]
    assert arena.step([INTERACT]).rewards == [1.0]


def test_reward_of_a_blocked_move_towards_the_item(make_arena):
    arena = make_arena(['S-NR'])
    scene(arena, [(1.3, 8.0, 0.0)], obstacles=[(2.0, 8.0)], items=[(3.0, 8.0)],
          zone=(8.0, 2.0))
    assert arena.step([MOVE_FORWARD]).rewards == [1.0]


def test_reward_cases_carrying(make_arena):
    arena = make_arena(['S-NR'])
    for heading, reward in ((0.0, 5.0), (PI, 0.1), (PI / 2, 1.0)):
        scene(arena, [(2.0, 2.0, heading)], items=[(2.0, 2.0)], zone=(5.5, 2.0))
        arena.step([INTERACT])
        assert arena.step([MOVE_FORWARD]).rewards == [reward], heading


def _heading_for_gain(step, distance, gain):
    """Heading (from the target direction) whose move of `step` reduces the distance by gain."""
    low, high = 0.0, PI  # gain falls from +step to -step as the heading turns away
    for _ in range(200):
        mid = 0.5 * (low + high)
        g = distance - math.hypot(distance - step * math.cos(mid), step * math.sin(mid))
        low, high = (mid, high) if g > gain else (low, mid)
    return 0.5 * (low + high)


@pytest.mark.parametrize('robot_type', ['S-NR', 'F-NR', 'S-R', 'F-R'])
@pytest.mark.parametrize('carrying', [False, True])
@pytest.mark.parametrize('factor, sign, reward', [
    (1.05, 1, 5.0), (0.95, 1, 1.0), (1.05, -1, 0.1), (0.95, -1, 1.0)])
def test_delta_d_threshold(make_arena, robot_type, carrying, factor, sign, reward):
    config = ArenaConfig()
    step = config.fast_step if robot_type.startswith('F') else config.slow_step
    delta_d = 0.3 * step  # Table 1: 30 % of the robot's step
    distance = 3.0
    heading = _heading_for_gain(step, distance, sign * factor * delta_d)
    arena = make_arena([robot_type])
    if carrying:
        scene(arena, [(2.0, 2.0, heading)], items=[(2.0, 2.0)], zone=(2.0 + distance, 2.0))
        arena.step([INTERACT])
    else:
        scene(arena, [(2.0, 2.0, heading)], items=[(2.0 + distance, 2.0)], zone=(8.0, 8.0))
    assert arena.step([MOVE_FORWARD]).rewards == [reward]


# ---------------------------------------------------------------- sensing

def _rays(arena, i=0):
    return decode(arena.states[i]).rays


def _bin(d):
    return min(int(d / 0.4), 4)


def test_rays_obstacle_close(make_arena):
    arena = make_arena(['S-NR'])
    scene(arena, [(2.0, 8.5, 0.0)], obstacles=[(3.0, 8.5)], items=[(9.0, 1.0)],
          zone=(8.0, 2.0))
    expected = []
    for off in (-PI / 10, 0.0, PI / 10):
        d = ray_circle(2.0, 8.5, off, 3.0, 8.5, 0.5)
        expected.append((_bin(d), RIGID))
    assert _rays(arena) == tuple(expected) == ((1, RIGID),) * 3


def test_rays_obstacle_in_the_middle_ray_only(make_arena):
    arena = make_arena(['S-NR'])
    scene(arena, [(2.0, 8.5, 0.0)], obstacles=[(3.8, 8.5)], items=[(9.0, 1.0)],
          zone=(8.0, 2.0))
    assert _rays(arena) == ((4, RIGID), (3, RIGID), (4, RIGID))  # 1.3 m ahead; sides miss


@pytest.mark.parametrize('start, expected_bin', [
    ((0.3, 5.0, PI), 0), ((0.5, 5.0, PI), 1), ((1.5, 5.0, PI), 3), ((1.7, 5.0, PI), 4),
    ((5.0, 9.5, PI / 2), 1), ((5.0, 0.9, -PI / 2), 2), ((9.1, 5.0, 0.0), 2)])
def test_rays_wall(make_arena, start, expected_bin):
    arena = make_arena(['S-NR'])
    scene(arena, [start], items=[(1.0, 1.0)], zone=(8.0, 2.0) if start[0] < 9 else (3, 8.0))
    wall_distance = {PI: start[0], PI / 2: 10.0 - start[1], -PI / 2: start[1],
                     0.0: 10.0 - start[0]}[start[2]]
    for off, (b, kind) in zip((-PI / 10, 0.0, PI / 10), _rays(arena), strict=True):
        assert kind == RIGID
        assert b == _bin(wall_distance / math.cos(off))
    assert _rays(arena)[1] == (expected_bin, RIGID)


def test_rays_no_hit_is_last_bin_rigid(make_arena):
    arena = make_arena(['S-NR'])
    scene(arena, [(2.0, 2.0, 0.0)], items=[(1.0, 4.0)], zone=(8.0, 8.0))
    assert _rays(arena) == ((4, RIGID),) * 3


@pytest.mark.parametrize('robot_type', ['S-NR', 'S-R'])
def test_rays_terrain(make_arena, robot_type):
    arena = make_arena([robot_type])
    scene(arena, [(5.0, 2.5, PI / 2)], items=[(1.0, 1.0)], zone=(8.0, 2.0))
    expected = tuple((_bin(ray_circle(5.0, 2.5, PI / 2 + off, 5.0, 5.0, 2.0)), TERRAIN)
                     for off in (-PI / 10, 0.0, PI / 10))
    assert _rays(arena) == expected
    assert expected[1] == (1, TERRAIN)


def test_rays_from_inside_the_terrain_see_other_bodies(make_arena):
    arena = make_arena(['S-R', 'S-R'])
    scene(arena, [(5.0, 5.0, 0.0), (6.0, 5.0, PI)], items=[(1.0, 1.0), (2.0, 1.0)],
          zone=(8.0, 8.5))
    assert _rays(arena, 0) == ((4, RIGID), (2, RIGID), (4, RIGID))  # robot 1 at 0.9375 m


def test_rays_ignore_own_item_but_see_others(make_arena):
    arena = make_arena(['S-NR', 'S-NR'])
    robots = [(2.0, 8.5, 0.0), (8.0, 1.0, 0.0)]
    scene(arena, robots, items=[(3.0, 8.5), (6.0, 1.0)], zone=(8.0, 4.0))
    assert _rays(arena, 0)[1] == (4, RIGID)  # own item unseen
    scene(arena, robots, items=[(3.0, 8.5), (6.0, 1.0)], zone=(8.0, 4.0), assignment=[1, 0])
    assert _rays(arena, 0)[1] == (1, RIGID)  # robot 1's item at 0.75 m


def test_rays_see_through_own_item_to_an_obstacle(make_arena):
    arena = make_arena(['S-NR'])
    scene(arena, [(2.0, 8.5, 0.0)], items=[(2.8, 8.5)], obstacles=[(3.6, 8.5)],
          zone=(8.0, 2.0))
    assert _rays(arena)[1] == (2, RIGID)  # obstacle edge at 1.1 m behind the own item


def test_rays_see_other_robots_and_not_the_carried_item(make_arena):
    arena = make_arena(['S-NR', 'S-NR'])
    scene(arena, [(2.0, 8.5, 0.0), (3.0, 8.5, 0.0)], items=[(2.0, 8.5), (9.0, 1.0)],
          zone=(8.0, 2.0))
    arena.step([INTERACT, ROTATE_LEFT])
    assert arena.snapshot().carrying == (True, False)
    assert _rays(arena, 0)[1] == (2, RIGID)  # robot 1 at 0.9375 m; own carried item unseen
    assert _rays(arena, 1)[1] == (4, RIGID)


def test_item_and_goal_distance_and_angle(make_arena):
    arena = make_arena(['S-NR'])
    for item, bins in (((3.0, 2.0), (2, 0)), ((2.0, 3.0), (2, 1)), ((1.0, 2.1), (2, 2)),
                       ((1.0, 1.9), (2, 3)), ((2.0, 1.5), (1, 4)), ((2.2, 4.5), (4, 1))):
        scene(arena, [(2.0, 2.0, 0.0)], items=[item], zone=(1.2, 3.5))
        s = decode(arena.states[0])
        assert (s.item_distance, s.item_angle) == bins, item
        assert (s.goal_distance, s.goal_angle) == (4, 2)


# ---------------------------------------------------------------- bad input

@pytest.mark.parametrize('types, word', [
    ('S-NR', 'sequence'), ([], 'at least one'), (['S-NR', 'X'], "'X'"), ([1], '1'),
    (['S-NR'] * 31, 'at most 30')])
def test_bad_robot_types(types, word):
    with pytest.raises(ValueError, match=word):
        ForagingArena(types)


def test_bad_config_type():
    with pytest.raises(ValueError, match='ArenaConfig'):
        ForagingArena(['S-NR'], config={'size': 10})


@pytest.mark.parametrize('seed', [-1, 1.5, '3', True, None])
def test_bad_seeds(make_arena, seed):
    arena = make_arena(['S-NR'])
    with pytest.raises(ValueError, match='seed'):
        arena.reset(seed)


def test_numpy_seed_and_actions_are_accepted(make_arena):
    arena = make_arena(['S-NR', 'F-R'])
    arena.reset(np.int64(7))
    assert arena.step([np.int64(0), np.uint8(3)]).iteration == 1


@pytest.mark.parametrize('actions, word', [
    ([0], 'expected 2 actions'), ([0, 0, 0], 'expected 2 actions'), ([0, 4], 'robot 1'),
    ([-1, 0], 'robot 0'), ([0, 1.5], 'robot 1'), (['a', 0], 'robot 0'), ([True, 0], 'robot 0'),
    ([None, 0], 'robot 0 is active'), (5, 'sequence')])
def test_bad_actions_change_nothing(make_arena, actions, word):
    arena = make_arena(['S-NR', 'F-R'])
    arena.reset(11)
    before = arena.snapshot()
    with pytest.raises(ValueError, match=word):
        arena.step(actions)
    assert arena.snapshot() == before and arena.iteration == 0
    assert arena.step([0, 0]).iteration == 1


def test_step_before_reset_and_after_close(make_arena):
    arena = make_arena(['S-NR'])
    with pytest.raises(ValueError, match='reset'):
        arena.step([0])
    with pytest.raises(ValueError, match='reset'):
        arena.snapshot()
    arena.reset(1)
    arena.close()
    with pytest.raises(ValueError, match='closed'):
        arena.step([0])
    arena.close()  # idempotent


@pytest.mark.parametrize('change, word', [
    (dict(robots=[(0.01, 5.0)]), 'robot 0'), (dict(items=[]), 'items'),
    (dict(obstacles=[(1, 1)] * 5), 'obstacles'), (dict(assignment=[1]), 'permutation'),
    (dict(robots=[(3.0, 3.0)], obstacles=[(3.2, 3.0)]), 'overlaps obstacle 0'),
    (dict(zone=(0.5, 5.0)), 'zone'), (dict(robots=[(2.0, float('nan'))]), 'non-finite')])
def test_bad_layouts(make_arena, change, word):
    from preference_advice_ros.world.layout import Layout

    arena = make_arena(['S-NR'])
    kwargs = dict(zone=(8.0, 8.0), obstacles=[], items=[(1.0, 1.0)], robots=[(2.0, 2.0)])
    kwargs.update(change)
    with pytest.raises(ValueError, match=word):
        arena.reset(0, layout=Layout.of(**kwargs))


def test_metrics_and_snapshot(make_arena):
    arena = make_arena(['S-NR', 'F-NR', 'S-R', 'F-R'])
    arena.reset(5)
    rng = np.random.default_rng(0)
    total = [0.0] * 4
    for _ in range(300):
        result = arena.step([int(a) for a in rng.integers(0, 4, size=4)])
        total = [t + r for t, r in zip(total, result.rewards, strict=True)]
    metrics = arena.metrics()
    assert metrics.iterations == 300 and metrics.effort == (300,) * 4
    assert metrics.reward == pytest.approx(tuple(total))
    assert metrics.total_effort == 1200
    assert metrics.average_reward == pytest.approx(sum(total) / 4 / 300)
    snap = arena.snapshot()
    assert snap.robot_types == ('S-NR', 'F-NR', 'S-R', 'F-R') and snap.iteration == 300
    assert len(snap.robots) == len(snap.items) == 4 and sorted(snap.assignment) == [0, 1, 2, 3]


def test_rewards_come_from_the_config(make_arena):
    config = ArenaConfig(reward_returned=1.0, reward_closer=7.0, reward_farther=-2.0,
                         reward_otherwise=1.0)
    arena = make_arena(['S-NR'], config)
    scene(arena, [(2.0, 2.0, 0.0)], items=[(4.0, 2.0)])
    assert arena.step([MOVE_FORWARD]).rewards == [7.0]
    scene(arena, [(2.0, 2.0, PI)], items=[(4.0, 2.0)])
    assert arena.step([MOVE_FORWARD]).rewards == [-2.0]
    scene(arena, [(2.0, 6.9, PI / 2)], items=[(2.0, 6.9)], zone=(2.0, 7.8))
    arena.step([INTERACT])
    result = arena.step([MOVE_FORWARD])
    assert result.rewards == [1.0] and result.done == [True]
