"""`preference-advice team`: start a whole team without ros2cli/launch, run experiments, stop.

    preference-advice team --robots S-NR F-NR S-R F-R --exp 2 --runs 3

Starts world_node, one robot_node process per robot (/robot_0 ... in robot order) and
coordinator_node, forwards every process's log lines prefixed with its name, and stops them
all (SIGINT, then SIGTERM, then SIGKILL) when the coordinator is done, on Ctrl-C, or when a
process fails to start. A robot or the world that dies while the experiments run is started
again (`--no-respawn` to disable); the coordinator rolls the team back to the last completed
run and replays, so the results are those of an undisturbed run.

Without --exp it starts the world and the robots only and keeps them up until Ctrl-C, for a
coordinator, the monitor or calls made by hand. With a full ROS 2 install use
launch/team.launch.py instead.

`--profile` and `--set` work as for `preference-advice experiments`: the values the profile
and --set change reach every robot (learning parameters), the world (arena.* parameters) and
the coordinator (which records them and keys its results on them). A bad profile, key or value
exits with code 2 before any node starts.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import time
from collections.abc import Sequence

from preference_advice_ros import profiles
from preference_advice_ros.experiments.cli import EXPERIMENTS
from preference_advice_ros.ros_backend.processes import (
    NODE_MODULES,
    NodeProcess,
    ros_args,
    stop_all,
    team_params_files,
)
from preference_advice_ros.world.state import ROBOT_TYPES

#: A node that dies this many times, each within CRASH_WINDOW_S of its start, is a crash loop:
#: the team stops with one message instead of restarting it (as the launch file does).
CRASH_LOOP_DEATHS = 3
CRASH_WINDOW_S = 10.0


def parser() -> argparse.ArgumentParser:
    """The command's argument parser."""
    p = argparse.ArgumentParser(prog='preference-advice team', description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--robots', nargs='+', choices=ROBOT_TYPES, metavar='TYPE',
                   default=['S-NR'] * 4,
                   help=f'robot types in robot order, from {" ".join(ROBOT_TYPES)} '
                        '(default: four S-NR, experiment 1)')
    p.add_argument('--exp', type=int, nargs='+', choices=EXPERIMENTS, metavar='N',
                   help=f'experiments for the coordinator ({", ".join(map(str, EXPERIMENTS))}); '
                        'without it no coordinator starts')
    p.add_argument('--trials', type=int, default=0, help='trials per condition (0: config)')
    p.add_argument('--runs', type=int, default=0, help='runs per trial (0: config)')
    p.add_argument('--seed', type=int, default=-1, help='experiment seed (-1: config)')
    p.add_argument('--max-iterations', type=int, default=0,
                   help='iteration cap of a run (0: config, paper 4000)')
    p.add_argument('--quick', action='store_true', help="the runner's --quick preset")
    p.add_argument('--out', default='results', help='output folder (default results)')
    p.add_argument('--prefix', default='', help='namespace prefix of the team (default /)')
    p.add_argument('--advice-timeout', type=float, default=None,
                   help='seconds an adviser may take (default: config/team.yaml)')
    p.add_argument('--checkpoint-dir', default='',
                   help="robots' checkpoint folder (default $ROS_HOME/...)")
    p.add_argument('--params-file', action='append', default=[],
                   help='extra ROS parameter file for every node (after the config files)')
    p.add_argument('--domain', type=int, default=None,
                   help='ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID, else a free one)')
    p.add_argument('--no-respawn', action='store_true',
                   help='do not restart a robot or world process that dies')
    p.add_argument('--respawn-delay', type=float, default=1.0,
                   help='seconds before a robot or the world that died is started again '
                        '(default 1)')
    p.add_argument('--respawn-max', type=int, default=5,
                   help='restarts per node at most; then the team stops (default 5)')
    profiles.add_arguments(p)
    return p


