"""DIR/report.md: per experiment the figures, a table per stage, and the paper's claims."""

from __future__ import annotations

import datetime as _dt
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from preference_advice_ros.experiments import anchor, claims, stats, transfer
from preference_advice_ros.experiments.claims import ClaimResult
from preference_advice_ros.experiments.data import ConditionData
from preference_advice_ros.experiments.settings import Settings, StatsSettings
from preference_advice_ros.experiments.specs import ExperimentSpec
from preference_advice_ros.profiles import Configuration


@dataclass
class Section:
    """One experiment's part of the report."""

    spec: ExperimentSpec
    conditions: dict[str, ConditionData]
    figures: list[Path]
    claims: list[ClaimResult]
    extra: list[str] = field(default_factory=list)
    #: Transfer metrics (transfer.py); None: computed when the report is rendered.
    transfer: list[transfer.TransferRow] | None = None


def _cell(values: np.ndarray) -> str:
    if values.size == 0:
        return 'n/a'
    std = values.std(ddof=1) if values.size > 1 else 0.0
    return f'{values.mean():.1f} ± {std:.1f}'


def stage_table(section: Section, s: StatsSettings) -> list[str]:
    """Mean ± std across trials of each trial's mean over runs 1-50 and the last 50 runs."""
    lines = []
    own = [d for name, d in section.conditions.items() if name != 'skill']
    runs = min(d.runs for d in own)
    transient = stats.window(runs, s.transient_runs, 'transient')
    final = stats.window(runs, s.final_runs, 'final')
    t_name, f_name = stats.describe_window(transient), stats.describe_window(final)
    lines.append(f'| condition | iterations, {t_name} | iterations, {f_name} | '
                 f'effort, {t_name} | effort, {f_name} | advice requested, {t_name} | '
                 f'advice requested, {f_name} |')
    lines.append('|---|---:|---:|---:|---:|---:|---:|')
    for name, data in section.conditions.items():
        if name == 'skill':
            continue
        cells = []
        for metric in ('iterations', 'effort'):
            for span in (transient, final):
                cells.append(_cell(stats.window_means(data.metrics[metric], span)))
        for span in (transient, final):
            if 'advice_requested' in data.metrics:
                values = stats.window_means(data.metrics['advice_requested'], span) * 100
                cells.append(_cell(values) + ' %')
            else:
                cells.append('—')
        shared = f' (= exp {data.spec.source[0]} {data.spec.source[1]})' \
            if data.spec.source else ''
        lines.append(f'| {data.spec.label} `{name}`{shared} | ' + ' | '.join(cells) + ' |')
    lines.append('')
    lines.append("Each cell: mean ± standard deviation across trials of the trial's mean over "
                 'those runs.')
    return lines


def _interval(values: tuple[float, float, float], digits: int = 0) -> str:
    mean, low, high = values
    if not np.isfinite(low):
        return f'{mean:+.{digits}f} [n/a]'
    return f'{mean:+.{digits}f} [{low:+.{digits}f}, {high:+.{digits}f}]'


def _estimate(values: np.ndarray, confidence: float) -> str:
    low, high = stats.confidence_band(values[:, None], confidence)
    if values.size < 2:
        return f'{values.mean():.1f}'
    return f'{values.mean():.1f} [{low[0]:.1f}, {high[0]:.1f}]'


def exp6_table(c: dict[str, ConditionData], s: StatsSettings) -> list[str]:
    """The transient (and final) cost of each corruption, with Welch t intervals."""
    from preference_advice_ros.experiments.claims import CORRUPTED, HONEST, difference_interval

    runs = min(d.runs for d in c.values())
    transient = stats.window(runs, s.transient_runs, 'transient')
    final = stats.window(runs, s.final_runs, 'final')
    lines = [f'Cost of each corruption: iterations with the corrupted teammate minus with '
             f'honest peers (same mechanism), mean over trials with its {s.confidence:.0%} '
             'Welch t interval (independent trials).', '',
             f'| mechanism | corruption | cost, {stats.describe_window(transient)} | '
             f'relative | cost, {stats.describe_window(final)} |', '|---|---|---:|---:|---:|']
    pairs = [((m, k), name) for (m, k), name in CORRUPTED.items()]
    pairs.append((('preference', 'lying expert (one S-NR)'), 'single_liar_expert'))
    for (mechanism, kind), name in pairs:
        honest_name = 'single_expert' if name == 'single_liar_expert' else HONEST[mechanism]
        if name not in c or honest_name not in c:
            continue
        bad, good = c[name].metrics['iterations'], c[honest_name].metrics['iterations']
        cost_t = difference_interval(stats.window_means(bad, transient),
                                     stats.window_means(good, transient), s.confidence)
        cost_f = difference_interval(stats.window_means(bad, final),
                                     stats.window_means(good, final), s.confidence)
        base = stats.window_means(good, transient).mean()
        rel = f'{cost_t[0] / base:+.1%}' if base else 'n/a'
        label = 'Preference Advice' if mechanism == 'preference' else 'Advice Exchange'
        lines.append(f'| {label} | {kind} | {_interval(cost_t)} | {rel} | '
                     f'{_interval(cost_f)} |')
    lines.append('')
    return lines

