"""robot_node: one robot of the team, a thin ROS 2 adapter around a core `RobotAgent`.

Start one per robot, in namespace /robot_<i> (or <prefix>/robot_<i>):

    ros2 run preference_advice_ros robot_node --ros-args -r __ns:=/robot_0 -p robot_id:=0 \
        -p robot_type:=S-NR

Services (relative to the namespace):
    request_advice  RequestAdvice     this robot's advice for a state, from its own Q-table
    exchange_stats  GetExchangeStats  its Advice Exchange statistics
    configure       ConfigureRobot    a fresh learner for a trial, or a rollback
    begin_run, learn, choose_action, end_run   the lockstep phases (the coordinator calls)
Topics:
    preference      PreferenceVector  preference levels and confidence, every act phase
    advice_events   AdviceEvent       what the advice mechanism did, every act phase

Threads: the lockstep services run on the node's own executor, rclpy's EventsExecutor (the
coordinator calls them one at a time per robot; it costs a call about a third of the CPU a
SingleThreadedExecutor does). request_advice, exchange_stats and the clients to the advisers
live on a helper node (`robot_node_advice`, same namespace) spun by a SingleThreadedExecutor
in its own thread (request_advice is a coroutine, which the EventsExecutor does not run), so
teammates are answered, and advisers' answers are taken, while this robot is itself inside
choose_action waiting for them. The helper ignores the process's global ROS arguments (it
gets the namespace explicitly), so a `-r __node:=...` from `ros2 launch` renames only the
robot node itself. (Two single-threaded executors measured 0.8 ms per round trip here,
rclpy's MultiThreadedExecutor 1.5 ms: see `preference-advice bench ros`.) No callback ever
calls a sync `Client.call()`.

Lockstep ticks: the coordinator numbers every iteration's learn phase (`tick`); an advisee
passes its tick in every advice request, and an adviser answers only once it has learned that
tick (and refuses a tick it has passed), so advice is always read between a tick's learn and
the next, as in the embedded loop, even when learn and act arrive in one call. A tick the
lockstep cannot reach (beyond the next one) is refused at once (`validation.check_tick`). A
request that must wait for the next tick waits as a suspended coroutine (an async callback),
never in the advice thread: the thread goes on answering other requests and taking this
robot's own advisers' answers; the lockstep's learn answers the waiters, and a timer refuses
those still waiting after the advice timeout. At most MAX_WAITING requests of one requester
wait at once.

Checkpoints: end_run writes <checkpoint_dir>/<trial>/robot_<i>.after_<n>.ckpt (12.7 MB).
Only what a rollback can ask for is kept: the state after the last two completed runs (the
team's last completed run, and this robot's one more). A trial's files are removed when
the coordinator says the trial is over (configure with restore_runs TRIAL_OVER) and, should
that call not arrive, when this process is configured for another trial.

Parameters: `advice_timeout`, `adviser_wait` and `publish` take effect at once when set
(`ros2 param set`); every other parameter is read-only (it shapes the learner or the team
built at start). Topics number runs from 1 and trials from 0, as runs.csv does.
"""

from __future__ import annotations

import json
import os
import queue
import re
import sys
import threading
import time
from pathlib import Path

from preference_advice_interfaces.msg import AdviceEvent, PreferenceVector
from preference_advice_interfaces.srv import (
    BeginRun,
    ChooseAction,
    ConfigureRobot,
    EndRun,
    GetExchangeStats,
    LearnStep,
    RequestAdvice,
)
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.parameter import Parameter

from preference_advice_ros.atomic import atomic_write_bytes
from preference_advice_ros.core.agent import RobotAgent
from preference_advice_ros.core.baselines import adviser_visits
from preference_advice_ros.core.checkpoint import CheckpointError, CheckpointStore
from preference_advice_ros.core.corruption import (
    CORRUPTIONS,
    RandomAdviser,
    corrupt,
    corruption_seed,
)
from preference_advice_ros.core.factory import kept_relevance, make_agent
from preference_advice_ros.core.params import LEARNING_PARAMS, MECHANISMS
from preference_advice_ros.nodes import conversions, faults
from preference_advice_ros.nodes.parameters import (
    ParameterError,
    Spec,
    declare,
    section_specs,
)
from preference_advice_ros.nodes.remote_adviser import RemoteAdviser
from preference_advice_ros.nodes.running import (
    READ_ONLY,
    NodeMain,
    claim_name,
    finish_parameters,
)
from preference_advice_ros.nodes.validation import (
    FRESH_TRIAL,
    ROBOT_NAME,
    TRIAL_OVER,
    answer_advice_request,
    check_restore_runs,
    check_tick,
    robot_name,
)
from preference_advice_ros.ros_backend.graph import SpinThread
from preference_advice_ros.world.state import N_ACTIONS, N_STATES, ROBOT_TYPES

#: Checkpoints of a trial kept per robot: the last two completed-run counts, so that every
#: robot can roll back to the end of the last run the whole team completed.
KEEP_CHECKPOINTS = 2

