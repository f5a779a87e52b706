"""A process on a pseudo-terminal, typed into as a person types.

The process gets the pty's slave end as stdin, stdout and stderr (so it sees a terminal:
`isatty` is true and it may switch to cbreak mode) and as its controlling terminal, in a
session of its own (so a Ctrl-C typed becomes SIGINT, as at a person's terminal); the test
reads everything it prints from the master end and writes keys there. Every wait has a
timeout.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import re
import signal
import subprocess
import termios
import threading
import time
from collections.abc import Sequence
from pathlib import Path


def _control_stdin() -> None:
    """In the child, after setsid: make stdin (the pty) its controlling terminal.

    SIGINT gets its default disposition, as in a terminal's foreground job: a parent that
    ignores it (a background job's) would pass that on, and Python would not raise on it.
    """
    fcntl.ioctl(0, termios.TIOCSCTTY, 0)
    signal.signal(signal.SIGINT, signal.SIG_DFL)


class Terminal:
    """`args` running on a fresh pty; `wait_for`, `count`, `type`, `stop`."""

    def __init__(self, args: Sequence[str], env: dict[str, str] | None = None,
                 cwd: Path | None = None) -> None:
        master, slave = os.openpty()
        self._master = master
        try:
            self.popen = subprocess.Popen(list(args), stdin=slave, stdout=slave, stderr=slave,
                                          env=env, cwd=cwd, start_new_session=True,
                                          close_fds=True, preexec_fn=_control_stdin)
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

    def kill(self, timeout: float = 30.0) -> None:
        """SIGKILL whatever is left of the process group (workers too); reap the process."""
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.popen.pid, signal.SIGKILL)
        with contextlib.suppress(subprocess.TimeoutExpired):
            self.popen.wait(timeout)
        self._reader.join(timeout)
        with contextlib.suppress(OSError):
            os.close(self._master)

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
