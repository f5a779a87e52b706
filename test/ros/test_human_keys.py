"""The human adviser's keyboard: every key a terminal sends, read all the time.

The byte strings are those xterm documents (ctlseqs: "PC-Style Function Keys"), the Linux
console's and rxvt's, worked out by hand: Up/Down/Right/Left are ESC [ A-D in normal cursor
mode and ESC O A-D in application mode; with modifiers ESC [ 1 ; m A, m = 1 + (1 Shift,
2 Alt, 4 Ctrl, 8 Meta); F1-F4 ESC O P-S, F5 ESC [ 15 ~ ... F12 ESC [ 24 ~; Home/End ESC [ H/F,
ESC O H/F or ESC [ 1/4 ~; Alt+x ESC x; a paste between ESC [ 200 ~ and ESC [ 201 ~.
"""

from __future__ import annotations

import fcntl
import io
import os
import struct
import sys
import termios
from concurrent.futures import ThreadPoolExecutor

import pytest
from preference_advice_interfaces.srv import RequestAdvice
from terminal import Terminal

from preference_advice_ros.core.teacher import key_advice
from preference_advice_ros.nodes.human_adviser_node import (
    Console,
    Key,
    KeyDecoder,
    decode_keys,
    parse_keys,
)
from preference_advice_ros.world.state import encode

ESC = '\x1b'
CTRL_C = '\x03'
PROMPT = r'robot_0 asks for advice'
STATE = encode(3, 1, 4, 0, ((4, 0), (4, 0), (4, 0)))
#: Seconds the person has: long, so a loaded machine never times a typed answer out.
ANSWER_S = 8.0
#: Bytes typed while no question is open: more than the 4 KB a tty's input buffer holds.
FLOOD = 'x' * 5000


@pytest.mark.parametrize('typed, keys', [
    # Arrows, normal and application (DECCKM) cursor mode.
    (ESC + '[A', [Key('up')]), (ESC + '[B', [Key('down')]), (ESC + '[C', [Key('right')]),
    (ESC + '[D', [Key('left')]), (ESC + 'OA', [Key('up')]), (ESC + 'OB', [Key('down')]),
    (ESC + 'OC', [Key('right')]), (ESC + 'OD', [Key('left')]),
    # Modified arrows: Shift 2, Alt 3, Shift+Alt 4, Ctrl 5, Ctrl+Shift 6, Meta 9.
    (ESC + '[1;2A', [Key('up', 'shift')]), (ESC + '[1;3B', [Key('down', 'alt')]),
    (ESC + '[1;4C', [Key('right', 'shift+alt')]), (ESC + '[1;5D', [Key('left', 'ctrl')]),
    (ESC + '[1;6A', [Key('up', 'shift+ctrl')]), (ESC + '[1;9C', [Key('right', 'meta')]),
    (ESC + 'O5A', [Key('up', 'ctrl')]),  # old xterm: the modifier inside SS3
    (ESC + '[a', [Key('up', 'shift')]), (ESC + 'Od', [Key('left', 'ctrl')]),  # rxvt
    (ESC + ESC + '[D', [Key('escape'), Key('left')]),  # rxvt's Alt+Left
    # Function and editing keys.
    (ESC + 'OP', [Key('f1')]), (ESC + 'OS', [Key('f4')]), (ESC + '[1;2P', [Key('f1', 'shift')]),
    (ESC + '[15~', [Key('f5')]), (ESC + '[17~', [Key('f6')]), (ESC + '[24~', [Key('f12')]),
    (ESC + '[15;5~', [Key('f5', 'ctrl')]), (ESC + '[[A', [Key('f1')]),  # Linux console F1
    (ESC + '[11^', [Key('f1', 'ctrl')]), (ESC + '[2$', [Key('insert', 'shift')]),  # rxvt
    (ESC + '[H', [Key('home')]), (ESC + '[F', [Key('end')]), (ESC + 'OH', [Key('home')]),
    (ESC + 'OF', [Key('end')]), (ESC + '[1~', [Key('home')]), (ESC + '[4~', [Key('end')]),
    (ESC + '[2~', [Key('insert')]), (ESC + '[3~', [Key('delete')]),
    (ESC + '[5~', [Key('page_up')]), (ESC + '[6~', [Key('page_down')]),
    (ESC + '[Z', [Key('tab', 'shift')]), (ESC + 'OM', [Key('enter')]),  # keypad Enter
    # Alt+key, lone Escape, xterm's modifyOtherKeys and the CSI u form of Ctrl+w.
    (ESC + 'w', [Key('w', 'alt')]), (ESC, [Key('escape')]),
    (ESC + '[27;5;119~', [Key('w', 'ctrl')]), (ESC + '[119;5u', [Key('w', 'ctrl')]),
    # Sequences that are no keys, skipped whole: focus in/out, an SGR mouse click, the
    # application keypad's 7 (ESC O w), a paste.
    (ESC + '[I', [Key('unknown')]), (ESC + '[O', [Key('unknown')]),
    (ESC + '[<0;12;5M', [Key('unknown')]), (ESC + 'Ow', [Key('unknown')]),
    (ESC + '[200~wad' + ESC + '[201~', [Key('paste')]),
    # A broken sequence ends at the byte that cannot continue it, which is decoded next.
    (ESC + '[1;' + ESC + '[C', [Key('unknown'), Key('right')]),
    ('wA ' + ESC + '[1;5Bd\r', [Key('w'), Key('A'), Key(' '), Key('down', 'ctrl'), Key('d'),
                                Key('\r')]),
])
def test_every_sequence_is_one_key(typed, keys):
    assert decode_keys(typed) == keys


