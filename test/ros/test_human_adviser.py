"""Issue 15 item 3: a person (keys typed into a pty) and the teacher advise a robot over ROS."""

from __future__ import annotations

import sys
import time
from concurrent.futures import ThreadPoolExecutor

import pytest
from preference_advice_interfaces.msg import AdviceEvent
from preference_advice_interfaces.srv import (
    BeginRun,
    ChooseAction,
    EndRun,
    GetExchangeStats,
    LearnStep,
    RequestAdvice,
)
from terminal import Terminal

from preference_advice_ros.core.teacher import TeacherPolicy, key_advice
from preference_advice_ros.nodes.human_adviser_node import parse_keys
from preference_advice_ros.world.state import encode

READY = r'ready: mechanism'
PROMPT = r'robot_0 asks for advice'
#: Seconds the person has to answer in these tests (the default is 2).
ANSWER_S = 1.0
#: Seconds the test gives a request the person leaves unanswered: far above ANSWER_S.
CALLER_S = 30.0
#: The robot waits this long for its extra adviser (above ANSWER_S plus a round trip).
EXTRA_S = 4.0
# Item 1.2-1.6 m at 72 deg to the left, zone far ahead, nothing seen.
STATE = encode(3, 1, 4, 0, ((4, 0), (4, 0), (4, 0)))


def _person(ros_env: dict[str, str], *extra: str) -> Terminal:
    return Terminal([sys.executable, '-m', 'preference_advice_ros.cli', 'human', '--robot',
                     'robot_0', '--timeout', str(ANSWER_S), *extra], ros_env)


def _request(state: int, own: list[float], requester: str = 'robot_0') -> RequestAdvice.Request:
    return RequestAdvice.Request(requester=requester, state=state, advisee_preferences=own)


@pytest.mark.live
def test_a_person_answers_with_keys_passes_and_lets_requests_time_out(graph, ros_env):
    person = _person(ros_env)
    pool = ThreadPoolExecutor(1)
    try:
        person.wait_for(r'human ready: mode human, advising robot_0', 60)
        assert graph.wait_for([(RequestAdvice, '/human/request_advice')], 20) == []
        # Without the robot's own levels (a robot's begin_run probe): refused at once, and
        # the person is not asked. attempts=3: DDS may drop the answer to a first request.
        probe = graph.call(RequestAdvice, '/human/request_advice', _request(0, []), 5,
                           check=False, attempts=3)
        assert not probe.success and "robot's own preference levels" in probe.error
        assert person.count(PROMPT) == 0
        own = list(key_advice(2).preferences)  # the robot itself prefers rotate_right
        asked = pool.submit(graph.call, RequestAdvice, '/human/request_advice',
                            _request(STATE, own), 10, False)
        text = person.wait_for(PROMPT, 10)
        assert 'robot_0 prefers: rotate_right' in text
        assert '1.2-1.6 m, 72 deg to the left' in text and 'centre: clear' in text
        person.type('w')
        answer = asked.result(timeout=10)
        expected = key_advice(0)
        assert answer.success, answer.error
        assert answer.adviser == 'human'
        assert tuple(answer.preferences) == pytest.approx(expected.preferences)
        assert answer.confidence == pytest.approx(expected.confidence)
        assert tuple(answer.probabilities) == pytest.approx(expected.probabilities)
        person.wait_for(r'-> advised move_forward', 5)
        # An arrow key (an escape sequence) works as its letter does.
        asked = pool.submit(graph.call, RequestAdvice, '/human/request_advice',
                            _request(STATE, own), 10, False)
        person.wait_for(PROMPT, 10, times=2)
        person.type('\x1b[D')
        answer = asked.result(timeout=10)
        assert answer.success
        assert tuple(answer.preferences) == pytest.approx(key_advice(1).preferences)
        # Enter passes: no advice, at once.
        asked = pool.submit(graph.call, RequestAdvice, '/human/request_advice',
                            _request(STATE, own), 10, False)
        person.wait_for(PROMPT, 10, times=3)
        person.type('\n')
        answer = asked.result(timeout=10)
        assert not answer.success and 'passed' in answer.error
        # No key: refused after the timeout, not before it (the request went out before the
        # question opened), and by the node's own deadline, in its words, not the caller's
        # (30 s away): a wall-clock bound just above ANSWER_S timed the loaded machine too.
        start = time.monotonic()
        answer = graph.call(RequestAdvice, '/human/request_advice', _request(STATE, own),
                            CALLER_S, check=False)
        waited = time.monotonic() - start
        assert not answer.success and f'no key pressed within {ANSWER_S:g} s' in answer.error
        assert ANSWER_S <= waited < CALLER_S
        person.wait_for(rf'-> no key pressed within {ANSWER_S:g} s: unavailable', 10)
        # A key typed while nothing is asked does not answer the next question.
        person.type('e')
        answer = graph.call(RequestAdvice, '/human/request_advice', _request(STATE, own), 10,
                            check=False)
        assert not answer.success and 'no key pressed' in answer.error
        # Another robot, a malformed request, Advice Exchange: refused, nobody asked.
        prompts = person.count(PROMPT)
        other = graph.call(RequestAdvice, '/human/request_advice',
                           _request(STATE, own, 'robot_1'), 5, check=False)
        assert not other.success and "'robot_1' is not on the team" in other.error
        bad = graph.call(RequestAdvice, '/human/request_advice', _request(625_000, own), 5,
                         check=False)
        assert not bad.success and 'out of range' in bad.error
        stats = graph.call(GetExchangeStats, '/human/exchange_stats',
                           GetExchangeStats.Request(requester='robot_0'), 5, check=False)
        assert not stats.success and 'no part in Advice Exchange' in stats.error
        assert person.count(PROMPT) == prompts
        assert person.popen.poll() is None
    finally:
        pool.shutdown(wait=True)
        code = person.stop()
    assert code == 0, person.text
    assert 'human: 2 answered, 3 unanswered (unavailable), ' in person.text


