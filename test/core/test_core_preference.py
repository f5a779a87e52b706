"""The paper's equations (preference.py): values, properties (hypothesis), bad input, and the
agreement of the hot-path functions with the reference ones."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from preference_advice_ros.core import preference as pf

N_ACTIONS = st.integers(min_value=2, max_value=8)
Q_VALUE = st.floats(min_value=-100.0, max_value=100.0, allow_nan=False)
VISITS = st.integers(min_value=1, max_value=10**6)


@st.composite
def q_rows(draw: st.DrawFn, n: int | None = None) -> list[float]:
    size = n if n is not None else draw(N_ACTIONS)
    return draw(st.lists(Q_VALUE, min_size=size, max_size=size))


@st.composite
def distributions(draw: st.DrawFn, n: int | None = None) -> np.ndarray:
    size = n if n is not None else draw(N_ACTIONS)
    weights = np.array(draw(st.lists(st.floats(0.0, 1.0), min_size=size, max_size=size)))
    if weights.sum() == 0.0:
        weights[draw(st.integers(0, size - 1))] = 1.0
    return weights / weights.sum()


# --- eqs 6 and 16 ----------------------------------------------------------------------


def test_boltzmann_uniform_when_unvisited_or_equal() -> None:
    assert pf.boltzmann([1.0, 5.0, 2.0, 0.0], 1, 0.02).tolist() == [0.25] * 4
    assert pf.boltzmann([1.0, 5.0, 2.0, 0.0], 0, 0.02).tolist() == [0.25] * 4
    assert pf.boltzmann([3.0, 3.0, 3.0], 50, 0.02) == pytest.approx([1 / 3] * 3)


def test_boltzmann_matches_eq_16_by_hand() -> None:
    q = np.array([1.0, 2.0, 4.0, 0.0])
    v = 10
    tau = math.log(v) / 4.0
    expected = np.exp(tau * q) / np.exp(tau * q).sum()
    assert pf.boltzmann(q, v, 0.0) == pytest.approx(expected)
    assert pf.boltzmann(q, v, 0.0, 'mix') == pytest.approx(expected)
    mixed = pf.boltzmann(q, v, 0.02, 'mix')
    assert mixed == pytest.approx((1 - 4 * 0.02) * expected + 0.02)
    assert mixed.min() >= 0.02 - 1e-15


def test_boltzmann_modified_temperature_by_hand() -> None:
    # The reference code's tau: worst/best ratio = (1 - n p_min)/v + n p_min.
    q = np.array([1.0, 2.0, 4.0, 0.0])
    v = 10
    ratio = (1 - 4 * 0.02) / v + 4 * 0.02
    tau = -math.log(ratio) / 4.0
    expected = np.exp(tau * q) / np.exp(tau * q).sum()
    p = pf.boltzmann(q, v, 0.02)
    assert p == pytest.approx(expected)
    assert p[3] / p[2] == pytest.approx(ratio)
    assert p.min() >= 0.02
    # As v grows the ratio tends to n p_min: never greedy, never below the floor.
    far = pf.boltzmann(q, 10**9, 0.02)
    assert far[3] / far[2] == pytest.approx(4 * 0.02, rel=1e-6)
    assert far.min() >= 0.02


@given(q_rows(), VISITS)
def test_boltzmann_is_a_distribution_with_the_floor(q: list[float], v: int) -> None:
    for temperature in pf.TEMPERATURES:
        p = pf.boltzmann(q, v, 0.02, temperature)
        assert p.sum() == pytest.approx(1.0)
        assert p.min() >= 0.02 - 1e-12
        assert np.argmax(p) == np.argmax(q) or p[np.argmax(q)] == pytest.approx(p.max())


@pytest.mark.parametrize('temperature', ['modified', 'mix'])
def test_boltzmann_becomes_greedy_without_the_floor(temperature: str) -> None:
    q = [1.0, 1.5, 0.5, 1.2]
    greedy = [pf.boltzmann(q, v, 0.0, temperature)[1] for v in (2, 10, 1000, 10**6, 10**12)]
    assert greedy == sorted(greedy)
    assert greedy[-1] > 0.999  # p(a_max) -> 1 as v grows


# --- eqs 9, 17, 10, 11 and Lemma 3.5 ---------------------------------------------------


def test_preference_levels_by_hand() -> None:
    k = pf.preference_levels([0.7, 0.1, 0.1, 0.1])
    assert k == pytest.approx([0.45**2, -(0.15**2), -(0.15**2), -(0.15**2)])
    assert pf.preference_levels([0.25] * 4).tolist() == [0.0] * 4


@given(distributions())
def test_preference_levels_within_eq_9_bounds(p: np.ndarray) -> None:
    eps = 1.0 / p.size
    k = pf.preference_levels(p)
    assert k.min() >= -eps * eps - 1e-12
    assert k.max() <= (1 - eps) ** 2 + 1e-12
    # eq 11 of an unadvised K reconstructs p.
    assert pf.advised_probabilities(k) == pytest.approx(p, abs=1e-9)


def test_influence_by_hand_and_clamped() -> None:
    k_o = pf.preference_levels([0.4, 0.2, 0.2, 0.2])
    expected = (0.25 / 3 - 1) ** 2 + (-(0.05**2)) / 0.25**2
    assert pf.influence(k_o, 3) == pytest.approx(expected)
    one_hot = pf.preference_levels([1.0, 0.0, 0.0, 0.0])
    assert pf.influence(one_hot, 5) == 0.0  # negative before the clamp


@given(distributions(n=4), st.integers(min_value=1, max_value=10))
def test_influence_is_nonnegative(p: np.ndarray, v: int) -> None:
    assert pf.influence(pf.preference_levels(p), v) >= 0.0


def test_lambda_goes_to_zero_for_a_greedy_advisee_without_the_floor() -> None:
    q = [2.0, 1.0, 0.5, 0.0]
    lams = [pf.influence(pf.preference_levels(pf.boltzmann(q, v, 0.0)), v)
            for v in (2, 10, 100, 10**4, 10**8)]
    assert all(b <= a + 1e-12 for a, b in zip(lams, lams[1:], strict=False))
    assert lams[0] > 0.1
    assert lams[-1] < 1e-3


@st.composite
def advice_sequences(draw: st.DrawFn) -> tuple[list[float], int, list[list[float]]]:
    n = draw(N_ACTIONS)
    own = draw(q_rows(n))
    v = draw(st.integers(1, 500))
    advisers = draw(st.lists(distributions(n), min_size=1, max_size=6))
    return own, v, [a.tolist() for a in advisers]


@settings(max_examples=300)
@given(advice_sequences(), st.sampled_from([0.0, 0.02]), st.sampled_from(pf.TEMPERATURES))
def test_lemma_3_5_and_exploration_bounds_after_accepted_advice(
        case: tuple[list[float], int, list[list[float]]], p_min: float,
        temperature: str) -> None:
    q, v, advisers = case
    n = len(q)
    eps = 1.0 / n
    k = pf.preference_levels(pf.boltzmann(q, v, p_min, temperature))
    for index, p_m in enumerate(advisers):
        lam = pf.influence(k, v)
        k = pf.combine(k, pf.preference_levels(p_m), lam)
        # Lemma 3.5's lower bound after every accepted advice (what exploration needs).
        assert k.min() >= -eps * eps - 1e-12
        if index == 0:  # its upper bound: one advice on the robot's own preferences
            assert k.max() <= (1 - eps) ** 2 + 1e-12
        # The un-normalised eq 11 numerator >= eps^2 / v; the normalised p_hat >= eps^3 / v.
        numerators = eps + np.sign(k) * np.sqrt(np.abs(k))
        assert numerators.min() >= eps * eps / v - 1e-12
        p_hat = pf.advised_probabilities(k)
        assert p_hat.sum() == pytest.approx(1.0)
        assert p_hat.min() >= eps**3 / v - 1e-12
        assert p_hat.max() <= 1.0 + 1e-12


@settings(max_examples=500)
@given(st.integers(2, 6).flatmap(lambda n: st.tuples(distributions(n), distributions(n))),
       st.integers(1, 10**6))
def test_lemma_3_5_upper_bound_for_one_advice(pair: tuple[np.ndarray, np.ndarray],
                                             v: int) -> None:
    p_o, p_m = pair
    k_o = pf.preference_levels(p_o)
    k_hat = pf.combine(k_o, pf.preference_levels(p_m), pf.influence(k_o, v))
    eps = 1.0 / p_o.size
    assert -eps * eps - 1e-12 <= k_hat.min() and k_hat.max() <= (1 - eps) ** 2 + 1e-12


def test_lemma_3_5_upper_bound_can_fail_after_two_accepts() -> None:
    # Found by hypothesis: after a first accept the combined vector is no longer the
    # preference vector of a distribution, and a second, one-hot adviser pushes one level a
    # little past (1 - eps)^2. The paper's proof covers one adviser; the lower bound, which
    # is what exploration (Theorem 3.4) needs, still holds, and eq 11 still normalises.
    eps = 1.0 / 3
    k = pf.preference_levels(pf.boltzmann([-15.0, -24.0, -3.0], 12, 0.02, 'modified'))
    for p_m in ([1 / 3, 2 / 3, 0.0], [0.0, 0.0, 1.0]):
        k = pf.combine(k, pf.preference_levels(p_m), pf.influence(k, 12))
    assert k.max() > (1 - eps) ** 2
    assert k.min() >= -eps * eps
    p_hat = pf.advised_probabilities(k)
    assert p_hat.sum() == pytest.approx(1.0) and p_hat.min() >= eps**3 / 12


@given(st.lists(st.floats(-1 / 16, 9 / 16), min_size=4, max_size=4))
def test_eq_11_is_a_valid_distribution(k: list[float]) -> None:
    # Every numerator zero is rejected (tested below): not an example of this one.
    assume(sum(0.25 + math.copysign(math.sqrt(abs(x)), x) for x in k) > 1e-9)
    p = pf.advised_probabilities(k)
    assert p.min() >= 0.0
    assert p.sum() == pytest.approx(1.0)


# --- eqs 19, 21, 22, 20 ----------------------------------------------------------------


@given(distributions())
def test_confidence_in_unit_interval(p: np.ndarray) -> None:
    assert 0.0 <= pf.confidence(p) <= 1.0


@pytest.mark.parametrize('n', [2, 3, 4, 7])
def test_confidence_zero_uniform_one_one_hot(n: int) -> None:
    assert pf.confidence([1.0 / n] * n) == pytest.approx(0.0, abs=1e-12)
    one_hot = [0.0] * n
    one_hot[n - 1] = 1.0
    assert pf.confidence(one_hot) == pytest.approx(1.0)


@given(distributions(n=4))
def test_similarity_identical_is_one(p: np.ndarray) -> None:
    k = pf.preference_levels(p)
    if np.linalg.norm(k) < 1e-6:
        assert pf.similarity(k, k) in (0.0, pytest.approx(1.0))
    else:
        assert pf.similarity(k, k) == pytest.approx(1.0)


def test_similarity_opposed_negative_zero_vector_zero() -> None:
    k_a = pf.preference_levels([0.7, 0.1, 0.1, 0.1])
    k_b = pf.preference_levels([0.0, 0.4, 0.3, 0.3])
    assert pf.similarity(k_a, k_b) < 0.0
    assert pf.similarity(k_a, -k_a) == pytest.approx(-1.0)
    assert pf.similarity([0.0] * 4, k_a) == 0.0


def test_relevance_and_advice_reward_by_hand() -> None:
    assert pf.relevance(0.5, -1.0, 0.99) == pytest.approx(0.99 * 0.5 - 0.01)
    assert pf.advice_reward(True, 0.2, 0.6, 2.5) == pytest.approx((1 + 2.5 * 0.4) ** 2)
    assert pf.advice_reward(False, 0.2, 0.6, 2.5) == pytest.approx(1.2**2)


# --- what the learner runs is these functions ---------------------------------------------


@settings(max_examples=300)
@given(N_ACTIONS.flatmap(lambda n: st.tuples(q_rows(n), q_rows(n))),
       st.integers(0, 10**6), st.sampled_from([0.0, 0.02]))
def test_the_learners_policy_and_advice_are_these_functions(
        rows: tuple[list[float], list[float]], v: int, p_min: float) -> None:
    """The learner's p, K and psi (the compiled kernels) are eqs 16, 9 and 19, bit for bit."""
    from preference_advice_ros.core.learner import TabularLearner
    from preference_advice_ros.core.params import LearnerParams

    q, q_m = rows
    n = len(q)
    for temperature in pf.TEMPERATURES:
        learner = TabularLearner(2, n, LearnerParams(p_min=p_min, temperature=temperature))
        learner.q[:] = [q, q_m]
        learner.visits[:] = v
        for s in range(2):
            row = learner.q[s].astype(np.float64)  # what the learner holds: float32 values
            expected = pf.boltzmann(row, v, p_min, temperature)
            assert learner.probabilities(s) == expected.tolist()
            advice = learner.advice(s)
            assert advice.probabilities == tuple(expected.tolist())
            assert advice.preferences == tuple(pf.preference_levels(expected).tolist())
            assert advice.confidence == pf.confidence(expected)
            assert sum(expected) == pytest.approx(1.0)


