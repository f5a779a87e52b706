"""The paper's qualitative claims (section 5), each ending supported, contradicted or inconclusive.

A claim compares per-trial summaries (a trial's mean over a stage of runs; its median where
more than `stats.censored_share` of the runs hit the iteration cap) between conditions, or
within a condition for paired values (two advisers in the same trials, two stages of the same
trials). The trial is the replicate throughout; a run never is.

Every claim states its effect (the relative change of a over the reference b, or for claim
3.4 a share), a 95 % percentile bootstrap interval over trials, the test and its p, and the
power at the smallest effect of interest for the trials used (config/experiments.yaml
`stats`):

- "a fewer / more than b": one-sided Mann-Whitney U (independent trials) or Wilcoxon
  signed-rank (paired). Supported when p < alpha; contradicted when the interval rules out a
  change as large as the smallest effect of interest in the claimed direction; otherwise
  inconclusive.
- "no difference": two one-sided tests (Welch t, or paired t) at +- the smallest effect.
  Supported when both reject; contradicted when the interval lies wholly beyond +- that
  effect; otherwise inconclusive.
- standard deviation across trials: each trial's dispersion (mean absolute deviation from
  the per-run median across trials, the Brown-Forsythe form) compared between conditions with
  the same tests; the effect is the change of the std across trials, bootstrapped over
  trials.

The same comparison of the same data is one test: `finalize` gives it one signature, lists
its other claims as aliases, and adjusts the suite's distinct tests by Holm's method.
"""

from __future__ import annotations

import functools
import hashlib
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from preference_advice_ros.experiments import stats
from preference_advice_ros.experiments.data import ConditionData
from preference_advice_ros.experiments.settings import StatsSettings
from preference_advice_ros.experiments.stats import Comparison

OUTCOMES = ('supported', 'contradicted', 'inconclusive')
#: claims.csv, one row per claim (aliases share their test's numbers).
CSV_COLUMNS = ('experiment', 'claim', 'aliases', 'verdict', 'verdict_holm', 'effect', 'ci_low',
               'ci_high', 'test', 'p', 'power', 'trials', 'smallest_effect', 'p_holm',
               'trials_for_power', 'effect_unit', 'measure', 'figure', 'statement', 'holds',
               'evidence')


@dataclass(frozen=True)
class VerdictSettings:
    """Thresholds and bootstrap of the verdicts (config/experiments.yaml `stats`).

    Attributes:
        smallest_effect: Kind of claim -> smallest effect of interest, relative to the
            reference's mean.
        rank_share_margin: Claim 3.4: the share above one half its power is computed at.
        censored_share: Above this share of capped runs a claim compares medians.
        power_target: The power "trials needed" is computed for.
        bootstrap: Resamples per interval.
        seed: Seed of every bootstrap generator.
        cap: The iteration cap (a run at it was cut short).
        transfer: The transfer metrics' settings (transfer.py).
    """

    smallest_effect: Mapping[str, float]
    rank_share_margin: float = 0.10
    censored_share: float = 0.05
    power_target: float = 0.8
    bootstrap: int = 5000
    seed: int = 20240101
    cap: int = 4000
    transfer: Mapping[str, Any] = field(default_factory=dict)

    def delta(self, kind: str) -> float:
        """The smallest effect of interest of a kind of claim."""
        if kind not in self.smallest_effect:
            raise KeyError(f'experiments.yaml stats.smallest_effect has no {kind!r} (has '
                           f'{sorted(self.smallest_effect)})')
        return float(self.smallest_effect[kind])


def load_verdict_settings(cap: int | None = None) -> VerdictSettings:
    """Read config/experiments.yaml `stats` (and the suite's cap unless `cap` is given).

    Raises:
        ValueError: On a missing or out-of-range value, naming it.
    """
    from preference_advice_ros.config import load_section

    data = dict(load_section('experiments.yaml', 'stats'))
    effects = {str(k): float(v) for k, v in dict(data.pop('smallest_effect')).items()}
    if any(not 0.0 < v < 1.0 for v in effects.values()):
        raise ValueError(f'experiments.yaml stats.smallest_effect: each in (0, 1), got {effects}')
    if cap is None:
        cap = int(load_section('experiments.yaml', 'suite')['max_iterations'])
    settings = VerdictSettings(smallest_effect=effects, cap=cap,
                               transfer=dict(data.pop('transfer', {})), **data)
    if settings.bootstrap < 100:
        raise ValueError(f'experiments.yaml stats.bootstrap must be >= 100, got '
                         f'{settings.bootstrap}')
    return settings


