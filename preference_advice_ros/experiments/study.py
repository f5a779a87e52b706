"""`preference-advice study divergences`: the paper as written vs the authors' code.

    preference-advice study divergences [--trials T] [--runs R] [--seed S] [--jobs J]
        [--out DIR] [--profile paper rcisl] [--set SECTION.KEY=VALUE ...]
        [--exp 1 2] [--divergences NAME ...] [--max-iterations N] [--quick]

For every divergence in `DIVERGENCES` (one row each: the option, the conditions it can
change, where the authors' code does it) and every profile studied (default `paper` and
`rcisl`), the profile is run with that one option switched to the other reading, on the
conditions that option can affect, next to the unswitched profile on the same conditions and
seeds. Trials are paired (same seeds, same layouts), so each effect is a per-trial
difference with a t interval. A control condition, `exp1/no_advisers` (four S-NR robots with
the Preference Advice machinery but no adviser), separates the eq 11 flattening's extra
exploration from advice.

It writes DIR/divergences.csv (columns divergence, profile, condition, metric, trials, mean,
ci_low, ci_high), DIR/divergences.png and DIR/report.md ("The paper as written vs the
authors' code": a table, the figure, and which of the paper's claims depend on which
divergence), plus DIR/manifest.json. Every trial is a suite job (experiments/suite.py), so a
rerun keeps completed trials and Ctrl-C is clean (exit 130); a bad profile, key, value or
divergence name exits with 2 before anything is written. The study can be made in parts:
`--divergences` subsets run into one DIR share the profiles' trials, and the whole command
then computes only what no part made.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime as _dt
import io
import os
import platform
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from preference_advice_ros import profiles
from preference_advice_ros.experiments import anchor, results, stats
from preference_advice_ros.experiments.claims import Checker, ClaimResult
from preference_advice_ros.experiments.data import ConditionData, condition_data
from preference_advice_ros.experiments.settings import Settings, StatsSettings, load_settings
from preference_advice_ros.experiments.specs import (
    ConditionSpec,
    ExperimentSpec,
    build_experiments,
)

# --- what is studied: data tables ------------------------------------------------------------

#: The control condition added to experiment 1: Preference Advice robots with no adviser.
CONTROL = 'no_advisers'

#: Every condition of the paper the study can run, as 'exp<N>/<condition>'.
TEAM_CONDITIONS = ('exp1/no_advice', 'exp1/preference_advice', 'exp1/advice_exchange',
                   'exp2/no_advice', 'exp2/preference_advice')
#: Every team a rule of the learner or the arena changes: the conditions and the control
#: (its robots learn, see and move like the others, so it must be switched with them).
EVERY_TEAM = (*TEAM_CONDITIONS, f'exp1/{CONTROL}')
PA_CONDITIONS = ('exp1/preference_advice', 'exp2/preference_advice')
AE_CONDITIONS = ('exp1/advice_exchange',)


@dataclass(frozen=True)
class Divergence:
    """One place where the authors' code departs from the paper's text.

    Attributes:
        name: Its identifier in divergences.csv and on the command line.
        key: The option, `section.key` (its values are the profiles').
        title: A short description for the report.
        conditions: The conditions it can change ('exp<N>/<condition>'), the only ones run.
        where: Where the authors' code does it (file:line).
        alternative: The value to switch to when the paper and rcisl profiles agree (a
            reading the project used before), or None to skip it then.
        project_option: A project option studied like a divergence (neither profile sets
            it; both run its default and the study tries `alternative`), not RCISL's.
    """

    name: str
    key: str
    title: str
    conditions: tuple[str, ...]
    where: str
    alternative: Any = None
    project_option: bool = False


#: The divergences, in report order. A new one (for example of the arena: `arena.<key>`
#: with EVERY_TEAM) is one more row here, plus its value in config/profiles/rcisl.yaml.
DIVERGENCES: tuple[Divergence, ...] = (
    Divergence('learning_rate', 'learner.alpha_visits', 'learning rate: 1/(1 + v_t(s))^0.9 '
               'per state vs 1/(1 + earlier updates of (s, a))', EVERY_TEAM,
               'QLearning.m:107,153,212; Configuration.m:186-187'),
    Divergence('eq11_flattening', 'preference_advice.flatten_eq11', 'eq 11: sqrt(|k|) when '
               'advised vs sqrt((1 - eps)|k|) at every step', (*PA_CONDITIONS,
                                                              f'exp1/{CONTROL}'),
               'PreferenceAdvice.m:372-373'),
    Divergence('meta_learning_rate', 'preference_advice.meta_alpha', 'meta-MDP alpha: '
               '1/(1 + earlier updates) vs 1/(2 + earlier updates)', PA_CONDITIONS,
               'QLearning.m (meta-MDP)', alternative='including_current'),
    Divergence('confidence_bit', 'preference_advice.strict_confidence', 'meta state bit: '
               'psi_m > psi_o vs psi_m >= psi_o', PA_CONDITIONS, 'PreferenceAdvice.m:467'),
    Divergence('eq20_baseline', 'preference_advice.reward_baseline', 'eq 20 baseline: running '
               'psi_o vs psi_o at the step start', PA_CONDITIONS,
               'PreferenceAdvice.m:235,293-297,312,323'),
    Divergence('psi_hat', 'preference_advice.psi_hat', 'psi_hat: eq 19 of eq 11 vs '
               'sqrt(sum |k_hat| / (1 - eps))', PA_CONDITIONS, 'PreferenceAdvice.m getAdvice'),
    Divergence('similarity_clip', 'preference_advice.clip_similarity', 'eq 21: signed beta vs '
               'unit-vector components clipped at 0', PA_CONDITIONS,
               'PreferenceAdvice.m:279-281'),
    Divergence('ae_q_ep', 'advice_exchange.q_ep_source', "Advice Exchange q_ep: the adviser's "
               'Q vs the own Q when advice is used', AE_CONDITIONS, 'AdviceExchange.m:152,160',
               alternative='own'),
    Divergence('untried_fill', 'learner.untried_fill', 'Boltzmann over Q vs untried Q set to '
               '0.05 sum Q first', EVERY_TEAM, 'IndividualLearning.m:566'),
    Divergence('visit_count', 'learner.visit_count', 'v_t(s) of eqs 16, 17: visits incl. the '
               'current one vs earlier updates', EVERY_TEAM,
               'IndividualLearning.m Policy; PreferenceAdvice.m getAdvice'),
    Divergence('rays_items', 'arena.rays_detect_items', 'rays see the other items (paper) vs '
               'obstacles, terrain and walls only', EVERY_TEAM,
               'IndividualLearning.m:314-425'),
    Divergence('rays_robots', 'arena.rays_detect_robots', 'rays see the other robots vs not',
               EVERY_TEAM, 'IndividualLearning.m:314-425'),
    Divergence('done_robots_act', 'arena.done_robots_act', 'a robot whose item is returned '
               'stops vs keeps acting', EVERY_TEAM, 'ExecutiveSimulation.m:113-114'),
    Divergence('carried_item_angle', 'arena.carried_item_angle', 'item angle while carrying: '
               'sector 0 vs atan2(0, 0) - heading', EVERY_TEAM,
               'IndividualLearning.m:296-304'),
    Divergence('rays_behind_terrain', 'arena.rays_behind_terrain', 'a ray away from the '
               'terrain reads its hit vs bin 0, rigid (a `continue` skips its state)',
               EVERY_TEAM, 'IndividualLearning.m getStateVector'),
    Divergence('wall_range', 'arena.wall_range', 'a ray meeting a wall reads its distance vs '
               'its end point clipped to the arena', EVERY_TEAM,
               'IndividualLearning.m getStateVector'),
    # Only a rugged robot enters the terrain, and experiment 1 has none (4 S-NR): run at 25
    # trials there, this rule changed no bit of any run.
    Divergence('rays_in_terrain', 'arena.rays_in_terrain', 'a robot inside the terrain sees '
               'through it vs bin 0, terrain on every ray',
               tuple(c for c in TEAM_CONDITIONS if c.startswith('exp2/')),
               'IndividualLearning.m getStateVector'),
    # Not a divergence from RCISL but a check: both profiles cast rays with pybullet, and the
    # exact caster should read the same but for Bullet's iterative error on a few rays. Every
    # robot senses, so every team (the control too) on both experiments.
    Divergence('sensing', 'arena.sensing', "rays cast by pybullet's iterative ray test vs "
               'exactly (ray-disc, ray-line)', EVERY_TEAM,
               'none: a project option, world/exact.py vs world/physics.py',
               alternative='exact', project_option=True),
)

#: Claims of the paper on transient-stage iterations the study can check: (key, condition
#: a, condition b, statement) meaning a needs fewer iterations than b.
CLAIMS = (
    ('1.1', 'exp1/preference_advice', 'exp1/no_advice',
     'exp 1: Preference Advice needs fewer iterations than no advice'),
    ('1.3', 'exp1/advice_exchange', 'exp1/no_advice',
     'exp 1: Advice Exchange needs fewer iterations than no advice'),
    ('1.5', 'exp1/preference_advice', 'exp1/advice_exchange',
     'exp 1: Preference Advice needs fewer iterations than Advice Exchange'),
    ('2.1', 'exp2/preference_advice', 'exp2/no_advice',
     'exp 2: Preference Advice with heterogeneous peers needs fewer iterations than no advice'),
    ('control', f'exp1/{CONTROL}', 'exp1/no_advice',
     'exp 1 control: Preference Advice robots with no adviser need fewer iterations than no '
     'advice (exploration alone)'),
)

#: The columns of divergences.csv.
CSV_COLUMNS = ('divergence', 'profile', 'condition', 'metric', 'trials', 'mean', 'ci_low',
               'ci_high')
BASE = 'none'


def study_experiments(settings: Settings) -> dict[int, ExperimentSpec]:
    """The paper's experiments with the control condition added to experiment 1."""
    specs = build_experiments(settings)
    exp1 = specs[1]
    control = ConditionSpec(CONTROL, 'Preference Advice robots, no adviser (control)',
                            ('S-NR',) * 4, 'preference', False, (), settings.runs_team)
    specs[1] = dataclasses.replace(exp1, conditions=(*exp1.conditions, control))
    return specs


def _parse(condition: str) -> tuple[int, str]:
    exp, _, name = condition.partition('/')
    return int(exp.removeprefix('exp')), name


# --- variants ---------------------------------------------------------------------------------


@dataclass
class Variant:
    """One configuration run on some conditions: a profile, with one divergence switched.

    Attributes:
        profile: The profile studied.
        divergence: The divergence switched, or None for the profile as it is.
        value: The value the option is switched to (None for the base).
        config: The effective configuration.
        conditions: The conditions it runs.
        out: Its folder (trials, experts).
    """

    profile: str
    divergence: Divergence | None
    value: Any
    config: profiles.Configuration
    conditions: tuple[str, ...]
    out: Path

    @property
    def name(self) -> str:
        """'base' or the divergence's name."""
        return 'base' if self.divergence is None else self.divergence.name


def plan_variants(profile_names: Sequence[str], sets: Sequence[str],
                  divergences: Sequence[Divergence], experiments: Sequence[int],
                  out: Path) -> tuple[list[Variant], list[str]]:
    """Every configuration the study runs, and notes on divergences it skips.

    Raises:
        profiles.ConfigError: On a bad profile or --set.
    """
    paper = profiles.load_configuration('paper', sets)
    rcisl = profiles.load_configuration('rcisl', sets)
    wanted = {c for c in EVERY_TEAM if _parse(c)[0] in experiments}
    variants: list[Variant] = []
    notes: list[str] = []
    for name in profile_names:
        base_config = profiles.load_configuration(name, sets)
        switched: list[Variant] = []
        runs_here: set[str] = set()
        for divergence in divergences:
            conditions = tuple(c for c in divergence.conditions if c in wanted)
            if not conditions:
                continue
            current = base_config.value(divergence.key)
            # Towards the authors' code, or back to the paper where the profile has RCISL's.
            value = rcisl.value(divergence.key) if current != rcisl.value(divergence.key) \
                else paper.value(divergence.key)
            if value == current:
                value = divergence.alternative
                if value is None or value == current:
                    notes.append(f'{divergence.name}: `{divergence.key}` is {current!r} under '
                                 f'every profile studied and has no alternative; not run')
                    continue
            config = profiles.load_configuration(name, sets, [(divergence.key, value)])
            switched.append(Variant(name, divergence, value, config, conditions,
                                    out / 'variants' / name / divergence.name))
            runs_here.update(conditions)
        # The profile itself runs every condition a switched variant or a claim needs.
        for _, a, b, _ in CLAIMS:
            if a in wanted and b in wanted:
                runs_here.update((a, b))
        if f'exp2/{anchor.CONDITION}' in wanted:
            runs_here.add(f'exp2/{anchor.CONDITION}')
        ordered = tuple(c for c in EVERY_TEAM if c in runs_here)
        variants.append(Variant(name, None, None, base_config, ordered,
                                out / 'variants' / name / 'base'))
        variants += switched
    return variants, notes


# --- running ----------------------------------------------------------------------------------


def run_variants(variants: Sequence[Variant], settings: Settings, jobs: int, backend: str,
                 progress: bool, say: Any, scheduler: str | None = None,
                 overwrite: bool = False) -> Any:
    """Plan every variant's trials and run them all on one executor (the suite's: Dask)."""
    from preference_advice_ros.experiments import suite

    specs = study_experiments(settings)
    plans, ident = [], 0
    for variant in variants:
        experiments = tuple(sorted({_parse(c)[0] for c in variant.conditions}))
        options = suite.SuiteOptions(settings, experiments, variant.out, jobs, backend,
                                     config=variant.config)
        the_plan = suite.plan(options, specs, [_parse(c) for c in variant.conditions], ident)
        ident += len(the_plan.trial_jobs) + len(the_plan.expert_jobs)
        plans.append(the_plan)
        variant.out.mkdir(parents=True, exist_ok=True)
    done = suite.run_plans(plans, jobs, backend, progress, say, 'the study folder', None,
                           scheduler, overwrite)
    return plans, done


def load_variant(variant: Variant, the_plan: Any, specs: dict[int, ExperimentSpec],
                 trials: int) -> dict[str, ConditionData]:
    """Each condition's data of a finished variant."""
    out = {}
    for condition in variant.conditions:
        exp, name = _parse(condition)
        records = []
        for trial in range(trials):
            job = the_plan.trial_jobs[(exp, name, trial)]
            data = results.read_trial(Path(job.path), job.fingerprint)
            if data is None:
                raise FileNotFoundError(f'{job.path}: missing or stale; rerun the study')
            records.append(results.records_from_trial(data))
        out[condition] = condition_data(specs[exp].condition(name), records)
    return out


# --- numbers ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Estimate:
    """A mean across trials with its t interval."""

    mean: float
    low: float
    high: float
    trials: int

    def row(self, divergence: str, profile: str, condition: str,
            metric: str) -> tuple[object, ...]:
        """A divergences.csv row."""
        return (divergence, profile, condition, metric, self.trials, float(self.mean),
                float(self.low), float(self.high))

    def excludes_zero(self) -> bool:
        """Whether the interval lies entirely on one side of 0."""
        return self.trials > 1 and (self.low > 0 or self.high < 0)


def estimate(values: np.ndarray, confidence: float) -> Estimate:
    """Mean of per-trial values and its t interval (the mean itself with one trial)."""
    x = np.asarray(values, dtype=float)
    low, high = stats.confidence_band(x[:, None], confidence)
    return Estimate(float(x.mean()), float(low[0]), float(high[0]), int(x.size))


def _spans(runs: int, settings: StatsSettings) -> dict[str, slice]:
    return {'transient': stats.window(runs, settings.transient_runs, 'transient'),
            'final': stats.window(runs, settings.final_runs, 'final')}


def condition_rows(divergence: str, profile: str, condition: str, data: ConditionData,
                   settings: StatsSettings) -> list[tuple[object, ...]]:
    """The metric rows of one condition of one variant."""
    rows = []
    for stage, span in _spans(data.runs, settings).items():
        rows.append(estimate(stats.window_means(data.metrics['iterations'], span),
                             settings.confidence).row(divergence, profile, condition,
                                                      f'iterations_{stage}'))
    if 'advice_requested' in data.metrics:
        span = _spans(data.runs, settings)['transient']
        for metric in ('advice_requested', 'advice_accepted'):
            rows.append(estimate(stats.window_means(data.metrics[metric], span) * 100,
                                 settings.confidence).row(divergence, profile, condition,
                                                          f'{metric}_pct_transient'))
    return rows


def advice_effect(base: ConditionData, switched: ConditionData, metric: str,
                  settings: StatsSettings) -> Estimate:
    """The paired per-trial change of an advice share over the transient stage (% points)."""
    span = _spans(base.runs, settings)['transient']
    a = stats.window_means(base.metrics[metric], span) * 100
    b = stats.window_means(switched.metrics[metric], span) * 100
    return estimate(b - a, settings.confidence)


def effect(base: ConditionData, switched: ConditionData, stage: str,
           settings: StatsSettings) -> tuple[Estimate, Estimate]:
    """The paired per-trial change of a stage's iterations: absolute, and in % of the base."""
    span = _spans(base.runs, settings)[stage]
    a = stats.window_means(base.metrics['iterations'], span)
    b = stats.window_means(switched.metrics['iterations'], span)
    change = estimate(b - a, settings.confidence)
    scale = 100.0 / float(a.mean()) if a.mean() else float('nan')
    pct = Estimate(change.mean * scale, change.low * scale, change.high * scale, change.trials)
    return change, pct


# --- outputs ---------------------------------------------------------------------------------


def _text(value: Any) -> str:
    """A value as YAML writes it (true, 0.05, rcisl)."""
    return ('true' if value else 'false') if isinstance(value, bool) else str(value)


def _csv(rows: list[tuple[object, ...]]) -> str:
    return results.csv_text(CSV_COLUMNS, rows)


def _figure(path: Path, effects: list[tuple[str, str, str, Estimate]], stage_name: str,
            profile_names: Sequence[str]) -> Path:
    """Each divergence's % change of transient iterations, one panel per profile."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    order = [x.name for x in DIVERGENCES]
    places = list(EVERY_TEAM)
    rows = sorted({(d, c) for d, _, c, _ in effects},
                  key=lambda dc: (order.index(dc[0]) if dc[0] in order else len(order),
                                  places.index(dc[1]) if dc[1] in places else len(places)))
    height = max(2.5, 0.32 * len(rows) + 1.2)
    fig, axes = plt.subplots(1, len(profile_names), figsize=(5.2 * len(profile_names), height),
                             sharey=True, squeeze=False, layout='constrained')
    colors = {c: f'C{i}' for i, c in enumerate(EVERY_TEAM)}
    for ax, name in zip(axes[0], profile_names, strict=True):
        for y, (divergence, condition) in enumerate(rows):
            found = [e for d, p, c, e in effects if (d, p, c) == (divergence, name, condition)]
            if not found:
                continue
            e = found[0]
            ax.errorbar([e.mean], [y], xerr=[[e.mean - e.low], [e.high - e.mean]], fmt='o',
                        color=colors.get(condition, 'k'), capsize=3, markersize=4)
        ax.axvline(0.0, color='0.5', linewidth=0.8)
        ax.set_title(f'switched in profile `{name}`', fontsize=9)
        ax.set_xlabel(f'change of iterations, {stage_name} (% of the profile)')
        ax.grid(True, axis='x', alpha=0.3)
    axes[0][0].set_yticks(range(len(rows)))
    axes[0][0].set_yticklabels([f'{d}: {c}' for d, c in rows], fontsize=7)
    axes[0][0].invert_yaxis()
    fig.suptitle('Each divergence switched alone (mean of paired per-trial changes, '
                 'interval across trials)', fontsize=9)
    buffer = io.BytesIO()
    fig.savefig(buffer, format='png', dpi=110, bbox_inches='tight')
    plt.close(fig)
    results.atomic_write_bytes(path, buffer.getvalue())
    return path


def _gap(a: ConditionData, b: ConditionData, check: Checker, key: str,
         statement: str) -> ClaimResult:
    return check.differ(key, '', statement, a, b, 'iterations', 'transient', 'less')


def claim_lines(variants: Sequence[Variant], data: dict[tuple[str, str], dict[str, ConditionData]],
                settings: StatsSettings) -> list[str]:
    """Which of the paper's claims hold under each profile, and which divergence flips them."""
    check = Checker(settings)
    lines = ['### Which claims depend on which divergence', '',
             "Each claim is tested as the suite's report tests it (Mann-Whitney U across "
             f'trials, one-sided, alpha {settings.alpha}, transient stage), under the profile '
             'and under the profile with one divergence switched (conditions a divergence '
             "cannot change keep the profile's own trials).", '']
    for profile_name in dict.fromkeys(v.profile for v in variants):
        base = data.get((profile_name, 'base'), {})
        lines += [f'**Profile `{profile_name}`.**', '']
        for key, a, b, statement in CLAIMS:
            if a not in base or b not in base:
                continue
            verdict = _gap(base[a], base[b], check, key, statement)
            flips = []
            for variant in variants:
                if variant.profile != profile_name or variant.divergence is None:
                    continue
                if a not in variant.conditions and b not in variant.conditions:
                    continue
                own = data[(profile_name, variant.name)]
                switched = _gap(own.get(a, base[a]), own.get(b, base[b]), check, key,
                                statement)
                if switched.holds != verdict.holds:
                    flips.append(f'switching `{variant.divergence.key}` to '
                                 f'`{_text(variant.value)}` makes it {switched.verdict} '
                                 f'({switched.evidence.split(";")[0]})')
            text = f'- {key} ({statement}): **{verdict.verdict}** ({verdict.evidence}).'
            if flips:
                text += ' It depends on: ' + '; '.join(flips) + '.'
            else:
                text += ' No single divergence changes this verdict.'
            lines.append(text)
        lines.append('')
    return lines



def _effect_cell(found: Sequence[Any], unit: str = '', prefix: str = '') -> str:
    """The first effect as `prefix mean unit [low, high]`, bold when its interval excludes 0.

    '—' when there is none.
    """
    if not found:
        return '—'
    e = found[0]
    bold = '**' if e.excludes_zero() else ''
    return f'{prefix}{bold}{e.mean:+.1f}{unit} [{e.low:+.1f}, {e.high:+.1f}]{bold}'


def render(variants: Sequence[Variant], data: dict[tuple[str, str], dict[str, ConditionData]],
           effects: list[tuple[str, str, str, Estimate]], settings: Settings,
           stats_settings: StatsSettings, notes: Sequence[str], figure: Path, out: Path,
           argv: Sequence[str],
           advice: Sequence[tuple[str, str, str, str, Estimate]] = ()) -> str:
    """DIR/report.md."""
    profile_names = list(dict.fromkeys(v.profile for v in variants))
    any_data = next(iter(next(iter(data.values())).values()))
    runs = any_data.runs
    transient = stats.describe_window(_spans(runs, stats_settings)['transient'])
    lines = [
        '# Divergence study',
        '',
        f'Generated {_dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")} by '
        f'`preference-advice {" ".join(argv)}`; seeds, versions and every variant\'s effective '
        'configuration are in [manifest.json](manifest.json), the numbers in '
        '[divergences.csv](divergences.csv).',
        '',
        f'- {settings.trials} trials x {runs} runs per condition, cap '
        f'{settings.max_iterations} iterations, experiment seed {settings.seed}. Trials are '
        'paired: a switched variant uses the same seeds (layouts, robot generators) as its '
        'profile, so each change is a per-trial difference with a '
        f'{stats_settings.confidence:.0%} t interval.',
        '',
        "## The paper as written vs the authors' code",
        '',
        "Each row switches one option alone in one profile: in `paper` to the authors' code's "
        "value, in `rcisl` back to the paper's (or, where both profiles agree, to the "
        'reading the project used before). Only the conditions the option can change are run '
        '(`exp1/no_advisers` is the control: Preference Advice robots with no adviser, so only '
        "the flattening's exploration acts).",
        '',
        "Divergences (option; where the authors' code does it):",
        '',
    ]
    shown = [d for d in DIVERGENCES if any(e[0] == d.name for e in effects)]
    for divergence in shown:
        lines.append(f'- **{divergence.name}**: {divergence.title} (`{divergence.key}`; '
                     f'RCISL {divergence.where}).')
    lines += ['', f'| divergence | condition | {" | ".join(f"switched in `{p}`: change of iterations, {transient}" for p in profile_names)} |',  # noqa: E501
              '|---|---|' + '---:|' * len(profile_names)]
    for divergence in shown:
        for condition in divergence.conditions:
            cells = []
            for name in profile_names:
                found = [e for d, p, c, e in effects
                         if (d, p, c) == (divergence.name, name, condition)]
                variant = next((v for v in variants if v.profile == name
                                and v.divergence is divergence), None)
                cells.append(_effect_cell(found, ' %', f'→ `{_text(variant.value)}`: ')
                             if variant is not None else '—')
            if all(c == '—' for c in cells):
                continue
            lines.append(f'| {divergence.name} | {condition} | {" | ".join(cells)} |')
    lines += ['', 'Bold: the interval excludes 0. The conditions each divergence can change '
              'are the only ones run for it.', '']
    for note in notes:
        lines.append(f'- {note}')
    if notes:
        lines.append('')
    if advice:
        lines += ['How often advice is used changes too (the paired change of the share of '
                  f'steps with advice requested / accepted, {transient}, in percentage points):',
                  '', '| divergence | condition | ' + ' | '.join(
                      f'switched in `{p}`: requested | accepted' for p in profile_names) + ' |',
                  '|---|---|' + '---:|---:|' * len(profile_names)]
        for divergence in shown:
            for condition in divergence.conditions:
                cells = []
                for name in profile_names:
                    for metric in ('advice_requested', 'advice_accepted'):
                        found = [e for d, p, c, m, e in advice
                                 if (d, p, c, m) == (divergence.name, name, condition, metric)]
                        cells.append(_effect_cell(found))
                if any(c != '—' for c in cells):
                    lines.append(f'| {divergence.name} | {condition} | {" | ".join(cells)} |')
        lines.append('')
    lines += [f'![divergences]({os.path.relpath(figure, out)})', '']
    # The profiles side by side.
    lines += ['### The two profiles', '', '| condition | ' + ' | '.join(
        f'`{p}`: iterations {transient} | `{p}`: iterations, last runs | `{p}`: advice '
        'requested %' for p in profile_names) + ' |',
              '|---|' + '---:|---:|---:|' * len(profile_names)]
    conditions = list(dict.fromkeys(c for v in variants if v.divergence is None
                                    for c in v.conditions))
    for condition in conditions:
        cells = []
        for name in profile_names:
            d = data.get((name, 'base'), {}).get(condition)
            if d is None:
                cells += ['—'] * 3
                continue
            spans = _spans(d.runs, stats_settings)
            t = estimate(stats.window_means(d.metrics['iterations'], spans['transient']),
                         stats_settings.confidence)
            f = estimate(stats.window_means(d.metrics['iterations'], spans['final']),
                         stats_settings.confidence)
            cells += [f'{t.mean:.0f} [{t.low:.0f}, {t.high:.0f}]',
                      f'{f.mean:.0f} [{f.low:.0f}, {f.high:.0f}]']
            if 'advice_requested' in d.metrics:
                r = estimate(stats.window_means(d.metrics['advice_requested'],
                                                spans['transient']) * 100,
                             stats_settings.confidence)
                cells.append(f'{r.mean:.1f} [{r.low:.1f}, {r.high:.1f}]')
            else:
                cells.append('—')
        lines.append(f'| {condition} | ' + ' | '.join(cells) + ' |')
    lines.append('')
    for name in profile_names:
        d = data.get((name, 'base'), {}).get(f'exp2/{anchor.CONDITION}')
        if d is not None:
            lines += anchor.comparison(d.metrics['iterations'], stats_settings.confidence,
                                       f'exp 2 `no_advice`, profile `{name}`',
                                       cap=settings.max_iterations)
    lines += claim_lines(variants, data, stats_settings)
    return '\n'.join(lines) + '\n'


# --- the command --------------------------------------------------------------------------------


def parser() -> argparse.ArgumentParser:
    """The command's argument parser."""
    p = argparse.ArgumentParser(
        prog='preference-advice study divergences',
        description="What each divergence between the paper and the authors' code does: "
                    'every option switched alone from each profile.')
    p.add_argument('--trials', type=int, help='trials per condition (default 15)')
    p.add_argument('--runs', type=int, help='runs per trial (default 200)')
    p.add_argument('--seed', type=int, help='experiment seed (default in '
                                            'config/experiments.yaml)')
    p.add_argument('--max-iterations', type=int, help='iteration cap of a run (default 4000)')
    p.add_argument('--jobs', type=int, default=None,
                   help='worker processes (default: the number of cores)')
    p.add_argument('--out', type=Path, default=None,
                   help='output folder (default results/study, results/quick-study with '
                        '--quick)')
    p.add_argument('--quick', action='store_true', help="the suite's --quick preset")
    p.add_argument('--exp', type=int, nargs='+', choices=(1, 2), default=[1, 2],
                   metavar='N', help='experiments whose conditions are run (default 1 2)')
    p.add_argument('--divergences', nargs='+', metavar='NAME',
                   help=f'only these ({", ".join(d.name for d in DIVERGENCES)})')
    p.add_argument('--profile', nargs='+', default=None, metavar='NAME',
                   help='profiles to switch from (default: paper rcisl)')
    p.add_argument('--set', dest='sets', action='append', default=[],
                   metavar='SECTION.KEY=VALUE',
                   help='override a value in every profile and variant (repeatable)')
    p.add_argument('--backend', default='embedded', help='where teams run (default embedded)')
    from preference_advice_ros.experiments.cli import add_executor_arguments

    add_executor_arguments(p)
    return p


def _fail(message: str) -> int:
    print(f'preference-advice study divergences: {message}', file=sys.stderr)
    return 2


def main(argv: Sequence[str] | None = None) -> int:
    """Run the study; exit 0, 1 (a trial failed), 2 (bad arguments), 130 (interrupted)."""
    args_list = list(sys.argv[1:] if argv is None else argv)
    if not args_list or args_list[0] != 'divergences':
        print('usage: preference-advice study divergences [options] (--help for them)',
              file=sys.stderr)
        return 2
    args = parser().parse_args(args_list[1:])
    try:
        settings = load_settings(quick=args.quick)
        for name in ('trials', 'runs', 'max_iterations', 'jobs'):
            value = getattr(args, name)
            if value is not None and value < 1:
                return _fail(f'--{name.replace("_", "-")} must be >= 1, got {value}')
        if args.seed is not None and args.seed < 0:
            return _fail(f'--seed must be >= 0, got {args.seed}')
        settings = settings.replace(trials=args.trials, seed=args.seed,
                                    max_iterations=args.max_iterations)
        if args.runs is not None:
            settings = settings.replace(runs_team=args.runs, runs_single=args.runs)
        names = [d.name for d in DIVERGENCES]
        unknown = [n for n in args.divergences or () if n not in names]
        if unknown:
            return _fail(f'unknown divergence(s) {unknown}; divergences: {", ".join(names)}')
        divergences = [d for d in DIVERGENCES if not args.divergences or d.name in
                       args.divergences]
        studied = args.profile or ['paper', 'rcisl']
        out = args.out or Path('results/quick-study' if args.quick else 'results/study')
        variants, notes = plan_variants(studied, args.sets, divergences, args.exp, out)
        stats_settings = profiles.load_configuration(studied[0], args.sets).build(
            'statistics')
        from preference_advice_ros.experiments import backends

        backends.get_backend(args.backend)
        if args.scheduler:
            from preference_advice_ros.experiments.executor import check_scheduler

            check_scheduler(args.scheduler)
    except (profiles.ConfigError, ValueError, KeyError, OSError) as error:
        return _fail(str(error))
    if not any(v.divergence is not None for v in variants):
        return _fail('nothing to study: no divergence can change the selected experiments')
    jobs = args.jobs or (os.cpu_count() or 1)
    return _run(variants, notes, settings, stats_settings, jobs, args.backend, out,
                ['study', *args_list], args.scheduler, args.overwrite)


def _run(variants: list[Variant], notes: list[str], settings: Settings,
         stats_settings: StatsSettings, jobs: int, backend: str, out: Path,
         argv: list[str], scheduler: str | None = None, overwrite: bool = False) -> int:
    from preference_advice_ros.experiments import suite
    from preference_advice_ros.experiments.cli import STOPS

    start = time.perf_counter()
    from preference_advice_ros.experiments.executor import sigterm_as_interrupt

    try:
        with sigterm_as_interrupt(), suite.lock(out):
            plans, done = run_variants(variants, settings, jobs, backend, True,
                                       lambda text: print(text, file=sys.stderr), scheduler,
                                       overwrite)
            specs = study_experiments(settings)
            data = {(v.profile, v.name): load_variant(v, p, specs, settings.trials)
                    for v, p in zip(variants, plans, strict=True)}
            rows: list[tuple[object, ...]] = []
            effects: list[tuple[str, str, str, Estimate]] = []
            advice: list[tuple[str, str, str, str, Estimate]] = []
            for variant in variants:
                label = BASE if variant.divergence is None else variant.divergence.name
                base = data[(variant.profile, 'base')]
                for condition, d in data[(variant.profile, variant.name)].items():
                    rows += condition_rows(label, variant.profile, condition, d,
                                           stats_settings)
                    if variant.divergence is None:
                        continue
                    for stage in ('transient', 'final'):
                        change, pct = effect(base[condition], d, stage, stats_settings)
                        rows.append(change.row(label, variant.profile, condition,
                                               f'iterations_{stage}_change'))
                        rows.append(pct.row(label, variant.profile, condition,
                                            f'iterations_{stage}_change_pct'))
                        if stage == 'transient':
                            effects.append((label, variant.profile, condition, pct))
                    if 'advice_requested' in d.metrics:
                        for metric in ('advice_requested', 'advice_accepted'):
                            change = advice_effect(base[condition], d, metric, stats_settings)
                            rows.append(change.row(label, variant.profile, condition,
                                                   f'{metric}_pct_transient_change'))
                            advice.append((label, variant.profile, condition, metric, change))
            results.atomic_write_text(out / 'divergences.csv', _csv(rows))
            figure = _figure(out / 'divergences.png', effects, stats.describe_window(
                _spans(settings.runs_team, stats_settings)['transient']),
                list(dict.fromkeys(v.profile for v in variants)))
            results.atomic_write_text(out / 'report.md', render(
                variants, data, effects, settings, stats_settings, notes, figure, out, argv,
                advice))
            results.atomic_write_json(out / 'manifest.json', {
                'argv': argv,
                'settings': settings.as_dict(),
                'statistics': dataclasses.asdict(stats_settings),
                'variants': [{'profile': v.profile, 'divergence': v.name,
                              'option': None if v.divergence is None else v.divergence.key,
                              'value': v.value, 'conditions': list(v.conditions),
                              'folder': os.path.relpath(v.out, out),
                              'configuration': v.config.manifest()} for v in variants],
                'notes': notes,
                'jobs_computed': done.computed, 'jobs_kept': done.kept,
                'robot_steps_computed': done.robot_steps,
                'worker_cpu_seconds': done.cpu_seconds,
                'wall_seconds': time.perf_counter() - start,
                'versions': suite._versions(), 'git': suite._git_commit(),
                'host': {'cpus': os.cpu_count(), 'platform': platform.platform()},
            })
    except STOPS as error:
        from preference_advice_ros.experiments.cli import stopped

        return stopped(error, out, 'preference-advice study divergences')
    print(f'{done.computed} job(s) computed, {done.kept} kept; '
          f'{done.robot_steps:,} robot-steps in {time.perf_counter() - start:.1f} s')
    print(f'report: {out / "report.md"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
