"""`preference-advice bench experiments`: the runner's speed and the suite's expected time.

    preference-advice bench experiments [--runs R] [--from DIR ...]

Runs one trial of R runs of every computed condition (embedded, in this process) and prints
`name: value` lines: robot-steps per CPU second per condition and overall, measured against
the floor of the arena's ray batches (world/bench.py, measured in the same run before and
after the sample: `floor.us_per_robot_step`, `ratio_to_floor`), and the time the paper-scale
suite would take on this machine's cores (`suite_minutes_estimate`). A trial's start-up
(building the team and the arena, loading experts, closing them) is measured apart, by
building and closing every sampled trial's backend once more (`startup_cpu_seconds_per_trial`):
`ratio_to_floor` is the stepping alone, `ratio_to_floor_with_startup` the trials' whole CPU
time, and the suite's estimate adds one start-up per paper-scale job. The suite's robot-steps
are measured ones: the trial files of the folders given with `--from` (paper-scale runs with
the default seed, complete or partial, e.g. `--exp 1 --trials 1`), else the `robot_steps_computed`
of a committed paper-scale manifest (docs/results/**/manifest*.json) with the same settings
that computed every job; only without either, the R-run sample scaled to the paper's run
counts (an upper bound: later runs are shorter). `suite_robot_steps_source` says which.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from preference_advice_ros.core.interfaces import Adviser
from preference_advice_ros.experiments import loop, results
from preference_advice_ros.experiments.options import Plan, SuiteOptions
from preference_advice_ros.experiments.protocols import RobotRun
from preference_advice_ros.experiments.settings import Settings, load_settings
from preference_advice_ros.experiments.suite import plan, run_suite


def _position(the_plan: Plan, exp: int, name: str) -> int:
    """A condition's index in its experiment (names of expert levels depend on settings)."""
    return [c.name for c in the_plan.experiments[exp].conditions].index(name)


def _suite_robot_steps(paper: Settings, sources: Sequence[Path],
                       sample: dict[tuple[int, int], float]) -> tuple[float, float]:
    """Robot-steps of the whole paper-scale suite and the share of it measured exactly.

    A trial found in a `sources` folder (same seed and settings) counts exactly; a missing
    trial counts as the mean of its condition's trials found there, else as the R-run
    sample scaled to the paper's runs (an upper bound: later runs are shorter).
    """
    found: dict[tuple[int, str], list[float]] = {}
    plans = [plan(SuiteOptions(paper, (1, 2, 3, 4, 5), source)) for source in sources]
    for the_plan in plans:
        for (exp, name, _), job in the_plan.trial_jobs.items():
            data = results.read_trial(Path(job.path), job.fingerprint)
            if data is not None:
                found.setdefault((exp, name), []).append(data['robot_steps'])
        for (robot_type, _), expert in the_plan.expert_jobs.items():
            meta = results.read_json(Path(expert.directory) / 'meta.json')
            if meta is not None and meta.get('fingerprint') == expert.fingerprint:
                found.setdefault((0, robot_type), []).append(meta['robot_steps'])
    reference = plan(SuiteOptions(paper, (1, 2, 3, 4, 5), Path('unused')))
    total = exact = 0.0
    for (exp, name, _), job in reference.trial_jobs.items():
        values = found.get((exp, name))
        if values:
            total += sum(values) / len(values)
            exact += sum(values) / len(values)
        else:
            total += sample[(exp, _position(reference, exp, name))] * job.runs
    for (robot_type, _), expert in reference.expert_jobs.items():
        values = found.get((0, robot_type))
        if values:
            total += sum(values) / len(values)
            exact += sum(values) / len(values)
        else:
            total += sample[(3, 0)] * expert.runs  # one robot without advice (exp 3 no_advice)
    return total, exact / total if total else 0.0


class _NullStep:
    __slots__ = ('states', 'rewards', 'done', 'finished', 'truncated', 'iteration')
    # As `StepOutcome` declares them (its attributes are settable, hence invariant).
    states: Sequence[int]
    rewards: Sequence[float]
    done: Sequence[bool]
    finished: bool
    truncated: bool
    iteration: int

    def __init__(self, n: int) -> None:
        self.states, self.rewards, self.done = [0] * n, [1.0] * n, [False] * n
        self.finished = self.truncated = False
        self.iteration = 0


