"""Issue 11: a robot or the world killed at a chosen point (PREFERENCE_ADVICE_FAULT, see
nodes/faults.py) is restarted by the launcher, the coordinator rolls the team back and replays,
and the trial's rows equal the embedded run's, byte for byte.

Each test starts the team launcher (`preference-advice team`, world and four robots, respawn
on) with a fault plan, and drives one trial of experiment 1's Preference Advice condition
from this process through the ROS backend attached to the team: the coordinator node's code
path (`RosBackend.serving`, the runner's `run_trial_job`), without the other two conditions.
Nothing here depends on how fast the machine is: every wait is on a condition, with a
timeout, and the faults fire at fixed iterations whatever the timing.
"""

from __future__ import annotations

import dataclasses
import logging
from pathlib import Path

import pytest

from preference_advice_ros.experiments import jobs, results
from preference_advice_ros.experiments.settings import Settings, StatsSettings
from preference_advice_ros.experiments.suite import SuiteOptions, plan
from preference_advice_ros.nodes import faults
from preference_advice_ros.ros_backend import backend

SEED, RUNS, CAP = 5, 2, 60
KEY = (1, 'preference_advice', 0)
TRIAL = 'exp1.preference_advice.t0'  # the robots' trial name (RosTeam)
# The second run (run 2 in the logs, which count from 1): the rollback goes to a real
# checkpoint, not to nothing.
FAULT_RUN = 1
TIMEOUTS = backend.Timeouts(call=5.0, checkpoint=10.0, start=60.0, recover=120.0)
RUNS_COLUMNS = ('condition', 'trial', 'run', 'iterations', 'effort', 'avg_reward',
                'advice_requested', 'advice_accepted')
RELEVANCE_COLUMNS = ('condition', 'trial', 'run', 'advisee', 'adviser', 'relevance')


def _job(out: Path, backend_name: str) -> jobs.TrialJob:
    settings = Settings(seed=SEED, trials=1, max_iterations=CAP, runs_team=RUNS,
                        runs_single=RUNS)
    job = plan(SuiteOptions(settings, (1,), out, 1, backend_name, StatsSettings(),
                            outputs=False)).trial_jobs[KEY]
    return dataclasses.replace(job, path=str(out / f'{backend_name}.json'))


def _csv(job: jobs.TrialJob) -> str:
    """The trial's runs.csv and relevance.csv rows, as the suite writes them."""
    records = results.records_from_trial(results.read_json(job.path))
    condition, trial = job.condition.name, job.trial
    return (results.csv_text(RUNS_COLUMNS, results.runs_rows(condition, trial, records))
            + results.csv_text(RELEVANCE_COLUMNS,
                               results.relevance_rows(condition, trial, records)))


@pytest.fixture(scope='module')
def embedded(tmp_path_factory) -> str:  # noqa: ANN001
    job = _job(tmp_path_factory.mktemp('embedded'), 'embedded')
    jobs.run_trial_job(job)
    return _csv(job)


def _run_with_faults(plan_text: str, spawn_python, graph, tmp_path, caplog):  # noqa: ANN001, ANN202
    """Start the team with `plan_text`, run the trial over it; (rows, launcher, warnings)."""
    team = spawn_python(
        '-m', 'preference_advice_ros.ros_backend.team', '--checkpoint-dir', str(tmp_path / 'ck'),
        env={faults.FAULT_ENV: plan_text, faults.STATE_ENV: str(tmp_path / 'fault-state'),
             'PREFERENCE_ADVICE_ROS_QUIET': '1'})
    job = _job(tmp_path, 'ros')
    caplog.set_level(logging.WARNING, logger=backend.__name__)
    # Directly on the backend's logger: with launch_testing installed, launch's logger class
    # does not propagate to the root logger where caplog listens.
    logger = logging.getLogger(backend.__name__)
    logger.addHandler(caplog.handler)
    try:
        jobs.run_trial_job(job, factory=backend.RosBackend(graph, '', TIMEOUTS)
                           .make_team_and_world)
    finally:
        logger.removeHandler(caplog.handler)
    warnings = [r.getMessage() for r in caplog.records if r.name == backend.__name__]
    return _csv(job), team, warnings


