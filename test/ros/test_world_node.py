"""world_node: reset and step over the graph, bad steps refused, bad parameters refused."""

from __future__ import annotations

import pytest
from preference_advice_interfaces.msg import ArenaState
from preference_advice_interfaces.srv import ConfigureWorld, ResetWorld, StepWorld

from preference_advice_ros.experiments.backends import make_arena
from preference_advice_ros.ros_backend.processes import ros_args

WORLD = 'preference_advice_ros.nodes.world_node'


@pytest.mark.live
def test_world_steps_like_the_arena_and_refuses_bad_steps(spawn_python, graph, wait_until):
    world = spawn_python('-m', WORLD, *ros_args(None, {'robot_types': ['S-NR', 'F-R']}))
    world.wait_for_line('world ready', 30)
    states: list[ArenaState] = []
    graph.node.create_subscription(ArenaState, '/world/arena_state', states.append, 100)
    wait_until(lambda: graph.node.count_publishers('/world/arena_state') >= 1, 10, 'publisher')
    configured = graph.call(ConfigureWorld, '/world/configure', ConfigureWorld.Request(
        robot_types=['S-NR', 'F-R'], max_iterations=50), 10, attempts=3)
    assert (configured.n_states, configured.n_actions) == (625_000, 4)
    reset = graph.call(ResetWorld, '/world/reset', ResetWorld.Request(seed=9, run=0), 10,
                       attempts=3)
    arena = make_arena(['S-NR', 'F-R'], 50)
    assert list(reset.states) == arena.reset(9)
    for bad, problem in (([0], '1 actions for 2 robots'), ([0, 7], 'action 7'),
                         ([0, -2], 'action -2')):
        refused = graph.call(StepWorld, '/world/step', StepWorld.Request(actions=bad), 5,
                             check=False, attempts=3)
        assert not refused.success and problem in refused.error
    for i in range(10):
        actions = [i % 4, (i + 1) % 4]
        step = graph.call(StepWorld, '/world/step', StepWorld.Request(actions=actions), 5)
        expected = arena.step(actions)
        assert list(step.states) == expected.states
        assert list(step.rewards) == expected.rewards and list(step.done) == expected.done
        assert step.iteration == expected.iteration == i + 1
    arena.close()
    wait_until(lambda: any(s.iteration == 10 for s in states), 10, 'arena_state of step 10')
    last = [s for s in states if s.iteration == 10][-1]
    assert list(last.robot_types) == ['S-NR', 'F-R'] and len(last.robot_x) == 2
    assert world.popen.poll() is None


@pytest.mark.live
def test_world_refuses_a_bad_parameter_naming_it(spawn_python, tmp_path):
    path = tmp_path / 'world.yaml'
    path.write_text('/**:\n  ros__parameters:\n    max_iterations: 0\n')
    world = spawn_python('-m', WORLD, *ros_args(None, None, [str(path)]))
    assert world.wait(timeout=30) == 2
    assert "parameter 'max_iterations'" in world.output and 'out of range' in world.output
    typed = spawn_python('-m', WORLD, *ros_args(None, {'robot_types': ['S-NR', 'X-Y']}))
    assert typed.wait(timeout=30) == 2
    assert "parameter 'robot_types'" in typed.output and "'X-Y'" in typed.output
