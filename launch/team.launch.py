"""Launch a preference_advice_ros team on a full ROS 2 Jazzy install.

    ros2 launch preference_advice_ros team.launch.py robots:='S-NR F-NR S-R F-R' exp:=2 \
        trials:=1 runs:=2

Starts world_node, one robot_node per robot in /robot_<i> and, when `exp` is given,
coordinator_node; the launch ends when the coordinator is done, with exit code 0 when the
experiments succeeded and 1 when they failed. Without `exp` the world and the robots stay up
for a coordinator, the monitor or calls made by hand, until Ctrl-C.

A robot or the world that dies is started again after `respawn_delay` seconds (the
coordinator then rolls the team back to the last completed run and replays), at most
`respawn_max` times per node. A node that refuses to start (exit code 2: a bad parameter, or
its name already taken by another team in this ROS_DOMAIN_ID) is not restarted: the launch
says why, once, and stops with exit code 1. So does a node that keeps dying right after it
starts.
`ros2 launch ... --show-args` lists every argument with its default.

A SIGTERM to `ros2 launch` (what `timeout`, systemd and `docker stop` send) stops the team as
a Ctrl-C does: every node gets a SIGINT and ends cleanly, the launch's files are removed, and
`ros2 launch` then ends by the same SIGTERM (exit status 143 in a shell). A coordinator
stopped on its own by a signal, the launch still running, is a failure: exit code 1.
"""

import atexit
import logging
import os
import shutil
import signal
import sys
import tempfile
import threading
import time
from pathlib import Path

import launch.logging
import yaml
from ament_index_python.packages import get_package_share_directory
from launch.actions import (
    DeclareLaunchArgument,
    LogInfo,
    OpaqueFunction,
    RegisterEventHandler,
    Shutdown,
)
from launch.event_handlers import OnProcessExit, OnProcessStart, OnShutdown
from launch.events import Shutdown as ShutdownEvent
from launch.substitutions import LaunchConfiguration
from launch.utilities.signal_management import AsyncSafeSignalManager
from launch_ros.actions import Node

from launch import LaunchDescription

ROBOT_TYPES = ('S-NR', 'F-NR', 'S-R', 'F-R')
PACKAGE = 'preference_advice_ros'
#: Exit code of a node that refused to start (nodes/parameters.py EXIT_BAD_PARAMETER).
EXIT_REFUSED = 2
#: A node that dies this soon after starting, this many times in a row, is crash-looping.
QUICK_EXIT_S = 10.0
QUICK_EXITS = 3
#: Exit codes of a node stopped by SIGINT or SIGTERM (its own 128 + n, or killed by it).
STOPPED_BY_SIGNAL = frozenset({130, 143, -signal.SIGINT, -signal.SIGTERM})


def _config() -> str:
    return os.path.join(get_package_share_directory(PACKAGE), 'config')


def _settings() -> dict:
    """config/experiments.yaml's suite settings, to show the defaults `0` stands for."""
    try:
        with open(os.path.join(_config(), 'experiments.yaml'), encoding='utf-8') as handle:
            return (yaml.safe_load(handle) or {}).get('suite', {}) or {}
    except (OSError, yaml.YAMLError):
        return {}


