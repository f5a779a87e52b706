"""`colcon build` of the repository (this package + msg_schemas) works in the venv.

Builds into build/ros_user/ (test/ros/ros_user.py), the workspace the ROS-user tests share:
it is kept between runs and only packages whose files changed are rebuilt, so an unchanged
checkout costs no colcon run at all. It never touches the checkout's build/colcon or install/.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / 'ros'))
from ros_user import PACKAGES, colcon_install  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
SCRIPTS = ('preference-advice', 'robot_node', 'world_node', 'coordinator_node', 'monitor_node')
PY = f'python{sys.version_info.major}.{sys.version_info.minor}'


def _tree(folder: Path) -> set[str]:
    """The files under `folder`, as paths relative to it."""
    return {p.relative_to(folder).as_posix() for p in folder.rglob('*')
            if p.is_file() and '__pycache__' not in p.parts}


@pytest.fixture(scope='module')
def colcon_install_dir() -> Path:
    """Build what changed (nothing, usually); return the install folder."""
    install, _ = colcon_install()
    return install


@pytest.mark.slow
def test_an_unchanged_checkout_builds_nothing(colcon_install_dir: Path):
    install, built = colcon_install()
    assert install == colcon_install_dir
    assert built == []  # the stamps match the sources: no colcon run
    for package in PACKAGES:
        assert (install / package / 'share' / package / 'package.xml').is_file()


@pytest.mark.slow
def test_console_scripts_land_where_ros2_run_looks(colcon_install_dir: Path):
    lib = colcon_install_dir / 'preference_advice_ros' / 'lib' / 'preference_advice_ros'
    for name in SCRIPTS:
        script = lib / name
        assert script.is_file(), f'{script} missing; have {sorted(os.listdir(lib))}'
        assert os.access(script, os.X_OK)
        assert script.read_text().startswith('#!'), script


@pytest.mark.slow
def test_ament_index_share_and_interfaces_installed(colcon_install_dir: Path):
    share = colcon_install_dir / 'preference_advice_ros' / 'share'
    assert (share / 'ament_index' / 'resource_index' / 'packages' / 'preference_advice_ros'
            ).is_file()
    assert (share / 'preference_advice_ros' / 'package.xml').is_file()
    # Every file of config/, profiles and anchors included, lands in the share folder.
    installed = share / 'preference_advice_ros' / 'config'
    assert _tree(REPO / 'config') == _tree(installed)
    assert {'profiles/paper.yaml', 'profiles/rcisl.yaml'} <= _tree(installed)
    launches = {p.name for p in (REPO / 'launch').glob('*.py')}
    assert launches == {p.name for p in (share / 'preference_advice_ros' / 'launch').iterdir()}
    interfaces = (colcon_install_dir / 'preference_advice_interfaces' / 'lib' / PY
                  / 'site-packages' / 'preference_advice_interfaces')
    for kind in ('msg', 'srv'):
        stems = {p.stem for p in (REPO / 'msg_schemas' / kind).glob(f'*.{kind}')}
        assert (interfaces / kind / '__init__.py').is_file()
        exported = (interfaces / kind / '__init__.py').read_text()
        for stem in stems:
            assert f'import {stem}' in exported, f'{kind}/{stem} not generated'
    assert (colcon_install_dir / 'setup.bash').is_file()


@pytest.mark.slow
def test_installed_package_runs_from_the_install_tree_with_its_share_config(
        colcon_install_dir: Path):
    site = colcon_install_dir / 'preference_advice_ros' / 'lib' / PY / 'site-packages'
    prefix = colcon_install_dir / 'preference_advice_ros'
    env = dict(os.environ, PYTHONPATH=str(site), AMENT_PREFIX_PATH=str(prefix))
    script = colcon_install_dir / 'preference_advice_ros' / 'lib' / 'preference_advice_ros'
    result = subprocess.run(
        [str(script / 'preference-advice'), '--help'], capture_output=True, text=True,
        env=env, timeout=60, cwd=colcon_install_dir)
    assert result.returncode == 0, result.stderr
    assert 'usage: preference-advice' in result.stdout
    # Issue 10: an installed package finds config/ in its share folder (ament index), not
    # next to its modules (there is none in site-packages).
    code = ('import preference_advice_ros; from preference_advice_ros.config import '
            'config_dir; print(preference_advice_ros.__file__); print(config_dir())')
    where = subprocess.run(
        [sys.executable, '-c', code],
        capture_output=True, text=True, env=env, timeout=60, cwd=colcon_install_dir)
    module, config = where.stdout.split()
    assert Path(module).is_relative_to(site), where.stdout + where.stderr
    assert Path(config) == prefix / 'share' / 'preference_advice_ros' / 'config'


def test_the_install_tree_gets_the_numba_caches_of_identical_modules_only(tmp_path):
    from ros_user import seed_install_caches

    source = tmp_path / 'src' / 'preference_advice_ros'
    target = (tmp_path / 'install' / 'preference_advice_ros' / 'lib' / PY / 'site-packages'
              / 'preference_advice_ros')
    for folder in (source / 'world', target / 'world'):
        folder.mkdir(parents=True)
    for name, theirs in (('kernels.py', 'x = 1\n'), ('arena.py', 'y = 3\n')):
        (source / 'world' / name).write_text('x = 1\n' if name == 'kernels.py' else 'y = 2\n')
        (target / 'world' / name).write_text(theirs)
    caches = source / 'world' / '__pycache__'
    caches.mkdir()
    for name in ('kernels.step-299.py311.nbi', 'kernels.step-299.py311.1.nbc',
                 'arena.f-1.py311.nbi', 'kernels.cpython-311.pyc'):
        (caches / name).write_bytes(name.encode())
    assert seed_install_caches(tmp_path / 'install', source) == 2
    got = sorted(p.name for p in (target / 'world' / '__pycache__').iterdir())
    assert got == ['kernels.step-299.py311.1.nbc', 'kernels.step-299.py311.nbi']
    assert (target / 'world' / '__pycache__' / got[1]).read_bytes() == got[1].encode()
