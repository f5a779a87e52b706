"""Curves and tests over trials: moving average, std, confidence bands, significance.

Conventions: a metric of one condition is a `[trials, runs]` array. The paper averages over
trials and then applies a 10-run moving average (section 5); since the moving average is
linear, smoothing each trial first and then averaging gives the same mean curve, and lets the
confidence band be computed from the smoothed trials.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import stats as sps

ALTERNATIVES = ('less', 'greater', 'two-sided')


def moving_average(values: np.ndarray, window: int, mode: str = 'trailing') -> np.ndarray:
    """The moving average over the last axis, with partial windows at the edges.

    Args:
        values: `[..., runs]`; NaN is not allowed.
        window: Runs per window (paper: 10), >= 1.
        mode: 'trailing' (runs r-window+1..r) or 'centered' (runs r-(window-1)//2 ..
            r+window//2).

    Returns:
        An array of the same shape; entry r is the mean of the window's runs that exist.

    Raises:
        ValueError: On a bad window or mode.
    """
    if window < 1:
        raise ValueError(f'moving average window must be >= 1, got {window}')
    if mode not in ('trailing', 'centered'):
        raise ValueError(f"moving average mode must be 'trailing' or 'centered', got {mode!r}")
    x = np.asarray(values, dtype=float)
    n = x.shape[-1]
    if n == 0:
        return x.copy()
    zero = np.zeros(x.shape[:-1] + (1,))
    cumsum = np.concatenate([zero, np.cumsum(x, axis=-1)], axis=-1)
    index = np.arange(n)
    if mode == 'trailing':
        lo, hi = np.maximum(index - window + 1, 0), index + 1
    else:
        lo = np.maximum(index - (window - 1) // 2, 0)
        hi = np.minimum(index + window // 2 + 1, n)
    return (cumsum[..., hi] - cumsum[..., lo]) / (hi - lo)


def mean_over_trials(values: np.ndarray) -> np.ndarray:
    """Mean across trials (axis 0) at each run."""
    return np.asarray(values, dtype=float).mean(axis=0)


def std_over_trials(values: np.ndarray) -> np.ndarray:
    """Sample standard deviation (ddof 1) across trials at each run; 0 with one trial."""
    x = np.asarray(values, dtype=float)
    if x.shape[0] < 2:
        return np.zeros(x.shape[1:])
    return x.std(axis=0, ddof=1)


def confidence_band(values: np.ndarray, level: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
    """The t-based confidence interval of the mean across trials at each run.

    Returns:
        (low, high); both equal the mean when there is a single trial.
    """
    x = np.asarray(values, dtype=float)
    mean = x.mean(axis=0)
    n = x.shape[0]
    if n < 2:
        return mean.copy(), mean.copy()
    half = sps.t.ppf(0.5 + level / 2, n - 1) * x.std(axis=0, ddof=1) / math.sqrt(n)
    return mean - half, mean + half


def window(runs: int, size: int, stage: str) -> slice:
    """The runs of a stage as a slice.

    'transient' = the first `size` runs, 'final' = the last `size`; both at most half the
    runs so that the two never overlap.
    """
    size = max(1, min(size, runs // 2 if runs >= 2 else runs))
    if stage == 'transient':
        return slice(0, size)
    if stage == 'final':
        return slice(runs - size, runs)
    raise ValueError(f"stage must be 'transient' or 'final', got {stage!r}")


def describe_window(span: slice) -> str:
    """'runs 1-50' for slice(0, 50)."""
    return f'runs {span.start + 1}-{span.stop}'


def window_means(values: np.ndarray, span: slice) -> np.ndarray:
    """Each trial's mean over the runs of `span`: `[trials]`.

    Raises:
        ValueError: If `span` holds none of the runs.
    """
    x = np.asarray(values, dtype=float)[:, span]
    if x.shape[1] == 0:
        raise ValueError(f'{describe_window(span)} holds no runs (the trials have '
                         f'{np.asarray(values).shape[1]})')
    return x.mean(axis=1)


@dataclass(frozen=True, slots=True)
class Comparison:
    """The outcome of one statistical test between two samples.

    Attributes:
        test: The test's name.
        alternative: 'less' (a < b), 'greater' (a > b) or 'two-sided'.
        statistic: The test statistic.
        p_value: Its p-value (NaN when the test cannot be computed).
        mean_a: Mean of sample a.
        mean_b: Mean of sample b.
        n_a: Size of sample a.
        n_b: Size of sample b.
        min_p: The smallest p-value the test can reach with these sizes (for a one-sided
            rank test with 2 trials per sample it is 1/6: significance is impossible).
    """

    test: str
    alternative: str
    statistic: float
    p_value: float
    mean_a: float
    mean_b: float
    n_a: int
    n_b: int
    min_p: float

    def significant(self, alpha: float) -> bool:
        """Whether p < alpha."""
        return bool(self.p_value < alpha)

    @property
    def relative_change(self) -> float:
        """(mean_a - mean_b) / |mean_b| (NaN when mean_b is 0)."""
        return (self.mean_a - self.mean_b) / abs(self.mean_b) if self.mean_b else math.nan


def _check(a: np.ndarray, b: np.ndarray, alternative: str) -> tuple[np.ndarray, np.ndarray]:
    if alternative not in ALTERNATIVES:
        raise ValueError(f'alternative must be one of {ALTERNATIVES}, got {alternative!r}')
    a, b = np.asarray(a, dtype=float).ravel(), np.asarray(b, dtype=float).ravel()
    if a.size == 0 or b.size == 0:
        raise ValueError('a statistical test needs at least one value in each sample')
    if not (np.isfinite(a).all() and np.isfinite(b).all()):
        raise ValueError('a statistical test got a NaN or infinite value')
    return a, b


def mann_whitney(a: np.ndarray, b: np.ndarray, alternative: str = 'less') -> Comparison:
    """Mann-Whitney U test of two independent samples (e.g. two conditions' trials)."""
    a, b = _check(a, b, alternative)
    if np.unique(np.concatenate([a, b])).size == 1:  # every value equal: no evidence
        return Comparison('Mann-Whitney U', alternative, math.nan, 1.0, float(a.mean()),
                          float(b.mean()), a.size, b.size, _min_p_mwu(a.size, b.size,
                                                                      alternative))
    # Exact p-values whenever there are no ties (cheap for trial counts like 15); scipy's
    # 'auto' would switch to the normal approximation above 8 values per sample.
    ties = np.unique(np.concatenate([a, b])).size < a.size + b.size
    method = 'asymptotic' if ties or max(a.size, b.size) > 50 else 'exact'
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', RuntimeWarning)
        result = sps.mannwhitneyu(a, b, alternative=alternative, method=method)
    return Comparison('Mann-Whitney U', alternative, float(result.statistic),
                      float(result.pvalue), float(a.mean()), float(b.mean()), a.size, b.size,
                      _min_p_mwu(a.size, b.size, alternative))


def _min_p_mwu(n_a: int, n_b: int, alternative: str) -> float:
    p = 1.0 / math.comb(n_a + n_b, n_a)
    return min(1.0, 2 * p) if alternative == 'two-sided' else p


def welch(a: np.ndarray, b: np.ndarray, alternative: str = 'less') -> Comparison:
    """Welch's unequal-variance t test of two independent samples."""
    a, b = _check(a, b, alternative)
    if a.size < 2 or b.size < 2 or (a.std() == 0 and b.std() == 0):
        p = math.nan if a.mean() != b.mean() else 1.0
        return Comparison('Welch t', alternative, math.nan, p, float(a.mean()),
                          float(b.mean()), a.size, b.size, 0.0)
    with warnings.catch_warnings():  # nearly identical samples: scipy warns, p is still valid
        warnings.simplefilter('ignore', RuntimeWarning)
        result = sps.ttest_ind(a, b, equal_var=False, alternative=alternative)
    return Comparison('Welch t', alternative, float(result.statistic), float(result.pvalue),
                      float(a.mean()), float(b.mean()), a.size, b.size, 0.0)


def wilcoxon_paired(a: np.ndarray, b: np.ndarray, alternative: str = 'less') -> Comparison:
    """Wilcoxon signed-rank test of paired samples.

    For example two advisers' relevance in the same trials, or two conditions' std at the
    same runs.
    """
    a, b = _check(a, b, alternative)
    if a.size != b.size:
        raise ValueError(f'paired test: samples of {a.size} and {b.size} values')
    diff = a - b
    nonzero = int(np.count_nonzero(diff))
    min_p = (0.5 ** nonzero) * (2 if alternative == 'two-sided' else 1) if nonzero else 1.0
    if nonzero == 0:
        return Comparison('Wilcoxon signed-rank', alternative, math.nan, 1.0, float(a.mean()),
                          float(b.mean()), a.size, b.size, 1.0)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', (RuntimeWarning, UserWarning))
        result = sps.wilcoxon(a, b, alternative=alternative, zero_method='wilcox')
    return Comparison('Wilcoxon signed-rank', alternative, float(result.statistic),
                      float(result.pvalue), float(a.mean()), float(b.mean()), a.size, b.size,
                      min(1.0, min_p))


# --- effects, intervals, equivalence, power, multiplicity -----------------------------------

#: Asymptotic relative efficiency of the Mann-Whitney / Wilcoxon tests to the t test under
#: normal data (3 / pi): a rank test on n trials has about the power of a t test on 0.955 n.
RANK_ARE = 3.0 / math.pi


def rng_for(seed: int, *words: object) -> np.random.Generator:
    """A generator seeded by `seed` and words (the same words give the same draws)."""
    import zlib

    salt = zlib.crc32('\x1f'.join(map(str, words)).encode('utf-8'))
    return np.random.default_rng([int(seed), salt])


def _percentile_interval(draws: np.ndarray, confidence: float) -> tuple[float, float]:
    draws = draws[np.isfinite(draws)]
    if draws.size == 0:
        return math.nan, math.nan
    tail = (1.0 - confidence) / 2 * 100
    low, high = np.percentile(draws, [tail, 100 - tail])
    return float(low), float(high)


def relative_change(a: np.ndarray, b: np.ndarray) -> float:
    """(mean(a) - mean(b)) / |mean(b)|; NaN when mean(b) is 0."""
    ma, mb = float(np.mean(a)), float(np.mean(b))
    return (ma - mb) / abs(mb) if mb else math.nan


def bootstrap_relative_change(a: np.ndarray, b: np.ndarray, *, paired: bool, draws: int,
                              rng: np.random.Generator,
                              confidence: float = 0.95) -> tuple[float, float]:
    """Percentile interval of (mean(a) - mean(b)) / |mean(b)|, resampling trials.

    Independent samples are resampled each within itself (stratified by condition); paired
    samples by resampling the trials' indices once for both.
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    if paired:
        idx = rng.integers(0, a.size, (draws, a.size))
        ma, mb = a[idx].mean(axis=1), b[idx].mean(axis=1)
    else:
        ma = a[rng.integers(0, a.size, (draws, a.size))].mean(axis=1)
        mb = b[rng.integers(0, b.size, (draws, b.size))].mean(axis=1)
    with np.errstate(divide='ignore', invalid='ignore'):
        change = (ma - mb) / np.abs(mb)
    return _percentile_interval(change, confidence)


def bootstrap_std_change(a: np.ndarray, b: np.ndarray, *, draws: int, rng: np.random.Generator,
                         confidence: float = 0.95) -> tuple[float, float, float]:
    """The change of the std across trials, trials resampled: (estimate, low, high).

    The statistic is mean over runs of the std across trials (ddof 1) of `a` `[trials, runs]`
    over the same of `b`, minus 1. Whole trials are resampled, each condition within itself:
    the replicate is the trial, never the run.
    """
    a, b = np.asarray(a, float), np.asarray(b, float)

    def spread(x: np.ndarray, idx: np.ndarray) -> np.ndarray:
        out = np.empty(idx.shape[0])
        for k in range(0, idx.shape[0], 500):  # bounded memory: 500 resamples at a time
            out[k:k + 500] = x[idx[k:k + 500]].std(axis=1, ddof=1).mean(axis=1)
        return out

    sa = spread(a, rng.integers(0, a.shape[0], (draws, a.shape[0])))
    sb = spread(b, rng.integers(0, b.shape[0], (draws, b.shape[0])))
    # No spread at all in b (every run capped, say) leaves the ratio undefined: NaN, quietly.
    with np.errstate(divide='ignore', invalid='ignore'):
        estimate = float(a.std(axis=0, ddof=1).mean() / b.std(axis=0, ddof=1).mean() - 1.0)
        low, high = _percentile_interval(sa / sb - 1.0, confidence)
    return estimate, low, high


def trial_dispersion(values: np.ndarray) -> np.ndarray:
    """Each trial's mean absolute deviation from the per-run median across trials: `[trials]`.

    The Brown-Forsythe form of a dispersion per replicate: comparing these between two
    conditions tests their spread across trials with the trial as the unit.
    """
    x = np.asarray(values, float)
    return np.abs(x - np.median(x, axis=0)).mean(axis=1)


def _welch_parts(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
    se = math.sqrt(va + vb)
    if va + vb == 0:
        return se, math.inf
    df = (va + vb) ** 2 / (va ** 2 / (a.size - 1) + vb ** 2 / (b.size - 1))
    return se, df


def shifted_welch(a: np.ndarray, b: np.ndarray, shift: float, alternative: str) -> float:
    """The p-value of Welch's t test of mean(a) - mean(b) against `shift` ('greater' or 'less')."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    se, df = _welch_parts(a, b)
    diff = a.mean() - b.mean() - shift
    if se == 0:
        return 0.0 if (diff > 0 if alternative == 'greater' else diff < 0) else 1.0
    t = diff / se
    return float(sps.t.sf(t, df) if alternative == 'greater' else sps.t.cdf(t, df))


def tost(a: np.ndarray, b: np.ndarray, margin: float, paired: bool = False) -> float:
    """Two one-sided tests of |mean(a) - mean(b)| < margin: the larger of their p-values.

    Welch's t for independent samples, the one-sample t of the differences when paired.
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    if paired:
        d = a - b
        if d.size < 2:
            return 1.0
        se = d.std(ddof=1) / math.sqrt(d.size)
        if se == 0:
            return 0.0 if abs(d.mean()) < margin else 1.0
        lower = sps.t.sf((d.mean() + margin) / se, d.size - 1)
        upper = sps.t.cdf((d.mean() - margin) / se, d.size - 1)
        return float(max(lower, upper))
    if a.size < 2 or b.size < 2:
        return 1.0
    return max(shifted_welch(a, b, -margin, 'greater'), shifted_welch(a, b, margin, 'less'))


def power_shift(shift: float, sd: float, n_a: int, n_b: int | None = None, *,
                alpha: float = 0.05, are: float = 1.0) -> float:
    """Power of a one-sided t test to find a true `shift` (> 0) with standard deviation `sd`.

    Two independent samples of `n_a` and `n_b`, or one sample (paired differences) when
    `n_b` is None. `are` scales the sample sizes (RANK_ARE for the rank tests).
    """
    if not (sd > 0 and np.isfinite(sd)):
        return 1.0 if shift > 0 else math.nan
    if n_b is None:
        n_eff, df = n_a * are, n_a - 1
    else:
        n_eff, df = are * n_a * n_b / (n_a + n_b), n_a + n_b - 2
    if df < 1:
        return math.nan
    ncp = shift / sd * math.sqrt(n_eff)
    return float(sps.nct.sf(sps.t.ppf(1 - alpha, df), df, ncp))


def power_tost(margin: float, sd: float, n_a: int, n_b: int | None = None, *,
               alpha: float = 0.05) -> float:
    """Power of the two one-sided t tests at +-`margin` when the true difference is 0."""
    if not (sd > 0 and np.isfinite(sd)):
        return 1.0
    if n_b is None:
        se, df = sd / math.sqrt(n_a), n_a - 1
    else:
        se, df = sd * math.sqrt(1 / n_a + 1 / n_b), n_a + n_b - 2
    if df < 1:
        return math.nan
    reach = margin / se - sps.t.ppf(1 - alpha, df)
    return float(max(0.0, 2 * sps.t.cdf(reach, df) - 1)) if reach > 0 else 0.0


def power_noninferiority(margin: float, sd: float, n_a: int, n_b: int, *,
                         alpha: float = 0.05) -> float:
    """Power of a one-sided t test against a shift of `margin` when the true shift is 0."""
    return power_shift(margin, sd, n_a, n_b, alpha=alpha)


def trials_for_power(power: Callable[[int], float], target: float = 0.8,
                     most: int = 2000) -> int | None:
    """The fewest trials per arm n >= 2 with power(n) >= target; None if above `most`."""
    lo = 2
    if power(most) < target:
        return None
    hi = most
    while lo < hi:  # power grows with n
        mid = (lo + hi) // 2
        if power(mid) >= target:
            hi = mid
        else:
            lo = mid + 1
    return lo


def holm(p_values: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values (NaN stays NaN and is not counted)."""
    p = np.asarray(p_values, float)
    finite = np.flatnonzero(np.isfinite(p))
    out = np.full(p.shape, math.nan)
    m = finite.size
    order = finite[np.argsort(p[finite], kind='stable')]
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[i]))
        out[i] = running
    return out.tolist()


