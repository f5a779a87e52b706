"""What every node's `main` shares: start-up refusals, clean interrupts, one name per domain.

- `Interrupts`: a terminal's Ctrl-C reaches a node twice under `ros2 launch` (once through
  the process group, once forwarded by launch), and impatient users press it again. The first
  SIGINT or SIGTERM stops spinning (KeyboardInterrupt); every later one is only counted, so
  the clean-up (destroying nodes and clients) is never interrupted half-way: no traceback, no
  crash, and the exit code the node chose. A node's rclpy installs no signal handler of its
  own (`SignalHandlerOptions.NO`): rclpy's shuts the context down from another thread at the
  signal, under executors still spinning (a wait set built on a context just shut down raised
  RCLError out of `spin`, exit 1), so `NodeMain.spin` waits in short slices instead, and the
  signal is seen between them: while spinning it is only recorded, never raised inside a
  callback or inside rclpy's C++ (where it became a SystemError and a crash).
- `init_ros`: `rclpy.init` with the reason in one line instead of an RCLError traceback when
  the ROS arguments are wrong (a params file that is missing or is not valid YAML).
- `claim_name`: a node refuses to serve under a full name that a live node already serves in
  the same ROS domain (two teams started in one ROS_DOMAIN_ID would mix their calls).
- `finish_parameters`: every parameter is read-only except those a node honours live.
- `NodeMain`: the shape of every node's `main` (ros2/examples: init, spin, on
  KeyboardInterrupt / ExternalShutdownException stop, finally destroy the node and shut
  down), with the refusals above as one line on stderr and exit code 2.
"""

from __future__ import annotations

import contextlib
import copy
import faulthandler
import json
import os
import re
import signal
import socket
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any

import rclpy
import yaml
from rcl_interfaces.msg import SetParametersResult
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from preference_advice_ros.nodes.parameters import EXIT_BAD_PARAMETER, ParameterError

#: Seconds a node listens for a live node of its own full name before it serves. Measured
#: on the 2-core development machine while other test suites ran (load 5-12): a running node
#: was on the new process's graph after 0.01-1.2 s and heard 0.01-0.1 s later; one in ten
#: took 2.6 s. A node that did not hear in time still yields as soon as it hears (below).
CLAIM_WAIT_S = 3.0
#: Once another node of the same name is on the graph, how long to wait for its claim: a
#: node that died stays on the graph for a while but says nothing, and is not waited for
#: longer than this (a respawned robot starts this much later).
CLAIM_CONFIRM_S = 5.0

#: Seconds of one wait of `NodeMain.spin`: how late at most a Ctrl-C is seen by an idle node.
SPIN_SLICE_S = 0.1

#: Seconds `NodeMain` waits for each executor's running callbacks when the node stops.
EXECUTOR_STOP_S = 2.0

#: The hidden topic (under the node's own name) on which nodes announce themselves.
CLAIM_TOPIC = '~/_instance'
_CLAIM_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)


#: Appended to the description of a read-only parameter (`ros2 param describe`).
READ_ONLY = ' Read-only: fixed at start (restart the node to change it).'


class Refused(Exception):
    """The node cannot start here; the message says why and what to do."""


class Interrupts:
    """SIGINT/SIGTERM handling: the first signal interrupts, the others are only counted.

    Attributes:
        received: The signals received so far, in order.
    """

    def __init__(self) -> None:
        """Install the handlers; signals received while the modules imported count first."""
        from preference_advice_ros.nodes import EARLY_SIGNALS

        self.received: list[int] = list(EARLY_SIGNALS)
        self._quiet = False
        self._deferred = False
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._handle)

    def _handle(self, signum: int, frame: Any) -> None:  # noqa: ARG002 - signal handler
        self.received.append(signum)
        if len(self.received) == 1 and not self._quiet and not self._deferred:
            raise KeyboardInterrupt(signal.Signals(signum).name)

    @contextlib.contextmanager
    def deferred(self) -> Iterator[None]:
        """Inside, signals are only recorded; the caller checks `received` and stops.

        An exception raised by a Python handler while rclpy's C++ builds a request's
        Python object (a service taking a request as the signal lands) comes out as a
        SystemError instead, and the node died with a traceback on a plain Ctrl-C.
        """
        self._deferred = True
        try:
            yield
        finally:
            self._deferred = False

    def quiet(self) -> None:
        """From now on only count signals (the node is cleaning up and will exit)."""
        self._quiet = True

    def ignore(self) -> None:
        """Ignore SIGINT and SIGTERM from now on: call it last, just before `main` returns.

        The interpreter resets Python-level handlers to the default at exit, and a Ctrl-C
        arriving then would still kill the process (exit -2). An ignored signal stays ignored.
        """
        self._quiet = True
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)

    @property
    def exit_code(self) -> int:
        """128 + the first signal's number (130 for SIGINT, 143 for SIGTERM), else 0."""
        return 128 + self.received[0] if self.received else 0


