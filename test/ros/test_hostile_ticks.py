"""An advice request's tick: out of the lockstep's reach it is refused at once, and a request
that waits for its tick never holds the adviser's advice thread (real robot processes).

The coordinator sends every robot a tick before the next, so an adviser at tick L can be
asked for L or L + 1 only (after a configure, before its first tick, any later tick: a new
coordinator starts its own count). A client that asks for a far-future tick must neither
wait nor make anyone else wait.
"""

from __future__ import annotations

import statistics
import threading
import time
from pathlib import Path

from preference_advice_interfaces.srv import ConfigureRobot, LearnStep, RequestAdvice

from preference_advice_ros.experiments import loop
from preference_advice_ros.experiments.protocols import RobotSpec, TeamSpec
from preference_advice_ros.nodes.robot_node import MAX_WAITING
from preference_advice_ros.ros_backend import backend
from preference_advice_ros.ros_backend.backend import warm_up_robots
from preference_advice_ros.ros_backend.graph import GraphClient
from preference_advice_ros.ros_backend.processes import ros_args

READY = r'ready: mechanism'
WORLD = 'preference_advice_ros.nodes.world_node'
TIMEOUT = 2.0  # the robots' advice_timeout: what a waiting request would cost before
FAR = 10**18
NAMES = ['robot_0', 'robot_1']

# Four of these ask both robots for ticks no lockstep reaches.
HOSTILE = Path(__file__).with_name('hostile_client.py')


def _robots(start_robot, graph):  # noqa: ANN001, ANN202
    robots = [start_robot(i, robot_type=('S-NR', 'F-NR')[i], team_size=2,
                          advice_timeout=TIMEOUT) for i in range(2)]
    for robot in robots:
        robot.wait_for_line(READY, timeout=60)
    assert graph.wait_for([(RequestAdvice, f'/robot_{i}/request_advice') for i in range(2)],
                          timeout=30) == []
    return robots


def _ask_async(graph, robot: str, requester: str, tick: int):  # noqa: ANN001, ANN202
    client = graph.client(RequestAdvice, f'/{robot}/request_advice')
    return client.call_async(RequestAdvice.Request(requester=requester, state=5, tick=tick))


def _ask(graph, robot: str, requester: str, tick: int) -> tuple[object, float]:  # noqa: ANN001
    start = time.monotonic()
    reply = graph.call(RequestAdvice, f'/{robot}/request_advice', RequestAdvice.Request(
        requester=requester, state=5, tick=tick), timeout=10.0, check=False)
    return reply, time.monotonic() - start


def _result(future, wait_until, what: str):  # noqa: ANN001, ANN202
    wait_until(future.done, 10, what)
    return future.result()


def test_ticks_out_of_reach_are_refused_at_once_and_waiters_hold_nobody(
        start_robot, graph, wait_until):
    _robots(start_robot, graph)
    graph.call_all(ConfigureRobot, [(f'/{n}/configure', ConfigureRobot.Request(
        trial='hostile', robot_type=('S-NR', 'F-NR')[i], mechanism='preference', seed=3 + i,
        advisers=[NAMES[1 - i]], adviser_namespaces=[f'/{NAMES[1 - i]}'], team=NAMES,
        restore_runs=-1)) for i, n in enumerate(NAMES)], timeout=10, attempts=3)
    warm_up_robots(graph, ['/robot_0', '/robot_1'])
    for robot, requester in (('robot_0', 'robot_1'), ('robot_1', 'robot_0')):
        _ask(graph, robot, requester, 0)  # opens the response paths

    # Configured, no tick learned yet: the next tick is unknown, so a far one may wait...
    early = _ask_async(graph, 'robot_1', 'robot_0', FAR)
    # ...but it holds nobody: a request beside it is answered at once.
    reply, seconds = _ask(graph, 'robot_1', 'robot_0', 0)
    assert reply.success, reply.error
    assert seconds < TIMEOUT / 4, f'a request beside a waiting one took {seconds:.3f} s'
    assert not early.done()
    # robot_1 learns tick 5: tick 10**18 is now out of reach and refused then, not at timeout.
    learned_at = time.monotonic()
    graph.call(LearnStep, '/robot_1/learn', LearnStep.Request(iteration=0, state=5, tick=5), 5)
    answer = _result(early, wait_until, 'the early far-future request')
    assert time.monotonic() - learned_at < TIMEOUT / 2
    assert not answer.success and f'tick {FAR} is out of reach' in answer.error, answer.error
    assert 'robot_1 is at tick 5' in answer.error

    # At tick 5: 5 is answered, 4 has passed, anything beyond 6 is refused at once.
    reply, _ = _ask(graph, 'robot_1', 'robot_0', 5)
    assert reply.success, reply.error
    reply, _ = _ask(graph, 'robot_1', 'robot_0', 4)
    assert not reply.success and 'tick 4 has passed' in reply.error
    for tick in (7, FAR, 2**64 - 1):
        reply, seconds = _ask(graph, 'robot_1', 'robot_0', tick)
        assert not reply.success and f'tick {tick} is out of reach' in reply.error, reply.error
        assert 'only ticks 5 and 6 can be answered' in reply.error
        assert seconds < TIMEOUT / 4, f'tick {tick} was refused after {seconds:.3f} s'

    # Tick 6 is reachable: MAX_WAITING requests of one requester wait, one more is refused
    # at once, and requests beside them are still answered at once. (One client: its
    # requests arrive in the order sent.)
    waiting = [_ask_async(graph, 'robot_1', 'robot_0', 6) for _ in range(MAX_WAITING)]
    reply, seconds = _ask(graph, 'robot_1', 'robot_0', 6)
    assert not reply.success, reply
    assert f'robot_0 already has {MAX_WAITING} advice requests waiting' in reply.error
    assert seconds < TIMEOUT / 4
    reply, seconds = _ask(graph, 'robot_0', 'robot_1', 0)
    assert reply.success and seconds < TIMEOUT / 4
    reply, seconds = _ask(graph, 'robot_1', 'robot_0', 0)
    assert reply.success and seconds < TIMEOUT / 4
    assert not any(f.done() for f in waiting)
    graph.call(LearnStep, '/robot_1/learn', LearnStep.Request(iteration=1, state=6, tick=6), 5)
    for future in waiting:
        answer = _result(future, wait_until, 'a request waiting for tick 6')
        assert answer.success, answer.error

    # Tick 7 never comes: the waiter is refused after the advice timeout.
    start = time.monotonic()
    late = _ask_async(graph, 'robot_1', 'robot_0', 7)
    answer = _result(late, wait_until, 'the request for tick 7')
    assert not answer.success and f'has not learned tick 7 within {TIMEOUT:g} s' in answer.error
    assert TIMEOUT * 0.9 <= time.monotonic() - start < TIMEOUT * 3


