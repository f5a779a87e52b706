"""Fixtures shared by the whole suite.

- Every test gets its own ROS_DOMAIN_ID (autouse), reserved through the wheels'
  `domain_coordinator` so parallel or repeated runs on one machine cannot see each other,
  and exported in `os.environ`, so `rclpy.init()` in the test and every subprocess use it.
  The session holds one more for module- and session-scoped fixtures (set at start-up).
  Discovery is kept on this host (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST).
- `spawn_python` starts a Python subprocess from the same venv with that environment and
  lets a test wait for a line of its output, or for it to exit, each with a timeout.
- `wait_until` waits for any condition with a timeout (never sleep and hope).

Tests that use the ROS fixtures or live in test/ros are marked `ros` automatically. With
PREFERENCE_ADVICE_STRICT_ROS=1 (set by .ci/run) any skip or xfail fails, a test's or a whole
module's or folder's at collection (importorskip at module level): CI must run everything
(test/test_strict_ci.py runs pytest on small modules to show it).

Tests that start the project's nodes are marked `live` (by hand, or through `start_robot`).
Every node appends the test that started it to a witness file (nodes/running.py), so in
strict mode the marks are checked against what ran: a test that started a node must be
marked, and a module whose tests are marked must have started one. The number of `live`
tests collected, before any -k or -m deselection, goes to $PREFERENCE_ADVICE_LIVE_COLLECTED
when set: .ci/run requires that many to have run.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

import domain_coordinator
import pytest
import warm_kernels
from hypothesis import settings
from output_lines import LineProcess

REPO = Path(__file__).resolve().parent.parent
# The interpreter running pytest is the venv's; subprocesses use the same one.
PYTHON = sys.executable
ROS_FIXTURES = frozenset({'spawn_python', 'ros_env', 'graph', 'start_robot'})
ROS_DIR = Path(__file__).resolve().parent / 'ros'
STRICT_ENV = 'PREFERENCE_ADVICE_STRICT_ROS'
STRICT_ROS = os.environ.get(STRICT_ENV, '') not in ('', '0')
NO_WARMUP_ENV = 'PREFERENCE_ADVICE_TEST_NO_WARMUP'
#: nodes/running.py WITNESS_ENV: the file every node started in a test appends its test to.
WITNESS_ENV = 'PREFERENCE_ADVICE_NODE_WITNESS'
LIVE_COLLECTED_ENV = 'PREFERENCE_ADVICE_LIVE_COLLECTED'
#: Fixtures that start one of the project's nodes: their tests are `live` without a mark.
LIVE_FIXTURES = frozenset({'start_robot'})
_LIVE_RAN: set[str] = set()  # node ids of `live` tests that ran (controller side)
_OWN_WITNESS: list[str] = []  # the witness file this process made


# No wall-clock deadline on property tests: the first example of a test pays numba's loading
# (or, in a fresh clone, compiling) of the kernels, and this suite asserts behaviour, not speed.
settings.register_profile('suite', deadline=None)
settings.load_profile('suite')


class _SessionSelector:
    """Hands out domain IDs 1..100 round-robin across the session.

    domain_coordinator's default selector starts at 1 on every call, so consecutive tests
    would share an ID and a lingering participant of one test could reach the next. Starting
    at a per-process offset also spreads concurrent runs apart.
    """

    def __init__(self) -> None:
        self._next = os.getpid() % 100

    def __call__(self) -> int:
        value = self._next % 100 + 1
        self._next += 1
        return value


_SELECTOR = _SessionSelector()
_SESSION_DOMAIN = contextlib.ExitStack()


def pytest_configure(config: pytest.Config) -> None:
    """Reserve the session's domain, for anything started outside a test function."""
    domain = _SESSION_DOMAIN.enter_context(domain_coordinator.domain_id(selector=_SELECTOR))
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    if not os.environ.get('PYTEST_XDIST_WORKER'):
        # One witness file for the session; xdist's workers and every process they start
        # inherit the variable.
        fd, witness = tempfile.mkstemp(prefix='preference-advice-witness-', suffix='.log')
        os.close(fd)
        os.environ[WITNESS_ENV] = witness
        _OWN_WITNESS.append(witness)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.pop('ROS_LOCALHOST_ONLY', None)
    os.environ.pop('ROS_STATIC_PEERS', None)


