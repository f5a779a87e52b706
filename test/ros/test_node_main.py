"""NodeMain's shutdown (nodes/running.py): what every node's `main` does on Ctrl-C.

A robot node died of SIGSEGV on Ctrl-C under load in CI (twice in one run, 2026-12-16). The
clean-up now shuts every executor down before any node is destroyed, leaves a node alone
whose spinning thread did not stop, ends the process at once (`os._exit`) when such a thread
outlives the clean-up instead of finalising the interpreter under it, and has faulthandler on,
so that a crash that remains shows every thread's stack.
"""

from __future__ import annotations

import signal
import sys
import textwrap
from pathlib import Path

import pytest

# A node with a second executor spun by a SpinThread (as robot_node's advice executor is). With
# STUCK=1 the thread is a registered one that never ends (a callback that never returns).
SCRIPT = textwrap.dedent("""
    import faulthandler, os, sys, threading
    from rclpy.node import Node
    from preference_advice_ros.nodes.running import NodeMain
    from preference_advice_ros.ros_backend.graph import SpinThread

    class Probe(Node):
        def __init__(self):
            super().__init__('probe_node')
            self.helper = Node('probe_helper', context=self.context,
                               start_parameter_services=False, enable_rosout=False)

        def destroy_node(self):
            # Every executor must be shut down before a node is destroyed.
            print('executors shut down at destroy:',
                  all(e._is_shutdown for e in RUN.executors), flush=True)
            super().destroy_node()

    def main():
        global RUN
        with NodeMain('probe_node', None) as run:
            RUN = run
            node = run.start(Probe, executors=2)
            executor, helper_executor = run.executors
            helper_executor.add_node(node.helper)
            spinner = SpinThread(helper_executor, node.helper, 'helper')
            spinner.start()
            stuck = threading.Event()
            if os.environ.get('STUCK') == '1':
                never = threading.Thread(target=stuck.wait, daemon=True, name='never')
                never.start()
                run.threads.append(never)
            run.threads.append(spinner.thread)
            run.cleanup.append(lambda: print('helper stopped:', spinner.stop(), flush=True))
            executor.add_node(node)
            print('faulthandler', faulthandler.is_enabled(), 'ready', flush=True)
            run.spin(executor)
        print('returned', run.code, flush=True)
        return run.code

    sys.exit(main())
""")


def _start(spawn_python, stuck: bool):  # noqa: ANN001, ANN202
    process = spawn_python('-c', SCRIPT, env={'STUCK': '1' if stuck else '0'})
    assert process.wait_for_line('faulthandler True ready', 60), process.output
    return process


def test_ctrl_c_shuts_every_executor_down_before_the_nodes_go(spawn_python):
    process = _start(spawn_python, stuck=False)
    process.popen.send_signal(signal.SIGINT)
    process.popen.send_signal(signal.SIGINT)  # twice, as under ros2 launch
    assert process.wait(timeout=30) == 0, process.output
    assert 'helper stopped: True' in process.output, process.output
    assert 'executors shut down at destroy: True' in process.output, process.output
    assert 'returned 0' in process.output  # the normal path: main returns
    assert 'did not stop in time' not in process.output


def test_a_thread_that_outlives_the_clean_up_ends_the_process_at_once(spawn_python):
    process = _start(spawn_python, stuck=True)
    process.popen.send_signal(signal.SIGINT)
    assert process.wait(timeout=30) == 0, process.output
    assert 'probe_node: thread(s) never did not stop in time' in process.output, process.output
    assert 'returned' not in process.output  # os._exit: no interpreter finalisation under it
    assert 'executors shut down at destroy' not in process.output  # nothing destroyed
    assert 'Fatal Python error' not in process.output


@pytest.mark.parametrize('start', ['console script', 'python -m'])
def test_ctrl_c_while_a_node_is_still_importing_ends_it_quietly(spawn_python, tmp_path, start):
    """`ros2 launch` (console scripts) or the team launcher (`python -m`) stops a team whose
    first node refused while the others still import (seconds under load): no
    KeyboardInterrupt traceback from the middle of an import, exit code 0."""
    if start == 'console script':  # what ros2 run and ros2 launch start
        command = [str(Path(sys.prefix) / 'bin' / 'robot_node')]
    else:
        command = ['-m', 'preference_advice_ros.nodes.robot_node']
    # -X importtime prints each import as it completes: the signal lands right after the
    # nodes package, while robot_node's own (slow) imports are still going on.
    process = spawn_python('-X', 'importtime', *command, '--ros-args', '-r', '__ns:=/robot_0',
                           '-p', 'robot_id:=0', env={'HOME': str(tmp_path)})
    assert process.wait_for_line(r'\|\s+preference_advice_ros\.nodes$', 60), process.output
    process.popen.send_signal(signal.SIGINT)
    assert process.wait(timeout=30) == 0, process.output
    assert 'Traceback' not in process.output and 'ready' not in process.output, process.output
