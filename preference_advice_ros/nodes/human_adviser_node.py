"""human_adviser_node: a person (or the hand-written teacher policy) as an adviser over ROS.

    preference-advice human --robot robot_0                   (the same, with options)
    ros2 run preference_advice_ros human_adviser_node --ros-args -r __ns:=/human \
        -p advisee:=robot_0
    ros2 run preference_advice_ros human_adviser_node --ros-args -r __ns:=/teacher \
        -p mode:=teacher

Serves `request_advice` (RequestAdvice) in its namespace, exactly as a robot does, so a
robot asks it like any teammate: start the robot with `-p extra_advisers:=[human]` (its
namespace relative to the team's prefix). Its adviser name is the last part of its
namespace (`human`, `teacher`).

mode human: for every request from `advisee` the terminal shows the robot's state in words
(core/teacher.py `describe_state`; carrying from the world's `world/arena_state` when it is
on the graph), the action the robot itself prefers (from the preference levels it sends),
and waits `answer_timeout` seconds (default 2) for one key:

    w or Up: move_forward   a or Left: rotate_left   d or Right: rotate_right
    e or Space: interact    Enter: pass (no advice)

The terminal's escape sequences are decoded whole (`KeyDecoder`): the arrows in normal and
application mode and with Shift, Alt or Ctrl held count as the arrows; any other key
(F-keys, Home, End, ...) and pasted text answer nothing, and are never read letter by letter.
A key becomes preference levels and a confidence through core/teacher.py's equations (H1,
eq 9, eq 19). No key in time, a pass, or no terminal at all (end of input) answers the
request with an error: the robot counts the adviser unavailable for that step and goes on,
so the team never waits on a person longer than `answer_timeout`. Keys typed while no
request is shown are dropped, so an old key never answers a new question. A request without
the robot's own preference levels (a robot's probe at the start of a run, which only checks
that its advisers answer) is refused at once, without asking the person: a robot asks an
extra adviser with its own levels (robot_node `extra_advisers`).

mode teacher: the hand-written foraging policy (core/teacher.py `TeacherPolicy`) answers at
once, for `advisee` or (empty) for any robot_<i>.

`exchange_stats` is refused: a person and the teacher take no part in Advice Exchange.
Every parameter is read-only. A reader thread (`Console`) reads the terminal all the time,
so typing between questions never fills its input buffer (Ctrl-C always stops the node);
the callback waits for a key from it with the timeout, and makes no client call.
"""

from __future__ import annotations

import codecs
import os
import select
import sys
import termios
import threading
import time
import tty
from collections import deque
from collections.abc import Sequence
from typing import NamedTuple, TextIO

from preference_advice_interfaces.msg import ArenaState
from preference_advice_interfaces.srv import GetExchangeStats, RequestAdvice
from rclpy.node import Node

from preference_advice_ros.core.interfaces import Advice
from preference_advice_ros.core.teacher import (
    TeacherPolicy,
    check_p_min,
    describe_state,
    key_advice,
    preferred_action,
)
from preference_advice_ros.nodes import conversions
from preference_advice_ros.nodes.parameters import ParameterError, Spec, declare
from preference_advice_ros.nodes.running import NodeMain, claim_name, finish_parameters
from preference_advice_ros.nodes.validation import ROBOT_NAME, answer_advice_request
from preference_advice_ros.world.state import ACTION_NAMES, N_ACTIONS, N_STATES

MODES = ('human', 'teacher')

