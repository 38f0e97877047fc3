"""Bootstrap interval of the median and the exact Wilcoxon signed-rank test."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from swarmpc.report.stats import bootstrap_median, wilcoxon_exact


def _brute_force_p(d: list[float]) -> float:
    """Two-sided p by enumerating all 2^n sign patterns of the ranks (ties averaged)."""
    d = [v for v in d if v != 0]
    a = np.abs(np.array(d))
    ranks = np.array([np.mean(np.flatnonzero(np.sort(a) == v)) + 1 for v in a])
    w = ranks[np.array(d) > 0].sum()
    sums = [
        sum(r for r, s in zip(ranks, signs, strict=True) if s)
        for signs in itertools.product([0, 1], repeat=len(d))
    ]
    lower = np.mean([s <= w + 1e-9 for s in sums])
    upper = np.mean([s >= w - 1e-9 for s in sums])
    return min(1.0, 2 * min(lower, upper))


@pytest.mark.parametrize(
    ("d", "p"),
    [
        ([1.0, 2.0, 3.0], 0.25),  # all positive, n = 3: 2 / 8
        ([2.0, 3.0, -1.0], 0.5),  # W+ = 5 of 6: P(W+ >= 5) = 2 / 8
        ([1.0, 2.0, -3.0], 1.0),
        ([1.0] * 6, 0.03125),  # all ranks tied: still 2 / 2^6
        ([0.5, -1.2, 2.2, 3.1, 4.0, 5.5, -0.1, 7.0], 0.0546875),  # W- = 4: 7 / 256 each side
    ],
)
def test_wilcoxon_known_values(d: list[float], p: float) -> None:
    assert wilcoxon_exact(d).p_value == pytest.approx(p)


@pytest.mark.parametrize("seed", range(6))
def test_wilcoxon_matches_brute_force_with_ties_and_zeros(seed: int) -> None:
    rng = np.random.default_rng([seed, 13])
    d = list(rng.integers(-3, 4, size=7).astype(float))
    assert wilcoxon_exact(d).p_value == pytest.approx(_brute_force_p(d))


def test_wilcoxon_matches_scipy_without_ties() -> None:
    scipy_stats = pytest.importorskip("scipy.stats", reason="scipy not installed")
    rng = np.random.default_rng(7)
    for n in (4, 7, 12, 20):
        x, y = rng.normal(size=n), rng.normal(0.5, 1.0, size=n)
        ours = wilcoxon_exact(list(x), list(y))
        ref = scipy_stats.wilcoxon(x, y, method="exact")
        assert ours.p_value == pytest.approx(ref.pvalue, rel=1e-9)
        assert min(ours.statistic, n * (n + 1) / 2 - ours.statistic) == ref.statistic


def test_wilcoxon_paired_drops_missing_and_handles_never() -> None:
    inf = math.inf
    r = wilcoxon_exact([33.0, inf, 30.0, None, inf], [34.5, 40.0, 31.0, 2.0, inf])
    # pairs used: (33, 34.5), (inf, 40), (30, 31); inf - inf and the missing one dropped
    assert r.n == 3
    assert r.statistic == 3.0  # only the "never" pair is positive, with the largest rank
    assert wilcoxon_exact([]).p_value == 1.0


def test_bootstrap_median_is_seeded_and_covers_the_median() -> None:
    x = list(np.random.default_rng(1).normal(10.0, 2.0, size=25))
    a = bootstrap_median(x, np.random.default_rng(5))
    b = bootstrap_median(x, np.random.default_rng(5))
    assert a == b
    assert a.low <= a.median <= a.high
    assert a.median == pytest.approx(float(np.median(x)))
    assert a.n == 25
    # A larger level gives a wider (or equal) interval from the same draws.
    c = bootstrap_median(x, np.random.default_rng(5), level=0.99)
    assert c.low <= a.low and c.high >= a.high


def test_bootstrap_interval_shrinks_with_more_samples() -> None:
    rng = np.random.default_rng(3)
    small = bootstrap_median(list(rng.normal(size=10)), np.random.default_rng(0))
    large = bootstrap_median(list(rng.normal(size=1000)), np.random.default_rng(0))
    assert large.high - large.low < small.high - small.low


def test_bootstrap_edge_cases() -> None:
    rng = np.random.default_rng(0)
    empty = bootstrap_median([None, float("nan")], rng)
    assert empty.n == 0 and math.isnan(empty.median)
    one = bootstrap_median([None, 4.0], rng)
    assert (one.median, one.low, one.high, one.n) == (4.0, 4.0, 4.0, 1)
    never = bootstrap_median([1.0, math.inf, math.inf], rng)
    assert never.median == math.inf and not math.isnan(never.low)
    with pytest.raises(ValueError, match="level"):
        bootstrap_median([1.0], rng, level=1.5)
