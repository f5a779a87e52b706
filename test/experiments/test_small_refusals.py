"""Small things the suite's command got wrong: exit codes, messages, file modes, the bar.

Each expectation is worked out from what a user sees: the exit code and the one line, the
folder left (or not) behind, a file's mode under a umask, the progress bar's run count.
"""

from __future__ import annotations

import dataclasses
import os
import stat
import subprocess
import sys
from pathlib import Path

import pins
import pytest

from preference_advice_ros.atomic import atomic_write_bytes
from preference_advice_ros.experiments import cli, suite
from preference_advice_ros.experiments.options import ResultsConflict
from preference_advice_ros.experiments.settings import Settings, StatsSettings
from preference_advice_ros.experiments.suite import SuiteOptions, plan, run_suite

REPO = Path(__file__).resolve().parents[2]


def test_an_out_longer_than_path_max_is_a_usage_error(tmp_path, capsys):
    out = tmp_path / '/'.join(['d' * 200] * 25)  # 5,000 characters: over PATH_MAX (4,096)
    assert cli.main(['--exp', '1', '--trials', '1', '--runs', '1', '--jobs', '1',
                     '--out', str(out)]) == 2
    err = capsys.readouterr().err
    assert 'File name too long' in err and 'characters' in err
    assert err.count('\n') == 1, err  # one line, not the 5,000 characters


def test_an_unreachable_scheduler_leaves_no_trace_in_out(tmp_path, capsys):
    out = tmp_path / 'never'
    assert cli.main(['--exp', '1', '--trials', '1', '--scheduler', 'tcp://127.0.0.1:9',
                     '--out', str(out)]) == 2
    assert 'cannot reach the Dask scheduler at tcp://127.0.0.1:9' in capsys.readouterr().err
    assert not out.exists()  # neither the folder nor its .lock


@pytest.mark.parametrize('umask, mode', [(0o022, 0o644), (0o002, 0o664), (0o077, 0o600)])
def test_result_files_get_the_mode_the_umask_gives(tmp_path, umask, mode):
    previous = os.umask(umask)
    try:
        atomic_write_bytes(tmp_path / 'runs.csv', b'condition\n')
    finally:
        os.umask(previous)
    assert stat.S_IMODE((tmp_path / 'runs.csv').stat().st_mode) == mode


def test_runs_replayed_after_a_worker_died_are_not_counted_again(tmp_path):
    the_plan = plan(SuiteOptions(Settings(**{**pins.TINY, 'trials': 1}), (1,), tmp_path))
    todo = sorted(the_plan.trial_jobs.values(), key=lambda j: j.ident)  # 3 trials x 3 runs
    progress = suite._Progress(todo, True, [])
    try:
        first = todo[0]
        for run in (0, 1):  # two runs, then its worker is killed
            progress.update(first.ident, run, 3, 10, 40)
        for job in todo:  # the scheduler reruns it from run 1; the others run once
            for run in range(3):
                progress.update(job.ident, run, 3, 10, 40)
        assert 'run 9/9,' in progress.bar.postfix
    finally:
        progress.close()


def test_a_changed_seed_is_named_before_the_seeds_derived_from_it(tmp_path):
    settings = Settings(**{**pins.TINY, 'trials': 1})
    options = SuiteOptions(settings, (3,), tmp_path, 1, 'embedded', StatsSettings())
    run_suite(options, on_message=lambda text: None)
    again = dataclasses.replace(options, settings=settings.replace(seed=8))
    with pytest.raises(ResultsConflict) as refused:
        run_suite(again, on_message=lambda text: None)
    text = str(refused.value)
    assert 'seed: 7 -> 8' in text
    listed = text.split('other arguments (', 1)[1].split('; ')
    assert listed[0] == 'seed: 7 -> 8', text  # the user's change first, then the experts'


def test_importing_the_physics_prints_no_pybullet_banner():
    done = subprocess.run([sys.executable, '-c', 'import preference_advice_ros.world.physics'],
                          cwd=REPO, capture_output=True, text=True, timeout=120, check=True)
    assert 'pybullet build time' not in done.stderr + done.stdout
    assert done.stderr == '' and done.stdout == ''
