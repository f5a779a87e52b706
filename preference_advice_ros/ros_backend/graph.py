"""A client of the team's graph for code that is not itself a callback.

The coordinator, the demo, the benchmark and the tests drive robots and the world from plain
Python code. `GraphClient` owns a node spun by a SingleThreadedExecutor in a background
thread (the fastest round trips on these machines, see the ros2-jazzy-from-pypi note) and
offers `call(...)`: a request waited on with a timeout, safe because the caller is never an
executor callback. `call_many` sends one request to each of several robots at once and waits
for all (the lockstep phases fan out this way).

The calls' clients belong to a callback group no executor runs (`CallerWaits`): the calling
thread sends the requests, waits on a wait set of just those clients and takes the responses
itself. Handing every response over from the spin thread (a wait set of every entity of the
node rebuilt per response, a future, an Event) cost the coordinator about half its CPU per
lockstep call (`preference-advice bench ros`).
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Sequence
from typing import Any

import rclpy
from rclpy.callback_groups import CallbackGroup
from rclpy.exceptions import InvalidHandle
from rclpy.executors import ExternalShutdownException, ShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node

#: Seconds of one wait for responses while a `stop` event may end the call (how late at most
#: a stop is seen).
STOP_SLICE_S = 0.05


class CallError(RuntimeError):
    """A service call failed: not on the graph, no answer in time, or refused."""

    def __init__(self, service: str, reason: str) -> None:
        self.service = service
        self.reason = reason
        super().__init__(f'{service}: {reason}')


class CallerWaits(CallbackGroup):
    """A callback group no executor runs: its clients' responses are taken by the caller.

    Executors leave out every entity their group refuses (`can_execute`), so a client in this
    group is never in an executor's wait set and its responses stay for `GraphClient`.
    """

    def can_execute(self, entity: Any) -> bool:
        """Never: no executor takes these clients' responses."""
        return False

    def beginning_execution(self, entity: Any) -> bool:
        """Never (see `can_execute`)."""
        return False

    def ending_execution(self, entity: Any) -> None:
        """Nothing to release."""


