"""Seeds: derived through SeedSequence, stable across processes; RandomStream resumes."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from preference_advice_ros.core.seeding import RandomStream, derive, generator


def test_derive_is_stable_across_processes_and_hash_seeds() -> None:
    code = ('from preference_advice_ros.core.seeding import derive;'
            "print(derive(42, 'exp', 1, 'condition', 'PA', 'trial', 3))")
    outputs = set()
    for hash_seed in ('0', '1', 'random'):
        env = dict(os.environ, PYTHONHASHSEED=hash_seed)
        result = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True,
                                text=True, timeout=60, check=True)
        outputs.add(int(result.stdout))
    assert outputs == {derive(42, 'exp', 1, 'condition', 'PA', 'trial', 3)}


def test_derive_separates_streams() -> None:
    seeds = {derive(1), derive(2), derive(1, 'a'), derive(1, 'b'), derive(1, 5),
             derive(1, '5'), derive(1, 'a', 'b'), derive(1, 'b', 'a'), derive(1, 0, 1)}
    assert len(seeds) == 9
    assert all(0 <= s < 2**64 for s in seeds)
    assert generator(3, 'x').random() == np.random.default_rng(derive(3, 'x')).random()


@pytest.mark.parametrize('args, error', [((-1,), ValueError), ((1, -2), ValueError),
                                         ((1.5,), TypeError), ((1, 2.0), TypeError),
                                         ((True,), TypeError), ((1, None), TypeError)])
def test_derive_bad_input(args: tuple, error: type) -> None:  # type: ignore[type-arg]
    with pytest.raises(error):
        derive(*args)


def test_random_stream_resumes_exactly() -> None:
    stream = RandomStream(derive(5, 'robot', 0), block=16)
    reference = RandomStream(derive(5, 'robot', 0), block=16)
    expected = [reference.random() for _ in range(100)]
    first = [stream.random() for _ in range(37)]
    snapshot = json.loads(json.dumps(stream.get_state()))
    restored = RandomStream(0)
    restored.set_state(snapshot)
    assert first + [restored.random() for _ in range(63)] == expected
    assert first == np.random.default_rng(derive(5, 'robot', 0)).random(64).tolist()[:37]
    fresh = RandomStream(9)
    fresh.set_state(RandomStream(9).get_state())
    assert fresh.random() == RandomStream(9).random()
    with pytest.raises(ValueError, match='malformed'):
        restored.set_state({'block': 4})
