"""GraphClient's calls, whose responses the calling thread takes itself (no executor).

A server in this process answers RequestAdvice with the request's state in `adviser`, so
every response can be matched to its request: a late answer to a call that timed out is
never taken for the next call's, and two threads calling one service each get their own.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator

import pytest

rclpy = pytest.importorskip('rclpy')
pytest.importorskip('preference_advice_interfaces')

from preference_advice_interfaces.srv import RequestAdvice  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402

from preference_advice_ros.ros_backend.graph import CallError, GraphClient, SpinThread  # noqa: E402

SERVICE = '/graph_client_test/echo'


class EchoServer:
    """Echoes the request's state; holds the answers to states in `held` until `release`."""

    def __init__(self, context: rclpy.Context) -> None:
        self.node = Node('graph_client_echo', context=context, start_parameter_services=False)
        self.held: set[int] = set()
        self.release = threading.Event()
        self.node.create_service(RequestAdvice, SERVICE, self._echo)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.spin = SpinThread(self.executor, self.node, 'echo')
        self.spin.start()

    def _echo(self, request: RequestAdvice.Request,
              response: RequestAdvice.Response) -> RequestAdvice.Response:
        if request.state in self.held:
            self.release.wait(30.0)
        response.success = True
        response.adviser = str(request.state)
        return response

    def close(self) -> None:
        self.release.set()
        if self.spin.stop(timeout=5.0):
            self.node.destroy_node()


@pytest.fixture
def echo(graph: GraphClient) -> Iterator[EchoServer]:
    server = EchoServer(graph.node.context)
    assert graph.wait_for([(RequestAdvice, SERVICE)], 30.0) == []
    # Open the response path (a first response can be dropped before the match).
    graph.call(RequestAdvice, SERVICE, RequestAdvice.Request(state=1), 1.0, attempts=10)
    yield server
    server.close()


def test_a_late_answer_is_not_taken_for_the_next_call(graph: GraphClient,
                                                      echo: EchoServer) -> None:
    echo.held.add(7)
    with pytest.raises(CallError, match='no answer within 0.3 s'):
        graph.call(RequestAdvice, SERVICE, RequestAdvice.Request(state=7), 0.3)
    echo.release.set()  # the answer to 7 now arrives, after its call gave up
    echo.held.clear()
    for state in (8, 9):
        response = graph.call(RequestAdvice, SERVICE, RequestAdvice.Request(state=state), 10.0)
        assert response.adviser == str(state)


def test_calls_of_several_threads_get_their_own_answers(graph: GraphClient,
                                                        echo: EchoServer) -> None:
    wrong: list[tuple[int, str]] = []
    errors: list[BaseException] = []

    def calls(base: int) -> None:
        try:
            for k in range(40):
                state = base + k
                (first, second) = graph.call_many(
                    [(RequestAdvice, SERVICE, RequestAdvice.Request(state=state)),
                     (RequestAdvice, SERVICE, RequestAdvice.Request(state=state + 500))], 10.0)
                for expected, response in ((state, first), (state + 500, second)):
                    if response.adviser != str(expected):
                        wrong.append((expected, response.adviser))
        except BaseException as error:  # noqa: BLE001 - reported below
            errors.append(error)

    threads = [threading.Thread(target=calls, args=(1000 * (i + 1),)) for i in range(3)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(120.0)
    assert not any(t.is_alive() for t in threads)
    assert errors == [] and wrong == []


def test_a_set_stop_ends_the_wait(graph: GraphClient, echo: EchoServer) -> None:
    echo.held.add(11)
    stop = threading.Event()
    graph.stop = stop
    timer = threading.Timer(0.2, stop.set)
    timer.start()
    try:
        with pytest.raises(CallError, match='stopped'):
            graph.call(RequestAdvice, SERVICE, RequestAdvice.Request(state=11), 30.0)
    finally:
        timer.cancel()
        graph.stop = None
