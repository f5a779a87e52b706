"""`preference-advice bench readme`: rerun the benchmarks and rewrite the README's numbers.

Runs `bench world`, `bench core`, `bench experiments` and (unless `--no-ros`) `bench ros`,
each in its own process exactly as on the command line, reads their `name: value` lines and
replaces the README's performance section between the markers

    <!-- performance:begin -->  ...  <!-- performance:end -->

with the machine's facts and each benchmark's ratio to the floor it measured in the same run
(ratios travel between machines, microseconds do not). The README is written atomically;
nothing is written if a benchmark fails.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import subprocess
import sys
from collections.abc import Sequence
from importlib import metadata
from pathlib import Path

from preference_advice_ros.atomic import atomic_write_bytes

BEGIN = '<!-- performance:begin -->'
END = '<!-- performance:end -->'
README = Path(__file__).resolve().parents[1] / 'README.md'


def run_bench(words: Sequence[str], timeout: float = 3600.0) -> dict[str, str]:
    """Run `preference-advice bench <words>` in a new process; its `name: value` lines.

    Raises:
        RuntimeError: If it fails, naming the command and the end of its output.
    """
    command = [sys.executable, '-m', 'preference_advice_ros.cli', 'bench', *words]
    done = subprocess.run(command, capture_output=True, text=True, timeout=timeout,
                          check=False)
    if done.returncode != 0:
        raise RuntimeError(f'{" ".join(command[2:])} failed ({done.returncode}): '
                           f'{(done.stdout + done.stderr)[-2000:]}')
    values = {}
    for line in done.stdout.splitlines():
        name, sep, value = line.partition(': ')
        if sep and ' ' not in name:
            values[name] = value
    return values


def machine() -> dict[str, str]:
    """What the numbers were measured on."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path('/proc/cpuinfo').read_text(encoding='utf-8').splitlines():
            if line.startswith('model name'):
                cpu = line.split(':', 1)[1].strip()
                break
    except OSError:
        pass
    cores = len(os.sched_getaffinity(0)) if hasattr(os, 'sched_getaffinity') else os.cpu_count()
    versions = []
    for name in ('pybullet', 'numba', 'numpy'):
        try:
            versions.append(f'{name} {metadata.version(name)}')
        except metadata.PackageNotFoundError:
            pass
    load = ', '.join(f'{v:.1f}' for v in os.getloadavg()) if hasattr(os, 'getloadavg') else '?'
    return {'cpu': cpu, 'cores': str(cores),
            'python': f'{platform.python_implementation()} {platform.python_version()}',
            'versions': ', '.join(versions), 'load': load,
            'date': datetime.date.today().isoformat()}


