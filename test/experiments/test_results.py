"""Atomic writes, CSV cells, per-trial files and their fingerprints."""

from __future__ import annotations

import os

import pytest

from preference_advice_ros.experiments import results
from preference_advice_ros.experiments.loop import RunRecord


def test_atomic_write_replaces_and_leaves_no_temp_file(tmp_path):
    target = tmp_path / 'sub' / 'f.txt'
    results.atomic_write_text(target, 'one')
    results.atomic_write_text(target, 'two')
    assert target.read_text() == 'two'
    assert os.listdir(target.parent) == ['f.txt']


def test_a_failed_write_keeps_the_old_file(tmp_path, monkeypatch):
    target = tmp_path / 'f.txt'
    results.atomic_write_text(target, 'old')

    def boom(*args):
        raise OSError('disk full')

    monkeypatch.setattr(os, 'replace', boom)
    with pytest.raises(OSError, match='disk full'):
        results.atomic_write_text(target, 'new')
    assert target.read_text() == 'old'
    assert os.listdir(tmp_path) == ['f.txt']


def test_csv_cells_round_trip_floats_and_leave_none_empty():
    text = results.csv_text(('a', 'b', 'c'), [(0.1 + 0.2, None, 3)])
    assert text == 'a,b,c\n0.30000000000000004,,3\n'


def _records():
    return [RunRecord(4000, 9000, 1.25, 0.5, 0.125, (('robot_0', 'robot_1', 0.75),), 9000),
            RunRecord(1200, 3000, 1.5, 0.25, 0.0, (('robot_0', 'robot_1', 0.5),), 3000)]


def test_trial_files_round_trip_and_check_their_fingerprint(tmp_path):
    path = results.trial_path(tmp_path, 1, 'preference_advice', 3)
    assert path.name == 'trial_003.json'
    fingerprint = {'runs': 2, 'seed': 7}
    results.write_trial(path, fingerprint, _records(), 1.0, 'embedded')
    data = results.read_trial(path, fingerprint)
    assert data is not None
    assert results.records_from_trial(data) == _records()
    assert results.read_trial(path, {'runs': 2, 'seed': 8}) is None  # other arguments
    path.write_text('{"format": 1, "trunc')  # a torn file counts as missing
    assert results.read_trial(path, fingerprint) is None
    assert results.read_trial(tmp_path / 'missing.json', fingerprint) is None


def test_rows_number_runs_from_one():
    rows = results.runs_rows('c', 0, _records())
    assert rows[0] == ('c', 0, 1, 4000, 9000, 1.25, 0.5, 0.125)
    assert results.relevance_rows('c', 0, _records())[1] == ('c', 0, 2, 'robot_0', 'robot_1',
                                                              0.5)