class GraphClient:
    """A node in a background executor thread, for service calls from ordinary code."""

    def __init__(self, name: str, context: Any = None, node: Node | None = None) -> None:
        """Create the node and start spinning it, or use a node someone else spins.

        Args:
            name: The node's name (ignored when `node` is given).
            context: An rclpy context (default: the global one; `rclpy.init` must be done).
            node: An existing node spun by its owner's executor (for example the coordinator
                node, which spins in its `main`); then no thread is started here.
        """
        self._clients: dict[tuple[type, str], Any] = {}
        # Clients of `call_many`, waited on by the caller; one lock each, so that two threads
        # calling one service never take each other's responses.
        self._direct: dict[tuple[type, str], tuple[Any, threading.Lock]] = {}
        self._caller_waits = CallerWaits()
        self._direct_lock = threading.Lock()
        #: Set it to end every call being waited for at once (CallError 'stopped'): the
        #: coordinator's Ctrl-C need not wait out a call's timeout.
        self.stop: threading.Event | None = None
        #: With `measure` set, every call's request and response are counted and their
        #: serialized (CDR) sizes summed (for `bench ros`; it costs a serialization each).
        self.measure = False
        self.messages = 0
        self.bytes = 0
        if node is not None:
            self.node = node
            self._executor = None
            self._thread = None
            return
        self.node = Node(name, context=context, start_parameter_services=False)
        self._executor = SingleThreadedExecutor(context=context)
        self._executor.add_node(self.node)
        self._thread = SpinThread(self._executor, self.node, f'{name}-spin')
        self._thread.start()

    def client(self, srv_type: type, service: str) -> Any:
        """Return (creating once) a client of `service`."""
        key = (srv_type, service)
        if key not in self._clients:
            self._clients[key] = self.node.create_client(srv_type, service)
        return self._clients[key]

    def _direct_client(self, srv_type: type, service: str) -> tuple[Any, threading.Lock]:
        """Return (creating once) the caller-waited client of `service` and its lock."""
        key = (srv_type, service)
        with self._direct_lock:
            if key not in self._direct:
                self._direct[key] = (self.node.create_client(
                    srv_type, service, callback_group=self._caller_waits), threading.Lock())
            return self._direct[key]

    def wait_for(self, services: Sequence[tuple[type, str]], timeout: float) -> list[str]:
        """Wait until every service is on the graph; return those still missing."""
        deadline = time.monotonic() + timeout
        missing = list(services)
        while missing:
            missing = [s for s in missing if not self._direct_client(*s)[0].service_is_ready()]
            if not missing or time.monotonic() >= deadline:
                break
            time.sleep(0.02)
        return [name for _, name in missing]

    def call(self, srv_type: type, service: str, request: Any, timeout: float,
             check: bool = True, attempts: int = 1) -> Any:
        """Send `request` and wait for the response.

        Args:
            srv_type: The service type.
            service: The service's full name.
            request: The request.
            timeout: Seconds to wait for the answer.
            check: Raise CallError when the response has `success` false.
            attempts: Send an idempotent request up to this many times when no answer
                comes (see `call_many`).

        Raises:
            CallError: If the service is not on the graph, does not answer within
                `timeout`, or (with `check`) refuses.
        """
        return self.call_many([(srv_type, service, request)], timeout, check, attempts)[0]

    def call_all(self, srv_type: type, calls: Sequence[tuple[str, Any]], timeout: float,
                 check: bool = True, attempts: int = 1) -> list[Any]:
        """`call_many` for requests of one service type: calls are (service, request)."""
        return self.call_many([(srv_type, service, request) for service, request in calls],
                              timeout, check, attempts)

    def call_many(self, calls: Sequence[tuple[type, str, Any]], timeout: float,
                  check: bool = True, attempts: int = 1) -> list[Any]:
        """Send every (type, service, request) at once, wait for all; responses in order.

        Args:
            calls: (service type, service name, request) of every call.
            timeout: Seconds to wait for all answers (per attempt).
            check: Raise CallError when a response has `success` false.
            attempts: For idempotent requests only (configure, reset): resend the calls that
                got no answer, up to this many attempts in all. Fast DDS can drop the
                response to a client's very first request when the server has not yet
                matched the client's response reader; a resend then succeeds.

        Raises:
            CallError: For the first call that failed (see `call`).
        """
        for attempt in range(attempts):
            try:
                return self._call_many(calls, timeout, check)
            except CallError as error:
                if attempt + 1 >= attempts or not error.reason.startswith('no answer'):
                    raise
        raise AssertionError('unreachable')

    def _call_many(self, calls: Sequence[tuple[type, str, Any]], timeout: float,
                   check: bool) -> list[Any]:
        entries = [self._direct_client(srv_type, service) for srv_type, service, _ in calls]
        for (client, _), (srv_type, service, request) in zip(entries, calls, strict=True):
            if not isinstance(request, srv_type.Request):
                raise TypeError(f'{service}: a {type(request).__name__} is not a '
                                f'{srv_type.__name__} request')
            if not client.service_is_ready() and not client.wait_for_service(
                    timeout_sec=timeout):
                raise CallError(service, 'not on the graph')
        # One lock per client, taken in one order (no two callers deadlock).
        locks = sorted({id(lock): lock for _, lock in entries}.items())
        with contextlib.ExitStack() as held:
            for _, lock in locks:
                held.enter_context(lock)
            responses = self._exchange([client for client, _ in entries], calls, timeout)
        if self.measure:
            from rclpy.serialization import serialize_message

            for (_, _, request), response in zip(calls, responses, strict=True):
                self.messages += 1 + (response is not None)
                self.bytes += len(serialize_message(request))
                if response is not None:
                    self.bytes += len(serialize_message(response))
        if check:
            for response, (_, service, _) in zip(responses, calls, strict=True):
                if response is None:
                    raise CallError(service, 'the request failed')
                if hasattr(response, 'success') and not response.success:
                    raise CallError(service, f'refused: {response.error}')
        return responses

    def _exchange(self, clients: list[Any], calls: Sequence[tuple[type, str, Any]],
                  timeout: float) -> list[Any]:
        """Send every request, then wait on the clients and take the responses, in order.

        A response to an earlier request that timed out arrives with another sequence number
        and is dropped.

        Raises:
            CallError: If an answer does not come within `timeout`, `stop` is set, or the
                node or context goes away.
        """
        responses: list[Any] = [None] * len(calls)
        pending: dict[int, tuple[Any, dict[int, int]]] = {}  # id(client) -> (client, seq -> i)
        try:
            for i, (client, (_, _, request)) in enumerate(zip(clients, calls, strict=True)):
                with client.handle:
                    sequence = client.handle.send_request(request)
                pending.setdefault(id(client), (client, {}))[1][sequence] = i
            deadline = time.monotonic() + timeout
            stop = self.stop
            while pending:
                if stop is not None and stop.is_set():
                    raise CallError(self._slowest(pending, calls), 'stopped')
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise CallError(self._slowest(pending, calls),
                                    f'no answer within {timeout:g} s')
                waited = [client for client, _ in pending.values()]
                self._wait_clients(waited, remaining if stop is None
                                   else min(remaining, STOP_SLICE_S))
                for key, (client, sequences) in list(pending.items()):
                    while sequences:
                        with client.handle:
                            header, response = client.handle.take_response(
                                client.srv_type.Response)
                        if header is None:
                            break
                        i = sequences.pop(header.request_id.sequence_number, None)
                        if i is not None:
                            responses[i] = response
                    if not sequences:
                        del pending[key]
        except (InvalidHandle, _rclpy.RCLError) as error:  # the node or context is gone
            raise CallError(self._slowest(pending, calls) if pending else calls[0][1],
                            f'the request failed: {error}') from None
        return responses

    @staticmethod
    def _slowest(pending: dict[int, tuple[Any, dict[int, int]]],
                 calls: Sequence[tuple[type, str, Any]]) -> str:
        """The service of the first call still without an answer."""
        return calls[min(i for _, sequences in pending.values() for i in sequences.values())][1]

    def _wait_clients(self, clients: list[Any], timeout: float) -> None:
        """Block until a response is ready on one of `clients`, or `timeout` s pass."""
        context = self.node.context
        with contextlib.ExitStack() as handles:
            handles.enter_context(context.handle)
            for client in clients:
                handles.enter_context(client.handle)
            wait_set = _rclpy.WaitSet(0, 0, 0, len(clients), 0, 0, context.handle)
            wait_set.clear_entities()
            for client in clients:
                wait_set.add_client(client.handle)
            wait_set.wait(max(1, int(timeout * 1e9)))

    def close(self) -> None:
        """Stop spinning and destroy the node (not a node given by its owner)."""
        if self._executor is None or self._thread is None:
            return
        if self._thread.stop(timeout=2.0):
            self.node.destroy_node()  # else left to the process's exit (see SpinThread)


