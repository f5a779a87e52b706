"""The effective configuration of a run: config/*.yaml, then a profile, then `--set`.

Every command that runs something (`experiments`, `study`, `team`, the nodes) builds one
`Configuration` at start:

1. the sections of config/learning.yaml, config/arena.yaml and config/experiments.yaml, read
   now (source `default`);
2. a profile, config/profiles/<name>.yaml (`paper`, the default, or `rcisl`, the authors'
   code), overriding some keys (source `profile`);
3. `--set section.key=value` options, in order, each value parsed as a YAML scalar (source
   `--set`).

Each section is validated by its dataclass's `from_mapping` after every layer, so a bad key or
value is refused with a `ConfigError` that names it and lists the valid choices. The result
holds every effective value and where it came from; the runner records both in
manifest.json, keys its cached trials on the values, and hands the values to every robot and
world (embedded, or as ROS parameters).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from preference_advice_ros.config import config_dir, load_section, load_yaml

#: The profile used when none is named: the paper as written.
DEFAULT_PROFILE = 'paper'

#: Where a value came from, in the order the layers are applied.
SOURCES = ('default', 'profile', '--set', 'study')


class ConfigError(ValueError):
    """A profile, a `--set` option or a config file is refused; the message says why."""


@dataclass(frozen=True)
class _Section:
    """One configurable section: its file and how its dataclass validates a mapping."""

    name: str
    file: str
    build: Callable[[Mapping[str, Any]], Any]
    as_dict: Callable[[Any], dict[str, Any]]
    keys: Callable[[], tuple[str, ...]]


def _params_section(name: str, cls: Any) -> _Section:
    return _Section(name, 'learning.yaml', cls.from_mapping, lambda obj: obj.to_dict(),
                    lambda: tuple(f.name for f in dataclasses.fields(cls)))


def _sections() -> dict[str, _Section]:
    # Imported here: the core and the world import config.py, never this module.
    from preference_advice_ros.core.params import (
        AdviceExchangeParams,
        BudgetedAdviceParams,
        LearnerParams,
        PreferenceAdviceParams,
    )
    from preference_advice_ros.experiments.settings import StatsSettings
    from preference_advice_ros.world.config import ArenaConfig

    def stats_build(mapping: Mapping[str, Any]) -> StatsSettings:
        known = {f.name for f in dataclasses.fields(StatsSettings)}
        unknown = sorted(set(mapping) - known)
        if unknown:
            raise ValueError(f'StatsSettings: unknown key(s) {unknown}; known keys are '
                             f'{sorted(known)}')
        return StatsSettings(**mapping)

    return {
        'learner': _params_section('learner', LearnerParams),
        'preference_advice': _params_section('preference_advice', PreferenceAdviceParams),
        'advice_exchange': _params_section('advice_exchange', AdviceExchangeParams),
        'budgeted_advice': _params_section('budgeted_advice', BudgetedAdviceParams),
        'arena': _Section('arena', 'arena.yaml', ArenaConfig.from_mapping, dataclasses.asdict,
                          lambda: tuple(f.name for f in dataclasses.fields(ArenaConfig))),
        'statistics': _Section(
            'statistics', 'experiments.yaml', stats_build, dataclasses.asdict,
            lambda: tuple(f.name for f in dataclasses.fields(StatsSettings))),
    }


#: Sections that change a trial's result (cached trials are keyed on them); `statistics`
#: only changes how results are summarised.
LEARNING_SECTIONS = ('learner', 'preference_advice', 'advice_exchange', 'budgeted_advice')
RESULT_SECTIONS = (*LEARNING_SECTIONS, 'arena')


def section_names() -> tuple[str, ...]:
    """The sections `--set` and the profiles may change."""
    return tuple(_sections())


def profiles_dir() -> Path:
    """config/profiles/."""
    return config_dir() / 'profiles'


def profile_names() -> tuple[str, ...]:
    """The profiles shipped in config/profiles/, sorted."""
    folder = profiles_dir()
    return tuple(sorted(p.stem for p in folder.glob('*.yaml'))) if folder.is_dir() else ()


def _plain(value: Any) -> Any:
    """A JSON-able copy (tuples become lists), so values compare equal after a round trip."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def dotted(sections: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    """`{section: {key: value}}` as `{'section.key': value}` (node parameter names)."""
    return {f'{name}.{key}': value for name, section in sections.items()
            for key, value in section.items()}


def parse_set(text: str) -> tuple[str, str, Any]:
    """Split one `--set section.key=value` into (section, key, value).

    The value is parsed as a YAML scalar: `0.5`, `1`, `true`, `state_action`.

    Raises:
        ConfigError: If the text is not of that form or the value is not a scalar.
    """
    name, sep, raw = text.partition('=')
    section, dot, key = name.strip().partition('.')
    if not sep or not dot or not section or not key:
        raise ConfigError(f'--set {text!r}: expected section.key=value, for example '
                          f'learner.gamma=0.5 (sections: {", ".join(section_names())})')
    try:
        value = yaml.safe_load(raw) if raw.strip() else None
    except yaml.YAMLError as error:
        raise ConfigError(f'--set {text!r}: the value does not parse as YAML ({error})') from None
    if value is None or isinstance(value, (dict, list)):
        raise ConfigError(f'--set {text!r}: expected a single value (a number, true/false or '
                          'a word) after =')
    if isinstance(value, float) and not math.isfinite(value):
        raise ConfigError(f'--set {text!r}: the value must be finite')
    return section, key, value


@dataclass(frozen=True)
class Configuration:
    """The effective configuration of a run.

    Attributes:
        profile: The profile applied (config/profiles/<profile>.yaml).
        values: Section -> key -> effective value (plain JSON-able values).
        sources: Section -> key -> 'default', 'profile', '--set' or 'study'.
        sets: The `--set` options applied, as given.
    """

    profile: str
    values: Mapping[str, Mapping[str, Any]]
    sources: Mapping[str, Mapping[str, str]]
    sets: tuple[str, ...] = ()

    def section(self, name: str) -> dict[str, Any]:
        """A copy of one section's effective values."""
        return dict(self.values[name])

    def value(self, dotted: str) -> Any:
        """The effective value of `section.key`."""
        section, _, key = dotted.partition('.')
        return self.values[section][key]

    def build(self, name: str) -> Any:
        """The section's dataclass built from the effective values."""
        return _sections()[name].build(self.values[name])

    def learning(self) -> dict[str, dict[str, Any]]:
        """The learning sections (learner, preference_advice, advice_exchange)."""
        return {name: self.section(name) for name in LEARNING_SECTIONS}

    def result_values(self, mechanism: str | None = None) -> dict[str, dict[str, Any]]:
        """The values a trial's result depends on (what cached trials are keyed on).

        Args:
            mechanism: The condition's mechanism ('none', 'preference', 'exchange' or a
                budgeted baseline); its own section is included, the others' are not (they
                cannot change the trial). None includes every one.
        """
        from preference_advice_ros.core.params import BUDGETED

        names = ['learner', 'arena']
        if mechanism in (None, 'preference'):
            names.append('preference_advice')
        if mechanism in (None, 'exchange'):
            names.append('advice_exchange')
        if mechanism is None or mechanism in BUDGETED:
            names.append('budgeted_advice')
        return {name: self.section(name) for name in names}

    def ros_parameters(self, sections: Iterable[str]) -> dict[str, Any]:
        """`section.key` -> value for the node parameters of the given sections."""
        return dotted({name: self.values[name] for name in sections})

    def manifest(self) -> dict[str, Any]:
        """What manifest.json records: the profile, the `--set` options and every value."""
        return {
            'profile': self.profile,
            'sets': list(self.sets),
            'values': {f'{name}.{key}': {'value': value, 'source': self.sources[name][key]}
                       for name, section in self.values.items()
                       for key, value in section.items()},
        }

    def changed(self) -> dict[str, tuple[Any, str]]:
        """`section.key` -> (value, source) of every value not taken from config/*.yaml."""
        return {f'{name}.{key}': (value, self.sources[name][key])
                for name, section in self.values.items() for key, value in section.items()
                if self.sources[name][key] != 'default'}


