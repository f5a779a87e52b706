"""Issue 15 over ROS: experiments 6 (a corrupted adviser) and 7 (the budgeted baselines) give
the embedded backend's rows, communication columns included, byte for byte.

Two ways a condition reaches the robots, both tested:
- standalone (`experiments --backend ros` alone): each trial starts its own world, robot and
  expert processes (one novice and a lying expert; mistake correcting; AdHocTD, whose giving
  probability needs the remote expert's visit counts);
- attached (the coordinator's path): one running team of four robots runs a condition with
  robot_3 lying and then an AdHocVisit condition with a budget, each robot configured per trial.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path

import pytest
from preference_advice_interfaces.srv import (
    BeginRun,
    ChooseAction,
    ConfigureRobot,
    LearnStep,
    RequestAdvice,
)

from preference_advice_ros.experiments import jobs, results, suite
from preference_advice_ros.experiments.settings import Settings, StatsSettings
from preference_advice_ros.ros_backend import backend
from preference_advice_ros.ros_backend.processes import ros_args

SEED, CAP = 7, 150
SETTINGS = Settings(trials=1, runs_team=2, runs_single=3, expert_runs=(1, 2, 3),
                    max_iterations=CAP, seed=SEED)
TIMEOUTS = backend.Timeouts(call=10.0, checkpoint=30.0, start=60.0, recover=120.0)
STANDALONE = [(6, 'single_liar_expert'), (7, 'single_mistake_b100'), (7, 'single_adhoc_td_b100')]
ATTACHED = [(6, 'preference_liar'), (7, 'team_adhoc_visit_b100')]


def _plan(out: Path, backend_name: str, wanted: Sequence[tuple[int, str]]) -> suite.Plan:
    options = suite.SuiteOptions(SETTINGS, (6, 7), out, 1, backend_name, StatsSettings(),
                                 progress=False, outputs=False)
    return suite.plan(options, conditions=list(wanted))


def _rows(job: jobs.TrialJob) -> str:
    """The trial's runs.csv rows with the communication columns, and its relevance.csv rows."""
    records = results.records_from_trial(results.read_json(job.path))
    name, trial = job.condition.name, job.trial
    return (results.csv_text(results.COMMUNICATION_COLUMNS,
                             results.communication_rows(name, trial, records))
            + results.csv_text(('condition', 'trial', 'run', 'advisee', 'adviser', 'relevance'),
                               results.relevance_rows(name, trial, records)))


def _given(job: jobs.TrialJob) -> int:
    records = results.records_from_trial(results.read_json(job.path))
    return sum(r.advice_given for r in records)


def _run(out: Path, backend_name: str, wanted: Sequence[tuple[int, str]]) -> dict:
    the_plan = _plan(out, backend_name, wanted)
    suite.run_plans([the_plan], 1, backend_name, False, lambda text: None, str(out))
    return {(exp, name): the_plan.trial_jobs[(exp, name, 0)] for exp, name in wanted}


@pytest.mark.live
def test_standalone_exp6_and_exp7_conditions_equal_the_embedded_run(ros_env, tmp_path,
                                                                   monkeypatch):
    monkeypatch.setenv('PREFERENCE_ADVICE_ROS_QUIET', '1')
    embedded = _run(tmp_path / 'embedded', 'embedded', STANDALONE)
    ros = _run(tmp_path / 'ros', 'ros', STANDALONE)
    for key in STANDALONE:
        # Advice was followed in each, so equal rows mean the remote answers (the liar's
        # mirror, Q values, the expert's visit counts) reached the mechanism as in-process.
        assert _given(embedded[key]) > 0, key
        assert _rows(ros[key]) == _rows(embedded[key]), key
    liar = _rows(ros[(6, 'single_liar_expert')])
    assert 'expert_S-NR_3' in liar


@pytest.mark.live
def test_an_attached_team_runs_a_liar_and_a_budgeted_condition_as_embedded(
        spawn_python, graph, tmp_path):  # noqa: ANN001
    """One running team, configured per trial (corruption, mechanism, budget), as the
    coordinator node drives it."""
    team = spawn_python('-m', 'preference_advice_ros.ros_backend.team', '--checkpoint-dir',
                        str(tmp_path / 'ck'), env={'PREFERENCE_ADVICE_ROS_QUIET': '1'})
    for name in ('world', 'robot_0', 'robot_1', 'robot_2', 'robot_3'):
        team.wait_for_line(rf'^\[{name}\] .* ready', 90)
    the_plan = _plan(tmp_path / 'plan', 'ros', ATTACHED)
    ros_backend = backend.RosBackend(graph, '', TIMEOUTS)
    for exp, name in ATTACHED:
        job = the_plan.trial_jobs[(exp, name, 0)]
        embedded = dataclasses.replace(job, path=str(tmp_path / f'{name}.embedded.json'))
        ros = dataclasses.replace(job, path=str(tmp_path / f'{name}.ros.json'))
        jobs.run_trial_job(embedded)
        jobs.run_trial_job(ros, factory=ros_backend.make_team_and_world)
        assert _given(embedded) > 0, name
        assert _rows(ros) == _rows(embedded), name
    assert 'answers corrupted: liar' in team.output  # robot_3, in the liar's trial only