PARAMETERS = (
    Spec('mode', 'human', 'Who answers: human (a person at this terminal) or teacher (the '
         'hand-written foraging policy).', choices=MODES),
    Spec('advisee', '', 'The robot this adviser answers (robot_<i>); requests from any other '
         'robot are refused. Empty: any robot_<i> (teacher only).'),
    Spec('answer_timeout', 2.0, 'Seconds a person has to press a key; an unanswered request '
         'counts as unavailable (issue 15: 2 s). The robots asking must wait longer '
         '(robot_node extra_advice_timeout).', 0.1, 60.0),
    Spec('p_min', 0.02, "Floor of H1, p_h(a) = p_min + (1 - n p_min) w(a): every action's "
         "probability in the answer is at least this (section 4's floor, learner.p_min). "
         'Below 1/n.', 0.0, 0.25),
    Spec('sensor_range', 2.0, 'Metres the distance bins cover, to put states into words '
         '(config/arena.yaml sensor_range).', 0.01, 100.0),
)

class Key(NamedTuple):
    r"""One key press as a terminal reports it.

    Attributes:
        name: A character ('w', ' ', '\r'; Shift+w is 'W') or a named key ('up', 'f5',
            'escape'; 'unknown' for a sequence decoded whole that names no key).
        modifiers: '+'-joined, in the order shift, alt, ctrl, meta; '' for none.
    """

    name: str
    modifiers: str = ''


ESC = '\x1b'
#: xterm's bracketed paste: what is pasted comes between these and is no key press.
PASTE_START, PASTE_END = ESC + '[200~', ESC + '[201~'
#: Seconds without a further byte after which an unfinished escape sequence is what it is so
#: far: a lone ESC is the Escape key, ESC x is Alt+x. A terminal sends a sequence in one
#: write, so its bytes arrive together (vim's usual ttimeoutlen).
ESC_TIMEOUT_S = 0.1
#: Characters an unfinished sequence may reach before it is dropped as unknown (a CSI
#: sequence from a terminal is a few parameters long; this bounds the decoder's memory).
MAX_SEQUENCE = 64

_MODIFIER_NAMES = ('shift', 'alt', 'ctrl', 'meta')
#: Final byte of CSI `ESC [ ... x` or SS3 `ESC O x` -> key (xterm, VT100/VT220, Linux console).
_FINALS = {'A': 'up', 'B': 'down', 'C': 'right', 'D': 'left', 'E': 'begin', 'F': 'end',
           'H': 'home', 'P': 'f1', 'Q': 'f2', 'R': 'f3', 'S': 'f4'}
#: rxvt's Shift+arrows (CSI a-d) and Ctrl+arrows (SS3 a-d).
_RXVT_ARROWS = {'a': 'up', 'b': 'down', 'c': 'right', 'd': 'left'}
#: `ESC [ n ~` (VT220 editing and function keys, as xterm sends them).
_TILDE = {1: 'home', 2: 'insert', 3: 'delete', 4: 'end', 5: 'page_up', 6: 'page_down',
          7: 'home', 8: 'end', 11: 'f1', 12: 'f2', 13: 'f3', 14: 'f4', 15: 'f5', 17: 'f6',
          18: 'f7', 19: 'f8', 20: 'f9', 21: 'f10', 23: 'f11', 24: 'f12', 25: 'f13', 26: 'f14',
          28: 'f15', 29: 'f16', 31: 'f17', 32: 'f18', 33: 'f19', 34: 'f20'}
#: rxvt ends an editing or function key with $ (Shift), ^ (Ctrl) or @ (Ctrl+Shift) instead
#: of ~.
_RXVT_ENDS = {'~': '', '$': 'shift', '^': 'ctrl', '@': 'shift+ctrl'}
#: The Linux console's F1-F5: `ESC [ [ A` to `ESC [ [ E`.
_LINUX_F = {'A': 'f1', 'B': 'f2', 'C': 'f3', 'D': 'f4', 'E': 'f5'}
UNKNOWN = Key('unknown')


def _modifiers(code: int) -> str:
    """Xterm's modifier parameter: 1 + bits (1 Shift, 2 Alt, 4 Ctrl, 8 Meta); 0, 1: none."""
    bits = max(code - 1, 0)
    return '+'.join(name for i, name in enumerate(_MODIFIER_NAMES) if bits >> i & 1)