#: Advice requests of one requester that may wait for a tick at once. A teammate has one
#: outstanding request per adviser; the rest is room for clients that borrow its name (they
#: cannot take every place and so refuse its own request) while memory stays bounded.
MAX_WAITING = 8

#: Shortest period of the timer that refuses waiting advice requests at their deadline (it
#: is armed for the earliest deadline, so it fires only when a request really times out).
MIN_EXPIRY_S = 0.001

_SAFE = re.compile(r'[^A-Za-z0-9_.-]')

PARAMETERS = (
    Spec('robot_id', 0, 'Index i of this robot; its name is robot_<i> and its namespace '
         'must end in /robot_<i>. Below team_size, unless the robot is a frozen expert.',
         0, 255),
    Spec('robot_type', 'S-NR', "The robot's type (paper section 4): Slow/Fast, "
         'Non-Rugged/Rugged.', choices=ROBOT_TYPES),
    Spec('team_size', 4, 'Robots on the acting team (robot_0 .. robot_<n-1>); only they may '
         'ask this robot for advice.', 1, 64),
    Spec('mechanism', 'preference', 'Advice mechanism of the learner built at start (a '
         'coordinator may configure another per trial).', choices=tuple(MECHANISMS)),
    Spec('seed', 0, "Seed of the robot's own generator for the learner built at start.",
         0, 2**63 - 1),
    Spec('advice_timeout', 0.05, 'Seconds to wait for an adviser before treating it as '
         'unavailable for that request (issue 6: default 50 ms). Live: a new value applies '
         'from the next request.', 0.001, 60.0),
    Spec('adviser_wait', 10.0, 'Seconds begin_run waits for every adviser to appear on the '
         'graph before it goes on without the missing ones. Live.', 0.0, 600.0),
    Spec('checkpoint_dir', '', 'Folder of the per-run checkpoints; empty: '
         '$ROS_HOME/preference_advice_ros/checkpoints (ROS_HOME defaults to ~/.ros).'),
    Spec('load', '', 'A checkpoint to load the learner built at start from (an expert).'),
    Spec('frozen', False, 'Never update the learner (a virtual expert that only advises).'),
    Spec('publish', True, 'Publish preference and advice_events at every act phase. Live.'),
    Spec('advice_corruption', 'none', "How this robot's answers to its advisees are corrupted "
         '(experiment 6, core/corruption.py): liar = its preference levels mirrored in rank '
         '(it recommends its worst action), random = fresh random levels each answer, frozen '
         '= the answers of its learner as it was when configured. Its own learning and its '
         "exchange statistics stay honest. A coordinator sets each trial's in configure "
         '(its advice_corruption field; empty keeps this one).', choices=CORRUPTIONS),
    Spec('extra_advice_timeout', 3.0, 'Seconds to wait for an extra adviser (extra_advisers: '
         'a person, 2 s to answer by default, or the teacher) before treating it as '
         'unavailable for that request.', 0.001, 60.0),
)

#: Parameters applied while the node runs; every other one is read-only.
LIVE_PARAMETERS = ('advice_timeout', 'adviser_wait', 'publish')
ADVISERS_DESCRIPTION = ('Names of the advisers of the learner built at start (robot_<j>); '
                        "default: every teammate. A coordinator configures each trial's.")
EXTRA_ADVISERS_DESCRIPTION = (
    'Advisers that are not robots, polled after the advisers of every trial: their '
    "namespaces relative to the team's prefix, which are also their names (for example "
    '[human] for `preference-advice human --robot robot_<i>`, or [teacher]). They get this '
    "robot's own preference levels with each request. Preference Advice only (Advice "
    "Exchange needs an adviser's Q statistics, which they do not have). Default: none.")

# ROS ranges are inclusive; the core checks exclusive bounds itself (from_mapping), and a
# refusal there is reported under the parameter's name too. Names, defaults, ranges and
# descriptions all come from the core's dataclasses (`describe()`), so a new hyperparameter
# in core/params.py becomes a node parameter without an edit here.


def learning_specs() -> list[Spec]:
    """Node parameters `<section>.<field>` for every learning hyperparameter."""
    # config/learning.yaml read now (the `paper` profile); a launcher passes a profile's and
    # --set's values as parameters over these.
    return [spec for section, cls in LEARNING_PARAMS.items()
            for spec in section_specs(section, cls, cls.from_config().to_dict(),
                                      f'config/learning.yaml {section}.{{key}}')]


def _safe(text: str) -> str:
    return _SAFE.sub('_', text) or '_'


class RandomDraws:
    """A random adviser's generator as a checkpoint (`CheckpointStore` saves and loads it).

    A rollback to the end of run n must give the answers the adviser would give after n
    runs: its generator's state then is kept beside the learner's checkpoint.
    """

    def __init__(self, adviser: RandomAdviser) -> None:
        self.adviser = adviser

    def save(self, path: Path) -> None:
        """Write the generator's state as JSON, atomically."""
        atomic_write_bytes(path, json.dumps(self.adviser.rng.bit_generator.state).encode())

    def load(self, path: Path) -> None:
        """Set the generator to the state in `path`.

        Raises:
            CheckpointError: If the file is missing or is not a generator's state.
        """
        try:
            self.adviser.rng.bit_generator.state = json.loads(Path(path).read_text())
        except (OSError, ValueError, TypeError, KeyError) as error:
            raise CheckpointError(f"{path}: not a random adviser's state ({error})") from None


