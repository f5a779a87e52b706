"""Helpers of the tests that drive the project as a ROS user does (issue 10).

- `colcon_install()`: `colcon build` of this repository into a workspace kept between runs
  (build/ros_user/), rebuilding only the packages whose files changed (a stamp per package,
  keyed on the content of its files), under a file lock.
- `user_env(...)`: the environment of `source install/setup.bash`, plus the venv on
  AMENT_PREFIX_PATH and PATH (the ros2 tools live in the venv, see
  ../shared/ros2-tools/README.md), in a ROS domain of the test's choosing.
- `Readme`: the shell commands of README.md's fenced blocks, so that tests run exactly what
  the README says.
- `Shell`: one command in its own process group, as in a terminal (Ctrl-C reaches the whole
  group), its output collected line by line.
- `embedded_runs(...)`: the embedded backend's runs.csv for the same settings.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import os
import random
import re
import shlex
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

import domain_coordinator
import pytest
from output_lines import LineProcess

REPO = Path(__file__).resolve().parents[2]
VENV = Path(sys.prefix)
WORKSPACE = REPO / 'build' / 'ros_user'
README = REPO / 'README.md'
ROS2 = VENV / 'bin' / 'ros2'

#: The files each colcon package is built from (relative to the repository).
PACKAGES = {
    'preference_advice_interfaces': ('msg_schemas',),
    'preference_advice_ros': ('setup.py', 'setup.cfg', 'package.xml', 'resource',
                              'preference_advice_ros', 'config', 'launch'),
}


#: Why a test that needs ros2cli, launch or launch_testing skipped (a failure under
#: PREFERENCE_ADVICE_STRICT_ROS): they are not wheels, and a plain clone has no ../shared.
ROS2_TOOLS_MISSING = ('the real ros2 tools (ros2cli, launch, launch_testing) are not in this '
                      'venv: `make test` (or `make ros2-tools`) installs them from '
                      '../shared/ros2-tools when that folder is there; ROS2_TOOLS=DIR elsewhere')


def need_ros2_tools() -> None:
    """Skip (a failure under PREFERENCE_ADVICE_STRICT_ROS) without the real ros2 tools."""
    if not ROS2.is_file():
        pytest.skip(f'no {ROS2}: {ROS2_TOOLS_MISSING}')


def _files(paths: Sequence[str]) -> list[Path]:
    files = []
    for name in paths:
        path = REPO / name
        if path.is_file():
            files.append(path)
        else:
            files += sorted(p for p in path.rglob('*') if p.is_file()
                            and '__pycache__' not in p.parts and p.suffix != '.pyc')
    return files


def _key(files: Sequence[Path]) -> str:
    digest = hashlib.sha256()
    for path in files:
        digest.update(str(path.relative_to(REPO)).encode() + b'\0' + path.read_bytes() + b'\0')
    return digest.hexdigest()[:20]


def colcon_env() -> dict[str, str]:
    """The environment colcon builds in: the venv's ament/rosidl modules, no other prefix."""
    env = {k: v for k, v in os.environ.items()
           if k not in ('COLCON_PREFIX_PATH', 'AMENT_PREFIX_PATH', 'CMAKE_PREFIX_PATH',
                        'PYTHONPATH')}
    env.update(AMENT_PREFIX_PATH=str(VENV), CMAKE_PREFIX_PATH=str(VENV),
               PATH=f'{VENV / "bin"}{os.pathsep}{os.environ["PATH"]}')
    # colcon otherwise passes `-l <cpus>` to make, which runs one job at a time whenever
    # the (shared) machine's load is above its core count.
    env['MAKEFLAGS'] = f'-j{len(os.sched_getaffinity(0))}'
    return env