def exp7_panels(c: dict[str, ConditionData]) -> list[tuple[str, str]]:
    """Experiment 7's set-ups present in `c`: (prefix, title)."""
    pa = c.get('single_preference_advice')
    expert = pa.spec.experts[0].runs if pa is not None and pa.spec.experts else '?'
    return [(setup, title) for setup, title in (
        ('single', f"One S-NR novice and the {expert}-run expert (experiment 3's set-up)"),
        ('team', "Four S-NR peers (experiment 1's set-up)")) if f'{setup}_no_advice' in c]


def exp7_table(c: dict[str, ConditionData], s: StatsSettings) -> list[str]:
    """Iterations and communication per condition, then the best method at each budget."""
    from preference_advice_ros.experiments.claims import _span, exp7_best
    from preference_advice_ros.experiments.specs import experiment7_budgets

    lines = []
    for setup, title in exp7_panels(c):
        own = {n: d for n, d in c.items() if n.startswith(f'{setup}_')}
        runs = min(d.runs for d in own.values())
        transient = stats.window(runs, s.transient_runs, 'transient')
        lines += [f'**{title}**: iterations ({s.confidence:.0%} t interval of the mean over '
                  'trials) and communication used. Requests = advisers asked per run, summed '
                  'over the team (each gets one answer, so messages = 2 x requests); advice '
                  'followed = answers that set the action (a baseline) or were accepted '
                  '(Preference Advice). Counted the same way for every method.', '',
                  f'| condition | budget | iterations, {stats.describe_window(transient)} | '
                  'requests per run | advice followed per run |', '|---|---:|---:|---:|---:|']
        for name, data in own.items():
            budget = data.spec.budget
            polls = data.metrics.get('advice_polls')
            given = data.metrics.get('advice_given')
            comm = (f'{polls.mean():.1f}', f'{given.mean():.1f}') \
                if polls is not None and given is not None \
                else (('0', '0') if not data.spec.has_advice else ('n/a', 'n/a'))
            lines.append(f'| `{name}` | {budget if budget is not None else "—"} | '
                         f'{_estimate(stats.window_means(data.metrics["iterations"], transient), s.confidence)} | '  # noqa: E501
                         f'{comm[0]} | {comm[1]} |')
        lines += ['', 'Best baseline at each budget (fewest transient iterations; the claims '
                  'below test it against the next best):', '']
        for budget in experiment7_budgets():
            ranked = exp7_best(c, setup, budget, _span(s, 'transient'))
            if ranked:
                text = ', '.join(f'{c[n].spec.label.split(",")[0]} {v.mean():.0f}'
                                 for n, v in ranked)
                tied = [n for n, v in ranked if v.mean() == ranked[0][1].mean()]
                best = ' = '.join(c[n].spec.label.split(',')[0] for n in tied)
                lines.append(f'- budget {budget}: **{best}**'
                             f'{" (a tie)" if len(tied) > 1 else ""} ({text})')
        lines.append('')
    return lines


def extra_tables(number: int, c: dict[str, ConditionData], s: StatsSettings) -> list[str]:
    """Experiment 6's and 7's tables beside the stage table (none for the paper's)."""
    if number == 6:
        return exp6_table(c, s)
    if number == 7:
        return exp7_table(c, s)
    return []


def _profile_line(config: Configuration) -> str:
    what = {'paper': 'the paper as written', 'rcisl': "the authors' MATLAB code (RCISL)"}
    name = config.profile
    changed = config.changed()
    by_profile = sorted(k for k, (_, source) in changed.items() if source == 'profile')
    others = sorted((k, v, source) for k, (v, source) in changed.items() if source != 'profile')
    text = f'**profile `{name}`** ({what.get(name, f"config/profiles/{name}.yaml")}'
    text += f'; it sets {", ".join(f"`{k}`" for k in by_profile)})' if by_profile else ')'
    if others:
        text += ', and ' + ', '.join(f'`{k}={v!r}` ({source})' for k, v, source in others)
    return text


