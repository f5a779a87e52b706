"""Results are never silently replaced nor trusted blindly; a bad --out or a full disk ends in
one line. Tiny suites of experiment 3 (expert trainings and trials) in this process."""

from __future__ import annotations

import dataclasses
import errno
import json
import shutil
from pathlib import Path

import numpy as np
import pins
import pytest

from preference_advice_ros.experiments import cli, jobs, results
from preference_advice_ros.experiments.options import ResultsConflict
from preference_advice_ros.experiments.settings import Settings, StatsSettings
from preference_advice_ros.experiments.suite import SuiteOptions, run_suite

EXPERIMENTS = (3,)


def _options(out: Path, **changes: object) -> SuiteOptions:
    return SuiteOptions(Settings(**{**pins.TINY, **changes}), EXPERIMENTS, out, 1, 'embedded',
                        StatsSettings(), progress=False)


@pytest.fixture(scope='module')
def base(tmp_path_factory):
    out = tmp_path_factory.mktemp('base')
    run_suite(_options(out), on_message=lambda text: None)
    return out


@pytest.fixture
def folder(base, tmp_path):
    out = tmp_path / 'out'
    shutil.copytree(base, out)
    return out


def _trial(out: Path) -> Path:
    return sorted(out.glob('exp3/trials/*/*.json'))[0]


def test_a_rerun_with_another_seed_is_refused_naming_it_unless_overwrite(folder, capsys):
    before = {p: p.read_bytes() for p in folder.glob('exp3/trials/*/*.json')}
    assert cli.run_command(_options(folder, seed=8)) == 2
    err = capsys.readouterr().err
    assert 'other arguments' in err and 'seed: 7 -> 8' in err and '--overwrite' in err
    assert 'Traceback' not in err and len(err.strip().splitlines()) == 1
    assert {p: p.read_bytes() for p in before} == before  # nothing replaced
    with pytest.raises(ResultsConflict, match='max_iterations: 150 -> 140'):
        run_suite(_options(folder, max_iterations=140), on_message=lambda text: None)
    messages: list[str] = []
    again = run_suite(dataclasses.replace(_options(folder, seed=8), overwrite=True),
                      on_message=messages.append)
    experts = len(list(folder.glob('experts/*/*/meta.json')))
    assert experts >= 1 and again.computed == len(before) + experts and again.kept == 0
    assert any('--overwrite: replacing' in m for m in messages)


def test_an_edited_trial_file_is_recomputed_saying_so(folder, base):
    path = _trial(folder)
    data = json.loads(path.read_text())
    data['runs'][0][0] = 100  # still valid JSON, still under the cap: only the checksum knows
    path.write_text(json.dumps(data))
    messages: list[str] = []
    again = run_suite(dataclasses.replace(_options(folder), outputs=True),
                      on_message=messages.append)
    assert again.computed == 1
    assert [m for m in messages if 'checksum mismatch' in m and 'recomputing' in m] == \
        [f'{path}: checksum mismatch (corrupt or edited); recomputing it']
    assert (folder / 'exp3' / 'runs.csv').read_bytes() == (base / 'exp3' / 'runs.csv').read_bytes()


def test_a_trial_over_the_cap_is_not_trusted_even_with_a_valid_checksum(folder):
    path = _trial(folder)
    data = json.loads(path.read_text())
    data['runs'][0][0] = 5000
    results.write_checked_json(path, {k: v for k, v in data.items() if k != 'sha256'})
    kept = results.check_trial(path, data['fingerprint'])
    assert kept.state == 'corrupt' and 'outside 0..150' in kept.reason


