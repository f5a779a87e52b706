"""`colcon build` of the repository (this package + msg_schemas) works in the venv.

Builds into a temporary folder, so it never touches the checkout's build/ or install/.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
VENV = Path(sys.prefix)
SCRIPTS = ('preference-advice', 'robot_node', 'world_node', 'coordinator_node', 'monitor_node')
PY = f'python{sys.version_info.major}.{sys.version_info.minor}'


@pytest.fixture(scope='module')
def colcon_install(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Run colcon once for the module; return the install folder."""
    work = tmp_path_factory.mktemp('colcon')
    env = dict(os.environ, AMENT_PREFIX_PATH=str(VENV), CMAKE_PREFIX_PATH=str(VENV),
               PATH=f'{VENV / "bin"}{os.pathsep}{os.environ["PATH"]}')
    env.pop('COLCON_PREFIX_PATH', None)
    # colcon otherwise passes `-l <cpus>` to make, which runs one job at a time whenever
    # the (shared) machine's load is above its core count.
    env['MAKEFLAGS'] = f'-j{len(os.sched_getaffinity(0))}'
    command = [
        str(VENV / 'bin' / 'colcon'), '--log-base', str(work / 'log'), 'build',
        # colcon finds a package at a folder and does not look inside it: name both.
        '--base-paths', str(REPO), str(REPO / 'msg_schemas'),
        '--build-base', str(work / 'build'), '--install-base', str(work / 'install'),
        '--event-handlers', 'console_direct-', 'console_cohesion+',
        '--cmake-args', f'-DPython3_EXECUTABLE={VENV / "bin" / "python"}',
        '-DBUILD_TESTING=OFF',
    ]
    result = subprocess.run(command, cwd=work, env=env, capture_output=True, text=True,
                            timeout=600)
    assert result.returncode == 0, f'colcon build failed:\n{result.stdout}\n{result.stderr}'
    assert 'Summary: 2 packages finished' in result.stdout, result.stdout
    return work / 'install'


@pytest.mark.slow
def test_console_scripts_land_where_ros2_run_looks(colcon_install: Path):
    lib = colcon_install / 'preference_advice_ros' / 'lib' / 'preference_advice_ros'
    for name in SCRIPTS:
        script = lib / name
        assert script.is_file(), f'{script} missing; have {sorted(os.listdir(lib))}'
        assert os.access(script, os.X_OK)
        assert script.read_text().startswith('#!'), script


@pytest.mark.slow
def test_ament_index_share_and_interfaces_installed(colcon_install: Path):
    share = colcon_install / 'preference_advice_ros' / 'share'
    assert (share / 'ament_index' / 'resource_index' / 'packages' / 'preference_advice_ros'
            ).is_file()
    assert (share / 'preference_advice_ros' / 'package.xml').is_file()
    configs = {p.name for p in (REPO / 'config').glob('*.yaml')}
    assert configs == {p.name for p in (share / 'preference_advice_ros' / 'config').iterdir()}
    interfaces = (colcon_install / 'preference_advice_interfaces' / 'lib' / PY / 'site-packages'
                  / 'preference_advice_interfaces')
    for kind in ('msg', 'srv'):
        stems = {p.stem for p in (REPO / 'msg_schemas' / kind).glob(f'*.{kind}')}
        assert (interfaces / kind / '__init__.py').is_file()
        exported = (interfaces / kind / '__init__.py').read_text()
        for stem in stems:
            assert f'import {stem}' in exported, f'{kind}/{stem} not generated'
    assert (colcon_install / 'setup.bash').is_file()


@pytest.mark.slow
def test_installed_executable_runs_from_the_install_tree(colcon_install: Path):
    site = colcon_install / 'preference_advice_ros' / 'lib' / PY / 'site-packages'
    env = dict(os.environ, PYTHONPATH=str(site))
    script = colcon_install / 'preference_advice_ros' / 'lib' / 'preference_advice_ros'
    result = subprocess.run(
        [str(script / 'preference-advice'), '--help'], capture_output=True, text=True,
        env=env, timeout=60, cwd=colcon_install)
    assert result.returncode == 0, result.stderr
    assert 'usage: preference-advice' in result.stdout
    code = 'import preference_advice_ros; print(preference_advice_ros.__file__)'
    where = subprocess.run(
        [sys.executable, '-c', code],
        capture_output=True, text=True, env=env, timeout=60, cwd=colcon_install)
    assert Path(where.stdout.strip()).is_relative_to(site), where.stdout + where.stderr