def _escape(text: str) -> str:
    return text.replace('|', '\\|')


def censoring_table(section: Section, s: StatsSettings, cap: int, threshold: float) -> list[str]:
    """The share of runs that hit the iteration cap, per condition and stage."""
    own = {name: d for name, d in section.conditions.items() if name != 'skill'}
    runs = min(d.runs for d in own.values())
    spans = [('transient', stats.window(runs, s.transient_runs, 'transient')),
             ('final', stats.window(runs, s.final_runs, 'final')), ('all', slice(0, runs))]
    lines = [f'Runs that hit the {cap}-iteration cap (their iterations and effort are lower '
             'bounds). Where more than '
             f"{threshold:.0%} of a claim's runs are capped in either condition, the claim "
             "compares each trial's median over its runs instead of its mean, and says so.", '',
             '| condition | ' + ' | '.join(f'capped, {stats.describe_window(span)}'
                                          for _, span in spans) + ' |',
             '|---|' + '---:|' * len(spans)]
    for name, data in own.items():
        cells = []
        for _, span in spans:
            share = stats.capped_share(data.metrics['iterations'][:, span], cap)
            cells.append(f'**{share:.1%}**' if share > threshold else f'{share:.1%}')
        lines.append(f'| `{name}` | ' + ' | '.join(cells) + ' |')
    lines.append('')
    return lines


def _pcell(p: float) -> str:
    return f'{p:.3g}' if np.isfinite(p) else 'n/a'


def claim_rows(section_claims: list[ClaimResult]) -> list[str]:
    """The claims table of one experiment."""
    lines = ["| claim | figure | paper's claim | verdict | Holm | effect [95 %] | test | p | "
             'power | trials | evidence |', '|---|---|---|---|---|---|---|---:|---:|---:|---|']
    for c in section_claims:
        if not c.testable:
            lines.append(f'| {c.key} | {c.figure} | {_escape(c.statement)} | **{c.verdict}** '
                         f'| | | | | | | {_escape(c.evidence)} |')
            continue
        alias = f' (= {", ".join(c.aliases)})' if c.aliases else ''
        power = f'{c.power:.0%}' if np.isfinite(c.power) else 'n/a'
        lines.append(f'| {c.key}{alias} | {c.figure} | {_escape(c.statement)} | '
                     f'**{c.verdict}** | {c.verdict_holm} | {c.effect_text()} | '
                     f'{_escape(c.test)} | {_pcell(c.p)} | {power} at '
                     f'{c.smallest_effect:.0%} | {c.trials} | {_escape(c.evidence)} |')
    return lines


def _counts_text(all_claims: list[ClaimResult]) -> str:
    raw, holm = claims.counts(all_claims), claims.counts(all_claims, holm=True)
    distinct = sum(raw[o] for o in claims.OUTCOMES)
    text = (f'{len(all_claims)} claims are {distinct} distinct tests: **{raw["supported"]} '
            f'supported, {raw["contradicted"]} contradicted, {raw["inconclusive"]} '
            f"inconclusive**; with Holm's adjustment over the {distinct} tests "
            f'{holm["supported"]} supported, {holm["contradicted"]} contradicted, '
            f'{holm["inconclusive"]} inconclusive')
    if raw.get('not testable'):
        text += f'; {raw["not testable"]} not testable with these runs'
    return text