def _numbers(params: str) -> list[int] | None:
    """`1;5` -> [1, 5]; an empty field is 0; a sub-parameter (`1:2`) keeps its first part."""
    numbers = []
    for field in params.split(';'):
        first = field.split(':', 1)[0]
        if first and not first.isdigit():
            return None
        numbers.append(int(first) if first else 0)
    return numbers


def _codepoint(code: int, modifiers: str) -> Key:
    if code == 27:
        return Key('escape', modifiers)
    return Key(chr(code), modifiers) if 0 < code < 0x110000 else UNKNOWN


def _csi_key(params: str, intermediates: str, final: str) -> Key:
    """The key of `ESC [ params intermediates final`; UNKNOWN if it names none."""
    if intermediates or params[:1] in ('<', '=', '>', '?'):
        return UNKNOWN  # mouse reports, replies to queries: not keys
    numbers = _numbers(params)
    if numbers is None:
        return UNKNOWN
    modifiers = _modifiers(numbers[1]) if len(numbers) > 1 else ''
    if final in _FINALS:  # ESC [ A, ESC [ 1 ; 5 A (Ctrl+Up), ESC [ 1 ; 2 P (Shift+F1)
        return Key(_FINALS[final], modifiers)
    if final in _RXVT_ARROWS:
        return Key(_RXVT_ARROWS[final], 'shift')
    if final == 'Z':
        return Key('tab', 'shift')
    if final == 'u':  # fixterms / kitty: ESC [ code ; modifiers u
        return _codepoint(numbers[0], modifiers)
    if final in _RXVT_ENDS:
        code = numbers[0]
        if final == '~' and code in (200, 201):
            return Key('paste_start' if code == 200 else 'paste_end')
        if final == '~' and code == 27 and len(numbers) > 2:  # xterm modifyOtherKeys
            return _codepoint(numbers[2], modifiers)
        if code in _TILDE:
            extra = _RXVT_ENDS[final]
            return Key(_TILDE[code], '+'.join(m for m in (extra, modifiers) if m))
    return UNKNOWN


def _is_param(char: str) -> bool:
    return '0' <= char <= '?'  # 0x30-0x3F


def _is_final(char: str) -> bool:
    return '@' <= char <= '~'  # 0x40-0x7E


def _sequence(data: str, i: int) -> tuple[Key | None, int]:
    """The key of the escape sequence at `data[i]` (an ESC) and where the next begins.

    (None, i) if the sequence is not finished yet. A sequence broken by a byte that cannot
    continue it is UNKNOWN up to that byte, and decoding goes on at that byte.
    """
    if i + 1 >= len(data):
        return None, i
    kind = data[i + 1]
    if kind == ESC:  # the Escape key, then what follows (rxvt's Alt+arrow: ESC ESC [ A)
        return Key('escape'), i + 1
    if kind not in '[O':
        return Key(kind, 'alt'), i + 2  # xterm's Alt+x (metaSendsEscape): ESC x
    j = i + 2
    if kind == '[' and j < len(data) and data[j] == '[':  # the Linux console's F1-F5
        if j + 1 >= len(data):
            return None, i
        return Key(_LINUX_F.get(data[j + 1], 'unknown')), j + 2
    start = j
    while j < len(data) and _is_param(data[j]):
        j += 1
    params = data[start:j]
    if kind == '[' and params.isdigit() and data[j:j + 1] == '$':  # rxvt's Shift: ESC [ 2 $
        return _csi_key(params, '', '$'), j + 1
    middle = j
    while kind == '[' and j < len(data) and ' ' <= data[j] <= '/':  # intermediates 0x20-0x2F
        j += 1
    if j >= len(data):
        return None, i
    if not _is_final(data[j]):
        return UNKNOWN, j
    final = data[j]
    if kind == '[':
        return _csi_key(params, data[middle:j], final), j + 1
    # SS3: application-mode arrows, Home/End, F1-F4, keypad; xterm once put the modifier
    # before the final (ESC O 5 A).
    numbers = _numbers(params) if params else []
    modifiers = _modifiers(numbers[-1]) if numbers else ''
    if final in _FINALS:
        return Key(_FINALS[final], modifiers), j + 1
    if final in _RXVT_ARROWS:
        return Key(_RXVT_ARROWS[final], 'ctrl'), j + 1
    if final == 'M':
        return Key('enter', modifiers), j + 1  # keypad Enter in application keypad mode
    return UNKNOWN, j + 1


