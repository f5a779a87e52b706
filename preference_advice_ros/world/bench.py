"""`preference-advice bench world`: how fast the arena steps, against the floor pybullet sets.

Prints `name: value` lines. The arena steps through seeded random actions in chunks; after
each chunk the same iterations are replayed in a bare pybullet scene with the arena's bodies
(same shapes and poses, pybullet's default collision set-up) casting just the 3 rays per
robot-step, which is the floor: what one `rayTestBatch` per iteration costs with nothing of
ours around it. Both are timed in CPU seconds of this process, chunk by chunk, so the ratio
holds under other load on the machine where absolute times do not:

* `floor.us_per_robot_step`, `us_per_robot_step` and `ratio_to_floor` (the median of the
  chunks' ratios);
* `floor_spheres.us_per_robot_step` and `ratio_to_sphere_floor`: the same floor with spheres
  for the round bodies (`ArenaConfig.body_shape`), what a sphere arena would be held to;
* a second, instrumented pass times every pybullet call to split the time between pybullet
  and the rest (`*_share`), and counts the rays cast (`rays_cast_share`: the arena reuses a
  robot's hits while nothing moves near its rays, the floor casts them all).
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from preference_advice_ros.world.arena import ForagingArena
from preference_advice_ros.world.config import ArenaConfig
from preference_advice_ros.world.layout import terrain_centre
from preference_advice_ros.world.physics import RAY_HEIGHT, PhysicsWorld
from preference_advice_ros.world.state import ROBOT_TYPES

_clock = time.process_time


@dataclass(frozen=True, slots=True)
class _Sample:
    """One iteration of the arena as the floor replays it."""

    obstacles: tuple[tuple[float, float], ...]
    items: tuple[tuple[float, float], ...]
    robots: tuple[tuple[float, float], ...]
    starts: list[tuple[float, float, float]]
    ends: list[tuple[float, float, float]]
    robot_steps: int


def _sample(arena: ForagingArena, acted: Sequence[int]) -> _Sample:
    snap = arena.snapshot()
    c = arena.config
    offsets = [(k - 0.5 * (c.ray_count - 1)) * c.ray_spacing for k in range(c.ray_count)]
    starts, ends = [], []
    for i in acted:
        x, y, h = snap.robots[i]
        for off in offsets:
            starts.append((x, y, RAY_HEIGHT))
            ends.append((x + c.sensor_range * np.cos(h + off),
                         y + c.sensor_range * np.sin(h + off), RAY_HEIGHT))
    return _Sample(snap.layout.obstacles, snap.items, tuple(r[:2] for r in snap.robots),
                   starts, ends, len(acted))


class _Floor:
    """A bare scene with the arena's bodies; times the rays of recorded iterations."""

    def __init__(self, config: ArenaConfig, n_robots: int, body_shape: str) -> None:
        c = config
        self.world = PhysicsWorld(
            size=c.size, obstacle_count=c.obstacle_count,
            obstacle_radius=0.5 * c.obstacle_diameter, terrain_centre=terrain_centre(c),
            terrain_radius=0.5 * c.terrain_diameter, n_items=n_robots,
            item_radius=0.5 * c.item_diameter, n_robots=n_robots,
            robot_radius=0.5 * c.robot_diameter, body_shape=body_shape, filters=False)

    def seconds(self, samples: Sequence[_Sample], repeats: int = 3) -> float:
        """CPU seconds of one `rayTestBatch` per sample (the mean of `repeats`), summed."""
        w = self.world
        ray_test = w.ray_test_batch
        total = 0.0
        for s in samples:
            for k, body in enumerate(w.obstacles):
                if k < len(s.obstacles):
                    w.move(body, *s.obstacles[k])
                else:
                    w.park(body)
            for body, (x, y) in zip(w.items, s.items, strict=True):
                w.move(body, x, y)
            for body, (x, y) in zip(w.robots, s.robots, strict=True):
                w.move(body, x, y)
            t0 = _clock()
            for _ in range(repeats):
                ray_test(s.starts, s.ends)
            total += (_clock() - t0) / repeats
        return total

    def close(self) -> None:
        self.world.close()


class _Driver:
    """Steps an arena through rows of actions, resetting (run k: seed + k) when a run ends."""

    def __init__(self, arena: ForagingArena, seed: int) -> None:
        self.arena = arena
        self.seed = seed
        self.run = 0
        self.reset_seconds = 0.0
        self.resets = 0
        self._reset()

    def _reset(self) -> None:
        t0 = _clock()
        self.arena.reset(self.seed + self.run)
        self.reset_seconds += _clock() - t0
        self.resets += 1

    def drive(self, rows: list[list[int]], record_every: int = 0) -> tuple[int, list[_Sample]]:
        """Step through `rows`; returns (robot-steps, samples of every k-th iteration)."""
        arena = self.arena
        n = arena.n_robots
        robot_steps = 0
        samples = []
        for k, row in enumerate(rows):
            done = arena.done
            acts = [None if done[i] else row[i] for i in range(n)]
            result = arena.step(acts)
            acted = [i for i in range(n) if not done[i]]
            robot_steps += len(acted)
            if record_every and k % record_every == 0:
                samples.append(_sample(arena, acted))
            if result.finished or result.truncated:
                self.run += 1
                self._reset()
        return robot_steps, samples


