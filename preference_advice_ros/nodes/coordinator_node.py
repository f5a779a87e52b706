"""coordinator_node: runs the paper's experiments on a running team, over the graph.

    ros2 run preference_advice_ros coordinator_node --ros-args -p experiments:=[2] \
        -p trials:=1 -p runs:=3 -p out:=$PWD/results

It drives the experiment runner (the same code as `preference-advice experiments`, so the
same result files: DIR/exp<N>/runs.csv, relevance.csv, figures, report.md, manifest.json)
with its `RosBackend` as the trials' backend (`ros`), attached to the robots (/robot_<i>) and the
world (/world) already on the graph, and publishes every run's metrics on `run_metrics`
(RunMetrics). Frozen virtual experts of experiments 3-7 are started by the coordinator as
robot_node processes of its own; every trial's configuration gives each robot its
condition's mechanism (a budgeted baseline in experiment 7), learning values (its budget)
and the corruption of its answers (experiment 6).

The runner works in a thread of its own; the main thread spins the node (the service
responses the runner waits for are taken there). Ctrl-C (once or more) stops the runner at
once, keeps every completed trial and exits with 130 (143 on SIGTERM); a rerun continues
where it stopped. At start it logs the whole plan (trials, runs, cap, seed) and the absolute
results folder: 0 for trials, runs or max_iterations means config/experiments.yaml, which
holds the paper's scale. Its parameters are all read-only. Exit codes: 0 done, 1 the
experiments failed, 2 refused to start (bad parameter, or a coordinator of this name already
runs in the ROS domain), 130/143 interrupted.
"""

from __future__ import annotations

import dataclasses
import sys
import threading
import time
from pathlib import Path

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from preference_advice_ros.experiments.cli import EXPERIMENTS
from preference_advice_ros.nodes.parameters import (
    ParameterError,
    Spec,
    declare,
)
from preference_advice_ros.nodes.running import (
    NodeMain,
    claim_name,
    domain_text,
    finish_parameters,
)
from preference_advice_ros.ros_backend.backend import RosBackend, Timeouts
from preference_advice_ros.ros_backend.graph import GraphClient

PARAMETERS = (
    Spec('experiments', list(EXPERIMENTS), 'Experiments to run: 1..5 (paper sections '
         '4.1-4.5), 6 (adversarial and unreliable advisers) and 7 (budgeted advising '
         'baselines).'),
    Spec('trials', 0, 'Trials per condition; 0: config/experiments.yaml (paper: 15). The '
         'plan is logged at start.', 0, 10_000),
    Spec('runs', 0, 'Runs per trial for every experiment; 0: config/experiments.yaml '
         '(paper: 200 with four robots, 100 with one).', 0, 100_000),
    Spec('seed', -1, 'Experiment seed every other seed derives from; -1: '
         'config/experiments.yaml.', -1, 2**63 - 1),
    Spec('max_iterations', 0, 'Iteration cap of a run; 0: config/experiments.yaml (paper: '
         '4000).', 0, 1_000_000),
    Spec('quick', False, "The runner's --quick preset (few trials, runs and iterations)."),
    Spec('out', 'results', 'Output folder of the result files. A relative path is taken '
         "from the coordinator process's working directory (under ros2 launch: where "
         'ros2 launch was started); the absolute folder is logged at start.'),
    Spec('prefix', '', 'Namespace prefix of the team (robots at <prefix>/robot_<i>, the '
         'world at <prefix>/world).'),
    Spec('call_timeout', 10.0, 'Seconds a lockstep call may take before the robot counts as '
         'failed (then the team waits for it and replays the run).', 0.1, 3600.0),
    Spec('recover_timeout', 120.0, 'Seconds to wait for a failed robot or world to come '
         'back before the trial is given up.', 0.0, 86_400.0),
    Spec('start_timeout', 60.0, 'Seconds to wait for the team to appear on the graph.',
         0.0, 3600.0),
    Spec('profile', 'paper', 'Configuration profile (config/profiles/<name>.yaml): the '
         'robots and world must have been started with the same one (preference-advice team '
         'passes it to all).'),
    Spec('set', [''], 'Configuration overrides section.key=value after the profile, as '
         '`preference-advice experiments --set` (empty: none).'),
)