def _fired(team, fault: str, timeout: float = 30.0) -> None:  # noqa: ANN001
    team.wait_for_line(rf'fault injected: {fault} ', timeout)


@pytest.mark.live
def test_robot_killed_between_its_last_act_and_end_run(spawn_python, graph, tmp_path,
                                                       caplog, embedded):
    fault = f'robot_2:before_end_run:trial={TRIAL}:run={FAULT_RUN}'
    rows, team, warnings = _run_with_faults(fault, spawn_python, graph, tmp_path, caplog)
    _fired(team, fault)
    team.wait_for_line(r'\[team\] robot_2 exited with -9; starting it again', 30)
    assert any(w.startswith('/robot_2/end_run failed in run 2') for w in warnings), warnings
    assert any('rolled back to its checkpoint after 1 run(s)' in w for w in warnings)
    assert rows == embedded


@pytest.mark.live
def test_robot_killed_mid_act(spawn_python, graph, tmp_path, caplog, embedded):
    fault = f'robot_1:mid_act:trial={TRIAL}:run={FAULT_RUN}:iteration=30'
    rows, team, warnings = _run_with_faults(fault, spawn_python, graph, tmp_path, caplog)
    _fired(team, fault)
    assert any(w.startswith('/robot_1/choose_action failed in run 2') for w in warnings), \
        warnings
    assert any('rolled back to its checkpoint after 1 run(s)' in w for w in warnings)
    assert rows == embedded


@pytest.mark.live
def test_robot_killed_after_writing_its_checkpoint(spawn_python, graph, tmp_path, caplog,
                                                   embedded):
    fault = f'robot_0:after_checkpoint:trial={TRIAL}:run={FAULT_RUN}'
    rows, team, warnings = _run_with_faults(fault, spawn_python, graph, tmp_path, caplog)
    _fired(team, fault)
    assert any(w.startswith('/robot_0/end_run failed in run 2') for w in warnings), warnings
    assert rows == embedded


@pytest.mark.live
def test_robot_killed_again_while_the_run_is_replayed(spawn_python, graph, tmp_path,
                                                      caplog, embedded):
    # The first robot_2 dies before end_run; its successor dies at iteration 20 of the
    # replay (the 2nd time robot_2 reaches it); the third replays the run to the end.
    first = f'robot_2:before_end_run:trial={TRIAL}:run={FAULT_RUN}'
    again = f'robot_2:mid_act:trial={TRIAL}:run={FAULT_RUN}:iteration=20:hit=2'
    rows, team, warnings = _run_with_faults(f'{first},{again}', spawn_python, graph,
                                            tmp_path, caplog)
    _fired(team, first)
    _fired(team, again)
    assert team.output.count('robot_2 exited with -9; starting it again') == 2
    assert any('rolled back to its checkpoint after 1 run(s)' in w for w in warnings)
    assert rows == embedded


@pytest.mark.live
def test_robot_dying_between_phases_leaves_teammates_without_advice(
        spawn_python, graph, tmp_path, caplog, embedded):
    # robot_2 answers its act phase of iteration 30, not its teammates' advice requests in
    # it, and dies when iteration 31 begins: the phase of iteration 30 was recorded without
    # robot_2's advice, so the replay cannot follow the record and the run is redone.
    fault = f'robot_2:silent_advice:trial={TRIAL}:run={FAULT_RUN}:iteration=30'
    rows, team, warnings = _run_with_faults(fault, spawn_python, graph, tmp_path, caplog)
    _fired(team, fault)
    assert any(f'run {FAULT_RUN + 1} of {TRIAL} is redone from its start' in w
               for w in warnings), warnings
    assert rows == embedded


@pytest.mark.live
def test_world_killed_mid_step(spawn_python, graph, tmp_path, caplog, embedded):
    fault = f'world:mid_step:run={FAULT_RUN}:iteration=40'
    rows, team, warnings = _run_with_faults(fault, spawn_python, graph, tmp_path, caplog)
    _fired(team, fault)
    team.wait_for_line(r'\[team\] world exited with -9; starting it again', 30)
    assert any(w.startswith('world failed') for w in warnings), warnings
    assert any(w.startswith(f'world recovered; run {FAULT_RUN + 1} replayed to iteration 39')
               for w in warnings), warnings
    assert rows == embedded