class _Watch:
    """Restarts and exits of one node: refusals and crash loops stop the launch, once."""

    def __init__(self, label: str, respawn_max: int) -> None:
        self.label = label
        self.respawn_max = respawn_max
        self.exits = 0
        self.quick = 0
        self.started = time.monotonic()

    def on_start(self, event, context):  # noqa: ANN001, ANN201, ARG002 - launch API
        self.started = time.monotonic()

    def on_exit(self, event, context):  # noqa: ANN001, ANN201 - launch API
        if context.is_shutdown:
            return None
        code = event.returncode
        self.exits += 1
        quick = time.monotonic() - self.started < QUICK_EXIT_S
        self.quick = self.quick + 1 if quick else 0
        if code == EXIT_REFUSED:
            why = (f'{self.label} refused to start (exit code {EXIT_REFUSED}; its reason is '
                   'printed above); not restarting it, stopping the launch')
        elif self.quick >= QUICK_EXITS:
            why = (f'{self.label} died {self.quick} times in a row within {QUICK_EXIT_S:g} s '
                   f'of starting (last exit code {code}); not restarting it, stopping the '
                   'launch (its first error is printed above)')
        elif self.exits > self.respawn_max:
            why = (f'{self.label} died {self.exits} times (last exit code {code}), more than '
                   f'respawn_max:={self.respawn_max}; stopping the launch')
        else:
            return LogInfo(msg=f'{self.label} exited with code {code}; restarting it '
                               f'({self.exits} of at most {self.respawn_max})')
        # Raised, the reason is logged once and `ros2 launch` stops with exit code 1.
        raise RuntimeError(why)


def _coordinator_done(event, context):  # noqa: ANN001, ANN202 - launch API
    """The experiments are over: stop the team; a failure makes `ros2 launch` exit 1."""
    if context.is_shutdown or _SIGNALS.received:
        return None  # the launch itself was interrupted: the coordinator's 130 is expected
    if event.returncode == EXIT_REFUSED:
        # Whichever node of a second team sees the first one's first refuses; say it alike.
        raise RuntimeError(f'coordinator_node refused to start (exit code {EXIT_REFUSED}; its '
                           'reason is printed above); not restarting it, stopping the launch')
    if event.returncode in STOPPED_BY_SIGNAL:
        raise RuntimeError(f'coordinator_node was stopped by a signal (exit code '
                           f'{event.returncode}) before the experiments were done; stopping '
                           'the launch (completed trials are kept)')
    if event.returncode != 0:
        # An exception in an event handler is how a launch file makes `ros2 launch` exit 1.
        raise RuntimeError(f'the experiments failed: coordinator_node exited with code '
                           f'{event.returncode} (its error is printed above)')
    return Shutdown(reason='experiments done')


class _ParameterFiles:
    """The launch's own parameter files, in one temporary folder removed when it ends.

    launch_ros writes a dict of parameters to a temporary file it never removes (one
    /tmp/launch_params_* per node and launch). A path is passed on as it is, so the values
    go to files here; they must outlive every respawn, so they go when the launch shuts down.
    """

    def __init__(self) -> None:
        self.folder = Path(tempfile.mkdtemp(prefix='preference_advice_launch_'))

    def write(self, name: str, values: dict) -> Path:
        """A parameter file giving `values` to the node of this process ('/**')."""
        path = self.folder / f'{name}.yaml'
        plain = {k: list(v) if isinstance(v, tuple) else v for k, v in values.items()}
        path.write_text(yaml.safe_dump({'/**': {'ros__parameters': plain}}), encoding='utf-8')
        return path

    def remove(self, event, context):  # noqa: ANN001, ANN201, ARG002 - launch API
        shutil.rmtree(self.folder, ignore_errors=True)


