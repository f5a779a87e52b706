"""The arena's per-iteration work compiled with numba: move rules, rewards, rays, state codes.

`ForagingArena` (arena.py) keeps a run's state in a few small arrays and calls two kernels per
iteration: `step` applies every robot's action in robot order (section 4's rules, Table 1's
rewards) and writes the rays to cast; after pybullet has cast them (physics.py), `sense` turns
the hits into each robot's discrete state (state.py's encoding). Everything else, checking
inputs, moving pybullet bodies, building results, stays in Python.

Bit for bit the same as the plain Python rules they replace: the same operations in the same
order on IEEE doubles (numba compiles without fast-math, so nothing is fused or reordered).
Two functions need care:

- `math.hypot` of CPython (since 3.10) is not the C library's `hypot`: it is CPython's own
  `vector_norm`, correctly rounded in nearly all cases. `hypot` below is that algorithm,
  CPython 3.11's, line by line; test_world_kernels.py checks it against `math.hypot`.
- `%` on floats follows Python (the sign of the divisor) in numba as in CPython.

Column and index names of the arrays are the module constants below; arena.py builds the
arrays, and only the two kernels index them.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# Two buffers hold a run's state and the arena's parameters: `world` (float64) and `ints`
# (int64). arena.py keeps named views into them; the kernels take the two buffers (fewer
# arguments: numba's call overhead grows with each) and cut the same views from them.
# robots: world[S_ROBOTS_AT:] as [n, ROBOT_COLUMNS]
X, Y, HEADING, STEP, DELTA_D, REWARD_SUM = range(6)
ROBOT_COLUMNS = 6
# flags: ints[S_FLAGS_AT:] as [n, FLAG_COLUMNS]. CACHED: seen[i] holds the first hits of the
# robot's rays for the current poses (see `step`); SLOT: where its rays are in this
# iteration's batch (-1: not cast).
ASSIGN, CARRYING, RETURNED, RUGGED, EFFORT, CACHED, SLOT = range(7)
FLAG_COLUMNS = 7
MOVE_COLUMNS = 5
"""Columns of a recorded body move: body id, new x, new y, old x, old y."""
CACHE_MARGIN = 0.1
"""A moved body farther than its radius plus this (m) from every ray of a robot cannot change
that robot's first hits: Bullet's ray-disc hits are within 2.5 cm of the exact circle
(physics.py), so 10 cm is a safe bound."""
# world[G_*]: the arena's float parameters, then the ray offsets (ray_count of them)
(G_SIZE, G_ROBOT_R, G_OBSTACLE_R, G_ZONE_R, G_RETURN_R, G_TERRAIN_X, G_TERRAIN_Y,
 G_TERRAIN_R, G_TURN, G_INTERACT_R, G_RANGE, G_BINS_PER_M, G_SECTORS_PER_RAD, G_HALF_SECTOR,
 G_ZONE_X, G_ZONE_Y, G_RAY_Z, G_REWARD_RETURNED, G_REWARD_CLOSER, G_REWARD_FARTHER,
 G_REWARD_OTHERWISE, G_ITEM_R, G_OFFSETS) = range(23)
# ints[S_*]: the arena's integer parameters and where each view starts
(S_N, S_BINS, S_SECTORS, S_RAYS, S_OBSTACLES, S_ZONE_ROBOTS_BLOCK, S_DONE_ROBOTS_ACT,
 S_CARRIED_AHEAD, S_ITEM_BODY0, S_ROBOT_BODY0, S_TERRAIN_BODY, S_ITEMS_VISIBLE,
 S_ROBOTS_VISIBLE, S_RAY_RULES, S_WALLS_END, S_ROBOTS_AT, S_ITEMS_AT, S_OBSTACLES_AT,
 S_REWARDS_AT, S_FLAGS_AT, S_ACTIONS_AT, S_STATES_AT, S_COUNT) = range(23)
# ints[S_RAY_RULES]: bits of the authors' code's ray rules (config.py documents each); bodies
# below ints[S_WALLS_END] are the walls.
RAY_BLANK_BEHIND_TERRAIN = 1
RAY_WALL_CLIPPED_END = 2
RAY_IN_TERRAIN = 4


def layout(n: int, obstacle_count: int, ray_count: int) -> tuple[dict[str, int], int, int]:
    """Where each view starts in the two buffers: ({name: offset}, world size, ints size).

    world: parameters, robots [n, ROBOT_COLUMNS], items [n, 2], obstacles [k, 2], rewards [n];
    ints: parameters, flags [n, FLAG_COLUMNS], actions [n] (input: -1 = does not act),
    states [n].
    """
    at = {'robots': G_OFFSETS + ray_count}
    at['items'] = at['robots'] + n * ROBOT_COLUMNS
    at['obstacles'] = at['items'] + 2 * n
    at['rewards'] = at['obstacles'] + 2 * max(1, obstacle_count)
    world_size = at['rewards'] + n
    at['flags'] = S_COUNT
    at['actions'] = at['flags'] + n * FLAG_COLUMNS
    at['states'] = at['actions'] + n
    return at, world_size, at['states'] + n


MOVE_FORWARD, ROTATE_LEFT, ROTATE_RIGHT, INTERACT = range(4)
TWO_PI = 2.0 * math.pi
_T27 = 134217729.0  # 2**27 + 1, Veltkamp's splitter


@njit(cache=True)
def hypot(x: float, y: float) -> float:
    """`math.hypot(x, y)` of CPython 3.11 (Modules/mathmodule.c, vector_norm), bit for bit."""
    ax = abs(x)
    ay = abs(y)
    big = 0.0
    if ax > big:
        big = ax
    if ay > big:
        big = ay
    if math.isinf(big):
        return big
    if math.isnan(ax) or math.isnan(ay):
        return math.nan
    if big == 0.0:
        return big
    _, max_e = math.frexp(big)
    if max_e < -1023:  # a subnormal largest component: CPython divides by it instead
        csum = 1.0
        frac1 = 0.0
        for v in (ax, ay):
            t = v / big
            t = t * t
            old = csum
            csum += t
            frac1 += (old - csum) + t
        return big * math.sqrt(csum - 1.0 + frac1)
    scale = math.ldexp(1.0, -max_e)
    csum = 1.0
    frac1 = 0.0
    frac2 = 0.0
    frac3 = 0.0
    for v in (ax, ay):
        t = v * scale  # lossless scaling
        s = t * _T27
        hi = s - (s - t)
        lo = t - hi
        t = hi * hi
        old = csum
        csum += t
        frac1 += (old - csum) + t
        t = 2.0 * hi * lo
        old = csum
        csum += t
        frac2 += (old - csum) + t
        frac3 += lo * lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2 + frac3))
    s = h * _T27
    hi = s - (s - h)
    lo = h - hi
    t = -hi * hi
    old = csum
    csum += t
    frac1 += (old - csum) + t
    t = -2.0 * hi * lo
    old = csum
    csum += t
    frac2 += (old - csum) + t
    t = -lo * lo
    old = csum
    csum += t
    frac3 += (old - csum) + t
    t = csum - 1.0 + (frac1 + frac2 + frac3)
    return (h + t / (2.0 * h)) / scale


@njit(cache=True)
def _views(world: np.ndarray, ints: np.ndarray) -> tuple[np.ndarray, ...]:
    """(robots, items, obstacles, rewards, flags, actions, states) cut from the buffers."""
    n = ints[S_N]
    at = ints[S_ROBOTS_AT]
    robots = world[at:at + n * ROBOT_COLUMNS].reshape((n, ROBOT_COLUMNS))
    at = ints[S_ITEMS_AT]
    items = world[at:at + 2 * n].reshape((n, 2))
    at = ints[S_OBSTACLES_AT]
    obstacles = world[at:ints[S_REWARDS_AT]].reshape((-1, 2))
    at = ints[S_REWARDS_AT]
    rewards = world[at:at + n]
    at = ints[S_FLAGS_AT]
    flags = ints[at:at + n * FLAG_COLUMNS].reshape((n, FLAG_COLUMNS))
    at = ints[S_ACTIONS_AT]
    actions = ints[at:at + n]
    at = ints[S_STATES_AT]
    states = ints[at:at + n]
    return robots, items, obstacles, rewards, flags, actions, states


@njit(cache=True)
def _blocked(i: int, nx: float, ny: float, robots: np.ndarray, flags: np.ndarray,
             obstacles: np.ndarray, world: np.ndarray, ints: np.ndarray) -> bool:
    """Whether robot i's disc at (nx, ny) would overlap something that stops it."""
    r = world[G_ROBOT_R]
    size = world[G_SIZE]
    if nx < r or ny < r or nx > size - r or ny > size - r:
        return True
    reach = world[G_OBSTACLE_R] + r
    for k in range(ints[S_OBSTACLES]):
        if hypot(nx - obstacles[k, 0], ny - obstacles[k, 1]) < reach:
            return True
    if flags[i, RUGGED] == 0 and hypot(nx - world[G_TERRAIN_X], ny - world[G_TERRAIN_Y]
                                       ) < world[G_TERRAIN_R] + r:
        return True
    zx = world[G_ZONE_X]
    zy = world[G_ZONE_Y]
    for j in range(robots.shape[0]):
        if j != i and hypot(nx - robots[j, X], ny - robots[j, Y]) < 2.0 * r and (
                ints[S_ZONE_ROBOTS_BLOCK] != 0
                or hypot(robots[j, X] - zx, robots[j, Y] - zy) > world[G_ZONE_R]):
            return True
    return False


