"""Issue 11: strict CI is strict. pytest is run in a subprocess, with this suite's conftest as
a plugin, on small modules that skip (a test, a module at collection, a folder through its
conftest); with PREFERENCE_ADVICE_STRICT_ROS=1 each run must fail, without it pass. And
.ci/junit_counts.py counts the ROS tests that ran, which .ci/run requires to be above 0."""

from __future__ import annotations

import ast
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


def _pytest(folder: Path, strict: bool, *extra: str,
            env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    # The probes start no node: no kernel warm-up (conftest.py) in them. Each has a witness
    # file of its own (its conftest sets one when none is set).
    run_env = {**os.environ, 'PYTHONPATH': str(REPO / 'test'),
               'PREFERENCE_ADVICE_TEST_NO_WARMUP': '1'}
    for name in ('PREFERENCE_ADVICE_STRICT_ROS', 'PREFERENCE_ADVICE_NODE_WITNESS',
                 'PREFERENCE_ADVICE_LIVE_COLLECTED', 'PYTEST_XDIST_WORKER'):
        run_env.pop(name, None)
    run_env.update(env or {})
    if strict:
        run_env['PREFERENCE_ADVICE_STRICT_ROS'] = '1'
    # The suite's conftest as a plugin; the folder's own files as the tests.
    return subprocess.run(
        [sys.executable, '-m', 'pytest', '-p', 'conftest', '-p', 'no:cacheprovider', '-q',
         '--rootdir', str(folder), '--confcutdir', str(folder), '-c', os.devnull, str(folder),
         *extra],
        cwd=folder, env=run_env, capture_output=True, text=True, timeout=120)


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
    assert junit_counts.counts(str(report)) == (2, 1, 0)
    _write(tmp_path, {'test_mixed.py': 'def test_plain():\n    pass\n'})
    _pytest(tmp_path, False, f'--junitxml={report}', '-o', 'junit_family=xunit1')
    assert junit_counts.counts(str(report)) == (1, 0, 0)  # .ci/run fails on this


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


XFAILS = {
    'mark': """
        import pytest


        @pytest.mark.xfail(reason='not yet')
        def test_marked():
            assert False
        """,
    'call': """
        import pytest


        def test_calls_xfail():
            pytest.xfail('not here')
        """,
    'xpass': """
        import pytest


        @pytest.mark.xfail(reason='expected to fail')
        def test_passes_anyway():
            pass
        """,
}


@pytest.mark.parametrize('kind', sorted(XFAILS))
def test_an_xfail_or_xpass_fails_only_in_strict_mode(tmp_path, kind):
    _write(tmp_path, {'test_x.py': XFAILS[kind]})
    lax = _pytest(tmp_path, strict=False)
    assert lax.returncode == 0, lax.stdout + lax.stderr
    assert 'xfailed' in lax.stdout or 'xpassed' in lax.stdout, lax.stdout
    strict = _pytest(tmp_path, strict=True)
    assert strict.returncode == 1, strict.stdout + strict.stderr
    assert 'xfailed or xpassed with PREFERENCE_ADVICE_STRICT_ROS=1' in strict.stdout


# A node's start as nodes/running.py records it, without starting one.
NODE_START = """
from preference_advice_ros.nodes.running import witness
"""


def test_live_marks_are_checked_against_the_nodes_started(tmp_path):
    _write(tmp_path, {'test_honest.py': NODE_START + """
import pytest


@pytest.mark.live
def test_starts_a_node():
    witness('robot_node')
""", 'test_plain.py': """
def test_starts_nothing():
    pass
"""})
    assert _pytest(tmp_path, strict=True).returncode == 0
    _write(tmp_path, {'test_unmarked.py': NODE_START + """
def test_starts_a_node_unmarked():
    witness('world_node')
""", 'test_liar.py': """
import pytest


@pytest.mark.live
def test_claims_but_starts_nothing():
    pass
"""})
    strict = _pytest(tmp_path, strict=True)
    assert strict.returncode == 1, strict.stdout + strict.stderr
    assert ('live marks: test_unmarked.py::test_starts_a_node_unmarked started world_node but '
            'is not marked live') in strict.stdout, strict.stdout
    assert 'live marks: test_liar.py: its tests are marked live but none started a node' \
        in strict.stdout, strict.stdout
    assert 'test_honest' not in strict.stdout.split('live marks:', 1)[1].split('\n')[0]
    assert _pytest(tmp_path, strict=False).returncode == 0  # only CI checks the marks


def test_live_tests_are_counted_before_deselection(tmp_path):
    _write(tmp_path, {'test_counted.py': NODE_START + """
import pytest


@pytest.mark.live
def test_one():
    witness('robot_node')


@pytest.mark.live
def test_two():
    witness('robot_node')


def test_plain():
    pass
"""})
    report, collected = tmp_path / 'junit.xml', tmp_path / 'live.txt'
    env = {'PREFERENCE_ADVICE_LIVE_COLLECTED': str(collected)}
    _pytest(tmp_path, False, f'--junitxml={report}', '-o', 'junit_family=xunit1', env=env)
    assert collected.read_text() == '2\n'
    assert junit_counts.counts(str(report)) == (3, 0, 2)
    _pytest(tmp_path, False, f'--junitxml={report}', '-o', 'junit_family=xunit1', '-k',
            'not test_two', env=env)
    assert collected.read_text() == '2\n'  # still both: .ci/run sees one missing
    assert junit_counts.counts(str(report)) == (2, 0, 1)


def _bare_returns(path: Path, root: Path = REPO) -> list[str]:
    """`file:line` of each bare `return` in a test function's own body (not nested defs)."""
    found = []

    def visit(node: ast.AST, in_test: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                visit(child, child.name.startswith('test_') and not in_test)
            elif isinstance(child, (ast.Lambda, ast.ClassDef)):
                visit(child, False)
            else:
                if in_test and isinstance(child, ast.Return) and child.value is None:
                    found.append(f'{path.relative_to(root)}:{child.lineno}')
                visit(child, in_test)

    visit(ast.parse(path.read_text(encoding='utf-8')), False)
    return found


def test_no_test_returns_early_without_asserting():
    # A test that returns because something is missing passes in CI without testing it;
    # it must skip (a failure in strict mode) or assert.
    found = [hit for path in sorted((REPO / 'test').rglob('test_*.py'))
             for hit in _bare_returns(path)]
    assert found == []


def test_the_early_return_check_finds_one(tmp_path):
    probe = tmp_path / 'test_early.py'
    probe.write_text(textwrap.dedent("""
        def test_gives_up():
            if True:
                return
            assert False


        def test_fine():
            def helper():
                return
            helper()


        class TestGroup:
            def test_method_gives_up(self):
                return
        """), encoding='utf-8')
    assert _bare_returns(probe, tmp_path) == ['test_early.py:4', 'test_early.py:16']
