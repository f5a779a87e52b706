"""Issue 2 / 6: advice between robot processes over real DDS, malformed requests, YAML."""

from __future__ import annotations

import math

import pytest
from preference_advice_interfaces.msg import AdviceEvent
from preference_advice_interfaces.srv import (
    BeginRun,
    ChooseAction,
    ConfigureRobot,
    LearnStep,
    RequestAdvice,
)

from preference_advice_ros.nodes.validation import preference_bounds
from preference_advice_ros.ros_backend.backend import warm_up_robots

READY = r'ready: mechanism'


def _ask(graph, robot: str, **fields):  # noqa: ANN001, ANN003
    return graph.call(RequestAdvice, f'/{robot}/request_advice', RequestAdvice.Request(**fields),
                      timeout=2.0, check=False, attempts=3)


def _two_robots(start_robot, graph):  # noqa: ANN001, ANN202
    robots = [start_robot(i, team_size=2, advice_timeout=2.0) for i in range(2)]
    for robot in robots:
        robot.wait_for_line(READY, timeout=30)
    assert graph.wait_for([(RequestAdvice, f'/robot_{i}/request_advice') for i in range(2)],
                          timeout=20) == []
    return robots


def test_advice_crosses_between_robot_processes(start_robot, graph, wait_until):
    _two_robots(start_robot, graph)
    events: list[AdviceEvent] = []
    graph.node.create_subscription(AdviceEvent, '/robot_0/advice_events', events.append, 100)
    wait_until(lambda: graph.node.count_publishers('/robot_0/advice_events') >= 1, 10,
               'the advice_events publisher')
    names = ['robot_0', 'robot_1']
    graph.call_all(ConfigureRobot, [(f'/{n}/configure', ConfigureRobot.Request(
        trial='t', robot_type='S-NR', mechanism='preference', seed=11 + i,
        advisers=[names[1 - i]], adviser_namespaces=[f'/{names[1 - i]}'], team=names,
        restore_runs=-1)) for i, n in enumerate(names)], timeout=10, attempts=3)
    warm_up_robots(graph, ['/robot_0', '/robot_1'])
    graph.call_all(BeginRun, [(f'/{n}/begin_run', BeginRun.Request(run=0)) for n in names],
                    timeout=15)
    # robot_1 visits state 42 twice (Boltzmann is uniform until v(s) >= 2), learning a
    # reward of 5 each time; robot_0 then acts in state 42 and polls robot_1 live, from
    # inside its own choose_action callback.
    for iteration, state in enumerate((42, 43, 42, 43, 42)):
        graph.call(LearnStep, '/robot_1/learn', LearnStep.Request(
            iteration=iteration, state=state, has_reward=iteration > 0, reward=5.0), 5)
        graph.call(ChooseAction, '/robot_1/choose_action',
                   ChooseAction.Request(iteration=iteration, state=state), 5)
    reply = _ask(graph, 'robot_1', requester='robot_0', state=42)
    assert reply.success, reply.error
    assert reply.adviser == 'robot_1' and reply.known
    assert len(reply.preferences) == 4 and len(reply.probabilities) == 4
    low, high = preference_bounds(4)
    assert all(low <= k <= high for k in reply.preferences)
    assert math.isclose(sum(reply.probabilities), 1.0, rel_tol=1e-9)
    assert 0.0 < reply.confidence <= 1.0  # it learned a reward of 5 in state 42
    assert reply.q_sum > 0.0
    unknown = _ask(graph, 'robot_1', requester='robot_0', state=7)
    assert unknown.success and not unknown.known and unknown.confidence == 0.0
    # Live polling: robot_0 acts until its meta-MDP requests advice (it starts optimistic).
    for iteration in range(50):
        graph.call(LearnStep, '/robot_0/learn', LearnStep.Request(
            iteration=iteration, state=42, has_reward=iteration > 0, reward=1.0), 5)
        graph.call(ChooseAction, '/robot_0/choose_action',
                   ChooseAction.Request(iteration=iteration, state=42), 5)
    wait_until(lambda: len(events) == 50, 10, 'robot_0 advice events')
    polled = [e for e in events if 'robot_1' in e.polled]
    assert polled, 'robot_0 never polled robot_1'
    assert all(e.unavailable == [] for e in events)
    assert events[-1].advisers == ['robot_1'] and len(events[-1].relevance) == 1