@njit(cache=True)
def rays_of_actors(world: np.ndarray, ints: np.ndarray, rays: np.ndarray) -> int:
    """Write the rays to cast: every acting robot's (action >= 0) without cached hits.

    In robot order; each robot's SLOT flag says where its rays start (-1: none cast).

    Returns:
        The number of rays written: rays[0, :count] are the starts, rays[1, :count] the ends.
    """
    robots, _, _, _, flags, actions, _ = _views(world, ints)
    reach = world[G_RANGE]
    z = world[G_RAY_Z]
    count = 0
    for i in range(robots.shape[0]):
        if actions[i] < 0:
            flags[i, CACHED] = 0  # a robot that does not act does not follow the moves
            flags[i, SLOT] = -1
            continue
        if flags[i, CACHED] != 0:
            flags[i, SLOT] = -1
            continue
        flags[i, SLOT] = count
        x = robots[i, X]
        y = robots[i, Y]
        h = robots[i, HEADING]
        for k in range(ints[S_RAYS]):
            angle = h + world[G_OFFSETS + k]
            rays[0, count, 0] = x
            rays[0, count, 1] = y
            rays[0, count, 2] = z
            rays[1, count, 0] = x + reach * math.cos(angle)
            rays[1, count, 1] = y + reach * math.sin(angle)
            rays[1, count, 2] = z
            count += 1
    return count