# --- bad input -------------------------------------------------------------------------


@pytest.mark.parametrize('call, message', [
    (lambda: pf.boltzmann([1.0], 3), 'at least 2'),
    (lambda: pf.boltzmann([1.0, math.nan], 3), 'NaN'),
    (lambda: pf.boltzmann([1.0, math.inf], 3), 'NaN or infinite'),
    (lambda: pf.boltzmann([1.0, 2.0], -1), 'visits'),
    (lambda: pf.boltzmann([1.0, 2.0], math.nan), 'visits'),
    (lambda: pf.boltzmann([1.0, 2.0], 3, 0.6), 'p_min'),
    (lambda: pf.boltzmann([1.0, 2.0], 3, 0.02, 'hot'), 'temperature'),
    (lambda: pf.boltzmann([[1.0, 2.0]], 3), '1-D'),
    (lambda: pf.preference_levels([0.5, 0.6]), 'not a probability'),
    (lambda: pf.influence([0.0, 0.0], 0), 'visits'),
    (lambda: pf.combine([0.0, 0.0], [0.0, 0.0, 0.0], 0.5), 'length 2'),
    (lambda: pf.combine([0.0, 0.0], [0.0, 0.0], -0.5), 'lam'),
    (lambda: pf.advised_probabilities([1.0, 0.0]), 'outside'),
    (lambda: pf.advised_probabilities([-0.25, -0.25]), 'zero numerator'),
    (lambda: pf.confidence([0.5, math.nan]), 'NaN'),
    (lambda: pf.similarity([1.0, 0.0], [1.0, 0.0, 0.0]), 'length 2'),
    (lambda: pf.relevance(0.0, math.nan, 0.99), 'beta'),
    (lambda: pf.relevance(0.0, 0.0, 1.5), 'rho'),
    (lambda: pf.advice_reward(True, 1.5, 0.2, 2.5), 'psi_o'),
    (lambda: pf.advice_reward(True, 0.5, 0.2, -1.0), 'delta'),
    (lambda: pf.boltzmann(['a', 'b'], 3), 'numbers'),
])
def test_bad_input_names_the_problem(call, message: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ValueError, match=message):
        call()