def colcon_install(workspace: Path = WORKSPACE) -> tuple[Path, list[str]]:
    """Build what changed since the last build; return (install folder, packages built).

    A package is rebuilt from scratch when the list of its files changed (a stale build
    would keep a deleted module or interface), incrementally when only contents changed.

    Raises:
        AssertionError: If colcon fails, with its output.
    """
    workspace.mkdir(parents=True, exist_ok=True)
    with open(workspace / '.lock', 'a+', encoding='utf-8') as lock:
        fcntl.flock(lock.fileno(), fcntl.LOCK_EX)  # one build at a time per checkout
        stamps = workspace / 'stamps'
        stamps.mkdir(exist_ok=True)
        todo, keys = [], {}
        for package, paths in PACKAGES.items():
            files = _files(paths)
            listing = _key([]) + '\n'.join(str(f.relative_to(REPO)) for f in files)
            keys[package] = (_key(files), hashlib.sha256(listing.encode()).hexdigest()[:20])
            stamp = stamps / package
            old = stamp.read_text().split() if stamp.is_file() else []
            installed = (workspace / 'install' / package / 'share' / package).is_dir()
            if old != list(keys[package]) or not installed:
                todo.append(package)
                if len(old) != 2 or old[1] != keys[package][1]:
                    for part in ('build', 'install'):
                        subprocess.run(['rm', '-rf', str(workspace / part / package)],
                                       check=True)
        if todo:
            command = [
                str(VENV / 'bin' / 'colcon'), '--log-base', str(workspace / 'log'), 'build',
                # colcon finds a package at a folder and does not look inside it: name both.
                '--base-paths', str(REPO), str(REPO / 'msg_schemas'),
                '--build-base', str(workspace / 'build'),
                '--install-base', str(workspace / 'install'),
                '--packages-select', *todo,
                '--event-handlers', 'console_direct-', 'console_cohesion+',
                '--cmake-args', f'-DPython3_EXECUTABLE={VENV / "bin" / "python"}',
                '-DBUILD_TESTING=OFF',
            ]
            result = subprocess.run(command, cwd=workspace, env=colcon_env(),
                                    capture_output=True, text=True, timeout=900)
            assert result.returncode == 0, (
                f'colcon build failed:\n{result.stdout}\n{result.stderr}')
            assert f'Summary: {len(todo)} package' in result.stdout, result.stdout
            for package in todo:
                (stamps / package).write_text(' '.join(keys[package]) + '\n')
        _warm_install(workspace / 'install', stamps / 'warm', ' '.join(
            ' '.join(key) for key in keys.values()))
    return workspace / 'install', todo


def _warm_install(install: Path, stamp: Path, key: str) -> None:
    """Compile the install tree's own numba caches once per build (warm_kernels.py).

    Its modules are copies with caches of their own: otherwise the first nodes of a test
    would all compile at once, under load past a 10 s lockstep call.
    """
    if stamp.is_file() and stamp.read_text() == key:
        return
    seed_install_caches(install)
    result = subprocess.run([str(VENV / 'bin' / 'python'), str(REPO / 'test' / 'warm_kernels.py')],
                            env=user_env(install, 0), capture_output=True, text=True,
                            timeout=600)
    assert result.returncode == 0, f'warming the install tree failed:\n{result.stderr}'
    assert result.stdout.strip().startswith(str(install)), result.stdout  # the install's copy
    stamp.write_text(key)


def seed_install_caches(install: Path, source: Path = REPO / 'preference_advice_ros') -> int:
    """Copy the repository's numba caches into the install tree's copies; return the count.

    numba (0.68) keys a cache on the SHA-256 of its module's bytes and each function's
    bytecode, not on the path: where colcon's copy of a module has the module's bytes, the
    repository's cache (made by the suite's warm-up) loads there instead of compiling again.
    Anything else is left to numba, which compiles as before.
    """
    copied = 0
    for target in install.glob('preference_advice_ros/lib/python*/site-packages/'
                               'preference_advice_ros'):
        for cache in sorted(source.rglob('__pycache__/*.nb[ic]')):
            module = cache.parent.parent / (cache.name.split('.', 1)[0] + '.py')
            copy = target / module.relative_to(source)
            if module.is_file() and copy.is_file() and module.read_bytes() == copy.read_bytes():
                (copy.parent / '__pycache__').mkdir(exist_ok=True)
                shutil.copy2(cache, copy.parent / '__pycache__' / cache.name)
                copied += 1
    return copied