@njit(cache=True)
def _near_segment(px: float, py: float, x0: float, y0: float, dx: float, dy: float,
                  reach: float) -> bool:
    """Whether (px, py) is within `reach` of the segment from (x0, y0) along (dx, dy)."""
    length2 = dx * dx + dy * dy
    t = ((px - x0) * dx + (py - y0) * dy) / length2 if length2 > 0.0 else 0.0
    if t < 0.0:
        t = 0.0
    elif t > 1.0:
        t = 1.0
    ex = x0 + t * dx - px
    ey = y0 + t * dy - py
    return ex * ex + ey * ey < reach * reach


@njit(cache=True)
def _forget_moved(world: np.ndarray, ints: np.ndarray, moves: np.ndarray, n_moves: int,
                  robots: np.ndarray, flags: np.ndarray) -> None:
    """Drop the cached hits of every robot that a recorded move comes near (before or after).

    Bullet's first hit along a ray is a function of the poses of the bodies near the ray
    only (each ray-body test is independent of the others and of the world's history), so a
    robot that did not move keeps its hits while nothing moves near its rays.
    """
    reach = world[G_RANGE]
    item0 = ints[S_ITEM_BODY0]
    n = robots.shape[0]
    for i in range(n):
        if flags[i, CACHED] == 0:
            continue
        x = robots[i, X]
        y = robots[i, Y]
        h = robots[i, HEADING]
        near = False
        for m in range(n_moves):
            body = int(moves[m, 0])
            radius = world[G_ITEM_R] if item0 <= body < item0 + n else world[G_ROBOT_R]
            limit = radius + CACHE_MARGIN
            for k in range(ints[S_RAYS]):
                angle = h + world[G_OFFSETS + k]
                dx = reach * math.cos(angle)
                dy = reach * math.sin(angle)
                if _near_segment(moves[m, 1], moves[m, 2], x, y, dx, dy, limit) or (
                        _near_segment(moves[m, 3], moves[m, 4], x, y, dx, dy, limit)):
                    near = True
                    break
            if near:
                break
        if near:
            flags[i, CACHED] = 0


