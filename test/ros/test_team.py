"""Issue 6: the team over the graph equals the embedded run; Ctrl-C, SIGTERM and a rerun."""

from __future__ import annotations

import re
import signal
from pathlib import Path

import pytest
from preference_advice_interfaces.msg import RunMetrics
from ros_user import process_gone

from preference_advice_ros.experiments import results
from preference_advice_ros.experiments.settings import load_settings, load_stats_settings
from preference_advice_ros.experiments.suite import SuiteOptions, run_suite
from preference_advice_ros.ros_backend.backend import METRICS_QOS

# Small enough to keep the suite fast, the same for both backends (the cap is part of the
# experiment, not of the backend).
SEED, TRIALS, RUNS, CAP = 5, 1, 3, 150
TEAM = ['--exp', '1', '--trials', str(TRIALS), '--runs', str(RUNS), '--max-iterations',
        str(CAP), '--seed', str(SEED)]


@pytest.fixture(scope='module')
def embedded(tmp_path_factory) -> Path:  # noqa: ANN001
    out = tmp_path_factory.mktemp('embedded')
    settings = load_settings().replace(seed=SEED, trials=TRIALS, max_iterations=CAP,
                                       runs_team=RUNS, runs_single=RUNS)
    run_suite(SuiteOptions(settings, (1,), out, 1, 'embedded', load_stats_settings()),
              on_message=lambda _: None)
    return out / 'exp1'


def _team(spawn_python, tmp_path, *extra: str):  # noqa: ANN001, ANN202
    return spawn_python('-m', 'preference_advice_ros.ros_backend.team', *TEAM, '--out',
                        str(tmp_path / 'ros'), '--checkpoint-dir', str(tmp_path / 'ck'),
                        *extra)


def _trial_files(out: Path) -> dict[Path, tuple[int, bytes]]:
    return {p: (p.stat().st_mtime_ns, p.read_bytes()) for p in out.glob('trials/*/*.json')}


@pytest.mark.live
def test_ctrl_c_keeps_completed_trials_and_the_rerun_equals_the_embedded_backend(
        spawn_python, graph, tmp_path, embedded, wait_until):
    """The README's launcher promises on one team: Ctrl-C (twice) stops every node with 130
    and keeps the completed trials; rerunning continues, and the result files equal the
    embedded backend's byte for byte. (Robot and world crashes: test_fault_points.py.)"""
    out = tmp_path / 'ros' / 'exp1'
    first = _team(spawn_python, tmp_path)
    wait_until(lambda: list(out.glob('trials/*/*.json')), 120, 'a completed trial')
    pids = [int(m) for m in re.findall(r'\] \S+ started, pid (\d+)', first.output)]
    assert len(pids) == 6  # world, four robots, coordinator
    first.popen.send_signal(signal.SIGINT)
    first.popen.send_signal(signal.SIGINT)  # impatient users press it twice
    assert first.wait(timeout=60) == 130, first.output
    assert '[team] stopped:' in first.output
    wait_until(lambda: all(process_gone(p) for p in pids), 10, 'every node process to exit')
    kept = _trial_files(out)
    assert 1 <= len(kept) < 3, sorted(kept)  # 3 trials in all: one per condition
    for path in kept:
        assert len(results.read_json(path)['runs']) == RUNS, path

    metrics: list[RunMetrics] = []
    graph.node.create_subscription(RunMetrics, '/run_metrics', metrics.append, METRICS_QOS)
    team = _team(spawn_python, tmp_path)
    monitor = spawn_python('-m', 'preference_advice_ros.tools.monitor', '--once', '--robots',
                           '4', '--timeout', '90')
    assert monitor.wait(timeout=120) == 0, monitor.output
    assert team.wait(timeout=150) == 0, team.output
    assert f'{len(kept)} job(s) already complete' in team.output
    rows = [line for line in monitor.output.splitlines() if line.startswith('robot_')]
    assert [r.split()[0] for r in rows] == ['robot_0', 'robot_1', 'robot_2', 'robot_3']
    after = _trial_files(out)
    assert {p: after[p] for p in kept} == kept  # completed trials are not recomputed
    assert (out / 'runs.csv').read_bytes() == (embedded / 'runs.csv').read_bytes()
    assert (out / 'relevance.csv').read_bytes() == (embedded / 'relevance.csv').read_bytes()
    assert len((out / 'runs.csv').read_text().splitlines()) == 1 + 3 * RUNS
    # One RunMetrics per computed run, in order, as the runner recorded them.
    wait_until(lambda: len(metrics) == (3 - len(kept)) * RUNS, 10, 'run_metrics')
    for condition in {m.condition for m in metrics}:
        # Runs numbered from 1, as in runs.csv.
        assert [m.run for m in metrics if m.condition == condition] == list(range(1, RUNS + 1))
    pa = [m for m in metrics if m.condition == 'preference_advice']
    assert all(m.has_advice and 0.0 <= m.advice_requested <= 1.0 for m in pa)
    assert all(m.iterations <= CAP for m in metrics)
    assert 'went unanswered' not in team.output
    assert "'robot_0': 0, 'robot_1': 0, 'robot_2': 0, 'robot_3': 0, 'coordinator': 0" in \
        team.output


@pytest.mark.live
def test_sigterm_stops_the_launcher_and_every_node(spawn_python, tmp_path, wait_until):
    team = spawn_python('-m', 'preference_advice_ros.ros_backend.team', '--checkpoint-dir',
                        str(tmp_path / 'ck'))
    for name in ('world', 'robot_0', 'robot_1', 'robot_2', 'robot_3'):
        team.wait_for_line(rf'^\[{name}\] .* ready', 60)
    pids = [int(m) for m in re.findall(r'\] \S+ started, pid (\d+)', team.output)]
    assert len(pids) == 5
    team.popen.send_signal(signal.SIGTERM)  # what systemd, docker stop and kill send
    assert team.wait(timeout=60) == 143, team.output  # 128 + SIGTERM, as a shell reports it
    assert '[team] interrupted; stopping every node' in team.output
    wait_until(lambda: all(process_gone(p) for p in pids), 10, 'every node process to exit')


@pytest.mark.live
def test_standalone_ros_backend_with_frozen_experts_equals_embedded(ros_env, tmp_path,
                                                                      monkeypatch):
    """`experiments --backend ros` alone: every trial starts its own world, robot and expert
    processes (experiment 3: a novice advised by experts trained for 1, 2 and 3 runs)."""
    monkeypatch.setenv('PREFERENCE_ADVICE_ROS_QUIET', '1')
    settings = load_settings().replace(seed=SEED, trials=1, max_iterations=CAP, runs_team=RUNS,
                                       runs_single=RUNS, expert_runs=(1, 2, 3))
    outs = {}
    for backend in ('embedded', 'ros'):
        outs[backend] = tmp_path / backend
        run_suite(SuiteOptions(settings, (3,), outs[backend], 1, backend,
                               load_stats_settings()), on_message=lambda _: None)
    for name in ('runs.csv', 'relevance.csv'):
        ros = (outs['ros'] / 'exp3' / name).read_bytes()
        assert ros == (outs['embedded'] / 'exp3' / name).read_bytes(), name
    relevance = (outs['ros'] / 'exp3' / 'relevance.csv').read_text()
    assert 'expert_S-NR_3' in relevance
