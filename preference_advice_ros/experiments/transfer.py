"""Transfer metrics (Taylor & Stone 2009) of every advised condition against its control.

Iterations per run are a cost (lower is better), so every effect is the control's value minus
the advised condition's: positive means advice helps. Per trial:

- jumpstart: the mean over runs 1-10;
- asymptotic performance: the mean over the last 50 runs;
- total: the area under the iterations curve (the sum over all runs);
- time to threshold: the first run whose trailing 10-run moving average falls below
  `threshold_factor` x the control's asymptotic IQM (a trial that never does: runs + 1).

Each is aggregated over trials as an interquartile mean (Agarwal et al. 2021) with a 95 %
stratified bootstrap interval (each condition's trials resampled within it). The transfer
ratio is (IQM total of the control - IQM total advised) / IQM total of the control, and the
probability of improvement P(an advised trial's total < a control trial's), ties half.
Settings: config/experiments.yaml `stats.transfer`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from preference_advice_ros.experiments import stats
from preference_advice_ros.experiments.data import ConditionData

METRICS = ('jumpstart', 'asymptotic', 'total', 'transfer_ratio', 'time_to_threshold',
           'probability_of_improvement')
CSV_COLUMNS = ('experiment', 'condition', 'control', 'metric', 'advised', 'control_value',
               'effect', 'ci_low', 'ci_high', 'trials_advised', 'trials_control', 'threshold')
DEFAULTS = {'jumpstart_runs': 10, 'asymptotic_runs': 50, 'moving_average': 10,
            'threshold_factor': 1.2, 'bootstrap': 2000}


@dataclass(frozen=True)
class TransferRow:
    """One metric of one advised condition against its control.

    Attributes:
        experiment: The experiment.
        condition: The advised condition.
        control: Its control.
        metric: One of METRICS.
        advised: The advised condition's IQM (NaN for the two comparative metrics).
        control_value: The control's IQM (NaN likewise).
        effect: Control minus advised (the ratio, or the probability, for those two).
        ci_low: Lower end of its 95 % stratified bootstrap interval.
        ci_high: Upper end.
        trials_advised: Trials of the advised condition.
        trials_control: Trials of the control.
        threshold: Time to threshold's iteration threshold (NaN otherwise).
    """

    experiment: int
    condition: str
    control: str
    metric: str
    advised: float
    control_value: float
    effect: float
    ci_low: float
    ci_high: float
    trials_advised: int
    trials_control: int
    threshold: float = float('nan')

    def csv_row(self) -> tuple[object, ...]:
        """The metrics.csv row (CSV_COLUMNS)."""
        def num(x: float) -> object:
            return float(f'{x:.6g}') if np.isfinite(x) else ''
        return (self.experiment, self.condition, self.control, self.metric, num(self.advised),
                num(self.control_value), num(self.effect), num(self.ci_low), num(self.ci_high),
                self.trials_advised, self.trials_control, num(self.threshold))


def control_of(number: int, name: str, conditions: Mapping[str, ConditionData]) -> str | None:
    """The control of an advised condition, or None (a control itself, or none present)."""
    if name == 'skill' or not conditions[name].spec.has_advice:
        return None
    if number == 7:
        control = f'{name.split("_")[0]}_no_advice'
    elif number == 6 and name.startswith('single_'):
        control = 'single_no_advice'
    else:
        control = 'no_advice'
    return control if control in conditions and control != name else None


def time_to_threshold(iterations: np.ndarray, threshold: float, window: int) -> np.ndarray:
    """Per trial, the first run (from 1) whose trailing moving average is below `threshold`.

    A trial that never gets there counts as runs + 1 (censored at the end of the trial).
    """
    smooth = stats.moving_average(np.asarray(iterations, float), window, 'trailing')
    below = smooth < threshold
    runs = smooth.shape[1]
    return np.where(below.any(axis=1), below.argmax(axis=1) + 1, runs + 1).astype(float)


def per_trial(iterations: np.ndarray, settings: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """Jumpstart, asymptotic and total of each trial of `[trials, runs]` iterations."""
    x = np.asarray(iterations, float)
    runs = x.shape[1]
    jump = min(int(settings['jumpstart_runs']), runs)
    final = min(int(settings['asymptotic_runs']), runs)
    return {'jumpstart': x[:, :jump].mean(axis=1), 'asymptotic': x[:, runs - final:].mean(axis=1),
            'total': x.sum(axis=1)}


def _ratio(total_a: np.ndarray, total_c: np.ndarray) -> Any:
    control = stats.iqm(total_c)
    return (control - stats.iqm(total_a)) / control


def _difference(a: np.ndarray, c: np.ndarray) -> Any:
    return stats.iqm(c) - stats.iqm(a)


def compare(number: int, name: str, advised: ConditionData, control: ConditionData,
            control_name: str, settings: Mapping[str, Any], seed: int) -> list[TransferRow]:
    """The transfer metrics of `advised` against `control` (runs: the shorter of the two)."""
    runs = min(advised.runs, control.runs)
    xa = advised.metrics['iterations'][:, :runs]
    xc = control.metrics['iterations'][:, :runs]
    a, c = per_trial(xa, settings), per_trial(xc, settings)
    threshold = float(settings['threshold_factor']) * float(stats.iqm(c['asymptotic']))
    window = int(settings['moving_average'])
    a['time_to_threshold'] = time_to_threshold(xa, threshold, window)
    c['time_to_threshold'] = time_to_threshold(xc, threshold, window)
    draws = int(settings['bootstrap'])
    n_a, n_c = xa.shape[0], xc.shape[0]
    rows = []
    for metric in METRICS:
        rng = stats.rng_for(seed, 'transfer', number, name, control_name, metric)
        if metric == 'transfer_ratio':
            est, low, high = stats.stratified_bootstrap(_ratio, [a['total'], c['total']],
                                                        draws=draws, rng=rng)
            values = (np.nan, np.nan)
        elif metric == 'probability_of_improvement':
            est, low, high = stats.stratified_bootstrap(
                stats.probability_of_improvement, [a['total'], c['total']], draws=draws,
                rng=rng)
            values = (np.nan, np.nan)
        else:
            est, low, high = stats.stratified_bootstrap(_difference, [a[metric], c[metric]],
                                                        draws=draws, rng=rng)
            values = (float(stats.iqm(a[metric])), float(stats.iqm(c[metric])))
        rows.append(TransferRow(number, name, control_name, metric, values[0], values[1], est,
                                low, high, n_a, n_c,
                                threshold if metric == 'time_to_threshold' else np.nan))
    return rows


def experiment_metrics(number: int, conditions: Mapping[str, ConditionData],
                       settings: Mapping[str, Any] | None, seed: int) -> list[TransferRow]:
    """Every advised condition of an experiment against its control."""
    merged = {**DEFAULTS, **(settings or {})}
    rows: list[TransferRow] = []
    for name, data in conditions.items():
        control = control_of(number, name, conditions)
        if control is not None:
            rows += compare(number, name, data, conditions[control], control, merged, seed)
    return rows


def _cell(row: TransferRow, digits: int = 0, percent: bool = False) -> str:
    if percent:
        return f'{row.effect:+.1%} [{row.ci_low:+.1%}, {row.ci_high:+.1%}]'
    return f'{row.effect:+.{digits}f} [{row.ci_low:+.{digits}f}, {row.ci_high:+.{digits}f}]'


def table(rows: list[TransferRow], settings: Mapping[str, Any] | None = None) -> list[str]:
    """Markdown: one line per advised condition, one column per metric."""
    if not rows:
        return []
    s = {**DEFAULTS, **(settings or {})}
    by: dict[tuple[str, str], dict[str, TransferRow]] = {}
    for row in rows:
        by.setdefault((row.condition, row.control), {})[row.metric] = row
    lines = [
        f'Transfer metrics against the control (Taylor & Stone 2009): interquartile mean over '
        f'trials, control minus advised (positive: advice helps), 95 % stratified bootstrap '
        f'interval ({s["bootstrap"]} resamples). Jumpstart: runs 1-{s["jumpstart_runs"]}; '
        f'asymptotic: the last {s["asymptotic_runs"]} runs; total: the area under the '
        "iterations curve; transfer ratio: the total saved over the control's; time to "
        f'threshold: the first run whose {s["moving_average"]}-run moving average falls below '
        f'{s["threshold_factor"]} x the control\'s asymptotic IQM (never: runs + 1); '
        "P(improvement): an advised trial's total below a control trial's. Every number is "
        'in metrics.csv beside runs.csv.', '',
        '| condition | control | jumpstart | asymptotic | total | transfer ratio | '
        'time to threshold (runs) | P(improvement) |',
        '|---|---|---:|---:|---:|---:|---:|---:|']
    for (name, control), m in by.items():
        t = m['time_to_threshold']
        lines.append(
            f'| `{name}` | `{control}` | {_cell(m["jumpstart"])} | {_cell(m["asymptotic"])} | '
            f'{_cell(m["total"])} | {_cell(m["transfer_ratio"], percent=True)} | '
            f'{_cell(t, 1)} (< {t.threshold:.0f}) | '
            f'{m["probability_of_improvement"].effect:.2f} '
            f'[{m["probability_of_improvement"].ci_low:.2f}, '
            f'{m["probability_of_improvement"].ci_high:.2f}] |')
    lines.append('')
    return lines
