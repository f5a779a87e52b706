"""A node given a parameter file that is valid YAML but sets nothing refuses to start (exit 2).

rcl itself refuses most files that are not parameter files, but takes an empty one, a lone
scalar, `{}` and a node without `ros__parameters:` as setting nothing, and the node ran on its
defaults as if the file had been read.
"""

from __future__ import annotations

import pytest
from ros_user import no_tracebacks

from preference_advice_ros.nodes.parameters import params_file_problem

CASES = {
    'empty.yaml': ('# every value commented out\n', 'is empty, so it sets no parameter'),
    'mapping.yaml': ('{}\n', 'is an empty mapping, so it sets no parameter'),
    'scalar.yaml': ('max_iterations\n', "holds 'max_iterations' (a str), not parameters"),
    'node.yaml': ('world_node: {}\n', "sets no parameter of 'world_node': it holds no "
                                      '`ros__parameters:` mapping'),
}


@pytest.mark.live
def test_a_world_node_refuses_a_params_file_that_sets_nothing(spawn_python, tmp_path):
    for name, (text, reason) in CASES.items():
        path = tmp_path / name
        path.write_text(text)
        process = spawn_python('-m', 'preference_advice_ros.nodes.world_node', '--ros-args',
                               '--params-file', str(path))
        assert process.wait(timeout=60) == 2, process.output
        assert f'world_node: refused to start: parameter file {path} {reason}' \
            in process.output, process.output
        assert no_tracebacks(process.output) == [], process.output


@pytest.mark.parametrize('text', [
    '/**:\n  ros__parameters:\n    max_iterations: 5\n',
    'world_node:\n  ros__parameters: {}\n',
    '/team:\n  world_node:\n    ros__parameters:\n      max_iterations: 5\n',  # a namespace
])
def test_parameter_files_are_accepted(tmp_path, text):
    path = tmp_path / 'params.yaml'
    path.write_text(text)
    assert params_file_problem(str(path)) == ''
