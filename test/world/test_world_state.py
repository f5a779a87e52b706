import itertools
import math
import subprocess
import sys

import pytest

from preference_advice_ros.world import state
from preference_advice_ros.world.state import (
    N_STATES,
    PAPER_SPACE,
    RIGID,
    TERRAIN,
    StateSpace,
    angle_sector,
    decode,
    distance_bin,
    encode,
)


def test_size_is_the_papers():
    assert N_STATES == 625_000 == 5**4 * (5 * 2) ** 3


def test_encoding_enumerates_every_state_once_in_order():
    # Encoding every tuple of bins in lexicographic order gives 0, 1, 2, ...: a bijection.
    ray = [(b, t) for b in range(5) for t in range(2)]
    expected = 0
    for td, ta, gd, ga in itertools.product(range(5), repeat=4):
        for r0, r1, r2 in itertools.product(ray, repeat=3):
            assert encode(td, ta, gd, ga, (r0, r1, r2)) == expected
            expected += 1
    assert expected == N_STATES


@pytest.mark.parametrize('code', [0, 1, 9, 10, 999, 1000, 312_345, N_STATES - 1])
def test_decode_inverts_encode(code):
    s = decode(code)
    assert encode(s.item_distance, s.item_angle, s.goal_distance, s.goal_angle, s.rays) == code
    assert all(0 <= b < 5 and t in (RIGID, TERRAIN) for b, t in s.rays)


def test_decode_round_trips_a_sample():
    for code in range(0, N_STATES, 997):
        s = decode(code)
        assert encode(*s[:4], s.rays) == code


@pytest.mark.parametrize('code', [-1, N_STATES, 1.0, True, '3'])
def test_decode_rejects_bad_codes(code):
    with pytest.raises(ValueError, match='state'):
        decode(code)


@pytest.mark.parametrize('args, word', [
    ((5, 0, 0, 0, ((0, 0),) * 3), 'item_distance'),
    ((0, -1, 0, 0, ((0, 0),) * 3), 'item_angle'),
    ((0, 0, 0, 0, ((0, 0),) * 2), 'rays'),
    ((0, 0, 0, 0, ((5, 0),) * 3), 'ray 0'),
    ((0, 0, 0, 0, ((0, 0), (0, 2), (0, 0))), 'ray 1'),
])
def test_encode_rejects_bad_bins(args, word):
    with pytest.raises(ValueError, match=word):
        encode(*args)


def test_other_space_sizes():
    space = StateSpace(distance_bins=3, angle_sectors=4, ray_count=1)
    assert space.size == (3 * 4) ** 2 * 6
    assert [space.encode(*space.decode(c)[:4], space.decode(c).rays)
            for c in range(space.size)] == list(range(space.size))
    assert PAPER_SPACE.size == N_STATES


def test_distance_bins():
    assert [distance_bin(d) for d in (0.0, 0.39, 0.4, 0.79, 1.2, 1.99, 2.0, 7.0)] == [
        0, 0, 1, 1, 3, 4, 4, 4]


def test_angle_sectors_centred_ahead():
    w = 2 * math.pi / 5
    assert angle_sector(0.0) == 0
    assert angle_sector(0.49 * w) == 0 and angle_sector(-0.49 * w) == 0
    assert angle_sector(0.51 * w) == 1 and angle_sector(-0.51 * w) == 4
    assert angle_sector(math.pi / 2) == 1
    assert angle_sector(math.pi - 0.01) == 2 and angle_sector(math.pi + 0.01) == 3
    assert angle_sector(-math.pi / 2) == 4


def test_state_module_needs_no_pybullet():
    code = ('import sys; sys.modules["pybullet"] = None; sys.modules["numpy"] = None\n'
            'import preference_advice_ros.world.state as s\n'
            'assert s.N_STATES == 625000 and s.decode(s.encode(1, 2, 3, 4, '
            '((0, 1), (2, 0), (4, 1)))).goal_angle == 4\n'
            'assert "pybullet" not in [m for m in sys.modules if sys.modules[m] is not None]\n'
            'print("ok")')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == 'ok'
    assert state.__doc__