def pytest_unconfigure(config: pytest.Config) -> None:
    """Release the session's domain; remove the session's witness file."""
    _SESSION_DOMAIN.close()
    for path in _OWN_WITNESS:
        with contextlib.suppress(OSError):
            os.unlink(path)


@pytest.fixture(autouse=True, scope='session')
def _arena_kernels_compiled() -> None:
    """Compile the arena's and the core's numba kernels once, before any test starts a node.

    numba caches them next to the module; a fresh clone compiles on first use (about 10 s of
    CPU), which every node process starting at once would otherwise pay in parallel, within
    its start-up timeout (warm_kernels.py; ros_user.py does the same for the colcon install
    tree, whose modules have caches of their own). A pytest run inside a test
    (test_strict_ci.py's probes) starts no node and skips it (NO_WARMUP_ENV).
    """
    if os.environ.get(NO_WARMUP_ENV):
        return
    # pytest-xdist's workers start at different parts, each under its lock (warm_kernels.py).
    warm_kernels.warm(warm_kernels.parts_for_worker(os.environ.get('PYTEST_XDIST_WORKER')),
                      REPO / 'build' / 'warm-locks')


@pytest.fixture(autouse=True)
def ros_domain_id(monkeypatch: pytest.MonkeyPatch) -> Iterator[int]:
    """Reserve a ROS_DOMAIN_ID for this test and export it; released after the test."""
    with domain_coordinator.domain_id(selector=_SELECTOR) as domain:
        monkeypatch.setenv('ROS_DOMAIN_ID', str(domain))
        monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        monkeypatch.delenv('ROS_LOCALHOST_ONLY', raising=False)
        monkeypatch.delenv('ROS_STATIC_PEERS', raising=False)
        yield domain


@pytest.fixture
def ros_env(ros_domain_id: int) -> dict[str, str]:
    """The environment for a ROS subprocess of this test (its own domain, unbuffered)."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(ros_domain_id)
    env['PYTHONUNBUFFERED'] = '1'
    return env


def wait_until(
    condition: Callable[[], object],
    timeout: float,
    what: str = 'condition',
    interval: float = 0.01,
) -> object:
    """Poll `condition` until it returns something truthy; return that.

    Raises:
        TimeoutError: After `timeout` seconds, naming `what`.
    """
    deadline = time.monotonic() + timeout
    while True:
        value = condition()
        if value:
            return value
        if time.monotonic() >= deadline:
            raise TimeoutError(f'timed out after {timeout:.1f} s waiting for {what}')
        time.sleep(interval)


@pytest.fixture(name='wait_until')
def wait_until_fixture() -> Callable[..., object]:
    """`wait_until(condition, timeout, what=..., interval=...)`; see the module function."""
    return wait_until


class PythonProcess(LineProcess):
    """A Python subprocess of the venv, its merged stdout/stderr collected line by line."""

    def __init__(self, args: Sequence[str], env: dict[str, str], cwd: Path) -> None:
        super().__init__([PYTHON, *args], env, cwd, 'process')
        self.name = f'process {self.pid}'


@pytest.fixture
def spawn_python(ros_env: dict[str, str]) -> Iterator[Callable[..., PythonProcess]]:
    """Start Python subprocesses in this test's ROS domain; all are stopped after the test.

    Call it as `spawn_python('path/to/script.py', 'arg', env={'EXTRA': '1'}, cwd=...)` or
    `spawn_python('-c', code)`; `env` entries are added to the test's ROS environment.
    """
    started: list[PythonProcess] = []

    def spawn(*args: str | os.PathLike[str], env: dict[str, str] | None = None,
              cwd: Path | None = None) -> PythonProcess:
        process = PythonProcess([os.fspath(a) for a in args], {**ros_env, **(env or {})},
                                cwd or REPO)
        started.append(process)
        return process

    yield spawn
    for process in started:
        process.stop()


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Mark every test that uses the ROS fixtures or lives in test/ros as `ros`, and the
    tests that start nodes as `live`; count the `live` ones.

    The marks are also JUnit properties (marker=ros, marker=live), so that .ci/run can count
    the tests that ran. First of the hooks: the count is taken before -k or -m deselects.
    """
    live = 0
    for item in items:
        fixtures = getattr(item, 'fixturenames', ())
        if ROS_FIXTURES.intersection(fixtures) or ROS_DIR in Path(item.path).parents:
            item.add_marker(pytest.mark.ros)
            item.user_properties.append(('marker', 'ros'))
        # launch_testing's items run a launch but do not carry their module's pytestmark.
        if ((LIVE_FIXTURES.intersection(fixtures) or item.get_closest_marker('launch_test'))
                and item.get_closest_marker('live') is None):
            item.add_marker(pytest.mark.live)
        if item.get_closest_marker('live') is not None:
            item.user_properties.append(('marker', 'live'))
            live += 1
    target = os.environ.get(LIVE_COLLECTED_ENV)
    if target:  # every xdist worker collects the same items: the same number
        Path(target).write_text(f'{live}\n', encoding='utf-8')


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    """Remember the `live` tests that ran (under xdist, on the controller too)."""
    if report.when == 'call' and not report.skipped and 'live' in report.keywords:
        _LIVE_RAN.add(report.nodeid)