class Team:
    """The processes of one team, started and watched by the launcher."""

    def __init__(self, args: argparse.Namespace,
                 config: profiles.Configuration | None = None) -> None:
        """Remember what to start (`start` starts it)."""
        self.args = args
        self.config = config if config is not None else profiles.load_configuration()
        self.specs: dict[str, tuple[str, list[str]]] = {}
        prefix = args.prefix.rstrip('/')
        # Only what the profile or --set changed: the nodes read config/*.yaml themselves,
        # and an extra --params-file may still set the rest.
        changed = {k: v for k, (v, _) in self.config.changed().items()}
        learning = {k: v for k, v in changed.items()
                    if k.split('.', 1)[0] in profiles.LEARNING_SECTIONS}
        arena = {k: v for k, v in changed.items() if k.startswith('arena.')}
        robot_params: dict = {'team_size': len(args.robots), **learning}
        if args.advice_timeout is not None:
            robot_params['advice_timeout'] = args.advice_timeout
        if args.checkpoint_dir:
            robot_params['checkpoint_dir'] = args.checkpoint_dir
        self.specs['world'] = (NODE_MODULES['world_node'], ros_args(
            prefix or None, {'robot_types': list(args.robots), **arena},
            team_params_files('world') + args.params_file))
        for i, robot_type in enumerate(args.robots):
            self.specs[f'robot_{i}'] = (NODE_MODULES['robot_node'], ros_args(
                f'{prefix}/robot_{i}', {**robot_params, 'robot_id': i,
                                        'robot_type': robot_type},
                team_params_files('robot') + args.params_file))
        self.coordinator_args: list[str] | None = None
        if args.exp:
            values = {'experiments': list(args.exp), 'trials': args.trials, 'runs': args.runs,
                      'seed': args.seed, 'max_iterations': args.max_iterations,
                      'quick': args.quick, 'out': os.path.abspath(args.out),
                      'prefix': prefix, 'profile': self.config.profile}
            if self.config.sets:
                values['set'] = list(self.config.sets)
            self.coordinator_args = ros_args(prefix or None, values, args.params_file)
        self.processes: dict[str, NodeProcess] = {}
        self.restarts = 0
        self.restarts_of: dict[str, int] = {}
        self.started_at: dict[str, float] = {}
        self.quick_deaths: dict[str, int] = {}  # deaths within CRASH_WINDOW_S of a start
        self.pending: dict[str, float] = {}  # name -> when to start it again

    def start(self) -> None:
        """Start the world and the robots, then (when asked for) the coordinator."""
        for name, (module, args) in self.specs.items():
            self._start(name, module, args)
        if self.coordinator_args is not None:
            self._start('coordinator', NODE_MODULES['coordinator_node'], self.coordinator_args)

    def _start(self, name: str, module: str, args: list[str]) -> None:
        process = NodeProcess(name, module, args)
        self.processes[name] = process
        self.started_at[name] = time.monotonic()
        print(f'[team] {name} started, pid {process.pid}', flush=True)

    def watch(self) -> int:
        """Wait for the coordinator (or Ctrl-C); restart crashed nodes; return the exit code."""
        coordinator = self.processes.get('coordinator')
        while True:
            if coordinator is not None and not coordinator.running():
                return int(coordinator.popen.returncode or 0)
            for name, (module, args) in self.specs.items():
                process = self.processes[name]
                if name in self.pending:
                    if time.monotonic() >= self.pending[name]:
                        del self.pending[name]
                        self._start(name, module, args)
                    continue
                if process.running():
                    continue
                code = process.popen.returncode
                if code == 2 and len(process.lines) < 50 and self.restarts == 0:
                    print(f'[team] {name} refused to start (exit code 2); stopping the team',
                          flush=True)
                    return 2
                if self.args.no_respawn:
                    if coordinator is None:
                        print(f'[team] {name} exited with {code}; stopping the team',
                              flush=True)
                        return 1
                    continue
                stop = self._crash_loop(name)
                if stop:
                    print(f'[team] {name} exited with {code}; {stop}; stopping the team',
                          flush=True)
                    return 1
                self.restarts += 1
                self.restarts_of[name] = self.restarts_of.get(name, 0) + 1
                print(f'[team] {name} exited with {code}; starting it again', flush=True)
                self.pending[name] = time.monotonic() + max(0.0, self.args.respawn_delay)
            time.sleep(0.1)

    def _crash_loop(self, name: str) -> str:
        """Why `name` must not be started again ('' if it may): the cap, or a crash loop."""
        if self.restarts_of.get(name, 0) >= self.args.respawn_max:
            return f'the restart cap is reached (--respawn-max {self.args.respawn_max})'
        if time.monotonic() - self.started_at.get(name, 0.0) < CRASH_WINDOW_S:
            self.quick_deaths[name] = self.quick_deaths.get(name, 0) + 1
        else:
            self.quick_deaths[name] = 0
        if self.quick_deaths[name] >= CRASH_LOOP_DEATHS:
            return (f'a crash loop: it died {CRASH_LOOP_DEATHS} times within '
                    f'{CRASH_WINDOW_S:.0f} s of starting')
        return ''

    def stop(self) -> None:
        """Stop every process: the coordinator first, then the robots and the world."""
        coordinator = self.processes.get('coordinator')
        if coordinator is not None:
            coordinator.stop(timeout=20.0)
        stop_all([p for n, p in self.processes.items() if n != 'coordinator'])


