"""A robot's checkpoints stay bounded: the current trial's last two runs, nothing after it.

Every robot writes <checkpoint_dir>/<trial>/robot_<i>.after_<n>.ckpt (12.5 MB) at the end of
each run. A rollback after a crash asks for the state after the team's last completed run,
which is this robot's last run or the one before, so those two are kept while the trial
runs; the trial's files go when the coordinator says the trial is over (RosTeam.close) and,
should that not arrive, when the robot is configured for its next trial.
"""

from __future__ import annotations

from pathlib import Path

from preference_advice_interfaces.srv import (
    BeginRun,
    ChooseAction,
    ConfigureRobot,
    EndRun,
    RequestAdvice,
)

from preference_advice_ros.experiments import loop
from preference_advice_ros.experiments.protocols import RobotSpec, TeamSpec
from preference_advice_ros.ros_backend import backend
from preference_advice_ros.ros_backend.backend import warm_up_robots
from preference_advice_ros.ros_backend.processes import ros_args

READY = r'ready: mechanism'
WORLD = 'preference_advice_ros.nodes.world_node'
NAMES = ('robot_0', 'robot_1')
TRIALS, RUNS, CAP = 4, 4, 12
# Q (625,000 x 4 float32) and visits (625,000 uint32) of one learner, without the header.
TABLES = 625_000 * 4 * 4 + 625_000 * 4


def _files(root: Path) -> dict[str, list[str]]:
    """Trial folder -> its file names, sorted."""
    if not root.exists():
        return {}
    return {d.name: sorted(f.name for f in d.iterdir()) for d in sorted(root.iterdir())}


def _size(root: Path) -> int:
    return sum(f.stat().st_size for f in root.rglob('*') if f.is_file()) if root.exists() else 0


def _robots(start_robot, graph, **params):  # noqa: ANN001, ANN202
    robots = [start_robot(i, robot_type=('S-NR', 'F-NR')[i], **params)
              for i in range(params.get('team_size', 2))]
    for robot in robots:
        robot.wait_for_line(READY, timeout=60)
    assert graph.wait_for([(ConfigureRobot, f'/robot_{i}/configure')
                           for i in range(len(robots))], timeout=30) == []
    return robots


def test_paper_shaped_run_keeps_only_the_current_trials_last_two_runs(
        start_robot, spawn_python, graph, tmp_path):
    """Several trials of several runs through the ROS backend, as a coordinator runs the
    paper's 15 trials x 200 runs: after every run only the current trial's folder, with
    each robot's last two runs; after every trial nothing."""
    root = tmp_path / 'checkpoints'  # start_robot's checkpoint_dir
    world = spawn_python('-m', WORLD, *ros_args(None, {'robot_types': ['S-NR', 'F-NR']}))
    _robots(start_robot, graph, team_size=2)
    world.wait_for_line(r'ready', 60)
    ros = backend.RosBackend(graph, '', backend.Timeouts(call=30.0, checkpoint=60.0))
    largest = 0
    for trial in range(TRIALS):
        robots = tuple(RobotSpec(name, ('S-NR', 'F-NR')[i], 'preference', 40 + 2 * trial + i,
                                 (NAMES[1 - i],)) for i, name in enumerate(NAMES))
        team, world_part = ros.make_team_and_world(TeamSpec((1, 'bound', trial), robots, (),
                                                            CAP))
        folder = f'exp1.bound.t{trial}'
        seen: list[dict[str, list[str]]] = []

        def after_run(run: int, _record: object, folder: str = folder,
                      seen: list = seen) -> None:
            nonlocal largest
            seen.append(_files(root))
            largest = max(largest, _size(root))
            # After run index r (r + 1 runs completed): after_<r> and after_<r + 1>.
            kept = [f'{n:06d}.ckpt' for n in range(max(1, run), run + 2)]
            assert seen[-1] == {folder: sorted(f'{name}.after_{k}' for name in NAMES
                                               for k in kept)}, (run, seen[-1])

        try:
            loop.run_trial(team, world_part, 7 + trial, RUNS, NAMES, True, after_run)
        finally:
            team.close()
            world_part.close()
        assert len(seen) == RUNS
        assert _files(root) == {}, f'left after trial {trial}: {_files(root)}'
    print(f'{TRIALS} trials x {RUNS} runs, 2 robots: largest checkpoint folder {largest} B, '
          f'after the last trial {_size(root)} B')
    # Two robots x two runs of 12.5 MB (plus the advice mechanism's small tables), whatever
    # the number of trials and runs.
    assert 2 * 2 * TABLES <= largest < 2 * 2 * 13_000_000