class TickWaiter:
    """An advice request waiting for its tick, awaited by the service's coroutine.

    `error` stays None while it waits; '' when the tick is learned (answer), else why it is
    refused. Set under the node's tick lock by the lockstep thread or the expiry timer; the
    advice executor resumes the coroutine, which then sees it.
    """

    __slots__ = ('deadline', 'error', 'requester', 'tick')

    def __init__(self, tick: int, requester: str, deadline: float) -> None:
        self.tick = tick
        self.requester = requester
        self.deadline = deadline
        self.error: str | None = None

    def __await__(self):  # noqa: ANN204 - a generator, as rclpy's Task drives it
        while self.error is None:
            yield
        return self.error


class RobotNode(Node):
    """One robot: serves advice from its learner and runs the lockstep phases."""

    def __init__(self) -> None:
        """Declare and check the parameters, build the learner, create the interfaces.

        Raises:
            ParameterError: If a parameter is out of range, of the wrong type, or invalid.
        """
        super().__init__('robot_node')
        values = declare(self, PARAMETERS)
        learning = declare(self, learning_specs())
        self._fq = self.get_fully_qualified_name()
        self.robot_id = int(values['robot_id'])
        self.robot_name = robot_name(self.robot_id)
        self.refused = ''
        self._stopping = False
        namespace = self.get_namespace()
        if namespace.rstrip('/').rsplit('/', 1)[-1] != self.robot_name:
            raise ParameterError(self._fq, 'robot_id', (
                f'robot_id {self.robot_id} needs the node in namespace .../{self.robot_name}, '
                f'it is in {namespace!r} (start it with --ros-args -r __ns:=/{self.robot_name} '
                f'-p robot_id:={self.robot_id})'))
        team_size = int(values['team_size'])
        if self.robot_id >= team_size and not values['frozen']:
            raise ParameterError(self._fq, 'robot_id', (
                f'robot_id {self.robot_id} is not on a team of {team_size} (robot_0 .. '
                f'robot_{team_size - 1}); set team_size, or frozen:=true for a virtual '
                'expert outside the team'))
        self.parent_namespace = namespace.rstrip('/').rsplit('/', 1)[0]
        self.robot_type = values['robot_type']
        self.timeout_s = float(values['advice_timeout'])
        self.adviser_wait_s = float(values['adviser_wait'])
        self.publish = bool(values['publish'])
        self.advice_corruption = str(values['advice_corruption'])
        self.n_states, self.n_actions = N_STATES, N_ACTIONS
        self._fault = faults.plan_for(self.robot_name)  # None unless a fault test asks
        self._params = self._learning_params(learning)
        checkpoint_dir = values['checkpoint_dir']
        if not checkpoint_dir:
            ros_home = os.environ.get('ROS_HOME', os.path.join(os.path.expanduser('~'), '.ros'))
            checkpoint_dir = os.path.join(ros_home, 'preference_advice_ros', 'checkpoints')
        self.checkpoint_dir = Path(checkpoint_dir)

        team = [robot_name(i) for i in range(team_size)]
        advisers = self._declare_advisers([name for name in team if name != self.robot_name])
        for name in advisers:
            if not re.fullmatch(r'[A-Za-z][A-Za-z0-9_]*', name) or name == self.robot_name:
                raise ParameterError(self._fq, 'advisers', (
                    f'{name!r} is not a teammate name (robot_<j>, not this robot)'))
        self.extra_timeout_s = float(values['extra_advice_timeout'])
        self.extra_names = self._declare_extra_advisers()

        # Before anything is served: a live robot of this name (another team in this
        # ROS_DOMAIN_ID) keeps it.
        claim_name(self, on_later_duplicate=self._later_duplicate)

        self._lockstep_group = MutuallyExclusiveCallbackGroup()
        # The helper node of the advice service and the adviser clients (see the docstring).
        # Plumbing only: no parameter services or rosout (fewer entities in its wait set),
        # and not renamed by the process's `-r __node:=` (ros2 launch passes one).
        self.advice_node = Node('robot_node_advice', namespace=namespace,
                                context=self.context, start_parameter_services=False,
                                enable_rosout=False, use_global_arguments=False)
        self._advice_group = ReentrantCallbackGroup()
        self._client_group = ReentrantCallbackGroup()
        self._lock = threading.Lock()  # configure vs. advice answers
        self._tick_lock = threading.Lock()  # the tick state and the waiters below
        self.learned_tick = 0
        self._next_tick_known = False  # a tick learned since the last configure
        self._in_trial = False  # a coordinator has configured this robot
        self._waiters: list[TickWaiter] = []
        self._held_trial = ''  # the trial whose checkpoints this process keeps
        self.run = 0
        self.iteration = 0
        self.trial = 'default'
        self._unavailable_run = 0
        self._requests_at_begin = 0
        self.agent: RobotAgent
        self.team: list[str]
        self.advisers: list[RemoteAdviser]
        self._clients_by_ns: dict[str, RemoteAdviser] = {}
        self._extra: list[RemoteAdviser] = []
        error = self._configure(
            trial='default', robot_type=self.robot_type, mechanism=values['mechanism'],
            seed=int(values['seed']), advisers=advisers,
            namespaces=[f'{self.parent_namespace}/{a}' for a in advisers], team=team,
            frozen=bool(values['frozen']), load=values['load'], restore_runs=-1,
            write_checkpoints=False)
        if error:
            raise ParameterError(self._fq, 'load' if values['load'] else 'mechanism', error)

        self._preference_pub = self.create_publisher(PreferenceVector, 'preference', 10)
        self._event_pub = self.create_publisher(AdviceEvent, 'advice_events', 10)
        self._outbox: queue.SimpleQueue = queue.SimpleQueue()
        self.publisher_thread = threading.Thread(target=self._publisher_loop, daemon=True,
                                                 name='publisher')
        self.publisher_thread.start()
        # Wakes the advice executor when the lockstep thread answers a waiting request.
        self._advice_wake = self.advice_node.create_guard_condition(
            lambda: None, callback_group=self._advice_group)
        # Armed for the earliest waiting deadline only (no periodic checks while requests
        # wait: the learn that answers them wakes the advice executor itself).
        self._expiry = self.advice_node.create_timer(
            self.timeout_s, self._expire_waiters, callback_group=self._advice_group)
        self._expiry.cancel()
        self._expiry_at: float | None = None  # the deadline the timer is armed for
        self.advice_node.create_service(RequestAdvice, 'request_advice',
                                        self._on_request_advice,
                                        callback_group=self._advice_group)
        self.advice_node.create_service(GetExchangeStats, 'exchange_stats',
                                        self._on_exchange_stats,
                                        callback_group=self._advice_group)
        for srv_type, name, callback in (
                (ConfigureRobot, 'configure', self._on_configure),
                (BeginRun, 'begin_run', self._on_begin_run),
                (LearnStep, 'learn', self._on_learn),
                (ChooseAction, 'choose_action', self._on_choose_action),
                (EndRun, 'end_run', self._on_end_run)):
            self.create_service(srv_type, name, callback, callback_group=self._lockstep_group)
        finish_parameters(self, [*(spec.name for spec in PARAMETERS), *learning], live={
            'advice_timeout': self._set_advice_timeout,
            'adviser_wait': lambda value: setattr(self, 'adviser_wait_s', float(value)),
            'publish': lambda value: setattr(self, 'publish', bool(value))})
        self.get_logger().info(
            f'{self.robot_name} ({self.robot_type}) ready: mechanism {values["mechanism"]}, '
            f'advisers {", ".join(advisers) or "none"}, advice timeout '
            f'{self.timeout_s * 1000:g} ms, checkpoints in {self.checkpoint_dir}')

    # --- set-up --------------------------------------------------------------------------

    def _declare_advisers(self, teammates: list[str]) -> list[str]:
        """Declare `advisers`, defaulting to the teammates (typed even when there are none)."""
        descriptor = ParameterDescriptor(description=ADVISERS_DESCRIPTION + READ_ONLY,
                                         read_only=True)
        # An empty list cannot carry its type (rclpy would take it for bytes): without
        # teammates the parameter is typed but unset.
        default = teammates or Parameter.Type.STRING_ARRAY
        value = self.declare_parameter('advisers', default, descriptor).value
        return [str(a) for a in value or ()]

    def _declare_extra_advisers(self) -> list[str]:
        """Declare `extra_advisers` (typed, unset by default) and check the names."""
        descriptor = ParameterDescriptor(description=EXTRA_ADVISERS_DESCRIPTION + READ_ONLY,
                                         read_only=True)
        value = self.declare_parameter('extra_advisers', Parameter.Type.STRING_ARRAY,
                                       descriptor).value
        names = [str(a) for a in value or ()]
        for name in names:
            if not re.fullmatch(r'[A-Za-z][A-Za-z0-9_]*', name) or ROBOT_NAME.match(name):
                raise ParameterError(self._fq, 'extra_advisers', (
                    f'{name!r} is not an adviser name (letters, digits and _, not robot_<j>: '
                    'teammates are `advisers`)'))
        if len(set(names)) != len(names):
            raise ParameterError(self._fq, 'extra_advisers', f'{names} names one twice')
        return names

    def _extra_advisers(self) -> list[RemoteAdviser]:
        """The extra advisers' clients (made once): own timeout, sent this robot's K_o(s)."""
        if len(self._extra) != len(self.extra_names):
            self._extra = [RemoteAdviser(
                self.advice_node, name, f'{self.parent_namespace}/{name}', self.robot_name,
                self.n_actions, self.extra_timeout_s, self._client_group,
                own_preferences=lambda state: self.agent.advise(state).preferences)
                for name in self.extra_names]
        return self._extra

    def _set_advice_timeout(self, value: float) -> None:
        self.timeout_s = float(value)
        for adviser in self._clients_by_ns.values():
            adviser.timeout_s = self.timeout_s

    def _later_duplicate(self, reason: str) -> None:
        """An older live robot of this name turned up after start: leave it the name."""
        self.refused = reason
        self.get_logger().error(f'stopping: {reason}')
        self.context.try_shutdown()

    def stopping(self) -> None:
        """Refuse the advice requests waiting for a tick (the node is shutting down)."""
        with self._tick_lock:
            self._stopping = True
            for waiter in self._waiters:
                waiter.error = f'{self.robot_name} is shutting down'
            self._waiters.clear()
        self._wake_advice()

    def _learning_params(self, learning: dict) -> dict:
        out = {}
        for section, cls in LEARNING_PARAMS.items():
            prefix = section + '.'
            mapping = {k[len(prefix):]: v for k, v in learning.items() if k.startswith(prefix)}
            try:
                out[section] = cls.from_mapping(mapping)
            except ValueError as error:
                key = next((k for k in mapping if f'.{k}:' in str(error)), '')
                raise ParameterError(self._fq, f'{section}.{key}' if key else section,
                                     str(error)) from None
        return out


    def _adviser(self, name: str, namespace: str) -> RemoteAdviser:
        key = f'{name}@{namespace}'
        if key not in self._clients_by_ns:  # clients are reused across trials
            self._clients_by_ns[key] = RemoteAdviser(
                self.advice_node, name, namespace, self.robot_name, self.n_actions, self.timeout_s,
                self._client_group)
        return self._clients_by_ns[key]

    def _draws(self, trial: str) -> CheckpointStore:
        """A random adviser's generator states of `trial`, beside the learner's checkpoints."""
        return CheckpointStore(self.checkpoint_dir / _safe(trial),
                               f'{self.robot_name}.random_after_', digits=6,
                               keep=KEEP_CHECKPOINTS)

    def _checkpoints(self, trial: str) -> CheckpointStore:
        """This robot's checkpoints of `trial`: <checkpoint_dir>/<trial>/robot_<i>.after_<n>."""
        return CheckpointStore(self.checkpoint_dir / _safe(trial), f'{self.robot_name}.after_',
                               digits=6, keep=KEEP_CHECKPOINTS)

    def _trial_params(self, learning: str) -> tuple[dict, str]:
        """The learning parameters of a trial: `learning` (ConfigureRobot) over the node's.

        Returns:
            (section -> parameter object, error); the error is '' on success.
        """
        if not learning:
            return self._params, ''
        try:
            sections = json.loads(learning)
        except ValueError as error:
            return {}, f'learning is not JSON: {error}'
        if not isinstance(sections, dict) or not all(
                isinstance(v, dict) for v in sections.values()):
            return {}, ('learning must be a JSON object {section: {key: value}}, got '
                        f'{learning[:200]!r}')
        unknown = sorted(set(sections) - set(LEARNING_PARAMS))
        if unknown:
            return {}, f'learning: unknown section(s) {unknown}; known: {sorted(LEARNING_PARAMS)}'
        params = dict(self._params)
        try:
            for section, values in sections.items():
                params[section] = LEARNING_PARAMS[section].from_mapping(values)
        except (TypeError, ValueError) as error:
            return {}, f'learning: {error}'
        return params, ''

    def _configure(self, *, trial: str, robot_type: str, mechanism: str, seed: int,
                   advisers: list[str], namespaces: list[str], team: list[str], frozen: bool,
                   load: str, restore_runs: int, write_checkpoints: bool = True,
                   advice_corruption: str = '', learning: str = '') -> str:
        """Build (or restore) the learner; return an error, or '' on success."""
        error = check_restore_runs(restore_runs)
        if error:
            return error
        if restore_runs == TRIAL_OVER:
            return self._end_trial(trial)
        if robot_type != self.robot_type:
            return (f'robot_type {robot_type!r} requested, this robot is {self.robot_type} '
                    '(its robot_type parameter)')
        if mechanism not in MECHANISMS:
            return f'mechanism {mechanism!r} is not one of {", ".join(MECHANISMS)}'
        if len(advisers) != len(namespaces):
            return (f'{len(advisers)} advisers but {len(namespaces)} adviser namespaces')
        if self.robot_name in advisers:
            return f'{self.robot_name} cannot be its own adviser'
        corruption = advice_corruption or self.advice_corruption
        if corruption not in CORRUPTIONS:
            return f'advice_corruption {corruption!r} is not one of {", ".join(CORRUPTIONS)}'
        params, error = self._trial_params(learning)
        if error:
            return error
        try:
            agent = make_agent(self.robot_name, self.robot_type, mechanism, seed, self.n_states,
                               self.n_actions, params)
            if load:
                agent.load(load, check_name=False)
            if frozen:
                agent.freeze()
            # Its answers, corrupted for every advisee (the random adviser's own seed). Wrapped
            # before a restore: a frozen novice is the learner as the trial started, as in the
            # embedded backend, not as it was rolled back to.
            answerer = corrupt(agent, corruption, corruption_seed(seed)
                               if corruption == 'random' else None)
            if restore_runs >= 0 and not frozen:
                self._checkpoints(trial).restore(agent, restore_runs)
                if isinstance(answerer, RandomAdviser):
                    self._draws(trial).restore(RandomDraws(answerer), restore_runs)
        except (CheckpointError, OSError, ValueError) as error:
            return f'cannot build the learner: {error}'
        if restore_runs == FRESH_TRIAL and self._held_trial and self._held_trial != trial:
            # The coordinator has gone on to another trial: the last one is complete (or
            # abandoned, and a rerun starts it afresh), so no rollback can ask for its files.
            self._remove_checkpoints(self._held_trial)
        if restore_runs == FRESH_TRIAL and write_checkpoints and not frozen:
            self._remove_checkpoints(trial)  # a new trial of the same name starts afresh
        if write_checkpoints and not frozen:
            self._held_trial = trial
        remote = [self._adviser(a, ns) for a, ns in zip(advisers, namespaces, strict=True)]
        if mechanism == 'preference':  # Advice Exchange needs an adviser's Q statistics
            remote += self._extra_advisers()
        with self._lock:
            self.agent = agent
            self._answerer = answerer
            self.team = list(team)
            self.advisers = remote
            self.trial = trial
            self.mechanism = mechanism
            self.corruption = corruption
            self.frozen = frozen
            self._write_checkpoints = write_checkpoints and not frozen
        if write_checkpoints:  # a coordinator's configure, not the one at start
            with self._tick_lock:
                self._in_trial = True
                self._next_tick_known = False  # a new count, or a rollback's replay
        return ''

    def _remove_checkpoints(self, trial: str) -> None:
        """Remove this robot's checkpoints of `trial` (and the folder, once empty)."""
        self._checkpoints(trial).clear()
        self._draws(trial).clear()
        if trial == self._held_trial:
            self._held_trial = ''

    def _end_trial(self, trial: str) -> str:
        """The coordinator's word that `trial` is over: its checkpoints go, the learner stays."""
        try:
            self._remove_checkpoints(trial)
        except OSError as error:
            return f'checkpoints of trial {trial} not removed: {error}'
        return ''

    # --- advice (read only) ----------------------------------------------------------------

    def _tick_answer(self, tick: int, requester: str) -> TickWaiter | str:
        """What becomes of a request at `tick`: '' (answer now), a refusal, or a waiter."""
        if tick == 0 or self.frozen:  # a frozen expert's table never changes
            return ''
        with self._tick_lock:
            if self._stopping:
                return f'{self.robot_name} is shutting down'
            wait, error = check_tick(self.robot_name, tick, self.learned_tick,
                                     self._next_tick_known, self._in_trial)
            if not wait:
                return error
            waiting = sum(w.requester == requester for w in self._waiters)
            if waiting >= MAX_WAITING:
                return (f'{requester} already has {waiting} advice requests waiting for a tick '
                        f'of {self.robot_name} (at most {MAX_WAITING}); asked for tick {tick}')
            waiter = TickWaiter(tick, requester, time.monotonic() + self.timeout_s)
            self._waiters.append(waiter)
        if self._expiry_at is None or waiter.deadline < self._expiry_at:
            self._arm_expiry(waiter.deadline)
        return waiter

    def _arm_expiry(self, deadline: float) -> None:
        """Fire the expiry timer at `deadline` (the advice executor's thread only)."""
        self._expiry_at = deadline
        delay = max(MIN_EXPIRY_S, deadline - time.monotonic())
        self._expiry.timer_period_ns = int(delay * 1e9)
        self._expiry.reset()

    def _set_tick(self, tick: int) -> None:
        if not tick:
            return
        with self._tick_lock:
            self.learned_tick = tick
            self._next_tick_known = True
            kept = []
            for waiter in self._waiters:
                wait, error = check_tick(self.robot_name, waiter.tick, tick, True, True)
                if wait:
                    kept.append(waiter)
                else:
                    waiter.error = error
            answered = len(kept) != len(self._waiters)
            self._waiters = kept
        if answered:
            self._wake_advice()

    def _expire_waiters(self) -> None:
        """Refuse the requests that waited the advice timeout (the advice executor's timer)."""
        now = time.monotonic()
        with self._tick_lock:
            kept = []
            for waiter in self._waiters:
                if now < waiter.deadline:
                    kept.append(waiter)
                else:
                    waiter.error = (f'{self.robot_name} has not learned tick {waiter.tick} '
                                    f'within {self.timeout_s:g} s (it is at tick '
                                    f'{self.learned_tick})')
            self._waiters = kept
            earliest = min((w.deadline for w in kept), default=None)
        if earliest is None:
            self._expiry.cancel()
            self._expiry_at = None
        else:
            self._arm_expiry(earliest)

    def _wake_advice(self) -> None:
        try:
            self._advice_wake.trigger()
        except Exception:  # noqa: BLE001 - shutting down: no executor left to wake
            pass

    async def _on_request_advice(self, request: RequestAdvice.Request,
                                 response: RequestAdvice.Response) -> RequestAdvice.Response:
        # A coroutine: a request that waits for its tick is suspended here while the advice
        # executor serves everything else.
        team = self.team
        error = ''
        if request.requester in team:
            outcome = self._tick_answer(int(request.tick), str(request.requester))
            error = await outcome if isinstance(outcome, TickWaiter) else outcome
        answerer = self._answerer  # read after the wait: a configure may have come
        if self._fault is not None and not error and request.tick:
            iteration = self.iteration  # dies once the next lockstep phase has begun
            self._fault.at('silent_advice', until=lambda: self.iteration != iteration,
                           trial=self.trial, run=self.run, iteration=iteration)
        if error:
            response.success, response.error, response.adviser = False, error, self.robot_name
            return response
        reply = answer_advice_request(
            own_name=self.robot_name, team=team, n_states=self.n_states, n_actions=self.n_actions,
            requester=request.requester, state=request.state,
            advisee_preferences=request.advisee_preferences, advise=answerer.advise)
        if reply.success:
            # n_m(s), read with the answer (after the same tick's learn): the ad hoc advisers'
            # P_give needs it, and a remote adviser has no other way to say it.
            response.visits = int(adviser_visits(answerer, int(request.state)) or 0)
        return conversions.fill_advice_response(response, self.robot_name, reply)

    def _on_exchange_stats(self, request: GetExchangeStats.Request,
                           response: GetExchangeStats.Response) -> GetExchangeStats.Response:
        response.adviser = self.robot_name
        if request.requester not in self.team or request.requester == self.robot_name:
            response.success = False
            response.error = f'requester {request.requester!r} is not a teammate'
            return response
        stats = self.agent.exchange_stats()
        response.success = True
        response.q_ep, response.cq, response.bq = stats.q_ep, stats.cq, stats.bq
        response.runs = int(stats.runs)
        return response

    # --- lockstep ----------------------------------------------------------------------------

    def _on_configure(self, request: ConfigureRobot.Request,
                      response: ConfigureRobot.Response) -> ConfigureRobot.Response:
        error = self._configure(
            trial=request.trial, robot_type=request.robot_type, mechanism=request.mechanism,
            seed=int(request.seed), advisers=list(request.advisers),
            namespaces=list(request.adviser_namespaces), team=list(request.team),
            frozen=request.frozen, load=request.load, restore_runs=int(request.restore_runs),
            advice_corruption=request.advice_corruption, learning=request.learning)
        response.success = not error
        response.error = error
        response.completed_runs = int(self.agent.runs)
        if error:
            self.get_logger().error(f'configure refused: {error}')
        elif request.restore_runs == TRIAL_OVER:
            self.get_logger().info(f'trial {request.trial} is over: its checkpoints are removed')
        else:
            self.get_logger().info(
                f'configured for trial {request.trial}: {request.mechanism}, seed '
                f'{request.seed}, advisers {", ".join(request.advisers) or "none"}'
                + (f', answers corrupted: {self.corruption}' if self.corruption != 'none'
                   else '')
                + (f', restored after {request.restore_runs} runs'
                   if request.restore_runs >= 0 else ''))
        return response

    def _on_begin_run(self, request: BeginRun.Request,
                      response: BeginRun.Response) -> BeginRun.Response:
        agent = self.agent
        response.completed_runs = int(agent.runs)
        if request.run != agent.runs and not self.frozen:
            response.success = False
            response.error = (f'run {request.run} requested but {self.robot_name} has completed '
                              f'{agent.runs} runs of trial {self.trial}')
            return response
        missing = [a for a in self.advisers if not a.probe(self.adviser_wait_s)]
        if missing:
            self.get_logger().warning(
                'advisers not on the graph at the start of run '
                f'{request.run}: {", ".join(a.name for a in missing)}')
        agent.begin_run()
        self.run = int(request.run)
        self.iteration = 0
        self._unavailable_run = 0
        self._requests_at_begin = sum(a.counters.requests for a in self.advisers)
        response.success = True
        return response

    def _on_learn(self, request: LearnStep.Request,
                  response: LearnStep.Response) -> LearnStep.Response:
        try:
            self.agent.learn(int(request.state),
                             float(request.reward) if request.has_reward else None,
                             bool(request.terminal))
        except ValueError as error:
            response.success, response.error = False, str(error)
            return response
        self.iteration = int(request.iteration)
        self._set_tick(int(request.tick))
        response.success = True
        return response

    def _on_choose_action(self, request: ChooseAction.Request,
                          response: ChooseAction.Response) -> ChooseAction.Response:
        agent = self.agent
        state = int(request.state)
        tick = int(request.tick)
        for adviser in self.advisers:
            adviser.mark(tick)
        try:
            if request.learn_first:
                agent.learn(state, float(request.reward) if request.has_reward else None,
                            False)
                self.iteration = int(request.iteration)
                self._set_tick(tick)
            action = agent.act(state, self.advisers)
        except ValueError as error:
            response.success, response.error = False, str(error)
            return response
        if self._fault is not None:
            self._fault.at('mid_act', trial=self.trial, run=self.run,
                           iteration=int(request.iteration))
        decision = agent.last_decision
        self._unavailable_run += sum(a.failed_since_mark for a in self.advisers)
        response.success = True
        response.action = int(action)
        response.requested = bool(decision.requested)
        response.accepted = int(decision.accepted)
        if self.publish:
            self._publish_step(int(request.iteration), state, action, decision)
        return response

    def _publish_step(self, iteration: int, state: int, action: int, decision) -> None:  # noqa: ANN001
        # Only cheap reads here; the messages are built and published by the publisher
        # thread, after the response has gone back to the coordinator.
        agent = self.agent
        relevance = agent.relevance()
        # Runs are numbered from 1 on the topics, as in runs.csv (self.run counts from 0).
        self._outbox.put((self.run + 1, iteration, state, action, agent.advise(state),
                          int(agent.learner.visits[state]), decision,
                          [(a.name, relevance.get(a.name, 0.0)) for a in self.advisers]))

    def _publisher_loop(self) -> None:
        while True:
            item = self._outbox.get()
            if item is None:
                return
            run, iteration, state, action, advice, visits, decision, relevance = item
            try:
                self._preference_pub.publish(conversions.preference_message(
                    self.robot_name, run, iteration, state, advice, visits))
                self._event_pub.publish(conversions.advice_event_message(
                    self.robot_name, run, iteration, state, decision.requested, decision.polled,
                    decision.accepted_by, decision.unavailable, relevance, action))
            except Exception as error:  # noqa: BLE001 - shutting down: nothing left to publish to
                self.get_logger().debug(f'publish skipped: {error}')

    def stop_publisher(self) -> None:
        """Publish what is queued, then stop the publisher thread."""
        self._outbox.put(None)
        self.publisher_thread.join(timeout=2.0)

    def _on_end_run(self, request: EndRun.Request, response: EndRun.Response) -> EndRun.Response:
        agent = self.agent
        if self._fault is not None:
            self._fault.at('before_end_run', trial=self.trial, run=int(request.run))
        if request.run != self.run or agent.runs != request.run:
            response.success = False
            response.error = (f'end of run {request.run} requested; {self.robot_name} is in run '
                              f'{self.run} with {agent.runs} runs completed')
            return response
        try:
            agent.learn(int(request.state),
                        float(request.reward) if request.has_reward else None,
                        bool(request.terminal))
        except ValueError as error:
            response.success, response.error = False, str(error)
            return response
        stats = agent.end_run()
        if self._write_checkpoints:
            try:
                self._checkpoints(self.trial).save(agent, agent.runs)  # atomic (core)
                if isinstance(self._answerer, RandomAdviser):
                    self._draws(self.trial).save(RandomDraws(self._answerer), agent.runs)
            except OSError as error:
                response.success = False
                response.error = f'checkpoint not written: {error}'
                return response
            if self._fault is not None:
                self._fault.at('after_checkpoint', trial=self.trial, run=int(request.run))
        response.success = True
        response.steps = int(stats.steps)
        response.requested_steps = int(stats.requested_steps)
        response.accepted_steps = int(stats.accepted_steps)
        response.total_reward = float(stats.total_reward)
        kept = kept_relevance(self.mechanism, stats, [a.name for a in self.advisers])
        response.advisers = [name for name, _ in kept]
        response.relevance = [omega for _, omega in kept]
        response.unavailable_advice = int(self._unavailable_run)
        response.advice_requests = int(sum(a.counters.requests for a in self.advisers)
                                       - self._requests_at_begin)
        response.advice_polls = int(stats.polls)
        response.advice_given = int(stats.accepts)
        return response



