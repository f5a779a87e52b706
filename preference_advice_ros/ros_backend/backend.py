"""The ROS backend of the experiment runner: the runner's `Team` and `World` over the graph.

The runner's backend `ros` (`experiments/backends.py`) drives the same lockstep loop as the
embedded backend, with every robot and the world in their own processes. `RosBackend` holds
everything a trial needs (client, prefix, timeouts, logger, stop event), as
nav2_simple_commander's BasicNavigator holds a navigation's. Two modes:

* attached (the coordinator node, `preference-advice team`): the robots and the world are
  already running under a namespace prefix; `SuiteOptions(..., backend='ros',
  factory=RosBackend(client, prefix).make_team_and_world)` makes every trial use them.
* standalone (`preference-advice experiments --backend ros` alone): the module's
  `make_team_and_world`, registered by import path, starts a world and robot processes for
  every trial under a fresh prefix and stops them when it ends.

Virtual experts (experiments 3-7) are robot_node processes started for the trial under
<prefix>/experts/robot_<k>, loaded frozen from the runner's checkpoints. Every trial's
ConfigureRobot gives each robot and expert what its condition sets beyond the team and the
mechanism: the corruption of its answers (experiment 6) and the trial's learning values (a
budgeted baseline's budget, experiment 7), so one running team runs every condition. The
communication counts of a run (advisers asked, advice followed) come back in end_run.

Faults. Every call has a timeout. When a robot or the world fails in the middle of a run
(killed, hung), the team waits for it to come back (a launcher respawns it, or a person
does), rolls every robot back to its checkpoint after the last completed run, and replays the
current run from its journal: the inputs of every phase so far, checking that every replayed
action equals the recorded one. The run then continues where it stopped, with the same
results as without the fault, so no completed run is lost or counted twice.

A phase can be recorded wrongly while a robot is failing: a robot killed just after it
answered its own act phase leaves the teammates that ask it for advice in that phase without
an answer, and a robot restarted before the coordinator noticed answers with a learner that
was never configured. Neither is an error of a call, so both are caught later: the replay
then differs from the record, or end_run's statistics disagree with the phases the robots
were sent, or advice went unanswered. Such a run is redone from its start (the team rolled
back, the world reset to the run's seed), up to REDO_LIMIT times; a run whose advice still
went unanswered is then kept with a warning, as before, and any other is an error.
"""

from __future__ import annotations

import json
import logging
import os
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, TextIO

from preference_advice_interfaces.msg import RunMetrics
from preference_advice_interfaces.srv import (
    BeginRun,
    ChooseAction,
    ConfigureRobot,
    ConfigureWorld,
    EndRun,
    LearnStep,
    ResetWorld,
    StepWorld,
)
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from preference_advice_ros.experiments.loop import make_record
from preference_advice_ros.experiments.protocols import BackendStopped, RobotRun, TeamSpec
from preference_advice_ros.nodes import conversions
from preference_advice_ros.nodes.validation import TRIAL_OVER
from preference_advice_ros.profiles import dotted
from preference_advice_ros.ros_backend.graph import CallError, GraphClient, ensure_init
from preference_advice_ros.ros_backend.processes import (
    NODE_MODULES,
    NodeProcess,
    robot_process,
    ros_args,
    stop_all,
    team_params_files,
)

_log = logging.getLogger(__name__)


#: run_metrics keeps the last 1000 runs for late subscribers (a monitor started mid-way).
METRICS_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)

#: Environment variable with the namespace prefix of a running team to attach to ('' = /).
ATTACH_ENV = 'PREFERENCE_ADVICE_ROS_ATTACH'

#: Times a run is redone from its start when it cannot equal an undisturbed run (module doc).
REDO_LIMIT = 2

#: The action returned for an active robot while a run waits to be redone: nothing is sent
#: to the robots then, and rotating in place is always legal (the world's result is unused).
_IDLE_ACTION = 1


