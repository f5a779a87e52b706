"""`preference-advice sweep`: how the results move with one value or several (a grid).

    preference-advice sweep --exp N [N ...] --grid section.key=v1,v2,... [--grid ...]
        [--profile P] [--set section.key=value ...] [--trials T] [--runs R] [--seed S]
        [--jobs J] [--out DIR] [--quick] [--scheduler ADDRESS] [--overwrite]

Every point of the cartesian product of the grids is the suite with those values `--set`
after the profile, with the same seeds at every point, so points are paired (trial t of
every point starts from the same layouts and robot seeds). All points' jobs run on one
executor (Dask, as the suite's). It writes:

- DIR/points/<point>/exp<N>/runs.csv (and relevance.csv, the trial files, the experts);
- DIR/sweep.csv: one row per point x experiment x condition x metric, a column per grid key,
  then experiment, condition, metric, trials, mean, ci_low, ci_high (the t interval of the
  mean over trials of each trial's window mean);
- DIR/report.md with one sensitivity figure per grid key (DIR/sensitivity_<key>.png):
  transient-stage iterations and the advice requested against the key's values, the other
  keys at their first value.

Bad input (no grid, an empty one, an unknown key, a value out of range, an unreachable
scheduler) is refused with exit 2 before anything runs.
"""

from __future__ import annotations

import argparse
import io
import itertools
import re
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from preference_advice_ros import profiles
from preference_advice_ros.atomic import atomic_write_bytes
from preference_advice_ros.experiments import executor, results, stats
from preference_advice_ros.experiments.options import SuiteOptions
from preference_advice_ros.experiments.settings import Settings, StatsSettings, load_settings

#: sweep.csv's columns after the grid keys.
COLUMNS = ('experiment', 'condition', 'metric', 'trials', 'mean', 'ci_low', 'ci_high')
#: The metrics of every condition, then those of conditions with advice.
METRICS = ('iterations_transient', 'iterations_final')
ADVICE_METRICS = ('advice_requested_pct_transient', 'advice_accepted_pct_transient')


@dataclass(frozen=True)
class Grid:
    """One `--grid section.key=v1,v2,...`: a key and the values it takes."""

    key: str
    values: tuple[Any, ...]


@dataclass(frozen=True)
class Point:
    """One point of the sweep: a value for every grid key."""

    values: tuple[tuple[str, Any], ...]
    config: profiles.Configuration

    @property
    def name(self) -> str:
        """Its folder name under DIR/points/: key=value pairs, filesystem-safe."""
        text = '__'.join(f'{key}={value}' for key, value in self.values)
        return re.sub(r'[^A-Za-z0-9_.=+-]', '_', text)


def parse_grid(text: str) -> Grid:
    """Parse one `--grid section.key=v1,v2,...` (values parsed as `--set` parses them).

    Raises:
        ValueError: If it is not of that form, has no values, or repeats a value.
    """
    name, sep, raw = text.partition('=')
    values = [v.strip() for v in raw.split(',')] if raw.strip() else []
    if not sep or '.' not in name.strip():
        raise ValueError(f'--grid {text!r}: expected section.key=v1,v2,..., for example '
                         'preference_advice.delta=0.05,0.1,0.2')
    if not values or any(not v for v in values):
        raise ValueError(f'--grid {text!r}: the grid is empty or has an empty value')
    key = name.strip()
    parsed = tuple(profiles.parse_set(f'{key}={v}')[2] for v in values)
    if len(set(map(repr, parsed))) != len(parsed):
        raise ValueError(f'--grid {text!r}: a value is repeated')
    return Grid(key, parsed)


def points(grids: Sequence[Grid], profile: str | None, sets: Sequence[str]) -> list[Point]:
    """Every point of the cartesian product, its configuration built and validated.

    Raises:
        ValueError: If there is no grid, a key repeats, or a key or value is refused by the
            configuration (unknown key, out of range), naming it.
    """
    if not grids:
        raise ValueError('nothing to sweep: give at least one --grid section.key=v1,v2,...')
    keys = [g.key for g in grids]
    if len(set(keys)) != len(keys):
        raise ValueError(f'--grid: a key is given twice ({", ".join(keys)})')
    out = []
    for combination in itertools.product(*(g.values for g in grids)):
        values = tuple(zip(keys, combination, strict=True))
        config = profiles.load_configuration(profile, sets, overrides=values,
                                             override_source='sweep')
        out.append(Point(values, config))
    return out


def _estimate(values: np.ndarray, confidence: float) -> tuple[int, float, float, float]:
    x = np.asarray(values, dtype=float)
    low, high = stats.confidence_band(x[:, None], confidence)
    return int(x.size), float(x.mean()), float(low[0]), float(high[0])