@njit(cache=True, inline='always')
def _record_move(moves: np.ndarray, count: int, body: int, x: float, y: float,
                 old_x: float, old_y: float) -> int:
    """Append (body, x, y, old x, old y) to the pybullet moves to make; returns the count."""
    moves[count, 0] = body
    moves[count, 1] = x
    moves[count, 2] = y
    moves[count, 3] = old_x
    moves[count, 4] = old_y
    return count + 1


@njit(cache=True)
def step(world: np.ndarray, ints: np.ndarray, rays: np.ndarray,
         moves: np.ndarray) -> tuple[int, int, int]:
    """Apply every robot's action in robot order 0, 1, ... and write the rays to cast.

    A robot with action -1 does not act (reward 0.0). A robot whose item was returned acts
    only with S_DONE_ROBOTS_ACT: it moves and turns like any other, interact does nothing,
    every action earns the 'otherwise' reward and none counts as effort.

    A robot that moves or turns, or that a moved body comes near (`_forget_moved`), loses its
    cached hits; only the robots without cached hits get rays to cast.

    Returns:
        (rays written, pybullet body moves written to `moves` as rows (body id, x, y, old x,
        old y), robots whose item was returned by this iteration).
    """
    robots, items, obstacles, rewards, flags, actions, _ = _views(world, ints)
    turn = world[G_TURN]
    zx = world[G_ZONE_X]
    zy = world[G_ZONE_Y]
    return_r = world[G_RETURN_R]
    r_otherwise = world[G_REWARD_OTHERWISE]
    move_robots = ints[S_ROBOTS_VISIBLE] != 0
    move_items = ints[S_ITEMS_VISIBLE] != 0
    n_moves = 0
    returned_now = 0
    for i in range(robots.shape[0]):
        a = actions[i]
        if a < 0:
            rewards[i] = 0.0
            continue
        reward = r_otherwise
        was_carrying = flags[i, CARRYING] != 0
        has_item = flags[i, RETURNED] == 0
        if a == MOVE_FORWARD:
            x = robots[i, X]
            y = robots[i, Y]
            h = robots[i, HEADING]
            step_len = robots[i, STEP]
            nx = x + step_len * math.cos(h)
            ny = y + step_len * math.sin(h)
            if not _blocked(i, nx, ny, robots, flags, obstacles, world, ints):
                robots[i, X] = nx
                robots[i, Y] = ny
                flags[i, CACHED] = 0
                if move_robots:
                    n_moves = _record_move(moves, n_moves, ints[S_ROBOT_BODY0] + i, nx, ny, x,
                                           y)
                k = flags[i, ASSIGN]
                rewarded = not has_item  # a robot without an item earns 'otherwise'
                gain = 0.0
                if was_carrying:
                    if move_items:
                        n_moves = _record_move(moves, n_moves, ints[S_ITEM_BODY0] + k, nx, ny,
                                               items[k, 0], items[k, 1])
                    items[k, 0] = nx
                    items[k, 1] = ny
                    d1 = hypot(nx - zx, ny - zy)
                    gain = hypot(x - zx, y - zy) - d1
                    if d1 <= return_r:
                        rewarded = True
                        reward = world[G_REWARD_RETURNED]
                        flags[i, CARRYING] = 0
                        flags[i, RETURNED] = 1
                        returned_now += 1
                elif has_item:
                    ix = items[k, 0]
                    iy = items[k, 1]
                    gain = hypot(x - ix, y - iy) - hypot(nx - ix, ny - iy)
                if not rewarded:  # Table 1's order: returned, then movement
                    delta_d = robots[i, DELTA_D]
                    if gain >= delta_d:
                        reward = world[G_REWARD_CLOSER]
                    elif gain <= -delta_d:
                        reward = world[G_REWARD_FARTHER]
        elif a == ROTATE_LEFT:
            robots[i, HEADING] = (robots[i, HEADING] + turn) % TWO_PI
            flags[i, CACHED] = 0
        elif a == ROTATE_RIGHT:
            robots[i, HEADING] = (robots[i, HEADING] - turn) % TWO_PI
            flags[i, CACHED] = 0
        elif not was_carrying and has_item:  # interact
            k = flags[i, ASSIGN]
            x = robots[i, X]
            y = robots[i, Y]
            if hypot(items[k, 0] - x, items[k, 1] - y) <= world[G_INTERACT_R]:
                flags[i, CARRYING] = 1
                if move_items:
                    n_moves = _record_move(moves, n_moves, ints[S_ITEM_BODY0] + k, x, y,
                                           items[k, 0], items[k, 1])
                items[k, 0] = x
                items[k, 1] = y
                if hypot(x - zx, y - zy) <= return_r:
                    reward = world[G_REWARD_RETURNED]
                    flags[i, CARRYING] = 0
                    flags[i, RETURNED] = 1
                    returned_now += 1
        rewards[i] = reward
        if has_item:
            flags[i, EFFORT] += 1
        robots[i, REWARD_SUM] += reward
    _forget_moved(world, ints, moves, n_moves, robots, flags)
    return rays_of_actors(world, ints, rays), n_moves, returned_now


