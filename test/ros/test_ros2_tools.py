"""Issue 10: the project driven as a ROS user does, with the real ros2 tools.

colcon build, the environment of `source install/setup.bash` (plus the venv, where the ros2
tools live), then every node started with `ros2 run`, the team with `ros2 launch`, and
`ros2 service call`, `ros2 topic echo --once`, `ros2 param` and `ros2 node list`: every one
of these commands is taken from README.md's fenced blocks, so the README cannot drift (the
first test fails when the README has a `ros2` command no test runs).
"""

from __future__ import annotations

import re
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from ros_user import (
    Readme,
    Shell,
    colcon_install,
    embedded_runs,
    launch_arguments,
    list_nodes,
    need_ros2_tools,
    no_tracebacks,
    reserved_domain,
    run,
    user_env,
)

pytestmark = [pytest.mark.live, pytest.mark.ros, pytest.mark.slow]

README = Readme()
CONFIG = README.one('CONFIG=')
COLCON_ROBOT = README.one('ros2 run preference_advice_ros robot_node --ros-args -r __ns:=/robot_0 '
                          '-p robot_id:=0')
LAUNCH = README.one('ros2 launch preference_advice_ros team.launch.py robots:=')
SHOW_ARGS = README.one('ros2 launch preference_advice_ros team.launch.py --show-args')
WORLD = README.one('ros2 run preference_advice_ros world_node')
ROBOT = README.one('ros2 run preference_advice_ros robot_node --ros-args -r __ns:=/robot_0 '
                   '--params-file')
COORDINATOR = README.one('ros2 run preference_advice_ros coordinator_node')
ECHOES = README.all('ros2 topic echo')
CALLS = README.all('ros2 service call')
DESCRIBE = README.one('ros2 param describe')
GET = README.one('ros2 param get')
SET_LIVE, SET_READ_ONLY = README.all('ros2 param set')
NODE_LIST = README.one('ros2 node list')
ROBOTS = 4  # experiment 2's team (config/team_exp2.yaml)


def test_every_ros2_command_of_the_readme_is_run_here():
    ours = {COLCON_ROBOT, LAUNCH, SHOW_ARGS, WORLD, ROBOT, COORDINATOR, *ECHOES, *CALLS,
            DESCRIBE, GET, SET_LIVE, SET_READ_ONLY, NODE_LIST}
    assert set(README.ros2_commands()) == ours
    # The README says "... the same with /robot_1, /robot_2 and /robot_3": so do the tests.
    assert '/robot_0' in ROBOT and 'the same with /robot_1, /robot_2 and /robot_3' in \
        README.text


@pytest.fixture(scope='module')
def install() -> Path:
    need_ros2_tools()
    return colcon_install()[0]


def _settings_of(command: str) -> dict:
    """The suite settings a coordinator or launch command asks for."""
    args = launch_arguments(command)
    exp = args.get('exp') or args['experiments'].strip('[]')
    return {'experiments': [int(e) for e in re.split(r'[ ,]+', exp.strip())],
            'trials': int(args['trials']), 'runs': int(args['runs']),
            'max_iterations': int(args['max_iterations'])}


def _experiment(command: str) -> int:
    (number,) = _settings_of(command)['experiments']
    return number


@dataclass
class Team:
    """The node-by-node team of the README, started with ros2 run."""

    env: dict
    cwd: Path
    world: Shell
    robots: list[Shell]
    echoes: dict[str, Shell] = field(default_factory=dict)
    coordinator: Shell | None = None
    topics: str = ''


@pytest.fixture(scope='module')
def team(install: Path, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Team]:
    """World and robots from the README's `ros2 run` commands, then every topic echoed."""
    cwd = tmp_path_factory.mktemp('node_by_node')
    with reserved_domain() as domain:
        env = user_env(install, domain)
        env['HOME'] = str(cwd)  # robots' default checkpoints under $HOME/.ros
        the_team = Team(env, cwd, Shell(WORLD, env, cwd, 'world_node', prefix=[CONFIG]), [])
        try:
            for i in range(ROBOTS):
                the_team.robots.append(Shell(ROBOT.replace('/robot_0', f'/robot_{i}'), env,
                                             cwd, f'robot_{i}', prefix=[CONFIG]))
            the_team.world.wait_for_line(r'world ready', 120)
            for i, robot in enumerate(the_team.robots):
                robot.wait_for_line(rf'robot_{i} \(\S+\) ready', 120)
            # Ready is not yet seen by the CLI: its daemon discovers the graph over seconds,
            # and a `ros2 param` call before that says "Node not found" (whichever test of
            # this module runs first).
            wanted = {'/world_node', *(f'/robot_{i}/robot_node' for i in range(ROBOTS))}
            names, listed = list_nodes(NODE_LIST, env, cwd, lambda n: wanted <= set(n), 120)
            assert wanted <= set(names), listed
            yield the_team
        finally:
            extra = [the_team.coordinator] if the_team.coordinator else []
            for shell in [the_team.world, *the_team.robots, *the_team.echoes.values(), *extra]:
                shell.stop()
            run('ros2 daemon stop', env, cwd)


