"""After the jobs: each experiment's runs.csv, relevance.csv and figures, then report.md."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from preference_advice_ros.experiments import claims, figures, report, results, transfer
from preference_advice_ros.experiments.data import ConditionData, load_condition
from preference_advice_ros.experiments.options import Plan, SuiteOptions
from preference_advice_ros.experiments.settings import Settings, StatsSettings
from preference_advice_ros.experiments.specs import ExperimentSpec
from preference_advice_ros.profiles import Configuration

#: Figure file -> (kind, metric) for the experiments with the same layout (1 and 2).
_TEAM_FIGURES = (('a', 'mean', 'iterations'), ('b', 'mean', 'effort'))


def _expert_labels(data: ConditionData, by: str) -> dict[str, str]:
    labels = {}
    for name in data.relevance:
        _, robot_type, runs = name.split('_')
        labels[name] = f'{runs} runs' if by == 'runs' else robot_type
    return labels


def _anchor_curve() -> tuple[str, np.ndarray] | None:
    from preference_advice_ros.experiments import anchor

    try:
        shipped = anchor.load_anchor()
    except (OSError, ValueError):
        return None
    return anchor.LABEL, shipped.iterations


def draw_figures(number: int, out: Path, c: dict[str, ConditionData],
                 s: StatsSettings) -> list[Path]:
    """Draw the paper's figures of experiment `number` into DIR/exp<N>/ (smoothed by `s`)."""
    folder = out / f'exp{number}'
    files: list[Path] = []
    if number in (1, 2):
        conds = [d for name, d in c.items() if name in ('no_advice', 'preference_advice',
                                                          'advice_exchange')]
        first = 2 if number == 1 else 5
        what = ('four S-NR robots' if number == 1 else
                'four heterogeneous robots (S-NR, F-NR, S-R, F-R)')
        for suffix, _, metric in _TEAM_FIGURES:
            # Fig. 5a also shows the authors' shipped no-advice results (config/anchors/).
            reference = _anchor_curve() if (number, metric) == (2, 'iterations') else None
            files.append(figures.mean_figure(
                folder / f'fig{first}{suffix}.png',
                f'Fig. {first}{suffix}: {figures.YLABELS[metric].split(" (")[0].lower()}, '
                f'{what}', conds, metric, s, reference=reference))
            files.append(figures.std_figure(
                folder / f'fig{first + 1}{suffix}.png',
                f'Fig. {first + 1}{suffix}: standard deviation of '
                f'{figures.YLABELS[metric].split(" (")[0].lower()}, experiment {number}',
                conds, metric, s))
        files.append(figures.mean_figure(
            folder / f'fig{first + 2}.png',
            f'Fig. {first + 2}: average reward, {what}', conds, 'avg_reward', s))
    elif number == 3:
        pa = c['preference_advice']
        files.append(figures.advice_figure(
            folder / 'fig8.png', 'Fig. 8: advice requested and used, experiment 3', pa, s))
        files.append(figures.relevance_figure(
            folder / 'fig9.png', 'Fig. 9: relevance of advisers of varying skill', pa, s,
            _expert_labels(pa, 'runs')))
    elif number == 4:
        pa = c['preference_advice']
        files.append(figures.relevance_figure(
            folder / 'fig10.png', 'Fig. 10: relevance of advisers of varying capabilities',
            pa, s, _expert_labels(pa, 'type')))
        curves = [d for d in (c.get('skill'), pa, c['no_advice']) if d is not None]
        files.append(figures.mean_figure(
            folder / 'fig11.png', 'Fig. 11: simulation time, one S-NR robot', curves,
            'iterations', s))
    elif number == 6:
        files += _exp6_figures(folder, c, s)
    elif number == 7:
        files += _exp7_figures(folder, c, s)
    elif number == 5:
        order = [n for n in c if n.startswith('peers_expert_')] + ['peers_only', 'no_advice']
        conds = [c[n] for n in order]
        last = min(s.transient_runs, conds[0].runs)
        files.append(figures.mean_figure(
            folder / 'fig12.png', 'Fig. 12: simulation time, four S-NR robots with a '
            f'supplementary expert (runs 1-{last})', conds, 'iterations', s, last_run=last))
    return files


def write_tables(number: int, plan: Plan, trials: int,
                 out: Path) -> tuple[dict[str, ConditionData], list[Path]]:
    """Write DIR/exp<N>/runs.csv and relevance.csv; return the conditions' data and paths."""
    spec = plan.experiments[number]
    c = {cond.name: load_condition(plan.experiments, plan.trial_jobs, number, cond.name,
                                   trials) for cond in spec.conditions}
    runs_rows: list[tuple[object, ...]] = []
    relevance_rows: list[tuple[object, ...]] = []
    for name, data in c.items():
        for trial, records in enumerate(data.records):
            runs_rows += (results.communication_rows if number >= 6 else
                          results.runs_rows)(name, trial, records)
            relevance_rows += results.relevance_rows(name, trial, records)
    folder = out / f'exp{number}'
    columns = results.COMMUNICATION_COLUMNS if number >= 6 else results.RUNS_COLUMNS
    results.atomic_write_text(folder / 'runs.csv', results.csv_text(columns, runs_rows))
    results.atomic_write_text(folder / 'relevance.csv',
                              results.csv_text(results.RELEVANCE_COLUMNS, relevance_rows))
    return c, [folder / 'runs.csv', folder / 'relevance.csv']