def render(sections: list[Section], *, settings: Settings, stats_settings: StatsSettings,
           config: Configuration, backend: str, out: Path,
           verdicts: claims.VerdictSettings | None = None, note: str = '') -> str:
    """The whole report as Markdown.

    Args:
        sections: One per experiment, in order.
        settings: Trials, runs, cap, experts and seed of the suite.
        stats_settings: Smoothing and test settings the figures and claims used.
        config: The effective configuration (its profile and what changed it).
        backend: Where the teams ran.
        out: The output folder DIR (figure links are relative to it).
        verdicts: The verdicts' thresholds (None: config/experiments.yaml `stats`).
        note: A line under the title (for example how the report was re-rendered).
    """
    verdicts = verdicts or claims.load_verdict_settings(settings.max_iterations)
    all_claims = [c for s in sections for c in s.claims]
    claims.finalize(all_claims, stats_settings.alpha)
    effects = ', '.join(f'{k} {v:.0%}' for k, v in verdicts.smallest_effect.items())
    lines = [
        "# Preference Advice: the paper's experiments reproduced",
        '',
        f'Generated {_dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")} by '
        f'`preference-advice experiments` (backend `{backend}`); arguments, seeds, '
        'versions and wall time are in [manifest.json](manifest.json).',
        '',
        f'- Trials per condition: {settings.trials}; runs: {settings.runs_team} (four robots), '
        f'{settings.runs_single} (one robot); iteration cap: {settings.max_iterations}; '
        f'experts trained for {", ".join(map(str, settings.expert_runs))} runs '
        f'({"one set per trial" if settings.experts_per == "trial" else "one set per seed"}); '
        f'experiment seed {settings.seed}.',
        f'- Configuration: {_profile_line(config)}; every effective value and its source '
        '(config/*.yaml, the profile, `--set`) is in manifest.json.',
        f'- Curves: mean over trials with a {stats_settings.moving_average}-run '
        f'{stats_settings.moving_average_mode} moving average, shaded '
        f'{stats_settings.confidence:.0%} confidence band of the mean; standard deviation '
        'figures: across trials at each run, smoothed the same way.',
        f'- Claims: each ends **supported**, **contradicted** or **inconclusive** against a '
        f'smallest effect of interest (config/experiments.yaml `stats`: {effects} of the '
        "reference's mean; claim 3.4: a share above one half). The trial is the replicate. "
        f'"Fewer / more" claims: one-sided Mann-Whitney U (Wilcoxon signed-rank when paired) at '
        f'alpha = {stats_settings.alpha}; supported when p < alpha and the 95 % bootstrap '
        'interval of the effect lies on the claimed side of 0, contradicted when the interval '
        'rules out an effect of interest in the claimed direction, inconclusive otherwise. '
        '"No difference" claims: two one-sided t tests at +- the smallest effect (supported '
        'when both reject; contradicted when the interval lies beyond it). Standard deviation '
        "claims: each trial's dispersion (mean absolute deviation from the per-run median) "
        'compared between conditions, the std across trials bootstrapped over trials. Every '
        'claim gives its power at the smallest effect and the trials per arm that '
        f'{verdicts.power_target:.0%} power needs. The same comparison of the same data is one '
        "test, listed with its aliases; Holm's adjustment runs over the distinct tests "
        '(`preference_advice_ros/experiments/claims.py`).',
        f'- {_counts_text(all_claims)}.',
        '',
    ]
    if note:
        lines[1:1] = ['', note]
    if settings.trials < 5:
        lines += [f'> With {settings.trials} trials these tests have little power: this is a '
                  'smoke test, not a result.', '']
    for section in sections:
        spec = section.spec
        lines += [f'## Experiment {spec.number}: {spec.title}', '']
        for data in section.conditions.values():
            if data is section.conditions.get('skill'):
                continue
            c = data.spec
            advisers = []
            if c.peers_advise:
                advisers.append('its teammates')
            if c.experts:
                advisers.append('frozen experts ' + ', '.join(e.name for e in c.experts))
            lines.append(f'- `{c.name}` ({c.label}): robots {" ".join(c.robot_types)}, '
                         f'mechanism {c.mechanism}, advisers: '
                         f'{" and ".join(advisers) if advisers else "none"}; {c.runs} runs '
                         f'x {data.trials} trial{"s" if data.trials != 1 else ""}.')
        lines.append('')
        for path in section.figures:
            rel = os.path.relpath(path, out)
            lines += [f'![{path.stem}]({rel})', '']
        lines += stage_table(section, stats_settings)
        if section.extra:
            lines += [''] + section.extra
        if spec.number == anchor.EXPERIMENT and anchor.CONDITION in section.conditions:
            lines += [''] + anchor.comparison(
                section.conditions[anchor.CONDITION].metrics['iterations'],
                stats_settings.confidence,
                f'`{anchor.CONDITION}`, profile `{config.profile}`',
                cap=settings.max_iterations)
        lines += [''] + censoring_table(section, stats_settings, verdicts.cap,
                                        verdicts.censored_share)
        rows = section.transfer
        if rows is None:
            rows = transfer.experiment_metrics(spec.number, section.conditions,
                                               verdicts.transfer, verdicts.seed)
        lines += transfer.table(rows, verdicts.transfer)
        lines += claim_rows(section.claims)
        lines.append('')
    differ = [c for c in all_claims if not c.holds]
    lines += ['## Where we differ from the paper', '']
    if differ:
        for claim in differ:
            lines.append(f'- {claim.key} ({claim.figure}): {claim.statement} — '
                         f'{claim.verdict} (Holm: {claim.verdict_holm}). {claim.evidence}')
    else:
        lines.append('Every claim checked is supported.')
    lines.append('')
    return '\n'.join(lines)
