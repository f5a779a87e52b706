"""Run every numba kernel once, so that its cache exists before node processes start.

`python test/warm_kernels.py` warms the copy of the package it imports: the repository's in
the suite (conftest.py), the colcon install tree's when run with the user's environment
(ros_user.colcon_install). It prints the package folder it warmed.

The work is in two parts (the arena's kernels, the learners' and mechanisms'), each of which
`warm(lock_dir=...)` does under a file lock of its own: two pytest workers starting together
on a fresh clone each compile one part while the other compiles the other, then load the
other's from numba's cache, instead of both compiling everything at once.
"""

from __future__ import annotations

import fcntl
from collections.abc import Sequence
from pathlib import Path

PARTS = ('arena', 'agents')


def _warm_arena() -> None:
    from preference_advice_ros.world.arena import ForagingArena

    with ForagingArena(['S-NR']) as arena:
        arena.reset(0)
        arena.step([0])


def _warm_agents() -> None:
    """Both mechanisms' agents (core/kernels.py), with local and remote advisers."""
    from preference_advice_ros.core.factory import make_agent, params_from_sections

    # A teammate in this process (read directly) and one over a protocol, as a robot node
    # asks its remote advisers and answers request_advice.
    class _Remote:
        def __init__(self, agent) -> None:  # noqa: ANN001
            self.name = agent.name
            self.advise = agent.advise
            self.exchange_stats = agent.exchange_stats

    params = params_from_sections({})  # the defaults
    for mechanism in ('preference', 'exchange'):
        agents = [make_agent(f'robot_{i}', 'S-NR', mechanism, i, 64, 4, params)
                  for i in range(2)]
        for _ in range(2):
            for agent in agents:
                agent.begin_run()
            for step in range(3):
                for i, agent in enumerate(agents):
                    agent.learn(step, 0.0 if step else None, False)
                    agent.act(step, [agents[1 - i]] if step % 2 else [_Remote(agents[1 - i])])
            for agent in agents:
                agent.learn(3, 1.0, True)
                agent.end_run()


_WARM = {'arena': _warm_arena, 'agents': _warm_agents}


def parts_for_worker(worker: str | None) -> tuple[str, ...]:
    """The order of the parts for pytest-xdist's worker `worker` (gw0, gw1, ...; None alone).

    Even workers start at the first part, odd ones at the second.
    """
    index = int(worker.removeprefix('gw')) if worker else 0
    return PARTS[index % 2:] + PARTS[:index % 2]


def warm(order: Sequence[str] = PARTS, lock_dir: Path | None = None) -> str:
    """Step an arena and both mechanisms' agents, in `order`; return the package's path.

    Args:
        order: The parts, each once, in the order to do them.
        lock_dir: Where each part's lock file is (None: no locks).
    """
    import preference_advice_ros

    if sorted(order) != sorted(PARTS):
        raise ValueError(f'order must hold each of {PARTS} once, not {tuple(order)}')
    for part in order:
        if lock_dir is None:
            _WARM[part]()
            continue
        lock_dir.mkdir(parents=True, exist_ok=True)
        with open(lock_dir / f'warm-{part}.lock', 'a+', encoding='utf-8') as lock:
            fcntl.flock(lock.fileno(), fcntl.LOCK_EX)
            _WARM[part]()
    return preference_advice_ros.__path__[0]


if __name__ == '__main__':
    print(warm())