def _params_files(args: Sequence[str]) -> list[str]:
    files = []
    for i, arg in enumerate(args):
        if arg == '--params-file' and i + 1 < len(args):
            files.append(args[i + 1])
    return files


def _explain_ros_args(args: Sequence[str], error: Exception) -> str:
    """One line naming the bad file and where, from PyYAML when it can tell."""
    for path in _params_files(args):
        if not os.path.isfile(path):
            return f'parameter file {path} does not exist'
        try:
            with open(path, encoding='utf-8') as handle:
                data = yaml.safe_load(handle)
        except yaml.MarkedYAMLError as bad:
            mark = bad.problem_mark
            where = f' at line {mark.line + 1}, column {mark.column + 1}' if mark else ''
            return f'parameter file {path} is not valid YAML{where}: {bad.problem}'
        except (OSError, yaml.YAMLError) as bad:
            return f'parameter file {path} cannot be read: {bad}'
        if not isinstance(data, dict) or not all(
                isinstance(v, dict) and 'ros__parameters' in v for v in data.values()):
            return (f'parameter file {path} is not a ROS parameter file (each top-level key '
                    'is a node name holding a `ros__parameters:` mapping)')
    # rcl's own words, without the C source locations it appends.
    text = re.sub(r',? at /[^\s,]+:\d+', '', str(error))
    return f'bad ROS arguments: {text.removeprefix("failed to initialize rcl: ")}'


def init_ros(args: Sequence[str] | None, *, own_signals: bool = False) -> str:
    """`rclpy.init(args=args)`; return '' or why the ROS arguments were refused.

    own_signals: the caller handles SIGINT/SIGTERM itself (`Interrupts`), so rclpy installs
    no handler (see the module docstring); else rclpy's own.
    """
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    from rclpy.signals import SignalHandlerOptions

    options = SignalHandlerOptions.NO if own_signals else SignalHandlerOptions.ALL
    try:
        rclpy.init(args=args, signal_handler_options=options)
    except _rclpy.RCLError as error:
        return _explain_ros_args(list(sys.argv if args is None else args), error)
    return ''


def domain_text(node: Node) -> str:
    """`ROS_DOMAIN_ID=<n>` of the node's context, saying when it is the default."""
    domain = node.context.get_domain_id()
    unset = '' if os.environ.get('ROS_DOMAIN_ID', '').strip() else ' (unset: the default)'
    return f'ROS_DOMAIN_ID={domain}{unset}'


class _Claim:
    """This process's claim to a node's full name: (start time, host, pid, nonce)."""

    def __init__(self, node: Node) -> None:
        self.node = node
        self.mine = {'started': time.time_ns(), 'host': socket.gethostname(),
                     'pid': os.getpid(), 'nonce': os.urandom(6).hex()}
        self.older: dict | None = None
        self.on_older: Callable[[str], None] | None = None
        self._pub = node.create_publisher(String, CLAIM_TOPIC, _CLAIM_QOS)
        self.topic = self._pub.topic_name
        node.create_subscription(String, CLAIM_TOPIC, self._heard, _CLAIM_QOS)
        self._pub.publish(String(data=json.dumps(self.mine)))

    def _key(self, claim: dict) -> tuple:
        return (claim['started'], claim['nonce'])

    def _heard(self, message: String) -> None:
        try:
            other = json.loads(message.data)
            key = self._key(other)
        except (ValueError, KeyError, TypeError):
            return
        if other.get('nonce') == self.mine['nonce'] or key > self._key(self.mine):
            return  # ourselves, or a newer one (it refuses itself)
        if self.older is None:
            self.older = other
            if self.on_older is not None:
                self.on_older(self.reason())

    def reason(self) -> str:
        other = self.older or {}
        name = self.node.get_fully_qualified_name()
        ago = max(0.0, (time.time_ns() - int(other.get('started', 0))) / 1e9)
        domain = self.node.context.get_domain_id()
        return (f'another {name} is already running in {domain_text(self.node)} (pid '
                f'{other.get("pid")} on {other.get("host")}, started {ago:.0f} s ago). Two '
                "teams in one ROS domain would answer each other's calls; start this one "
                f'with another ROS_DOMAIN_ID (for example ROS_DOMAIN_ID={domain + 1}), or '
                'under another namespace, or stop the other first')


