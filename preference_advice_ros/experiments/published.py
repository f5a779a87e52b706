"""A published suite read back from its files: manifest.json, runs.csv and relevance.csv.

`preference-advice publish --rerender DIR` uses it to write the claims, metrics, figures and
report again from the data alone, without trial files and without running anything.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from preference_advice_ros.experiments.data import ConditionData, condition_data
from preference_advice_ros.experiments.loop import RunRecord
from preference_advice_ros.experiments.settings import Settings, StatsSettings
from preference_advice_ros.experiments.specs import ExperimentSpec, build_experiments
from preference_advice_ros.profiles import Configuration


@dataclass
class Published:
    """A published suite.

    Attributes:
        folder: Where it is.
        manifest: manifest.json as read.
        settings: The suite's settings (trials, runs, cap, experts, seed).
        stats: The smoothing and test settings it used.
        config: The effective configuration (profile, values, sources).
        experiments: The experiment specs for those settings.
        conditions: Experiment -> condition -> its data (experiment 4 also has 'skill').
    """

    folder: Path
    manifest: dict[str, Any]
    settings: Settings
    stats: StatsSettings
    config: Configuration
    experiments: dict[int, ExperimentSpec]
    conditions: dict[int, dict[str, ConditionData]]


def _value(text: str, kind: type) -> Any:
    return None if text == '' else kind(text)


def configuration(manifest: dict[str, Any]) -> Configuration:
    """The Configuration a manifest records."""
    data = manifest['configuration']
    values: dict[str, dict[str, Any]] = {}
    sources: dict[str, dict[str, str]] = {}
    for dotted, entry in data['values'].items():
        section, _, key = dotted.partition('.')
        values.setdefault(section, {})[key] = entry['value']
        sources.setdefault(section, {})[key] = entry['source']
    return Configuration(data['profile'], values, sources, tuple(data.get('sets', ())))


def read_experiment(folder: Path, spec: ExperimentSpec) -> dict[str, ConditionData]:
    """One experiment's conditions from exp<N>/runs.csv and relevance.csv.

    Raises:
        ValueError: If a condition of the spec is missing or a trial is incomplete.
    """
    rows: dict[str, dict[int, list[dict[str, str]]]] = {}
    with open(folder / 'runs.csv', encoding='utf-8', newline='') as handle:
        for row in csv.DictReader(handle):
            rows.setdefault(row['condition'], {}).setdefault(int(row['trial']), []).append(row)
    relevance: dict[tuple[str, int, int], list[tuple[str, str, float]]] = {}
    path = folder / 'relevance.csv'
    if path.is_file():
        with open(path, encoding='utf-8', newline='') as handle:
            for row in csv.DictReader(handle):
                key = (row['condition'], int(row['trial']), int(row['run']))
                relevance.setdefault(key, []).append(
                    (row['advisee'], row['adviser'], float(row['relevance'])))
    out = {}
    for condition in spec.conditions:
        trials = rows.get(condition.name)
        if not trials:
            raise ValueError(f'{folder / "runs.csv"} has no rows of {condition.name!r}')
        records = []
        for trial in sorted(trials):
            runs = sorted(trials[trial], key=lambda r: int(r['run']))
            if [int(r['run']) for r in runs] != list(range(1, len(runs) + 1)):
                raise ValueError(f'{folder / "runs.csv"}: {condition.name} trial {trial} does '
                                 'not have runs 1..N')
            records.append([RunRecord(
                int(r['iterations']), int(r['effort']), float(r['avg_reward']),
                _value(r['advice_requested'], float), _value(r['advice_accepted'], float),
                tuple(relevance.get((condition.name, trial, int(r['run'])), ())), 0,
                _value(r.get('advice_polls', ''), int), _value(r.get('advice_given', ''), int))
                for r in runs])
        out[condition.name] = condition_data(condition, records)
    return out


def load(folder: Path) -> Published:
    """Read a published suite (every experiment its manifest lists).

    Raises:
        ValueError: If a file is missing or does not fit the manifest.
    """
    folder = Path(folder)
    try:
        manifest = json.loads((folder / 'manifest.json').read_text(encoding='utf-8'))
    except (OSError, ValueError) as error:
        raise ValueError(f'{folder}/manifest.json cannot be read ({error})') from None
    raw = dict(manifest['settings'])
    raw['expert_runs'] = tuple(raw['expert_runs'])
    settings = Settings(**raw)
    experiments = build_experiments(settings)
    conditions = {}
    for number in [int(e) for e in manifest['experiments']]:
        conditions[number] = read_experiment(folder / f'exp{number}', experiments[number])
    if 4 in conditions and 3 in conditions:  # Fig. 11 and claims 4.5, 4.7 use exp 3's advisers
        skill = conditions[3]['preference_advice']
        conditions[4]['skill'] = ConditionData(experiments[3].condition('preference_advice'),
                                               skill.records, skill.metrics, skill.relevance)
    return Published(folder, manifest, settings, StatsSettings(**manifest['statistics']),
                     configuration(manifest), experiments, conditions)