@dataclass
class Timeouts:
    """How long the coordinator waits (seconds).

    Attributes:
        call: One lockstep call (includes a robot's advice round trips).
        checkpoint: end_run, which writes the checkpoint (12.5 MB per robot).
        start: Nodes coming up on the graph at a trial's start.
        recover: A failed robot or world coming back before the trial is given up.
    """

    call: float = 10.0
    checkpoint: float = 60.0
    start: float = 60.0
    recover: float = 120.0


class RosBackend:
    """The runner's backend over one team's graph: one object holding all it needs.

    It owns nothing it was given: the client, its node and rclpy belong to the caller (the
    coordinator node, a test, the benchmark) unless `owns_client` says otherwise. Use
    `make_team_and_world` as the runner's factory (`SuiteOptions.factory`, or
    `jobs.run_trial_job(job, factory=...)`).

    Attributes:
        client: The graph client every call goes through.
        prefix: The team's namespace prefix ('' for /robot_<i> and /world).
        timeouts: How long to wait for calls, start-up and recovery.
        log: Where warnings and progress go (an rclpy logger, or this module's logger).
        stop: Set it to stop the runner at its next call (`BackendStopped`).
        metrics: The publisher of every run's RunMetrics on <prefix>/run_metrics.
    """

    def __init__(self, client: GraphClient, prefix: str = '', timeouts: Timeouts | None = None,
                 logger: Any = None, stop: threading.Event | None = None, *,
                 owns_client: bool = False, owns_rclpy: bool = False) -> None:
        """Keep what a trial needs and create the metrics publisher.

        Args:
            client: The graph client (for example of the coordinator's node).
            prefix: The team's namespace prefix.
            timeouts: How long to wait (default `Timeouts()`).
            logger: An rclpy logger for warnings and progress (default: `logging`).
            stop: An event that stops the runner when set (default: a new one).
            owns_client: Close the client when a trial built here closes.
            owns_rclpy: Also shut rclpy down then (this backend initialised it).
        """
        self.client = client
        self.prefix = prefix.rstrip('/')
        self.timeouts = timeouts or Timeouts()
        self.log = logger if logger is not None else _log
        self.stop = stop if stop is not None else threading.Event()
        self.metrics = client.node.create_publisher(RunMetrics, f'{self.prefix}/run_metrics',
                                                    METRICS_QOS)
        self._owns_client = owns_client
        self._owns_rclpy = owns_rclpy

    def check_stop(self) -> None:
        """Raise BackendStopped if `stop` is set (the runner then keeps completed trials)."""
        if self.stop.is_set():
            raise BackendStopped('the coordinator was asked to stop')

    def make_team_and_world(self, spec: TeamSpec,
                            processes: Sequence[NodeProcess] = ()) -> tuple[RosTeam, RosWorld]:
        """The trial's team and world over this graph (the runner closes both).

        Args:
            spec: The trial's team.
            processes: Nodes started for this trial only, stopped when it closes (the
                experts of the spec are started here and added to them).

        Raises:
            CallError: If a node is missing or refuses its configuration.
        """
        trial = _TrialResources(list(processes), self.client if self._owns_client else None,
                                self._owns_rclpy)
        try:
            experts, expert_ns = _start_experts(spec, self.prefix, _sink())
            trial.processes += experts
            world = RosWorld(self, spec.robot_types, spec.max_iterations, trial.release)
            team = RosTeam(self, spec, world, expert_ns, trial.release)
        except BaseException:
            trial.release()
            raise
        return team, world


def _expert_namespace(prefix: str, k: int) -> str:
    return f'{prefix}/experts/robot_{k}'