def user_env(install: Path, domain: int, *, discovery: str = 'LOCALHOST') -> dict[str, str]:
    """`source install/setup.bash`, then the venv after the install on AMENT_PREFIX_PATH."""
    base = {k: v for k, v in os.environ.items()
            if k not in ('PYTHONPATH', 'AMENT_PREFIX_PATH', 'COLCON_PREFIX_PATH',
                         'CMAKE_PREFIX_PATH', 'ROS_DOMAIN_ID', 'ROS_LOCALHOST_ONLY',
                         'ROS_STATIC_PEERS', 'PREFERENCE_ADVICE_ROS_ATTACH')}
    result = subprocess.run(['bash', '-c', f'source {shlex.quote(str(install))}/setup.bash '
                                           '&& env -0'],
                            env=base, capture_output=True, timeout=60, check=True)
    env = dict(item.split('=', 1) for item in result.stdout.decode().split('\0') if '=' in item)
    env['AMENT_PREFIX_PATH'] = f'{env["AMENT_PREFIX_PATH"]}{os.pathsep}{VENV}'
    env['PATH'] = f'{VENV / "bin"}{os.pathsep}{env["PATH"]}'
    env['ROS_DOMAIN_ID'] = str(domain)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = discovery
    # A terminal is line-buffered; a pipe is not. Unbuffered, lines arrive as they happen.
    env['PYTHONUNBUFFERED'] = '1'
    env['RCUTILS_LOGGING_BUFFERED_STREAM'] = '0'
    # The launches' temporary files (the team launch's parameter files) go to build/, not /tmp.
    tmp = WORKSPACE / 'tmp'
    tmp.mkdir(parents=True, exist_ok=True)
    env['TMPDIR'] = str(tmp)
    env.pop('_', None)
    return env


@contextlib.contextmanager
def reserved_domain() -> Iterator[int]:
    """A ROS_DOMAIN_ID for a module's team, away from the per-test ones (1..100)."""
    start = random.randrange(130)

    def select(state=[start]) -> int:  # noqa: B006 - a counter across calls
        state[0] += 1
        return 101 + state[0] % 130

    with domain_coordinator.domain_id(selector=select) as domain:
        yield domain


class Readme:
    """The shell commands of README.md's fenced code blocks, continuation lines joined."""

    def __init__(self, path: Path = README) -> None:
        self.text = path.read_text()
        self.commands: list[str] = []
        in_block = False
        pending = ''
        for line in self.text.splitlines():
            if line.startswith('```'):
                in_block = not in_block and line.strip() in ('```sh', '```bash')
                pending = ''
                continue
            if not in_block:
                continue
            line = pending + line.strip()
            if line.endswith('\\'):
                pending = line[:-1].rstrip() + ' '
                continue
            pending = ''
            if line and not line.startswith('#'):
                self.commands.append(line)

    def ros2_commands(self) -> list[str]:
        """Every `ros2 ...` command, without trailing comments."""
        return [_strip_comment(c) for c in self.commands if c.startswith('ros2 ')]

    def one(self, prefix: str) -> str:
        """The one command that starts with `prefix` (an error if none or several)."""
        found = [_strip_comment(c) for c in self.commands if c.startswith(prefix)]
        assert len(found) == 1, f'README.md: {len(found)} commands start with {prefix!r}'
        return found[0]

    def all(self, prefix: str) -> list[str]:
        """Every command that starts with `prefix`, in README order."""
        return [_strip_comment(c) for c in self.commands if c.startswith(prefix)]


def _strip_comment(command: str) -> str:
    """The command without a trailing ` # comment` (a '#' inside quotes is kept)."""
    quote = ''
    for i, char in enumerate(command):
        if quote:
            quote = '' if char == quote else quote
        elif char in '\'"':
            quote = char
        elif char == '#' and (i == 0 or command[i - 1].isspace()):
            return command[:i].rstrip()
    return command


