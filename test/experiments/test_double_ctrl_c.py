"""Ctrl-C typed twice into a terminal, as an impatient person does, stops the suite at once.

The command runs on a pseudo-terminal that is its controlling terminal, so the keys reach it
as they do from a person: the tty turns b'\\x03' into SIGINT for the whole foreground process
group (the command and its local cluster's workers). Every wait has a timeout.
"""

from __future__ import annotations

import re
import subprocess
import sys
import time
from pathlib import Path

import pytest
from terminal import Terminal

REPO = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow

#: Dask's exit hook closes a cluster left half-closed with a 10 s timeout: a stop that takes
#: this long waited for it. A clean close takes 1-3 s on the 2-core machine under load.
BOUND_S = 8.0


def test_two_ctrl_c_in_a_terminal_stop_the_suite_at_once(tmp_path, wait_until):
    out = tmp_path / 'quick'
    process = Terminal([sys.executable, '-m', 'preference_advice_ros.cli', 'experiments',
                        '--quick', '--exp', '1', '--trials', '15', '--jobs', '2',
                        '--out', str(out)], cwd=REPO)
    try:
        # Both workers are busy once a trial is complete: the cluster has work to close.
        wait_until(lambda: list(out.glob('exp1/trials/*/*.json')), 180, 'a completed trial')
        process.type('\x03')
        time.sleep(0.1)  # the gap between two key presses, not a wait for anything
        process.type('\x03')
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