def warm_up_robots(client: GraphClient, namespaces: Sequence[str]) -> None:
    """Send every lockstep service of every robot a request it refuses, until answered.

    Fast DDS drops the response to a client's first request when the server has not yet
    matched the client's response reader (it waits 100 ms for that; more is common on a
    loaded machine). The lockstep calls are not idempotent, so their paths are opened with
    requests that change nothing (an impossible run or state) before the first real call.
    """
    never = 2**32 - 1
    calls: list[tuple[type, str, Any]] = []
    for ns in namespaces:
        calls += [(BeginRun, f'{ns}/begin_run', BeginRun.Request(run=never)),
                  (LearnStep, f'{ns}/learn', LearnStep.Request(state=-1)),
                  (ChooseAction, f'{ns}/choose_action', ChooseAction.Request(state=-1)),
                  (EndRun, f'{ns}/end_run', EndRun.Request(run=never))]
    client.call_many(calls, 1.0, check=False, attempts=10)


class _TrialPart:
    """What a trial's world and team share: the backend they call through, and `close`."""

    def __init__(self, backend: RosBackend, on_close: Callable[[], None] | None) -> None:
        self._backend = backend
        self._log = backend.log
        self._client = backend.client
        self._timeouts = backend.timeouts
        self._on_close = on_close

    def close(self) -> None:
        """Release what the trial started (the nodes on the graph stay up)."""
        if self._on_close is not None:
            self._on_close()


class RosWorld(_TrialPart):
    """The runner's `World` over the world node's services (with replay after a crash)."""

    def __init__(self, backend: RosBackend, robot_types: Sequence[str], max_iterations: int,
                 on_close: Callable[[], None] | None = None) -> None:
        """Configure the world node for the team.

        Args:
            backend: The graph client, prefix, timeouts, logger and stop of the runner.
            robot_types: The team in robot order.
            max_iterations: The run's iteration cap.
            on_close: Called by `close` (releases what the trial started).

        Raises:
            CallError: If the world node is not there or refuses.
        """
        super().__init__(backend, on_close)
        self._call = backend.client.call
        self._base = f'{backend.prefix}/world'
        self._robot_types = list(robot_types)
        self._max_iterations = int(max_iterations)
        self._seed: int | None = None
        self._run = 0
        self._journal: list[list[int]] = []
        self._last: StepWorld.Response | None = None
        missing = self._client.wait_for([(ConfigureWorld, f'{self._base}/configure')],
                                        self._timeouts.start)
        if missing:
            raise CallError(missing[0], f'the world node is not on the graph after '
                                        f'{self._timeouts.start:g} s')
        self._configure()
        self._warm_up()
        self.n_states, self.n_actions = self._n_states, self._n_actions

    def _warm_up(self) -> None:
        """Open the step service's response path with a request it refuses (no actions)."""
        self._client.call_many([(StepWorld, f'{self._base}/step', StepWorld.Request())],
                                     1.0, check=False, attempts=10)

    def _configure(self) -> None:
        response = self._call(ConfigureWorld, f'{self._base}/configure', ConfigureWorld.Request(
            robot_types=self._robot_types, max_iterations=self._max_iterations),
            self._timeouts.call, attempts=3)
        self._n_states, self._n_actions = int(response.n_states), int(response.n_actions)

    @property
    def seed(self) -> int | None:
        """The layout seed of the current run (None before the first reset)."""
        return self._seed

    def reset(self, seed: int, run: int | None = None) -> list[int]:
        """Start a run from its layout seed."""
        if run is None:
            run = self._run + 1 if self._seed is not None else 0
        self._seed, self._run, self._journal = int(seed), run, []
        return list(self._guarded(lambda: self._reset()).states)

    def _reset(self) -> ResetWorld.Response:
        return self._call(ResetWorld, f'{self._base}/reset',
                          ResetWorld.Request(seed=self._seed, run=self._run),
                          self._timeouts.call, attempts=3)

    def step(self, actions: Sequence[int | None]) -> StepWorld.Response:
        """Apply one action per robot (None where done)."""
        wire = conversions.actions_to_wire(actions)
        response = self._guarded(lambda: self._step(wire))
        self._journal.append(wire)
        self._last = response
        return response

    def _step(self, wire: list[int]) -> StepWorld.Response:
        return self._call(StepWorld, f'{self._base}/step', StepWorld.Request(actions=wire),
                          self._timeouts.call)

    def _guarded(self, action):  # noqa: ANN001, ANN202
        self._backend.check_stop()
        try:
            return action()
        except CallError as error:
            self._log.warning(f'world failed ({error}); waiting for it to come back')
        deadline = time.monotonic() + self._timeouts.recover
        while True:
            self._backend.check_stop()
            try:
                self._configure()
                self._warm_up()
                self._reset()
                for wire in self._journal:  # the arena is deterministic: replay the run
                    self._step(wire)
                result = action()
                self._log.warning(f'world recovered; run {self._run + 1} replayed to iteration '
                                  f'{len(self._journal)}')
                return result
            except CallError as error:
                if time.monotonic() >= deadline:
                    raise CallError(error.service, f'the world did not recover within '
                                                   f'{self._timeouts.recover:g} s') from None
                time.sleep(0.2)

    def metrics(self) -> Any:
        """Iterations, effort per robot and reward per robot of the run so far."""
        last = self._last

        @dataclass(frozen=True)
        class _Metrics:
            iterations: int
            effort: tuple[int, ...]
            reward: tuple[float, ...]

        if last is None:
            n = len(self._robot_types)
            return _Metrics(0, (0,) * n, (0.0,) * n)
        return _Metrics(int(last.iteration), tuple(int(e) for e in last.effort),
                        tuple(float(r) for r in last.total_reward))




