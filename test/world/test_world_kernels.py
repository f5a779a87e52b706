"""The compiled arena kernels are the Python rules, bit for bit."""

import json
import math
import os
import subprocess
import sys

import numpy as np

from preference_advice_ros.world import kernels

_TRAJECTORY = """
import json, sys
import numpy as np
from preference_advice_ros.world.arena import ROBOT_TYPES, ForagingArena
from preference_advice_ros.world.config import ArenaConfig
out = []
for options in ({}, {'done_robots_act': True, 'carried_item_angle': 'world_x',
                     'rays_detect_robots': False, 'rays_behind_terrain': 'blank',
                     'wall_range': 'clipped_end', 'rays_in_terrain': 'terrain'}):
    with ForagingArena(list(ROBOT_TYPES), ArenaConfig(**options)) as arena:
        rng = np.random.default_rng(3)
        for seed in (11, 12):
            out.append(arena.reset(seed))
            for _ in range(700):
                done = arena.done
                p = [0.5, 0.2, 0.2, 0.1]
                r = arena.step([None if d else int(rng.choice(4, p=p)) for d in done])
                snap = arena.snapshot()
                out.append([r.states, [x.hex() for x in r.rewards], r.done, r.returned,
                            [[v.hex() for v in pose] for pose in snap.robots],
                            [[v.hex() for v in item] for item in snap.items]])
                if r.finished or r.truncated:
                    break
            m = arena.metrics()
            out.append([m.iterations, list(m.effort), [x.hex() for x in m.reward]])
json.dump(out, sys.stdout)
"""


def _run(disable_jit):
    env = dict(os.environ, NUMBA_DISABLE_JIT='1' if disable_jit else '0')
    done = subprocess.run([sys.executable, '-c', _TRAJECTORY], env=env, capture_output=True,
                          text=True, timeout=600, check=True)
    return json.loads(done.stdout)


def test_compiled_kernels_equal_the_interpreted_ones():
    """The same kernels run as plain Python (numba disabled) give the same bits."""
    compiled = _run(False)
    assert len(compiled) > 1000
    assert _run(True) == compiled


def test_hypot_is_cpythons_bit_for_bit():
    rng = np.random.default_rng(0)
    values = np.concatenate([
        rng.uniform(-10.0, 10.0, 200_000),  # arena coordinates and their differences
        rng.uniform(-1e-6, 1e-6, 20_000),
        np.round(rng.uniform(-10.0, 10.0, 20_000), 1),  # grid points
        rng.standard_normal(20_000) * 10.0 ** rng.integers(-300, 300, 20_000),
        [0.0, -0.0, 5e-324, -5e-324, 1e-310, 1.7976931348623157e308],
    ])
    ys = rng.permutation(values)
    for x, y in zip(values.tolist(), ys.tolist(), strict=True):
        assert kernels.hypot(x, y) == math.hypot(x, y), (x, y)
    assert math.isnan(kernels.hypot(math.nan, 1.0))
    assert kernels.hypot(math.inf, math.nan) == math.inf