def test_a_corrupt_expert_checkpoint_is_retrained_saying_so(folder, base):
    checkpoint = sorted(folder.glob('experts/*/*/runs_002.ckpt'))[0]
    original = checkpoint.read_bytes()
    damaged = bytearray(original)
    damaged[len(damaged) // 2] ^= 0xFF
    checkpoint.write_bytes(bytes(damaged))
    messages: list[str] = []
    again = run_suite(_options(folder), on_message=messages.append)
    retrained = [m for m in messages if 'retraining it' in m]
    assert len(retrained) == 1 and 'checksum mismatch' in retrained[0]
    assert again.computed == 1  # the expert; its trials match and are kept
    assert checkpoint.read_bytes() == original
    assert (folder / 'exp3' / 'runs.csv').read_bytes() == (base / 'exp3' / 'runs.csv').read_bytes()


@pytest.mark.parametrize('where', ['a file', 'under a file'])
def test_a_bad_out_is_one_line_and_exit_2(tmp_path, capsys, where):
    file = tmp_path / 'taken'
    file.write_text('not a folder')
    out = file if where == 'a file' else file / 'results'
    assert cli.main(['--quick', '--exp', '1', '--out', str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and 'Traceback' not in err
    assert err.startswith('preference-advice experiments: --out ') and 'is a file' in err
    assert file.read_text() == 'not a folder'


def test_a_full_disk_is_one_line_exit_1_and_nothing_half_written(folder, capsys, monkeypatch):
    real = results.atomic_write_bytes

    def full(path, data):
        if str(path).endswith('.png'):
            raise OSError(errno.ENOSPC, 'No space left on device', str(path))
        real(path, data)

    from preference_advice_ros.experiments import figures

    monkeypatch.setattr(figures.results, 'atomic_write_bytes', full)
    (folder / 'report.md').unlink()
    assert cli.run_command(_options(folder)) == 1
    err = capsys.readouterr().err.strip()
    assert 'Traceback' not in err
    err = err.splitlines()[-1]  # after '6 job(s) already complete ...'
    assert err.startswith('preference-advice experiments: the disk is full writing ')
    assert 'the disk is full writing' in err and 'rerun the same command' in err
    assert not list(folder.rglob('.*.tmp'))
    assert not (folder / 'report.md').exists()


def test_expert_status_names_a_training_made_with_other_arguments(folder):
    options = _options(folder, seed=8)
    from preference_advice_ros.experiments.suite import plan

    job = next(iter(plan(options).expert_jobs.values()))
    assert jobs.expert_status(job).state == 'other'


def test_the_eta_weighs_the_runs_to_do_by_the_robot_steps_of_finished_ones(base):
    from preference_advice_ros.experiments import suite

    the_plan = suite.plan(_options(base))
    trials = sorted((j for j in the_plan.trial_jobs.values()
                     if j.condition.name == 'no_advice'), key=lambda j: j.ident)
    first, second = trials[0], trials[1]
    progress = suite._Progress([first, second], enabled=False)
    cap = pins.TINY['max_iterations']
    assert progress.remaining() == 2 * first.runs * cap  # nothing known: every run at the cap
    for run, steps in enumerate((120, 40, 10)):
        progress.update(first.ident, run, 3, steps, steps)
    assert progress.remaining() == 120 + 40 + 10  # the other trial of the same condition
    progress.update(second.ident, 0, 3, 130, 130)
    assert progress.remaining() == (40 + 10)  # its run 1 and 2 as the first trial's


def test_the_eta_over_a_whole_plan_equals_the_sum_over_every_run_still_to_do(base):
    from preference_advice_ros.experiments import suite

    the_plan = suite.plan(_options(base))
    todo = [*the_plan.expert_jobs.values(), *the_plan.trial_jobs.values()]
    progress = suite._Progress(todo, enabled=False)
    rng = np.random.default_rng(3)
    for _ in range(60):  # runs finish out of order across jobs, some reported twice
        job = todo[int(rng.integers(len(todo)))]
        run = min(progress.next_run[job.ident] + int(rng.integers(0, 2)), job.runs - 1)
        steps = int(rng.integers(1, 500))
        progress.update(job.ident, run, job.runs, steps, steps)
        brute = sum(progress._expected(j, r) for j in todo
                    for r in range(progress.next_run[j.ident], j.runs))
        assert progress.remaining() == pytest.approx(brute)


@pytest.fixture
def read_only(tmp_path, monkeypatch):
    """A folder on a read-only filesystem: a real read-only tmpfs where this user may mount
    (root in a container), else the same errors injected where the suite meets them
    (PREFERENCE_ADVICE_TEST_NO_MOUNT=1 forces the injected errors)."""
    import os
    import subprocess

    where = tmp_path / 'ro'
    where.mkdir()
    (where / 'results').mkdir()
    mounted = os.environ.get('PREFERENCE_ADVICE_TEST_NO_MOUNT') is None and shutil.which(
        'mount') is not None and subprocess.run(
        ['mount', '-t', 'tmpfs', '-o', 'size=1m', 'none', str(where)],
        capture_output=True).returncode == 0
    if mounted:
        (where / 'results').mkdir()
        subprocess.run(['mount', '-o', 'remount,ro', str(where)], check=True)
    else:
        real_access, real_mkdir = os.access, Path.mkdir

        def access(path, mode, *args, **kwargs):
            if str(path).startswith(str(where)) and mode & os.W_OK:
                return False
            return real_access(path, mode, *args, **kwargs)

        def mkdir(self, *args, **kwargs):
            if str(self).startswith(str(where)) and not self.exists():
                raise OSError(errno.EROFS, 'Read-only file system', str(self))
            return real_mkdir(self, *args, **kwargs)

        monkeypatch.setattr(os, 'access', access)
        monkeypatch.setattr(Path, 'mkdir', mkdir)
    yield where
    if mounted:
        subprocess.run(['umount', str(where)], check=True)


@pytest.mark.parametrize('out', ['results', 'new/results'])
def test_a_read_only_out_is_one_line_and_exit_2_and_nothing_written(read_only, capsys, out):
    before = sorted(read_only.rglob('*'))
    assert cli.main(['--quick', '--exp', '1', '--out', str(read_only / out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and 'Traceback' not in err
    assert err.startswith(f'preference-advice experiments: --out {read_only / out} ')
    assert ('is not writable' in err if out == 'results'
            else 'cannot be created: Read-only file system' in err)
    assert sorted(read_only.rglob('*')) == before
