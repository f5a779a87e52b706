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


@pytest.mark.live
def test_ctrl_c_shuts_every_executor_down_before_the_nodes_go(spawn_python):
    process = _start(spawn_python, stuck=False)
    process.popen.send_signal(signal.SIGINT)
    process.popen.send_signal(signal.SIGINT)  # twice, as under ros2 launch
    assert process.wait(timeout=30) == 0, process.output
    assert 'helper stopped: True' in process.output, process.output
    assert 'executors shut down at destroy: True' in process.output, process.output
    assert 'returned 0' in process.output  # not the node's own process (-c): main returns
    assert 'did not stop in time' not in process.output


@pytest.mark.live
def test_a_thread_that_outlives_the_clean_up_ends_the_process_at_once(spawn_python):
    process = _start(spawn_python, stuck=True)
    process.popen.send_signal(signal.SIGINT)
    assert process.wait(timeout=30) == 0, process.output
    assert 'probe_node: thread(s) never did not stop in time' in process.output, process.output
    assert 'returned' not in process.output  # os._exit: no interpreter finalisation under it
    assert 'executors shut down at destroy' not in process.output  # nothing destroyed
    assert 'Fatal Python error' not in process.output


@pytest.mark.live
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


# A node whose process also holds a thread it does not own, inside rclpy calls (a second
# context spun with short waits, never stopped): a library's thread, for example. Run as the
# node's own process (EXIT_AT_END=1, what a console script gets), the process ends right after
# the clean-up. Finalising the interpreter under that thread instead aborted it in 6 of 6 runs
# by hand (exit 134, "terminate called without an active exception", ros2/rclpy#1484): the
# robot's abort after a clean Ctrl-C in CI on 2026-12-16.
STRANGER = textwrap.dedent("""
    import os, sys, threading
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions
    from preference_advice_ros.nodes.running import NodeMain

    def main():
        with NodeMain('probe_node', None, exit_at_end=os.environ['EXIT_AT_END'] == '1') as run:
            node = run.start(lambda: Node('probe_node'))
            context = Context()
            rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
            stranger = Node('stranger', context=context, start_parameter_services=False,
                            enable_rosout=False)
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(stranger)

            def spin():
                while True:
                    executor.spin_once(timeout_sec=0.0005)

            threading.Thread(target=spin, daemon=True, name='stranger').start()
            if os.environ.get('FAIL') == '1':
                raise RuntimeError('a bug in the body')
            run.executors[0].add_node(node)
            print('ready', flush=True)
            run.spin(run.executors[0])
        print('returned', run.code, flush=True)
        return run.code

    sys.exit(main())
""")


@pytest.mark.live
def test_a_node_process_ends_after_its_clean_up_without_finalising_under_other_threads(
        spawn_python):
    process = spawn_python('-c', STRANGER, env={'EXIT_AT_END': '1'})
    assert process.wait_for_line('ready', 60), process.output
    process.popen.send_signal(signal.SIGINT)
    assert process.wait(timeout=30) == 0, process.output
    assert 'returned' not in process.output  # ended in NodeMain, not by the interpreter
    assert 'terminate called' not in process.output and 'Fatal' not in process.output


@pytest.mark.live
def test_a_node_process_that_fails_still_prints_the_traceback_and_exits_1(spawn_python):
    process = spawn_python('-c', STRANGER, env={'EXIT_AT_END': '1', 'FAIL': '1'})
    assert process.wait(timeout=60) == 1, process.output
    assert 'RuntimeError: a bug in the body' in process.output, process.output
    assert 'Traceback' in process.output and 'Fatal' not in process.output

