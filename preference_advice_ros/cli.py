"""The `preference-advice` command: one entry point, one sub-command per job.

Sub-commands are imported lazily so that, for example, `bench core` works on a machine
without rclpy or pybullet.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Sequence

# command words -> (module, help). Each module has `main(argv: list[str] | None) -> int`.
COMMANDS: dict[tuple[str, ...], tuple[str, str]] = {
    ('experiments',): ('preference_advice_ros.experiments.cli', "run the paper's experiments"),
    ('study',): ('preference_advice_ros.experiments.study',
                 "study divergences: the paper vs the authors' code, option by option"),
    ('sweep',): ('preference_advice_ros.experiments.sweep', 'the experiments over a value grid'),
    ('publish',): ('preference_advice_ros.experiments.publish',
                   "copy a finished suite into docs/, rewrite the README's claims table"),
    ('render',): ('preference_advice_ros.world.render', 'draw the arena (Fig. 1)'),
    ('bench', 'core'): ('preference_advice_ros.core.bench', 'benchmark the learning core'),
    ('bench', 'world'): ('preference_advice_ros.world.bench', 'benchmark the arena'),
    ('bench', 'sensing'): ('preference_advice_ros.world.bench_sensing',
                           'compare the exact ray caster with pybullet, time both'),
    ('bench', 'experiments'): ('preference_advice_ros.experiments.bench',
                               'estimate the paper-scale suite time'),
    ('bench', 'ros'): ('preference_advice_ros.tools.bench', 'benchmark the ROS team'),
    ('bench', 'readme'): ('preference_advice_ros.bench',
                          "rerun the benchmarks, rewrite the README's performance section"),
    ('team',): ('preference_advice_ros.ros_backend.team', 'start world, robots and coordinator'),
    ('monitor',): ('preference_advice_ros.tools.monitor', "watch the team's topics live"),
    ('ask',): ('preference_advice_ros.tools.ask', 'ask a robot for advice by hand'),
    ('demo',): ('preference_advice_ros.tools.demo', 'two robot processes exchange advice'),
    ('human',): ('preference_advice_ros.tools.human', 'advise a robot yourself (or the teacher)'),
    ('view',): ('preference_advice_ros.tools.view', 'draw the running team live (or GIF/PNGs)'),
}


def _usage() -> str:
    lines = ['usage: preference-advice <command> [options]', '', 'commands:']
    for words, (_, text) in COMMANDS.items():
        lines.append(f'  {" ".join(words):<16} {text}')
    return '\n'.join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Dispatch to a sub-command.

    Args:
        argv: The arguments after the program name; defaults to `sys.argv[1:]`.

    Returns:
        The sub-command's exit code.
    """
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ('-h', '--help'):
        print(_usage())
        return 0 if args else 2
    for words, (module_name, _) in sorted(COMMANDS.items(), key=lambda kv: -len(kv[0])):
        if tuple(args[: len(words)]) == words:
            module = importlib.import_module(module_name)
            return int(module.main(args[len(words):]) or 0)
    print(f'preference-advice: unknown command {" ".join(args[:2])!r}\n\n{_usage()}',
          file=sys.stderr)
    return 2


if __name__ == '__main__':
    sys.exit(main())
