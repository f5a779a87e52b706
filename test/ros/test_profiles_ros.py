"""Issue 9: a profile and --set reach every node; the ROS team equals the embedded run."""

from __future__ import annotations

import json

import pytest

from preference_advice_ros.core.interfaces import Advice
from preference_advice_ros.experiments.settings import load_settings
from preference_advice_ros.experiments.suite import SuiteOptions, run_suite
from preference_advice_ros.nodes.validation import AdviceReply, check_advice_reply
from preference_advice_ros.profiles import load_configuration
from preference_advice_ros.ros_backend.processes import ros_args

SEED, TRIALS, RUNS, CAP = 6, 1, 2, 120
SETS = ['arena.reward_returned=40']


def test_the_advice_answer_carries_q_values_and_refuses_bad_ones() -> None:
    from preference_advice_interfaces.srv import RequestAdvice

    from preference_advice_ros.nodes import conversions

    advice = Advice((0.01, 0.0, 0.0, 0.0), 0.2, True, (0.35, 0.25, 0.2, 0.2), 3.0,
                    (1.5, 1.0, 0.5, 0.0))
    response = conversions.fill_advice_response(RequestAdvice.Response(), 'robot_1',
                                                AdviceReply(True, '', advice))
    assert list(response.q_values) == [1.5, 1.0, 0.5, 0.0]
    common = {'expected_adviser': 'robot_1', 'n_actions': 4, 'adviser': 'robot_1',
              'preferences': advice.preferences, 'confidence': 0.2, 'known': True,
              'probabilities': advice.probabilities, 'q_sum': 3.0}
    checked, error = check_advice_reply(**common, q_values=response.q_values)
    assert error == '' and checked.q_values == (1.5, 1.0, 0.5, 0.0)
    for bad in ([1.0, 2.0], [float('nan')] * 4):
        checked, error = check_advice_reply(**common, q_values=bad)
        assert checked is None and 'q_values' in error


@pytest.mark.live
def test_world_node_refuses_a_bad_arena_parameter_with_exit_2(spawn_python) -> None:  # noqa: ANN001
    world = spawn_python('-m', 'preference_advice_ros.nodes.world_node',
                         *ros_args(None, {'arena.item_diameter': 3.0}))
    assert world.wait(timeout=60) == 2, world.output
    assert 'arena' in world.output and 'item_diameter' in world.output


@pytest.mark.live
def test_team_under_the_rcisl_profile_equals_the_embedded_run(spawn_python, tmp_path) -> None:  # noqa: ANN001
    config = load_configuration('rcisl', SETS)
    settings = load_settings().replace(seed=SEED, trials=TRIALS, max_iterations=CAP,
                                       runs_team=RUNS, runs_single=RUNS)
    embedded = tmp_path / 'embedded'
    run_suite(SuiteOptions(settings, (1,), embedded, 1, 'embedded', config=config),
              on_message=lambda _: None)
    team = spawn_python('-m', 'preference_advice_ros.ros_backend.team', '--exp', '1', '--trials',
                        str(TRIALS), '--runs', str(RUNS), '--max-iterations', str(CAP),
                        '--seed', str(SEED), '--out', str(tmp_path / 'ros'),
                        '--checkpoint-dir', str(tmp_path / 'ck'), '--profile', 'rcisl',
                        *[x for s in SETS for x in ('--set', s)])
    assert team.wait(timeout=240) == 0, team.output
    assert 'profile rcisl:' in team.output
    ros = tmp_path / 'ros'
    for name in ('runs.csv', 'relevance.csv'):
        assert (ros / 'exp1' / name).read_bytes() == (embedded / 'exp1' / name).read_bytes()
    manifest = json.loads((ros / 'manifest.json').read_text())['configuration']
    assert manifest == json.loads((embedded / 'manifest.json').read_text())['configuration']
    assert manifest['values']['arena.reward_returned'] == {'value': 40.0, 'source': '--set'}
    # And it is not the paper's run: the profile changed the results.
    paper = tmp_path / 'paper'
    run_suite(SuiteOptions(settings, (1,), paper, 1, 'embedded'), on_message=lambda _: None)
    assert (paper / 'exp1' / 'runs.csv').read_bytes() != (ros / 'exp1' / 'runs.csv').read_bytes()


@pytest.mark.live
def test_a_bad_profile_on_the_coordinator_is_refused(spawn_python) -> None:  # noqa: ANN001
    pytest.importorskip('rclpy')
    node = spawn_python('-m', 'preference_advice_ros.nodes.coordinator_node',
                        *ros_args(None, {'profile': 'nope', 'experiments': [1]}))
    assert node.wait(timeout=60) == 2, node.output
    assert "unknown profile 'nope'" in node.output


@pytest.mark.live
def test_team_with_exact_sensing_equals_the_embedded_run(spawn_python, tmp_path) -> None:  # noqa: ANN001
    # The world node builds its arena from the same arena.* values: with the exact caster
    # the ROS team and the embedded run read the same rays, bit for bit (experiment 2: the
    # rugged robots' terrain rules too).
    sets = ['arena.sensing=exact']
    config = load_configuration('paper', sets)
    settings = load_settings().replace(seed=SEED, trials=TRIALS, max_iterations=CAP,
                                       runs_team=RUNS, runs_single=RUNS)
    embedded = tmp_path / 'embedded'
    run_suite(SuiteOptions(settings, (2,), embedded, 1, 'embedded', config=config),
              on_message=lambda _: None)
    team = spawn_python('-m', 'preference_advice_ros.ros_backend.team', '--robots', 'S-NR',
                        'F-NR', 'S-R', 'F-R', '--exp', '2', '--trials', str(TRIALS), '--runs',
                        str(RUNS), '--max-iterations', str(CAP), '--seed', str(SEED), '--out',
                        str(tmp_path / 'ros'), '--checkpoint-dir', str(tmp_path / 'ck'),
                        *[x for s in sets for x in ('--set', s)])
    assert team.wait(timeout=240) == 0, team.output
    ros = tmp_path / 'ros'
    for name in ('runs.csv', 'relevance.csv'):
        assert (ros / 'exp2' / name).read_bytes() == (embedded / 'exp2' / name).read_bytes()
    manifest = json.loads((ros / 'manifest.json').read_text())['configuration']
    assert manifest['values']['arena.sensing'] == {'value': 'exact', 'source': '--set'}
