"""Finding and reading the YAML files in `config/` (pure Python, no ROS).

Every default the paper leaves open lives in `config/*.yaml` with a comment saying where it
came from. Code reads them through `load_section`, so a dataclass default and its YAML value
cannot drift apart silently (tests compare the two).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import yaml


def config_dir() -> Path:
    """Return the folder holding the project's YAML files.

    Looks next to the source tree first (a clone or an editable install), then in the
    ament share folder of an installed package.

    Raises:
        FileNotFoundError: If neither location has a `config/` folder.
    """
    candidates = [
        Path(__file__).resolve().parent.parent / 'config',
        Path(sys.prefix) / 'share' / 'preference_advice_ros' / 'config',
    ]
    for candidate in candidates:
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(
        'config folder not found; looked in ' + ', '.join(str(c) for c in candidates))


def load_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML mapping from a file.

    Raises:
        ValueError: If the file does not hold a mapping at its top level.
    """
    with open(path, encoding='utf-8') as handle:
        data = yaml.safe_load(handle)
    if not isinstance(data, dict):
        raise ValueError(f'{path}: expected a mapping at the top level, got {type(data).__name__}')
    return data


def load_section(file_name: str, section: str) -> dict[str, Any]:
    """Return one top-level section of a file in `config/`.

    Args:
        file_name: A file name inside `config/`, for example `learning.yaml`.
        section: The top-level key, for example `learner`.

    Raises:
        KeyError: If the section is missing, naming the file and the section.
    """
    data = load_yaml(config_dir() / file_name)
    if section not in data:
        raise KeyError(f'{file_name}: no section {section!r} (has {sorted(data)})')
    value = data[section]
    if not isinstance(value, dict):
        raise ValueError(f'{file_name}: section {section!r} must be a mapping')
    return value