def test_readme_team_node_by_node_equals_the_embedded_run(team: Team, tmp_path_factory):
    # Every topic, echoed once, the README's way (robot_0's commands for every robot).
    expected = {f'/robot_{i}/{kind}' for i in range(ROBOTS)
                for kind in ('preference', 'advice_events')} | {'/world/arena_state'}
    topics: set[str] = set()
    deadline = time.monotonic() + 60  # the ros2 daemon discovers the graph as it goes
    while topics != expected and time.monotonic() < deadline:
        listed = run('ros2 topic list', team.env, team.cwd)
        assert listed.returncode == 0, listed.stdout
        topics = set(listed.stdout.split()) - {'/rosout', '/parameter_events'}
    assert topics == expected
    for command in ECHOES:
        robots = range(ROBOTS) if '/robot_0/' in command else [0]
        for i in robots:
            line = command.replace('/robot_0/', f'/robot_{i}/')
            team.echoes[line] = Shell(line, team.env, team.cwd, line.split()[4])
    team.coordinator = Shell(COORDINATOR, team.env, team.cwd, 'coordinator_node')
    plan = team.coordinator.wait_for_line(r'plan: (.*)', 120).group(1)
    # The whole plan and the absolute folder, before anything runs (issue 10, finding 5).
    assert '1 trial(s) x 2 run(s)' in plan and 'at most 300 iterations' in plan, plan
    assert f'results in {team.cwd / "results"}' in plan, plan
    assert team.coordinator.wait(600) == 0, team.coordinator.output
    assert not no_tracebacks(team.coordinator.output)
    settings = _settings_of(COORDINATOR)
    embedded = embedded_runs(tmp_path_factory.mktemp('embedded'), **settings)
    exp = _experiment(COORDINATOR)
    for name in ('runs.csv', 'relevance.csv'):
        ours = team.cwd / 'results' / f'exp{exp}' / name
        assert ours.read_bytes() == (embedded / f'exp{exp}' / name).read_bytes(), name
    for line, echo in team.echoes.items():
        assert echo.wait(60) == 0, f'{line}:\n{echo.output}'
    first = team.echoes['ros2 topic echo --once /robot_2/preference'].output
    assert 'robot: robot_2' in first and 'run: 1' in first, first  # runs from 1
    metrics = team.echoes[README.one('ros2 topic echo --once /run_metrics')].output
    assert 'experiment: 2' in metrics and 'run: 1' in metrics and 'trial: 0' in metrics, metrics


def test_readme_service_calls_well_formed_and_malformed(team: Team):
    good, bad_state, stranger = CALLS
    answer = run(good, team.env, team.cwd)
    assert answer.returncode == 0, answer.stdout
    assert "success=True, error='', adviser='robot_1'" in answer.stdout, answer.stdout
    refused = run(bad_state, team.env, team.cwd)
    assert 'success=False' in refused.stdout and 'out of range 0..624999' in refused.stdout
    refused = run(stranger, team.env, team.cwd)
    assert 'success=False' in refused.stdout and "'robot_9' is not on the team" in \
        refused.stdout, refused.stdout
    assert "success=True, error=''" in run(good, team.env, team.cwd).stdout  # still serving
    assert all(r.running() for r in team.robots)


def test_readme_params_describe_get_set_live_and_read_only(team: Team):
    described = run(DESCRIBE, team.env, team.cwd)
    assert 'Seconds to wait for an adviser' in described.stdout, described.stdout
    assert 'Min value: 0.001' in described.stdout and 'Max value: 60.0' in described.stdout
    assert run(GET, team.env, team.cwd).stdout.strip() == 'Double value is: 1.0'  # team.yaml
    assert 'Set parameter successful' in run(SET_LIVE, team.env, team.cwd).stdout
    assert run(GET, team.env, team.cwd).stdout.strip() == 'Double value is: 0.2'
    # A tick the lockstep cannot reach is refused at once, whatever the timeout (a request
    # for it must not hold the robot's advice thread).
    future = ('ros2 service call /robot_0/request_advice '
              'preference_advice_interfaces/srv/RequestAdvice '
              '"{requester: robot_1, state: 5, tick: 18446744073709551000}"')
    late = run(future, team.env, team.cwd)
    assert 'tick 18446744073709551000 is out of reach' in late.stdout, late.stdout
    refused = run(SET_READ_ONLY, team.env, team.cwd)
    assert 'Trying to set a read-only parameter: robot_type' in refused.stdout, refused.stdout
    assert 'Read-only' in run('ros2 param describe /robot_0/robot_node robot_type', team.env,
                              team.cwd).stdout
    advisers = run('ros2 param get /robot_0/robot_node advisers', team.env, team.cwd).stdout
    assert advisers.strip() == "String values are: ['robot_1', 'robot_2', 'robot_3']"
    expected = sorted(['/world_node'] + [
        f'/robot_{i}/{n}' for i in range(ROBOTS) for n in ('robot_node', 'robot_node_advice')])
    # The coordinator that ended may linger on the graph for a while.
    names, listed = list_nodes(NODE_LIST, team.env, team.cwd, lambda n: n == expected)
    assert names == expected, listed
    assert 'share an exact name' not in listed


