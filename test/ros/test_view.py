"""Issue 15 item 4: `preference-advice view` draws a running team from its topics, headless."""

from __future__ import annotations

import itertools
import re

import numpy as np
import pytest
from PIL import Image
from preference_advice_interfaces.msg import AdviceEvent, ArenaState

from preference_advice_ros.nodes import conversions
from preference_advice_ros.tools import view
from preference_advice_ros.world.arena import ForagingArena
from preference_advice_ros.world.render import robot_colour


def test_arena_state_carries_everything_the_picture_needs():
    with ForagingArena(['S-NR', 'F-R']) as arena:
        arena.reset(3)
        for _ in range(5):
            arena.step([0, 1])
        snap = arena.snapshot()
        msg = conversions.arena_state_message(1, snap.iteration, snap.robot_types, snap)
    back, rays = view.snapshot_from_message(msg)
    assert rays
    for field in ('robots', 'items', 'carrying', 'done', 'rays', 'terrain', 'config',
                  'robot_types', 'iteration'):
        assert getattr(back, field) == getattr(snap, field), field
    assert back.layout.zone == snap.layout.zone
    assert back.layout.obstacles == snap.layout.obstacles
    assert back.items[0] == snap.items[snap.assignment[0]]  # item i is robot i's
    assert any(d is not None for d, _ in snap.rays[0] + snap.rays[1])  # something was seen


def test_a_message_from_an_older_world_is_drawn_without_layout():
    msg = ArenaState(run=1, iteration=2, robot_types=['S-NR'], robot_x=[1.0], robot_y=[2.0],
                     robot_heading=[0.0], carrying=[False], done=[False], item_x=[3.0],
                     item_y=[3.0])
    snap, rays = view.snapshot_from_message(msg)
    assert not rays and snap.layout.obstacles == () and snap.robots == ((1.0, 2.0, 0.0),)
    msg.item_x = []
    with pytest.raises(ValueError, match='disagree in length'):
        view.snapshot_from_message(msg)


def test_advice_lines_say_whom_each_robot_asked():
    events = {
        'robot_0': AdviceEvent(advisee='robot_0', iteration=7, polled=['robot_1', 'human'],
                               accepted=['human'], unavailable=['robot_2'], action=3),
        'robot_1': AdviceEvent(advisee='robot_1', iteration=7, action=0),
    }
    assert view.advice_lines(events) == [
        'robot_0 @7 -> interact',
        '  asked robot_1 (skipped),',
        '    human (accepted),',
        '    robot_2 (unavailable)',
        'robot_1 @7 -> move_forward',
        '  own policy']


def _has_colour(path, colour: str) -> bool:  # noqa: ANN001
    rgb = np.asarray(Image.open(path).convert('RGB')).reshape(-1, 3).astype(int)
    target = np.array([int(colour[k:k + 2], 16) for k in (1, 3, 5)])
    return bool(np.any(np.abs(rgb - target).sum(axis=1) < 30))