@pytest.mark.parametrize('typed, answer', [
    (ESC + 'OA', (0, False)), (ESC + 'OD', (1, False)), (ESC + 'OC', (2, False)),
    (ESC + '[1;5A', (0, False)), (ESC + '[1;2D', (1, False)), (ESC + '[1;5C', (2, False)),
    (ESC + '[1;3D', (1, False)), (ESC + 'w', (0, False)), (ESC + 'OM', (None, True)),
    (ESC + 'OB', (None, False)), (ESC + '[1;5B', (None, False)), (ESC + '[[A', (None, False)),
    (ESC + 'Ow', (None, False)), (ESC + '[200~wad' + ESC + '[201~', (None, False)),
    (ESC + '[15~' + ESC + 'OP' + ESC + '[H' + ESC + '[4~e', (3, False)),
])
def test_arrows_answer_in_every_mode_and_other_keys_answer_nothing(typed, answer):
    assert parse_keys(typed) == answer


def test_a_sequence_split_between_reads_is_still_one_key():
    decoder = KeyDecoder()
    assert decoder.feed(ESC) == [] and decoder.pending
    assert decoder.feed('[1;5') == []
    assert decoder.feed('Aw') == [Key('up', 'ctrl'), Key('w')] and not decoder.pending
    # A paste split anywhere, even inside its end marker, hides all it holds.
    assert decoder.feed(ESC + '[200~wa') == []
    assert decoder.feed('d' * 10_000 + ESC + '[20') == []
    assert decoder.feed('1~e') == [Key('paste'), Key('e')]
    # Nothing more came: what was typed so far is the key (Alt+[ here), then the rest.
    assert decoder.feed(ESC + '[') == [] and decoder.flush() == [Key('[', 'alt')]
    assert decoder.feed(ESC + 'O') == [] and decoder.flush() == [Key('O', 'alt')]
    # A sequence that never ends is dropped as one unknown key, not kept without bound.
    assert decoder.feed(ESC + '[' + '1;' * 40) == [Key('unknown')]
    assert decoder.feed('d') == [Key('d')]


def _unread(fd: int) -> int:
    """Bytes waiting in the terminal's input buffer."""
    return struct.unpack('i', fcntl.ioctl(fd, termios.FIONREAD, b'\0' * 4))[0]