def condition_metrics(data: Any, s: StatsSettings) -> list[tuple[str, tuple[int, float,
                                                                            float, float]]]:
    """(metric, (trials, mean, ci_low, ci_high)) of one condition's trials."""
    transient = stats.window(data.runs, s.transient_runs, 'transient')
    final = stats.window(data.runs, s.final_runs, 'final')
    out = [('iterations_transient', _estimate(stats.window_means(
               data.metrics['iterations'], transient), s.confidence)),
           ('iterations_final', _estimate(stats.window_means(
               data.metrics['iterations'], final), s.confidence))]
    if 'advice_requested' in data.metrics:
        for metric, name in zip(('advice_requested', 'advice_accepted'), ADVICE_METRICS,
                                strict=True):
            out.append((name, _estimate(stats.window_means(data.metrics[metric], transient)
                                        * 100, s.confidence)))
    return out


def run_sweep(grid_points: Sequence[Point], experiments: tuple[int, ...], settings: Settings,
              stats_settings: StatsSettings, out: Path, jobs: int, backend: str = 'embedded',
              scheduler: str | None = None, overwrite: bool = False, progress: bool = False,
              say: Any = None) -> list[Path]:
    """Run every point's jobs on one executor and write the sweep's files; return them.

    Raises:
        SuiteInterrupted: On Ctrl-C or SIGTERM (finished jobs are kept).
        ResultsConflict: If DIR holds results made with other arguments (and not overwrite).
    """
    from preference_advice_ros.experiments import outputs, suite

    say = say or (lambda text: print(text, file=sys.stderr))
    suite.check_backend(backend, jobs, None, scheduler)
    plans, ident = [], 0
    with executor.sigterm_as_interrupt(), suite.lock(out):
        for point in grid_points:
            options = SuiteOptions(settings, experiments, out / 'points' / point.name, jobs,
                                   backend, stats_settings, config=point.config)
            the_plan = suite.plan(options, first_ident=ident)
            ident += len(the_plan.trial_jobs) + len(the_plan.expert_jobs)
            plans.append(the_plan)
        suite.run_plans(plans, jobs, backend, progress, say, str(out), None, scheduler,
                        overwrite)
        keys = [key for key, _ in grid_points[0].values]
        rows: list[tuple[Any, ...]] = []  # CSV rows: the grid values, then COLUMNS
        files: list[Path] = []
        for point, the_plan in zip(grid_points, plans, strict=True):
            for number in experiments:
                c, tables = outputs.write_tables(number, the_plan, settings.trials,
                                                 out / 'points' / point.name)
                files += tables
                for name, data in c.items():
                    for metric, (n, mean, low, high) in condition_metrics(data,
                                                                          stats_settings):
                        rows.append((*[v for _, v in point.values], number, name, metric, n,
                                     mean, low, high))
        sweep_csv = out / 'sweep.csv'
        results.atomic_write_text(sweep_csv, results.csv_text((*keys, *COLUMNS), rows))
        figures = [_figure(out / f'sensitivity_{_safe(key)}.png', key, i, grid_points, rows,
                           len(keys)) for i, key in enumerate(keys)]
        report = out / 'report.md'
        results.atomic_write_text(report, _report(grid_points, experiments, settings,
                                                  stats_settings, figures, out))
    return [*files, sweep_csv, *figures, report]


def _safe(key: str) -> str:
    return re.sub(r'[^A-Za-z0-9_.-]', '_', key)


