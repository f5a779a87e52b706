"""Ctrl-C typed twice into a terminal, as an impatient person does, stops the suite at once.

The command runs on a pseudo-terminal that is its controlling terminal, so the keys reach it
as they do from a person: the tty turns b'\\x03' into SIGINT for the whole foreground process
group (the command and its local cluster's workers). Every wait has a timeout.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import re
import signal
import subprocess
import sys
import termios
import threading
import time
from collections.abc import Sequence
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow

#: Dask's exit hook closes a cluster left half-closed with a 10 s timeout: a stop that takes
#: this long waited for it. A clean close takes 1-3 s on the 2-core machine under load.
BOUND_S = 8.0


def _controlling_terminal() -> None:
    """preexec_fn: a session of its own whose controlling terminal is the pty on stdin."""
    os.setsid()
    fcntl.ioctl(0, termios.TIOCSCTTY, 0)
    signal.signal(signal.SIGINT, signal.SIG_DFL)  # as from a terminal, not a background job


class PtyProcess:
    """`args` with a pty as stdin, stdout, stderr and controlling terminal."""

    def __init__(self, args: Sequence[str], cwd: Path) -> None:
        master, slave = os.openpty()
        self.master = master
        try:
            self.popen = subprocess.Popen(list(args), stdin=slave, stdout=slave, stderr=slave,
                                          cwd=cwd, close_fds=True,
                                          preexec_fn=_controlling_terminal)
        finally:
            os.close(slave)
        self.text = ''
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        while True:
            try:
                data = os.read(self.master, 4096)
            except OSError:  # EIO: the last slave end closed
                return
            if not data:
                return
            self.text += data.decode('utf-8', 'replace')

    def type(self, keys: bytes) -> None:
        """Type `keys` into the terminal."""
        os.write(self.master, keys)

    def kill(self) -> None:
        """SIGKILL the whole session's group, if anything is left; reap the command."""
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.popen.pid, signal.SIGKILL)
        with contextlib.suppress(subprocess.TimeoutExpired):
            self.popen.wait(30)
        self._reader.join(10)
        with contextlib.suppress(OSError):
            os.close(self.master)


def test_two_ctrl_c_in_a_terminal_stop_the_suite_at_once(tmp_path, wait_until):
    out = tmp_path / 'quick'
    process = PtyProcess([sys.executable, '-m', 'preference_advice_ros.cli', 'experiments',
                          '--quick', '--exp', '1', '--trials', '15', '--jobs', '2',
                          '--out', str(out)], REPO)
    try:
        # Both workers are busy once a trial is complete: the cluster has work to close.
        wait_until(lambda: list(out.glob('exp1/trials/*/*.json')), 180, 'a completed trial')
        process.type(b'\x03')
        time.sleep(0.1)  # the gap between two key presses, not a wait for anything
        process.type(b'\x03')
        typed = time.monotonic()
        try:
            code = process.popen.wait(BOUND_S)
        except subprocess.TimeoutExpired:
            pytest.fail(f'still running {BOUND_S:g} s after the second Ctrl-C; printed:\n'
                        f'{process.text}')
        took = time.monotonic() - typed
    finally:
        process.kill()
    text = process.text
    assert code == 130, text
    assert 'Traceback' not in text, text
    assert re.search(r'interrupted: \d+ of 45 jobs finished this time', text), text
    print(f'exited {took:.2f} s after the second Ctrl-C')
