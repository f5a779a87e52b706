"""Invariants over random runs, and how the arena uses pybullet."""

import math

import numpy as np
import pybullet
import pytest

from preference_advice_ros.core.teacher import TeacherPolicy
from preference_advice_ros.world.arena import ROBOT_TYPES, robot_traits
from preference_advice_ros.world.state import decode


def _check(arena, snap, previous):
    c = arena.config
    r = 0.5 * c.robot_diameter
    zx, zy = snap.layout.zone
    in_zone = [math.hypot(x - zx, y - zy) <= 0.5 * c.zone_diameter for x, y, _ in snap.robots]
    for i, (x, y, _) in enumerate(snap.robots):
        assert r <= x <= c.size - r and r <= y <= c.size - r
        for ox, oy in snap.layout.obstacles:
            assert math.hypot(x - ox, y - oy) >= 0.5 * c.obstacle_diameter + r - 1e-12
        if not robot_traits(snap.robot_types[i])[1]:
            tx, ty = snap.terrain
            assert math.hypot(x - tx, y - ty) >= 0.5 * c.terrain_diameter + r - 1e-12
        for j in range(i + 1, len(snap.robots)):
            xj, yj, _ = snap.robots[j]
            if math.hypot(x - xj, y - yj) < 2 * r:
                assert in_zone[i] or in_zone[j]  # only robots in the zone are passable
        k = snap.assignment[i]
        if snap.carrying[i]:
            assert snap.items[k] == (x, y)
            assert decode(arena.states[i])[:2] == (0, 0)
        elif not snap.done[i]:
            assert snap.items[k] == previous.items[k]  # items on the ground stay put
        if snap.done[i]:
            ix, iy = snap.items[k]
            assert math.hypot(ix - zx, iy - zy) + 0.5 * c.item_diameter <= 0.5 * c.zone_diameter


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_random_runs_keep_the_rules(make_arena, seed):
    arena = make_arena(ROBOT_TYPES)
    states = arena.reset(seed)
    # Robots 0 and 2 sample the teacher's advice, so items are picked up and returned; 1 and
    # 3 move at random with a bias towards moving, so they cover ground and meet obstacles
    # and each other. Every rule _check tests must have been exercised: counted below.
    rng = np.random.default_rng(seed)
    teacher = TeacherPolicy()
    previous = arena.snapshot()
    carried = returned = 0
    for _ in range(1500):
        done = arena.done
        actions = [None if done[i] else
                   int(rng.choice(4, p=teacher.advise(states[i]).probabilities)) if i % 2 == 0
                   else int(rng.choice(4, p=[0.55, 0.2, 0.2, 0.05])) for i in range(4)]
        result = arena.step(actions)
        states = result.states
        snap = arena.snapshot()
        _check(arena, snap, previous)
        carried += sum(snap.carrying)
        returned += sum(snap.done) - sum(previous.done)
        previous = snap
        if result.finished or result.truncated:
            break
    assert carried > 0 and returned > 0, (carried, returned)


def test_one_ray_batch_per_iteration_and_no_rebuild(make_arena, monkeypatch):
    arena = make_arena(ROBOT_TYPES)
    arena.reset(0)
    calls = []
    physics = arena._physics
    original = physics.cast

    def counting(starts, ends):
        calls.append(len(starts))
        return original(starts, ends)

    monkeypatch.setattr(physics, 'cast', counting)

    def no_new_bodies(*args, **kwargs):
        raise AssertionError('a body was created after construction')

    monkeypatch.setattr(pybullet, 'createMultiBody', no_new_bodies)
    monkeypatch.setattr(pybullet, 'createCollisionShape', no_new_bodies)
    for seed in range(5):
        arena.reset(seed)
        for _ in range(20):
            done = arena.done
            arena.step([None if d else 0 for d in done])
    # One batch per reset and per iteration, each with every active robot's 3 rays.
    assert len(calls) == 5 * 21
    assert all(n % 3 == 0 and 0 < n <= 12 for n in calls) and calls[0] == 12
