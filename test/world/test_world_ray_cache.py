"""Reusing a robot's ray hits while nothing moves near its rays changes no bit of a run."""

import numpy as np
import pytest

from preference_advice_ros.world import kernels
from preference_advice_ros.world.arena import ROBOT_TYPES
from preference_advice_ros.world.config import ArenaConfig


def _trajectory(arena, seed, forget, iterations=600):
    """States, rewards, poses and the snapshot's rays per iteration; `forget` drops the cache."""
    rng = np.random.default_rng(seed)
    out = [arena.reset(seed)]
    reused = 0
    for _ in range(iterations):
        done = arena.done
        if forget:
            arena._flags[:, kernels.CACHED] = 0  # noqa: SLF001 - every robot casts every ray
        # Interact and blocked moves leave robots in place: the cache's cases, often.
        actions = [None if d else int(rng.choice(4, p=[0.4, 0.15, 0.15, 0.3])) for d in done]
        cached = arena._flags[:, kernels.CACHED].copy()  # noqa: SLF001
        result = arena.step(actions)
        reused += int(np.sum((arena._flags[:, kernels.SLOT] < 0) & (cached != 0)  # noqa: SLF001
                             & np.array([a is not None for a in actions])))
        snap = arena.snapshot()
        out.append((result.states, [r.hex() for r in result.rewards], result.done,
                     [[v.hex() for v in pose] for pose in snap.robots], snap.rays))
        if result.finished or result.truncated:
            break
    return out, reused


@pytest.mark.parametrize('options', [{}, {'done_robots_act': True, 'rays_detect_robots': False},
                                     {'rays_detect_items': False}, {'sensing': 'exact'},
                                     {'sensing': 'exact', 'done_robots_act': True,
                                      'rays_detect_robots': False, 'rays_detect_items': False}])
def test_cached_hits_give_the_same_run(make_arena, options):
    config = ArenaConfig(**options)
    cached, plain = make_arena(ROBOT_TYPES, config), make_arena(ROBOT_TYPES, config)
    total = 0
    for seed in (5, 6, 7):
        with_cache, reused = _trajectory(cached, seed, False)
        without, none = _trajectory(plain, seed, True)
        assert none == 0
        assert with_cache == without, seed
        total += reused
    assert total > 100  # the cache was used, or this test checks nothing


def test_a_body_moving_near_the_rays_drops_the_cache(make_arena):
    """A robot that stays put while another drives across its rays senses it."""
    from preference_advice_ros.world.layout import Layout

    layout = Layout(zone=(8.5, 8.5), obstacles=(), items=((1.0, 8.0), (3.0, 8.0)),
                    robots=((1.0, 2.0, 0.0), (2.0, 0.4, 0.5 * np.pi)), assignment=(0, 1))
    runs = []
    for forget in (False, True):
        arena = make_arena(['F-R', 'F-R'])
        arena.reset(0, layout)
        middle = []
        for _ in range(8):  # robot 0 interacts (its item is far: it stays), robot 1 drives up
            # (it is on the middle ray at y = 2.0 after 4 steps)
            if forget:
                arena._flags[:, kernels.CACHED] = 0  # noqa: SLF001
            arena.step([3, 0])
            middle.append(arena.snapshot().rays[0][1])
        runs.append(middle)
    assert runs[0] == runs[1]
    assert (None, None) in runs[0]  # robot 1 was out of sight, then seen crossing
    assert any(kind == 'rigid' for _, kind in runs[0])
