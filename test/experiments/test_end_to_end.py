"""All five experiments end to end at a tiny scale: files, values, determinism, resume."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from preference_advice_ros.experiments import jobs, results
from preference_advice_ros.experiments.settings import Settings, StatsSettings, load_settings
from preference_advice_ros.experiments.suite import SuiteOptions, plan, run_suite

REPO = Path(__file__).resolve().parents[2]
CAP = 150
TINY = dict(trials=2, runs_team=3, runs_single=3, expert_runs=(1, 2, 3), max_iterations=CAP,
            seed=7)
FIGURES = {
    1: ['fig2a', 'fig2b', 'fig3a', 'fig3b', 'fig4'],
    2: ['fig5a', 'fig5b', 'fig6a', 'fig6b', 'fig7'],
    3: ['fig8', 'fig9'],
    4: ['fig10', 'fig11'],
    5: ['fig12'],
}
NO_ADVICE = {'no_advice'}


def _options(out: Path, n_jobs: int) -> SuiteOptions:
    return SuiteOptions(Settings(**TINY), (1, 2, 3, 4, 5), out, n_jobs, 'embedded',
                        StatsSettings(), progress=False)


@pytest.fixture(scope='module')
def suite(tmp_path_factory):
    out = tmp_path_factory.mktemp('suite')
    result = run_suite(_options(out, 2), on_message=lambda text: None)
    return out, result


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline='') as handle:
        return list(csv.DictReader(handle))


def test_every_file_and_figure_is_written(suite):
    out, result = suite
    assert result.computed > 0 and result.kept == 0
    for number, names in FIGURES.items():
        folder = out / f'exp{number}'
        for name in names:
            data = (folder / f'{name}.png').read_bytes()
            assert data.startswith(b'\x89PNG') and len(data) > 5000, name
        assert (folder / 'runs.csv').is_file() and (folder / 'relevance.csv').is_file()
    report = (out / 'report.md').read_text()
    for number, names in FIGURES.items():
        assert f'## Experiment {number}' in report
        for name in names:
            assert f'(exp{number}/{name}.png)' in report
    assert 'holds' in report and 'runs 1-' in report
    manifest = json.loads((out / 'manifest.json').read_text())
    assert manifest['settings']['trials'] == 2 and manifest['experiments'] == [1, 2, 3, 4, 5]
    assert manifest['seeds']['experiment_seed'] == 7
    assert manifest['robot_steps_computed'] == result.robot_steps > 0
    assert {'numpy', 'scipy', 'matplotlib', 'pybullet'} <= set(manifest['versions'])
    assert 'commit' in manifest['git'] and manifest['wall_seconds'] > 0


def test_runs_csv_has_the_issue_columns_and_sane_values(suite):
    out, _ = suite
    expected_conditions = {
        1: ['no_advice', 'preference_advice', 'advice_exchange'],
        2: ['no_advice', 'preference_advice'],
        3: ['no_advice', 'preference_advice'],
        4: ['no_advice', 'preference_advice'],
        5: ['peers_expert_1', 'peers_expert_2', 'peers_expert_3', 'peers_only', 'no_advice'],
    }
    for number, conditions in expected_conditions.items():
        path = out / f'exp{number}' / 'runs.csv'
        header = path.read_text().splitlines()[0]
        assert header == ('condition,trial,run,iterations,effort,avg_reward,advice_requested,'
                          'advice_accepted')
        rows = _rows(path)
        assert [r['condition'] for r in rows[::6]] == conditions  # 2 trials x 3 runs each
        keys = [(r['condition'], r['trial'], r['run']) for r in rows]
        assert len(keys) == len(set(keys)) == len(conditions) * 2 * 3
        for r in rows:
            assert 1 <= int(r['iterations']) <= CAP
            robots = 1 if number in (3, 4) else 4
            assert 0 < int(r['effort']) <= robots * int(r['iterations'])
            assert float(r['avg_reward']) > 0
            if r['condition'] in NO_ADVICE:
                assert r['advice_requested'] == '' and r['advice_accepted'] == ''
            else:
                requested, accepted = float(r['advice_requested']), float(r['advice_accepted'])
                assert 0.0 <= accepted <= requested <= 1.0
        assert any(float(r['advice_requested'] or 0) > 0 for r in rows)


def test_relevance_csv_names_every_adviser_of_preference_advice(suite):
    out, _ = suite
    rows = _rows(out / 'exp3' / 'relevance.csv')
    assert {r['adviser'] for r in rows} == {'expert_S-NR_1', 'expert_S-NR_2', 'expert_S-NR_3'}
    assert {r['advisee'] for r in rows} == {'robot_0'}
    assert len(rows) == 3 * 2 * 3
    rows4 = _rows(out / 'exp4' / 'relevance.csv')
    assert {r['adviser'] for r in rows4} == {f'expert_{t}_3' for t in ('S-NR', 'F-NR', 'S-R',
                                                                       'F-R')}
    rows1 = _rows(out / 'exp1' / 'relevance.csv')
    assert {r['condition'] for r in rows1} == {'preference_advice'}  # not no advice, not AE
    assert len(rows1) == 4 * 3 * 2 * 3
    rows5 = _rows(out / 'exp5' / 'relevance.csv')
    pe = [r for r in rows5 if r['condition'] == 'peers_expert_2' and r['advisee'] == 'robot_1']
    assert {r['adviser'] for r in pe} == {'robot_0', 'robot_2', 'robot_3', 'expert_S-NR_2'}
    for r in rows + rows1 + rows4 + rows5:
        assert -1.0 <= float(r['relevance']) <= 1.0


def test_same_seed_same_results_whatever_the_number_of_workers(suite, tmp_path):
    out, _ = suite
    run_suite(_options(tmp_path, 1), on_message=lambda text: None)
    for number in FIGURES:
        for name in ('runs.csv', 'relevance.csv'):
            assert (tmp_path / f'exp{number}' / name).read_bytes() == \
                (out / f'exp{number}' / name).read_bytes(), (number, name)


def test_a_rerun_keeps_every_completed_trial(suite):
    out, _ = suite
    again = run_suite(_options(out, 2), on_message=lambda text: None)
    assert again.computed == 0 and again.robot_steps == 0 and again.kept > 0


def test_one_trial_rerun_alone_reproduces_its_rows(suite, tmp_path):
    out, _ = suite
    the_plan = plan(_options(out, 1))
    job = the_plan.trial_jobs[(5, 'peers_expert_2', 1)]  # with a cached expert
    alone = jobs.TrialJob(**{**{f: getattr(job, f) for f in job.__slots__},
                             'path': str(tmp_path / 'alone.json')})
    jobs.run_trial_job(alone)
    records = results.records_from_trial(results.read_json(tmp_path / 'alone.json'))
    rows = [tuple(results.format_value(v) for v in row)
            for row in results.runs_rows('peers_expert_2', 1, records)]
    expected = [tuple(r.values()) for r in _rows(out / 'exp5' / 'runs.csv')
                if r['condition'] == 'peers_expert_2' and r['trial'] == '1']
    assert rows == expected


CRASH_SCRIPT = textwrap.dedent("""
    import os, sys
    from pathlib import Path
    from preference_advice_ros.experiments import backends, cli
    from preference_advice_ros.experiments.settings import Settings, StatsSettings, load_settings
    from preference_advice_ros.experiments.suite import SuiteOptions

    out, crash_after = Path(sys.argv[1]), int(sys.argv[2])
    started = [0]

    def crashing(spec):
        team, world = backends.embedded_backend(spec)
        started[0] += 1
        if 0 <= crash_after < started[0]:
            step, calls = world.step, [0]

            def dying_step(actions):
                calls[0] += 1
                if calls[0] == 40:
                    os._exit(9)  # as abrupt as kill -9, in the middle of a trial
                return step(actions)

            world.step = dying_step
        return team, world

    backends.register_backend('crashing', crashing)
    options = SuiteOptions(Settings(**SETTINGS), (1, 2, 3, 4, 5), out, 1, 'crashing',
                           StatsSettings())
    sys.exit(cli.run_command(options))
