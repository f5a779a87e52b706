"""Thin rclpy adapters: convert messages, call the core, convert back.

Importing a node's modules takes seconds under load (rclpy, numba, pybullet), and a Ctrl-C in
that window (`ros2 launch` stopping a team whose first node refused, an impatient user) would
print a KeyboardInterrupt traceback from the middle of an import, or be swallowed by a
library's bare `except:` and lost. When this process *is* a node (a console script, or
`python -m preference_advice_ros.nodes.<node>`), a SIGINT or SIGTERM before `NodeMain` takes
over is only recorded in `EARLY_SIGNALS`; `NodeMain` then stops the node before it starts,
quietly, with the code a Ctrl-C after the start gives. Imported by anything else (the tests,
the suite), this changes nothing.
"""

import signal
import sys
import threading
from pathlib import Path

_NODES = ('robot_node', 'world_node', 'human_adviser_node', 'coordinator_node')

#: Signals received while the node's modules were importing, in order.
EARLY_SIGNALS: list[int] = []


def this_node() -> str:
    """The node this process runs ('' if none): from `-m <module>` or the script's name."""
    argv = list(getattr(sys, 'orig_argv', []))
    if '-m' in argv[:-1]:  # sys.argv[0] is only '-m' while the packages import
        module = argv[argv.index('-m') + 1]
        return module.rsplit('.', 1)[-1] if module.startswith(f'{__name__}.') else ''
    return Path(sys.argv[0]).stem if sys.argv else ''


def _record(signum: int, frame: object) -> None:  # noqa: ARG001 - signal handler
    EARLY_SIGNALS.append(signum)


if (this_node() in _NODES and threading.current_thread() is threading.main_thread()
        and signal.getsignal(signal.SIGINT) is signal.default_int_handler):
    for _sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(_sig, _record)
