"""Issue 10: Ctrl-C on `ros2 launch`, and nodes that die, as a ROS user meets them.

A terminal's Ctrl-C sends SIGINT to the whole foreground process group (ros2 launch and
every node), and launch forwards one more to each node: every node must still end cleanly,
without a traceback or a crash, with an exit code a user can read. A node that keeps dying
right after it starts is restarted a bounded number of times, after a delay, and the
launch stops with one message.
"""

from __future__ import annotations

import os
import re
import signal
import time
from pathlib import Path

import pytest
from ros_user import (
    Shell,
    colcon_install,
    need_ros2_tools,
    no_tracebacks,
    process_gone,
    reserved_domain,
    run,
    user_env,
)

pytestmark = [pytest.mark.live, pytest.mark.ros, pytest.mark.slow]

# More work than can finish before the interrupt (50 runs of up to 300 iterations), with the
# first run over soon.
LONG = ("ros2 launch preference_advice_ros team.launch.py robots:='S-NR S-NR S-NR S-NR' "
        'exp:=1 trials:=1 runs:=50 max_iterations:=300 out:=results')


@pytest.fixture(scope='module')
def install() -> Path:
    need_ros2_tools()
    return colcon_install()[0]


@pytest.mark.parametrize('presses', [1, 2])
def test_ctrl_c_on_ros2_launch_ends_every_node_cleanly(install: Path, tmp_path: Path,
                                                       presses: int):
    with reserved_domain() as domain:
        env = user_env(install, domain)
        env['HOME'] = str(tmp_path)
        launch = Shell(LONG, env, tmp_path, 'ros2 launch')
        try:
            launch.wait_for_line(r'no_advice trial 0 run 1:', 300)
            for _ in range(presses):
                launch.ctrl_c()
                time.sleep(0.05)
            code = launch.wait(90)
            deadline = time.monotonic() + 30
            while launch.group_alive() and time.monotonic() < deadline:
                time.sleep(0.1)
            assert not launch.group_alive(), 'a node outlived ros2 launch'
        finally:
            launch.stop()
            run('ros2 daemon stop', env, tmp_path)
    output = launch.output
    assert no_tracebacks(output) == [], output
    assert code == 0, output  # ros2 launch's own code after a Ctrl-C
    # The world and the four robots stopped with 0; the coordinator said it was interrupted
    # and exited with 130.
    assert output.count('process has finished cleanly') == 5, output
    assert re.search(r'coordinator_node-\d+\]: process has died \[pid \d+, exit code 130,',
                     output), output
    # The interrupt lands between two calls (the suite stops) or during one (that call fails
    # as the context ends); either way it is reported as an interrupt, trials kept.
    assert re.search(r'interrupted (after 0 of 3 jobs|\(\w+ of the call in flight\)); '
                     r'completed trials are kept', output), output
    assert len(re.findall(r'process has died', output)) == 1, output


def _started(output: str, executable: str) -> list[int]:
    """The pids launch reported for `executable` (`[INFO] [robot_node-2]: process started`)."""
    return [int(pid) for pid in re.findall(
        rf'\[{executable}-\d+\]: process started with pid \[(\d+)\]', output)]


def test_sigterm_on_ros2_launch_stops_every_node_like_ctrl_c(install: Path, tmp_path: Path,
                                                            wait_until):
    # SIGTERM to ros2 launch alone, as timeout, systemd and docker stop send it: no node may
    # outlive it, every node ends cleanly, the launch's files go, and it ends by SIGTERM.
    launch_tmp = tmp_path / 'tmp'
    launch_tmp.mkdir()
    with reserved_domain() as domain:
        env = user_env(install, domain)
        env['HOME'] = str(tmp_path)
        env['TMPDIR'] = str(launch_tmp)
        launch = Shell(LONG, env, tmp_path, 'ros2 launch')
        try:
            launch.wait_for_line(r'no_advice trial 0 run 1:', 300)
            nodes = [pid for name in ('world_node', 'robot_node', 'coordinator_node')
                     for pid in _started(launch.output, name)]
            assert len(nodes) == 6, launch.output
            os.kill(launch.pid, signal.SIGTERM)
            code = launch.wait(90)
            wait_until(lambda: all(process_gone(pid) for pid in nodes), 30,
                       'every node to exit after the launch ended')
        finally:
            launch.stop()
            run('ros2 daemon stop', env, tmp_path)
    output = launch.output
    assert no_tracebacks(output) == [], output
    assert code == -signal.SIGTERM, output  # ended by the SIGTERM: 143 in a shell
    assert 'SIGTERM: stopping every node as a Ctrl-C would' in output, output
    assert output.count('process has finished cleanly') == 5, output
    assert re.search(r'coordinator_node-\d+\]: process has died \[pid \d+, exit code 130,',
                     output), output
    assert list(launch_tmp.iterdir()) == [], 'the launch left its parameter files behind'


def test_a_coordinator_stopped_alone_fails_the_launch(install: Path, tmp_path: Path):
    with reserved_domain() as domain:
        env = user_env(install, domain)
        env['HOME'] = str(tmp_path)
        launch = Shell(LONG, env, tmp_path, 'ros2 launch')
        try:
            launch.wait_for_line(r'no_advice trial 0 run 1:', 300)
            (coordinator,) = _started(launch.output, 'coordinator_node')
            os.kill(coordinator, signal.SIGTERM)
            code = launch.wait(90)
        finally:
            launch.stop()
            run('ros2 daemon stop', env, tmp_path)
    output = launch.output
    assert no_tracebacks(output) == [], output
    assert code == 1, output  # not 0: the experiments did not finish
    assert ('coordinator_node was stopped by a signal (exit code 143) before the experiments '
            'were done; stopping the launch') in output, output
    assert output.count('process has finished cleanly') == 5, output  # the rest of the team
    assert not (tmp_path / 'results' / 'exp1' / 'runs.csv').exists()


def test_a_node_that_keeps_dying_at_start_stops_the_launch_once(install: Path,
                                                                tmp_path: Path):
    # The world cannot import pybullet (a stand-in module that fails), the robots can.
    shim = tmp_path / 'shim'
    shim.mkdir()
    (shim / 'pybullet.py').write_text("raise ImportError('pybullet broken for this test')\n")
    with reserved_domain() as domain:
        env = user_env(install, domain)
        env['HOME'] = str(tmp_path)
        env['PYTHONPATH'] = f'{shim}:{env["PYTHONPATH"]}'
        start = time.monotonic()
        launch = Shell("ros2 launch preference_advice_ros team.launch.py robots:='S-NR' "
                       'respawn_delay:=0.5', env, tmp_path, 'ros2 launch')
        try:
            code = launch.wait(180)
        finally:
            launch.stop()
    elapsed = time.monotonic() - start
    output = launch.output
    assert code == 1, output
    deaths = re.findall(r'world_node-\d+\]: process has died \[pid \d+, exit code 1,', output)
    assert len(deaths) == 3, output  # started, restarted twice, then given up
    message = ('world_node died 3 times in a row within 10 s of starting (last exit code 1); '
               'not restarting it, stopping the launch')
    assert output.count(message) == 1, output
    assert output.count('ImportError: pybullet broken for this test') == 3  # once a start
    assert 'robot_0 (S-NR) ready' in output or 'robot_node' in output
    assert elapsed < 120, f'{elapsed:.0f} s: the restarts were not bounded'