def _exp6_figures(folder: Path, c: dict[str, ConditionData], s: StatsSettings) -> list[Path]:
    team = [c[n] for n in ('no_advice', 'preference_advice', 'preference_liar',
                           'preference_random', 'preference_frozen', 'advice_exchange',
                           'exchange_liar', 'exchange_random', 'exchange_frozen')]
    single = [c[n] for n in ('single_no_advice', 'single_expert', 'single_liar_expert')]
    liar = c['preference_liar']
    return [
        figures.mean_figure(folder / 'fig_exp6_iterations.png', 'Experiment 6: simulation '
                            'time, four S-NR robots, robot_3 corrupted', team, 'iterations', s),
        figures.mean_figure(folder / 'fig_exp6_single.png', 'Experiment 6: simulation time, '
                            'one S-NR robot with an honest or a lying expert', single,
                            'iterations', s),
        figures.relevance_figure(folder / 'fig_exp6_relevance.png', 'Experiment 6: relevance '
                                 'of each peer when robot_3 lies', liar, s,
                                 {'robot_3': 'robot_3 (liar)'}),
    ]



def _exp7_figures(folder: Path, c: dict[str, ConditionData], s: StatsSettings) -> list[Path]:
    from preference_advice_ros.experiments.specs import BASELINE_LABELS, experiment7_budgets

    budgets = experiment7_budgets()
    budget_panels = []
    comm_panels = []
    for setup, title in report.exp7_panels(c):
        curves = {label: [(b, c[f'{setup}_{m}_b{b}']) for b in budgets]
                  for m, label in BASELINE_LABELS.items()}
        lines = {'Preference Advice': c[f'{setup}_preference_advice'],
                 'No advice': c[f'{setup}_no_advice']}
        budget_panels.append((title, {'curves': curves, 'lines': lines}))
        groups = {label: [d for _, d in points] for label, points in curves.items()}
        groups['Preference Advice'] = [c[f'{setup}_preference_advice']]
        groups['No advice'] = [c[f'{setup}_no_advice']]
        comm_panels.append((title, groups))
    return [
        figures.budget_figure(folder / 'fig_exp7_budget.png', 'Experiment 7: transient '
                              'iterations against the budget', budget_panels, s),
        figures.communication_figure(folder / 'fig_exp7_communication.png', 'Experiment 7: '
                                     'iterations against communication used', comm_panels, s),
    ]


def write_analysis(out: Path, experiments: Mapping[int, ExperimentSpec],
                   conditions: Mapping[int, dict[str, ConditionData]], *,
                   settings: Settings, stats: StatsSettings, config: Configuration,
                   backend: str, note: str = '') -> list[Path]:
    """Each experiment's figures and metrics.csv, then claims.csv and report.md.

    The one writer of the analysis: after a suite's jobs and when a published folder is
    re-rendered from its data files.

    Args:
        out: The results folder DIR (exp<N>/ beneath it).
        experiments: The experiments' specs, by number.
        conditions: Each experiment's loaded conditions, in the order to report them.
        settings: The suite's settings (trials, runs, cap, seed).
        stats: The smoothing and test settings.
        config: The effective configuration.
        backend: Where the teams ran.
        note: A line under the report's title.

    Returns:
        The files written.
    """
    verdicts = claims.load_verdict_settings(settings.max_iterations)
    files: list[Path] = []
    sections = []
    for number, c in conditions.items():
        figs = sorted(draw_figures(number, out, c, stats), key=lambda p: p.stem)
        rows = transfer.experiment_metrics(number, c, verdicts.transfer, verdicts.seed)
        if rows:
            figs.append(figures.transfer_figure(
                out / f'exp{number}' / 'fig_transfer.png',
                f'Experiment {number}: transfer metrics against the control', rows))
            path = out / f'exp{number}' / 'metrics.csv'
            results.atomic_write_text(path, results.csv_text(
                transfer.CSV_COLUMNS, [r.csv_row() for r in rows]))
            files.append(path)
        files += figs
        checked = claims.check_experiment(number, c, stats, verdicts)
        sections.append(report.Section(experiments[number], c, figs, checked,
                                       report.extra_tables(number, c, stats), rows))
    claims.finalize([c for s in sections for c in s.claims], stats.alpha)
    claims_path = out / 'claims.csv'
    results.atomic_write_text(claims_path, results.csv_text(claims.CSV_COLUMNS, claims.csv_rows(
        [(s.spec.number, s.claims) for s in sections])))
    files.append(claims_path)
    report_path = out / 'report.md'
    results.atomic_write_text(report_path, report.render(
        sections, settings=settings, stats_settings=stats, config=config, backend=backend,
        out=out, verdicts=verdicts, note=note))
    files.append(report_path)
    return files


def write_outputs(options: SuiteOptions, plan: Plan) -> list[Path]:
    """Write every selected experiment's files and report.md; return the paths."""
    out = options.out
    trials = options.settings.trials
    files: list[Path] = []
    conditions = {}
    for number in options.experiments:
        c, tables = write_tables(number, plan, trials, out)
        files += tables
        if number == 4:  # Fig. 11 also shows exp 3's advisers of varying skill
            skill = load_condition(plan.experiments, plan.trial_jobs, 3, 'preference_advice',
                                   trials)
            skill.spec = plan.experiments[3].condition('preference_advice')
            c['skill'] = skill
        conditions[number] = c
    return files + write_analysis(out, plan.experiments, conditions, settings=options.settings,
                                  stats=options.stats, config=options.configuration(),
                                  backend=options.backend)
