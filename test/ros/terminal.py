"""A process on a pseudo-terminal, typed into as a person types (issue 15's headless tests).

The process gets the pty's slave end as stdin, stdout and stderr (so it sees a terminal:
`isatty` is true and it may switch to cbreak mode) and as its controlling terminal, in a
session of its own (so a Ctrl-C typed becomes SIGINT, as at a person's terminal); the test
reads everything it prints from the master end and writes keys there. Every wait has a
timeout.
"""

from __future__ import annotations

import fcntl
import os
import re
import signal
import subprocess
import termios
import threading
import time
from collections.abc import Sequence


def _control_stdin() -> None:
    """In the child, after setsid: make stdin (the pty) its controlling terminal."""
    fcntl.ioctl(0, termios.TIOCSCTTY, 0)


class Terminal:
    """`args` running on a fresh pty; `wait_for`, `count`, `type`, `stop`."""

    def __init__(self, args: Sequence[str], env: dict[str, str]) -> None:
        master, slave = os.openpty()
        self._master = master
        try:
            self.popen = subprocess.Popen(list(args), stdin=slave, stdout=slave, stderr=slave,
                                          env=env, start_new_session=True, close_fds=True,
                                          preexec_fn=_control_stdin)
        finally:
            os.close(slave)
        self._text = ''
        self._changed = threading.Condition()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        while True:
            try:
                data = os.read(self._master, 4096)
            except OSError:  # EIO: every slave end is closed (the process has exited)
                data = b''
            with self._changed:
                if not data:
                    self._changed.notify_all()
                    return
                self._text += data.decode('utf-8', 'replace').replace('\r\n', '\n')
                self._changed.notify_all()

    @property
    def text(self) -> str:
        """Everything printed so far."""
        with self._changed:
            return self._text

    def count(self, pattern: str) -> int:
        """How many times `pattern` (a regex) has been printed so far."""
        return len(re.findall(pattern, self.text))

    def wait_for(self, pattern: str, timeout: float, times: int = 1) -> str:
        """Wait until `pattern` has been printed `times` times; return the text.

        Raises:
            TimeoutError: After `timeout` seconds, with what was printed.
        """
        deadline = time.monotonic() + timeout
        with self._changed:
            while len(re.findall(pattern, self._text)) < times:
                left = deadline - time.monotonic()
                if left <= 0 or (self.popen.poll() is not None and not self._reader.is_alive()):
                    raise TimeoutError(f'{pattern!r} x{times} not printed within {timeout:g} s '
                                       f'(exit {self.popen.poll()}); printed:\n{self._text}')
                self._changed.wait(min(left, 0.1))
            return self._text

    def type(self, keys: str) -> None:
        """Type `keys` (as bytes reach a terminal; chr(3) is Ctrl-C)."""
        data = keys.encode()
        while data:  # a full pty takes part of a write
            data = data[os.write(self._master, data):]

    def stop(self, timeout: float = 20.0) -> int:
        """Ctrl-C (SIGINT to the process group), then SIGKILL after `timeout`; the exit code."""
        if self.popen.poll() is None:
            try:
                os.killpg(self.popen.pid, signal.SIGINT)
                self.popen.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(self.popen.pid, signal.SIGKILL)
                self.popen.wait(timeout)
            except ProcessLookupError:
                pass
        self._reader.join(timeout)
        os.close(self._master)
        return self.popen.returncode
