"""Issue 10: robots on one host, the world and the coordinator on another.

Two Linux network namespaces stand for two computers: each has only its own loopback and one
end of a veth pair (addresses on a private /24, multicast on, a route for 224.0.0.0/4), so
the robots, in the first, reach the world and the coordinator, in the second, only over that
link. Fast DDS is held to UDP (its shared-memory transport would otherwise join processes of
one machine behind the network's back), discovery at its default range (SUBNET). The run
completes and runs.csv equals the embedded run; the veth counters show the traffic crossed.

This test needs root (`ip netns`); it fails, saying why, where it cannot run: it never skips.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from ros_user import Shell, embedded_runs, no_tracebacks

pytestmark = [pytest.mark.live, pytest.mark.ros, pytest.mark.slow]

EXPERIMENT, TRIALS, RUNS, CAP, SEED = 2, 1, 2, 150, 31
ROBOT_TYPES = ['S-NR', 'F-NR', 'S-R', 'F-R']  # experiment 2's team, in robot order
PYTHON = sys.executable
CONFIG = Path(__file__).resolve().parents[2] / 'config'


def _ip(*args: str) -> None:
    result = subprocess.run(['ip', *args], capture_output=True, text=True, timeout=30)
    assert result.returncode == 0, f'ip {" ".join(args)}: {result.stderr.strip()}'


def _bytes(namespace: str, device: str, direction: str) -> int:
    path = f'/sys/class/net/{device}/statistics/{direction}_bytes'
    out = subprocess.run(['ip', 'netns', 'exec', namespace, 'cat', path], capture_output=True,
                         text=True, timeout=30, check=True)
    return int(out.stdout)


@pytest.fixture
def hosts() -> Iterator[dict[str, tuple[str, str]]]:
    """Two namespaces joined by a veth pair: {'robots': (ns, dev), 'world': (ns, dev)}."""
    # Fail, never skip: the issue asks for this test to run or to say why it cannot.
    assert os.geteuid() == 0, 'the multi-host test needs root (ip netns); run the suite as root'
    assert shutil.which('ip'), 'the multi-host test needs iproute2 (`ip`)'
    tag = f'{os.getpid() % 100000}'
    robots, world = f'pa_rob_{tag}', f'pa_wld_{tag}'
    dev_r, dev_w = f'pav_r{tag}', f'pav_w{tag}'
    subnet = f'10.{200 + os.getpid() % 50}.{os.getpid() % 250}'
    made: list[str] = []
    try:
        for namespace in (robots, world):
            _ip('netns', 'add', namespace)
            made.append(namespace)
        _ip('link', 'add', dev_r, 'type', 'veth', 'peer', 'name', dev_w)
        _ip('link', 'set', dev_r, 'netns', robots)
        _ip('link', 'set', dev_w, 'netns', world)
        for namespace, device, host in ((robots, dev_r, 1), (world, dev_w, 2)):
            _ip('-n', namespace, 'addr', 'add', f'{subnet}.{host}/24', 'dev', device)
            _ip('-n', namespace, 'link', 'set', device, 'up', 'multicast', 'on')
            _ip('-n', namespace, 'link', 'set', 'lo', 'up')
            _ip('-n', namespace, 'route', 'add', '224.0.0.0/4', 'dev', device)
        yield {'robots': (robots, dev_r), 'world': (world, dev_w)}
    finally:
        for namespace in made:  # deleting a namespace deletes its end of the veth pair
            subprocess.run(['ip', 'netns', 'delete', namespace], capture_output=True,
                           timeout=30)


def _node(namespace: str, module: str, args: list[str], env: dict, cwd: Path,
          name: str) -> Shell:
    command = ' '.join(['ip', 'netns', 'exec', namespace, PYTHON, '-m',
                        f'preference_advice_ros.nodes.{module}', '--ros-args', *args])
    return Shell(command, env, cwd, name)


def test_robots_on_another_host_equal_the_embedded_run(hosts, tmp_path: Path,
                                                       ros_domain_id: int):
    env = dict(os.environ, PYTHONUNBUFFERED='1', RCUTILS_LOGGING_BUFFERED_STREAM='0',
               ROS_DOMAIN_ID=str(ros_domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET',
               FASTDDS_BUILTIN_TRANSPORTS='UDPv4', HOME=str(tmp_path))
    (robots_ns, dev_r), (world_ns, dev_w) = hosts['robots'], hosts['world']
    files = ['--params-file', str(CONFIG / 'team.yaml')]
    shells = []
    try:
        world = _node(world_ns, 'world_node',
                      [*files, '-p', f'robot_types:=[{",".join(ROBOT_TYPES)}]'], env, tmp_path,
                      'world_node')
        shells.append(world)
        robots = []
        for i, robot_type in enumerate(ROBOT_TYPES):
            robots.append(_node(robots_ns, 'robot_node', [
                '-r', f'__ns:=/robot_{i}', *files, '-p', f'robot_id:={i}',
                '-p', f'robot_type:={robot_type}'], env, tmp_path, f'robot_{i}'))
            shells.append(robots[-1])
        world.wait_for_line(r'world ready', 120)
        for i, robot in enumerate(robots):
            robot.wait_for_line(rf'robot_{i} \(\S+\) ready', 120)
        before = _bytes(robots_ns, dev_r, 'tx') + _bytes(robots_ns, dev_r, 'rx')
        coordinator = _node(world_ns, 'coordinator_node', [
            '-p', f'experiments:=[{EXPERIMENT}]', '-p', f'trials:={TRIALS}',
            '-p', f'runs:={RUNS}', '-p', f'max_iterations:={CAP}', '-p', f'seed:={SEED}',
            '-p', f'out:={tmp_path / "ros"}'], env, tmp_path, 'coordinator_node')
        shells.append(coordinator)
        assert coordinator.wait(600) == 0, coordinator.output
        crossed = _bytes(robots_ns, dev_r, 'tx') + _bytes(robots_ns, dev_r, 'rx') - before
        peer = _bytes(world_ns, dev_w, 'rx')
    finally:
        for shell in shells:
            shell.stop()
    assert no_tracebacks(coordinator.output) == [], coordinator.output
    assert 'went unanswered' not in coordinator.output
    embedded = embedded_runs(tmp_path / 'embedded', [EXPERIMENT], trials=TRIALS, runs=RUNS,
                             max_iterations=CAP, seed=SEED)
    for name in ('runs.csv', 'relevance.csv'):
        ours = (tmp_path / 'ros' / f'exp{EXPERIMENT}' / name).read_bytes()
        assert ours == (embedded / f'exp{EXPERIMENT}' / name).read_bytes(), name
    # Every lockstep call and answer crossed the link: hundreds of kB at least.
    assert crossed > 200_000 and peer > 100_000, (crossed, peer)