def test_a_robot_polls_the_person_inside_choose_action_and_keeps_relevance(
        start_robot, graph, ros_env, wait_until):
    robot = start_robot(0, team_size=1, extra_advisers=['human'], extra_advice_timeout=EXTRA_S,
                        adviser_wait=20.0)
    person = _person(ros_env)
    pool = ThreadPoolExecutor(1)
    events: list[AdviceEvent] = []
    graph.node.create_subscription(AdviceEvent, '/robot_0/advice_events', events.append, 100)
    try:
        robot.wait_for_line(READY, timeout=60)
        person.wait_for(r'human ready', 60)
        wait_until(lambda: graph.node.count_publishers('/robot_0/advice_events') >= 1, 20,
                   'the advice_events publisher')
        graph.call(BeginRun, '/robot_0/begin_run', BeginRun.Request(run=0), 30, attempts=1)
        assert person.count(PROMPT) == 0  # the start-of-run probe did not ask the person

        def step(iteration: int) -> ChooseAction.Response:
            graph.call(LearnStep, '/robot_0/learn', LearnStep.Request(
                iteration=iteration, state=STATE, has_reward=iteration > 0, reward=1.0), 5)
            return graph.call(ChooseAction, '/robot_0/choose_action',
                              ChooseAction.Request(iteration=iteration, state=STATE),
                              EXTRA_S + 5)

        answered = unanswered = iterations = 0
        while (answered < 2 or unanswered < 1) and iterations < 60:
            prompts = person.count(PROMPT)
            started = time.monotonic()
            done = pool.submit(step, iterations)
            wait_until(lambda n=prompts, d=done: d.done() or person.count(PROMPT) > n,
                       EXTRA_S + 10, 'choose_action or a question to the person')
            if person.count(PROMPT) > prompts:
                # The robot sent its own levels: the person sees what it prefers.
                person.wait_for(r'robot_0 prefers: \w+', 5, times=prompts + 1)
                if answered < 2:
                    person.type('a')  # rotate_left: towards the item, the robot is told
                    answered += 1
                else:
                    unanswered += 1  # a person who does not answer: the robot goes on
            response = done.result(timeout=EXTRA_S + 10)
            assert response.success, response.error
            assert time.monotonic() - started < EXTRA_S + 5
            iterations += 1
        assert (answered, unanswered) == (2, 1), f'{iterations} steps'
        wait_until(lambda: len(events) == iterations, 10, 'every advice event')
        polled = [e for e in events if 'human' in e.polled]
        timed_out = [e for e in events if 'human' in e.unavailable]
        assert len(polled) == 2 and len(timed_out) == 1
        assert all(e.advisers == ['human'] for e in events)
        # Relevance (eq 22) moved away from 0 once the person's advice was polled.
        assert events[-1].relevance[0] != 0.0
        end = graph.call(EndRun, '/robot_0/end_run', EndRun.Request(
            run=0, state=STATE, has_reward=True, reward=1.0, terminal=True), 30)
        assert list(end.advisers) == ['human'] and end.relevance[0] == events[-1].relevance[0]
        assert end.unavailable_advice >= 1
    finally:
        pool.shutdown(wait=True)
        person.stop()


@pytest.mark.live
def test_the_teacher_answers_any_robot_at_once(graph, spawn_python):
    teacher = spawn_python('-m', 'preference_advice_ros.cli', 'human', '--teacher')
    teacher.wait_for_line(r'teacher ready: mode teacher, advising any robot', 60)
    assert graph.wait_for([(RequestAdvice, '/teacher/request_advice')], 20) == []
    for requester in ('robot_0', 'robot_3'):
        answer = graph.call(RequestAdvice, '/teacher/request_advice',
                            RequestAdvice.Request(requester=requester, state=STATE), 5,
                            attempts=3)
        expected = TeacherPolicy().advise(STATE)
        assert answer.adviser == 'teacher'
        assert tuple(answer.preferences) == pytest.approx(expected.preferences)
        assert answer.confidence == pytest.approx(expected.confidence)


@pytest.mark.parametrize('args, message', [
    ((), '--robot is required'),
    (('--robot', 'robot_x'), 'is not a robot name'),
    (('--robot', 'robot_0', '--timeout', '0'), '--timeout must be in [0.1, 60]'),
    (('--robot', 'robot_0', '--name', 'robot_2'), 'must be a plain name'),
    (('--robot', 'robot_0', '--p-min', '0.3'), '--p-min must be in [0, 0.25)'),
])
def test_bad_options_are_refused_naming_them(spawn_python, args, message):
    process = spawn_python('-m', 'preference_advice_ros.cli', 'human', *args)
    assert process.wait(timeout=60) == 2
    assert message in process.output


def test_a_robot_refuses_a_bad_extra_adviser_name(start_robot):
    robot = start_robot(0, team_size=1, extra_advisers=['robot_1'])
    assert robot.wait(timeout=60) == 2
    assert "parameter 'extra_advisers'" in robot.output and 'not robot_<j>' in robot.output


@pytest.mark.parametrize('typed, expected', [
    ('w', (0, False)), ('A', (1, False)), ('\x1b[C', (2, False)), (' ', (3, False)),
    ('\n', (None, True)), ('\r', (None, True)), ('x\x1b[Bd', (2, False)), ('xyz', (None, False)),
    ('\x1b[', (None, False)), ('q\x1b[Aa', (0, False)),
])
def test_keys_as_a_terminal_sends_them(typed, expected):
    assert parse_keys(typed) == expected