class KeyDecoder:
    """Terminal input -> key presses, fed as it is read (a sequence may span two reads).

    Decodes every ECMA-48 sequence whole: CSI `ESC [` with parameters, intermediates and a
    final byte (arrows, Home/End, F-keys, xterm's modifiers `ESC [ 1 ; 5 A`), SS3 `ESC O x`
    (application-mode arrows and keypad, F1-F4), Alt+x as `ESC x`, and the Linux console's and
    rxvt's variants; a sequence it does not know is one UNKNOWN key, never its letters.
    Bracketed paste (`ESC [ 200 ~` ... `ESC [ 201 ~`) is one 'paste' key: pasted text is no
    key press.
    """

    def __init__(self) -> None:
        """Start with nothing pending."""
        self._pending = ''
        self._pasting = False

    @property
    def pending(self) -> bool:
        """True while a sequence (or a paste) has begun and not ended."""
        return bool(self._pending) or self._pasting

    def feed(self, text: str) -> list[Key]:
        """The keys completed by `text`; an unfinished sequence at its end waits for more."""
        data, self._pending = self._pending + text, ''
        keys: list[Key] = []
        i = 0
        while i < len(data):
            if self._pasting:
                end = data.find(PASTE_END, i)
                if end < 0:  # keep only what may begin the end marker
                    self._pending = data[max(i, len(data) - len(PASTE_END) + 1):]
                    return keys
                self._pasting = False
                keys.append(Key('paste'))
                i = end + len(PASTE_END)
                continue
            if data[i] != ESC:
                keys.append(Key(data[i]))
                i += 1
                continue
            key, i = _sequence(data, i)
            if key is None:
                if len(data) - i > MAX_SEQUENCE:
                    keys.append(UNKNOWN)
                else:
                    self._pending = data[i:]
                return keys
            if key.name == 'paste_start':
                self._pasting = True
            elif key.name != 'paste_end':
                keys.append(key)
        return keys

    def flush(self) -> list[Key]:
        """Nothing more came: an unfinished sequence is the keys typed so far.

        A lone ESC is the Escape key and ESC x is Alt+x (what follows is decoded again); an
        unfinished paste goes on waiting for its end.
        """
        if self._pasting or not self._pending:
            return []
        data, self._pending = self._pending, ''
        if len(data) == 1:
            return [Key('escape')]
        return [Key(data[1], 'alt'), *self.feed(data[2:])]


def decode_keys(data: str) -> list[Key]:
    """The keys in `data`, as if nothing more came after it (see `KeyDecoder`)."""
    decoder = KeyDecoder()
    return decoder.feed(data) + decoder.flush()


#: Keys -> actions. Modifiers do not matter: Ctrl+Up is Up, Shift+w ('W') is w.
KEYS = {'w': 0, 'up': 0, 'a': 1, 'left': 1, 'd': 2, 'right': 2, 'e': 3, ' ': 3}
#: Keys that pass: Enter (\r in cbreak mode, \n from a pipe) and the keypad's Enter.
PASS_KEYS = ('\r', '\n', 'enter')
KEY_HELP = ('keys: w/Up move_forward, a/Left rotate_left, d/Right rotate_right, '
            'e/Space interact, Enter pass')


def key_answer(key: Key) -> tuple[int | None, bool]:
    """What `key` answers: (action, False), (None, True) for a pass, (None, False) if nothing."""
    name = key.name.lower() if len(key.name) == 1 else key.name
    if name in KEYS:
        return KEYS[name], False
    return None, name in PASS_KEYS


