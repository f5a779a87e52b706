"""Fixtures for the arena tests."""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import pytest

from preference_advice_ros.world.arena import ForagingArena
from preference_advice_ros.world.config import ArenaConfig


@pytest.fixture
def make_arena() -> Iterator:
    """Build arenas that are closed after the test."""
    made: list[ForagingArena] = []

    def make(types: Sequence[str], config: ArenaConfig | None = None) -> ForagingArena:
        arena = ForagingArena(list(types), config)
        made.append(arena)
        return arena

    yield make
    for arena in made:
        arena.close()