""").replace('SETTINGS', repr(TINY))


def _trial_files(out: Path) -> dict[Path, tuple[int, bytes]]:
    return {p: (p.stat().st_mtime_ns, p.read_bytes()) for p in out.glob('exp*/trials/*/*.json')}


def test_a_crashed_run_resumes_without_duplicate_or_missing_rows(suite, tmp_path):
    out, _ = suite
    script = tmp_path / 'crash.py'
    script.write_text(CRASH_SCRIPT)
    target = tmp_path / 'out'
    crashed = subprocess.run([sys.executable, str(script), str(target), '5'], cwd=REPO,
                             capture_output=True, text=True, timeout=300)
    assert crashed.returncode == 9, crashed.stderr
    kept = _trial_files(target)
    assert len(kept) == 5
    assert not (target / 'exp1' / 'runs.csv').exists()
    resumed = subprocess.run([sys.executable, str(script), str(target), '-1'], cwd=REPO,
                             capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    assert 'already complete' in resumed.stderr
    after = _trial_files(target)
    for path, stamp in kept.items():
        assert after[path] == stamp  # completed trials are not recomputed
    for number in FIGURES:
        assert (target / f'exp{number}' / 'runs.csv').read_bytes() == \
            (out / f'exp{number}' / 'runs.csv').read_bytes()


def _sigint_as_in_a_terminal() -> None:
    # A job started in the background by a non-interactive shell (CI, nohup) inherits
    # SIGINT ignored, and Python then never raises KeyboardInterrupt; a terminal's Ctrl-C
    # reaches a process whose SIGINT is at its default.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_ctrl_c_stops_cleanly_keeps_completed_trials_and_exits_130(tmp_path, wait_until):
    out = tmp_path / 'quick'
    process = subprocess.Popen(
        # 45 trials of the quick preset: far more work than can finish between the first
        # completed trial and the signal, whatever the machine's speed.
        [sys.executable, '-m', 'preference_advice_ros.cli', 'experiments', '--quick', '--exp',
         '1', '--trials', '15', '--jobs', '2', '--out', str(out)],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True, preexec_fn=_sigint_as_in_a_terminal)
    try:
        wait_until(lambda: list(out.glob('exp1/trials/*/*.json')), 120, 'a completed trial')
        os.killpg(process.pid, signal.SIGINT)  # what Ctrl-C in a terminal does
        _, stderr = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait(timeout=10)
    assert process.returncode == 130, stderr
    assert 'Traceback' not in stderr
    assert 'interrupted' in stderr and 'Rerun the same command' in stderr
    files = list(out.glob('exp1/trials/*/*.json'))
    assert 1 <= len(files) < 45
    runs = load_settings(quick=True).runs_team
    for path in files:
        assert len(results.read_json(path)['runs']) == runs


def test_a_failing_trial_is_reported_by_name_with_exit_code_1(tmp_path, capsys):
    from preference_advice_ros.experiments import backends, cli

    def broken(spec):
        raise RuntimeError('no world node answers')

    backends.register_backend('broken-for-test', broken)
    options = SuiteOptions(Settings(**TINY), (1,), tmp_path, 1, 'broken-for-test',
                           StatsSettings())
    assert cli.run_command(options) == 1
    err = capsys.readouterr().err
    assert 'exp1 ' in err and 'trial 0 failed: RuntimeError: no world node answers' in err


def test_two_suites_never_write_one_folder_and_stale_temp_files_go(tmp_path):
    from preference_advice_ros.experiments import suite as suite_module

    stale = tmp_path / 'exp1' / 'trials' / 'no_advice' / '.trial_000.json.abc.tmp'
    stale.parent.mkdir(parents=True)
    stale.write_text('half a file from a killed writer')
    with suite_module._lock(tmp_path):
        assert not stale.exists()
        with pytest.raises(ValueError, match='in use by another'):
            run_suite(_options(tmp_path, 1), on_message=lambda text: None)