def test_ctrl_c_on_every_ros2_run_ends_it_cleanly(team: Team):
    # Once for the world and robots 0-1, twice for robot 2, three times for robot 3.
    for times, shell in zip((1, 1, 1, 2, 3), [team.world, *team.robots], strict=True):
        for _ in range(times):
            shell.ctrl_c()
        assert shell.wait(30) == 0, f'{shell.name}:\n{shell.output}'
        assert not no_tracebacks(shell.output), shell.output
        assert not shell.group_alive()


def test_readme_colcon_snippet_starts_a_robot(install: Path, tmp_path: Path):
    with reserved_domain() as domain:
        env = user_env(install, domain)
        env['HOME'] = str(tmp_path)
        robot = Shell(COLCON_ROBOT, env, tmp_path, 'robot_0')
        try:
            robot.wait_for_line(r'robot_0 \(S-NR\) ready: mechanism preference, advisers '
                                r'robot_1, robot_2, robot_3', 120)
            robot.ctrl_c()
            assert robot.wait(30) == 0, robot.output
        finally:
            robot.stop()
    assert not no_tracebacks(robot.output), robot.output


def test_refusals_are_one_line_with_exit_code_2(install: Path, tmp_path: Path):
    """Bad values never end in a traceback: a malformed params file, a robot_id off the team."""
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/**/world_node:\n  ros__parameters:\n    max_iterations: [1, 2\n')
    with reserved_domain() as domain:
        env = user_env(install, domain)
        cases = {
            f'ros2 run preference_advice_ros world_node --ros-args --params-file {bad}':
                rf'world_node: refused to start: parameter file {bad} is not valid YAML at '
                r'line \d+, column \d+',
            'ros2 run preference_advice_ros robot_node --ros-args -r __ns:=/robot_7 '
            '-p robot_id:=7':
                r"robot_node: refused to start: /robot_7/robot_node: parameter 'robot_id': "
                r'robot_id 7 is not on a team of 4',
            f'ros2 run preference_advice_ros robot_node --ros-args --params-file {bad}.none':
                r'robot_node: refused to start: parameter file \S+ does not exist',
        }
        for command, expected in cases.items():
            result = run(command, env, tmp_path, timeout=120)
            assert result.returncode == 2, result.stdout
            assert re.search(expected, result.stdout), result.stdout
            assert not no_tracebacks(result.stdout), result.stdout
    asked = run('preference-advice ask robot_1 99999999999999999999', env, tmp_path)
    assert asked.returncode == 2 and 'does not fit RequestAdvice.state (int64)' in asked.stdout
    assert not no_tracebacks(asked.stdout), asked.stdout


def test_readme_ros2_launch_ends_on_its_own_equal_to_the_embedded_run(install: Path,
                                                                       tmp_path: Path):
    with reserved_domain() as domain:
        env = user_env(install, domain)
        env['HOME'] = str(tmp_path)
        shown = run(SHOW_ARGS, env, tmp_path)
        assert shown.returncode == 0, shown.stdout
        for argument in ('robots', 'exp', 'trials', 'runs', 'max_iterations', 'seed', 'out',
                         'respawn_delay', 'respawn_max'):
            assert f"'{argument}':" in shown.stdout, shown.stdout
        assert 'config/experiments.yaml: 15' in shown.stdout  # what trials:=0 stands for
        launch = Shell(LAUNCH, env, tmp_path, 'ros2 launch')
        try:
            launch.wait_for_line(r'run 1:', 300)
            names, listed = list_nodes(
                NODE_LIST, env, tmp_path,
                lambda n: sum(x.endswith('/robot_node') for x in n) >= ROBOTS
                and {'/world_node', '/coordinator_node'} <= set(n))
            assert len(names) == len(set(names)), listed  # no robot_node twice
            assert 'share an exact name' not in listed
            assert sum(n.endswith('/robot_node') for n in names) == ROBOTS, names
            assert launch.wait(600) == 0, launch.output
        finally:
            launch.stop()
            run('ros2 daemon stop', env, tmp_path)
    output = launch.output
    assert not no_tracebacks(output), no_tracebacks(output)
    assert 'process has died' not in output, output  # every node stopped with exit code 0
    assert output.count('process has finished cleanly') == ROBOTS + 2, output
    settings = _settings_of(LAUNCH)
    embedded = embedded_runs(tmp_path / 'embedded', **settings)
    exp = _experiment(LAUNCH)
    ours = tmp_path / launch_arguments(LAUNCH)['out'] / f'exp{exp}' / 'runs.csv'
    assert ours.read_bytes() == (embedded / f'exp{exp}' / 'runs.csv').read_bytes()