class RosTeam(_TrialPart):
    """The runner's `Team` over robot nodes' lockstep services, with crash recovery."""

    def __init__(self, backend: RosBackend, spec: TeamSpec, world: RosWorld,
                 expert_namespaces: Sequence[str],
                 on_close: Callable[[], None] | None = None) -> None:
        """Configure every robot (and expert) for the trial.

        Args:
            backend: The graph client, prefix, timeouts, logger and stop of the runner.
            spec: The trial's team.
            world: The trial's world (a run is redone on it, its metrics are published).
            expert_namespaces: Where the spec's experts serve, in its order.
            on_close: Called by `close` (releases what the trial started).

        Raises:
            CallError: If a robot is missing or refuses its configuration.
        """
        super().__init__(backend, on_close)
        self._spec = spec
        self.world = world
        self.names = tuple(r.name for r in spec.robots)
        prefix = backend.prefix
        self._ns = [f'{prefix}/{name}' for name in self.names]
        where = dict(zip(self.names, self._ns, strict=True))
        for expert, namespace in zip(spec.experts, expert_namespaces, strict=True):
            where[expert.name] = namespace
        self._where = where
        self._expert_ns = list(expert_namespaces)
        exp, condition, trial = spec.key
        self._trial = f'exp{exp}.{condition}.t{trial}'
        self._has_advice = any(r.mechanism != 'none' for r in spec.robots)
        self._run = 0
        self._completed = 0
        self._journal: list[tuple[str, Any, Any]] = []
        self._pending_learn: tuple[list[int], list[float], list[bool]] | None = None
        self._acts = 0  # act phases of the current run so far (its iteration)
        self._poisoned = ''  # why the current run must be redone from its start
        self._tick = int(time.time() * 1000) * 1000  # increasing, even across coordinators
        self.unavailable = 0
        self.last_end: list[Any] = []
        services = [(ConfigureRobot, f'{ns}/configure') for ns in (*self._ns, *self._expert_ns)]
        missing = self._client.wait_for(services, self._timeouts.start)
        if missing:
            raise CallError(missing[0], f'robot not on the graph after {self._timeouts.start:g} s')
        self._configure(restore_runs=-1)
        self._warm_up()

    # --- configuration and recovery -------------------------------------------------------

    def _requests(self, restore_runs: int) -> list[tuple[str, ConfigureRobot.Request]]:
        calls = []
        team = list(self.names)
        spec = self._spec
        # The condition's corruption and learning values (a baseline's budget) go with every
        # trial's configuration, so that a running team takes them as the embedded one does.
        corrupted = dict(spec.corruptions)
        learning = json.dumps({section: dict(values) for section, values
                               in spec.learning.items()}, sort_keys=True) \
            if spec.learning else ''
        for robot, ns in zip(spec.robots, self._ns, strict=True):
            calls.append((f'{ns}/configure', ConfigureRobot.Request(
                trial=self._trial, robot_type=robot.robot_type, mechanism=robot.mechanism,
                seed=int(robot.seed), advisers=list(robot.advisers),
                adviser_namespaces=[self._where[a] for a in robot.advisers], team=team,
                frozen=False, load='', restore_runs=restore_runs,
                advice_corruption=corrupted.get(robot.name, 'none'), learning=learning)))
        for expert, ns in zip(spec.experts, self._expert_ns, strict=True):
            calls.append((f'{ns}/configure', ConfigureRobot.Request(
                trial=self._trial, robot_type=expert.robot_type, mechanism='none',
                seed=int(expert.seed), advisers=[], adviser_namespaces=[], team=team,
                frozen=True, load=str(expert.path), restore_runs=-1,
                advice_corruption=corrupted.get(expert.name, 'none'), learning=learning)))
        return calls

    def _configure(self, restore_runs: int) -> None:
        responses = self._client.call_all(ConfigureRobot, self._requests(restore_runs),
                                           self._timeouts.checkpoint / 3, attempts=3)
        for response, (service, _) in zip(responses, self._requests(restore_runs),
                                          strict=False):
            if restore_runs >= 0 and not service.startswith(tuple(self._expert_ns)) \
                    and response.completed_runs != restore_runs:
                raise CallError(service, f'restored {response.completed_runs} runs, '
                                         f'expected {restore_runs}')

    def _warm_up(self) -> None:
        """Open every lockstep service's response path (see `warm_up_robots`)."""
        warm_up_robots(self._client, self._ns)

    def close(self) -> None:
        """Tell every robot the trial is over (it removes the trial's checkpoints), release."""
        try:
            if not self._backend.stop.is_set():  # stopping: a rerun starts the trial afresh
                calls = self._requests(TRIAL_OVER)[:len(self._ns)]  # experts write none
                try:
                    self._client.call_all(ConfigureRobot, calls, self._timeouts.call)
                except CallError as error:
                    self._log.warning(f'checkpoints of {self._trial} may be left behind: '
                                      f'{error} (the robot removes them at its next trial)')
        finally:
            super().close()

    def _recover(self, error: CallError) -> None:
        """Wait for the failed robot, roll every robot back, replay the current run."""
        self._log.warning(f'{error.service} failed in run {self._run + 1} ({error.reason}); '
                          f'waiting up to {self._timeouts.recover:g} s for it to come back')
        self._roll_back_and_replay()

    def _roll_back_and_replay(self) -> None:
        """Roll every robot back to its last checkpoint and replay the journal (retried)."""
        deadline = time.monotonic() + self._timeouts.recover
        while True:
            self._backend.check_stop()
            try:
                self._configure(restore_runs=self._completed)
                self._warm_up()
                self._replay()
                if not self._poisoned:
                    self._log.warning(f'team recovered: every robot rolled back to its checkpoint '
                                      f'after {self._completed} run(s); replayed '
                                      f'{len(self._journal)} phases of run {self._run + 1}')
                return
            except CallError as again:
                if time.monotonic() >= deadline:
                    raise CallError(again.service, f'the team did not recover within '
                                                   f'{self._timeouts.recover:g} s: '
                                                   f'{again.reason}') from None
                time.sleep(0.25)

    def _replay(self) -> None:
        journal = self._journal
        self._journal = []
        self._pending_learn = None
        try:
            for phase, args, expected in journal:
                if phase == 'begin':
                    self._begin(*args)
                elif phase == 'learn':
                    self._learn(*args)
                elif phase == 'act':
                    actions = self._act(*args)
                    if actions != expected:
                        # The record is wrong (module docstring), not the replay: the rest
                        # of the run is idled through and the run redone from its start.
                        self._poisoned = (f'replay of run {self._run + 1} diverged at iteration '
                                          f'{args[2]}: actions {actions}, recorded {expected}')
                        self._log.warning(f'{self._poisoned}; the phase was recorded while a '
                                          'robot was failing, so the run will be redone from '
                                          'its start')
                        return
                self._journal.append((phase, args, expected))
        finally:
            if len(self._journal) != len(journal):
                self._journal = journal

    def _guarded(self, phase: str, args: tuple, call):  # noqa: ANN001, ANN202
        """`call(*args)`, recovering from failures; None (nothing sent) once poisoned."""
        while True:
            self._backend.check_stop()
            if self._poisoned:
                return None
            try:
                result = call(*args)
                break
            except CallError as error:
                self._recover(error)
        if phase != 'end':
            self._journal.append((phase, args, result))
        return result

    # --- the Team protocol ------------------------------------------------------------

    def begin_run(self, run: int) -> None:
        """Tell every robot that run `run` starts (they check it against their checkpoints)."""
        self._run = int(run)
        self._journal = []
        self._pending_learn = None
        self._acts = 0
        self._poisoned = ''
        self._guarded('begin', (int(run),), self._begin)

    def _begin(self, run: int) -> None:
        # begin_run probes the robot's advisers (up to its adviser_wait, 30 s in team.yaml)
        self._client.call_all(BeginRun, [(f'{ns}/begin_run', BeginRun.Request(run=run))
                                          for ns in self._ns],
                              max(self._timeouts.call * 2, self._timeouts.start))

    def learn(self, states: Sequence[int], rewards: Sequence[float],
              done: Sequence[bool]) -> None:
        """Learn phase: recorded here, sent with the act phase that always follows it.

        Every robot gets one call per iteration: an active robot learns and then acts in
        `choose_action` (learn_first); a done robot gets `learn` (its terminal update once,
        then a no-op that only advances its tick, as it still advises). Advisers answer a
        tick only after learning it, so this is the embedded loop's order exactly.
        """
        if not self._poisoned:
            self._guarded('learn', (list(states), list(rewards), list(done)), self._learn)

    def _learn(self, states: list[int], rewards: list[float], done: list[bool]) -> None:
        self._pending_learn = (states, rewards, done)

    def act(self, states: Sequence[int], done: Sequence[bool]) -> list[int | None]:
        """Act phase on every active robot at once (advisers are only read)."""
        actions = None
        if not self._poisoned:
            actions = self._guarded('act', (list(states), list(done), self._acts), self._act)
        self._acts += 1
        if actions is None:  # the run is to be redone: idle through it
            return [None if d else _IDLE_ACTION for d in done]
        return actions

    def _act(self, states: list[int], done: list[bool],
             iteration: int) -> list[int | None]:
        pending = self._pending_learn
        if pending is None:
            raise RuntimeError('act() without a learn() before it (the lockstep order)')
        self._pending_learn = None
        learn_states, rewards, learn_done = pending
        self._tick += 1
        tick = self._tick
        calls: list[tuple[type, str, Any]] = []
        active = []
        for i, ns in enumerate(self._ns):
            if done[i]:
                calls.append((LearnStep, f'{ns}/learn', LearnStep.Request(
                    iteration=iteration, state=int(learn_states[i]), has_reward=True,
                    reward=float(rewards[i]), terminal=bool(learn_done[i]), tick=tick)))
            else:
                active.append(i)
                calls.append((ChooseAction, f'{ns}/choose_action', ChooseAction.Request(
                    iteration=iteration, state=int(states[i]), tick=tick, learn_first=True,
                    has_reward=True, reward=float(rewards[i]))))
        responses = self._client.call_many(calls, self._timeouts.call)
        actions: list[int | None] = [None] * len(done)
        for i in active:
            actions[i] = int(responses[i].action)
        return actions

    def end_run(self, states: Sequence[int], rewards: Sequence[float],
                done: Sequence[bool]) -> list[RobotRun]:
        """Final learn, statistics and checkpoint of every robot; publishes RunMetrics.

        A run that cannot equal an undisturbed one is redone first (module docstring).

        Raises:
            RuntimeError: If the run still cannot be completed as recorded after REDO_LIMIT
                redos (lost advice alone is kept, with a warning).
        """
        final = (list(states), list(rewards), list(done))
        redone = 0
        while True:
            responses = self._guarded('end', final, self._end)
            problem = self._poisoned or self._check_end(responses)
            if not problem:
                break
            advice_only = not self._poisoned and problem.startswith('advice')
            if redone >= REDO_LIMIT:
                if advice_only:
                    break
                raise RuntimeError(f'run {self._run} of {self._trial} could not be completed '
                                   f'as an undisturbed run ({redone} redos): {problem}')
            redone += 1
            self._log.warning(f'run {self._run + 1} of {self._trial} is redone from its start '
                              f'({redone} of at most {REDO_LIMIT}): {problem}')
            final = self._redo()
        self._completed = self._run + 1
        runs = [conversions.robot_run_from_end(r) for r in responses]
        self.last_end = responses
        unavailable = sum(int(r.unavailable_advice) for r in responses)
        self.unavailable += unavailable
        if unavailable:
            self._log.warning(f'run {self._run + 1} of {self._trial}: {unavailable} advice '
                              'requests went unanswered (adviser unavailable); this run can '
                              'differ from the embedded backend')
        self._publish(runs)
        return runs

    def _check_end(self, responses: list[Any]) -> str:
        """Why the ended run differs from an undisturbed one, or '' (module docstring)."""
        acts = [0] * len(self._ns)
        for phase, args, _ in self._journal:
            if phase == 'act':
                for i, finished in enumerate(args[1]):
                    acts[i] += not finished
        for name, response, expected in zip(self.names, responses, acts, strict=True):
            if int(response.steps) != expected:
                return (f'{name} reports {response.steps} steps, it was sent {expected} act '
                        'phases (a restarted robot answered before it was rolled back)')
        lost = sum(int(r.unavailable_advice) for r in responses)
        if lost:
            return f'advice went unanswered {lost} times'
        return ''

    def _redo(self) -> tuple[list[int], list[float], list[bool]]:
        """Run the current run again from its start; return its final (states, rewards, done).

        Every robot is rolled back to its checkpoint after the last completed run and the
        world reset to the run's seed; then the lockstep loop of `experiments.loop.run_once`.
        """
        world = self.world
        assert world.seed is not None
        self._journal, self._pending_learn, self._poisoned = [], None, ''
        self._roll_back_and_replay()  # an empty journal: the rollback alone
        states = world.reset(world.seed, self._run)
        self.begin_run(self._run)
        rewards, done = [0.0] * len(states), [False] * len(states)
        while True:
            self.learn(states, rewards, done)
            result = world.step(self.act(states, done))
            states, rewards, done = list(result.states), list(result.rewards), list(result.done)
            if result.finished or result.truncated:
                return states, rewards, done

    def _end(self, states: list[int], rewards: list[float], done: list[bool]) -> list[Any]:
        return self._client.call_all(EndRun, [
            (f'{ns}/end_run', EndRun.Request(run=self._run, state=int(states[i]),
                                             has_reward=True, reward=float(rewards[i]),
                                             terminal=bool(done[i])))
            for i, ns in enumerate(self._ns)], self._timeouts.checkpoint)

    def _publish(self, runs: list[RobotRun]) -> None:
        metrics = self.world.metrics()
        try:
            record = make_record(metrics.iterations, metrics.effort, metrics.reward, runs,
                                 self.names, self._has_advice)
        except RuntimeError:
            return
        exp, condition, trial = self._spec.key
        self._backend.metrics.publish(conversions.run_metrics_message(
            int(exp), str(condition), int(trial), self._run + 1, record))  # from 1, as runs.csv
        self._log.info(f'exp {exp} {condition} trial {trial} run {self._run + 1}: '
                       f'{record.iterations} iterations, effort {record.effort}, avg reward '
                       f'{record.avg_reward:.3f}')




