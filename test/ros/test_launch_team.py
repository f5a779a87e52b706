"""Issue 10: the team's launch file under launch_testing, the ROS way of testing a launch.

pytest collects this module through launch_testing's plugin (its
`generate_test_description` is marked `launch_test`). The launch includes the installed
share/preference_advice_ros/launch/team.launch.py of the colcon build, in the environment of
`source install/setup.bash` (scoped to the launch, so the rest of the session is untouched):
world, four robots and the coordinator for one trial of experiment 1. The active test waits
for the coordinator to finish; after shutdown, every process exited with 0 (the robots and
the world too, stopped by the launch's SIGINT), and runs.csv equals the embedded run.
"""

from __future__ import annotations

import atexit
import contextlib
import tempfile
import unittest
from pathlib import Path

import pytest
from ros_user import (
    ROS2_TOOLS_MISSING,
    colcon_install,
    embedded_runs,
    need_ros2_tools,
    no_tracebacks,
    reserved_domain,
    user_env,
)

# launch_testing comes with the ros2 tools, not a wheel: without it, skip with the reason
# (a failure in CI) instead of stopping the whole suite's collection.
pytest.importorskip('launch_testing', reason=ROS2_TOOLS_MISSING)

import launch_testing  # noqa: E402
import launch_testing.actions  # noqa: E402
import launch_testing.asserts  # noqa: E402
import launch_testing.markers  # noqa: E402
from launch.actions import (  # noqa: E402
    GroupAction,
    IncludeLaunchDescription,
    SetEnvironmentVariable,
)
from launch.launch_description_sources import PythonLaunchDescriptionSource  # noqa: E402

from launch import LaunchDescription  # noqa: E402

pytestmark = [pytest.mark.live, pytest.mark.ros, pytest.mark.slow]

EXPERIMENT, TRIALS, RUNS, CAP, SEED = 1, 1, 2, 150, 11
ROBOTS = ['S-NR'] * 4
_HELD = contextlib.ExitStack()
atexit.register(_HELD.close)


@pytest.mark.launch_test
@launch_testing.markers.keep_alive
def generate_test_description():  # noqa: ANN201 - launch_testing's entry point
    """The installed team.launch.py, in the install's environment and a domain of its own."""
    need_ros2_tools()
    install, _ = colcon_install()
    domain = _HELD.enter_context(reserved_domain())
    out = Path(_HELD.enter_context(tempfile.TemporaryDirectory(prefix='launch_team_')))
    env = user_env(install, domain)
    env['HOME'] = str(out)
    team = IncludeLaunchDescription(
        PythonLaunchDescriptionSource(str(
            install / 'preference_advice_ros' / 'share' / 'preference_advice_ros' / 'launch'
            / 'team.launch.py')),
        launch_arguments={'robots': ' '.join(ROBOTS), 'exp': str(EXPERIMENT),
                          'trials': str(TRIALS), 'runs': str(RUNS),
                          'max_iterations': str(CAP), 'seed': str(SEED),
                          'out': str(out / 'results')}.items())
    environment = [SetEnvironmentVariable(name, value) for name, value in env.items()]
    return LaunchDescription([
        GroupAction([*environment, team], scoped=True),
        launch_testing.actions.ReadyToTest(),
    ]), {'out': out}


class TestTheTeamRuns(unittest.TestCase):
    """While the launch runs."""

    def test_coordinator_finishes_the_experiment(self, proc_output, proc_info):  # noqa: ANN001
        proc_output.assertWaitFor('plan: experiment 1', timeout=300)
        proc_output.assertWaitFor(f'no_advice trial 0 run {RUNS}:', timeout=600)
        proc_output.assertWaitFor('done: ', timeout=600)
        proc_info.assertWaitForShutdown(process='coordinator_node', timeout=120)


@launch_testing.post_shutdown_test()
class TestAfterShutdown(unittest.TestCase):
    """After the launch ended (the coordinator's exit shuts it down)."""

    def test_every_process_exited_cleanly(self, proc_info, proc_output):  # noqa: ANN001
        launch_testing.asserts.assertExitCodes(proc_info)  # 0 for every node
        text = '\n'.join(line.text.decode(errors='replace') for line in proc_output)
        self.assertEqual(no_tracebacks(text), [])

    def test_runs_equal_the_embedded_backend(self, out):  # noqa: ANN001
        embedded = embedded_runs(out / 'embedded', [EXPERIMENT], trials=TRIALS, runs=RUNS,
                                 max_iterations=CAP, seed=SEED)
        for name in ('runs.csv', 'relevance.csv'):
            ours = (out / 'results' / f'exp{EXPERIMENT}' / name).read_bytes()
            self.assertEqual(ours, (embedded / f'exp{EXPERIMENT}' / name).read_bytes(), name)

    def test_the_launch_leaves_no_parameter_files_behind(self, proc_info):  # noqa: ANN001
        # Each node got its values as --params-file; the launch's own files went with it
        # (launch_ros leaves a launch_params_* per dict-parameter node and launch).
        files = [Path(cmd[i + 1]) for cmd in (info.cmd for info in proc_info)
                 for i, word in enumerate(cmd[:-1]) if word == '--params-file']
        self.assertGreaterEqual(len(files), 3 * len(ROBOTS), files)  # yaml, team, own: each
        own = [f for f in files if f.parent.name.startswith('preference_advice_launch_')]
        self.assertEqual(len(own), len(ROBOTS) + 2, files)  # the robots, world, coordinator
        self.assertEqual([f for f in files if f.name.startswith('launch_params_')], [])
        self.assertEqual([f for f in own if f.exists() or f.parent.exists()], [])
