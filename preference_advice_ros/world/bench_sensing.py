"""`preference-advice bench sensing`: pybullet's rays against the exact caster's, both ways.

Two arenas of the same team and configuration, one with `sensing: pybullet` and one with
`sensing: exact`, step through the same seeded random actions in lockstep (the actions do not
depend on what the robots sense, so both arenas hold the same poses at every iteration), with
the ray cache off so that every acting robot casts its rays at every iteration. Printed as
`name: value` lines:

* `rays` compared and `disagreeing_share`: the share of rays whose reading, its distance bin
  and hit kind (wall, obstacle, terrain, item, robot or nothing), differs between the two;
  `median_distance_difference_m` and `max_distance_difference_m` over the rays both see
  hitting the same round body; the share of robot-steps whose state differs;
* `pybullet.us_per_ray` and `exact.us_per_ray`: CPU microseconds per ray of each caster's
  `cast` on the same recorded batches (one per iteration, the arena's batches), timed
  alternately chunk by chunk in this run, and `pybullet_over_exact`, their ratio;
  `exact_kernel.us_per_ray` and `pybullet_over_exact_kernel`: the exact caster's compiled
  function over every batch in one call, what a compiled loop over a whole run would pay.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
import typing
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

from preference_advice_ros.world import kernels as _k
from preference_advice_ros.world.arena import ForagingArena
from preference_advice_ros.world.bodies import N_WALLS
from preference_advice_ros.world.config import ArenaConfig
from preference_advice_ros.world.exact import ExactWorld, WorldBodies, first_hit
from preference_advice_ros.world.layout import terrain_centre
from preference_advice_ros.world.physics import PhysicsWorld
from preference_advice_ros.world.state import ROBOT_TYPES

_clock = time.process_time


@dataclass(frozen=True, slots=True)
class Lockstep:
    """The rays of a lockstep run and both arenas' readings of them, one row per ray."""

    pybullet: np.ndarray
    """[rays, 2] (body id, fraction) the pybullet arena read (after its own-item recast)."""
    exact: np.ndarray
    """[rays, 2] the same from the exact arena."""
    rays: np.ndarray
    """[rays, 4] each ray's start and end (x0, y0, x1, y1)."""
    own_item: np.ndarray
    """[rays] the body id of the casting robot's own item (never seen)."""
    scene: np.ndarray
    """[rays] the iteration each ray was cast at: its row of `centres` and `solid`."""
    centres: np.ndarray
    """[iterations, bodies, 2] every body's centre at each iteration."""
    solid: np.ndarray
    """[iterations, bodies] whether rays could hit each round body at each iteration."""
    kind: tuple[int, ...]
    """Kind of each body id (bodies.py)."""
    states_differ: int
    """Robot-steps whose state differed between the arenas."""
    robot_steps: int
    """Robot-steps compared."""


def lockstep(robot_types: Sequence[str], config: ArenaConfig, iterations: int, seed: int,
             action_weights: Sequence[float] | None = None) -> Lockstep:
    """Step a pybullet and an exact arena with the same random actions; every ray is cast.

    Args:
        robot_types: The team.
        config: Its arena configuration (`sensing` is set to each caster in turn).
        iterations: Iterations to step (runs restart, seed + k, when one ends).
        seed: Seed of the layouts and of the actions.
        action_weights: The probability of each action (default: uniform).
    """
    n = len(robot_types)
    arenas = [ForagingArena(list(robot_types), dataclasses.replace(config, sensing=sensing))
              for sensing in ('pybullet', 'exact')]
    # The scene is the exact caster's arrays (sensing='exact' built an ExactWorld).
    bodies = typing.cast(ExactWorld, arenas[1]._physics)  # noqa: SLF001
    rng = np.random.default_rng(seed)
    actions = rng.choice(ForagingArena.n_actions, size=(iterations, n), p=action_weights).tolist()
    rows: list[list[np.ndarray]] = [[], [], [], [], []]
    centres, solid = [], []
    states_differ = robot_steps = 0
    run = 0
    try:
        for arena in arenas:
            arena.reset(seed)
        for it in range(iterations):
            done = arenas[0].done
            acts = [None if d else a for d, a in zip(done, actions[it], strict=True)]
            results = []
            for arena in arenas:
                arena._flags[:, _k.CACHED] = 0  # noqa: SLF001 - every acting robot casts
                results.append(arena.step(acts))
            acting = np.array([a is not None for a in acts])
            count = int(acting.sum()) * config.ray_count
            for arena, row in zip(arenas, rows, strict=False):
                row.append(arena._seen[acting].reshape(-1, 2).copy())  # noqa: SLF001
            cast = arenas[0]._rays[:, :count, :2]  # noqa: SLF001 - the rays this step cast
            rows[2].append(np.concatenate((cast[0], cast[1]), axis=1))
            own = [bodies.items[k] for k in arenas[0]._flags[acting, _k.ASSIGN].tolist()]  # noqa: SLF001
            rows[3].append(np.repeat(own, config.ray_count))
            rows[4].append(np.full(count, it))
            centres.append(bodies.centres.copy())
            solid.append(bodies.solid.copy())
            states_differ += sum(a != b for a, b, on in zip(
                results[0].states, results[1].states, acts, strict=True) if on is not None)
            robot_steps += count // config.ray_count
            if results[0].finished or results[0].truncated:
                run += 1
                for arena in arenas:
                    arena.reset(seed + run)
        kind = tuple(bodies.kind)
    finally:
        for arena in arenas:
            arena.close()
    pybullet, exact, rays, own_item, scene = (np.concatenate(row) for row in rows)
    return Lockstep(pybullet, exact, rays, own_item, scene, np.array(centres), np.array(solid),
                    kind, states_differ, robot_steps)