def test_a_robot_takes_a_trials_corruption_and_budget_and_says_its_visits(start_robot, graph):  # noqa: ANN001
    names = ['robot_0', 'robot_1']
    robots = [start_robot(i, team_size=2, advice_timeout=2.0) for i in range(2)]
    for robot in robots:
        robot.wait_for_line(r'ready: mechanism', timeout=60)

    def configure(robot: str, **fields) -> ConfigureRobot.Response:  # noqa: ANN003
        other = names[1 - names.index(robot)]
        request = dict(trial='t', robot_type='S-NR', mechanism='adhoc_visit', seed=3,
                       advisers=[other], adviser_namespaces=[f'/{other}'], team=names,
                       restore_runs=-1) | fields
        return graph.call(ConfigureRobot, f'/{robot}/configure',
                          ConfigureRobot.Request(**request), timeout=10, check=False, attempts=3)

    for bad, problem in (('{"budgeted_advice": {"budget": -1}}', 'budget'),
                         ('{"budgeted_advice": 3}', 'JSON object'),
                         ('{"nonsense": {}}', 'unknown section'), ('{', 'not JSON')):
        reply = configure('robot_1', learning=bad)
        assert not reply.success and problem in reply.error, (bad, reply.error)
    reply = configure('robot_1', advice_corruption='saboteur')
    assert not reply.success and 'saboteur' in reply.error
    # Still serving, and a good configuration is taken.
    for robot in names:
        reply = configure(robot, learning='{"budgeted_advice": {"budget": 5}}',
                          advice_corruption='liar' if robot == 'robot_1' else 'none')
        assert reply.success, reply.error
    robots[1].wait_for_line('answers corrupted: liar', timeout=10)
    backend.warm_up_robots(graph, ['/robot_1'])
    graph.call(BeginRun, '/robot_1/begin_run', BeginRun.Request(run=0), 15)
    for iteration, state in enumerate((42, 43, 42, 43, 42)):
        graph.call(LearnStep, '/robot_1/learn', LearnStep.Request(
            iteration=iteration, state=state, has_reward=iteration > 0, reward=5.0), 5)
        graph.call(ChooseAction, '/robot_1/choose_action',
                   ChooseAction.Request(iteration=iteration, state=state), 5)

    def ask(state: int) -> RequestAdvice.Response:
        return graph.call(RequestAdvice, '/robot_1/request_advice', RequestAdvice.Request(
            requester='robot_0', state=state), timeout=2.0, check=False, attempts=3)

    visited, unvisited = ask(42), ask(7)
    assert visited.success and unvisited.success
    assert visited.visits >= 1 and unvisited.visits == 0  # n_m(s), for AdHoc's P_give


@pytest.mark.live
def test_the_coordinator_takes_experiments_6_and_7_and_refuses_8(spawn_python, tmp_path):  # noqa: ANN001
    common = {'quick': True, 'out': str(tmp_path / 'out'), 'start_timeout': 0.5,
              'prefix': '/nobody_here'}
    refused = spawn_python('-m', 'preference_advice_ros.nodes.coordinator_node',
                           *ros_args(None, {**common, 'experiments': [6, 8]}))
    assert refused.wait(timeout=60) == 2, refused.output
    assert '[6, 8]: each must be one of 1, 2, 3, 4, 5, 6, 7' in refused.output
    # Taken: it plans both (then finds no team under the prefix and says so).
    taken = spawn_python('-m', 'preference_advice_ros.nodes.coordinator_node',
                         *ros_args(None, {**common, 'experiments': [6, 7]}))
    assert taken.wait(timeout=120) == 1, taken.output
    assert 'plan: experiment 6: ' in taken.output and '; experiment 7: ' in taken.output
    assert 'preference_liar' in taken.output and 'single_adhoc_td_b100' in taken.output
    assert 'the experiments failed' in taken.output


def test_the_team_launcher_takes_experiments_6_and_7() -> None:
    from preference_advice_ros.ros_backend import team

    assert team.parser().parse_args(['--exp', '6', '7']).exp == [6, 7]
    with pytest.raises(SystemExit):
        team.parser().parse_args(['--exp', '8'])


def test_a_random_advisers_draws_are_checkpointed_for_a_rollback(tmp_path) -> None:  # noqa: ANN001
    from preference_advice_ros.core.checkpoint import CheckpointError, CheckpointStore
    from preference_advice_ros.core.corruption import corrupt
    from preference_advice_ros.core.interfaces import Advice
    from preference_advice_ros.nodes.robot_node import RandomDraws

    class Honest:
        name = 'robot_3'

        def advise(self, state: int) -> Advice:
            return Advice((0.0,) * 4, 0.0, True, (0.25,) * 4, 0.0, (0.0,) * 4)

    liar = corrupt(Honest(), 'random', 11)
    store = CheckpointStore(tmp_path, 'robot_3.random_after_', keep=2)
    liar.advise(1)
    store.save(RandomDraws(liar), 1)  # after run 1
    after_one = [liar.advise(s) for s in range(3)]
    assert after_one[0] != after_one[1]  # fresh levels at every answer
    # Rolled back to the end of run 1 (a fresh wrapper, as a restarted node builds it).
    again = corrupt(Honest(), 'random', 11)
    assert store.restore(RandomDraws(again), 1)
    assert [again.advise(s) for s in range(3)] == after_one
    (tmp_path / 'robot_3.random_after_000002.ckpt').write_text('{"not": "a state"}')
    with pytest.raises(CheckpointError, match='random adviser'):
        store.restore(RandomDraws(again), 2)