def parse_keys(data: str) -> tuple[int | None, bool]:
    """The first action or pass in `data`: (action, passed); (None, False) if neither."""
    for key in decode_keys(data):
        action, passed = key_answer(key)
        if action is not None or passed:
            return action, passed
    return None, False


#: Keys kept between two looks at the queue; older ones go first (all are stale anyway when
#: a question opens, and while one is open the first key answers it).
MAX_KEYS = 64
#: Reads `Console.ask` makes to take what the terminal holds before a question (4 KB each).
MAX_DRAIN_READS = 64


class Console:
    """A terminal read all the time, asked one question at a time.

    A reader thread takes every byte from the terminal as it arrives, so the terminal's
    input buffer never fills between questions (a full one stops the line discipline, and a
    Ctrl-C typed then would never become SIGINT), and decodes it into keys (`KeyDecoder`) in
    a bounded queue. A question drops the keys typed before it, then waits for one.

    Attributes:
        closed: True once the input has ended (or there is no terminal).
        keys_read: How many keys have been decoded so far, stale ones included.
    """

    def __init__(self, fd: int, out: TextIO) -> None:
        """Put the terminal `fd` (if it is one) into cbreak mode and start reading it."""
        self.fd, self.out = fd, out
        self.closed = False
        self._saved = None
        if os.isatty(fd):
            self._saved = termios.tcgetattr(fd)
            tty.setcbreak(fd)  # Ctrl-C still interrupts (ISIG stays on)
        self._keys: deque[Key] = deque(maxlen=MAX_KEYS)
        self._decoder = KeyDecoder()
        self._text = codecs.getincrementaldecoder('utf-8')('replace')
        self._stale = False
        self.keys_read = 0
        self._changed = threading.Condition()
        self._wake_read, self._wake_write = os.pipe()
        self._reader = threading.Thread(target=self._read_all, name='keyboard', daemon=True)
        self._reader.start()

    def _push(self, keys: list[Key]) -> None:
        self.keys_read += len(keys)
        if keys and self._stale:  # it began before the question: stale too
            keys, self._stale = keys[1:], False
        if keys:
            self._keys.extend(keys)
            self._changed.notify_all()

    def _read_ready(self, reads: int) -> None:
        """Take what the terminal holds now (at most `reads` reads); the lock is held.

        Both the reader and `ask` read, so each read follows a select that says there is
        something to read: a read never blocks with the lock held.
        """
        for _ in range(reads):
            try:
                if not select.select([self.fd], [], [], 0.0)[0]:
                    return
                data = os.read(self.fd, 4096)
            except BlockingIOError:
                return
            except (OSError, ValueError):  # the terminal hung up (EIO), or there is none
                data = b''
            if not data:
                self.closed = True
                self._push(self._decoder.feed(self._text.decode(b'', final=True))
                           + self._decoder.flush())
                self._changed.notify_all()
                return
            self._push(self._decoder.feed(self._text.decode(data)))

    def _read_all(self) -> None:
        while not self.closed:
            wait = ESC_TIMEOUT_S if self._decoder.pending else None
            try:
                ready = select.select([self.fd, self._wake_read], [], [], wait)[0]
            except (OSError, ValueError):
                ready = [self.fd]  # let the read say what is wrong
            if self._wake_read in ready:
                return
            with self._changed:
                if ready:
                    self._read_ready(1)
                else:  # the rest of a sequence did not come: it is what came so far
                    self._push(self._decoder.flush())

    def restore(self) -> None:
        """Stop reading and give the terminal its settings back."""
        if self._wake_write < 0:
            return
        os.write(self._wake_write, b'x')
        self._reader.join(1.0)
        if not self._reader.is_alive():  # else it may still select on them
            os.close(self._wake_read)
            os.close(self._wake_write)
            self._wake_write = -1
        if self._saved is not None:
            termios.tcsetattr(self.fd, termios.TCSADRAIN, self._saved)
            self._saved = None

    def ask(self, text: str, timeout_s: float) -> tuple[int | None, str]:
        """Show `text`, wait at most `timeout_s` for a key: (action, '') or (None, why)."""
        with self._changed:
            # Keys typed before the question are stale, also those the reader has not yet
            # taken from the terminal, and the one whose sequence has begun.
            self._read_ready(MAX_DRAIN_READS)
            self._keys.clear()
            self._stale = self._decoder.pending
        self.out.write(text)
        self.out.flush()
        deadline = time.monotonic() + timeout_s
        with self._changed:
            while True:
                while self._keys:
                    action, passed = key_answer(self._keys.popleft())
                    if passed:
                        return None, 'the person passed'
                    if action is not None:
                        return action, ''
                if self.closed:
                    return None, 'no person at the terminal (end of input)'
                left = deadline - time.monotonic()
                if left <= 0.0:
                    return None, f'no key pressed within {timeout_s:g} s'
                self._changed.wait(left)


