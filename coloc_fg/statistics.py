"""The statistics results are judged with: bootstrap intervals of a mean, the Wilcoxon
signed-rank test of paired differences (``scipy.stats``), and Holm's correction for multiple
comparisons (Holm 1979)."""

from __future__ import annotations

import math

import numpy as np
from scipy.stats import wilcoxon

RESAMPLES = 2000


def bootstrap_interval(values: np.ndarray, rng: np.random.Generator,
                       resamples: int = RESAMPLES) -> tuple[float, float]:
    """95 % percentile bootstrap interval of the mean of ``values`` (NaNs for fewer than
    two)."""
    values = np.asarray(values, dtype=float)
    if len(values) < 2:
        return math.nan, math.nan
    means = values[rng.integers(0, len(values), (resamples, len(values)))].mean(axis=1)
    return float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5))


def wilcoxon_p(diffs: np.ndarray) -> float:
    """Two-sided Wilcoxon signed-rank p-value of paired differences (NaN without pairs, 1 when
    all are zero)."""
    if len(diffs) == 0:
        return math.nan
    if np.all(diffs == 0):
        return 1.0
    return float(wilcoxon(diffs).pvalue)


def holm(p_values: list[float]) -> list[float]:
    """Holm's step-down correction of ``p_values`` (NaNs stay NaN, and do not count)."""
    idx = sorted((i for i, p in enumerate(p_values) if not math.isnan(p)),
                 key=lambda i: p_values[i])
    out = [math.nan] * len(p_values)
    running = 0.0
    for rank, i in enumerate(idx):
        running = max(running, min(1.0, (len(idx) - rank) * p_values[i]))
        out[i] = running
    return out