def _run(graph, run: int) -> None:  # noqa: ANN001
    """One run of robot_0 alone: begin, two act phases, end (its checkpoint is written)."""
    graph.call(BeginRun, '/robot_0/begin_run', BeginRun.Request(run=run), 30)
    for iteration, state in enumerate((10, 11)):
        graph.call(ChooseAction, '/robot_0/choose_action', ChooseAction.Request(
            iteration=iteration, state=state, learn_first=True, has_reward=iteration > 0,
            reward=1.0), 10)
    graph.call(EndRun, '/robot_0/end_run', EndRun.Request(run=run, state=12, has_reward=True,
                                                          reward=1.0), 60)


def _configure(graph, trial: str, restore_runs: int):  # noqa: ANN001, ANN202
    return graph.call(ConfigureRobot, '/robot_0/configure', ConfigureRobot.Request(
        trial=trial, robot_type='S-NR', mechanism='none', seed=5, team=['robot_0'],
        restore_runs=restore_runs), 30, check=False, attempts=3)


def test_robot_removes_a_trial_when_told_it_is_over_or_when_the_next_begins(
        start_robot, graph, tmp_path):
    root = tmp_path / 'checkpoints'  # start_robot's checkpoint_dir
    robot = start_robot(0, team_size=1)
    robot.wait_for_line(READY, timeout=60)
    assert graph.wait_for([(ConfigureRobot, '/robot_0/configure')], timeout=30) == []
    assert _configure(graph, 't1', -1).success
    warm_up_robots(graph, ['/robot_0'])
    for run in range(3):
        _run(graph, run)
    assert _files(root) == {'t1': ['robot_0.after_000002.ckpt', 'robot_0.after_000003.ckpt']}
    # A save killed mid-write leaves its temporary file (atomic_writer's name for it).
    (root / 't1' / '.robot_0.after_000004.ckpt.k1ll3d.tmp').write_bytes(b'half')
    # A rollback within the trial still finds its run (the replay after a crash).
    reply = _configure(graph, 't1', 2)
    assert reply.success and reply.completed_runs == 2, reply.error

    # The coordinator went on to trial t2 without saying t1 was over (it was killed): t1 goes.
    assert _configure(graph, 't2', -1).success
    assert _files(root) == {}
    _run(graph, 0)
    assert _files(root) == {'t2': ['robot_0.after_000001.ckpt']}

    # t2 is over: its files go, the learner stays as it is (one run completed).
    reply = _configure(graph, 't2', -2)
    assert reply.success and reply.error == '' and reply.completed_runs == 1, reply.error
    assert _files(root) == {}
    robot.wait_for_line(r'trial t2 is over: its checkpoints are removed', 10)
    begin = graph.call(BeginRun, '/robot_0/begin_run', BeginRun.Request(run=1), 30, check=False)
    assert begin.success, begin.error
    # Nothing to roll back to any more, and a restore_runs that means nothing is refused.
    reply = _configure(graph, 't2', 1)
    assert not reply.success and 'no such checkpoint' in reply.error, reply.error
    reply = _configure(graph, 't2', -3)
    assert not reply.success and 'restore_runs -3 means nothing' in reply.error, reply.error
    assert graph.call(RequestAdvice, '/robot_0/request_advice', RequestAdvice.Request(
        requester='robot_0', state=1), 10, check=False).error  # still serving
    assert robot.popen.poll() is None
