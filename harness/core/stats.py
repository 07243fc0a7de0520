"""Intervals and tests shared by the studies, from scipy (no hand-written statistics). scipy.stats
is imported where it is used: at import it would cost every command 0.3-0.4 s."""

from __future__ import annotations

import warnings

import numpy as np


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (scipy's ``binomtest``)."""
    from scipy import stats

    if n <= 0:
        raise ValueError(f"a proportion needs at least one trial, got n = {n}")
    ci = stats.binomtest(int(successes), int(n)).proportion_ci(confidence_level=confidence, method="wilson")
    return (float(ci.low), float(ci.high))


def mean_band(values: np.ndarray, confidence: float = 0.95) -> tuple:
    """Mean over runs (axis 0) and its Student-t confidence band (NaN for fewer than 2 runs:
    one run says nothing about the spread)."""
    from scipy import stats

    values = np.asarray(values, float)
    mean = values.mean(axis=0)
    n = values.shape[0]
    if n < 2:
        nan = np.full_like(mean, np.nan)
        return mean, nan, nan
    half = stats.t.ppf(0.5 + confidence / 2, n - 1) * stats.sem(values, axis=0)
    return mean, mean - half, mean + half


def mann_whitney(a, b) -> tuple[float, float]:
    """Two-sided Mann-Whitney U test: (U, p)."""
    from scipy import stats

    u, p = stats.mannwhitneyu(a, b, alternative="two-sided")
    return float(u), float(p)


def kruskal(groups) -> tuple[float, float]:
    """Kruskal-Wallis H test over two or more groups: (H, p); NaN when every value ties."""
    from scipy import stats

    try:
        with warnings.catch_warnings():  # every value tied: scipy warns and gives NaN
            warnings.simplefilter("ignore", RuntimeWarning)
            h, p = stats.kruskal(*groups)
    except ValueError:  # all values identical
        return float("nan"), float("nan")
    return float(h), float(p)


def friedman(columns) -> tuple[float, float]:
    """Friedman test over three or more paired columns (the same subjects): (chi2, p)."""
    from scipy import stats

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            chi2, p = stats.friedmanchisquare(*columns)
    except ValueError:
        return float("nan"), float("nan")
    return float(chi2), float(p)


def wilcoxon(a, b) -> tuple[float, float]:
    """Two-sided Wilcoxon signed-rank test of paired samples a - b: (W, p); NaN when every
    difference is zero."""
    from scipy import stats

    d = np.asarray(a, float) - np.asarray(b, float)
    if not np.any(d != 0):
        return float("nan"), float("nan")
    w, p = stats.wilcoxon(d)
    return float(w), float(p)
