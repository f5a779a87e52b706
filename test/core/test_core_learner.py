"""TabularLearner: eqs 4 and 5, alpha, GLIE probabilities, storage, save/load, bad input."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest

from preference_advice_ros.core import preference as pf
from preference_advice_ros.core.checkpoint import CheckpointError
from preference_advice_ros.core.learner import TabularLearner, learner_from_arrays
from preference_advice_ros.core.params import LearnerParams


def test_full_size_table_fits_in_16_mb() -> None:
    learner = TabularLearner(625_000, 4)
    assert learner.q.dtype == np.float32 and learner.q.shape == (625_000, 4)
    assert learner.visits.dtype == np.uint32 and learner.visits.shape == (625_000,)
    assert learner.q.nbytes + learner.visits.nbytes <= 16 * 2**20


def test_q_learning_update_eq_4() -> None:
    learner = TabularLearner(3, 2, LearnerParams(gamma=0.3, sigma=0.9))
    learner.q[1] = [2.0, 5.0]
    learner.count_visit(0)
    learner.count_visit(0)
    alpha = 1.0 / (1.0 + 2) ** 0.9
    assert learner.alpha(0) == pytest.approx(alpha)
    new = learner.update(0, 1, 1.0, 1, False)
    assert new == pytest.approx(alpha * (1.0 + 0.3 * 5.0), rel=1e-6)
    assert learner.q[0, 1] == np.float32(new)
    # Terminal: no bootstrap.
    learner.update(2, 0, 4.0, None, True)
    assert learner.q[2, 0] == pytest.approx(4.0 * (1.0 / (1.0 + 0) ** 0.9))


def test_sarsa_update_eq_5_uses_the_next_action() -> None:
    learner = TabularLearner(2, 2, LearnerParams(method='sarsa', gamma=0.5, sigma=1.0))
    learner.q[1] = [2.0, 8.0]
    learner.update(0, 0, 1.0, 1, False, a_next=0)
    assert learner.q[0, 0] == pytest.approx(1.0 * (1.0 + 0.5 * 2.0))
    with pytest.raises(ValueError, match='a_next'):
        learner.update(0, 0, 1.0, 1, False)


def test_probabilities_and_advice_match_the_equations() -> None:
    learner = learner_from_arrays([[1.0, 3.0, 2.0, 0.0], [0.0] * 4], [7, 0])
    p = learner.probabilities(0)
    assert p == pytest.approx(pf.boltzmann([1.0, 3.0, 2.0, 0.0], 7, 0.02).tolist())
    advice = learner.advice(0)
    assert advice.preferences == pytest.approx(pf.preference_levels(p).tolist())
    assert advice.confidence == pytest.approx(pf.confidence(p))
    assert advice.known and advice.q_sum == pytest.approx(6.0)
    assert advice.probabilities == pytest.approx(p)
    unknown = learner.advice(1)
    assert not unknown.known and unknown.confidence == 0.0
    assert unknown.preferences == (0.0,) * 4


def test_count_visit_saturates() -> None:
    learner = TabularLearner(2, 2)
    learner.visits[0] = 2**32 - 2
    assert learner.count_visit(0) == 2**32 - 1
    assert learner.count_visit(0) == 2**32 - 1
    assert learner.count_visit(1) == 1


def test_sample_action_follows_probabilities() -> None:
    learner = learner_from_arrays([[0.0, 10.0]], [1000], LearnerParams(p_min=0.0))
    learner.rng = np.random.default_rng(3)
    draws = [learner.sample_action(0) for _ in range(200)]
    assert draws.count(1) > 190
    with pytest.raises(RuntimeError, match='generator'):
        TabularLearner(2, 2).sample_action(0)


@pytest.mark.parametrize('call, message', [
    (lambda lr: lr.update(5, 0, 1.0, 0, False), 'state'),
    (lambda lr: lr.update(-1, 0, 1.0, 0, False), 'state'),
    (lambda lr: lr.update(0, 4, 1.0, 0, False), 'action'),
    (lambda lr: lr.update(0, 0, math.nan, 0, False), 'reward'),
    (lambda lr: lr.update(0, 0, math.inf, 0, False), 'reward'),
    (lambda lr: lr.update(0, 0, 1.0, 9, False), 's_next'),
    (lambda lr: lr.update(0, 0, 1.0, None, False), 's_next'),
    (lambda lr: lr.probabilities(5), 'state'),
    (lambda lr: lr.advice(-2), 'state'),
    (lambda lr: lr.count_visit(5), 'state'),
])
def test_bad_input(call, message: str) -> None:  # type: ignore[no-untyped-def]
    learner = TabularLearner(5, 4)
    before = learner.q.copy()
    with pytest.raises(ValueError, match=message):
        call(learner)
    assert np.array_equal(learner.q, before)


@pytest.mark.parametrize('kwargs, message', [
    ({'n_states': 0, 'n_actions': 4}, 'n_states'),
    ({'n_states': 3, 'n_actions': 1}, 'n_actions'),
    ({'n_states': 2.5, 'n_actions': 4}, 'n_states'),
    ({'n_states': 3, 'n_actions': 40, 'params': LearnerParams(p_min=0.05)}, 'p_min'),
])
def test_bad_construction(kwargs: dict, message: str) -> None:  # type: ignore[type-arg]
    with pytest.raises(ValueError, match=message):
        TabularLearner(**kwargs)


def test_learner_from_arrays_rejects_bad_tables() -> None:
    with pytest.raises(ValueError, match='negative'):
        learner_from_arrays([[0.0, 0.0]], [-1])
    with pytest.raises(ValueError, match='NaN'):
        learner_from_arrays([[0.0, math.nan]], [1])
    with pytest.raises(ValueError, match='shape'):
        learner_from_arrays([[0.0, 0.0]], [1, 2])


# --- save / load -----------------------------------------------------------------------


def _trained(seed: int = 0) -> TabularLearner:
    rng = np.random.default_rng(seed)
    learner = TabularLearner(50, 4)
    for _ in range(500):
        s, s2 = int(rng.integers(50)), int(rng.integers(50))
        learner.count_visit(s)
        learner.update(s, int(rng.integers(4)), float(rng.random()), s2, False)
    return learner


def test_save_load_round_trip(tmp_path: Path) -> None:
    learner = _trained()
    path = tmp_path / 'robot.table'
    learner.save(path)
    other = TabularLearner(50, 4)
    q_view = other.q
    other.load(path)
    assert np.array_equal(other.q, learner.q) and np.array_equal(other.visits, learner.visits)
    assert other.q is q_view  # loaded in place: the hot-path buffers are unchanged
    assert other.probabilities(3) == learner.probabilities(3)
    assert [p.name for p in tmp_path.iterdir()] == ['robot.table']  # no temp file left


def test_save_is_atomic_on_failure(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    learner = _trained()
    path = tmp_path / 'robot.table'
    learner.save(path)
    before = path.read_bytes()
    learner.update(0, 0, 100.0, None, True)

    def crash(*args: object) -> None:
        raise OSError('disk on fire')

    monkeypatch.setattr(os, 'fsync', crash)
    with pytest.raises(OSError, match='disk on fire'):
        learner.save(path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ['robot.table']


def test_load_rejects_corrupt_and_mismatched_files(tmp_path: Path) -> None:
    learner = _trained()
    path = tmp_path / 'robot.table'
    learner.save(path)
    blob = bytearray(path.read_bytes())
    victim = TabularLearner(50, 4)
    victim.q[0, 0] = 7.0
    cases = {}
    flipped = bytearray(blob)
    flipped[len(blob) // 2] ^= 0xFF
    cases['flipped'] = (bytes(flipped), 'checksum')
    cases['truncated'] = (bytes(blob[:-100]), 'checksum')
    cases['garbage'] = (b'hello world', 'not a checkpoint')
    cases['empty'] = (b'', 'not a checkpoint')
    for name, (data, message) in cases.items():
        bad = tmp_path / f'{name}.table'
        bad.write_bytes(data)
        with pytest.raises(CheckpointError, match=message):
            victim.load(bad)
    with pytest.raises(CheckpointError, match='no such'):
        victim.load(tmp_path / 'missing.table')
    with pytest.raises(CheckpointError, match='shape'):
        TabularLearner(51, 4).load(path)
    with pytest.raises(CheckpointError, match='shape'):
        TabularLearner(50, 3).load(path)
    assert victim.q[0, 0] == 7.0 and victim.visits.sum() == 0  # untouched


def test_load_rejects_wrong_dtype_and_nonfinite(tmp_path: Path) -> None:
    from preference_advice_ros.core.checkpoint import write_checkpoint

    path = tmp_path / 'x.table'
    write_checkpoint(path, 'tabular_learner', {}, {
        'q': np.zeros((5, 4), np.float64), 'visits': np.zeros(5, np.uint32)})
    with pytest.raises(CheckpointError, match='dtype'):
        TabularLearner(5, 4).load(path)
    q = np.zeros((5, 4), np.float32)
    q[1, 1] = np.nan
    write_checkpoint(path, 'tabular_learner', {}, {'q': q, 'visits': np.zeros(5, np.uint32)})
    with pytest.raises(CheckpointError, match='NaN'):
        TabularLearner(5, 4).load(path)
    write_checkpoint(path, 'robot_agent', {}, {})
    with pytest.raises(CheckpointError, match='robot_agent'):
        TabularLearner(5, 4).load(path)


def test_determinism_same_inputs_same_table() -> None:
    a, b = _trained(7), _trained(7)
    assert a.q.tobytes() == b.q.tobytes()
    assert a.visits.tobytes() == b.visits.tobytes()
    assert _trained(8).q.tobytes() != a.q.tobytes()


def test_alpha_per_state_action_counts_updates_of_the_pair(tmp_path: Path) -> None:
    params = LearnerParams(gamma=0.0, sigma=1.0, alpha_visits='state_action')
    learner = TabularLearner(2, 2, params)
    for _ in range(5):  # many visits of the state do not slow a first update of action 1
        learner.count_visit(0)
    assert learner.alpha(0, 1) == pytest.approx(0.5)
    assert learner.update(0, 1, 4.0, 1, False) == pytest.approx(2.0)  # alpha = 1/(1+1)
    assert learner.update(0, 1, 4.0, 1, False) == pytest.approx(2.0 + (4.0 - 2.0) / 3)
    assert learner.update(0, 0, 4.0, 1, False) == pytest.approx(2.0)  # its own first update
    assert learner.sa_visits.tolist() == [[1, 2], [0, 0]]
    # Per-state alpha (the paper's) with the same history: v_t(0) = 5 for every action.
    plain = TabularLearner(2, 2, LearnerParams(gamma=0.0, sigma=1.0))
    for _ in range(5):
        plain.count_visit(0)
    assert plain.update(0, 1, 4.0, 1, False) == pytest.approx(4.0 / 6)
    # The counts are part of a checkpoint, and a table without them is refused.
    path = tmp_path / 'sa.ckpt'
    learner.save(path)
    other = TabularLearner(2, 2, params)
    other.load(path)
    assert other.sa_visits.tolist() == [[1, 2], [0, 0]]
    plain.save(tmp_path / 'plain.ckpt')
    with pytest.raises(CheckpointError, match='sa_visits'):
        other.load(tmp_path / 'plain.ckpt')
    learner.reset()
    assert not learner.sa_visits.any()