class _TrialResources:
    """What one trial started: released once, by whichever of its team and world closes first."""

    def __init__(self, processes: list[NodeProcess], client: GraphClient | None,
                 owns_rclpy: bool) -> None:
        self.processes = processes
        self._client = client
        self._owns_rclpy = owns_rclpy
        self._released = False

    def release(self) -> None:
        if self._released:
            return
        self._released = True
        stop_all(self.processes)
        if self._client is not None:
            self._client.close()
        if self._owns_rclpy:
            import rclpy

            rclpy.try_shutdown()


def _sink() -> TextIO | None:
    """Where started nodes' lines go: stdout, or nowhere with PREFERENCE_ADVICE_ROS_QUIET."""
    if os.environ.get('PREFERENCE_ADVICE_ROS_QUIET', '') in ('', '0'):
        return None
    return open(os.devnull, 'w')  # noqa: SIM115 - lives as long as the nodes it serves


def _start_experts(spec: TeamSpec, prefix: str, sink: TextIO | None) -> tuple[
        list[NodeProcess], list[str]]:
    processes, namespaces = [], []
    for k, expert in enumerate(spec.experts):
        # Numbered after the acting robots: an expert's robot name must differ from theirs
        # (a robot never advises a requester of its own name).
        index = len(spec.robots) + k
        ns = _expert_namespace(prefix, index)
        processes.append(NodeProcess(
            f'expert_{k}', NODE_MODULES['robot_node'],
            ros_args(ns, {'robot_id': index, 'robot_type': expert.robot_type,
                          'mechanism': 'none', 'team_size': max(1, len(spec.robots)),
                          'frozen': True, 'publish': False, **dotted(spec.learning)},
                     team_params_files('robot')),
            sink=sink))
        namespaces.append(ns)
    return processes, namespaces