def test_unconfigured_robot_refuses_ticks_at_once(start_robot, graph):
    _robots(start_robot, graph)
    _ask(graph, 'robot_1', 'robot_0', 0)
    reply, seconds = _ask(graph, 'robot_1', 'robot_0', FAR)
    assert not reply.success and 'robot_1 is in no trial' in reply.error, reply.error
    assert seconds < TIMEOUT / 4


def _spec(cap: int) -> TeamSpec:
    robots = tuple(RobotSpec(name, ('S-NR', 'F-NR')[i], 'preference', 21 + i,
                             (NAMES[1 - i],)) for i, name in enumerate(NAMES))
    return TeamSpec((1, 'hostile', 0), robots, (), cap)


def test_four_hostile_clients_beside_a_running_trial(start_robot, spawn_python, graph,
                                                     wait_until):
    """The issue's reproduction: four clients asking for far-future ticks, while a trial
    runs; a normal request's latency and the trial's lost advice are measured."""
    world = spawn_python('-m', WORLD, *ros_args(None, {'robot_types': ['S-NR', 'F-NR']}))
    _robots(start_robot, graph)
    world.wait_for_line(r'ready', 60)
    hostile = [spawn_python(str(HOSTILE), str(k)) for k in range(4)]
    for process in hostile:
        process.wait_for_line(r'hostile ready', 60)
    ros = backend.RosBackend(graph, '', backend.Timeouts(call=30.0, checkpoint=60.0))
    team, world_part = ros.make_team_and_world(_spec(cap=30))
    outcome: dict[str, object] = {}

    def trial() -> None:
        try:
            outcome['records'] = loop.run_trial(team, world_part, 5, 2, tuple(NAMES), True)
        except BaseException as error:  # noqa: BLE001 - reported by the test below
            outcome['error'] = error
        finally:
            team.close()
            world_part.close()

    thread = threading.Thread(target=trial, name='trial')
    probe = GraphClient('probe', context=graph.node.context)
    latencies: list[float] = []
    try:
        _ask(probe, 'robot_1', 'robot_0', 0)  # its first request waits for discovery
        thread.start()
        while thread.is_alive():
            reply, seconds = _ask(probe, 'robot_1', 'robot_0', 0)
            assert reply.success, reply.error
            latencies.append(seconds)
        thread.join()
    finally:
        probe.close()
    assert 'error' not in outcome, outcome.get('error')
    median, worst = statistics.median(latencies), max(latencies)
    print(f'normal requests beside 4 hostile clients: {len(latencies)}, median '
          f'{median * 1000:.1f} ms, max {worst * 1000:.1f} ms; advice lost in the trial: '
          f'{team.unavailable}; slowest {sorted(latencies)[-5:]}')
    assert team.unavailable == 0, f'{team.unavailable} advice requests went unanswered'
    assert median < 0.1 and worst < TIMEOUT / 2, (median, worst)
    for process in hostile:
        assert 'is out of reach' in process.output, process.output[-2000:]
        assert process.popen.poll() is None