def _witnessed() -> dict[str, set[str]]:
    """Test node id -> names of the nodes it started, from the witness file."""
    started: dict[str, set[str]] = {}
    path = os.environ.get(WITNESS_ENV)
    if path and Path(path).is_file():
        for line in Path(path).read_text(encoding='utf-8').splitlines():
            test, _, node = line.partition('\t')
            test = test.rsplit(' (', 1)[0]  # 'path::name (call)' -> 'path::name'
            if test:
                started.setdefault(test, set()).add(node)
    return started


def live_mark_errors(live_ran: set[str], started: dict[str, set[str]]) -> list[str]:
    """Where the `live` marks and the nodes that were started disagree."""
    errors = [f'{test} started {", ".join(sorted(nodes))} but is not marked live'
              for test, nodes in sorted(started.items()) if test not in live_ran]
    started_in = {test.split('::', 1)[0] for test in started}
    errors += [f'{module}: its tests are marked live but none started a node'
               for module in sorted({test.split('::', 1)[0] for test in live_ran})
               if module not in started_in]
    return errors


def pytest_sessionfinish(session: pytest.Session) -> None:
    """In strict mode, on the controller: the `live` marks must match the nodes started."""
    if (not STRICT_ROS or os.environ.get('PYTEST_XDIST_WORKER') or not _LIVE_RAN
            or session.config.option.collectonly):
        return
    errors = live_mark_errors(_LIVE_RAN, _witnessed())
    if errors:
        reporter = session.config.pluginmanager.get_plugin('terminalreporter')
        for error in errors:
            if reporter is not None:
                reporter.write_line(f'live marks: {error}', red=True)
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


def _reason(longrepr: object) -> str:
    return str(longrepr[2] if isinstance(longrepr, tuple) else longrepr)


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector: pytest.Collector):
    """In strict mode (CI), a module or folder skipped at collection fails.

    `pytest.importorskip` at module level (or in a folder's conftest.py) skips the whole
    module or folder before a single test exists, so the per-test rule below never sees it:
    if rclpy stopped importing, every ROS test would vanish with CI green.
    """
    outcome = yield
    report = outcome.get_result()
    if STRICT_ROS and report.skipped:
        report.outcome = 'failed'
        report.longrepr = (f'{collector.nodeid or collector.path}: skipped at collection with '
                           f'{STRICT_ENV}=1 (CI must run every test): {_reason(report.longrepr)}')


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo[None]):
    """In strict mode (CI), turn a skipped, xfailed or xpassed test into a failure."""
    outcome = yield
    report = outcome.get_result()
    if not STRICT_ROS:
        return
    if hasattr(report, 'wasxfail'):  # xfail (reported as skipped) or xpass (as passed)
        reason = report.wasxfail or 'marked xfail'
        report.outcome = 'failed'
        report.longrepr = f'test xfailed or xpassed with {STRICT_ENV}=1: {reason}'
        del report.wasxfail
    elif report.skipped:
        report.outcome = 'failed'
        report.longrepr = f'test skipped with {STRICT_ENV}=1: {_reason(report.longrepr)}'