# --- aggregates over trials (Agarwal et al. 2021) -------------------------------------------


def iqm(values: np.ndarray) -> float | np.ndarray:
    """Interquartile mean over the last axis: the mean of the middle 50 % (scipy's trim_mean)."""
    out = sps.trim_mean(np.asarray(values, float), 0.25, axis=-1)
    return float(out) if np.ndim(out) == 0 else out


def probability_of_improvement(a: np.ndarray, b: np.ndarray,
                               lower_is_better: bool = True) -> float | np.ndarray:
    """P(a trial of a beats a trial of b), ties counted half: U / (n_a n_b), over the last axis."""
    a, b = np.asarray(a, float)[..., :, None], np.asarray(b, float)[..., None, :]
    better = (a < b) if lower_is_better else (a > b)
    out = better.mean(axis=(-2, -1)) + 0.5 * (a == b).mean(axis=(-2, -1))
    return float(out) if np.ndim(out) == 0 else out


def stratified_bootstrap(statistic: Callable[..., Any], samples: Sequence[np.ndarray], *,
                         draws: int, rng: np.random.Generator,
                         confidence: float = 0.95) -> tuple[float, float, float]:
    """`statistic(*samples)` with a percentile interval, each sample resampled within itself.

    Args:
        statistic: Reduces the last axis of each sample (it gets `[draws, n]` arrays when
            resampled, `[n]` for the estimate).
        samples: One array of per-trial values per condition (the strata).
        draws: Bootstrap resamples.
        rng: The generator (seeded by the caller, for determinism).
        confidence: The interval's level.

    Returns:
        (estimate, low, high).
    """
    samples = [np.asarray(s, float) for s in samples]
    estimate = float(statistic(*samples))
    resampled = [s[rng.integers(0, s.size, (draws, s.size))] for s in samples]
    low, high = _percentile_interval(np.asarray(statistic(*resampled), float), confidence)
    return estimate, low, high


def capped_share(iterations: np.ndarray, cap: int) -> float:
    """The share of runs (all trials) that hit the iteration cap."""
    x = np.asarray(iterations, float)
    return float((x >= cap).mean()) if x.size else math.nan
