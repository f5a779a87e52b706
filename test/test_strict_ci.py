"""Issue 11: strict CI is strict. pytest is run in a subprocess, with this suite's conftest as
a plugin, on small modules that skip (a test, a module at collection, a folder through its
conftest); with PREFERENCE_ADVICE_STRICT_ROS=1 each run must fail, without it pass. And
.ci/junit_counts.py counts the ROS tests that ran, which .ci/run requires to be above 0."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / '.ci'))
import junit_counts  # noqa: E402

MODULES = {
    'module': {'test_gone.py': """
        import pytest

        pytest.importorskip('no_such_module_for_the_strict_check')


        def test_never_collected():
            pass
        """},
    'folder': {'sub/conftest.py': """
        import pytest

        pytest.importorskip('no_such_module_for_the_strict_check')
        """, 'sub/test_inside.py': """
        def test_never_collected():
            pass
        """},
    'test': {'test_skips.py': """
        import pytest


        def test_skips():
            pytest.skip('not here')
        """},
}


def _pytest(folder: Path, strict: bool, *extra: str) -> subprocess.CompletedProcess[str]:
    # The probes start no node: no kernel warm-up (conftest.py) in them.
    env = {**os.environ, 'PYTHONPATH': str(REPO / 'test'), 'PREFERENCE_ADVICE_TEST_NO_WARMUP': '1'}
    env.pop('PREFERENCE_ADVICE_STRICT_ROS', None)
    if strict:
        env['PREFERENCE_ADVICE_STRICT_ROS'] = '1'
    # The suite's conftest as a plugin; the folder's own files as the tests.
    return subprocess.run(
        [sys.executable, '-m', 'pytest', '-p', 'conftest', '-p', 'no:cacheprovider', '-q',
         '--rootdir', str(folder), '--confcutdir', str(folder), '-c', os.devnull, str(folder),
         *extra],
        cwd=folder, env=env, capture_output=True, text=True, timeout=120)


def _write(folder: Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        path = folder / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text))


@pytest.mark.parametrize('kind', sorted(MODULES))
def test_a_skip_fails_only_in_strict_mode(tmp_path, kind):
    _write(tmp_path, MODULES[kind])
    lax = _pytest(tmp_path, strict=False)
    assert lax.returncode in (0, 5), lax.stdout + lax.stderr  # 5: nothing collected
    assert 'skipped' in lax.stdout
    strict = _pytest(tmp_path, strict=True)
    assert strict.returncode not in (0, 5), strict.stdout + strict.stderr
    word = 'skipped at collection' if kind != 'test' else 'test skipped'
    assert f'{word} with PREFERENCE_ADVICE_STRICT_ROS=1' in strict.stdout, strict.stdout


def test_ci_counts_the_ros_tests_that_ran(tmp_path):
    _write(tmp_path, {'test_mixed.py': """
        import pytest


        def test_plain():
            pass


        def test_uses_ros(ros_env):
            assert ros_env['ROS_DOMAIN_ID']


        def test_ros_but_skipped(ros_env):
            pytest.skip('not here')
        """})
    report = tmp_path / 'junit.xml'
    result = _pytest(tmp_path, False, f'--junitxml={report}', '-o', 'junit_family=xunit1')
    assert result.returncode == 0, result.stdout + result.stderr
    assert junit_counts.counts(str(report)) == (2, 1)
    _write(tmp_path, {'test_mixed.py': 'def test_plain():\n    pass\n'})
    _pytest(tmp_path, False, f'--junitxml={report}', '-o', 'junit_family=xunit1')
    assert junit_counts.counts(str(report)) == (1, 0)  # .ci/run fails on this


def test_ci_sums_test_time_by_folder(tmp_path):
    report = tmp_path / 'junit.xml'
    report.write_text(
        '<testsuites><testsuite name="pytest">'
        '<testcase classname="test.ros.test_team" name="a" time="2.5"/>'
        '<testcase classname="test.ros.test_team.TestStop" name="b" time="1.0"/>'
        '<testcase classname="test.core.test_core_learner" name="c" time="0.25"/>'
        '<testcase classname="test.test_strict_ci" name="d" time="4"/>'
        '<testcase classname="test.test_strict_ci.TestProbe" name="e" time="1"/>'
        '</testsuite></testsuites>')
    assert junit_counts.folder_seconds(str(report)) == {'top': 5.0, 'ros': 3.5, 'core': 0.25}