@njit(cache=True)
def _distance_bin(distance: float, world: np.ndarray, last: int) -> int:
    d = distance * world[G_BINS_PER_M]
    return int(d) if d < last else last


@njit(cache=True)
def _sector(dx: float, dy: float, h: float, world: np.ndarray, last: int) -> int:
    sector = int(((math.atan2(dy, dx) - h + world[G_HALF_SECTOR]) % TWO_PI)
                 * world[G_SECTORS_PER_RAD])
    return sector if sector < last else last


@njit(cache=True)
def _rcisl_rays(code: int, i: int, x: float, y: float, h: float, seen: np.ndarray,
                world: np.ndarray, ints: np.ndarray, rules: int) -> int:
    """`code` with robot i's rays appended under the authors' ray rules (`rules`' bits).

    core/IndividualLearning.m getStateVector (RCISL): a robot whose centre is within the
    terrain reads (bin 0, terrain) on every ray (RAY_IN_TERRAIN); outside it, a ray pointing
    away from the terrain's centre (negative dot product) is skipped by a `continue` that also
    skips writing its state, which keeps its initial (bin 0, rigid), whatever the ray hits
    (RAY_BLANK_BEHIND_TERRAIN); a ray that hits no body but a wall reads the distance to its
    end point clipped to the arena, not to the wall (RAY_WALL_CLIPPED_END).
    """
    d_bins = ints[S_BINS]
    last = d_bins - 1
    radix = d_bins * 2
    terrain = ints[S_TERRAIN_BODY]
    walls_end = ints[S_WALLS_END]
    reach = world[G_RANGE]
    size = world[G_SIZE]
    rox = world[G_TERRAIN_X] - x
    roy = world[G_TERRAIN_Y] - y
    inside = (rules & RAY_IN_TERRAIN) != 0 and hypot(rox, roy) <= world[G_TERRAIN_R]
    for k in range(ints[S_RAYS]):
        if inside:
            code = code * radix + 1
            continue
        angle = h + world[G_OFFSETS + k]
        ux = math.cos(angle)
        uy = math.sin(angle)
        if (rules & RAY_BLANK_BEHIND_TERRAIN) != 0 and rox * ux + roy * uy < 0.0:
            code = code * radix
            continue
        body = seen[i, k, 0]
        if (rules & RAY_WALL_CLIPPED_END) != 0 and body < walls_end:  # a wall or nothing
            ex = min(size, max(0.0, x + reach * ux))
            ey = min(size, max(0.0, y + reach * uy))
            b = int(hypot(ex - x, ey - y) * world[G_BINS_PER_M])
            code = code * radix + (b if b < last else last) * 2
        elif body < 0.0:
            code = code * radix + last * 2
        else:
            b = int(seen[i, k, 1] * d_bins)
            code = code * radix + (b if b < last else last) * 2 + (1 if body == terrain else 0)
    return code


