"""`preference-advice bench world`: how fast the arena steps, and where the time goes.

Prints `name: value` lines. Two passes over the same seeded random actions: a plain pass for
the throughput, then an instrumented pass that times every pybullet call (ray batches,
overlap queries, body moves) to split the time between pybullet and Python.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from preference_advice_ros.world.arena import ROBOT_TYPES, ForagingArena


def _drive(arena: ForagingArena, actions: np.ndarray, seed: int,
           table: dict[str, list[float]] | None = None) -> tuple[int, int, int, float]:
    """Step through `actions` rows, resetting when a run ends.

    Args:
        arena: The arena to drive.
        actions: One row of action ids per iteration (entries of done robots are skipped).
        seed: Seed of the first run; run k uses seed + k.
        table: The instrumented pass's call timings; the pybullet calls made by resets are
            taken out of it again, so it holds the calls of steps only.

    Returns:
        (iterations, robot-steps, resets, seconds spent in reset).
    """

    def reset(run_seed: int) -> float:
        saved = {name: list(entry) for name, entry in (table or {}).items()}
        t0 = time.perf_counter()
        arena.reset(run_seed)
        elapsed = time.perf_counter() - t0
        for name, entry in (table or {}).items():
            entry[:] = saved.get(name, [0.0, 0])
        return elapsed

    run = 0
    reset_time = reset(seed)
    robot_steps = 0
    n = arena.n_robots
    for row in actions.tolist():
        done = arena.done
        acts = [None if done[i] else row[i] for i in range(n)]
        result = arena.step(acts)
        robot_steps += n - sum(done)
        if result.finished or result.truncated:
            run += 1
            reset_time += reset(seed + run)
    return len(actions), robot_steps, run + 1, reset_time


def _timed(table: dict[str, list[float]], name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
    entry = table.setdefault(name, [0.0, 0])
    clock = time.perf_counter

    def wrapper(*args: Any) -> Any:
        t0 = clock()
        out = fn(*args)
        entry[0] += clock() - t0
        entry[1] += 1
        return out

    return wrapper


def main(argv: Sequence[str] | None = None) -> int:
    """Run the arena benchmark and print `name: value` lines."""
    parser = argparse.ArgumentParser(prog='preference-advice bench world',
                                     description='Benchmark the foraging arena.')
    parser.add_argument('--iterations', type=int, default=50_000,
                        help='arena iterations per pass (default 50000)')
    parser.add_argument('--robots', nargs='+', default=list(ROBOT_TYPES), choices=ROBOT_TYPES,
                        help='robot types (default: one of each)')
    parser.add_argument('--seed', type=int, default=0, help='seed of layouts and actions')
    args = parser.parse_args(None if argv is None else list(argv))
    if args.iterations < 1:
        parser.error('--iterations must be >= 1')
    if args.seed < 0:
        parser.error('--seed must be >= 0')
    actions = np.random.default_rng(args.seed).integers(
        0, ForagingArena.n_actions, size=(args.iterations, len(args.robots)))

    with ForagingArena(args.robots) as arena:
        _drive(arena, actions[: min(2000, len(actions))], args.seed)  # warm up
        t0 = time.perf_counter()
        c0 = time.process_time()
        iterations, robot_steps, runs, reset_time = _drive(arena, actions, args.seed)
        cpu = time.process_time() - c0
        wall = time.perf_counter() - t0
    step_time = wall - reset_time
    cpu_step_time = max(cpu - reset_time * cpu / wall, 1e-9)  # resets are ~1 % anyway

    table: dict[str, list[float]] = {}
    with ForagingArena(args.robots) as arena:
        ph = arena._physics  # noqa: SLF001 - the benchmark instruments the pybullet seam
        ph.cast = _timed(table, 'rayTestBatch', ph.cast)
        ph.cast_ignoring_item = _timed(table, 'rayTestBatch_own_item_recast',
                                       ph.cast_ignoring_item)
        ph.overlapping = _timed(table, 'getOverlappingObjects', ph.overlapping)
        ph.move = _timed(table, 'resetBasePositionAndOrientation', ph.move)
        ph.park = _timed(table, 'resetBasePositionAndOrientation', ph.park)
        t0 = time.perf_counter()
        _, _, _, reset_time2 = _drive(arena, actions, args.seed, table)
        wall2 = time.perf_counter() - t0 - reset_time2

    print(f'robots: {" ".join(args.robots)}')
    print(f'iterations: {iterations}')
    print(f'runs: {runs}')
    print(f'arena_steps_per_s: {iterations / step_time:.0f}')
    print(f'robot_steps_per_s: {robot_steps / step_time:.0f}')
    print(f'us_per_robot_step: {1e6 * step_time / robot_steps:.2f}')
    print(f'us_per_arena_step: {1e6 * step_time / iterations:.2f}')
    print(f'cpu_robot_steps_per_s: {robot_steps / cpu_step_time:.0f}')
    print(f'cpu_us_per_robot_step: {1e6 * cpu_step_time / robot_steps:.2f}')
    print(f'ms_per_reset: {1e3 * reset_time / runs:.3f}')
    pybullet_total = 0.0
    for name, (seconds, calls) in sorted(table.items()):
        pybullet_total += seconds
        print(f'{name}_calls_per_arena_step: {calls / iterations:.3f}')
        print(f'{name}_us_per_call: {1e6 * seconds / max(calls, 1):.2f}')
        print(f'{name}_share: {seconds / wall2:.3f}')
    print(f'pybullet_share: {pybullet_total / wall2:.3f}')
    print(f'python_share: {1.0 - pybullet_total / wall2:.3f}')
    print('note: wall-clock rates suffer from other load on the machine, cpu_* rates less; '
          'shares come from a second, instrumented pass (timer overhead counts as pybullet)')
    return 0
