"""`preference-advice bench ros`: the ROS team's speed and communication cost.

Prints `name: value` lines:

* advice round trip between two robot processes (RequestAdvice, a GraphClient in this process
  waiting on its client itself, the robot's advice executor answering): p50, p99;
* its floor, measured in the same run, alternating with it: a plain rclpy echo service in
  another process with the robot node's advice set-up (the service on a helper node spun by
  a SingleThreadedExecutor in a thread; the main node, idle, by a second one), answering the same
  RequestAdvice with a constant response of the same size: `floor.p50_ms`, and the ratios
  `advice_ratio_to_floor` (advice p50 / floor p50) and `iteration_ratio_to_floor` (one team
  iteration / floor p50), which hold across machines where milliseconds do not;
* team iterations per second: world + 4 robot processes + this process as coordinator,
  Preference Advice, topics published, over `--runs` runs of up to `--cap` iterations;
* the CPU all team processes use per iteration (`iteration_cpu_ms`, printed beside the
  floor's CPU per call, and split into coordinator, world and robots), and the lowest
  iteration ratio it allows on this machine's cores (`cpu_bound_iteration_ratio_to_floor`);
* messages and bytes per run (serialized CDR sizes): lockstep service calls of the
  coordinator, advice requests between robots, topic messages; and how the advice part falls
  over runs as the robots need less advice (the paper's communication-cost argument).

Numbers are noisy on a shared machine; rerun before quoting them.
"""

from __future__ import annotations

import argparse
import atexit
import os
import shutil
import statistics
import sys
import tempfile
import time
from collections.abc import Sequence

_CHECKPOINTS: list[str] = []


def _checkpoint_dir() -> str:
    """This run's own folder for the robots' checkpoints, removed when the bench ends."""
    if not _CHECKPOINTS:
        _CHECKPOINTS.append(tempfile.mkdtemp(prefix='pa-bench-ck-'))
        atexit.register(shutil.rmtree, _CHECKPOINTS[0], True)
    return _CHECKPOINTS[0]


def _process_cpu_seconds(pid: int) -> float:
    """CPU seconds (user + system, every thread) used so far by process `pid`.

    Read from /proc (Linux); a process that has ended counts 0.
    """
    try:
        with open(f'/proc/{pid}/stat', encoding='ascii') as handle:
            fields = handle.read().rpartition(')')[2].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')  # utime, stime


def _cpu_seconds(pids: Sequence[int]) -> float:
    """CPU seconds used so far by this process and `pids` (see `_process_cpu_seconds`)."""
    return time.process_time() + sum(_process_cpu_seconds(pid) for pid in pids)