def readings(hits: np.ndarray, kind: Sequence[int], config: ArenaConfig) -> np.ndarray:
    """[rays, 2] (hit kind, distance bin) of (body, fraction) rows; kind -1 for no hit."""
    kinds = np.array([*kind, -1])
    body = hits[:, 0].astype(np.int64)
    bins = np.minimum((hits[:, 1] * config.distance_bins).astype(np.int64),
                      config.distance_bins - 1)
    return np.stack((kinds[body], np.where(body < 0, config.distance_bins - 1, bins)), axis=1)


def disagreeing(run: Lockstep, config: ArenaConfig) -> np.ndarray:
    """Indices of the rays whose distance bin or hit kind differs between the casters."""
    a = readings(run.pybullet, run.kind, config)
    b = readings(run.exact, run.kind, config)
    return np.nonzero(np.any(a != b, axis=1))[0]


def distance_differences(run: Lockstep, config: ArenaConfig) -> np.ndarray:
    """|distance difference| (m) of every ray both casters see hit the same round body."""
    same = (run.pybullet[:, 0] == run.exact[:, 0]) & (run.pybullet[:, 0] >= N_WALLS)
    metres: np.ndarray = np.abs(run.pybullet[same, 1] - run.exact[same, 1]) * config.sensor_range
    return metres


@njit(cache=True)
def _cast_all(rays: np.ndarray, scene: np.ndarray, centres: np.ndarray, solid: np.ndarray,
              size: float, radii: np.ndarray, own_item: np.ndarray, out: np.ndarray) -> None:
    """`first_hit` of every recorded ray in its iteration's scene, in one compiled call."""
    for k in range(rays.shape[0]):
        body, t = first_hit(rays[k, 0], rays[k, 1], rays[k, 2], rays[k, 3], size,
                            centres[scene[k]], radii, solid[scene[k]], own_item[k])
        out[k, 0] = body
        out[k, 1] = t