def test_the_console_reads_the_terminal_between_questions(wait_until):
    master, slave = os.openpty()
    console = Console(slave, io.StringIO())
    try:
        os.write(master, FLOOD.encode())
        # Taken from the terminal as typed, no question open: its input buffer is empty.
        wait_until(lambda: console.keys_read >= len(FLOOD) and _unread(slave) == 0, 10,
                   'the reader to take every key typed')
        os.write(master, b'w')
        wait_until(lambda: console.keys_read > len(FLOOD), 10, 'the reader to take the w')
        # Typed before the question: stale.
        assert console.ask('question 1\n', 0.2) == (None, 'no key pressed within 0.2 s')
        with ThreadPoolExecutor(1) as pool:
            asked = pool.submit(console.ask, 'question 2\n', 10.0)
            wait_until(lambda: 'question 2' in console.out.getvalue(), 10, 'question 2')
            os.write(master, (ESC + '[1;5D').encode())
            assert asked.result(timeout=10) == (1, '')
    finally:
        console.restore()
        os.close(master)
        os.close(slave)


def _person(ros_env: dict[str, str]) -> Terminal:
    return Terminal([sys.executable, '-m', 'preference_advice_ros.cli', 'human', '--robot',
                     'robot_0', '--timeout', str(ANSWER_S)], ros_env)


@pytest.mark.live
def test_a_person_answers_with_the_arrows_in_every_mode(graph, ros_env):
    person = _person(ros_env)
    pool = ThreadPoolExecutor(1)
    own = list(key_advice(3).preferences)
    try:
        person.wait_for(r'human ready: mode human', 60)
        assert graph.wait_for([(RequestAdvice, '/human/request_advice')], 20) == []
        cases = [
            (ESC + 'OA', 0),  # Up in application mode
            (ESC + '[1;5D', 1),  # Ctrl+Left
            (ESC + 'OC', 2),  # Right in application mode
            # A paste, F5, F1, Linux F1, Ctrl+Down, keypad 7 answer nothing; then e does.
            (ESC + '[200~wad' + ESC + '[201~' + ESC + '[15~' + ESC + 'OP' + ESC + '[[A'
             + ESC + '[1;5B' + ESC + 'Owe', 3),
            (ESC + 'OM', None),  # the keypad's Enter passes
        ]
        for times, (typed, action) in enumerate(cases, 1):
            asked = pool.submit(graph.call, RequestAdvice, '/human/request_advice',
                                RequestAdvice.Request(requester='robot_0', state=STATE,
                                                      advisee_preferences=own),
                                ANSWER_S + 10, False)
            person.wait_for(PROMPT, 20, times=times)
            person.type(typed)
            answer = asked.result(timeout=ANSWER_S + 20)
            if action is None:
                assert not answer.success and 'passed' in answer.error, repr(typed)
            else:
                assert answer.success, (repr(typed), answer.error)
                assert tuple(answer.preferences) == pytest.approx(
                    key_advice(action).preferences), repr(typed)
    finally:
        pool.shutdown(wait=True)
        code = person.stop()
    assert code == 0, person.text
    assert 'human: 4 answered, 1 unanswered' in person.text


@pytest.mark.live
def test_ctrl_c_stops_the_person_after_kilobytes_typed_between_questions(graph, ros_env):
    person = _person(ros_env)
    pool = ThreadPoolExecutor(1)
    try:
        person.wait_for(r'human ready: mode human', 60)
        assert graph.wait_for([(RequestAdvice, '/human/request_advice')], 20) == []
        person.type(FLOOD)
        # The next question is not answered by what was typed before it, only by a new key.
        asked = pool.submit(graph.call, RequestAdvice, '/human/request_advice',
                            RequestAdvice.Request(requester='robot_0', state=STATE,
                                                  advisee_preferences=[0.0] * 4),
                            ANSWER_S + 10, False)
        person.wait_for(PROMPT, 20)
        person.type('w')
        answer = asked.result(timeout=ANSWER_S + 20)
        assert answer.success and tuple(answer.preferences) == pytest.approx(
            key_advice(0).preferences)
        person.wait_for(r'-> advised move_forward', 10)
        # Again between questions, then Ctrl-C at the terminal: the node stops.
        person.type(FLOOD)
        person.type(CTRL_C)
        code = person.popen.wait(30)
    finally:
        pool.shutdown(wait=True)
        person.stop()
    assert code == 0, person.text
    assert 'human: 1 answered, 0 unanswered' in person.text
