"""Issue 10: bad input at start ends in one line naming the problem, never a traceback.

(The same through `ros2 run` is in test_ros2_tools.py; these need no ros2 tools.)
"""

from __future__ import annotations

import pytest
from ros_user import no_tracebacks

BAD_YAML = '/**/world_node:\n  ros__parameters:\n    max_iterations: [1, 2\n'


@pytest.mark.live
def test_team_launcher_with_a_malformed_params_file(spawn_python, tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text(BAD_YAML)
    team = spawn_python('-m', 'preference_advice_ros.ros_backend.team', '--robots', 'S-NR',
                        '--params-file', str(bad), '--checkpoint-dir', str(tmp_path / 'ck'))
    assert team.wait(timeout=120) == 2, team.output
    assert f'refused to start: parameter file {bad} is not valid YAML at line' in team.output
    assert 'refused to start (exit code 2); stopping the team' in team.output
    assert no_tracebacks(team.output) == [], team.output


@pytest.mark.live
def test_nodes_refuse_bad_ros_arguments_in_one_line(spawn_python, tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text(BAD_YAML)
    not_ros = tmp_path / 'plain.yaml'
    not_ros.write_text('max_iterations: 5\n')
    cases = [
        ('world_node', ['--params-file', str(bad)], f'parameter file {bad} is not valid YAML'),
        ('coordinator_node', ['--params-file', str(not_ros)],
         f'parameter file {not_ros} is not a ROS parameter file'),
        ('robot_node', ['-r', '__ns:=/robot_5', '-p', 'robot_id:=5', '-p', 'team_size:=2'],
         'robot_id 5 is not on a team of 2'),
    ]
    for node, args, expected in cases:
        process = spawn_python('-m', f'preference_advice_ros.nodes.{node}', '--ros-args', *args)
        assert process.wait(timeout=60) == 2, process.output
        assert f'{node}: refused to start: ' in process.output and expected in process.output
        assert no_tracebacks(process.output) == [], process.output