def section(facts: dict[str, str], world: dict[str, str], core: dict[str, str],
            experiments: dict[str, str], ros: dict[str, str] | None) -> str:
    """The performance section's Markdown (between the markers)."""
    def row(bench: str, name: str, value: str, floor: str, goal: str) -> str:
        return f'| `{bench}` | `{name}` | {value} | {floor} | {goal} |'

    lines = [
        f'Measured with `preference-advice bench readme` on {facts["date"]}: '
        f'{facts["cpu"]}, {facts["cores"]} cores, {facts["python"]}, {facts["versions"]}; '
        f'load average at the end {facts["load"]} (the machine is shared: absolute times '
        'drift by 1.5x within an hour, the ratios much less).',
        '',
        'Every benchmark measures its floor in the same run and prints the ratio to it:',
        '',
        '| benchmark | ratio | measured | floor, measured in the same run | goal |',
        '|---|---|---:|---|---:|',
        row('bench world', 'ratio_to_floor', world['ratio_to_floor'],
            f"3 rays per robot-step in a bare pybullet scene with the arena's bodies: "
            f'{world["floor.us_per_robot_step"]} µs (arena {world["us_per_robot_step"]} µs)',
            '<= 1.5'),
        row('bench world', 'ratio_to_sphere_floor', world['ratio_to_sphere_floor'],
            f'the same with spheres (`arena.body_shape: sphere`): '
            f'{world["floor_spheres.us_per_robot_step"]} µs', ''),
        row('bench experiments', 'ratio_to_floor', experiments['ratio_to_floor'],
            f'the arena floor: {experiments["floor.us_per_robot_step"]} µs per robot-step '
            f'(runner {experiments["us_per_robot_step"]} µs per robot-step of CPU)', '<= 2.0'),
        row('bench core', 'accept_all_ratio_to_update', core['accept_all_ratio_to_update'],
            f'the learning update: {core["learning_update_us"]} µs (accept-all decision '
            f'{core["advised_decision_3_advisers_accept_all_us"]} µs)', '<= 4'),
        row('bench core', 'advised_ratio_to_update', core['advised_ratio_to_update'],
            f'the same (advised decision {core["advised_decision_3_advisers_us"]} µs)', ''),
    ]
    if ros is not None:
        lines += [
            row('bench ros', 'advice_ratio_to_floor', ros['advice_ratio_to_floor'],
                f'a plain rclpy echo service between two processes, same executors: '
                f'p50 {ros["floor.p50_ms"]} ms (advice p50 '
                f'{ros["ros.advice_round_trip.p50_ms"]} ms)', '<= 1.2'),
            row('bench ros', 'iteration_ratio_to_floor', ros['iteration_ratio_to_floor'],
                f'the same (team of 4: '
                f'{ros["ros.team4_preference_advice.iterations_per_s"]} iterations/s)', '<= 3'),
            row('bench ros', 'cpu_bound_iteration_ratio_to_floor',
                ros['cpu_bound_iteration_ratio_to_floor'],
                'the lowest iteration ratio this machine allows: the CPU per '
                f'iteration ({ros["ros.team4_preference_advice.cpu_ms_per_iteration"]} ms, '
                f'world + 4 robots + coordinator) / {ros["cores"]} cores, against the floor',
                ''),
        ]
    minutes = experiments['suite_minutes_estimate']
    lines += [
        '',
        f"The paper-scale suite would take about {minutes} minutes on this machine's "
        f'{experiments["cores"]} cores (`suite_minutes_estimate`: '
        f'{float(experiments["suite_robot_steps_estimate"]) / 1e6:.1f} million robot-steps, '
        f'from {experiments["suite_robot_steps_source"]}, at the sample\'s '
        f'{experiments["robot_steps_per_cpu_second"]} robot-steps per CPU second). The arena '
        f"casts every iteration's rays in one batch; pybullet takes "
        f'{float(world["pybullet_share"]):.0%} of an arena step, the compiled rules, rewards '
        f'and state codes (world/kernels.py) and the Python around them the rest.',
    ]
    return '\n'.join(lines)


def replace_section(text: str, body: str, begin: str = BEGIN, end: str = END) -> str:
    """`text` with the part between the markers `begin` and `end` replaced by `body`.

    Raises:
        ValueError: If the markers are missing or out of order.
    """
    start = text.find(begin)
    stop = text.find(end)
    if start < 0 or stop < start:
        raise ValueError(f'the README has no {begin} ... {end} section')
    return text[:start + len(begin)] + '\n' + body + '\n' + text[stop:]


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmarks and rewrite the README's performance section."""
    parser = argparse.ArgumentParser(prog='preference-advice bench readme',
                                     description=__doc__.splitlines()[0])
    parser.add_argument('--readme', type=Path, default=README, help='the README to rewrite')
    parser.add_argument('--no-ros', action='store_true', help='skip `bench ros`')
    parser.add_argument('--quick', action='store_true',
                        help='short runs of each benchmark (noisier ratios)')
    args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    text = args.readme.read_text(encoding='utf-8')
    replace_section(text, '')  # refuse early, before minutes of benchmarks
    quick = args.quick
    world = run_bench(['world', '--iterations', '10000' if quick else '50000'])
    core = run_bench(['core'] + (['--batches', '5'] if quick else []))
    experiments = run_bench(['experiments', '--runs', '2' if quick else '10'])
    ros = None if args.no_ros else run_bench(
        ['ros'] + (['--samples', '500', '--runs', '2'] if quick else []))
    body = section(machine(), world, core, experiments, ros)
    atomic_write_bytes(args.readme, replace_section(text, body).encode('utf-8'))
    print(f'wrote the performance section of {args.readme}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