@njit(cache=True)
def sense(hits: np.ndarray, world: np.ndarray, ints: np.ndarray, seen: np.ndarray) -> int:
    """Encode the state of every robot with an action from its rays' first hits.

    Args:
        hits: The first hits of the rays `step` wrote, in order: [2 * rays], the body ids
            (-1 for none) then the hit fractions.
        world: The float buffer (robots, items read).
        ints: The integer buffer (flags, actions read; states and the CACHED flags written).
        seen: [n, ray_count, 2] each robot's last (body id, fraction) per ray: the cache of
            the robots whose rays were not cast, read; written for the others.

    Returns:
        A bit mask of the robots whose rays first hit their own item: their rays must be cast
        again without it (`cast_ignoring_item`, into the same rows of `hits`) and `sense`
        called again with those hits. Their states are left as they were.
    """
    robots, items, _, _, flags, actions, states = _views(world, ints)
    d_bins = ints[S_BINS]
    sectors = ints[S_SECTORS]
    n_rays = ints[S_RAYS]
    last = d_bins - 1
    last_sector = sectors - 1
    radix = d_bins * 2
    zx = world[G_ZONE_X]
    zy = world[G_ZONE_Y]
    terrain = ints[S_TERRAIN_BODY]
    look_through = ints[S_ITEMS_VISIBLE] != 0
    rules = ints[S_RAY_RULES]
    fractions = hits.shape[0] // 2
    recast = 0
    for i in range(robots.shape[0]):
        if actions[i] < 0:
            continue
        first = flags[i, SLOT]
        if first >= 0:
            if look_through:
                own = ints[S_ITEM_BODY0] + flags[i, ASSIGN]
                mine = False
                for k in range(n_rays):
                    if hits[first + k] == own:
                        mine = True
                if mine:
                    recast |= 1 << i
                    continue
            for k in range(n_rays):
                seen[i, k, 0] = hits[first + k]
                seen[i, k, 1] = hits[fractions + first + k]
            flags[i, CACHED] = 1
        x = robots[i, X]
        y = robots[i, Y]
        h = robots[i, HEADING]
        gdx = zx - x
        gdy = zy - y
        goal_bin = _distance_bin(hypot(gdx, gdy), world, last)
        goal_sector = _sector(gdx, gdy, h, world, last_sector)
        if flags[i, RETURNED] != 0 and ints[S_DONE_ROBOTS_ACT] != 0:
            code = goal_bin * sectors + goal_sector  # without an item it senses the goal
        elif flags[i, CARRYING] != 0 and ints[S_CARRIED_AHEAD] != 0:
            code = 0
        else:
            k = flags[i, ASSIGN]
            dx = items[k, 0] - x
            dy = items[k, 1] - y
            code = _distance_bin(hypot(dx, dy), world, last) * sectors + _sector(
                dx, dy, h, world, last_sector)
        code = (code * d_bins + goal_bin) * sectors + goal_sector
        if rules != 0:
            states[i] = _rcisl_rays(code, i, x, y, h, seen, world, ints, rules)
            continue
        for k in range(n_rays):
            body = seen[i, k, 0]
            if body < 0.0:
                code = code * radix + last * 2
            else:
                b = int(seen[i, k, 1] * d_bins)
                code = code * radix + (b if b < last else last) * 2 + (
                    1 if body == terrain else 0)
        states[i] = code
    return recast