class CoordinatorNode(Node):
    """Runs the experiment suite over the team's services; publishes run_metrics."""

    def __init__(self) -> None:
        """Declare and check the parameters and attach the ROS backend to this node.

        Raises:
            ParameterError: If a parameter is out of range or invalid.
        """
        super().__init__('coordinator_node')
        values = declare(self, PARAMETERS)
        name = self.get_fully_qualified_name()
        experiments = values['experiments']
        if not experiments or any(e not in EXPERIMENTS for e in experiments):
            raise ParameterError(name, 'experiments', f'{list(experiments)!r}: each must be one '
                                 f'of {", ".join(map(str, EXPERIMENTS))}')
        values['out'] = str(Path(values['out']).expanduser().resolve())
        self.values = values
        self.exit_code = 0
        self.refused = ''
        self.done = threading.Event()
        self._stop = threading.Event()
        self._options = self._suite_options()
        # Before anything is written or called: a live coordinator of this name (another
        # team in this ROS_DOMAIN_ID) keeps it.
        claim_name(self, on_later_duplicate=self._later_duplicate)
        finish_parameters(self, [spec.name for spec in PARAMETERS])
        client = GraphClient('coordinator', node=self)
        client.stop = self._stop  # an interrupt ends the call being waited for at once
        self._backend = RosBackend(client, values['prefix'], Timeouts(
            call=values['call_timeout'], checkpoint=max(60.0, values['call_timeout']),
            start=values['start_timeout'], recover=values['recover_timeout']),
            logger=self.get_logger(), stop=self._stop)
        self._worker = threading.Thread(target=self._run, name='runner', daemon=True)

    def _suite_options(self):  # noqa: ANN202
        from preference_advice_ros.experiments.settings import load_settings
        from preference_advice_ros.experiments.suite import SuiteOptions
        from preference_advice_ros.profiles import ConfigError, load_configuration

        v = self.values
        name = self.get_fully_qualified_name()
        try:
            settings = load_settings(quick=bool(v['quick']))
            settings = settings.replace(
                trials=v['trials'] or None, seed=None if v['seed'] < 0 else v['seed'],
                max_iterations=v['max_iterations'] or None,
                runs_team=v['runs'] or None, runs_single=v['runs'] or None)
        except (ValueError, KeyError, OSError) as error:
            raise ParameterError(name, 'experiments', f'settings refused: {error}') from None
        try:
            config = load_configuration(v['profile'], [text for text in v['set'] if text])
        except ConfigError as error:
            raise ParameterError(name, 'profile', str(error)) from None
        stats = config.build('statistics')
        # One trial at a time: the team is one set of robots (no parallel worker processes).
        return SuiteOptions(settings, tuple(sorted(set(v['experiments']))), Path(v['out']),
                            1, 'ros', stats, progress=False,
                            argv=['coordinator_node', *sys.argv[1:]], config=config)

    def plan_text(self) -> str:
        """What will run, in full: conditions, trials, runs, cap, seed and the folder."""
        from preference_advice_ros.experiments.suite import plan

        o = self._options
        the_plan = plan(o)
        parts = []
        for number in o.experiments:
            spec = the_plan.experiments[number]
            names = [c.name for c in spec.conditions]
            runs = sorted({c.runs for c in spec.conditions})
            parts.append(f'experiment {number}: {len(names)} condition(s) '
                         f'({", ".join(names)}) x {o.settings.trials} trial(s) x '
                         f'{"/".join(map(str, runs))} run(s)')
        total = sum(job.runs for job in the_plan.trial_jobs.values())
        v = self.values
        source = ', '.join(f'{key} from config/experiments.yaml' for key in
                           ('trials', 'runs', 'max_iterations') if not v[key])
        return (f'plan: {"; ".join(parts)}; {len(the_plan.trial_jobs)} trial job(s), '
                f'{total} runs of at most {o.settings.max_iterations} iterations, seed '
                f'{o.settings.seed}{f" ({source})" if source else ""}; team under '
                f'{v["prefix"] or "/"} in {domain_text(self)}; results in {o.out}')

    def start(self) -> None:
        """Start the runner thread."""
        self.get_logger().info(self.plan_text())
        self._worker.start()

    def _later_duplicate(self, reason: str) -> None:
        """An older live coordinator of this name turned up after start: leave it the name."""
        self.refused = reason
        self.get_logger().error(f'stopping: {reason}')
        self.stop()

    def stop(self) -> None:
        """Ask the runner to stop at its next call to the team (completed trials stay)."""
        self._stop.set()

    def wind_down(self, code: int) -> int:
        """Interrupted: stop the runner, spin up to 15 s while it stops; return `code`."""
        self.exit_code = code
        self.stop()  # the call being waited for ends at once, then the runner stops
        if self._worker.is_alive():
            self.get_logger().warning('interrupted: stopping the experiments')
        deadline = time.monotonic() + 15.0
        while self._worker.is_alive() and time.monotonic() < deadline:
            try:
                if rclpy.ok() and self.executor is not None:
                    self.executor.spin_once(timeout_sec=0.1)
                else:
                    self.done.wait(0.1)
            except ExternalShutdownException:
                self.done.wait(0.1)
        return code

    def _run(self) -> None:
        from preference_advice_ros.experiments.suite import SuiteInterrupted, run_suite

        try:
            # This node's backend object runs every trial, in this process.
            options = dataclasses.replace(self._options,
                                          factory=self._backend.make_team_and_world)
            result = run_suite(options, on_message=lambda text: self.get_logger().info(text))
            self.get_logger().info(
                f'done: {result.computed} job(s) computed, {result.kept} kept; '
                f'{result.robot_steps:,} robot-steps in {result.seconds:.1f} s; report '
                f'{self._options.out / "report.md"}')
        except SuiteInterrupted as stop:
            self.get_logger().warning(f'interrupted after {stop.done} of {stop.total} jobs; '
                                      'completed trials are kept, rerun to continue')
            self.exit_code = self.exit_code or 130
        except Exception as error:  # noqa: BLE001 - reported, then the node exits non-zero
            # Interrupted: the wind-down (or a context shut down under it) ends the call in
            # flight, which fails here; that is a stop, not a failure.
            if self.exit_code or not self.context.ok():
                self.exit_code = self.exit_code or 130
                self.get_logger().warning(f'interrupted ({type(error).__name__} of the call in '
                                          'flight); completed trials are kept, rerun to '
                                          'continue')
            else:
                self.get_logger().error(
                    f'the experiments failed: {type(error).__name__}: {error}')
                self.exit_code = 1
        finally:
            self.done.set()


def main(args: list[str] | None = None) -> int:
    """Run the coordinator until the experiments are done.

    Returns:
        0 done, 1 the experiments failed, 2 refused to start, 130 interrupted by SIGINT
        (Ctrl-C, once or more), 143 by SIGTERM.
    """
    with NodeMain('coordinator_node', args) as run:
        # 130 also for an interrupt while the node is still being built.
        run.on_interrupt = lambda code: (run.node.wind_down(code or 130)
                                         if run.node is not None else code or 130)
        node = run.start(CoordinatorNode)
        executor = run.executors[0]
        executor.add_node(node)
        node.start()
        while not node.done.is_set():
            executor.spin_once(timeout_sec=0.1)
        # A signal's code wins (143: SIGTERM), also when the worker ended first.
        run.code = run.interrupts.exit_code or node.exit_code
    return run.code


if __name__ == '__main__':
    sys.exit(main())