def _validated(section: _Section, mapping: Mapping[str, Any], where: str) -> dict[str, Any]:
    try:
        plain: dict[str, Any] = _plain(section.as_dict(section.build(mapping)))
        return plain
    except ValueError as error:
        raise ConfigError(f'{where}: {error}') from None


def _check_key(sections: Mapping[str, _Section], name: str, key: str, where: str) -> None:
    if name not in sections:
        raise ConfigError(f'{where}: unknown section {name!r}; sections: '
                          f'{", ".join(sections)}')
    keys = sections[name].keys()
    if key not in keys:
        raise ConfigError(f'{where}: section {name!r} has no key {key!r}; its keys: '
                          f'{", ".join(keys)}')


def read_profile(name: str) -> dict[str, dict[str, Any]]:
    """Read config/profiles/<name>.yaml as section -> key -> value.

    Raises:
        ConfigError: If there is no such profile (listing the shipped ones) or the file is not
            a mapping of sections to mappings.
    """
    names = profile_names()
    if name not in names:
        raise ConfigError(f'unknown profile {name!r}; profiles: {", ".join(names) or "none"} '
                          f'(in {profiles_dir()})')
    path = profiles_dir() / f'{name}.yaml'
    try:
        data = load_yaml(path)
    except (OSError, ValueError, yaml.YAMLError) as error:
        raise ConfigError(f'profile {name!r}: {error}') from None
    out: dict[str, dict[str, Any]] = {}
    for section, mapping in data.items():
        if not isinstance(mapping, dict):
            raise ConfigError(f'{path}: section {section!r} must be a mapping of keys to '
                              'values')
        out[str(section)] = dict(mapping)
    return out