def timings(run: Lockstep, config: ArenaConfig, n_robots: int, chunks: int = 10,
            repeats: int = 3) -> dict[str, float]:
    """CPU seconds per ray of each caster's `cast` on the run's batches (one per iteration).

    Both casters get the same batches in the same scenes, in alternating chunks; pybullet's
    world is built as the arena builds it (collision filters, visibility, body shape).
    """
    c = config
    bodies: WorldBodies = {'size': c.size, 'obstacle_count': c.obstacle_count,
                           'obstacle_radius': 0.5 * c.obstacle_diameter,
                           'terrain_centre': terrain_centre(c),
                           'terrain_radius': 0.5 * c.terrain_diameter, 'n_items': n_robots,
                           'item_radius': 0.5 * c.item_diameter, 'n_robots': n_robots,
                           'robot_radius': 0.5 * c.robot_diameter,
                           'items_visible': c.rays_detect_items,
                           'robots_visible': c.rays_detect_robots}
    pybullet_world = PhysicsWorld(**bodies, body_shape=c.body_shape)
    exact_world = ExactWorld(**bodies)
    worlds: dict[str, PhysicsWorld | ExactWorld] = {'pybullet': pybullet_world,
                                                    'exact': exact_world}
    seconds = dict.fromkeys(worlds, 0.0)
    starts = np.zeros((run.rays.shape[0], 3))
    ends = np.zeros_like(starts)
    starts[:, :2], ends[:, :2] = run.rays[:, :2], run.rays[:, 2:]
    starts[:, 2] = ends[:, 2] = 0.1  # the ray plane of both casters' bodies
    bounds = np.searchsorted(run.scene, np.arange(run.centres.shape[0] + 1))
    iterations = run.centres.shape[0]
    size = max(1, -(-iterations // chunks))
    try:
        worlds['exact'].cast(starts[:1], ends[:1])  # compiled before timing
        for first in range(0, iterations, size):
            for name, world in worlds.items():
                for it in range(first, min(iterations, first + size)):
                    for body in range(N_WALLS, len(run.kind)):
                        if run.solid[it, body]:
                            world.move(body, *run.centres[it, body].tolist())
                        else:
                            world.park(body)
                    rows = slice(bounds[it], bounds[it + 1])
                    if rows.start == rows.stop:
                        continue
                    batch_starts, batch_ends = starts[rows], ends[rows]
                    t0 = _clock()
                    for _ in range(repeats):
                        world.cast(batch_starts, batch_ends)
                    seconds[name] += (_clock() - t0) / repeats
        out = np.zeros((run.rays.shape[0], 2))
        exact = exact_world
        args = (run.rays, run.scene, run.centres, run.solid, exact.size, exact.radii,
                run.own_item, out)
        _cast_all(*args)  # compiled before timing
        t0 = _clock()
        for _ in range(repeats):
            _cast_all(*args)
        seconds['exact_kernel'] = (_clock() - t0) / repeats
    finally:
        for world in worlds.values():
            world.close()
    return {name: value / run.rays.shape[0] for name, value in seconds.items()}


def main(argv: Sequence[str] | None = None) -> int:
    """Compare and time the two ray casters; print `name: value` lines."""
    from preference_advice_ros import profiles

    parser = argparse.ArgumentParser(prog='preference-advice bench sensing',
                                     description='Compare the exact ray caster with pybullet '
                                                 'on the same arena states, and time both.')
    parser.add_argument('--iterations', type=int, default=20_000,
                        help='lockstep iterations (default 20000)')
    parser.add_argument('--robots', nargs='+', default=list(ROBOT_TYPES), choices=ROBOT_TYPES,
                        help='robot types (default: one of each)')
    parser.add_argument('--seed', type=int, default=0, help='seed of layouts and actions')
    parser.add_argument('--chunks', type=int, default=10,
                        help='alternations of the two casters in the timing (default 10)')
    profiles.add_arguments(parser)
    args = parser.parse_args(None if argv is None else list(argv))
    if args.iterations < 1 or args.seed < 0 or args.chunks < 1:
        parser.error('--iterations and --chunks must be >= 1, --seed >= 0')
    configuration = profiles.from_arguments(args)
    config = configuration.build('arena')
    run = lockstep(args.robots, config, args.iterations, args.seed)
    differ = disagreeing(run, config)
    per_ray = timings(run, config, len(args.robots), args.chunks)
    rays = run.rays.shape[0]
    print(f'robots: {" ".join(args.robots)}')
    print(f'profile: {configuration.profile}')
    print(f'body_shape: {config.body_shape}')
    print(f'iterations: {args.iterations}')
    print(f'rays: {rays}')
    print(f'disagreeing_rays: {differ.size}')
    print(f'disagreeing_share: {differ.size / rays:.2e}')
    differences = distance_differences(run, config)
    print(f'median_distance_difference_m: {np.median(differences):.2e}')
    print(f'max_distance_difference_m: {differences.max(initial=0.0):.2e}')
    print(f'states_differ_share: {run.states_differ / max(1, run.robot_steps):.2e}')
    print(f'pybullet.us_per_ray: {1e6 * per_ray["pybullet"]:.3f}')
    print(f'exact.us_per_ray: {1e6 * per_ray["exact"]:.3f}')
    print(f'pybullet_over_exact: {per_ray["pybullet"] / per_ray["exact"]:.1f}')
    print(f'exact_kernel.us_per_ray: {1e6 * per_ray["exact_kernel"]:.4f}')
    print(f'pybullet_over_exact_kernel: {per_ray["pybullet"] / per_ray["exact_kernel"]:.1f}')
    print('note: CPU seconds of this process on the same batches, the casters alternating; '
          "the per-ray times include each cast call's Python (one call per iteration, "
          f'{rays / args.iterations:.1f} rays a call); the kernel line is one compiled call '
          'over every batch')
    return 0


if __name__ == '__main__':
    import sys

    sys.exit(main())
