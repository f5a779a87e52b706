"""Issue 10: a second team started in the same ROS_DOMAIN_ID is refused; the first goes on.

Two terminals and one default domain is an easy mistake. Both teams are real `ros2 launch`
teams here: the second one's nodes find the first one's live nodes under their own names,
refuse to start naming ROS_DOMAIN_ID, before they serve or write anything, and its launch
stops with exit code 1; the first team finishes and its runs.csv equals the embedded run.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from ros_user import (
    Shell,
    colcon_install,
    embedded_runs,
    need_ros2_tools,
    no_tracebacks,
    reserved_domain,
    run,
    user_env,
)

pytestmark = [pytest.mark.live, pytest.mark.ros, pytest.mark.slow]

EXPERIMENT, TRIALS, RUNS, CAP, SEED = 1, 1, 3, 200, 23


def _launch(out: str) -> str:
    return ("ros2 launch preference_advice_ros team.launch.py robots:='S-NR S-NR S-NR S-NR' "
            f'exp:={EXPERIMENT} trials:={TRIALS} runs:={RUNS} max_iterations:={CAP} '
            f'seed:={SEED} out:={out}')


@pytest.fixture(scope='module')
def install() -> Path:
    need_ros2_tools()
    return colcon_install()[0]


def test_second_team_in_the_same_domain_is_refused_and_the_first_is_undisturbed(
        install: Path, tmp_path: Path):
    with reserved_domain() as domain:
        env = user_env(install, domain)
        env['HOME'] = str(tmp_path)
        first = Shell(_launch('first'), env, tmp_path, 'first team')
        second = None
        try:
            first.wait_for_line(r'no_advice trial 0 run 1:', 300)
            second = Shell(_launch('second'), env, tmp_path, 'second team')
            assert second.wait(120) == 1, second.output
            assert first.running(), first.output  # still at work
            assert first.wait(600) == 0, first.output
        finally:
            first.stop()
            if second is not None:
                second.stop()
            run('ros2 daemon stop', env, tmp_path)
    refusal = second.output
    assert f'already running in ROS_DOMAIN_ID={domain}' in refusal, refusal
    assert 'refused to start' in refusal and 'another ROS_DOMAIN_ID' in refusal, refusal
    assert 'not restarting it' in refusal, refusal  # the launch says why, once
    assert not (tmp_path / 'second').exists()  # nothing written
    assert no_tracebacks(refusal) == [], refusal
    # The first team: nothing lost, nothing answered twice, the same results.
    output = first.output
    assert no_tracebacks(output) == [], output
    for trouble in ('stopping:', 'failed in run', 'went unanswered', 'diverged'):
        assert trouble not in output, output
    embedded = embedded_runs(tmp_path / 'embedded', [EXPERIMENT], trials=TRIALS, runs=RUNS,
                             max_iterations=CAP, seed=SEED)
    for name in ('runs.csv', 'relevance.csv'):
        ours = (tmp_path / 'first' / f'exp{EXPERIMENT}' / name).read_bytes()
        assert ours == (embedded / f'exp{EXPERIMENT}' / name).read_bytes(), name