def _start_team(spec: TeamSpec, prefix: str, sink: TextIO | None) -> list[NodeProcess]:
    """A world and the spec's robots under `prefix`, for one standalone trial."""
    processes = [NodeProcess('world', NODE_MODULES['world_node'], ros_args(
        prefix, {'robot_types': list(spec.robot_types),
                 'max_iterations': spec.max_iterations, 'publish_every': 0,
                 **dotted({'arena': spec.arena} if spec.arena else {})},
        team_params_files('world')), sink=sink)]
    try:
        for i, robot in enumerate(spec.robots):
            processes.append(robot_process(
                i, robot.robot_type, namespace_prefix=prefix, sink=sink,
                params_files=team_params_files('robot'),
                params={'team_size': len(spec.robots), 'mechanism': robot.mechanism,
                        'publish': False, **dotted(spec.learning)}))
    except BaseException:
        stop_all(processes)
        raise
    return processes


def make_team_and_world(spec: TeamSpec) -> tuple[RosTeam, RosWorld]:
    """The runner's factory for backend `ros` when no `RosBackend` object is given.

    Every trial gets a client of its own, closed with the trial. Attached to the team under
    $PREFERENCE_ADVICE_ROS_ATTACH when it is set; else the trial starts a world and robots
    of its own under a fresh prefix and stops them when it ends.
    """
    attached = ATTACH_ENV in os.environ
    owns = ensure_init()
    client = GraphClient(f'coordinator_{os.getpid()}')
    prefix = os.environ[ATTACH_ENV] if attached else f'/pa{os.getpid()}_{os.urandom(4).hex()}'
    ros = RosBackend(client, prefix, owns_client=True, owns_rclpy=owns)
    processes: list[NodeProcess] = []
    try:
        if not attached:
            processes = _start_team(spec, ros.prefix, _sink())
    except BaseException:
        _TrialResources([], client, owns).release()
        raise
    return ros.make_team_and_world(spec, processes)