def _percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def _echo_server(namespace: str) -> int:
    """The floor's server: RequestAdvice answered with a constant, robot_node's threads."""
    import rclpy
    from preference_advice_interfaces.srv import RequestAdvice
    from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.node import Node

    from preference_advice_ros.ros_backend.graph import SpinThread

    def echo(request: RequestAdvice.Request, response: RequestAdvice.Response
             ) -> RequestAdvice.Response:
        response.success = True
        response.adviser = 'echo'
        response.preferences = [0.0] * 4
        response.probabilities = [0.25] * 4
        return response

    rclpy.init()
    node = Node('echo', namespace=namespace)
    helper = Node('echo_advice', namespace=namespace)
    helper.create_service(RequestAdvice, 'request_advice', echo,
                          callback_group=MutuallyExclusiveCallbackGroup())
    helper_executor = SingleThreadedExecutor()
    helper_executor.add_node(helper)
    spinner = SpinThread(helper_executor, helper, 'advice')  # as robot_node spins its helper
    spinner.start()
    print('echo ready', flush=True)
    executor = SingleThreadedExecutor()
    try:
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        stopped = spinner.stop(timeout=2.0)
        executor.shutdown(timeout_sec=1.0)
        if stopped:
            helper.destroy_node()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _round_trip(samples: int) -> dict[str, dict[str, float]]:
    """Advice round trips to a robot and to the echo floor, alternating in blocks of 100."""
    from preference_advice_interfaces.srv import RequestAdvice

    from preference_advice_ros.ros_backend.graph import GraphClient
    from preference_advice_ros.ros_backend.processes import NodeProcess, robot_process, stop_all

    sink = open(os.devnull, 'w')  # noqa: SIM115
    echo_ns = f'/bench_echo{os.getpid()}'
    processes = [robot_process(i, 'S-NR', sink=sink,
                               params={'team_size': 2, 'checkpoint_dir': _checkpoint_dir()})
                 for i in range(2)]
    processes.append(NodeProcess('echo', 'preference_advice_ros.tools.bench',
                                 ['--serve-echo', echo_ns], sink=sink))
    targets = {'advice': '/robot_1/request_advice', 'floor': f'{echo_ns}/request_advice'}
    graph = GraphClient('bench_round_trip')
    times: dict[str, list[float]] = {name: [] for name in targets}
    # CPU of the client (this process) and the answering process, per call.
    answering = {'advice': [processes[1].pid], 'floor': [processes[2].pid]}
    cpu = {name: 0.0 for name in targets}
    try:
        missing = graph.wait_for([(RequestAdvice, t) for t in targets.values()], 60)
        if missing:
            raise RuntimeError(f'not up after 60 s: {missing}')
        request = RequestAdvice.Request(requester='robot_0', state=12345)
        for service in targets.values():
            for _ in range(100):  # warm up discovery and caches
                graph.call(RequestAdvice, service, request, 5.0)
        block = 100
        i = 0
        while i < samples:
            for name, service in targets.items():
                used = _cpu_seconds(answering[name])
                for k in range(i, min(samples, i + block)):
                    request.state = (k * 7919) % 625_000
                    start = time.perf_counter()
                    graph.call(RequestAdvice, service, request, 5.0)
                    times[name].append(time.perf_counter() - start)
                cpu[name] += _cpu_seconds(answering[name]) - used
            i += block
    finally:
        graph.close()
        stop_all(processes)
        sink.close()
    return {name: {'p50_ms': 1e3 * _percentile(values, 0.5),
                   'p99_ms': 1e3 * _percentile(values, 0.99),
                   'mean_ms': 1e3 * statistics.fmean(values),
                   'cpu_ms': 1e3 * cpu[name] / len(values)}
            for name, values in times.items()}


class _TopicCounter:
    """Counts messages and serialized bytes per run on the team's topics."""

    def __init__(self, node, prefix: str, robots: int) -> None:  # noqa: ANN001
        from preference_advice_interfaces.msg import (
            AdviceEvent,
            ArenaState,
            PreferenceVector,
            RunMetrics,
        )

        self.messages = 0
        self.bytes = 0
        topics = [(ArenaState, f'{prefix}/world/arena_state')]
        for i in range(robots):
            topics += [(PreferenceVector, f'{prefix}/robot_{i}/preference'),
                       (AdviceEvent, f'{prefix}/robot_{i}/advice_events')]
        topics.append((RunMetrics, f'{prefix}/run_metrics'))
        for msg_type, topic in topics:
            node.create_subscription(msg_type, topic, self._count, 1000, raw=True)

    def _count(self, data: bytes) -> None:
        self.messages += 1
        self.bytes += len(data)


