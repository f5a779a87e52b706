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
Every parameter is read-only. The callback waits for the key with `select` on the terminal
(with the timeout); no client call is made from it.
"""

from __future__ import annotations

import os
import select
import sys
import termios
import time
import tty
from collections.abc import Sequence
from typing import TextIO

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

#: Keys -> actions; arrows arrive as escape sequences.
KEYS = {'w': 0, '\x1b[A': 0, 'a': 1, '\x1b[D': 1, 'd': 2, '\x1b[C': 2, 'e': 3, ' ': 3}
PASS_KEYS = ('\r', '\n')
KEY_HELP = ('keys: w/Up move_forward, a/Left rotate_left, d/Right rotate_right, '
            'e/Space interact, Enter pass')


def parse_keys(data: str) -> tuple[int | None, bool]:
    """The first action or pass in `data`: (action, passed); (None, False) if neither."""
    i = 0
    while i < len(data):
        for sequence in ('\x1b[A', '\x1b[B', '\x1b[C', '\x1b[D'):
            if data.startswith(sequence, i):
                if sequence in KEYS:
                    return KEYS[sequence], False
                i += len(sequence)
                break
        else:
            char = data[i].lower()
            if char in KEYS:
                return KEYS[char], False
            if char in PASS_KEYS:
                return None, True
            i += 1
    return None, False


class Console:
    """A terminal for one question at a time: drop stale keys, ask, wait with a timeout."""

    def __init__(self, fd: int, out: TextIO) -> None:
        """Put the terminal `fd` (if it is one) into cbreak mode: keys arrive unbuffered."""
        self.fd, self.out = fd, out
        self.closed = False
        self._saved = None
        if os.isatty(fd):
            self._saved = termios.tcgetattr(fd)
            tty.setcbreak(fd)  # Ctrl-C still interrupts (ISIG stays on)

    def restore(self) -> None:
        """Give the terminal its settings back."""
        if self._saved is not None:
            termios.tcsetattr(self.fd, termios.TCSADRAIN, self._saved)
            self._saved = None

    def _drain(self) -> None:
        while not self.closed and select.select([self.fd], [], [], 0.0)[0]:
            if not os.read(self.fd, 1024):
                self.closed = True

    def ask(self, text: str, timeout_s: float) -> tuple[int | None, str]:
        """Show `text`, wait at most `timeout_s` for a key: (action, '') or (None, why)."""
        self._drain()
        self.out.write(text)
        self.out.flush()
        if self.closed:
            return None, 'no person at the terminal (end of input)'
        deadline = time.monotonic() + timeout_s
        pending = ''
        while True:
            left = deadline - time.monotonic()
            if left <= 0.0:
                return None, f'no key pressed within {timeout_s:g} s'
            if not select.select([self.fd], [], [], left)[0]:
                continue
            data = os.read(self.fd, 64)
            if not data:
                self.closed = True
                return None, 'no person at the terminal (end of input)'
            pending += data.decode('utf-8', 'replace')
            action, passed = parse_keys(pending)
            if passed:
                return None, 'the person passed'
            if action is not None:
                return action, ''
            if not pending.endswith(('\x1b', '\x1b[')):
                pending = ''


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


__all__ = ['HumanAdviserNode', 'main', 'parse_keys']
