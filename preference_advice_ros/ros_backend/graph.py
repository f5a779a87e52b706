"""A client of the team's graph for code that is not itself a callback.

The coordinator, the demo, the benchmark and the tests drive robots and the world from plain
Python code. `GraphClient` owns a node spun by a SingleThreadedExecutor in a background
thread (the fastest round trips on these machines, see the ros2-jazzy-from-pypi note) and
offers `call(...)`: an async request waited on with a timeout, safe because the caller is
never an executor callback. `call_many` sends one request to each of several robots at once
and waits for all (the lockstep phases fan out this way).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException, ShutdownException, SingleThreadedExecutor
from rclpy.node import Node


class CallError(RuntimeError):
    """A service call failed: not on the graph, no answer in time, or refused."""

    def __init__(self, service: str, reason: str) -> None:
        self.service = service
        self.reason = reason
        super().__init__(f'{service}: {reason}')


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

    def wait_for(self, services: Sequence[tuple[type, str]], timeout: float) -> list[str]:
        """Wait until every service is on the graph; return those still missing."""
        deadline = time.monotonic() + timeout
        missing = list(services)
        while missing:
            missing = [s for s in missing if not self.client(*s).service_is_ready()]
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
        futures = []
        for srv_type, service, request in calls:
            client = self.client(srv_type, service)
            if not client.service_is_ready() and not client.wait_for_service(
                    timeout_sec=timeout):
                for other, done_client in futures:
                    done_client.remove_pending_request(other)
                raise CallError(service, 'not on the graph')
            futures.append((client.call_async(request), client))
        done = threading.Event()
        remaining = [len(futures)]
        lock = threading.Lock()

        def finished(_: Any) -> None:
            with lock:
                remaining[0] -= 1
                if remaining[0] == 0:
                    done.set()

        for future, _ in futures:
            future.add_done_callback(finished)
        stopped = self._wait(done, timeout)
        if not done.is_set():
            slow = ''
            for (future, client), (_, service, _) in zip(futures, calls, strict=True):
                if not future.done():
                    client.remove_pending_request(future)
                    slow = slow or service
            raise CallError(slow, 'stopped' if stopped else f'no answer within {timeout:g} s')
        responses = [future.result() for future, _ in futures]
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

    def _wait(self, done: threading.Event, timeout: float) -> bool:
        """Wait for `done` at most `timeout` s; return True if `stop` ended the wait."""
        stop = self.stop
        if stop is None:
            done.wait(timeout)
            return False
        deadline = time.monotonic() + timeout
        while not done.is_set():
            if stop.is_set():
                return True
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                break
            done.wait(min(remaining, 0.05))
        return False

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