def main(args: list[str] | None = None) -> int:
    """Run one robot node until Ctrl-C or shutdown.

    Returns:
        0 after a clean stop (Ctrl-C, SIGTERM or shutdown, however many times), 2 when it
        refused to start (a bad parameter or params file, or its name taken in the domain).
    """
    with NodeMain('robot_node', args) as run:
        # The lockstep node's callbacks are plain functions: the EventsExecutor runs them. The
        # advice node's request_advice is a coroutine, which only the SingleThreadedExecutor
        # runs.
        node = run.start(RobotNode, executors=2, events=True)
        executor, advice_executor = run.executors
        run.cleanup.append(node.stopping)
        advice_executor.add_node(node.advice_node)
        advice = SpinThread(advice_executor, node.advice_node, 'advice')
        advice.start()
        run.threads += [advice.thread, node.publisher_thread]

        def destroy_advice_node() -> None:
            if advice.thread.is_alive():  # never destroy a node under a live spin
                print('robot_node: the advice thread did not stop in time; its node is left '
                      'to the exit', file=sys.stderr)
                return
            node.advice_node.destroy_node()

        run.cleanup += [advice.stop, node.stop_publisher, destroy_advice_node]
        executor.add_node(node)
        run.spin(executor)
    return run.code


if __name__ == '__main__':
    sys.exit(main())


__all__ = ['RobotNode', 'main']