@pytest.mark.live
def test_view_records_a_team_started_by_the_launcher_with_the_teacher(spawn_python, tmp_path):
    """The launcher's team, every robot also advised by the teacher (extra_advisers)."""
    gif, pngs, out = tmp_path / 'team.gif', tmp_path / 'frames', tmp_path / 'out'
    params = tmp_path / 'teacher.yaml'
    params.write_text('/**/robot_node:\n  ros__parameters:\n    extra_advisers: [teacher]\n')
    teacher = spawn_python('-m', 'preference_advice_ros.cli', 'human', '--teacher')
    teacher.wait_for_line(r'teacher ready', 60)
    watcher = spawn_python('-m', 'preference_advice_ros.cli', 'view', '--gif', str(gif),
                           '--png-every', '10', str(pngs), '--frames', '4', '--timeout', '240')
    team = spawn_python('-m', 'preference_advice_ros.ros_backend.team', '--exp', '1',
                        '--trials', '1', '--runs', '2', '--max-iterations', '60', '--seed', '5',
                        '--out', str(out), '--checkpoint-dir', str(tmp_path / 'ck'),
                        '--params-file', str(params))
    assert watcher.wait(timeout=300) == 0, watcher.output + team.output
    said = re.search(r'view: stopped \(4 pictures\) after (\d+) arena_state messages, '
                     r'advice_events of (\d+) robots', watcher.output)
    assert said, watcher.output
    assert int(said[1]) >= 4 and int(said[2]) == 4  # the launcher's team of four
    files = sorted(pngs.glob('run*_iter*.png'), key=lambda f: f.stat().st_mtime_ns)
    assert files, watcher.output
    seen = [tuple(int(x) for x in re.findall(r'\d+', f.name)) for f in files]
    # A PNG each time the arena passes into another run or block of 10 iterations: no two
    # in a row share one. Only neighbours in time are compared: every condition's runs are
    # numbered from 1 again.
    buckets = [(run, iteration // 10) for run, iteration in seen]
    assert all(a != b for a, b in itertools.pairwise(buckets)), seen
    for path in files:
        image = Image.open(path)
        assert image.format == 'PNG' and image.size == (720, 512)
        assert _has_colour(path, robot_colour(0)) and _has_colour(path, robot_colour(3))
    frames = Image.open(gif)
    assert frames.format == 'GIF' and frames.n_frames >= 1
    assert f'wrote {gif} ({frames.n_frames} frames)' in watcher.output
    # The coordinated team polled the teacher under Preference Advice (its relevance is in
    # the results) and never under Advice Exchange (nothing went unanswered).
    assert team.wait(timeout=400) == 0, team.output
    assert 'went unanswered' not in team.output
    rows = (out / 'exp1' / 'relevance.csv').read_text().splitlines()
    teacher_rows = [r.split(',') for r in rows if ',teacher,' in r]
    assert teacher_rows and all(r[0] == 'preference_advice' for r in teacher_rows)
    assert any(float(r[-1]) != 0.0 for r in teacher_rows)


@pytest.mark.live
def test_view_records_a_world_started_node_by_node(spawn_python, graph, tmp_path, wait_until):
    from preference_advice_interfaces.srv import ResetWorld, StepWorld

    from preference_advice_ros.ros_backend.processes import ros_args

    world = spawn_python('-m', 'preference_advice_ros.nodes.world_node',
                         *ros_args('/lab', {'robot_types': ['S-NR', 'F-R']}))
    pngs = tmp_path / 'frames'
    watcher = spawn_python('-m', 'preference_advice_ros.cli', 'view', '--prefix', '/lab',
                           '--png-every', '1', str(pngs), '--frames', '4', '--timeout', '120')
    world.wait_for_line('world ready', 60)
    wait_until(lambda: graph.node.count_subscribers('/lab/world/arena_state') >= 1, 60,
               "the view's subscription")
    graph.call(ResetWorld, '/lab/world/reset', ResetWorld.Request(seed=4, run=0), 10,
               attempts=3)
    wait_until(lambda: (pngs / 'run0001_iter000000.png').is_file(), 60, 'the reset picture')
    for i in range(1, 4):
        graph.call(StepWorld, '/lab/world/step', StepWorld.Request(actions=[0, 0]), 5)
        wait_until(lambda i=i: (pngs / f'run0001_iter{i:06d}.png').is_file(), 60,
                   f'the picture of iteration {i}')
    assert watcher.wait(timeout=60) == 0, watcher.output
    assert 'wrote 4 PNGs into' in watcher.output
    assert 'advice_events of 0 robots' in watcher.output  # a world alone: no robots' advice


@pytest.mark.live
def test_a_view_started_after_the_reset_draws_the_arena_as_it_is(spawn_python, graph, tmp_path):
    # world/arena_state keeps its last samples for late subscribers (transient local): the
    # view needs no new step to show the arena, and no match race can lose the reset.
    from preference_advice_interfaces.srv import ResetWorld

    from preference_advice_ros.ros_backend.processes import ros_args

    world = spawn_python('-m', 'preference_advice_ros.nodes.world_node',
                         *ros_args('/late', {'robot_types': ['S-NR']}))
    world.wait_for_line('world ready', 60)
    graph.call(ResetWorld, '/late/world/reset', ResetWorld.Request(seed=4, run=2), 10,
               attempts=3)
    pngs = tmp_path / 'frames'
    watcher = spawn_python('-m', 'preference_advice_ros.cli', 'view', '--prefix', '/late',
                           '--png-every', '1', str(pngs), '--frames', '1', '--timeout', '60')
    assert watcher.wait(timeout=90) == 0, watcher.output
    assert sorted(p.name for p in pngs.iterdir()) == ['run0003_iter000000.png']


@pytest.mark.parametrize('display', ['', ':99'])  # unset, and a display nobody serves
def test_view_without_a_display_says_how_to_record(spawn_python, display):
    process = spawn_python('-m', 'preference_advice_ros.cli', 'view',
                           env={'DISPLAY': display, 'WAYLAND_DISPLAY': ''})
    assert process.wait(timeout=60) == 2
    assert 'record headless with --gif OUT or --png-every N OUT_DIR' in process.output


@pytest.mark.parametrize('args, message', [
    (('--png-every', '0', 'x'), '--png-every N must be >= 1'),
    (('--png-every', 'ten', 'x'), '--png-every N must be an integer'),
    (('--gif', 'out.png'), '--gif must end in .gif'),
    (('--gif', 'a.gif', '--interval', '0'), '--interval > 0'),
])
def test_bad_options_are_refused_naming_them(spawn_python, args, message):
    process = spawn_python('-m', 'preference_advice_ros.cli', 'view', *args)
    assert process.wait(timeout=60) == 2
    assert message in process.output


def test_the_readme_commands_are_valid_view_command_lines():
    import shlex

    from ros_user import Readme

    commands = Readme().all('.venv/bin/preference-advice view')
    assert len(commands) == 3
    for command in commands:
        view.parse(shlex.split(command)[2:])
