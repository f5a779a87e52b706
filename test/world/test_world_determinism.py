"""Same seed and actions, same bits; no dependence on earlier runs or other arenas."""

import numpy as np

from preference_advice_ros.world.arena import ROBOT_TYPES, ForagingArena


def _trajectory(arena, seed, steps=600, action_seed=1):
    rng = np.random.default_rng(action_seed)
    out = [tuple(arena.reset(seed)), arena.snapshot()]
    for _ in range(steps):
        done = arena.done
        actions = [None if done[i] else int(rng.integers(0, 4)) for i in range(len(done))]
        result = arena.step(actions)
        out.append((tuple(result.states), tuple(result.rewards), tuple(result.done),
                    result.finished, result.truncated))
        out.append(arena.snapshot().robots)
        if result.finished or result.truncated:
            break
    out.append(arena.metrics())
    return out


def test_same_seed_and_actions_give_identical_runs(make_arena):
    a = make_arena(ROBOT_TYPES)
    b = make_arena(ROBOT_TYPES)
    first = _trajectory(a, 42)
    assert _trajectory(b, 42) == first
    # The same arena after other runs (bodies moved around) repeats the run exactly.
    _trajectory(a, 1)
    _trajectory(a, 2, action_seed=5)
    assert _trajectory(a, 42) == first


def test_different_seeds_give_different_layouts(make_arena):
    arena = make_arena(ROBOT_TYPES)
    layouts = set()
    for seed in range(20):
        arena.reset(seed)
        layouts.add(arena.snapshot().layout)
    assert len(layouts) == 20


def test_trajectory_independent_of_arena_creation_order():
    first = ForagingArena(['S-NR', 'F-R'])
    try:
        reference = _trajectory(first, 9, steps=300)
    finally:
        first.close()
    others = [ForagingArena(['F-NR'] * 3) for _ in range(2)]
    late = ForagingArena(['S-NR', 'F-R'])
    try:
        assert _trajectory(late, 9, steps=300) == reference
    finally:
        late.close()
        for o in others:
            o.close()
