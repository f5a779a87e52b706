"""A teammate behind a ROS service, seen by the advice mechanisms as a core `Adviser`.

`advise(state)` sends a RequestAdvice request with an async client and waits for the answer
on a `threading.Event` with a timeout (default 50 ms). It is called from inside the robot's
`choose_action` callback, so the clients must belong to a node spun by another executor
thread (robot_node's helper node): that thread takes the response and completes the future
while this one waits. rclpy's sync `Client.call()` is never used (it
waits without a timeout and deadlocks a single-threaded executor).

An adviser that is not on the graph, does not answer in time, or answers with an error or a
malformed answer is unavailable for that request: `advise` returns None, the mechanism goes
on without it, and the failure is counted.

An answer also says how often the adviser has visited the state (`visits`), which the ad hoc
advisers (AdHocTD, AdHocVisit: P_give falls with n_m(s)) read through `visit_count(state)`
right after `advise(state)`, as they read a local adviser's learner.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from preference_advice_interfaces.srv import GetExchangeStats, RequestAdvice
from rclpy.callback_groups import CallbackGroup
from rclpy.node import Node

from preference_advice_ros.core.interfaces import Advice, ExchangeStats
from preference_advice_ros.nodes.validation import check_advice_reply


@dataclass
class AdviserCounters:
    """How requests to one adviser went.

    Attributes:
        requests: Requests sent (advice and exchange statistics).
        answered: Requests answered with a valid answer in time.
        unavailable: Requests that failed: not on the graph, timed out, refused, malformed.
        timeouts: Of `unavailable`, those that timed out.
        last_error: What went wrong last, for logs.
        round_trip_s: Round-trip times of answered requests, in seconds (for benchmarks;
            only kept when `keep_round_trips` is set).
    """

    requests: int = 0
    answered: int = 0
    unavailable: int = 0
    timeouts: int = 0
    last_error: str = ''
    round_trip_s: list[float] = field(default_factory=list)


class RemoteAdviser:
    """An `ExchangeAdviser` whose answers come from another robot node's services.

    Attributes:
        name: The adviser robot's name (robot_<j>).
        timeout_s: Seconds to wait for an answer (may be changed between requests).
        counters: How requests to this adviser went, cumulative.
        failed_since_mark: Requests that failed since the last `mark()`.
    """

    def __init__(self, node: Node, name: str, namespace: str, requester: str,
                 n_actions: int, timeout_s: float, callback_group: CallbackGroup,
                 keep_round_trips: bool = False,
                 own_preferences: Callable[[int], Sequence[float]] | None = None) -> None:
        """Create the clients.

        Args:
            node: The node that owns the clients.
            name: The adviser robot's name.
            namespace: The adviser's namespace, for example /robot_1.
            requester: The asking robot's name (sent in every request).
            n_actions: Number of actions, to check answers.
            timeout_s: How long to wait for an answer before treating the adviser as
                unavailable, in seconds.
            callback_group: The group the clients' responses are taken in; must not be the
                group of the callback that calls `advise`.
            keep_round_trips: Record every round-trip time in `counters.round_trip_s`.
            own_preferences: The asking robot's own K_o(state), sent in every advice
                request when given (a person sees what the robot itself prefers); None
                sends none, as between robots.
        """
        self.name = name
        # The node behind the namespace answers with its own robot name (robot_<j>); for a
        # virtual expert that differs from its adviser name.
        self.robot_name = namespace.rstrip('/').rsplit('/', 1)[-1]
        self._requester = requester
        self._n_actions = n_actions
        self.timeout_s = timeout_s
        self._keep = keep_round_trips
        self._own_preferences = own_preferences
        self._advice_client = node.create_client(
            RequestAdvice, f'{namespace}/request_advice', callback_group=callback_group)
        self._stats_client = node.create_client(
            GetExchangeStats, f'{namespace}/exchange_stats', callback_group=callback_group)
        self.counters = AdviserCounters()
        self.failed_since_mark = 0
        self.tick = 0
        self._visits: tuple[int, int] | None = None  # (state, n_m(state)) of the last answer

    def mark(self, tick: int = 0) -> None:
        """Start an act phase: count failures afresh; ask for answers at lockstep `tick`."""
        self.failed_since_mark = 0
        self.tick = tick

    def _fail(self, error: str, timeout: bool = False) -> None:
        self.counters.unavailable += 1
        self.counters.timeouts += int(timeout)
        self.counters.last_error = error
        self.failed_since_mark += 1

    def _call(self, client, request):  # noqa: ANN001, ANN202 - any service type
        """Send `request`, wait at most the timeout, return the response or None."""
        self.counters.requests += 1
        if not client.service_is_ready():
            self._fail(f'{client.srv_name} is not on the graph')
            return None
        done = threading.Event()
        start = time.perf_counter()
        future = client.call_async(request)
        future.add_done_callback(lambda _: done.set())
        if not done.wait(self.timeout_s):
            client.remove_pending_request(future)
            future.cancel()
            self._fail(f'{client.srv_name} did not answer within {self.timeout_s:g} s',
                       timeout=True)
            return None
        if self._keep:
            self.counters.round_trip_s.append(time.perf_counter() - start)
        response = future.result()
        if response is None:
            self._fail(f'{client.srv_name}: the request failed')
        return response

    def probe(self, deadline_s: float) -> bool:
        """Make sure requests and answers both get through; True once one answer came.

        Fast DDS drops the answer to a first request when the adviser has not yet matched
        this client's response reader (it waits 100 ms for that): a robot probes its
        advisers at every run's start, outside the lockstep, so no advice of the run is
        lost that way. Probes are not counted.
        """
        deadline = time.monotonic() + deadline_s
        request = RequestAdvice.Request(requester=self._requester, state=0)
        while True:
            if self._advice_client.service_is_ready():
                done = threading.Event()
                future = self._advice_client.call_async(request)
                future.add_done_callback(lambda _, event=done: event.set())
                if done.wait(min(0.25, max(0.01, deadline - time.monotonic()))):
                    return future.result() is not None
                self._advice_client.remove_pending_request(future)
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.01)

    def visit_count(self, state: int) -> int | None:
        """n_m(state) as the adviser's last answer said, or None when that was another state.

        `core.baselines.adviser_visits` reads it right after `advise(state)`.
        """
        last = self._visits
        return last[1] if last is not None and last[0] == state else None

    def advise(self, state: int) -> Advice | None:
        """Return the adviser's advice for `state`, or None when it is unavailable."""
        self._visits = None
        own = self._own_preferences
        response = self._call(self._advice_client, RequestAdvice.Request(
            requester=self._requester, state=int(state), tick=self.tick,
            advisee_preferences=[float(k) for k in own(state)] if own is not None else []))
        if response is None:
            return None
        if not response.success:
            self._fail(f'{self.name} refused: {response.error}')
            return None
        advice, error = check_advice_reply(
            expected_adviser=self.robot_name, n_actions=self._n_actions,
            adviser=response.adviser, preferences=response.preferences,
            confidence=response.confidence, known=response.known,
            probabilities=response.probabilities, q_sum=response.q_sum,
            q_values=response.q_values)
        if advice is None:
            self._fail(f'{self.name} sent a malformed answer: {error}')
            return None
        self.counters.answered += 1
        self._visits = (int(state), int(response.visits))
        return advice

    def exchange_stats(self) -> ExchangeStats | None:
        """Return the adviser's Advice Exchange statistics, or None when unavailable."""
        response = self._call(self._stats_client,
                              GetExchangeStats.Request(requester=self._requester))
        if response is None:
            return None
        if not response.success or response.adviser != self.robot_name:
            self._fail(f'{self.name} refused exchange_stats: {response.error}')
            return None
        self.counters.answered += 1
        return ExchangeStats(q_ep=response.q_ep, cq=response.cq, bq=response.bq,
                             runs=response.runs)