def _team(runs: int, cap: int, seed: int, count: bool
          ) -> tuple[dict[str, float], list[dict[str, float]]]:
    from preference_advice_interfaces.srv import RequestAdvice
    from rclpy.serialization import serialize_message

    from preference_advice_ros.core.seeding import derive
    from preference_advice_ros.experiments import loop
    from preference_advice_ros.experiments.protocols import RobotSpec, TeamSpec
    from preference_advice_ros.ros_backend import backend
    from preference_advice_ros.ros_backend.graph import GraphClient
    from preference_advice_ros.ros_backend.processes import (
        NODE_MODULES,
        NodeProcess,
        ros_args,
        team_params_files,
    )

    names = tuple(f'robot_{i}' for i in range(4))
    robots = tuple(RobotSpec(n, 'S-NR', 'preference', derive(seed, 'robot', i),
                             tuple(m for m in names if m != n)) for i, n in enumerate(names))
    spec = TeamSpec((1, 'preference_advice', 0), robots, (), cap)
    prefix = f'/bench{os.getpid()}'
    sink = open(os.devnull, 'w')  # noqa: SIM115
    processes = [NodeProcess('world', NODE_MODULES['world_node'], ros_args(
        prefix, {'robot_types': ['S-NR'] * 4, 'max_iterations': cap},
        team_params_files('world')), sink=sink)]
    for i in range(4):
        processes.append(NodeProcess(f'robot_{i}', NODE_MODULES['robot_node'], ros_args(
            f'{prefix}/robot_{i}', {'robot_id': i, 'robot_type': 'S-NR', 'team_size': 4,
                                    'checkpoint_dir': _checkpoint_dir()},
            team_params_files('robot')), sink=sink))
    graph = GraphClient('bench_coordinator')
    # Counting costs the coordinator CPU (a serialization per call, a subscription per
    # topic), so speed is measured in a session without it; the runs are the same runs.
    counter = _TopicCounter(graph.node, prefix, 4) if count else None
    advice_pair = (len(serialize_message(RequestAdvice.Request(requester='robot_0')))
                   + len(serialize_message(RequestAdvice.Response(
                       success=True, adviser='robot_1', preferences=[0.0] * 4,
                       probabilities=[0.25] * 4))))
    per_run = []
    try:
        team, world = backend.RosBackend(graph, prefix).make_team_and_world(spec)
        graph.measure = count
        seconds = iterations = cpu = 0.0
        pids = [p.pid for p in processes]
        # CPU by part of the team: this process (the coordinator), the world, the robots.
        parts = {'coordinator': 0.0, 'world': 0.0, 'robots': 0.0}

        def by_part() -> dict[str, float]:
            return {'coordinator': time.process_time(),
                    'world': _process_cpu_seconds(pids[0]),
                    'robots': sum(_process_cpu_seconds(pid) for pid in pids[1:])}

        for run in range(runs):
            before = (graph.messages, graph.bytes, counter.messages if count else 0,
                      counter.bytes if count else 0)
            used = _cpu_seconds(pids)
            part_used = by_part()
            start = time.perf_counter()
            record = loop.run_once(team, world, run, loop.run_seed(seed, run), names, True)
            seconds += time.perf_counter() - start
            cpu += _cpu_seconds(pids) - used
            for part, value in by_part().items():
                parts[part] += value - part_used[part]
            iterations += record.iterations
            if count:
                time.sleep(0.2)  # let the last topic messages arrive before counting
            advice = sum(int(r.advice_requests) for r in team.last_end)
            unanswered = sum(int(r.unavailable_advice) for r in team.last_end)
            per_run.append({
                'iterations': record.iterations,
                'robot_steps': record.robot_steps,
                'advice_requested_share': record.advice_requested or 0.0,
                'lockstep_messages': graph.messages - before[0],
                'lockstep_bytes': graph.bytes - before[1],
                'advice_messages': 2 * advice - unanswered,
                'advice_bytes': advice * advice_pair,
                'topic_messages': counter.messages - before[2] if count else 0,
                'topic_bytes': counter.bytes - before[3] if count else 0,
            })
    finally:
        graph.close()
        from preference_advice_ros.ros_backend.processes import stop_all

        stop_all(processes)
        sink.close()
    return {'iterations_per_s': iterations / seconds,
            'cpu_ms_per_iteration': 1e3 * cpu / iterations,
            **{f'cpu_ms_per_iteration.{part}': 1e3 * value / iterations
               for part, value in parts.items()}}, per_run


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark and print `name: value` lines."""
    raw = list(sys.argv[1:] if argv is None else argv)
    if len(raw) == 2 and raw[0] == '--serve-echo':  # the floor's server process
        return _echo_server(raw[1])
    parser = argparse.ArgumentParser(prog='preference-advice bench ros', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--samples', type=int, default=2000,
                        help='round trips to the robot, and as many to the floor (default 2000)')
    parser.add_argument('--runs', type=int, default=5, help='team runs (default 5)')
    parser.add_argument('--cap', type=int, default=1000,
                        help='iteration cap of a team run (default 1000)')
    parser.add_argument('--seed', type=int, default=1, help='seed (default 1)')
    args = parser.parse_args(raw)
    if min(args.samples, args.runs, args.cap) < 1:
        parser.error('--samples, --runs and --cap must be >= 1')
    import contextlib

    import rclpy

    with contextlib.ExitStack() as stack:
        if not os.environ.get('ROS_DOMAIN_ID'):
            import domain_coordinator

            os.environ['ROS_DOMAIN_ID'] = str(stack.enter_context(
                domain_coordinator.domain_id()))
        os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        rclpy.init()
        try:
            trips = _round_trip(args.samples)
            trip, floor = trips['advice'], trips['floor']
            print(f'ros.advice_round_trip.p50_ms: {trip["p50_ms"]:.3f}')
            print(f'ros.advice_round_trip.p99_ms: {trip["p99_ms"]:.3f}')
            print(f'ros.advice_round_trip.mean_ms: {trip["mean_ms"]:.3f}')
            print(f'floor.p50_ms: {floor["p50_ms"]:.3f}')
            print(f'floor.p99_ms: {floor["p99_ms"]:.3f}')
            print(f'advice_ratio_to_floor: {trip["p50_ms"] / floor["p50_ms"]:.3f}')
            team, _ = _team(args.runs, args.cap, args.seed, count=False)
            print(f'ros.team4_preference_advice.iterations_per_s: '
                  f'{team["iterations_per_s"]:.1f}')
            iteration_ms = 1e3 / team['iterations_per_s']
            print(f'iteration_ratio_to_floor: {iteration_ms / floor["p50_ms"]:.3f}')
            # Where the iteration's time goes: CPU of every process of the team (world, four
            # robots, this coordinator) per iteration, against the floor's CPU per call
            # (client + server). On `cores` cores an iteration cannot take less than its CPU
            # / cores, so cpu_bound_iteration_ratio_to_floor is the lowest
            # iteration_ratio_to_floor this machine allows for this much work.
            cores = len(os.sched_getaffinity(0))
            print(f'floor.cpu_ms_per_call: {floor["cpu_ms"]:.3f}')
            print(f'iteration_cpu_ms: {team["cpu_ms_per_iteration"]:.3f}')
            for part in ('coordinator', 'world', 'robots'):
                print(f'iteration_cpu_ms.{part}: '
                      f'{team[f"cpu_ms_per_iteration.{part}"]:.3f}')
            print(f'ros.advice_round_trip.cpu_ms_per_call: {trip["cpu_ms"]:.3f}')
            print(f'ros.team4_preference_advice.cpu_ms_per_iteration: '
                  f'{team["cpu_ms_per_iteration"]:.3f}')
            print(f'iteration_cpu_ratio_to_floor_cpu: '
                  f'{team["cpu_ms_per_iteration"] / floor["cpu_ms"]:.2f}')
            print(f'cores: {cores}')
            print(f'cpu_bound_iteration_ratio_to_floor: '
                  f'{team["cpu_ms_per_iteration"] / cores / floor["p50_ms"]:.3f}')
            counted, per_run = _team(args.runs, args.cap, args.seed, count=True)
            print(f'ros.team4_preference_advice.iterations_per_s_while_counting: '
                  f'{counted["iterations_per_s"]:.1f}')
            for i, row in enumerate(per_run):
                total_messages = (row['lockstep_messages'] + row['advice_messages']
                                  + row['topic_messages'])
                total_bytes = row['lockstep_bytes'] + row['advice_bytes'] + row['topic_bytes']
                print(f'ros.run{i}.iterations: {row["iterations"]}')
                print(f'ros.run{i}.advice_requested_share: '
                      f'{row["advice_requested_share"]:.3f}')
                for key in ('lockstep_messages', 'lockstep_bytes', 'advice_messages',
                            'advice_bytes', 'topic_messages', 'topic_bytes'):
                    print(f'ros.run{i}.{key}: {row[key]}')
                print(f'ros.run{i}.messages: {total_messages}')
                print(f'ros.run{i}.bytes: {total_bytes}')
                print(f'ros.run{i}.advice_messages_per_robot_step: '
                      f'{row["advice_messages"] / max(1, row["robot_steps"]):.3f}')
            first, last = per_run[0], per_run[-1]
            ratio = ((last['advice_messages'] / max(1, last['robot_steps']))
                     / max(1e-9, first['advice_messages'] / max(1, first['robot_steps'])))
            print(f'ros.advice_messages_per_robot_step.last_over_first: {ratio:.3f}')
        finally:
            rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
