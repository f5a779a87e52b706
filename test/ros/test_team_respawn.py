"""Issue 10: the team launcher restarts a dead node after a delay, within a cap, and stops on a
crash loop with one message (as the launch file does)."""

from __future__ import annotations

import os
import signal

import pytest


def _pid(team, name: str, nth: int, wait_until) -> int:  # noqa: ANN001
    """The pid of the nth start (1-based) of `name`, once the launcher has printed it."""
    def starts() -> list[str]:
        return [line for line in list(team.lines) if f'[team] {name} started, pid ' in line]

    wait_until(lambda: len(starts()) >= nth, 30, f'start {nth} of {name}')
    return int(starts()[nth - 1].rsplit(' ', 1)[1])


@pytest.mark.live
def test_respawn_cap_stops_the_team(spawn_python, tmp_path, wait_until) -> None:  # noqa: ANN001
    team = spawn_python('-m', 'preference_advice_ros.ros_backend.team', '--checkpoint-dir',
                        str(tmp_path / 'ck'), '--respawn-max', '1', '--respawn-delay', '0.5')
    team.wait_for_line(r'^\[robot_1\] .* ready', 60)
    os.kill(_pid(team, 'robot_1', 1, wait_until), signal.SIGKILL)
    team.wait_for_line(r'\[team\] robot_1 exited with -9; starting it again', 30)
    os.kill(_pid(team, 'robot_1', 2, wait_until), signal.SIGKILL)
    assert team.wait(timeout=60) == 1, team.output
    assert '[team] robot_1 exited with -9; the restart cap is reached (--respawn-max 1); ' \
           'stopping the team' in team.output


@pytest.mark.live
def test_crash_loop_is_reported_once_and_stops_the_team(spawn_python, tmp_path,  # noqa: ANN001
                                                        wait_until) -> None:
    team = spawn_python('-m', 'preference_advice_ros.ros_backend.team', '--checkpoint-dir',
                        str(tmp_path / 'ck'), '--respawn-delay', '0')
    team.wait_for_line(r'^\[robot_1\] .* ready', 60)
    for nth in (1, 2, 3):  # each killed at once after its start: within the 10 s window
        os.kill(_pid(team, 'robot_1', nth, wait_until), signal.SIGKILL)
    assert team.wait(timeout=60) == 1, team.output
    assert team.output.count('a crash loop') == 1, team.output
    assert '[team] robot_1 exited with -9; a crash loop: it died 3 times within 10 s of ' \
           'starting; stopping the team' in team.output
