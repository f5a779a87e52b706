"""Fuzz the robot node's request handling (hypothesis): no crash, no wrong answer accepted.

The handler functions are tested directly with thousands of inputs; a smaller live fuzz
sends requests through the service of a running robot process. Each test counts what its
examples did and requires both outcomes, accepted and refused, many times over: a handler
that refused everything (or accepted everything) would fail it.
"""

from __future__ import annotations

import math
from collections import Counter

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from preference_advice_ros.core.advice import check_advice
from preference_advice_ros.core.agent import RobotAgent
from preference_advice_ros.nodes.validation import (
    answer_advice_request,
    check_advice_reply,
    preference_bounds,
)

N_STATES, N_ACTIONS = 625_000, 4
TEAM = ('robot_0', 'robot_1', 'robot_2', 'robot_3')
LOW, HIGH = preference_bounds(N_ACTIONS)


@pytest.fixture(scope='module')
def agent() -> RobotAgent:
    """robot_0 with a few learned states, so that answers differ between states."""
    robot = RobotAgent('robot_0', 'S-NR', N_STATES, N_ACTIONS, 'none', seed=1)
    robot.begin_run()
    for i in range(400):
        state = (i * 7919) % 50
        robot.learn(state, None if i == 0 else float(i % 5), False)
        robot.act(state)
    return robot


floats = st.floats(allow_nan=True, allow_infinity=True, width=64)
names = st.one_of(st.sampled_from(TEAM + ('robot_4', '', 'robot_00', 'ROBOT_1')), st.text())
states = st.one_of(st.integers(0, 60), st.integers(-(2**63), 2**63 - 1),
                   st.sampled_from([-1, N_STATES - 1, N_STATES]))
vectors = st.one_of(st.lists(floats, max_size=6),
                    st.lists(st.floats(LOW, HIGH), min_size=4, max_size=4),
                    st.just([]))


def _valid_vector(values: list[float]) -> bool:
    return len(values) == 0 or (len(values) == N_ACTIONS and all(
        math.isfinite(v) and LOW - 1e-9 <= v <= HIGH + 1e-9 for v in values))


def test_advice_requests_are_answered_correctly_or_refused(agent):
    seen: Counter[str] = Counter()

    @settings(max_examples=3000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(requester=names, state=states, prefs=vectors)
    def check(requester, state, prefs):
        reply = answer_advice_request(
            own_name='robot_0', team=TEAM, n_states=N_STATES, n_actions=N_ACTIONS,
            requester=requester, state=state, advisee_preferences=prefs, advise=agent.advise)
        valid = (requester in TEAM and requester != 'robot_0' and 0 <= state < N_STATES
                 and _valid_vector(prefs))
        assert reply.success == valid
        if valid:
            assert reply.error == '' and reply.advice == agent.advise(state)
        else:
            assert reply.error and reply.advice is None
        seen['answered' if valid else 'refused'] += 1

    check()
    assert seen['answered'] >= 100 and seen['refused'] >= 100, seen


answers = st.fixed_dictionaries({
    'adviser': st.sampled_from(['robot_1', 'robot_2', '']),
    'preferences': vectors,
    'confidence': st.one_of(floats, st.floats(0.0, 1.0)),
    'known': st.booleans(),
    'probabilities': st.one_of(
        st.lists(floats, max_size=6),
        st.lists(st.floats(0.0, 1.0), min_size=4, max_size=4).map(
            lambda p: [x / s for x in p] if (s := math.fsum(p)) > 0 else [0.25] * 4)),
    'q_sum': floats,
})


def test_no_malformed_advice_is_accepted():
    seen: Counter[str] = Counter()

    @settings(max_examples=3000, deadline=None)
    @given(answer=answers)
    def check(answer):
        advice, error = check_advice_reply(expected_adviser='robot_1', n_actions=N_ACTIONS,
                                           **answer)
        seen['refused' if advice is None else 'accepted'] += 1
        if advice is None:
            assert error
        else:
            assert answer['adviser'] == 'robot_1' and error == ''
            check_advice(advice, N_ACTIONS, 'robot_1')  # the core's own check: raises if bad
            assert len(advice.preferences) == N_ACTIONS
            assert all(math.isfinite(k) and LOW - 1e-9 <= k <= HIGH + 1e-9
                       for k in advice.preferences)
            assert 0.0 - 1e-9 <= advice.confidence <= 1.0 + 1e-9
            assert math.isclose(math.fsum(advice.probabilities), 1.0, abs_tol=1e-5)
            assert math.isfinite(advice.q_sum)

    check()
    assert seen['accepted'] >= 50 and seen['refused'] >= 50, seen


@pytest.mark.live
def test_live_fuzz_through_the_service(live_robot):
    from preference_advice_interfaces.srv import RequestAdvice

    graph, process = live_robot
    seen: Counter[str] = Counter()

    @settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(requester=names, state=states, prefs=vectors)
    def check(requester, state, prefs):
        response = graph.call(RequestAdvice, '/robot_0/request_advice', RequestAdvice.Request(
            requester=requester, state=state, advisee_preferences=prefs), 2.0, check=False,
            attempts=3)
        valid = (requester in TEAM and requester != 'robot_0' and 0 <= state < N_STATES
                 and _valid_vector(prefs))
        assert response.success == valid, response.error
        if valid:
            assert len(response.preferences) == N_ACTIONS and response.adviser == 'robot_0'
            assert response.known is False  # a fresh robot knows no state
        else:
            assert response.error
        assert process.popen.poll() is None
        seen['answered' if valid else 'refused'] += 1

    check()
    assert seen['answered'] >= 5 and seen['refused'] >= 5, seen


@pytest.fixture
def live_robot(start_robot, graph):  # noqa: ANN001, ANN201
    from preference_advice_interfaces.srv import RequestAdvice

    process = start_robot(0, team_size=4)
    process.wait_for_line(r'ready: mechanism', 30)
    assert graph.wait_for([(RequestAdvice, '/robot_0/request_advice')], 20) == []
    return graph, process
