"""Issue 10: a node parameter is either honoured as soon as it is set, or read-only.

robot_node: advice_timeout (test_ros2_tools.py), adviser_wait and publish are live; world_node:
publish_every. Everything else is refused at set time with the reason "read-only".
"""

from __future__ import annotations

import pytest
from preference_advice_interfaces.msg import ArenaState, PreferenceVector
from preference_advice_interfaces.srv import (
    BeginRun,
    ChooseAction,
    ConfigureWorld,
    ResetWorld,
    StepWorld,
)
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter

from preference_advice_ros.ros_backend.backend import warm_up_robots
from preference_advice_ros.ros_backend.processes import ros_args

WORLD = 'preference_advice_ros.nodes.world_node'


def _set(graph, node: str, **values):  # noqa: ANN001, ANN202
    request = SetParameters.Request(parameters=[
        Parameter(name, value=value).to_parameter_msg() for name, value in values.items()])
    return graph.call(SetParameters, f'{node}/set_parameters', request, 10, attempts=3).results


def test_robot_adviser_wait_and_publish_apply_at_once(start_robot, graph, wait_until):
    # robot_1 never comes: begin_run waits adviser_wait for it. At 30 s the call below
    # (15 s timeout) could not return; set live to 0.2 s, it does.
    robot = start_robot(0, team_size=2, adviser_wait=30.0, publish=True)
    robot.wait_for_line(r'robot_0 \(S-NR\) ready', 60)
    seen: list[PreferenceVector] = []
    graph.node.create_subscription(PreferenceVector, '/robot_0/preference', seen.append, 100)
    wait_until(lambda: graph.node.count_publishers('/robot_0/preference') >= 1, 10, 'publisher')
    results = _set(graph, '/robot_0/robot_node', adviser_wait=0.2, publish=False)
    assert all(r.successful for r in results), results
    warm_up_robots(graph, ['/robot_0'])
    graph.call(BeginRun, '/robot_0/begin_run', BeginRun.Request(run=0), 15)
    robot.wait_for_line(r'advisers not on the graph at the start of run 0: robot_1', 10)
    graph.call(ChooseAction, '/robot_0/choose_action',
               ChooseAction.Request(iteration=1, state=5), 10)  # publish false: silent
    assert all(r.successful for r in _set(graph, '/robot_0/robot_node', publish=True))
    graph.call(ChooseAction, '/robot_0/choose_action',
               ChooseAction.Request(iteration=2, state=6), 10)
    wait_until(lambda: any(m.iteration == 2 for m in seen), 10, 'the preference of iteration 2')
    # In order and reliable: iteration 1 would have arrived first had it been published.
    assert [m.iteration for m in seen] == [2] and seen[0].run == 1  # runs from 1
    (refused,) = _set(graph, '/robot_0/robot_node', robot_id=1)
    assert not refused.successful and 'read-only' in refused.reason
    (refused,) = _set(graph, '/robot_0/robot_node', **{'learner.gamma': 0.5})
    assert not refused.successful and 'read-only' in refused.reason


@pytest.mark.live
def test_world_publish_every_applies_at_once(spawn_python, graph, wait_until):
    world = spawn_python('-m', WORLD, *ros_args(None, {'robot_types': ['S-NR']}))
    world.wait_for_line('world ready', 60)
    states: list[ArenaState] = []
    graph.node.create_subscription(ArenaState, '/world/arena_state', states.append, 100)
    wait_until(lambda: graph.node.count_publishers('/world/arena_state') >= 1, 10, 'publisher')
    assert all(r.successful for r in _set(graph, '/world_node', publish_every=3))
    graph.call(ConfigureWorld, '/world/configure', ConfigureWorld.Request(
        robot_types=['S-NR'], max_iterations=50), 10, attempts=3)
    graph.call(ResetWorld, '/world/reset', ResetWorld.Request(seed=4, run=0), 10, attempts=3)
    # Open the step service's answer path with a request it refuses (Fast DDS drops the
    # answer to a client's first request now and then); steps themselves are not resent.
    graph.call(StepWorld, '/world/step', StepWorld.Request(), 2, check=False, attempts=5)
    for _ in range(6):
        graph.call(StepWorld, '/world/step', StepWorld.Request(actions=[1]), 10)
    wait_until(lambda: any(s.iteration == 6 for s in states), 10, 'arena_state of step 6')
    assert [s.iteration for s in states] == [0, 3, 6]  # the reset, then every third step
    assert {s.run for s in states} == {1}  # run 0 of the request is run 1 on the topic
    (refused,) = _set(graph, '/world_node', max_iterations=10)
    assert not refused.successful and 'read-only' in refused.reason
