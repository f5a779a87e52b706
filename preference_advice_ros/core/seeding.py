"""Seeds for every random stream, derived from one experiment seed.

Every generator in the project is seeded with `derive(seed, *keys)`: the experiment seed and
the names of the stream (for example `derive(seed, 'exp', 1, 'trial', 3, 'robot', 0)`).
Derivation goes through `numpy.random.SeedSequence`, whose output is the same on every
platform and process; strings are hashed with BLAKE2b (never Python's salted `hash()`), so a
ROS node in another process derives exactly the same seed as the embedded runner.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from typing import Any

import numpy as np

_MAX_SEED = 2**64


def _key_words(key: object) -> tuple[int, int]:
    # The first word tags the key's type so that 5 and '5' name different streams.
    if isinstance(key, bool):
        raise TypeError(f'seed key {key!r}: bool is ambiguous, use an int or a str')
    if isinstance(key, (int, np.integer)):
        value = int(key)
        if value < 0:
            raise ValueError(f'seed key {value}: integers must be >= 0')
        return 0, value
    if isinstance(key, str):
        digest = hashlib.blake2b(key.encode('utf-8'), digest_size=8).digest()
        return 1, int.from_bytes(digest, 'little')
    raise TypeError(f'seed key {key!r}: expected an int or a str, got {type(key).__name__}')


def derive(seed: int, *keys: int | str) -> int:
    """Derive the seed of a named stream from an experiment seed.

    Args:
        seed: The experiment (or parent stream) seed, an int >= 0.
        *keys: Names of the stream: ints >= 0 and strings, in order.

    Returns:
        A 64-bit seed, identical in every process and on every platform.

    Raises:
        TypeError: If the seed or a key is not an int (or str for keys).
        ValueError: If the seed or an integer key is negative.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f'seed {seed!r}: expected an int')
    if int(seed) < 0:
        raise ValueError(f'seed {seed}: must be >= 0')
    entropy = [int(seed)]
    for key in keys:
        entropy.extend(_key_words(key))
    words = np.random.SeedSequence(entropy).generate_state(2, dtype=np.uint32)
    return int(words[0]) | (int(words[1]) << 32)


def generator(seed: int, *keys: int | str) -> np.random.Generator:
    """Return a fresh `numpy.random.Generator` for the stream `derive(seed, *keys)`."""
    return np.random.default_rng(derive(seed, *keys))


class RandomStream:
    """Uniform draws in [0, 1) from an owned numpy generator, buffered for the hot path.

    `Generator.random()` costs ~0.3 us per call; drawing `block` values at once and handing
    them out one by one costs ~0.1 us. The sequence is a pure function of the seed (and of
    `block`), and `get_state` / `set_state` capture the position exactly, so a robot restored
    from a checkpoint continues with the very next number it would have drawn.

    Args:
        seed: The stream's seed (see `derive`).
        block: How many numbers to draw from the generator at a time.
    """

    __slots__ = ('_array', '_block', '_buffer', '_carry', '_generator', '_index',
                 '_refill_state', 'seed')

    def __init__(self, seed: int, block: int = 1024) -> None:
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f'seed: expected an int >= 0, got {seed!r}')
        if block < 1:
            raise ValueError(f'block: must be >= 1, got {block}')
        self.seed = int(seed)
        self._block = int(block)
        self._generator = np.random.default_rng(self.seed)
        self._refill_state: Mapping[str, Any] = {}
        self._buffer: list[float] = []
        self._array = np.empty(0)
        self._carry: list[float] = []
        self._index = 0

    @property
    def generator(self) -> np.random.Generator:
        """The underlying generator (drawing from it directly desynchronises `get_state`)."""
        return self._generator

    def _refill(self, carry: list[float] | None = None) -> None:
        self._refill_state = self._generator.bit_generator.state
        block = self._generator.random(self._block)
        self._carry = carry or []
        self._array = np.concatenate((carry, block)) if carry else block
        self._buffer = self._carry + block.tolist()
        self._index = 0

    def window(self, count: int) -> tuple[np.ndarray, int]:
        """The buffer as an array and the index of the next number, >= `count` numbers on.

        For compiled code that draws up to `count` numbers: it reads them from the array
        from the index on, then calls `advance` with how many it used. The sequence is the
        one `random` would give: a buffer with fewer numbers left is refilled with those
        numbers carried in front of the generator's next block.
        """
        if len(self._buffer) - self._index < count:
            self._refill(self._buffer[self._index:])
        return self._array, self._index

    def advance(self, used: int) -> None:
        """Skip the `used` numbers compiled code took from `window`."""
        self._index += used

    def random(self) -> float:
        """Return the next uniform number in [0, 1)."""
        index = self._index
        if index >= len(self._buffer):
            self._refill()
            index = 0
        self._index = index + 1
        return self._buffer[index]

    def get_state(self) -> dict[str, object]:
        """Return a JSON-serialisable snapshot of the stream's position."""
        return {'seed': self.seed, 'block': self._block, 'index': self._index,
                'carry': list(self._carry),
                'filled': bool(self._buffer), 'refill_state': self._refill_state,
                'state': self._generator.bit_generator.state}

    def set_state(self, state: Mapping[str, Any]) -> None:
        """Restore a position captured by `get_state`.

        Raises:
            ValueError: If the snapshot is malformed.
        """
        try:
            block = int(state['block'])
            index = int(state['index'])
            generator = np.random.default_rng()
            carry = [float(x) for x in state.get('carry', ())]
            if state['filled']:
                generator.bit_generator.state = state['refill_state']
                buffer = carry + generator.random(block).tolist()
                refill_state = state['refill_state']
            else:
                buffer, refill_state = [], {}
            generator.bit_generator.state = state['state']
        except (KeyError, TypeError, ValueError) as error:
            raise ValueError(f'random stream state is malformed ({error!r})') from None
        if not 0 <= index <= len(buffer) or block < 1:
            raise ValueError(f'random stream state is malformed (index {index}, block {block})')
        self.seed = int(state.get('seed', self.seed))
        self._block, self._index, self._buffer = block, index, buffer
        self._carry, self._array = carry, np.array(buffer)
        self._generator, self._refill_state = generator, refill_state