MALFORMED = [
    ({'requester': 'robot_1', 'state': 1, 'advisee_preferences': [0.0] * 3}, 'has 3 values'),
    ({'requester': 'robot_1', 'state': 1, 'advisee_preferences': [0.0] * 5}, 'has 5 values'),
    ({'requester': 'robot_1', 'state': 1,
      'advisee_preferences': [0.0, float('nan'), 0.0, 0.0]}, 'advisee_preferences[1] is nan'),
    ({'requester': 'robot_1', 'state': 1,
      'advisee_preferences': [float('inf'), 0.0, 0.0, 0.0]}, 'advisee_preferences[0] is inf'),
    ({'requester': 'robot_1', 'state': 1, 'advisee_preferences': [0.9, 0.0, 0.0, 0.0]},
     'outside the preference-level bounds'),
    ({'requester': 'robot_1', 'state': -1}, 'state -1 is out of range'),
    ({'requester': 'robot_1', 'state': 625_000}, 'state 625000 is out of range'),
    ({'requester': 'robot_7', 'state': 1}, "requester 'robot_7' is not on the team"),
    ({'requester': '', 'state': 1}, "requester '' is not on the team"),
    ({'requester': 'robot_0', 'state': 1}, 'does not advise itself'),
]


def test_malformed_requests_get_errors_and_the_node_keeps_serving(start_robot, graph):
    robot = start_robot(0, team_size=2)
    robot.wait_for_line(READY, timeout=30)
    assert graph.wait_for([(RequestAdvice, '/robot_0/request_advice')], timeout=20) == []
    for fields, problem in MALFORMED:
        bad = _ask(graph, 'robot_0', **fields)
        assert not bad.success, fields
        assert problem in bad.error, (fields, bad.error)
        assert len(bad.preferences) == 0 and len(bad.probabilities) == 0
        good = _ask(graph, 'robot_0', requester='robot_1', state=3,
                    advisee_preferences=[0.0, 0.0, 0.0, 0.0])
        assert good.success and good.error == '' and len(good.preferences) == 4
    assert robot.popen.poll() is None


def test_every_malformed_request_in_a_row_on_one_node(start_robot, graph):
    robot = start_robot(0, team_size=2)
    robot.wait_for_line(READY, timeout=30)
    assert graph.wait_for([(RequestAdvice, '/robot_0/request_advice')], timeout=20) == []
    for state in (-(2**63), -1, 625_000, 2**63 - 1):
        assert not _ask(graph, 'robot_0', requester='robot_1', state=state).success
    assert _ask(graph, 'robot_0', requester='robot_1', state=624_999).success
    assert robot.popen.poll() is None


def _yaml(tmp_path, body: str):  # noqa: ANN001, ANN202
    path = tmp_path / 'robot.yaml'
    path.write_text(body)
    return str(path)


@pytest.mark.parametrize('body, name, detail', [
    ('/**:\n  ros__parameters:\n    advice_timeout: 99.0\n', 'advice_timeout', 'out of range'),
    ('/**:\n  ros__parameters:\n    team_size: 0\n', 'team_size', 'out of range'),
    ('/**:\n  ros__parameters:\n    learner.gamma: 1.5\n', 'learner.gamma', 'out of range'),
    ('/**:\n  ros__parameters:\n    learner:\n      gamma: 1.0\n', 'learner.gamma',
     'outside [0.0, 1.0)'),
    ('/**:\n  ros__parameters:\n    robot_type: X-R\n', 'robot_type', 'is not one of'),
    ('/**:\n  ros__parameters:\n    mechanism: magic\n', 'mechanism', 'is not one of'),
    ('/**:\n  ros__parameters:\n    team_size: many\n', 'team_size', 'type'),
])
@pytest.mark.live
def test_yaml_with_a_bad_parameter_stops_the_node_naming_it(spawn_python, tmp_path, body,
                                                            name, detail):
    from preference_advice_ros.ros_backend.processes import ros_args

    path = _yaml(tmp_path, body)
    args = ros_args('/robot_0', {'robot_id': 0}, [path])
    # robot_type is given on the command line in the other cases; here YAML sets it alone.
    process = spawn_python('-m', 'preference_advice_ros.nodes.robot_node', *args)
    code = process.wait(timeout=30)
    assert code == 2, process.output
    assert f"parameter '{name}'" in process.output
    assert detail in process.output
    assert 'Traceback' not in process.output


@pytest.mark.live
def test_robot_id_must_match_the_namespace(spawn_python):
    from preference_advice_ros.ros_backend.processes import ros_args

    process = spawn_python('-m', 'preference_advice_ros.nodes.robot_node',
                           *ros_args('/robot_3', {'robot_id': 1}))
    assert process.wait(timeout=30) == 2
    assert "parameter 'robot_id'" in process.output and '/robot_1' in process.output


@pytest.mark.live
def test_demo_prints_advice_from_the_other_process(spawn_python):
    process = spawn_python('-c', 'import sys; from preference_advice_ros.tools.demo import main; '
                                 'sys.exit(main(["--iterations", "300", "--states", "3", '
                                 '"--quiet-nodes"]))')
    assert process.wait(timeout=90) == 0, process.output
    out = process.output
    assert 'robot_0 asks robot_1 for advice at 3 of its states' in out
    assert 'polled robot_1 at' in out
    assert 'is refused: success=False' in out
    assert 'exit codes [0, 0]' in out
