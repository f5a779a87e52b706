"""CheckpointStore: numbered checkpoints, as the robot node and the experts keep them."""

from __future__ import annotations

import numpy as np
import pytest

from preference_advice_ros.core.agent import RobotAgent
from preference_advice_ros.core.checkpoint import CheckpointError, CheckpointStore


def _trained(seed: int, runs: int) -> RobotAgent:
    agent = RobotAgent('robot_0', 'S-NR', 10, 4, seed=seed)
    for run in range(runs):
        agent.begin_run()
        for state in (1, 2, 3, 2):
            agent.learn(state, 1.0 + run, False)
            agent.act(state, [])
        agent.learn(4, 5.0, True)
        agent.end_run()
    return agent


def test_keeps_the_newest_and_restores_what_was_saved(tmp_path):
    store = CheckpointStore(tmp_path / 'trial', 'robot_0.after_', digits=6, keep=2)
    saved = {}
    for runs in range(1, 5):
        agent = _trained(3, runs)
        store.save(agent, runs)
        saved[runs] = agent.learner.q.copy()
    assert [p.name for p in store.files()] == ['robot_0.after_000003.ckpt',
                                               'robot_0.after_000004.ckpt']
    fresh = RobotAgent('robot_0', 'S-NR', 10, 4, seed=3)
    assert store.restore(fresh, 3)
    assert np.array_equal(fresh.learner.q, saved[3]) and fresh.runs == 3
    with pytest.raises(CheckpointError, match='no such checkpoint'):
        store.restore(fresh, 1)  # rotated away


def test_nothing_to_restore_after_no_runs_and_clear(tmp_path):
    store = CheckpointStore(tmp_path, 'robot_1.after_', keep=2)
    agent = RobotAgent('robot_1', 'S-NR', 10, 4, seed=1)
    assert store.restore(agent, 0) is False  # a fresh learner is the state after 0 runs
    other = CheckpointStore(tmp_path, 'robot_2.after_', keep=2)
    store.save(_trained(1, 1), 1)
    other.save(_trained(2, 1), 1)
    store.clear()
    assert store.files() == [] and len(other.files()) == 1  # only its own files go
    with pytest.raises(ValueError, match='keep'):
        CheckpointStore(tmp_path, 'x_', keep=0)


def test_expert_snapshots_keep_every_file(tmp_path):
    from preference_advice_ros.experiments.jobs import snapshot_path, snapshot_store

    store = snapshot_store(tmp_path)
    for runs in (5, 10, 20):
        store.save(_trained(4, 1), runs)
    assert [p.name for p in store.files()] == ['runs_005.ckpt', 'runs_010.ckpt',
                                               'runs_020.ckpt']
    assert snapshot_path(tmp_path, 10) == store.path(10)


class _Recorder:
    """A learner whose save writes a few bytes and notes which files were there meanwhile."""

    def __init__(self, store: CheckpointStore) -> None:
        self.store = store
        self.during: list[list[str]] = []

    def save(self, path) -> None:  # noqa: ANN001
        self.during.append([p.name for p in self.store.files()])
        path.write_bytes(b'state')


def test_a_paper_run_of_200_runs_never_holds_more_than_two_files(tmp_path):
    store = CheckpointStore(tmp_path / 'trial', 'robot_0.after_', digits=6, keep=2)
    learner = _Recorder(store)
    for runs in range(1, 201):
        store.save(learner, runs)
        assert [store.count(p) for p in store.files()] == [max(1, runs - 1), runs][
            runs == 1:], runs
    # While run n's file is written, only run n - 1's is there (what a rollback needs).
    assert learner.during[0] == [] and learner.during[1] == ['robot_0.after_000001.ckpt']
    assert all(names == [f'robot_0.after_{n - 1:06d}.ckpt']
               for n, names in enumerate(learner.during[1:], start=2))


def test_a_save_after_a_rollback_drops_the_old_future(tmp_path):
    store = CheckpointStore(tmp_path, 'robot_0.after_', keep=2)
    learner = _Recorder(store)
    for runs in (1, 2, 3):
        store.save(learner, runs)
    store.save(learner, 3)  # rolled back to 2 runs (a teammate failed), run 3 done again
    assert [store.count(p) for p in store.files()] == [2, 3]
    store.save(learner, 2)  # back to 1 run: 1 went when 3 was written, 3 did not happen
    assert [store.count(p) for p in store.files()] == [2]


def test_clear_removes_killed_saves_and_the_emptied_folder(tmp_path):
    folder = tmp_path / 'trial'
    store = CheckpointStore(folder, 'robot_0.after_', keep=2)
    other = CheckpointStore(folder, 'robot_1.after_', keep=2)
    store.save(_Recorder(store), 1)
    other.save(_Recorder(other), 1)
    (folder / '.robot_0.after_000002.ckpt.x7q.tmp').write_bytes(b'half')  # killed mid-save
    (folder / '.robot_1.after_000002.ckpt.y8r.tmp').write_bytes(b'half')
    store.clear()
    assert sorted(p.name for p in folder.iterdir()) == ['.robot_1.after_000002.ckpt.y8r.tmp',
                                                       'robot_1.after_000001.ckpt']
    other.clear()
    assert not folder.exists()
    other.clear()  # nothing left: no error
