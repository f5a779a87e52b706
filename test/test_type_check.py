"""mypy.ini is as strict as it says: a small bad module fails where the config is strict.

Each case has mypy read a few lines in place of one of the package's modules (which no other
module imports), so the module's name, and with it its section of mypy.ini, is the real one.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent

UNTYPED = 'def scale(x, k=2):\n    return x * k\n'
RETURNS_ANY = ('from typing import Any\n\n\n'
               'def first(row: Any) -> float:\n    return row[0]\n')


def _mypy(tmp_path: Path, module: str, source: str) -> subprocess.CompletedProcess[str]:
    shadow = tmp_path / 'shadow.py'
    shadow.write_text(source)
    # Imports are not followed: only the shadowed module is checked (seconds, not a minute).
    return subprocess.run(
        [sys.executable, '-m', 'mypy', '--config-file', 'mypy.ini', '--cache-dir',
         str(tmp_path / 'cache'), '--follow-imports', 'skip', '--shadow-file', module,
         str(shadow), module], cwd=REPO, capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize('module', ['preference_advice_ros/core/bench.py',
                                    'preference_advice_ros/world/bench.py',
                                    'preference_advice_ros/experiments/bench.py',
                                    'preference_advice_ros/bench.py'])
def test_an_untyped_function_fails_everywhere_checked(tmp_path, module):
    run = _mypy(tmp_path, module, UNTYPED)
    assert run.returncode == 1, run.stdout + run.stderr
    assert '[no-untyped-def]' in run.stdout


@pytest.mark.parametrize('module', ['preference_advice_ros/core/bench.py',
                                    'preference_advice_ros/world/bench.py'])
def test_returning_any_fails_in_core_and_world(tmp_path, module):
    run = _mypy(tmp_path, module, RETURNS_ANY)
    assert run.returncode == 1, run.stdout + run.stderr
    assert '[no-any-return]' in run.stdout


def test_the_relaxed_sections_relax_only_what_they_say(tmp_path):
    # experiments/ allows returning Any (numpy and scipy results), not untyped functions.
    relaxed = _mypy(tmp_path, 'preference_advice_ros/experiments/bench.py', RETURNS_ANY)
    assert relaxed.returncode == 0, relaxed.stdout + relaxed.stderr