def _figure(path: Path, key: str, index: int, grid_points: Sequence[Point],
            rows: Sequence[tuple[Any, ...]], n_keys: int) -> Path:
    """Transient iterations and advice requested against `key`, other keys at their first."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    firsts = [v for _, v in grid_points[0].values]
    values = list(dict.fromkeys(p.values[index][1] for p in grid_points))
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
    xs = {v: (float(v) if numeric else float(i)) for i, v in enumerate(values)}
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    panels = (('iterations_transient', 'iterations per run, transient stage'),
              ('advice_requested_pct_transient', 'advice requested (% of steps), transient'))
    for ax, (metric, label) in zip(axes, panels, strict=True):
        lines: dict[tuple[object, object], list[tuple[float, float, float, float]]] = {}
        for row in rows:
            grid, rest = row[:n_keys], row[n_keys:]
            if rest[2] != metric or any(g != f for j, (g, f) in enumerate(
                    zip(grid, firsts, strict=True)) if j != index):
                continue
            lines.setdefault((rest[0], rest[1]), []).append(
                (xs[grid[index]], float(rest[4]), float(rest[5]), float(rest[6])))
        for (exp, condition), points_ in sorted(lines.items(), key=str):
            points_.sort()
            x, mean, low, high = (np.array(c) for c in zip(*points_, strict=True))
            ax.errorbar(x, mean, yerr=[mean - low, high - mean], marker='o', capsize=3,
                        label=f'exp{exp} {condition}')
        ax.set_xlabel(key)
        ax.set_ylabel(label)
        if not numeric:
            ax.set_xticks([xs[v] for v in values], [str(v) for v in values])
        ax.grid(True, alpha=0.3)
        if lines:
            ax.legend(fontsize=7)
    others = ', '.join(f'{k}={v}' for j, (k, v) in enumerate(grid_points[0].values)
                       if j != index)
    fig.suptitle(f'Sensitivity to {key}' + (f' ({others})' if others else '') +
                 '; bars: confidence interval of the mean over trials', fontsize=9)
    buffer = io.BytesIO()
    fig.savefig(buffer, format='png', dpi=110, bbox_inches='tight')
    plt.close(fig)
    atomic_write_bytes(path, buffer.getvalue())
    return path


def _report(grid_points: Sequence[Point], experiments: tuple[int, ...], settings: Settings,
            s: StatsSettings, figures: Sequence[Path], out: Path) -> str:
    lines = ['# Sweep', '',
             f'Experiments {", ".join(map(str, experiments))}; {len(grid_points)} point(s), '
             f'{settings.trials} trial(s) each, seed {settings.seed} at every point (paired); '
             f'profile `{grid_points[0].config.profile}`.', '',
             f"Metrics: mean over trials of each trial's mean over the transient stage (first "
             f'{s.transient_runs} runs) or the final stage (last {s.final_runs} runs), with '
             f'the {s.confidence:.0%} t interval; every value is in `sweep.csv`, every run in '
             '`points/<point>/exp<N>/runs.csv`.', '', '## Points', '']
    lines += [f'- `{p.name}`' for p in grid_points]
    lines += ['', '## Sensitivity', '']
    for path in figures:
        lines += [f'![{path.stem}]({path.relative_to(out)})', '']
    return '\n'.join(lines)


# --- the command ------------------------------------------------------------------------------


def parser() -> argparse.ArgumentParser:
    """The command's argument parser."""
    from preference_advice_ros.experiments.cli import _positive, _seed, add_executor_arguments

    p = argparse.ArgumentParser(prog='preference-advice sweep',
                                description='Run the experiments at every point of a grid of '
                                            'configuration values, with paired seeds.')
    p.add_argument('--exp', type=int, nargs='+', choices=(1, 2, 3, 4, 5), required=True,
                   metavar='N', help='experiments to run at every point')
    p.add_argument('--grid', action='append', default=[], metavar='SECTION.KEY=V1,V2,...',
                   help='a key and its values (repeatable: the points are the product)')
    p.add_argument('--trials', type=_positive, help='trials per condition (default 15)')
    p.add_argument('--runs', type=_positive, help='runs per trial')
    p.add_argument('--seed', type=_seed, help='experiment seed, the same at every point')
    p.add_argument('--jobs', type=_positive, default=None,
                   help='worker processes (default: the number of cores)')
    p.add_argument('--out', type=Path, default=None,
                   help='output folder (default results/sweep, results/quick-sweep with '
                        '--quick)')
    p.add_argument('--quick', action='store_true', help="the suite's --quick preset")
    p.add_argument('--backend', default='embedded', help='where teams run (default embedded)')
    add_executor_arguments(p)
    profiles.add_arguments(p)
    return p


def _fail(message: str) -> int:
    print(f'preference-advice sweep: {message}', file=sys.stderr)
    return 2


def main(argv: Sequence[str] | None = None) -> int:
    """Run the sweep; exit 0, 1 (a job failed, the disk is full), 2 (bad input), 130/143."""
    import os

    from preference_advice_ros.experiments.cli import STOPS, stopped

    args_list = list(sys.argv[1:] if argv is None else argv)
    args = parser().parse_args(args_list)
    try:
        settings = load_settings(quick=args.quick).replace(trials=args.trials, seed=args.seed)
        if args.runs is not None:
            settings = settings.replace(runs_team=args.runs, runs_single=args.runs)
        grid_points = points([parse_grid(g) for g in args.grid], args.profile, args.sets)
        stats_settings = grid_points[0].config.build('statistics')
        from preference_advice_ros.experiments import backends

        backends.get_backend(args.backend)
        if args.scheduler:
            executor.check_scheduler(args.scheduler)
    except (ValueError, KeyError, OSError) as error:
        return _fail(str(error))
    out = args.out or Path('results/quick-sweep' if args.quick else 'results/sweep')
    jobs = args.jobs or (os.cpu_count() or 1)
    start = time.perf_counter()
    try:
        files = run_sweep(grid_points, tuple(sorted(set(args.exp))), settings, stats_settings,
                          out, jobs, args.backend, args.scheduler, args.overwrite,
                          progress=True)
    except STOPS as error:
        return stopped(error, out, 'preference-advice sweep')
    print(f'{len(grid_points)} point(s) in {time.perf_counter() - start:.1f} s; '
          f'{len(files)} file(s) written')
    print(f'report: {out / "report.md"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
