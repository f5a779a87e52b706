"""A plain clone has no ../shared, so its venv has no ros2 tools (ros2cli, launch,
launch_testing are not wheels). The suite must still collect there: every test that needs the
tools skips with the reason, and no module stops the collection with an ImportError.

pytest runs in a subprocess in which the tools' modules cannot be imported (a finder that
hides them, and their pytest plugins not loaded), which is the venv `make test` builds
without ../shared/ros2-tools. The same suite collected with the tools is the reference.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from importlib.metadata import entry_points
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
#: The top-level modules ../shared/ros2-tools/install.sh puts into the venv.
TOOLS = ('composition_interfaces', 'launch', 'launch_ros', 'launch_testing',
         'launch_testing_ros', 'launch_xml', 'launch_yaml', 'osrf_pycommon', 'ros2cli',
         'ros2interface', 'ros2launch', 'ros2lifecycle', 'ros2node', 'ros2param', 'ros2pkg',
         'ros2run', 'ros2service', 'ros2topic', 'rosidl_runtime_py')

# Runs pytest with TOOLS unimportable: a module of theirs is reported missing, as in a venv
# that never had them.
HIDE_AND_COLLECT = """
import importlib.abc, sys
import pytest
hidden = set(sys.argv[1].split(','))
class Hide(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.partition('.')[0] in hidden:
            raise ModuleNotFoundError(f'No module named {name!r}', name=name)
        return None
sys.meta_path.insert(0, Hide())
sys.exit(pytest.main(sys.argv[2:]))
"""

pytestmark = pytest.mark.slow


def _collect(*args: str, hide: bool) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k != 'PREFERENCE_ADVICE_STRICT_ROS'}
    env['PREFERENCE_ADVICE_TEST_NO_WARMUP'] = '1'
    options = ['--collect-only', '-q', '-rs', '-p', 'no:cacheprovider', *args]
    if hide:
        # Their plugins are registered by entry point; a missing module is not loaded at all.
        plugins = [ep.name for ep in entry_points(group='pytest11')
                   if ep.dist is not None and ep.dist.name.replace('-', '_') in TOOLS]
        command = [sys.executable, '-c', HIDE_AND_COLLECT, ','.join(TOOLS),
                   *(f'-pno:{name}' for name in plugins), *options]
    else:
        command = [sys.executable, '-m', 'pytest', *options]
    return subprocess.run(command, cwd=REPO, env=env, capture_output=True, text=True,
                          timeout=300)


def _ids(output: str) -> set[str]:
    return {line for line in output.splitlines() if '::' in line and ' ' not in line}


def test_the_suite_collects_without_the_ros2_tools():
    bare = _collect('test', hide=True)
    output = bare.stdout + bare.stderr
    assert bare.returncode == 0, output  # an ImportError at collection is exit code 2
    assert not re.search(r'\berrors?\b', output.splitlines()[-1]), output
    # The launch_testing module says what is missing and how it is installed.
    skipped = re.search(r'SKIPPED \[1\] test/ros/test_launch_team\.py:\d+: (.*)', output)
    assert skipped, output
    assert 'ros2 tools' in skipped.group(1) and '../shared/ros2-tools' in skipped.group(1)
    # Everything else collects as it does with the tools.
    full = _collect('test', hide=False)
    assert full.returncode == 0, full.stdout + full.stderr
    expected = {i for i in _ids(full.stdout) if not i.startswith('test/ros/test_launch_team.py')}
    assert _ids(bare.stdout) == expected
    assert len(expected) > 100, full.stdout