def load_configuration(profile: str | None = None, sets: Sequence[str] = (),
                       overrides: Sequence[tuple[str, Any]] = (),
                       override_source: str = 'study') -> Configuration:
    """Build the effective configuration: config/*.yaml, the profile, then `--set`.

    Args:
        profile: A profile name (None: `paper`).
        sets: `section.key=value` texts, applied in order after the profile.
        overrides: Already parsed (`section.key`, value) pairs applied last (the study's
            switched divergence).
        override_source: The source recorded for `overrides`.

    Raises:
        ConfigError: Naming the bad profile, key or value and listing the valid choices.
    """
    name = DEFAULT_PROFILE if profile is None else profile
    sections = _sections()
    values: dict[str, dict[str, Any]] = {}
    sources: dict[str, dict[str, str]] = {}
    for section in sections.values():
        try:
            raw = load_section(section.file, section.name)
        except (OSError, KeyError, ValueError, yaml.YAMLError) as error:
            raise ConfigError(f'config/{section.file}: {error}') from None
        values[section.name] = _validated(section, raw, f'config/{section.file}')
        sources[section.name] = dict.fromkeys(values[section.name], 'default')

    def apply(dotted_or_pair: tuple[str, str, Any], source: str, where: str) -> None:
        sec, key, value = dotted_or_pair
        _check_key(sections, sec, key, where)
        merged = {**values[sec], key: value}
        values[sec] = _validated(sections[sec], merged, where)
        sources[sec][key] = source

    for sec, mapping in read_profile(name).items():
        for key, value in mapping.items():
            apply((sec, str(key), value), 'profile', f'profile {name!r}, {sec}.{key}')
    for text in sets:
        apply(parse_set(text), '--set', f'--set {text}')
    for dotted, value in overrides:
        sec, _, key = dotted.partition('.')
        apply((sec, key, value), override_source, f'{override_source} {dotted}={value!r}')
    return Configuration(name, values, sources, tuple(sets))


def add_arguments(parser: Any) -> None:
    """Add `--profile NAME` and `--set section.key=value` to an argparse parser."""
    parser.add_argument('--profile', default=None, metavar='NAME',
                        help='configuration profile from config/profiles/ (default paper: the '
                             "paper as written; rcisl: the authors' MATLAB code)")
    parser.add_argument('--set', dest='sets', action='append', default=[],
                        metavar='SECTION.KEY=VALUE',
                        help='override one configuration value after the profile, e.g. '
                             '--set learner.gamma=0.5 (repeatable; sections: learner, '
                             'preference_advice, advice_exchange, arena, statistics)')


def from_arguments(args: Any) -> Configuration:
    """The configuration named by parsed `--profile` / `--set` arguments."""
    return load_configuration(args.profile, args.sets)


def describe(config: Configuration) -> str:
    """One line for logs and reports: the profile and the values it or --set changed."""
    changed = config.changed()
    if not changed:
        return f'profile {config.profile} (every value from config/*.yaml)'
    parts = [f'{k}={v!r} ({s})' for k, (v, s) in sorted(changed.items())]
    return f'profile {config.profile}: ' + ', '.join(parts)
