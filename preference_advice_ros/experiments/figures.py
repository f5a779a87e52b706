"""The paper's figures 2-12 as PNG files (matplotlib, Agg backend, no display needed).

Every curve is the mean over trials with the paper's 10-run moving average (section 5); mean
figures carry a shaded confidence band of that mean across trials; standard-deviation
figures show the standard deviation across trials at each run, smoothed the same way.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use('Agg')

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from preference_advice_ros.experiments import results, stats  # noqa: E402
from preference_advice_ros.experiments.data import ConditionData  # noqa: E402
from preference_advice_ros.experiments.settings import StatsSettings  # noqa: E402

YLABELS = {
    'iterations': 'Simulation time (iterations)',
    'effort': 'Total effort (actions)',
    'avg_reward': 'Average reward',
    'advice_requested': 'Advice requested (% of steps)',
    'advice_accepted': 'Advice accepted (% of steps)',
}
STD_YLABELS = {
    'iterations': 'Standard deviation of simulation time (iterations)',
    'effort': 'Standard deviation of total effort (actions)',
}


def _smooth(values: np.ndarray, settings: StatsSettings) -> np.ndarray:
    return stats.moving_average(values, settings.moving_average, settings.moving_average_mode)


def _finish(ax: Axes, title: str, ylabel: str, settings: StatsSettings, trials: int,
            band: bool = True) -> None:
    ax.set_xlabel('Run')
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(loc='best', fontsize=8)
    note = (f'{trials} trial{"s" if trials != 1 else ""}, '
            f'{settings.moving_average}-run moving average')
    if band:
        note += f'; shaded: {settings.confidence:.0%} confidence interval of the mean'
    # below the axes, so that it never hides a curve
    ax.text(0.0, -0.13, note, transform=ax.transAxes, ha='left', va='top', fontsize=7,
            color='0.4')


def _save(fig: Figure, path: Path) -> Path:
    import io

    buffer = io.BytesIO()
    fig.savefig(buffer, format='png', dpi=110, bbox_inches='tight')
    plt.close(fig)
    results.atomic_write_bytes(path, buffer.getvalue())
    return path


def _runs_axis(n: int) -> np.ndarray:
    return np.arange(1, n + 1)


def mean_figure(path: Path, title: str, conditions: Sequence[ConditionData], metric: str,
                settings: StatsSettings, last_run: int | None = None,
                labels: Sequence[str] | None = None,
                reference: tuple[str, np.ndarray] | None = None) -> Path:
    """Mean over trials (smoothed) with its shaded confidence band, one curve per condition.

    Args:
        path: The PNG to write.
        title: The figure's title.
        conditions: The curves, in legend order.
        metric: A key of `ConditionData.metrics`.
        settings: Smoothing and band level.
        last_run: Show runs 1..last_run only (Fig. 12: the transient stage).
        labels: Legend labels (default: each condition's label).
        reference: (label, `[trials, runs]` values) of an outside reference curve, drawn
            dashed in grey and smoothed the same way (cut to the runs shown).
    """
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    scale = 100.0 if metric.startswith('advice_') else 1.0
    trials = 0
    for k, data in enumerate(conditions):
        smoothed = _smooth(data.metrics[metric], settings) * scale
        if last_run is not None:
            smoothed = smoothed[:, :last_run]
        mean = smoothed.mean(axis=0)
        low, high = stats.confidence_band(smoothed, settings.confidence)
        x = _runs_axis(mean.size)
        label = labels[k] if labels is not None else data.spec.label
        (line,) = ax.plot(x, mean, label=label, linewidth=1.4)
        ax.fill_between(x, low, high, color=line.get_color(), alpha=0.18, linewidth=0)
        trials = max(trials, data.trials)
    if reference is not None:
        label, values = reference
        shown = max(len(np.asarray(ax.lines[0].get_xdata())), 1) if ax.lines \
            else values.shape[1]
        smoothed = _smooth(np.asarray(values, dtype=float), settings)[:, :shown] * scale
        low, high = stats.confidence_band(smoothed, settings.confidence)
        x = _runs_axis(smoothed.shape[1])
        ax.plot(x, smoothed.mean(axis=0), '--', color='0.35', linewidth=1.2,
                label=f'{label} ({values.shape[0]} trials)')
        ax.fill_between(x, low, high, color='0.35', alpha=0.12, linewidth=0)
    _finish(ax, title, YLABELS[metric], settings, trials)
    return _save(fig, path)


def std_figure(path: Path, title: str, conditions: Sequence[ConditionData], metric: str,
               settings: StatsSettings) -> Path:
    """Standard deviation across trials at each run (smoothed), one curve per condition."""
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    trials = 0
    for data in conditions:
        curve = _smooth(stats.std_over_trials(data.metrics[metric]), settings)
        ax.plot(_runs_axis(curve.size), curve, label=data.spec.label, linewidth=1.4)
        trials = max(trials, data.trials)
    _finish(ax, title, STD_YLABELS[metric], settings, trials, band=False)
    return _save(fig, path)


def advice_figure(path: Path, title: str, data: ConditionData,
                  settings: StatsSettings) -> Path:
    """Fig. 8: advice requested and accepted, % of steps, mean over trials with bands."""
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for metric, label in (('advice_requested', 'Requested'), ('advice_accepted', 'Accepted')):
        smoothed = _smooth(data.metrics[metric], settings) * 100.0
        mean = smoothed.mean(axis=0)
        low, high = stats.confidence_band(smoothed, settings.confidence)
        x = _runs_axis(mean.size)
        (line,) = ax.plot(x, mean, label=label, linewidth=1.4)
        ax.fill_between(x, low, high, color=line.get_color(), alpha=0.18, linewidth=0)
    _finish(ax, title, 'Advice (% of steps)', settings, data.trials)
    return _save(fig, path)


def relevance_figure(path: Path, title: str, data: ConditionData, settings: StatsSettings,
                     labels: dict[str, str]) -> Path:
    """Figs. 9 and 10: each adviser's relevance omega (eq 22) at each run's end."""
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for adviser, values in data.relevance.items():
        smoothed = _smooth(np.nan_to_num(values), settings)
        mean = smoothed.mean(axis=0)
        low, high = stats.confidence_band(smoothed, settings.confidence)
        x = _runs_axis(mean.size)
        (line,) = ax.plot(x, mean, label=labels.get(adviser, adviser), linewidth=1.4)
        ax.fill_between(x, low, high, color=line.get_color(), alpha=0.18, linewidth=0)
    _finish(ax, title, 'Relevance', settings, data.trials)
    return _save(fig, path)


def _stage_estimate(values: np.ndarray, span: slice,
                    confidence: float) -> tuple[float, float, float]:
    """Mean over trials of each trial's stage mean, and its t interval."""
    x = stats.window_means(values, span)
    low, high = stats.confidence_band(x[:, None], confidence)
    return float(x.mean()), float(low[0]), float(high[0])


def budget_figure(path: Path, title: str, panels: Sequence[tuple[str, dict[str, Any]]],
                  settings: StatsSettings) -> Path:
    """Experiment 7: transient iterations against the budget, one line per baseline.

    Args:
        path: The PNG to write.
        title: The figure's title.
        panels: (panel title, {'curves': {label: [(budget, ConditionData)]}, 'lines':
            {label: ConditionData}}) per set-up; `lines` (Preference Advice, no advice) are
            drawn as horizontal references with their bands.
        settings: The transient stage and the interval level.
    """
    fig, axes = plt.subplots(1, len(panels), figsize=(6.0 * len(panels), 4.4), squeeze=False)
    for ax, (name, panel) in zip(axes[0], panels, strict=True):
        trials = 0
        for label, points in panel['curves'].items():
            xs, ys, lo, hi = [], [], [], []
            for budget, data in points:
                span = stats.window(data.runs, settings.transient_runs, 'transient')
                mean, low, high = _stage_estimate(data.metrics['iterations'], span,
                                                  settings.confidence)
                xs.append(budget)
                ys.append(mean)
                lo.append(mean - low if np.isfinite(low) else 0.0)
                hi.append(high - mean if np.isfinite(high) else 0.0)
                trials = max(trials, data.trials)
            ax.errorbar(xs, ys, yerr=[lo, hi], marker='o', capsize=3, linewidth=1.3,
                        label=label)
        for k, (label, data) in enumerate(panel['lines'].items()):
            span = stats.window(data.runs, settings.transient_runs, 'transient')
            mean, low, high = _stage_estimate(data.metrics['iterations'], span,
                                              settings.confidence)
            style = ('--', '0.2') if k == 0 else (':', '0.5')
            ax.axhline(mean, linestyle=style[0], color=style[1], label=label)
            if np.isfinite(low):
                ax.axhspan(low, high, color=style[1], alpha=0.08)
        ax.set_xscale('log')
        ax.set_xlabel('Budget (advice per advisee per trial)')
        ax.set_ylabel(f'Iterations, mean of {stats.describe_window(span)}')
        ax.set_title(name, fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.legend(loc='best', fontsize=7)
        ax.text(0.0, -0.13, f'{trials} trials; bars and bands: {settings.confidence:.0%} '
                'confidence interval of the mean', transform=ax.transAxes, ha='left',
                va='top', fontsize=7, color='0.4')
    fig.suptitle(title, fontsize=11)
    return _save(fig, path)


def communication_figure(path: Path, title: str,
                         panels: Sequence[tuple[str, dict[str, list[ConditionData]]]],
                         settings: StatsSettings) -> Path:
    """Experiment 7: transient iterations against the communication used, per method.

    Communication is the advisers asked per run (one request and one answer each), summed
    over the team and averaged over all runs and trials; no advice sits at 0.
    """
    fig, axes = plt.subplots(1, len(panels), figsize=(6.0 * len(panels), 4.4), squeeze=False)
    for ax, (name, groups) in zip(axes[0], panels, strict=True):
        for label, conditions in groups.items():
            xs, ys = [], []
            for data in conditions:
                span = stats.window(data.runs, settings.transient_runs, 'transient')
                ys.append(_stage_estimate(data.metrics['iterations'], span,
                                          settings.confidence)[0])
                polls = data.metrics.get('advice_polls')
                xs.append(float(polls.mean()) if polls is not None else 0.0)
            ax.plot(xs, ys, marker='o', linewidth=1.0, label=label)
        ax.set_xscale('symlog', linthresh=1.0)
        ax.set_xlabel('Advice requests per run (one answer each), all runs')
        ax.set_ylabel('Iterations, transient-stage mean')
        ax.set_title(name, fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.legend(loc='best', fontsize=7)
    fig.suptitle(title, fontsize=11)
    return _save(fig, path)


#: The transfer figure's panels: (metric, axis label, reference line).
TRANSFER_PANELS = (
    ('jumpstart', 'Jumpstart: iterations saved, runs 1-10', 0.0),
    ('asymptotic', 'Asymptotic: iterations saved, last runs', 0.0),
    ('transfer_ratio', 'Transfer ratio (area saved / control area)', 0.0),
    ('probability_of_improvement', 'P(improvement) on the total', 0.5),
)


def transfer_figure(path: Path, title: str, rows: Sequence[Any]) -> Path:
    """Each advised condition's transfer metrics against its control, with their intervals.

    Args:
        path: The PNG to write.
        title: The figure's title.
        rows: transfer.TransferRow values of one experiment.
    """
    names = list(dict.fromkeys(r.condition for r in rows))
    by = {(r.condition, r.metric): r for r in rows}
    height = max(2.5, 0.28 * len(names) + 1.2)
    fig, axes = plt.subplots(1, len(TRANSFER_PANELS), figsize=(14, height), sharey=True)
    y = np.arange(len(names))
    for ax, (metric, label, reference) in zip(axes, TRANSFER_PANELS, strict=True):
        got = [by[(n, metric)] for n in names]
        est = np.array([r.effect for r in got])
        err = np.array([[r.effect - r.ci_low for r in got], [r.ci_high - r.effect for r in got]])
        ax.errorbar(est, y, xerr=err, fmt='o', ms=4, capsize=3, color='C0')
        ax.axvline(reference, color='0.5', lw=0.8, ls='--')
        ax.set_xlabel(label, fontsize=8)
        ax.grid(True, axis='x', alpha=0.3)
    axes[0].set_yticks(y, names, fontsize=7)
    axes[0].invert_yaxis()
    fig.suptitle(title + ' (IQM over trials, 95 % stratified bootstrap; right of the dashed '
                 'line: advice helps)', fontsize=9)
    return _save(fig, path)