def launch_arguments(command: str) -> dict[str, str]:
    """`name:=value` arguments of a `ros2 launch` or `-p name:=value` of a `ros2 run`."""
    return dict(token.split(':=', 1) for token in shlex.split(command)
                if ':=' in token and not token.startswith('__'))


class Shell(LineProcess):
    """A shell command in its own process group, its merged output collected by line."""

    def __init__(self, command: str, env: dict[str, str], cwd: Path, name: str = '',
                 prefix: Sequence[str] = ()) -> None:
        """Start `bash -c 'set -e; <prefix lines>; exec <command>'` in a new session."""
        self.command = command
        script = '\n'.join(['set -e', *prefix, f'exec {command}'])
        super().__init__(['bash', '-c', script], env, cwd, name or command.split()[0],
                         new_session=True)

    def ctrl_c(self) -> None:
        """What a terminal does on Ctrl-C: SIGINT to every process of the group."""
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.pid, signal.SIGINT)

    def group_alive(self) -> bool:
        """Whether any process of the group is still there."""
        # Reap the leader first: an exited but unreaped child still counts for killpg(0),
        # and every stop() would wait out all of its timeouts on a zombie.
        self.popen.poll()
        try:
            os.killpg(self.pid, 0)
        except ProcessLookupError:
            return False
        return True

    def stop(self, timeout: float = 10.0) -> None:
        """SIGINT, SIGTERM, then SIGKILL to the whole group, until none is left."""
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            if not self.group_alive():
                break
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.pid, sig)
            deadline = time.monotonic() + timeout
            while self.group_alive() and time.monotonic() < deadline:
                time.sleep(0.05)
        with contextlib.suppress(subprocess.TimeoutExpired):
            self.popen.wait(timeout)
        self._reader.join(timeout)


def run(command: str, env: dict[str, str], cwd: Path, timeout: float = 60,
        prefix: Sequence[str] = ()) -> subprocess.CompletedProcess[str]:
    """Run a short command through bash; return it with merged output in `stdout`."""
    script = '\n'.join(['set -e', *prefix, command])
    return subprocess.run(['bash', '-c', script], env=env, cwd=cwd, stdin=subprocess.DEVNULL,
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                          timeout=timeout, start_new_session=True)


def list_nodes(command: str, env: dict[str, str], cwd: Path,
               until: Callable[[list[str]], bool], timeout: float = 60) -> tuple[list[str], str]:
    """Run `ros2 node list` (`command`) until `until(names)` holds; return (names, output).

    The CLI's daemon starts with the call and discovers the graph over a few seconds, so one
    listing right after a team starts may hold only part of it. The last listing is returned
    when `timeout` runs out, for the caller's assertion to show.
    """
    deadline = time.monotonic() + timeout
    while True:
        listed = run(command, env, cwd)
        names = sorted(listed.stdout.split())
        if until(names) or time.monotonic() >= deadline:
            return names, listed.stdout
        time.sleep(0.5)


def embedded_runs(out: Path, experiments: Sequence[int], *, trials: int, runs: int,
                  max_iterations: int, seed: int | None = None) -> Path:
    """Run the embedded backend with these settings into `out`; return its folder of exps."""
    from preference_advice_ros.experiments.settings import load_settings, load_stats_settings
    from preference_advice_ros.experiments.suite import SuiteOptions, run_suite

    settings = load_settings().replace(seed=seed, trials=trials, max_iterations=max_iterations,
                                       runs_team=runs, runs_single=runs)
    run_suite(SuiteOptions(settings, tuple(experiments), out, 1, 'embedded',
                           load_stats_settings()), on_message=lambda _: None)
    return out


def process_gone(pid: int) -> bool:
    """Whether no process `pid` is left (one that exited but is a zombie still counts)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


def no_tracebacks(output: str) -> list[str]:
    """Lines that show a Python traceback or a crash (empty when there is none)."""
    bad = re.compile(r'Traceback \(most recent call last\)|Segmentation fault|'
                     r'exit code -11|exit code -6|KeyboardInterrupt|core dumped')
    return [line for line in output.splitlines() if bad.search(line)]