@dataclass
class ClaimResult:
    """A claim and what the data say.

    Attributes:
        key: Short identifier, for example '1.1'.
        figure: The paper's figure it is read from.
        statement: The claim, in the paper's sense.
        holds: Whether the data support it (outcome 'supported').
        evidence: The numbers behind the verdict, one line.
        tests: The tests done.
        underpowered: True when the power at the smallest effect is below the target.
        testable: False when the data cannot be tested at all (for example too few runs).
        outcome: 'supported', 'contradicted' or 'inconclusive' ('' when not testable).
        effect: The relative change of a over b (or the share, see `effect_unit`).
        ci_low: Lower end of its 95 % bootstrap interval.
        ci_high: Upper end.
        effect_unit: 'relative' (a fraction of the reference's mean) or 'share'.
        test: The test that decides, in words.
        p: Its p-value (for a claim of several parts, the largest: intersection-union).
        power: Its power at the smallest effect of interest for these trials.
        trials: Trials used, '15 vs 15' or '15'.
        smallest_effect: The smallest effect of interest.
        trials_for_power: Trials per arm that `power_target` needs (None: beyond 2000).
        measure: 'mean' or what replaced it (the per-trial median under censoring).
        refuted: Whether the interval alone contradicts the claim (kept for Holm).
        agrees: Whether the interval lies on the claimed side (support needs it, with p).
        signature: The test's identity: same data, same comparison, same signature.
        aliases: The other claims that are the same test.
        p_holm: Holm-adjusted p over the suite's distinct tests.
        outcome_holm: The outcome with `p_holm` in place of p.
    """

    key: str
    figure: str
    statement: str
    holds: bool
    evidence: str
    tests: list[Comparison] = field(default_factory=list)
    underpowered: bool = False
    testable: bool = True
    outcome: str = ''
    effect: float = math.nan
    ci_low: float = math.nan
    ci_high: float = math.nan
    effect_unit: str = 'relative'
    test: str = ''
    p: float = math.nan
    power: float = math.nan
    trials: str = ''
    smallest_effect: float = math.nan
    trials_for_power: int | None = None
    measure: str = 'mean'
    refuted: bool = False
    signature: str = ''
    agrees: bool = True
    aliases: list[str] = field(default_factory=list)
    p_holm: float = math.nan
    outcome_holm: str = ''

    @property
    def verdict(self) -> str:
        """'supported' / 'contradicted' / 'inconclusive', or why it cannot be tested."""
        if not self.testable:
            return 'not testable with these runs'
        return self.outcome or 'inconclusive'

    @property
    def verdict_holm(self) -> str:
        """The verdict after Holm's adjustment (the raw one before `finalize`)."""
        if not self.testable:
            return self.verdict
        return self.outcome_holm or self.verdict

    def effect_text(self) -> str:
        """'-5.3 % [-11.0, +0.4]' (relative) or '54 % [47, 61]' (share)."""
        if not np.isfinite(self.effect):
            return 'n/a'
        if self.effect_unit == 'share':
            return (f'{self.effect:.0%} [{self.ci_low:.0%}, {self.ci_high:.0%}]'
                    if np.isfinite(self.ci_low) else f'{self.effect:.0%} [n/a]')
        if not np.isfinite(self.ci_low):
            return f'{self.effect * 100:+.1f} % [n/a]'
        return (f'{self.effect * 100:+.1f} % [{self.ci_low * 100:+.1f}, '
                f'{self.ci_high * 100:+.1f}]')

    def csv_row(self, experiment: int) -> tuple[object, ...]:
        """This claim's claims.csv row (CSV_COLUMNS)."""
        def num(x: float) -> object:
            return float(f'{x:.6g}') if np.isfinite(x) else ''
        return (experiment, self.key, ' '.join(self.aliases), self.verdict, self.verdict_holm,
                num(self.effect), num(self.ci_low), num(self.ci_high), self.test, num(self.p),
                num(self.power), self.trials, num(self.smallest_effect), num(self.p_holm),
                '' if self.trials_for_power is None else self.trials_for_power,
                self.effect_unit, self.measure, self.figure, self.statement, int(self.holds),
                self.evidence)


Spans = Callable[[int], slice]