def claim_name(node: Node, wait_s: float = CLAIM_WAIT_S,
               on_later_duplicate: Callable[[str], None] | None = None) -> None:
    """Listen `wait_s` for a live node of this node's full name; refuse if one is older.

    Call it before the node creates its services. A node that died leaves its name on the
    graph for a while, but it announces nothing, so a restarted node is not refused. Later,
    should an older live node of the same name appear (one the wait did not hear),
    `on_later_duplicate(reason)` is called (from the node's executor).

    Raises:
        Refused: If an older live node already has this name, naming ROS_DOMAIN_ID.
    """
    claim = _Claim(node)
    topic = claim.topic
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        deadline = time.monotonic() + wait_s
        extended = False
        while claim.older is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=min(0.05, max(0.0, deadline - time.monotonic())))
            if not extended and node.count_publishers(topic) > 1:
                # Another node of this name is on the graph: wait for its claim (a dead one
                # never sends it).
                extended = True
                deadline = max(deadline, time.monotonic() + CLAIM_CONFIRM_S)
    finally:
        executor.remove_node(node)
        executor.shutdown(timeout_sec=0.5)
    if claim.older is not None:
        raise Refused(claim.reason())
    claim.on_older = on_later_duplicate
    node._pa_claim = claim  # keep the subscription's owner alive with the node


def finish_parameters(node: Node, names: Iterable[str],
                      live: dict[str, Callable[[Any], None]] | None = None) -> None:
    """Make every parameter in `names` read-only except the `live` ones, which are applied.

    `ros2 param set` on a read-only parameter is refused with "Trying to set a read-only
    parameter"; `ros2 param describe` shows it read-only. A live parameter's new value (range
    and type already checked by rclpy against its descriptor) is passed to its function.
    """
    live = dict(live or {})
    for name in names:
        if name in live:
            continue
        descriptor = copy.deepcopy(node.describe_parameter(name))  # rclpy's own object
        descriptor.read_only = True
        descriptor.description = descriptor.description.rstrip() + READ_ONLY
        node.set_descriptor(name, descriptor)

    def check(parameters: list) -> SetParametersResult:
        for parameter in parameters:
            value = parameter.value
            if parameter.name in live and isinstance(value, float) and value != value:
                return SetParametersResult(successful=False, reason=f'{parameter.name}: NaN')
        return SetParametersResult(successful=True)

    def apply(parameters: list) -> None:
        for parameter in parameters:
            if parameter.name in live:
                live[parameter.name](parameter.value)
                node.get_logger().info(f'parameter {parameter.name} set to {parameter.value!r}')

    node.add_on_set_parameters_callback(check)
    node.add_post_set_parameters_callback(apply)


def cleanup_quietly(steps: Sequence[Callable[[], Any]]) -> None:
    """Run every clean-up step, even when one fails (a node half-built, a context gone)."""
    for step in steps:
        try:
            step()
        except Exception as error:  # noqa: BLE001 - clean-up goes on; say what failed
            print(f'clean-up: {type(error).__name__}: {error}', file=sys.stderr)


