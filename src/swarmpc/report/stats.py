"""Statistics for evidence over seeds: bootstrap intervals of the median and the exact paired
Wilcoxon signed-rank test (docs/sweeps.md).

Only NumPy is used (SciPy is not a dependency); the tests check both against SciPy's values
where it is installed and against hand-computed distributions where it is not.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["MedianInterval", "WilcoxonResult", "bootstrap_median", "finite", "wilcoxon_exact"]


def finite(values: Sequence[float | None]) -> np.ndarray:
    """``values`` without ``None`` and NaN, as a float array ``(n,)`` (infinities are kept)."""
    array = np.array([np.nan if v is None else float(v) for v in values], dtype=float)
    return array[~np.isnan(array)]


@dataclass(frozen=True)
class MedianInterval:
    """A median and its percentile-bootstrap confidence interval.

    ``n`` counts the values used (``None`` and NaN are left out); with ``n == 0`` every field
    is NaN, with ``n == 1`` the interval is the single value.
    """

    median: float
    low: float
    high: float
    n: int
    level: float


def bootstrap_median(
    values: Sequence[float | None],
    rng: np.random.Generator,
    level: float = 0.95,
    resamples: int = 2000,
) -> MedianInterval:
    """Median of ``values`` with a percentile bootstrap interval at ``level``.

    Parameters
    ----------
    values
        Samples ``(n,)``; ``None`` and NaN are dropped.
    rng
        Source of the resampling draws (the caller keys it, so reports are reproducible).
    level
        Coverage of the interval, in (0, 1).
    resamples
        Number of bootstrap resamples B.
    """
    if not 0.0 < level < 1.0:
        raise ValueError(f"level: got {level!r}, expected a number in (0, 1)")
    x = finite(values)
    n = int(x.size)
    if n == 0:
        nan = float("nan")
        return MedianInterval(nan, nan, nan, 0, level)
    median = float(np.median(x))
    if n == 1:
        return MedianInterval(median, median, median, 1, level)
    draws = x[rng.integers(0, n, size=(resamples, n))]
    medians = np.median(draws, axis=1)
    alpha = (1.0 - level) / 2.0
    # "lower"/"higher" keep the bounds at sampled medians, so infinities (a run that never
    # converged) do not turn an interval into NaN through interpolation.
    low = float(np.quantile(medians, alpha, method="lower"))
    high = float(np.quantile(medians, 1.0 - alpha, method="higher"))
    return MedianInterval(median, low, high, n, level)


@dataclass(frozen=True)
class WilcoxonResult:
    """Result of :func:`wilcoxon_exact`.

    ``statistic`` is W+, the sum of the ranks of the positive differences; ``n`` the number of
    non-zero differences used; ``p_value`` two-sided and exact (1.0 when ``n == 0``).
    """

    statistic: float
    p_value: float
    n: int


def _rank_abs(d: np.ndarray) -> np.ndarray:
    """Ranks 1..n of ``|d|``, ties given their average rank."""
    a = np.abs(d)
    order = np.argsort(a, kind="stable")
    ranks = np.empty(a.size, dtype=float)
    sorted_a = a[order]
    i = 0
    while i < a.size:
        j = i
        while j + 1 < a.size and sorted_a[j + 1] == sorted_a[i]:
            j += 1
        ranks[order[i : j + 1]] = (i + j) / 2.0 + 1.0
        i = j + 1
    return ranks


def wilcoxon_exact(
    x: Sequence[float | None], y: Sequence[float | None] | None = None
) -> WilcoxonResult:
    """Exact two-sided Wilcoxon signed-rank test of the paired differences ``x - y``.

    Zero differences are dropped (Wilcoxon's convention, SciPy's ``zero_method="wilcox"``);
    pairs where either value is missing are dropped; an infinite value (e.g. "never converged"
    as +inf) ranks beyond every finite one, and inf - inf counts as no difference. Ties share
    their average rank and the null distribution is enumerated over those ranks exactly
    (2^n sign patterns counted by dynamic programming over doubled ranks), so the p-value is
    exact also with ties. Cost O(n^3), fine for the tens of seeds of a sweep.

    Parameters
    ----------
    x, y
        Paired samples ``(n,)``; with ``y`` omitted ``x`` holds the differences.
    """
    xs = [np.nan if v is None else float(v) for v in x]
    ys = [0.0] * len(xs) if y is None else [np.nan if v is None else float(v) for v in y]
    if len(xs) != len(ys):
        raise ValueError(f"wilcoxon_exact: {len(xs)} and {len(ys)} values, expected pairs")
    diffs = []
    for a, b in zip(xs, ys, strict=True):
        if math.isnan(a) or math.isnan(b) or a == b:  # a == b also covers inf == inf
            continue
        diffs.append(a - b)
    d = np.array(diffs, dtype=float)
    n = int(d.size)
    if n == 0:
        return WilcoxonResult(0.0, 1.0, 0)
    ranks = _rank_abs(d)
    w_plus = float(ranks[d > 0].sum())
    doubled = np.rint(ranks * 2).astype(int)  # average ranks are multiples of 1/2
    total = int(doubled.sum())
    counts = np.zeros(total + 1, dtype=float)  # counts[s]: sign patterns with 2 W+ = s
    counts[0] = 1.0
    for r in doubled:
        shifted = np.zeros_like(counts)
        shifted[r:] = counts[: total + 1 - r]
        counts = counts + shifted
    probabilities = counts / counts.sum()
    w2 = round(w_plus * 2)
    lower = float(probabilities[: w2 + 1].sum())
    upper = float(probabilities[w2:].sum())
    return WilcoxonResult(w_plus, min(1.0, 2.0 * min(lower, upper)), n)