def _team(context):  # noqa: ANN001, ANN202 - launch API
    """Build the team's nodes from the launch arguments."""
    def arg(name: str) -> str:
        return LaunchConfiguration(name).perform(context)

    _SIGNALS.context = context

    robots = arg('robots').split()
    if not robots:
        raise ValueError('robots: give at least one robot type, e.g. robots:=S-NR')
    for robot_type in robots:
        if robot_type not in ROBOT_TYPES:
            raise ValueError(f'robots: {robot_type!r} is not one of {" ".join(ROBOT_TYPES)}')
    delay = float(arg('respawn_delay'))
    respawn_max = int(arg('respawn_max'))
    config = _config()
    team_file = os.path.join(config, 'team.yaml')
    # The profile's and --set's values reach every node as parameters (as the
    # `preference-advice team` launcher does); a bad one stops the launch with its message.
    from preference_advice_ros.profiles import LEARNING_SECTIONS, load_configuration

    profile = arg('profile')
    sets = arg('set').split()
    changed = {k: v for k, (v, _) in load_configuration(profile, sets).changed().items()}
    learning = {k: v for k, v in changed.items() if k.split('.', 1)[0] in LEARNING_SECTIONS}
    arena = {k: v for k, v in changed.items() if k.startswith('arena.')}
    common = {'output': 'screen', 'respawn': respawn_max > 0, 'respawn_delay': delay,
              'respawn_max_retries': respawn_max}
    experiments = [int(e) for e in arg('exp').replace(',', ' ').split()]
    coordinator_values = {
        'experiments': experiments, 'runs': int(arg('runs')), 'trials': int(arg('trials')),
        'seed': int(arg('seed')), 'max_iterations': int(arg('max_iterations')),
        'out': os.path.abspath(os.path.expanduser(arg('out'))),  # from where launch started
        'profile': profile, 'set': sets or ['']}
    # Every argument is read: from here on nothing raises before the files' clean-up is set.
    files = _ParameterFiles()
    actions = [RegisterEventHandler(OnShutdown(on_shutdown=files.remove))]
    nodes = [Node(package=PACKAGE, executable='world_node', name='world_node',
                  parameters=[os.path.join(config, 'world_node.yaml'), team_file,
                              files.write('world_node', {'robot_types': robots, **arena})],
                  **common)]
    for i, robot_type in enumerate(robots):
        nodes.append(Node(
            package=PACKAGE, executable='robot_node', name='robot_node',
            namespace=f'robot_{i}',
            parameters=[os.path.join(config, 'robot_node.yaml'), team_file,
                        files.write(f'robot_{i}', {'robot_id': i, 'robot_type': robot_type,
                                                   'team_size': len(robots), **learning})],
            **common))
    for node, label in zip(nodes, ['world_node', *(f'robot_{i}' for i in range(len(robots)))],
                           strict=True):
        watch = _Watch(label, respawn_max)
        actions += [node,
                    RegisterEventHandler(OnProcessStart(target_action=node,
                                                        on_start=watch.on_start)),
                    RegisterEventHandler(OnProcessExit(target_action=node,
                                                       on_exit=watch.on_exit))]
    if experiments:
        coordinator = Node(
            package=PACKAGE, executable='coordinator_node', name='coordinator_node',
            output='screen',
            parameters=[files.write('coordinator_node', coordinator_values)])
        actions += [coordinator, RegisterEventHandler(OnProcessExit(
            target_action=coordinator, on_exit=_coordinator_done))]
    return actions