def _span(settings: StatsSettings, stage: str) -> Spans:
    def make(runs: int) -> slice:
        if stage == 'transient':
            return stats.window(runs, settings.transient_runs, 'transient')
        if stage == 'final':
            return stats.window(runs, settings.final_runs, 'final')
        if stage == 'all':
            return slice(0, runs)
        if stage == 'second_half':  # runs 101-200 of 200
            return slice(runs // 2, runs)
        if stage == 'after_transient':  # runs 51-200
            start = stats.window(runs, settings.transient_runs, 'transient').stop
            if start >= runs:
                raise ValueError(f'no runs after the transient stage with {runs} runs')
            return slice(start, runs)
        raise ValueError(f'unknown stage {stage!r}')
    return make


def _testable(method: Callable[..., ClaimResult]) -> Callable[..., ClaimResult]:
    """A check whose data cannot be tested (too few runs, NaN) reports so, not a crash."""
    @functools.wraps(method)
    def check(self: Checker, key: str, figure: str, statement: str, *args: Any,
              **kwargs: Any) -> ClaimResult:
        try:
            return method(self, key, figure, statement, *args, **kwargs)
        except ValueError as error:
            return ClaimResult(key, figure, statement, False, f'not testable: {error}', [],
                               True, False)
    return check


def _fmt(value: float) -> str:
    return f'{value:.4g}'


def _pfmt(p: float) -> str:
    return f'p = {p:.3g}' if np.isfinite(p) else 'p = n/a'


def _signature(*parts: object) -> str:
    digest = hashlib.sha256()
    for part in parts:
        if isinstance(part, np.ndarray):
            digest.update(np.ascontiguousarray(part, dtype=float).tobytes())
        else:
            digest.update(repr(part).encode('utf-8'))
        digest.update(b'\x1f')
    return digest.hexdigest()[:16]


def _pooled_sd(a: np.ndarray, b: np.ndarray) -> float:
    if a.size + b.size < 3:
        return math.nan
    ss = a.var(ddof=1) * (a.size - 1) if a.size > 1 else 0.0
    ss += b.var(ddof=1) * (b.size - 1) if b.size > 1 else 0.0
    return math.sqrt(ss / (a.size + b.size - 2))


def _sd(x: np.ndarray) -> float:
    return float(x.std(ddof=1)) if x.size > 1 else math.nan


def _directional(p: float, low: float, high: float, alpha: float, delta: float,
                 alternative: str) -> tuple[str, bool]:
    """(outcome, refuted by the interval) of a "less" / "greater" claim.

    Supported needs the test and the interval to agree: p < alpha and the interval wholly on
    the claimed side of no change.
    """
    agrees = bool(high < 0) if alternative == 'less' else bool(low > 0)
    # An interval wholly on the claimed side shows an effect in that direction, if a small
    # one: that never contradicts the claim.
    refuted = (bool(low > -delta) if alternative == 'less' else bool(high < delta)) and not agrees
    if p < alpha and agrees:
        return 'supported', refuted
    return ('contradicted' if refuted else 'inconclusive'), refuted


def _equivalence(p: float, low: float, high: float, alpha: float,
                 delta: float) -> tuple[str, bool]:
    """(outcome, refuted by the interval) of a "no difference" claim."""
    refuted = bool(low > delta or high < -delta)
    if p < alpha:
        return 'supported', refuted
    return ('contradicted' if refuted else 'inconclusive'), refuted


def _power_text(result: ClaimResult, target: float) -> str:
    need = (f'{result.trials_for_power} per arm for {target:.0%}'
            if result.trials_for_power is not None else f'> 2000 per arm for {target:.0%}')
    power = f'{result.power:.0%}' if np.isfinite(result.power) else 'n/a'
    return f'power {power} at {result.smallest_effect:.0%} ({need})'


class Checker:
    """Builds the claim results of one experiment from its conditions' data."""

    def __init__(self, settings: StatsSettings, verdicts: VerdictSettings | None = None) -> None:
        """Use the significance level and stages of `settings`, the thresholds of `verdicts`.

        Args:
            settings: Stages, smoothing, alpha and confidence.
            verdicts: Smallest effects, censoring, bootstrap; None reads config/.
        """
        self.settings = settings
        self.alpha = settings.alpha
        self.verdicts = verdicts if verdicts is not None else load_verdict_settings()

    def stage(self, name: str) -> Spans:
        """The runs of a stage for a given number of runs."""
        return _span(self.settings, name)

    def _rng(self, signature: str) -> np.random.Generator:
        return stats.rng_for(self.verdicts.seed, 'claim', signature)

    def _interval(self, xa: np.ndarray, xb: np.ndarray, paired: bool,
                  signature: str) -> tuple[float, float]:
        return stats.bootstrap_relative_change(xa, xb, paired=paired,
                                               draws=self.verdicts.bootstrap,
                                               rng=self._rng(signature),
                                               confidence=self.settings.confidence)

    def _stage_values(self, a: ConditionData, b: ConditionData, metric: str,
                      span: slice) -> tuple[np.ndarray, np.ndarray, str]:
        """Per-trial stage summaries: means, or medians where too many runs are capped."""
        ma, mb = a.metrics[metric][:, span], b.metrics[metric][:, span]
        if ma.shape[1] == 0:
            raise ValueError(f'{stats.describe_window(span)} holds no runs')
        if metric in ('iterations', 'effort'):
            cap = self.verdicts.cap
            shares = [stats.capped_share(d.metrics['iterations'][:, span], cap) for d in (a, b)]
            if max(shares) > self.verdicts.censored_share:
                return (np.median(ma, axis=1), np.median(mb, axis=1),
                        f'per-trial median ({shares[0]:.1%} and {shares[1]:.1%} of runs capped '
                        f'at {cap})')
        return stats.window_means(ma, slice(None)), stats.window_means(mb, slice(None)), 'mean'

    def compare(self, key: str, figure: str, statement: str, xa: np.ndarray, xb: np.ndarray,
                *, label_a: str, label_b: str, what: str, kind: str, alternative: str,
                paired: bool, equivalence: bool = False, measure: str = 'mean') -> ClaimResult:
        """The core of every two-sample claim on per-trial values.

        Args:
            key: Claim id.
            figure: The paper's figure.
            statement: The claim.
            xa: Per-trial values of a (the advised, or the first adviser).
            xb: Those of b, the reference the effect is relative to.
            label_a: Name of a in the evidence.
            label_b: Name of b.
            what: What the values are ('runs 1-50, iterations').
            kind: Kind of claim (its smallest effect: config `stats.smallest_effect`).
            alternative: 'less' or 'greater' (ignored for equivalence).
            paired: Whether the trials pair up (the same trials of one condition).
            equivalence: A "no difference" claim (two one-sided tests).
            measure: What the per-trial values summarise ('mean', or the median's note).
        """
        xa, xb = np.asarray(xa, float).ravel(), np.asarray(xb, float).ravel()
        if paired and xa.size != xb.size:
            raise ValueError(f'paired test: samples of {xa.size} and {xb.size} values')
        if not (np.isfinite(xa).all() and np.isfinite(xb).all()) or not xa.size or not xb.size:
            raise ValueError('a statistical test got a NaN, an infinite value or no value')
        delta = self.verdicts.delta(kind)
        signature = _signature('equivalence' if equivalence else alternative, paired, xa, xb)
        effect = stats.relative_change(xa, xb)
        low, high = self._interval(xa, xb, paired, signature)
        ref = abs(float(xb.mean()))
        sd = _sd(xa - xb) if paired else _pooled_sd(xa, xb)
        n_b = None if paired else xb.size
        if equivalence:
            margin = delta * ref
            p = stats.tost(xa, xb, margin, paired=paired)
            name = f'two one-sided {"paired " if paired else "Welch "}t tests at +-{delta:.0%}'
            outcome, refuted = _equivalence(p, low, high, self.alpha, delta)
            tests: list[Comparison] = []

            def power_at(n: int, m: int | None) -> float:
                return stats.power_tost(margin, sd, n, m, alpha=self.alpha)
        else:
            test = (stats.wilcoxon_paired(xa, xb, alternative) if paired
                    else stats.mann_whitney(xa, xb, alternative))
            p = test.p_value
            name = f'{test.test}, one-sided ({alternative})'
            outcome, refuted = _directional(p, low, high, self.alpha, delta, alternative)
            tests = [test]

            def power_at(n: int, m: int | None) -> float:
                return stats.power_shift(delta * ref, sd, n, m, alpha=self.alpha,
                                         are=stats.RANK_ARE)
        # A rank test that cannot reach alpha with these trials has no power at all.
        power = 0.0 if tests and tests[0].min_p >= self.alpha else power_at(xa.size, n_b)
        need = stats.trials_for_power(
            lambda n: power_at(n, None if paired else n), self.verdicts.power_target)
        trials = f'{xa.size}' if paired else f'{xa.size} vs {xb.size}'
        result = ClaimResult(
            key, figure, statement, outcome == 'supported', '', tests,
            bool(np.isfinite(power) and power < self.verdicts.power_target)
            or not np.isfinite(power), True, outcome, effect, low, high, 'relative', name, p,
            power, trials, delta, need, measure, refuted, signature)
        if not equivalence:
            result.agrees = bool(high < 0) if alternative == 'less' else bool(low > 0)
        note = ''
        if outcome == 'supported' and refuted:
            note = ' (smaller than the smallest effect of interest)'
        result.evidence = (f'{what}: {label_a} {_fmt(float(xa.mean()))} vs {label_b} '
                           f'{_fmt(float(xb.mean()))}, {result.effect_text()}{note}; {name} '
                           f'{_pfmt(p)}; {_power_text(result, self.verdicts.power_target)}; '
                           f'{trials} trial{"s" if trials != "1" else ""}'
                           + ('' if measure == 'mean' else f'; {measure}'))
        return result

    @_testable
    def differ(self, key: str, figure: str, statement: str, a: ConditionData,
               b: ConditionData, metric: str, stage: str, alternative: str) -> ClaimResult:
        """A's per-trial stage values are less / greater than b's (Mann-Whitney U)."""
        span = self.stage(stage)(min(a.runs, b.runs))
        xa, xb, measure = self._stage_values(a, b, metric, span)
        return self.compare(key, figure, statement, xa, xb, label_a=a.spec.label,
                            label_b=b.spec.label, what=f'{stats.describe_window(span)}, '
                            f'{metric}', kind=metric, alternative=alternative, paired=False,
                            measure=measure)

    @_testable
    def same(self, key: str, figure: str, statement: str, a: ConditionData, b: ConditionData,
             metric: str, stage: str) -> ClaimResult:
        """A's and b's per-trial stage values are equivalent within +- the smallest effect."""
        span = self.stage(stage)(min(a.runs, b.runs))
        xa, xb, measure = self._stage_values(a, b, metric, span)
        return self.compare(key, figure, statement, xa, xb, label_a=a.spec.label,
                            label_b=b.spec.label, what=f'{stats.describe_window(span)}, '
                            f'{metric}', kind=metric, alternative='two-sided', paired=False,
                            equivalence=True, measure=measure)

    @_testable
    def std_lower(self, key: str, figure: str, statement: str, a: ConditionData,
                  b: ConditionData, metric: str, stage: str, expect_lower: bool) -> ClaimResult:
        """The spread across trials of a is lower than b's (or, not lower), trial by trial.

        Each trial's dispersion (`stats.trial_dispersion`) is one value: a one-sided
        Mann-Whitney U test for "lower"; for "no reduction" (`expect_lower` False), a
        one-sided Welch t test that the reduction is smaller than the smallest effect
        (non-inferiority). The effect is the change of the std across trials, with trials
        resampled.
        """
        span = self.stage(stage)(min(a.runs, b.runs))
        va, vb = a.metrics[metric][:, span], b.metrics[metric][:, span]
        if va.shape[0] < 2 or vb.shape[0] < 2:
            raise ValueError('a standard deviation across trials needs two trials')
        da, db = stats.trial_dispersion(va), stats.trial_dispersion(vb)
        delta = self.verdicts.delta('std')
        signature = _signature('std', expect_lower, va, vb)
        effect, low, high = stats.bootstrap_std_change(
            va, vb, draws=self.verdicts.bootstrap, rng=self._rng(signature),
            confidence=self.settings.confidence)
        sd, shift = _pooled_sd(da, db), delta * float(db.mean())
        if expect_lower:
            test = stats.mann_whitney(da, db, 'less')
            p, tests = test.p_value, [test]
            name = 'Mann-Whitney U on per-trial dispersion, one-sided (less)'
            outcome, refuted = _directional(p, low, high, self.alpha, delta, 'less')

            def power_at(n: int, m: int) -> float:
                return stats.power_shift(shift, sd, n, m, alpha=self.alpha, are=stats.RANK_ARE)
        else:
            p, tests = stats.shifted_welch(da, db, -shift, 'greater'), []
            name = f'Welch t on per-trial dispersion, reduction < {delta:.0%} (one-sided)'
            refuted = bool(high < -delta)
            outcome = ('supported' if p < self.alpha else
                       'contradicted' if refuted else 'inconclusive')

            def power_at(n: int, m: int) -> float:
                return stats.power_noninferiority(shift, sd, n, m, alpha=self.alpha)
        power = 0.0 if tests and tests[0].min_p >= self.alpha else power_at(da.size, db.size)
        need = stats.trials_for_power(lambda n: power_at(n, n), self.verdicts.power_target)
        trials = f'{da.size} vs {db.size}'
        result = ClaimResult(key, figure, statement, outcome == 'supported', '', tests,
                             not (power >= self.verdicts.power_target), True, outcome, effect,
                             low, high, 'relative', name, p, power, trials, delta, need,
                             'std across trials', refuted, signature, bool(high < 0)
                             if expect_lower else True)
        result.evidence = (f'{stats.describe_window(span)}, std of {metric} across trials '
                           f'(mean over runs): {a.spec.label} '
                           f'{_fmt(float(va.std(axis=0, ddof=1).mean()))} vs {b.spec.label} '
                           f'{_fmt(float(vb.std(axis=0, ddof=1).mean()))}, '
                           f'{result.effect_text()} (trials resampled); {name} {_pfmt(p)}; '
                           f'{_power_text(result, self.verdicts.power_target)}; {trials} trials')
        return result

    @_testable
    def paired(self, key: str, figure: str, statement: str, xa: np.ndarray, xb: np.ndarray,
               label_a: str, label_b: str, what: str, alternative: str,
               expect_difference: bool = True, kind: str = 'relevance') -> ClaimResult:
        """Paired per-trial values: Wilcoxon signed-rank, or two one-sided paired t tests."""
        return self.compare(key, figure, statement, xa, xb, label_a=label_a, label_b=label_b,
                            what=what, kind=kind, alternative=alternative, paired=True,
                            equivalence=not expect_difference)

    @_testable
    def share_first(self, key: str, figure: str, statement: str, shares: np.ndarray,
                    what: str, chance: float) -> ClaimResult:
        """Each trial's share of decisions that go to one adviser first is above one half.

        One-sided Wilcoxon signed-rank test of the shares against 1/2; contradicted when the
        interval of the mean share lies below 1/2.
        """
        x = np.asarray(shares, float)
        margin = float(self.verdicts.rank_share_margin)
        signature = _signature('share', x)
        test = stats.wilcoxon_paired(x, np.full_like(x, 0.5), 'greater')
        effect, low, high = stats.stratified_bootstrap(
            lambda s: s.mean(axis=-1), [x], draws=self.verdicts.bootstrap,
            rng=self._rng(signature), confidence=self.settings.confidence)
        p = test.p_value
        refuted = bool(high < 0.5)
        outcome = ('supported' if p < self.alpha and low > 0.5 else
                   'contradicted' if refuted else 'inconclusive')
        sd = _sd(x)

        def power_at(n: int) -> float:
            return stats.power_shift(margin, sd, n, None, alpha=self.alpha, are=stats.RANK_ARE)
        power = 0.0 if test.min_p >= self.alpha else power_at(x.size)
        need = stats.trials_for_power(power_at, self.verdicts.power_target)
        name = 'Wilcoxon signed-rank against 1/2, one-sided (greater)'
        result = ClaimResult(key, figure, statement, outcome == 'supported', '', [test],
                             not (power >= self.verdicts.power_target), True, outcome, effect,
                             low, high, 'share', name, p, power, f'{x.size}', margin, need,
                             'share of decisions', refuted, signature, bool(low > 0.5))
        p_chance = stats.wilcoxon_paired(x, np.full_like(x, chance), 'greater').p_value
        result.evidence = (f'{what}: {result.effect_text()} (one half needed; chance '
                           f'{chance:.0%}, above chance {_pfmt(p_chance)}); {name} {_pfmt(p)}; '
                           f'power {power:.0%} at one half + {margin:.0%} '
                           f'({need if need is not None else "> 2000"} trials for '
                           f'{self.verdicts.power_target:.0%}); {x.size} trials')
        return result


def combine(key: str, figure: str, statement: str, parts: list[ClaimResult]) -> ClaimResult:
    """A claim that needs every part: contradicted if one is, supported if all are.

    Its p is the largest of its parts' (the intersection-union test needs no correction),
    its power the smallest, and its effect the deciding part's (the contradicted one, else
    the one with the largest p).
    """
    testable = all(p.testable for p in parts)
    if not testable:
        return ClaimResult(key, figure, statement, False,
                           ' | '.join(p.evidence for p in parts),
                           [t for p in parts for t in p.tests], True, False)
    outcomes = [p.outcome for p in parts]
    outcome = ('contradicted' if 'contradicted' in outcomes else
               'supported' if all(o == 'supported' for o in outcomes) else 'inconclusive')
    refuted = [p for p in parts if p.refuted and p.outcome != 'supported']
    decider = refuted[0] if refuted else max(parts, key=lambda p: (np.nan_to_num(p.p, nan=1),))
    needs = [p.trials_for_power for p in parts]
    return ClaimResult(
        key, figure, statement, outcome == 'supported', ' | '.join(p.evidence for p in parts),
        [t for p in parts for t in p.tests], any(p.underpowered for p in parts), True,
        outcome, decider.effect, decider.ci_low, decider.ci_high, decider.effect_unit,
        f'all of {len(parts)}: ' + '; '.join(p.test for p in parts),
        max(np.nan_to_num(p.p, nan=1.0) for p in parts), min(p.power for p in parts),
        decider.trials, decider.smallest_effect,
        None if None in needs else max(n for n in needs if n is not None), decider.measure,
        any(p.refuted and p.outcome != 'supported' for p in parts),
        _signature('all', *(p.signature for p in parts)), all(p.agrees for p in parts))


def finalize(results: Sequence[ClaimResult], alpha: float) -> list[ClaimResult]:
    """Aliases and Holm's adjustment over the distinct tests of a suite's claims.

    Claims with the same signature are one test: each lists the others as aliases, and the
    test counts once in Holm's family. A Holm-adjusted verdict is supported when the adjusted
    p is below alpha; otherwise contradicted when the interval alone refutes the claim (the
    interval is not adjusted), else inconclusive. Idempotent.

    Returns:
        One claim per distinct test (the first of each group), in order.
    """
    groups: dict[str, list[ClaimResult]] = {}
    for result in results:
        if result.testable and result.signature:
            groups.setdefault(result.signature, []).append(result)
    firsts = [members[0] for members in groups.values()]
    adjusted = stats.holm([c.p for c in firsts])
    for first, p_holm in zip(firsts, adjusted, strict=True):
        members = groups[first.signature]
        for member in members:
            member.aliases = [m.key for m in members if m is not member]
            member.p_holm = p_holm
            member.outcome_holm = ('supported' if p_holm < alpha and member.agrees else
                                   'contradicted' if member.refuted else 'inconclusive')
    return firsts


def counts(results: Sequence[ClaimResult], holm: bool = False) -> dict[str, int]:
    """Distinct tests by outcome (raw or Holm), plus 'not testable' claims."""
    out = dict.fromkeys(OUTCOMES, 0)
    seen: set[str] = set()
    for result in results:
        if not result.testable:
            out['not testable'] = out.get('not testable', 0) + 1
            continue
        if result.signature in seen:
            continue
        seen.add(result.signature)
        out[result.verdict_holm if holm else result.verdict] += 1
    return out


def csv_rows(sections: Sequence[tuple[int, Sequence[ClaimResult]]]) -> list[tuple[object, ...]]:
    """claims.csv rows of every experiment's claims (after `finalize`)."""
    return [c.csv_row(number) for number, claims in sections for c in claims]


def _relevance_means(data: ConditionData, adviser: str, span: slice) -> np.ndarray:
    return stats.window_means(np.nan_to_num(data.relevance[adviser]), span)


def exp1_claims(c: dict[str, ConditionData], check: Checker) -> list[ClaimResult]:
    """Section 5, experiment 1 (Figs. 2-4)."""
    na, pa, ae = c['no_advice'], c['preference_advice'], c['advice_exchange']
    out = [
        check.differ('1.1', 'fig2a', 'Preference Advice needs fewer iterations than no advice '
                     'in the transient stage', pa, na, 'iterations', 'transient', 'less'),
        check.differ('1.2', 'fig2b', 'Preference Advice needs less total effort than no advice '
                     'in the transient stage', pa, na, 'effort', 'transient', 'less'),
        check.differ('1.3', 'fig2a', 'Advice Exchange needs fewer iterations than no advice in '
                     'the transient stage', ae, na, 'iterations', 'transient', 'less'),
        check.differ('1.4', 'fig2b', 'Advice Exchange needs less total effort than no advice in '
                     'the transient stage', ae, na, 'effort', 'transient', 'less'),
        check.differ('1.5', 'fig2a', 'Preference Advice improves more than Advice Exchange: '
                     'fewer iterations in the transient stage', pa, ae, 'iterations',
                     'transient', 'less'),
        check.differ('1.6', 'fig2b', 'Preference Advice improves more than Advice Exchange: '
                     'less total effort in the transient stage', pa, ae, 'effort', 'transient',
                     'less'),
        check.same('1.7', 'fig2a', 'Beyond run 100, Advice Exchange is indistinguishable from '
                   'no advice (iterations)', ae, na, 'iterations', 'second_half'),
        check.differ('1.8', 'fig2a', 'Beyond run 100, Preference Advice still needs fewer '
                     'iterations than no advice', pa, na, 'iterations', 'second_half', 'less'),
        check.same('1.9', 'fig2b', 'Beyond run 100, the reduction in total effort with '
                   'Preference Advice is no longer discernible', pa, na, 'effort',
                   'second_half'),
        check.std_lower('1.10', 'fig3a', 'Preference Advice reduces the standard deviation of '
                        'iterations across trials (all runs)', pa, na, 'iterations', 'all',
                        True),
        check.std_lower('1.11', 'fig3b', 'Preference Advice reduces the standard deviation of '
                        'total effort across trials (all runs)', pa, na, 'effort', 'all', True),
        check.std_lower('1.12', 'fig3a', 'Advice Exchange gives no discernible reduction of the '
                        'standard deviation of iterations', ae, na, 'iterations', 'all', False),
        check.std_lower('1.13', 'fig3b', 'Advice Exchange gives no discernible reduction of the '
                        'standard deviation of total effort', ae, na, 'effort', 'all', False),
        check.differ('1.14', 'fig4', 'Preference Advice raises the average reward over no '
                     'advice', pa, na, 'avg_reward', 'all', 'greater'),
        check.differ('1.15', 'fig4', 'Advice Exchange raises the average reward over no advice',
                     ae, na, 'avg_reward', 'all', 'greater'),
        combine('1.16', 'fig4', 'Preference Advice and Advice Exchange differ in average reward '
                'only within the first 50 runs', [
                    check.differ('', '', '', pa, ae, 'avg_reward', 'transient', 'greater'),
                    check.same('', '', '', pa, ae, 'avg_reward', 'after_transient')]),
    ]
    return out


def exp2_claims(c: dict[str, ConditionData], check: Checker) -> list[ClaimResult]:
    """Section 5, experiment 2 (Figs. 5-7)."""
    na, pa = c['no_advice'], c['preference_advice']
    return [
        check.differ('2.1', 'fig5a', 'With heterogeneous peers, Preference Advice needs fewer '
                     'iterations than no advice in the transient stage', pa, na, 'iterations',
                     'transient', 'less'),
        check.differ('2.2', 'fig5b', 'With heterogeneous peers, Preference Advice needs less '
                     'total effort than no advice in the transient stage', pa, na, 'effort',
                     'transient', 'less'),
        check.std_lower('2.3', 'fig6a', 'Heterogeneous advice lowers (does not raise) the '
                        'standard deviation of iterations', pa, na, 'iterations', 'all', True),
        check.std_lower('2.4', 'fig6b', 'Heterogeneous advice lowers (does not raise) the '
                        'standard deviation of total effort', pa, na, 'effort', 'all', True),
        check.differ('2.5', 'fig7', 'Preference Advice raises the average reward over no '
                     'advice', pa, na, 'avg_reward', 'all', 'greater'),
    ]


def exp3_claims(c: dict[str, ConditionData], check: Checker) -> list[ClaimResult]:
    """Section 5, experiment 3 (Figs. 8-9)."""
    pa = c['preference_advice']
    runs = pa.runs
    transient, final = check.stage('transient')(runs), check.stage('final')(runs)
    requested = pa.metrics['advice_requested']
    accepted = pa.metrics['advice_accepted']
    early = slice(0, max(1, runs // 10))
    peak = slice(runs // 5, max(runs // 5 + 1, 2 * runs // 5))
    curve = stats.moving_average(accepted, check.settings.moving_average,
                                 check.settings.moving_average_mode).mean(axis=0)
    peak_run = int(np.argmax(curve)) + 1
    out = [
        check.paired('3.1', 'fig8', 'Advice requests fall over time (final stage below the '
                     'transient stage)', stats.window_means(requested, final),
                     stats.window_means(requested, transient),
                     f'requested, {stats.describe_window(final)}',
                     stats.describe_window(transient), 'share of steps', 'less',
                     kind='advice_share'),
        combine('3.2', 'fig8', 'Advice acceptance rises to a peak (paper: near run 30) and '
                f'diminishes thereafter (our smoothed peak: run {peak_run})', [
                    check.paired('', '', '', stats.window_means(accepted, peak),
                                 stats.window_means(accepted, early),
                                 f'accepted, {stats.describe_window(peak)}',
                                 stats.describe_window(early), 'share of steps', 'greater',
                                 kind='advice_share'),
                    check.paired('', '', '', stats.window_means(accepted, peak),
                                 stats.window_means(accepted, final),
                                 f'accepted, {stats.describe_window(peak)}',
                                 stats.describe_window(final), 'share of steps', 'greater',
                                 kind='advice_share')]),
    ]
    advisers = list(pa.relevance)
    if len(advisers) == 3:
        low, mid, high = advisers  # the spec lists the experts by increasing training
        means = {a: _relevance_means(pa, a, final) for a in advisers}
        out.append(combine('3.3', 'fig9', "Relevance increases with the adviser's experience "
                           '(final stage)', [
                               check.paired('', '', '', means[high], means[mid], high, mid,
                                            f'omega, {stats.describe_window(final)}',
                                            'greater'),
                               check.paired('', '', '', means[mid], means[low], mid, low,
                                            f'omega, {stats.describe_window(final)}',
                                            'greater')]))
        best_other = np.maximum(means[low], means[mid])
        omega = check.paired('', '', '', means[high], best_other, high,
                             'the better of the others',
                             f'omega, {stats.describe_window(final)}', 'greater')
        # The paper: the 100-run expert "was consistently polled first". A robot polls its
        # advisers by relevance, so a run's end-of-run ranking is the order of the next run's
        # polls; the share of final-stage runs it ranks first is tested, omega beside it.
        values = np.stack([np.nan_to_num(pa.relevance[a][:, final]) for a in advisers])
        first = (values[2] > values[0]) & (values[2] > values[1])
        result = check.share_first('3.4', 'fig9', 'The most experienced (100-run) expert '
                                   'becomes the most relevant, so it is polled first',
                                   first.mean(axis=1), f'share of {stats.describe_window(final)} '
                                   f'run ends at which {high} ranks first',
                                   1.0 / len(advisers))
        if result.testable:
            result.evidence += f' | beside it, {omega.evidence}'
        out.append(result)
    return out


def exp4_claims(c: dict[str, ConditionData], check: Checker) -> list[ClaimResult]:
    """Section 5, experiment 4 (Figs. 10-11)."""
    pa, na, skill = c['preference_advice'], c['no_advice'], c.get('skill')
    final = check.stage('final')(pa.runs)
    names = {a.split('_')[1]: a for a in pa.relevance}  # expert_<type>_<runs>
    out = []
    if set(names) == {'S-NR', 'F-NR', 'S-R', 'F-R'}:
        m = {t: _relevance_means(pa, a, final) for t, a in names.items()}
        what = f'omega, {stats.describe_window(final)}'
        slow = (m['S-NR'] + m['S-R']) / 2
        fast = (m['F-NR'] + m['F-R']) / 2
        out += [
            check.paired('4.1', 'fig10', 'The slow advisers (S-NR, S-R) are more relevant than '
                         'the fast ones (F-NR, F-R)', slow, fast, 'slow mean', 'fast mean',
                         what, 'greater'),
            check.paired('4.2', 'fig10', 'S-NR and S-R experts are about equally relevant',
                         m['S-NR'], m['S-R'], 'S-NR', 'S-R', what, 'two-sided', False),
            check.paired('4.3', 'fig10', 'F-NR and F-R experts have similar relevance',
                         m['F-NR'], m['F-R'], 'F-NR', 'F-R', what, 'two-sided', False),
            check.paired('4.4', 'fig10', 'The relevance gap between rugged and non-rugged '
                         'advisers is smaller than between fast and slow ones',
                         (abs(m['S-NR'] - m['S-R']) + abs(m['F-NR'] - m['F-R'])) / 2,
                         (abs(m['S-NR'] - m['F-NR']) + abs(m['S-R'] - m['F-R'])) / 2,
                         'rugged gap', 'speed gap', what, 'less'),
        ]
    if skill is not None:
        out.append(check.differ('4.5', 'fig11', 'Advisers of varying skill (exp 3) reduce '
                                'iterations against no advice in the transient stage', skill,
                                na, 'iterations', 'transient', 'less'))
    out.append(check.differ('4.6', 'fig11', 'Advisers of varying capabilities reduce '
                            'iterations against no advice in the transient stage', pa, na,
                            'iterations', 'transient', 'less'))
    if skill is not None:
        out.append(check.same('4.7', 'fig11', 'Both kinds of expert advisers give similar '
                              'improvements', skill, pa, 'iterations', 'transient'))
    return out


def exp5_claims(c: dict[str, ConditionData], check: Checker) -> list[ClaimResult]:
    """Section 5, experiment 5 (Fig. 12)."""
    experts = [d for name, d in c.items() if name.startswith('peers_expert_')]
    peers, na = c['peers_only'], c['no_advice']
    out = []
    for k, data in enumerate(experts):
        out.append(check.differ(f'5.{k + 1}', 'fig12', f'{data.spec.label}: the supplementary '
                                'expert reduces iterations further than peer-only advice in '
                                'the transient stage', data, peers, 'iterations', 'transient',
                                'less'))
    if len(experts) == 3:
        low, mid, high = experts
        out.append(combine('5.4', 'fig12', 'The 50- and 100-run experts help most (fewer '
                           'iterations than with the 10-run expert)', [
                               check.differ('', '', '', mid, low, 'iterations', 'transient',
                                            'less'),
                               check.differ('', '', '', high, low, 'iterations', 'transient',
                                            'less')]))
    out.append(check.differ('5.5', 'fig12', 'Peer-only advice needs fewer iterations than no '
                            'advice in the transient stage', peers, na, 'iterations',
                            'transient', 'less'))
    return out


# --- beyond the paper: experiments 6 and 7 (issue 15) ---------------------------------------


def difference_interval(a: np.ndarray, b: np.ndarray,
                        confidence: float) -> tuple[float, float, float]:
    """mean(a) - mean(b) with its Welch t interval (independent trials): (mean, low, high).

    With fewer than two trials on a side the interval is (NaN, NaN) around the mean.
    """
    import scipy.stats as sps

    a, b = np.asarray(a, float), np.asarray(b, float)
    diff = float(a.mean() - b.mean())
    if a.size < 2 or b.size < 2:
        return diff, float('nan'), float('nan')
    va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
    se = float(np.sqrt(va + vb))
    if se == 0.0:
        return diff, diff, diff
    df = (va + vb) ** 2 / (va ** 2 / (a.size - 1) + vb ** 2 / (b.size - 1))
    half = float(sps.t.ppf(0.5 + confidence / 2, df)) * se
    return diff, diff - half, diff + half


def relevance_by_adviser(data: ConditionData, span: slice,
                         skip_advisee: str | None = None) -> dict[str, np.ndarray]:
    """Adviser -> each trial's mean omega over `span`'s run ends, over its advisees.

    Args:
        data: A Preference Advice condition.
        span: The runs.
        skip_advisee: An advisee left out (the liar, whose own ranking is not at issue).
    """
    advisers: dict[str, None] = {}
    for trial in data.records:
        for advisee, adviser, _ in trial[0].relevance:
            if advisee != skip_advisee:
                advisers.setdefault(adviser, None)
    out = {}
    for adviser in advisers:
        values = np.zeros((data.trials, data.runs))
        for t, trial in enumerate(data.records):
            for r, record in enumerate(trial):
                omegas = [o for e, a, o in record.relevance
                          if a == adviser and e != skip_advisee]
                values[t, r] = sum(omegas) / len(omegas) if omegas else 0.0
        out[adviser] = stats.window_means(values, span)
    return out


#: Experiment 6's corrupted conditions: (mechanism word, corruption) -> condition name.
CORRUPTED = {(m, k): f'{m}_{k}' for m in ('preference', 'exchange')
             for k in ('liar', 'random', 'frozen')}
HONEST = {'preference': 'preference_advice', 'exchange': 'advice_exchange'}


def _cost_ratio(corrupted: ConditionData, honest: ConditionData, span: Spans) -> np.ndarray:
    """Each corrupted trial's stage mean over the honest condition's mean across trials."""
    window = span(min(corrupted.runs, honest.runs))
    base = stats.window_means(honest.metrics['iterations'], window).mean()
    return stats.window_means(corrupted.metrics['iterations'], window) / base


def exp6_claims(c: dict[str, ConditionData], check: Checker) -> list[ClaimResult]:
    """Experiment 6: adversarial and unreliable advisers (issue 15)."""
    na, liar = c['no_advice'], c['preference_liar']
    out = [
        check.same('6.1', 'fig_exp6_iterations', 'With a lying teammate, Preference Advice '
                   'still converges: its final-stage iterations match no advice', liar, na,
                   'iterations', 'final'),
        check.same('6.2', 'fig_exp6_iterations', 'A novice with a single lying expert still '
                   'converges: its final-stage iterations match no advice',
                   c['single_liar_expert'], c['single_no_advice'], 'iterations', 'final'),
    ]
    final = check.stage('final')(liar.runs)
    omega = relevance_by_adviser(liar, final, skip_advisee='robot_3')
    honest = [a for a in omega if a != 'robot_3']
    if 'robot_3' in omega and honest:
        lowest = np.min(np.stack([omega[a] for a in honest]), axis=0)
        out.append(check.paired('6.3', 'fig_exp6_relevance', "The liar's relevance ends below "
                                "every honest adviser's (its advisees' omega, final stage)",
                                omega['robot_3'], lowest, 'liar robot_3',
                                'the least relevant honest peer',
                                f'omega, {stats.describe_window(final)}', 'less'))
    span = check.stage('transient')
    pa_cost = _cost_ratio(liar, c['preference_advice'], span)
    ae_cost = _cost_ratio(c['exchange_liar'], c['advice_exchange'], span)
    window = stats.describe_window(span(min(liar.runs, c['exchange_liar'].runs)))
    out.append(_hurt_more(check, '6.4', 'fig_exp6_iterations', 'Advice Exchange is hurt more '
                          'by a liar than Preference Advice (transient iterations over its own '
                          "honest team's)", ae_cost, pa_cost, window))
    return out


def _hurt_more(check: Checker, key: str, figure: str, statement: str, ae_cost: np.ndarray,
               pa_cost: np.ndarray, window: str) -> ClaimResult:
    """The liar's cost ratio is greater under Advice Exchange (Mann-Whitney U, one-sided)."""
    try:
        return check.compare(key, figure, statement, ae_cost, pa_cost,
                             label_a='Advice Exchange', label_b='Preference Advice',
                             what=f'{window}, iterations with a liar / with honest peers',
                             kind='cost_ratio', alternative='greater', paired=False)
    except ValueError as error:
        return ClaimResult(key, figure, statement, False, f'not testable: {error}', [], True,
                           False)


def exp7_best(c: dict[str, ConditionData], setup: str, budget: int,
              span: Spans) -> list[tuple[str, np.ndarray]]:
    """The baselines of one set-up at one budget, best first: (condition, trial means)."""
    from preference_advice_ros.experiments.specs import BASELINE_LABELS

    rows = []
    for mechanism in BASELINE_LABELS:
        data = c.get(f'{setup}_{mechanism}_b{budget}')
        if data is not None:
            values = stats.window_means(data.metrics['iterations'], span(data.runs))
            rows.append((data.spec.name, values))
    return sorted(rows, key=lambda row: float(row[1].mean()))


def exp7_claims(c: dict[str, ConditionData], check: Checker) -> list[ClaimResult]:
    """Experiment 7: which method is best at each budget, and Preference Advice beside them."""
    from preference_advice_ros.experiments.specs import experiment7_budgets

    out = []
    span = check.stage('transient')
    for setup, what in (('single', "experiment 3's set-up"), ('team', "experiment 1's")):
        pa, na = c.get(f'{setup}_preference_advice'), c.get(f'{setup}_no_advice')
        for k, budget in enumerate(experiment7_budgets()):
            ranked = exp7_best(c, setup, budget, span)
            if len(ranked) < 2:
                continue
            best, second = c[ranked[0][0]], c[ranked[1][0]]
            out.append(check.differ(
                f'7.{setup}.{k + 1}', 'fig_exp7_budget', f'{what}, budget {budget}: '
                f'{best.spec.label.split(",")[0]} is the best baseline (fewer transient '
                f'iterations than the next, {second.spec.label.split(",")[0]})', best, second,
                'iterations', 'transient', 'less'))
            if pa is not None:
                out.append(check.differ(
                    f'7.{setup}.{k + 1}.pa', 'fig_exp7_budget', f'{what}: Preference Advice '
                    f'needs fewer transient iterations than the best baseline at budget '
                    f'{budget}', pa, best, 'iterations', 'transient', 'less'))
        if pa is not None and na is not None:
            out.append(check.differ(f'7.{setup}.none', 'fig_exp7_budget', f'{what}: '
                                    'Preference Advice needs fewer transient iterations than '
                                    'no advice', pa, na, 'iterations', 'transient', 'less'))
    return out


CLAIMS = {1: exp1_claims, 2: exp2_claims, 3: exp3_claims, 4: exp4_claims, 5: exp5_claims,
          6: exp6_claims, 7: exp7_claims}


def check_experiment(number: int, conditions: dict[str, ConditionData],
                     settings: StatsSettings,
                     verdicts: VerdictSettings | None = None) -> list[ClaimResult]:
    """All of the paper's claims about experiment `number`."""
    return CLAIMS[number](conditions, Checker(settings, verdicts))
