"""Thin rclpy adapters: convert messages, call the core, convert back.

Importing a node's modules takes seconds under load (rclpy, numba, pybullet), and a Ctrl-C in
that window (`ros2 launch` stopping a team whose first node refused, an impatient user) would
print a KeyboardInterrupt traceback from the middle of an import. When this process *is* a
node (a console script or `python -m preference_advice_ros.nodes.<node>`), a SIGINT before
`NodeMain` takes over ends it at once, quietly, with the code a Ctrl-C after the start gives
(0; 130 for the coordinator). Imported by anything else (the tests, the suite), it changes
nothing.
"""

import signal
import sys
import threading
from pathlib import Path

_NODES = {'robot_node': 0, 'world_node': 0, 'human_adviser_node': 0, 'coordinator_node': 130}


def _interrupted_while_importing(signum: int, frame: object) -> None:  # noqa: ARG001
    raise SystemExit(_NODES[Path(sys.argv[0]).stem])


if (sys.argv and Path(sys.argv[0]).stem in _NODES
        and threading.current_thread() is threading.main_thread()
        and signal.getsignal(signal.SIGINT) is signal.default_int_handler):
    signal.signal(signal.SIGINT, _interrupted_while_importing)
