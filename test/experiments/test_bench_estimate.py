"""`bench experiments` takes the suite's robot-steps from a committed paper-scale manifest."""

from __future__ import annotations

import json

from preference_advice_ros.experiments import bench
from preference_advice_ros.experiments.settings import load_settings


def _manifest(folder, name, **fields):
    paper = load_settings()
    data = {'settings': json.loads(json.dumps(paper.as_dict())), 'experiments': [1, 2, 3, 4, 5],
            **fields}
    folder.mkdir(parents=True, exist_ok=True)
    (folder / name).write_text(json.dumps(data))
    return folder / name


def test_a_resumed_suite_counts_by_its_all_jobs_totals(tmp_path):
    path = _manifest(tmp_path / 'paper', 'manifest.json', jobs_computed=10, jobs_kept=215,
                     robot_steps_computed=5, all_jobs={'jobs': 225, 'robot_steps': 81_000_000})
    assert bench.committed_suite_robot_steps(load_settings(), tmp_path) == (81_000_000.0, path)


def test_a_partial_or_kept_suite_does_not_count(tmp_path):
    # all_jobs over fewer jobs than the run has (an older manifest), and trials kept
    _manifest(tmp_path / 'a', 'manifest.json', jobs_computed=10, jobs_kept=215,
              robot_steps_computed=5, all_jobs={'jobs': 100, 'robot_steps': 9})
    assert bench.committed_suite_robot_steps(load_settings(), tmp_path) is None
    path = _manifest(tmp_path / 'b', 'manifest.json', jobs_computed=225, jobs_kept=0,
                     robot_steps_computed=84_000_000)
    assert bench.committed_suite_robot_steps(load_settings(), tmp_path) == (84_000_000.0, path)