class SpinThread:
    """A SingleThreadedExecutor spun in a daemon thread, and stopped without racing rclpy.

    rclpy's `Executor.shutdown()` destroys the executor's guard conditions at once, even
    while another thread is waiting on them (in Jazzy it skips its wait for running
    callbacks), and a DDS thread may then touch freed memory: a robot node died of SIGSEGV
    that way on Ctrl-C (faulthandler: its advice thread inside `wait_set.wait`, the main
    thread just past `shutdown`). So `stop` wakes the spin with a guard condition of its own,
    lets the thread leave `spin_once`, joins it, and only then shuts the executor down.

    Attributes:
        executor: The executor spun.
        thread: The spinning thread.
    """

    def __init__(self, executor: SingleThreadedExecutor, node: Node, name: str) -> None:
        """Prepare to spin `executor` (holding `node`, which gets the wake-up guard)."""
        self.executor = executor
        self._stopping = threading.Event()
        self._wake = node.create_guard_condition(lambda: None)
        self.thread = threading.Thread(target=self._spin, name=name, daemon=True)

    def start(self) -> None:
        """Start spinning."""
        self.thread.start()

    def _spin(self) -> None:
        try:
            while not self._stopping.is_set() and self.executor.context.ok():
                self.executor.spin_once()
        except (KeyboardInterrupt, ExternalShutdownException, ShutdownException):
            pass
        except Exception:
            # A Ctrl-C shuts the context down under the spin (rclpy's signal handler) while
            # the owner stops the node: only an error of a live spin is one.
            if self.executor.context.ok() and not self._stopping.is_set():
                raise

    def stop(self, timeout: float = 2.0) -> bool:
        """End the spin (after the callback running, if any), then shut the executor down.

        Returns:
            True when the thread ended within `timeout` and the executor is shut down;
            False when it is still inside a callback (the executor is then left alone: its
            owner must not destroy the nodes under it).
        """
        self._stopping.set()
        try:
            self._wake.trigger()
        except Exception:  # noqa: BLE001 - a context already shut down: the spin ends anyway
            pass
        if self.thread.ident is not None:
            self.thread.join(timeout)
        if self.thread.is_alive():
            return False
        self.executor.shutdown(timeout_sec=0)
        return True


def ensure_init(args: Sequence[str] | None = None) -> bool:
    """Initialise rclpy once; return True if this call did it (the caller shuts down)."""
    if rclpy.ok():
        return False
    rclpy.init(args=list(args) if args is not None else None)
    return True
