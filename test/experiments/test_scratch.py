"""Scratch folders (expert checkpoints written to be read back) never outlive their run.

A SIGKILL ends a run without any clean-up. Its scratch is where the next run on the same
output folder finds it, and removes it, with the folder's lock held; scratch in the system's
temporary folder (a job on another host) is named after its process and removed once that
process is gone.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest
from output_lines import sigint_as_in_a_terminal

from preference_advice_ros.experiments import jobs

REPO = Path(__file__).resolve().parents[2]


def _scratch(tmp: Path, out: Path) -> list[Path]:
    """Every scratch folder of the suite's, wherever it is."""
    return sorted([*tmp.glob('padv-*'), *out.glob('.scratch/padv-*')])


def _start(out: Path, env: dict[str, str]) -> subprocess.Popen[str]:
    # Paper scale: an expert's first checkpoint (10 runs) comes seconds before its training
    # ends (100 runs), time enough to kill the run with a checkpoint in its scratch.
    return subprocess.Popen(
        [sys.executable, '-m', 'preference_advice_ros.cli', 'experiments', '--exp', '3',
         '--trials', '1', '--jobs', '2', '--out', str(out)],
        cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
        start_new_session=True, preexec_fn=sigint_as_in_a_terminal)


def _kill(process: subprocess.Popen[str], sig: int) -> None:
    with contextlib.suppress(ProcessLookupError):
        os.killpg(process.pid, sig)


@pytest.mark.slow
def test_a_sigkilled_runs_scratch_is_removed_by_the_next_run(tmp_path, wait_until):
    tmp, out = tmp_path / 'tmp', tmp_path / 'out'
    tmp.mkdir()
    env = {**os.environ, 'TMPDIR': str(tmp)}
    first = _start(out, env)
    try:
        left = wait_until(lambda: [p for p in _scratch(tmp, out) if list(p.glob('*.ckpt'))],
                          240, 'an expert checkpoint in a scratch folder')
        _kill(first, signal.SIGKILL)  # the whole group: the command and its workers
        first.wait(30)
    finally:
        _kill(first, signal.SIGKILL)
        first.wait(30)
    assert all(path.exists() for path in left)  # nothing could clean up after a SIGKILL

    second = _start(out, env)
    try:
        wait_until(lambda: not any(path.exists() for path in left), 120,
                   "the killed run's scratch to be removed by the next run")
        _kill(second, signal.SIGINT)
        _, stderr = second.communicate(timeout=120)
    finally:
        _kill(second, signal.SIGKILL)
        second.wait(30)
    assert second.returncode == 130, stderr
    assert _scratch(tmp, out) == []  # nor does the interrupted run's own outlive it


def test_scratch_in_the_temporary_folder_goes_once_its_process_is_gone(tmp_path, monkeypatch):
    monkeypatch.setenv('TMPDIR', str(tmp_path))
    monkeypatch.setattr('tempfile.tempdir', None)  # read TMPDIR again
    gone = subprocess.run([sys.executable, '-c', 'import os; print(os.getpid())'],
                          capture_output=True, text=True, check=True)
    dead = tmp_path / f'padv-expert-{int(gone.stdout)}-abc123'
    live = tmp_path / f'padv-expert-{os.getpid()}-def456'
    other = tmp_path / 'padv-expert-q1w2e3r4'  # no process named: not ours to judge
    for folder in (dead, live, other):
        folder.mkdir()
        (folder / 'runs_010.ckpt').write_bytes(b'x')
    job = SimpleNamespace(scratch=None)  # a job on a host without the output folder
    with jobs.scratch_folder(job, 'expert') as scratch:
        assert scratch.parent == tmp_path
        assert scratch.name.startswith(f'padv-expert-{os.getpid()}-')
        assert not dead.exists()
        assert live.exists() and other.exists()
    assert not scratch.exists()