class _NullWorld:
    """A world that costs nothing: the loop's own overhead is all that is left."""

    def __init__(self, n: int, cap: int) -> None:
        self.n, self.cap, self.i = n, cap, 0
        self.result = _NullStep(n)

    def reset(self, seed: int) -> list[int]:
        self.i = 0
        self.result.truncated = False
        return [0] * self.n

    def step(self, actions: Sequence[int | None]) -> _NullStep:
        self.i += 1
        self.result.truncated = self.i >= self.cap
        return self.result

    def metrics(self) -> Any:
        from types import SimpleNamespace

        return SimpleNamespace(iterations=self.i, effort=[self.i] * self.n,
                               reward=[float(self.i)] * self.n)

    def close(self) -> None:
        pass


class _NullTeam:
    """A team of four robots that decide in no time."""

    def __init__(self, n: int) -> None:
        self.actions: list[int | None] = [0] * n
        self.n = n

    def begin_run(self, run: int) -> None:
        pass

    def learn(self, states: Sequence[int], rewards: Sequence[float],
              done: Sequence[bool]) -> None:
        pass

    def act(self, states: Sequence[int], done: Sequence[bool]) -> list[int | None]:
        return self.actions

    def end_run(self, states: Sequence[int], rewards: Sequence[float],
                done: Sequence[bool]) -> list[RobotRun]:
        return [RobotRun(1, 0, 0, 0.0)] * self.n

    def close(self) -> None:
        pass


