"""The suite's settings: defaults from config/experiments.yaml, overridden by the CLI."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from preference_advice_ros.config import load_section

_FILE = 'experiments.yaml'


@dataclass(frozen=True, slots=True)
class Settings:
    """What to run and how many times (defaults: the paper's, see config/experiments.yaml).

    Attributes:
        seed: The experiment seed every other seed derives from.
        trials: Trials per condition (paper: 15).
        max_iterations: Iteration cap of a run (paper: 4,000).
        runs_team: Runs per trial with four robots (paper: 200).
        runs_single: Runs per trial with one robot (paper: 100).
        expert_runs: Training runs of the three expert levels (paper: 10, 50, 100).
        experts_per: 'trial' (experts trained per trial) or 'seed' (one set per seed).
        share_identical_conditions: Compute conditions the paper calls identical once.
    """

    seed: int = 20240101
    trials: int = 15
    max_iterations: int = 4000
    runs_team: int = 200
    runs_single: int = 100
    expert_runs: tuple[int, int, int] = (10, 50, 100)
    experts_per: str = 'trial'
    share_identical_conditions: bool = True

    def __post_init__(self) -> None:
        for name in ('trials', 'max_iterations', 'runs_team', 'runs_single'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f'{name} must be an integer >= 1, got {value!r}')
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f'seed must be an integer >= 0, got {self.seed!r}')
        runs = tuple(self.expert_runs)
        if len(runs) != 3 or any(not isinstance(r, int) or r < 1 for r in runs) or \
                list(runs) != sorted(set(runs)):
            raise ValueError('expert_runs must be three increasing integers >= 1, got '
                             f'{self.expert_runs!r}')
        object.__setattr__(self, 'expert_runs', runs)
        if self.experts_per not in ('trial', 'seed'):
            raise ValueError(f"experts_per must be 'trial' or 'seed', got {self.experts_per!r}")

    def replace(self, **changes: Any) -> Settings:
        """Return a copy with `changes` applied (None values are ignored)."""
        return dataclasses.replace(self, **{k: v for k, v in changes.items() if v is not None})

    def as_dict(self) -> dict[str, Any]:
        """The settings as plain JSON-able values."""
        data = dataclasses.asdict(self)
        data['expert_runs'] = list(self.expert_runs)
        return data


@dataclass(frozen=True, slots=True)
class StatsSettings:
    """How curves are smoothed and claims tested (see config/experiments.yaml).

    Attributes:
        moving_average: Window of the moving average over runs (paper: 10).
        moving_average_mode: 'trailing' or 'centered'.
        transient_runs: Runs of the transient stage (paper: the first 50).
        final_runs: Runs of the converged stage (the last 50).
        alpha: Significance level of the claims' tests.
        confidence: Level of the shaded confidence bands.
    """

    moving_average: int = 10
    moving_average_mode: str = 'trailing'
    transient_runs: int = 50
    final_runs: int = 50
    alpha: float = 0.05
    confidence: float = 0.95

    def __post_init__(self) -> None:
        for name in ('moving_average', 'transient_runs', 'final_runs'):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 1:
                raise ValueError(f'statistics.{name} must be an integer >= 1, got {value!r}')
        if self.moving_average_mode not in ('trailing', 'centered'):
            raise ValueError("statistics.moving_average_mode must be 'trailing' or 'centered', "
                             f'got {self.moving_average_mode!r}')
        for name in ('alpha', 'confidence'):
            value = getattr(self, name)
            if not 0.0 < float(value) < 1.0:
                raise ValueError(f'statistics.{name} must be in (0, 1), got {value!r}')


def _checked(section: str, data: dict[str, Any], allowed: set[str]) -> dict[str, Any]:
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise ValueError(f'{_FILE}: unknown key(s) {unknown} in section {section!r} '
                         f'(allowed: {sorted(allowed)})')
    return data


def load_settings(quick: bool = False) -> Settings:
    """Read the suite's defaults, or the `--quick` preset over them.

    Raises:
        ValueError: On an unknown key or an out-of-range value, naming it.
    """
    fields = {f.name for f in dataclasses.fields(Settings)}
    data = _checked('suite', dict(load_section(_FILE, 'suite')), fields)
    if quick:
        preset = _checked('quick', dict(load_section(_FILE, 'quick')), fields | {'out'})
        preset.pop('out', None)
        data.update(preset)
    if 'expert_runs' in data:
        data['expert_runs'] = tuple(data['expert_runs'])
    return Settings(**data)


def quick_out() -> str:
    """The default output folder of `--quick`."""
    return str(load_section(_FILE, 'quick').get('out', 'results/quick'))


def load_stats_settings() -> StatsSettings:
    """Read the statistics settings.

    Raises:
        ValueError: On an unknown key or an out-of-range value, naming it.
    """
    fields = {f.name for f in dataclasses.fields(StatsSettings)}
    return StatsSettings(**_checked('statistics', dict(load_section(_FILE, 'statistics')),
                                    fields))