class NodeMain:
    """A node's `main` around its spin: refusals, interrupts and clean-up, the same for all.

        def main(args=None) -> int:
            with NodeMain('world_node', args) as run:
                node = run.start(WorldNode)
                executor = run.executors[0]
                executor.add_node(node)
                run.spin(executor)
            return run.code

    `start` initialises rclpy and builds the node; a bad ROS argument, a `ParameterError` or a
    `Refused` ends the block with one line `<name>: refused to start: ...` on stderr and code
    2. Ctrl-C or SIGTERM (however many times) or an external shutdown ends it cleanly: code 0,
    or what `on_interrupt(exit code of the signal)` returns. On the way out the `cleanup`
    steps run (even when one fails), then the node is destroyed and rclpy shut down; a node
    whose `refused` says it gave its name up later exits with 2 too.

    Run as the node's own process (`exit_at_end`), once the node was built, the process then
    ends at once with that code (`os._exit`, after flushing stdout and stderr; a node refused
    while being built is left to the interpreter, which destroys it): every node, executor and
    the context are gone by then, and what is left, the interpreter's finalisation, can abort the
    process ("terminate called without an active exception", exit 134) when any thread is still
    inside an rclpy call; a daemon thread reacquiring the GIL while the interpreter finalises is
    unwound through C++ code that cannot be unwound (ros2/rclpy#1484). A robot aborted so after
    a clean Ctrl-C once in CI (2026-12-16); test_node_main.py reproduces it. An exception the
    block does not handle is printed as usual and ends the process with 1.

    Attributes:
        code: The process's exit code, once the block has ended (the body may set it).
        node: The node, once built.
        executors: The executors `start` made for the node, before building it.
        cleanup: Steps to run before the node is destroyed, in order.
        threads: Threads the body started that touch rclpy; should one outlive the clean-up,
            the process ends at once with its code (`os._exit`), because a thread still
            inside rclpy while the interpreter finalises can crash it.
        on_interrupt: Called with the signal's exit code (130, 143; 0 for a shutdown) when
            the spin is interrupted; returns the exit code.
    """

    def __init__(self, name: str, args: Sequence[str] | None,
                 exit_at_end: bool | None = None) -> None:
        """Install the signal handlers (before `rclpy.init`, see `Interrupts`).

        Also faulthandler: should the C layers under rclpy ever crash the process, stderr
        shows every Python thread's stack instead of a bare "Segmentation fault".

        Args:
            name: The node's name, for its one-line messages.
            args: The ROS arguments (`None`: the process's).
            exit_at_end: End the process when the block ends, once everything is cleaned up
                (see the class docstring); default: when this process is that node (its
                console script or `python -m`), never when `main` is called by other code.
        """
        if not faulthandler.is_enabled():
            faulthandler.enable()
        from preference_advice_ros.nodes import this_node

        self.name = name
        self.args = args
        witness(name)
        self.exit_at_end = this_node() == name if exit_at_end is None else exit_at_end
        self.interrupts = Interrupts()
        self.code = 0
        self.node: Any = None
        self.cleanup: list[Callable[[], Any]] = []
        self.threads: list[threading.Thread] = []
        self.on_interrupt: Callable[[int], int] | None = None
        self.executors: list[Executor] = []
        self._initialised = False

    def __enter__(self) -> NodeMain:
        return self

    def spin(self, executor: Executor) -> None:
        """Spin `executor` until a signal (KeyboardInterrupt) or the context's shutdown.

        In slices of `SPIN_SLICE_S`: a signal's Python handler runs only between them, since
        rclpy installs none to wake the wait (see the module docstring). Work that arrives
        is taken at once; only an idle node wakes, 1 / SPIN_SLICE_S times a second.
        """
        context = executor.context
        with self.interrupts.deferred():
            while context.ok() and not self.interrupts.received:
                executor.spin_once(timeout_sec=SPIN_SLICE_S)
        if self.interrupts.received:
            raise KeyboardInterrupt(signal.Signals(self.interrupts.received[0]).name)

    def start(self, make: Callable[[], Node], executors: int = 1, *,
              events: bool = False) -> Any:
        """Initialise rclpy with the arguments, make the executors, then build the node.

        The executors (`self.executors`, single-threaded) exist before `make()` runs, so
        once the node has said it is ready a Ctrl-C can no longer land in an executor's
        construction (an invalid context there leaves a half-built executor behind).

        Args:
            make: Builds the node.
            executors: How many executors to make.
            events: Make the first one rclpy's EventsExecutor: it dispatches from C++ and
                rebuilds no wait set per event, so a service call costs its server about a
                third of the CPU a SingleThreadedExecutor takes (`preference-advice bench
                ros`). Only for nodes whose callbacks are plain functions (it does not run
                coroutines) and whose entities all exist before it spins.

        Raises:
            Refused: If the ROS arguments are refused (the block ends with code 2).
        """
        if self.interrupts.received:  # while the node's modules imported (nodes/__init__.py)
            raise KeyboardInterrupt(signal.Signals(self.interrupts.received[0]).name)
        error = init_ros(self.args, own_signals=True)
        if error:
            raise Refused(error)
        self._initialised = True
        self.executors = [SingleThreadedExecutor() for _ in range(executors)]
        if events:
            from rclpy.experimental import EventsExecutor

            self.executors[0] = EventsExecutor()
        self.node = make()
        return self.node

    def __exit__(self, kind: type | None, error: BaseException | None, trace: Any) -> bool:
        handled = kind is None
        if kind is not None and issubclass(kind, (ParameterError, Refused)):
            print(f'{self.name}: refused to start: {error}', file=sys.stderr)
            self.code, handled = EXIT_BAD_PARAMETER, True
        elif kind is not None and issubclass(kind, (KeyboardInterrupt,
                                                     ExternalShutdownException)):
            self.interrupts.quiet()  # a second Ctrl-C changes nothing: stopping is bounded
            if self.on_interrupt is not None:
                self.code = self.on_interrupt(self.interrupts.exit_code)
            handled = True
        self.interrupts.quiet()
        stuck: list[str] = []
        if self._initialised:
            cleanup_quietly(self.cleanup)
            stuck = [t.name for t in self.threads if t.is_alive()]
            if not stuck:
                # Every executor is shut down (its wake-up and signal guard conditions
                # destroyed) before any node goes, and only once no thread spins it: rclpy
                # is not safe against either under a live wait (ros_backend.graph.SpinThread).
                node = self.node
                cleanup_quietly([*(lambda e=e: e.shutdown(timeout_sec=EXECUTOR_STOP_S)
                                   for e in self.executors),
                                 *([node.destroy_node] if node is not None else []),
                                 rclpy.try_shutdown])
        refused = getattr(self.node, 'refused', '')
        if refused:
            print(f'{self.name}: stopped: {refused}', file=sys.stderr)
            self.code = EXIT_BAD_PARAMETER
        self.interrupts.ignore()
        if stuck and handled:
            # Nothing more is destroyed under them, and the interpreter is not finalised
            # under them either (a thread inside rclpy then can crash it): exit at once.
            print(f'{self.name}: thread(s) {", ".join(stuck)} did not stop in time; exiting '
                  'without waiting for them', file=sys.stderr)
            _exit_now(self.code)
        # Only once the node was built: a node that refused while being built is destroyed
        # by the interpreter (never half-built and left to its participant's lease).
        if self.exit_at_end and self.node is not None and not (
                kind is not None and issubclass(kind, SystemExit)):
            if not handled:
                traceback.print_exception(kind, error, trace)
                self.code = 1
            _exit_now(self.code)
        return handled


#: A file every node appends a line to as its main begins: `<PYTEST_CURRENT_TEST>\t<name>`.
#: The test suite sets it, to check that the tests it counts as starting nodes really do.
WITNESS_ENV = 'PREFERENCE_ADVICE_NODE_WITNESS'


def witness(name: str) -> None:
    """Append this node's start to the witness file, if the environment names one."""
    path = os.environ.get(WITNESS_ENV)
    if not path:
        return
    line = f'{os.environ.get("PYTEST_CURRENT_TEST", "")}\t{name}\n'.encode()
    with contextlib.suppress(OSError):  # one short O_APPEND write: whole lines, any writers
        fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(fd, line)
        finally:
            os.close(fd)


def _exit_now(code: int) -> None:
    """End the process with `code` now: flush stdout and stderr, skip the finalisation."""
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    os._exit(code)


__all__ = ['CLAIM_CONFIRM_S', 'CLAIM_WAIT_S', 'READ_ONLY', 'SPIN_SLICE_S', 'Interrupts',
           'NodeMain', 'Refused', 'claim_name', 'cleanup_quietly', 'domain_text',
           'finish_parameters', 'init_ros']