def main(argv: Sequence[str] | None = None) -> int:
    """Run the launcher; return the coordinator's exit code (130 on Ctrl-C, 143 on SIGTERM)."""
    args = parser().parse_args(list(argv) if argv is not None else None)
    for name in ('trials', 'runs', 'max_iterations', 'respawn_max', 'respawn_delay'):
        if getattr(args, name) < 0:
            parser().error(f'--{name.replace("_", "-")} must be >= 0')
    try:
        config = profiles.from_arguments(args)
    except profiles.ConfigError as error:
        print(f'preference-advice team: {error}', file=sys.stderr)
        return 2
    import contextlib

    with contextlib.ExitStack() as stack:
        if args.domain is not None:
            os.environ['ROS_DOMAIN_ID'] = str(args.domain)
        elif not os.environ.get('ROS_DOMAIN_ID'):
            import domain_coordinator

            os.environ['ROS_DOMAIN_ID'] = str(stack.enter_context(
                domain_coordinator.domain_id()))
        print(f'[team] ROS_DOMAIN_ID={os.environ["ROS_DOMAIN_ID"]}: world, '
              f'{len(args.robots)} robots ({" ".join(args.robots)})'
              + (f', coordinator for experiment(s) {" ".join(map(str, args.exp))}'
                 if args.exp else '; Ctrl-C to stop') + f'; {profiles.describe(config)}',
              flush=True)
        team = Team(args, config)
        stopped_by: list[int] = []

        def on_sigterm(signum: int, frame: object) -> None:  # noqa: ARG001 - signal API
            stopped_by.append(signum)
            raise KeyboardInterrupt  # the same clean stop as a Ctrl-C

        previous = signal.signal(signal.SIGTERM, on_sigterm)
        code = 130
        try:
            team.start()
            code = team.watch()
        except KeyboardInterrupt:
            print('[team] interrupted; stopping every node', flush=True)
            # 128 + the signal, as a shell reports it: 130 for Ctrl-C, 143 for SIGTERM.
            code = 128 + (stopped_by[0] if stopped_by else signal.SIGINT)
        finally:
            # A second Ctrl-C must not leave nodes behind: stopping is bounded anyway
            # (SIGINT, SIGTERM, SIGKILL, each after a timeout).
            previous_int = signal.signal(signal.SIGINT, signal.SIG_IGN)
            try:
                team.stop()
            finally:
                signal.signal(signal.SIGINT, previous_int)
                signal.signal(signal.SIGTERM, previous)
        codes = {name: p.popen.returncode for name, p in team.processes.items()}
        print(f'[team] stopped: {codes}', flush=True)
        return code


if __name__ == '__main__':
    sys.exit(main())