class HumanAdviserNode(Node):
    """Answers RequestAdvice from a person's key press or from the teacher policy."""

    def __init__(self, console: Console | None = None) -> None:
        """Declare and check the parameters, create the services.

        Args:
            console: Where a person answers (human mode); default: stdin and stdout.

        Raises:
            ParameterError: If a parameter is invalid or the namespace names no adviser.
        """
        super().__init__('adviser_node')
        values = declare(self, PARAMETERS)
        fq = self.get_fully_qualified_name()
        namespace = self.get_namespace().rstrip('/')
        self.adviser_name = namespace.rsplit('/', 1)[-1]
        if not self.adviser_name:
            raise ParameterError(fq, '__ns', 'the adviser needs a namespace, its name (start '
                                 'it with --ros-args -r __ns:=/human)')
        if ROBOT_NAME.match(self.adviser_name):
            raise ParameterError(fq, '__ns', f"{self.adviser_name!r} is a robot's name; give "
                                 'the adviser another one (human, teacher, ...)')
        self.mode = values['mode']
        self.advisee = values['advisee']
        if self.advisee and not ROBOT_NAME.match(self.advisee):
            raise ParameterError(fq, 'advisee', f'{self.advisee!r} is not a robot name '
                                 '(robot_<i>)')
        if self.mode == 'human' and not self.advisee:
            raise ParameterError(fq, 'advisee', 'a person advises one robot: set advisee '
                                 '(for example -p advisee:=robot_0)')
        self.timeout_s = float(values['answer_timeout'])
        try:
            self.p_min = check_p_min(float(values['p_min']), N_ACTIONS)
        except ValueError as error:
            raise ParameterError(fq, 'p_min', str(error)) from None
        self.sensor_range = float(values['sensor_range'])
        self.teacher = TeacherPolicy(self.adviser_name, self.p_min)
        self.counts = {'answered': 0, 'unanswered': 0, 'refused': 0}
        self.carrying: bool | None = None
        self._why = ''
        claim_name(self)
        self.console = None
        if self.mode == 'human':
            self.console = console or Console(sys.stdin.fileno(), sys.stdout)
            parent = namespace.rsplit('/', 1)[0]
            self.create_subscription(ArenaState, f'{parent}/world/arena_state',
                                     self._on_arena, 10)
        self.create_service(RequestAdvice, 'request_advice', self._on_request_advice)
        self.create_service(GetExchangeStats, 'exchange_stats', self._on_exchange_stats)
        finish_parameters(self, [spec.name for spec in PARAMETERS])
        self.get_logger().info(
            f'{self.adviser_name} ready: mode {self.mode}, advising '
            f'{self.advisee or "any robot"}'
            + (f', {self.timeout_s:g} s to answer' if self.mode == 'human' else ''))

    def _on_arena(self, msg: ArenaState) -> None:
        index = int(self.advisee.split('_')[1])
        self.carrying = bool(msg.carrying[index]) if index < len(msg.carrying) else None

    def _question(self, requester: str, state: int, own: Sequence[float]) -> str:
        lines = [f'{requester} asks for advice (state {state}):',
                 *('  ' + line for line in describe_state(state, sensor_range=self.sensor_range,
                                                          carrying=self.carrying))]
        mine = preferred_action(own)
        if mine is not None:
            levels = ', '.join(f'{k:+.3f}' for k in own)
            lines.append(f'  {requester} prefers: {ACTION_NAMES[mine]} (K = {levels})')
        lines.append(f'  {KEY_HELP}; {self.timeout_s:g} s')
        return '\n'.join(lines) + '\n'

    def _advise(self, requester: str, state: int, own: Sequence[float]) -> Advice | None:
        if self.mode == 'teacher':
            return self.teacher.advise(state)
        if len(own) == 0:
            self._why = ("a person is asked only with the robot's own preference levels "
                         '(advisee_preferences); none were sent')
            return None
        action, why = self.console.ask(self._question(requester, state, own), self.timeout_s)
        if action is None:
            self._why = why
            self.console.out.write(f'  -> {why}: unavailable\n')
            self.console.out.flush()
            return None
        self.console.out.write(f'  -> advised {ACTION_NAMES[action]}\n')
        self.console.out.flush()
        return key_advice(action, N_ACTIONS, self.p_min)

    def _on_request_advice(self, request: RequestAdvice.Request,
                           response: RequestAdvice.Response) -> RequestAdvice.Response:
        requester = request.requester
        if self.advisee:
            team = [self.advisee]
        else:
            team = [requester] if ROBOT_NAME.match(requester) else []
        self._why = ''
        reply = answer_advice_request(
            own_name=self.adviser_name, team=team, n_states=N_STATES, n_actions=N_ACTIONS,
            requester=requester, state=request.state,
            advisee_preferences=request.advisee_preferences,
            advise=lambda state: self._advise(requester, state,
                                              list(request.advisee_preferences)))
        if reply.success:
            self.counts['answered'] += 1
        elif self._why and not request.advisee_preferences:
            self.counts['refused'] += 1
            reply = type(reply)(False, f'{self.adviser_name}: {self._why}', None)
        elif self._why:
            self.counts['unanswered'] += 1
            reply = type(reply)(False, f'{self.adviser_name}: {self._why}', None)
        else:
            self.counts['refused'] += 1
        return conversions.fill_advice_response(response, self.adviser_name, reply)

    def _on_exchange_stats(self, request: GetExchangeStats.Request,
                           response: GetExchangeStats.Response) -> GetExchangeStats.Response:
        response.adviser = self.adviser_name
        response.success = False
        response.error = (f'{self.adviser_name} ({self.mode}) takes no part in Advice '
                          'Exchange: it has no Q-table')
        return response

    def summary(self) -> str:
        """How the requests went, for the log at exit."""
        c = self.counts
        return (f'{self.adviser_name}: {c["answered"]} answered, {c["unanswered"]} unanswered '
                f'(unavailable), {c["refused"]} refused')

    def close(self) -> None:
        """Say how the requests went and give the terminal back."""
        # Printed: at a Ctrl-C the context is already shut down, rosout no longer takes logs.
        print(self.summary(), file=sys.stderr, flush=True)
        if self.console is not None:
            self.console.restore()


def main(args: list[str] | None = None) -> int:
    """Run the adviser until Ctrl-C or shutdown.

    Returns:
        0 after a clean stop, 2 when it refused to start (a bad parameter).
    """
    with NodeMain('human_adviser_node', args) as run:
        node = run.start(HumanAdviserNode)
        run.cleanup.append(node.close)
        executor = run.executors[0]
        executor.add_node(node)
        run.spin(executor)
    return run.code


if __name__ == '__main__':
    sys.exit(main())


__all__ = ['Console', 'HumanAdviserNode', 'Key', 'KeyDecoder', 'decode_keys', 'main',
           'parse_keys']