def floor_us_per_robot_step(robot_types: Sequence[str] = ROBOT_TYPES,
                            config: ArenaConfig | None = None, iterations: int = 5000,
                            seed: int = 0, body_shape: str | None = None) -> float:
    """The floor alone: microseconds of CPU per robot-step of the bare scene's ray batches.

    The arena runs `iterations` seeded random iterations (untimed) and every 5th is replayed
    in the bare scene.
    """
    config = config or ArenaConfig()
    actions = np.random.default_rng(seed).integers(
        0, ForagingArena.n_actions, size=(iterations, len(robot_types))).tolist()
    with ForagingArena(list(robot_types), config) as arena:
        _, samples = _Driver(arena, seed).drive(actions, record_every=5)
    floor = _Floor(config, len(robot_types), body_shape or config.body_shape)
    try:
        seconds = floor.seconds(samples)
    finally:
        floor.close()
    return 1e6 * seconds / sum(s.robot_steps for s in samples)


def measure(robot_types: Sequence[str], config: ArenaConfig, iterations: int, seed: int,
            chunks: int = 20) -> dict[str, float]:
    """The arena and its floors, chunk by chunk; see the module docstring for the names."""
    actions = np.random.default_rng(seed).integers(
        0, ForagingArena.n_actions, size=(iterations, len(robot_types))).tolist()
    size = max(1, -(-iterations // chunks))
    parts = [actions[k:k + size] for k in range(0, iterations, size)]
    every = 5
    out: dict[str, float] = {}
    with ForagingArena(list(robot_types), config) as timed, \
            ForagingArena(list(robot_types), config) as recorder:
        floors = {'floor': _Floor(config, len(robot_types), config.body_shape),
                  'floor_spheres': _Floor(config, len(robot_types), 'sphere')}
        try:
            _Driver(timed, seed + 10**6).drive(actions[:min(2000, iterations)])  # warm up
            driver, replay = _Driver(timed, seed), _Driver(recorder, seed)
            arena_s = wall_s = 0.0
            steps = 0
            floor_s = dict.fromkeys(floors, 0.0)
            floor_steps = 0
            ratios: dict[str, list[float]] = {name: [] for name in floors}
            for part in parts:
                reset0 = driver.reset_seconds
                w0 = time.perf_counter()
                t0 = _clock()
                part_steps, _ = driver.drive(part)
                part_s = _clock() - t0 - (driver.reset_seconds - reset0)
                wall_s += time.perf_counter() - w0
                _, samples = replay.drive(part, record_every=every)
                sample_steps = sum(s.robot_steps for s in samples)
                arena_s += part_s
                steps += part_steps
                floor_steps += sample_steps
                for name, floor in floors.items():
                    seconds = floor.seconds(samples)
                    floor_s[name] += seconds
                    ratios[name].append((part_s / part_steps) / (seconds / sample_steps))
        finally:
            for floor in floors.values():
                floor.close()
    out['iterations'] = iterations
    out['runs'] = driver.resets
    out['robot_steps'] = steps
    out['us_per_robot_step'] = 1e6 * arena_s / steps
    out['floor.us_per_robot_step'] = 1e6 * floor_s['floor'] / floor_steps
    out['ratio_to_floor'] = statistics.median(ratios['floor'])
    out['ratio_to_floor_low'] = min(ratios['floor'])
    out['ratio_to_floor_high'] = max(ratios['floor'])
    out['floor_spheres.us_per_robot_step'] = 1e6 * floor_s['floor_spheres'] / floor_steps
    out['ratio_to_sphere_floor'] = statistics.median(ratios['floor_spheres'])
    out['wall_robot_steps_per_s'] = steps / wall_s
    out['ms_per_reset'] = 1e3 * driver.reset_seconds / driver.resets
    return out


def _timed(table: dict[str, list[float]], name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
    entry = table.setdefault(name, [0.0, 0])

    def wrapper(*args: Any) -> Any:
        t0 = _clock()
        out = fn(*args)
        entry[0] += _clock() - t0
        entry[1] += 1
        return out

    return wrapper


def shares(robot_types: Sequence[str], config: ArenaConfig, iterations: int,
           seed: int) -> tuple[dict[str, list[float]], float, float]:
    """Per pybullet call [CPU seconds, calls], all steps' CPU, and the share of rays cast.

    Over `iterations` steps; the rays not cast are those whose hits the arena reused.
    """
    actions = np.random.default_rng(seed).integers(
        0, ForagingArena.n_actions, size=(iterations, len(robot_types))).tolist()
    table: dict[str, list[float]] = {}
    with ForagingArena(list(robot_types), config) as arena:
        driver = _Driver(arena, seed)
        ph = arena._physics  # noqa: SLF001 - the benchmark instruments the pybullet seam
        cast = _timed(table, 'rayTestBatch', ph.cast)
        rays = [0]

        def counted(starts: Any, ends: Any) -> Any:
            rays[0] += len(starts)
            return cast(starts, ends)

        # The benchmark times the seam's calls by wrapping its methods on this instance.
        ph.cast = counted  # type: ignore[method-assign]
        ph.cast_ignoring_item = _timed(  # type: ignore[method-assign]
            table, 'rayTestBatch_own_item_recast', ph.cast_ignoring_item)
        ph.move = _timed(table, 'resetBasePositionAndOrientation',  # type: ignore[method-assign]
                         ph.move)
        reset = driver._reset

        def steps_only() -> None:  # the calls a reset makes are not the steps'
            saved = {name: list(entry) for name, entry in table.items()}
            saved_rays = rays[0]
            reset()
            rays[0] = saved_rays
            for name, entry in table.items():
                entry[:] = saved.get(name, [0.0, 0])

        driver._reset = steps_only  # type: ignore[method-assign]
        reset0 = driver.reset_seconds
        t0 = _clock()
        robot_steps, _ = driver.drive(actions)
        total = _clock() - t0 - (driver.reset_seconds - reset0)
    return table, total, rays[0] / (robot_steps * config.ray_count)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the arena benchmark and print `name: value` lines."""
    parser = argparse.ArgumentParser(prog='preference-advice bench world',
                                     description='Benchmark the foraging arena against '
                                                 'the floor of its pybullet ray batches.')
    parser.add_argument('--iterations', type=int, default=50_000,
                        help='arena iterations (default 50000)')
    parser.add_argument('--robots', nargs='+', default=list(ROBOT_TYPES), choices=ROBOT_TYPES,
                        help='robot types (default: one of each)')
    parser.add_argument('--seed', type=int, default=0, help='seed of layouts and actions')
    parser.add_argument('--chunks', type=int, default=20,
                        help='alternations of arena and floor timing (default 20)')
    args = parser.parse_args(None if argv is None else list(argv))
    if args.iterations < 1:
        parser.error('--iterations must be >= 1')
    if args.seed < 0:
        parser.error('--seed must be >= 0')
    if args.chunks < 1:
        parser.error('--chunks must be >= 1')
    config = ArenaConfig.from_yaml()
    m = measure(args.robots, config, args.iterations, args.seed, args.chunks)
    table, total, cast_share = shares(args.robots, config, min(args.iterations, 20_000), args.seed)
    iterations = min(args.iterations, 20_000)
    print(f'robots: {" ".join(args.robots)}')
    print(f'body_shape: {config.body_shape}')
    print(f'iterations: {m["iterations"]}')
    print(f'runs: {m["runs"]}')
    print(f'floor.us_per_robot_step: {m["floor.us_per_robot_step"]:.2f}')
    print(f'us_per_robot_step: {m["us_per_robot_step"]:.2f}')
    print(f'ratio_to_floor: {m["ratio_to_floor"]:.3f}')
    low, high = m['ratio_to_floor_low'], m['ratio_to_floor_high']
    print(f'ratio_to_floor_chunks: {low:.3f}..{high:.3f}')
    print(f'floor_spheres.us_per_robot_step: {m["floor_spheres.us_per_robot_step"]:.2f}')
    print(f'ratio_to_sphere_floor: {m["ratio_to_sphere_floor"]:.3f}')
    print(f'robot_steps_per_s: {1e6 / m["us_per_robot_step"]:.0f}')
    per_iteration = m['us_per_robot_step'] * m['robot_steps'] / m['iterations']
    print(f'arena_steps_per_s: {1e6 / per_iteration:.0f}')
    print(f'wall_robot_steps_per_s: {m["wall_robot_steps_per_s"]:.0f}')
    print(f'ms_per_reset: {m["ms_per_reset"]:.3f}')
    pybullet_total = 0.0
    for name, (seconds, calls) in sorted(table.items()):
        pybullet_total += seconds
        print(f'{name}_calls_per_arena_step: {calls / iterations:.3f}')
        print(f'{name}_us_per_call: {1e6 * seconds / max(calls, 1):.2f}')
        print(f'{name}_share: {seconds / total:.3f}')
    print(f'pybullet_share: {pybullet_total / total:.3f}')
    print(f'rays_cast_share: {cast_share:.3f}')
    print(f'python_share: {1.0 - pybullet_total / total:.3f}')
    print('note: times are CPU seconds of this process; the ratios hold under other load, '
          'absolute times do not. Shares come from a second, instrumented pass (timer '
          'overhead counts as pybullet); "python" is everything else, the kernels included')
    return 0


if __name__ == '__main__':
    import sys

    sys.exit(main())