def loop_overhead_seconds(iterations: int = 200_000) -> float:
    """Seconds per iteration spent in the runner's loop itself (null team and world)."""
    names = tuple(f'robot_{i}' for i in range(4))
    team, world = _NullTeam(4), _NullWorld(4, 4000)
    start = time.perf_counter()
    loop.run_trial(team, world, 1, max(1, iterations // 4000), names, True)
    return (time.perf_counter() - start) / (max(1, iterations // 4000) * 4000)


def team_overhead_seconds(iterations: int = 200_000) -> float:
    """Seconds per iteration in the embedded team's two phases around 4 no-op agents."""
    from preference_advice_ros.experiments.backends import EmbeddedTeam

    team = EmbeddedTeam.__new__(EmbeddedTeam)  # only the phase wrappers, no real agents

    def learn(state: int, reward: float | None, terminal: bool) -> None:
        pass

    def act(state: int, advisers: Sequence[Adviser] = ()) -> int:
        return 0

    team._learns = [learn] * 4
    team._acts = [(act, [])] * 4
    team._act_calls = [act] * 4
    team.advisers = [[]] * 4
    states, rewards, done = [0] * 4, [0.0] * 4, [False] * 4
    start = time.perf_counter()
    for _ in range(iterations):
        team.learn(states, rewards, done)
        team.act(states, done)
    return (time.perf_counter() - start) / iterations


def committed_suite_robot_steps(paper: Settings, root: Path | None = None
                                ) -> tuple[float, Path] | None:
    """Robot-steps of a committed paper-scale suite run with `paper`'s settings, and its file.

    A manifest counts if its settings equal `paper`'s, it ran all five experiments, and it
    either computed every job itself or records `all_jobs` over every job of the suite (a run
    resumed over several invocations).
    """
    root = root or Path(__file__).resolve().parents[2] / 'docs' / 'results'
    wanted = json.loads(json.dumps(paper.as_dict()))  # tuples as lists, as in the files
    for path in sorted(root.glob('**/manifest*.json')):
        try:
            manifest = json.loads(path.read_text(encoding='utf-8'))
        except (OSError, ValueError):
            continue
        if manifest.get('settings') != wanted or manifest.get('experiments') != [1, 2, 3, 4, 5]:
            continue
        totals = manifest.get('all_jobs') or {}
        if totals.get('robot_steps') and totals.get('jobs') == (
                manifest.get('jobs_computed', 0) + manifest.get('jobs_kept', 0)):
            return float(totals['robot_steps']), path
        if manifest.get('jobs_kept') == 0 and manifest.get('robot_steps_computed'):
            return float(manifest['robot_steps_computed']), path
    return None


def startup_cpu_seconds(the_plan: Plan) -> list[float]:
    """CPU seconds to build and close each trial's backend (its team and arena).

    As a trial job does around its runs; experts are loaded from the plan's folder.
    """
    from preference_advice_ros.experiments import backends, jobs

    seconds = []
    for _, job in sorted(the_plan.trial_jobs.items()):
        start = time.process_time()
        team, world = backends.get_backend(job.backend)(jobs.team_spec(job))
        team.close()
        world.close()
        seconds.append(time.process_time() - start)
    return seconds


def _floor_us() -> float:
    from preference_advice_ros.world.bench import floor_us_per_robot_step

    return floor_us_per_robot_step(iterations=4000)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark; print `name: value` lines."""
    p = argparse.ArgumentParser(prog='preference-advice bench experiments',
                                description=__doc__.splitlines()[0])
    p.add_argument('--runs', type=int, default=10, help='runs per sampled trial (default 10)')
    p.add_argument('--from', dest='sources', type=Path, nargs='*', default=[],
                   help='results folders of (partial) paper-scale runs with the default seed: '
                        "their trials give the suite's robot-steps")
    args = p.parse_args(list(sys.argv[1:] if argv is None else argv))
    paper = load_settings()
    sample_settings = paper.replace(trials=1, runs_team=args.runs, runs_single=args.runs,
                                    expert_runs=(1, 2, max(3, args.runs)))
    floor_before = _floor_us()
    with tempfile.TemporaryDirectory(prefix='pa-bench-') as tmp:
        options = SuiteOptions(sample_settings, (1, 2, 3, 4, 5), Path(tmp), 1, outputs=False)
        result = run_suite(options, on_message=lambda text: None)
        the_plan = plan(options)
        per_run: dict[tuple[int, int], float] = {}
        steps = cpu = 0.0
        for (exp, name, _), job in sorted(the_plan.trial_jobs.items()):
            data = results.read_trial(Path(job.path), job.fingerprint)
            assert data is not None, f'{job.path}: the suite has just written it'
            per_run[(exp, _position(the_plan, exp, name))] = data['robot_steps'] / job.runs
            steps += data['robot_steps']
            cpu += data['cpu_seconds']
            print(f'robot_steps_per_cpu_second[exp{exp}/{name}]: '
                  f'{data["robot_steps"] / data["cpu_seconds"]:.0f}')
        startups = startup_cpu_seconds(the_plan)  # the experts' files are still there
    startup = sum(startups) / len(startups)
    floor = 0.5 * (floor_before + _floor_us())
    rate = steps / (cpu - sum(startups))  # the stepping alone
    rate_with_startup = steps / cpu
    cores = len(os.sched_getaffinity(0)) if hasattr(os, 'sched_getaffinity') else os.cpu_count()
    total, measured = _suite_robot_steps(paper, args.sources, per_run)
    source = 'from: ' + ' '.join(str(s) for s in args.sources) if measured > 0 else ''
    committed = None if args.sources else committed_suite_robot_steps(paper)
    if committed is not None:
        total, measured = committed[0], 1.0
        repo = Path(__file__).resolve().parents[2]
        where = committed[1].relative_to(repo) if committed[1].is_relative_to(repo) else (
            committed[1])
        source = f'the committed manifest {where}'
    print(f'robot_steps_per_cpu_second: {rate:.0f}')
    print(f'us_per_robot_step: {1e6 / rate:.2f}')
    print(f'floor.us_per_robot_step: {floor:.2f}')
    print(f'ratio_to_floor: {(1e6 / rate) / floor:.3f}')
    print(f'startup_cpu_seconds_per_trial: {startup:.3f}')
    print(f'startup_cpu_seconds_range: {min(startups):.3f}..{max(startups):.3f}')
    print(f'ratio_to_floor_with_startup: {(1e6 / rate_with_startup) / floor:.3f}')
    overhead = loop_overhead_seconds() + team_overhead_seconds()
    print(f'runner_us_per_iteration_4_robots: {overhead * 1e6:.2f}')
    print(f'runner_share_of_time_4_robots: {overhead / (4 / rate):.4f}')
    print(f'sample_robot_steps: {result.robot_steps}')
    print(f'sample_wall_seconds: {result.seconds:.1f}')
    print(f'suite_robot_steps_estimate: {total:.0f}')
    print(f'suite_robot_steps_measured_share: {measured:.3f}')
    print(f'suite_robot_steps_source: {source or "the sample scaled to the paper (upper bound)"}')
    print(f'cores: {cores}')
    paper_jobs = plan(SuiteOptions(paper, (1, 2, 3, 4, 5), Path('unused')))
    n_jobs = len(paper_jobs.trial_jobs) + len(paper_jobs.expert_jobs)
    print(f'suite_jobs: {n_jobs}')
    suite_cpu = total / rate + n_jobs * startup
    print(f'suite_minutes_estimate: {suite_cpu / max(1, cores or 1) / 60:.1f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