class _Signals:
    """SIGINT and SIGTERM of the `ros2 launch` process: both stop the team cleanly.

    Ctrl-C: launch reads SIGINT from a wakeup fd, but leaves Python's default handler in
    place, which also raises KeyboardInterrupt into whatever task runs at that instant. With
    two quick Ctrl-C presses it landed in the SIGINT-to-SIGTERM timer of a node: that task
    died, never completed, and `ros2 launch` never ended. A handler that only records the
    signal keeps the wakeup fd (it is written for any Python-level handler) and drops the
    stray exception.

    SIGTERM: Jazzy's launch installs no Python handler for it, so the default action killed
    `ros2 launch` at once and left every node running (ros2/launch#666); and once a handler
    is installed, launch's own reaction cancels its run without stopping a process. So the
    launch's signal manager is told to treat SIGTERM as a shutdown that sends each node a
    SIGINT (a Ctrl-C that reached only the launch), and when the launch has cleaned up, the
    process ends by the same SIGTERM, so its parent sees what happened (status 143).
    """

    def __init__(self) -> None:
        self.received: int | None = None
        self.context = None  # the LaunchContext, once the team is built
        self._manager = None

    def install(self) -> None:
        """Install the handlers (main thread of a running launch only; else nothing)."""
        if threading.current_thread() is not threading.main_thread():
            return
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            signal.signal(signal.SIGINT, self._record)
        # The manager of the running LaunchService; None for --show-args or outside a run.
        manager = self._running_manager()
        if manager is None or signal.getsignal(signal.SIGTERM) is self._record:
            return
        self._manager = manager
        manager.handle(signal.SIGTERM, self._on_sigterm)
        signal.signal(signal.SIGTERM, self._record)
        atexit.register(self._end_by_sigterm)

    def _record(self, signum: int, frame: object) -> None:  # noqa: ARG002 - signal API
        if signum == signal.SIGTERM and self._manager is not self._running_manager():
            # The launch is over (this process goes on, e.g. launch_testing's pytest): a
            # SIGTERM ends it at once, as it would without this handler.
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
            os.kill(os.getpid(), signal.SIGTERM)
        self.received = self.received or signum

    @staticmethod
    def _running_manager() -> AsyncSafeSignalManager | None:
        # Private in launch 3.4 (the manager is a local of LaunchService); read, not changed.
        return getattr(AsyncSafeSignalManager, '_AsyncSafeSignalManager__current', None)

    def _on_sigterm(self, signum: int) -> None:
        """In launch's event loop: stop every node as a Ctrl-C would, once."""
        if self.context is None or self.context.is_shutdown:
            return
        launch.logging.get_logger('launch').warning(
            'SIGTERM: stopping every node as a Ctrl-C would (SIGINT to each)')
        self.context.emit_event_sync(ShutdownEvent(reason='SIGTERM', due_to_sigint=False))

    def _end_by_sigterm(self) -> None:
        """At exit, after a SIGTERM: end by it, so the parent reads 'terminated' (143)."""
        if self.received != signal.SIGTERM:
            return
        logging.shutdown()
        sys.stdout.flush()
        sys.stderr.flush()
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        os.kill(os.getpid(), signal.SIGTERM)


_SIGNALS = _Signals()


def generate_launch_description():  # noqa: ANN201
    """The team's launch description."""
    _SIGNALS.install()
    suite = _settings()

    def config_says(key: str) -> str:
        return f'config/experiments.yaml: {suite[key]}' if key in suite else 'config'

    return LaunchDescription([
        DeclareLaunchArgument('robots', default_value='S-NR S-NR S-NR S-NR',
                              description='robot types in robot order (S-NR F-NR S-R F-R)'),
        DeclareLaunchArgument('exp', default_value='',
                              description='experiments for the coordinator (1..7), e.g. 2 or '
                                          '"1 3" (empty: no coordinator, the team stays up)'),
        DeclareLaunchArgument('trials', default_value='0',
                              description='trials per condition (0: '
                                          f'{config_says("trials")}, the paper\'s scale)'),
        DeclareLaunchArgument('runs', default_value='0',
                              description='runs per trial (0: '
                                          f'{config_says("runs_team")} with four robots, '
                                          f'{config_says("runs_single")} with one)'),
        DeclareLaunchArgument('max_iterations', default_value='0',
                              description='iteration cap of a run (0: '
                                          f'{config_says("max_iterations")})'),
        DeclareLaunchArgument('seed', default_value='-1',
                              description=f'experiment seed (-1: {config_says("seed")})'),
        DeclareLaunchArgument('out', default_value='results',
                              description='results folder; a relative path is taken from the '
                                          'directory ros2 launch is started in'),
        DeclareLaunchArgument('respawn_delay', default_value='2.0',
                              description='seconds before a robot or the world that died is '
                                          'started again'),
        DeclareLaunchArgument('respawn_max', default_value='5',
                              description='restarts per node at most (0: never restart)'),
        DeclareLaunchArgument('profile', default_value='paper',
                              description='configuration profile: paper or rcisl'),
        DeclareLaunchArgument('set', default_value='',
                              description='space-separated section.key=value overrides'),
        OpaqueFunction(function=_team),
    ])
