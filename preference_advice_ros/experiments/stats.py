"""Curves and tests over trials: moving average, std, confidence bands, significance.

Conventions: a metric of one condition is a `[trials, runs]` array. The paper averages over
trials and then applies a 10-run moving average (section 5); since the moving average is
linear, smoothing each trial first and then averaging gives the same mean curve, and lets the
confidence band be computed from the smoothed trials.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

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
