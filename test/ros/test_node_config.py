"""The node parameter files agree with the core's defaults (no ROS graph needed)."""

from __future__ import annotations

import pytest
import yaml

from preference_advice_ros.config import config_dir

pytest.importorskip('rclpy')

from preference_advice_ros.nodes.robot_node import PARAMETERS, learning_specs  # noqa: E402


def test_robot_node_yaml_equals_the_declared_defaults():
    data = yaml.safe_load((config_dir() / 'robot_node.yaml').read_text())
    params = data['/**/robot_node']['ros__parameters']
    flat = {}
    for key, value in params.items():
        if isinstance(value, dict):
            flat.update({f'{key}.{k}': v for k, v in value.items()})
        else:
            flat[key] = value
    declared = {spec.name: spec.default for spec in (*PARAMETERS, *learning_specs())}
    unknown = sorted(set(flat) - set(declared))
    assert unknown == []
    for key, value in flat.items():
        assert value == declared[key], key
    from preference_advice_ros.core.params import LearnerParams, PreferenceAdviceParams

    names = {spec.name for spec in learning_specs()}
    assert {f'learner.{k}' for k in LearnerParams().to_dict()} <= names
    assert {f'preference_advice.{k}' for k in PreferenceAdviceParams().to_dict()} <= names
    assert all(not spec.description.startswith(('LearnerParams.', 'PreferenceAdviceParams.'))
               for spec in learning_specs())  # the core's docstrings were found


def test_every_parameter_has_a_description_and_numbers_a_range():
    for spec in (*PARAMETERS, *learning_specs()):
        assert spec.description
        if isinstance(spec.default, (int, float)) and not isinstance(spec.default, bool):
            assert spec.low is not None and spec.high is not None, spec.name


def test_team_exp2_yaml_is_experiment_2s_team():
    from preference_advice_ros.experiments.settings import load_settings
    from preference_advice_ros.experiments.specs import build_experiments

    data = yaml.safe_load((config_dir() / 'team_exp2.yaml').read_text())
    types = tuple(data[f'/robot_{i}/robot_node']['ros__parameters']['robot_type']
                  for i in range(4))
    expected = build_experiments(load_settings()).get(2).conditions[0].robot_types
    assert types == expected
    assert tuple(data['/world_node']['ros__parameters']['robot_types']) == expected


def test_launch_file_starts_the_package_executables():
    import ast
    from pathlib import Path

    source = (Path(config_dir()).parent / 'launch' / 'team.launch.py').read_text()
    tree = ast.parse(source)
    executables = {node.value.value for node in ast.walk(tree)
                   if isinstance(node, ast.keyword) and node.arg == 'executable'}
    assert executables == {'world_node', 'robot_node', 'coordinator_node'}
    setup = (Path(config_dir()).parent / 'setup.py').read_text()
    for name in executables:
        assert f"'{name} = preference_advice_ros.nodes." in setup
    assert 'def generate_launch_description' in source


def test_every_interface_file_is_built_and_every_field_documented():
    from pathlib import Path

    root = Path(config_dir()).parent / 'msg_schemas'
    cmake = (root / 'CMakeLists.txt').read_text()
    files = sorted([*root.glob('msg/*.msg'), *root.glob('srv/*.srv')])
    assert files
    for path in files:
        assert f'"{path.relative_to(root).as_posix()}"' in cmake, path
        lines = path.read_text().splitlines()
        for i, line in enumerate(lines):
            text = line.strip()
            if text and not text.startswith('#') and text != '---':
                assert i > 0 and lines[i - 1].strip().startswith('#'), (path.name, text)
