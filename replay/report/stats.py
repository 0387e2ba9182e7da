"""Statistics of repeated runs: intervals, paired tests, multiple-comparison correction.

Pure functions on small arrays (numpy only; scipy and statsmodels check them in the
tests). Conventions, chosen so that the same inputs give the same bytes everywhere:

- **bootstrap_median_ci**: percentile bootstrap of the median. ``resamples`` (10 000)
  resamples with replacement drawn by ``numpy.random.Generator(PCG64(seed))`` (seed
  ``BOOTSTRAP_SEED`` unless given); the interval ends are the ``alpha/2`` and
  ``1 - alpha/2`` quantiles of the resampled medians by the inverted empirical CDF
  (``numpy.quantile(method="inverted_cdf")``: always a resampled median, no
  interpolation). With ``strata`` the resampling is stratified: each stratum is
  resampled within itself, as many draws as it has values, and the median is taken
  over the pooled resample (for the overall cell: every experiment keeps its share).
- **wilson_interval**: the Wilson score interval of a binomial proportion.
- **wilcoxon_signed_rank**: two-sided, exact for every n: zero differences are dropped
  (Wilcoxon's own method), tied absolute differences get their mean rank, and the null
  distribution of W+ over the 2^n sign patterns is counted exactly on doubled ranks.
- **sign_test** and **mcnemar_exact**: the exact two-sided binomial test at p = 1/2
  (McNemar's on the discordant pairs).
- **holm**: Holm's step-down adjustment (monotone, capped at 1).

With n pairs no paired exact test can give a two-sided p below ``2 / 2**n``
(``min_pairs_for``): 6 pairs for 5 % alone, more under Holm's correction.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from statistics import NormalDist
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

BOOTSTRAP_SEED = 20260101
RESAMPLES = 10_000
CONFIDENCE = 0.95


class Interval(NamedTuple):
    estimate: float
    low: float
    high: float


class TestResult(NamedTuple):
    statistic: float  # W+ (Wilcoxon), or the count in the smaller direction (sign, McNemar)
    p_value: float
    n: int  # pairs that carry information (non-zero differences / discordant pairs)


NAN_INTERVAL = Interval(math.nan, math.nan, math.nan)


def _finite(values: Sequence[float] | np.ndarray) -> np.ndarray:
    a = np.asarray(values, dtype=float).ravel()
    return a[np.isfinite(a)]


def bootstrap_median_ci(
    values: Sequence[float] | np.ndarray,
    *,
    strata: Sequence[object] | None = None,
    confidence: float = CONFIDENCE,
    resamples: int = RESAMPLES,
    seed: int = BOOTSTRAP_SEED,
) -> Interval:
    """The median of ``values`` and its percentile-bootstrap interval (module doc).

    Non-finite values are left out (with their strata); no value left: NaN x 3.
    """
    a = np.asarray(values, dtype=float).ravel()
    keep = np.isfinite(a)
    groups = np.asarray(list(strata), dtype=object)[keep] if strata is not None else None
    a = a[keep]
    if a.size == 0:
        return NAN_INTERVAL
    est = float(np.median(a))
    if a.size == 1 or np.all(a == a[0]):
        return Interval(est, est, est)
    rng = np.random.Generator(np.random.PCG64(seed))
    if groups is None:
        sample = a[rng.integers(0, a.size, size=(resamples, a.size))]
    else:
        parts = []
        for g in sorted(set(groups.tolist()), key=str):  # a fixed order: the same draws
            sub = a[groups == g]
            parts.append(sub[rng.integers(0, sub.size, size=(resamples, sub.size))])
        sample = np.concatenate(parts, axis=1)
    medians = np.median(sample, axis=1)
    alpha = 1.0 - confidence
    low, high = np.quantile(medians, [alpha / 2, 1 - alpha / 2], method="inverted_cdf")
    return Interval(est, float(low), float(high))


def wilson_interval(successes: int, n: int, *, confidence: float = CONFIDENCE) -> Interval:
    """The proportion ``successes / n`` and its Wilson score interval; n = 0: NaN x 3."""
    if n <= 0:
        return NAN_INTERVAL
    if not 0 <= successes <= n:
        msg = f"successes {successes} must be between 0 and n = {n}"
        raise ValueError(msg)
    z = NormalDist().inv_cdf(0.5 + confidence / 2)
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    # the ends are exactly 0 and 1 at k = 0 and k = n (rounding would leave 1e-17)
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == n else min(1.0, centre + half)
    return Interval(p, low, high)


def _binom_two_sided(k: int, n: int) -> float:
    """Exact two-sided binomial p at 1/2 for a count k of n (the smaller tail doubled)."""
    if n == 0:
        return 1.0
    k = min(k, n - k)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2**n
    return min(1.0, 2 * tail)


def sign_test(a: Sequence[float], b: Sequence[float]) -> TestResult:
    """Exact two-sided sign test of paired ``a`` and ``b`` (ties and NaN pairs dropped)."""
    d = _paired_diff(a, b)
    d = d[d != 0]
    pos = int((d > 0).sum())
    return TestResult(float(min(pos, d.size - pos)), _binom_two_sided(pos, d.size), d.size)


def mcnemar_exact(a_fail: ArrayLike, b_fail: ArrayLike) -> TestResult:
    """Exact McNemar test of paired failures: the binomial test on the discordant pairs
    (only ``a`` failed: b01; only ``b`` failed: b10); statistic = the smaller count."""
    x = np.asarray(a_fail, dtype=bool)
    y = np.asarray(b_fail, dtype=bool)
    if x.shape != y.shape:
        msg = f"paired samples differ in length: {x.size} and {y.size}"
        raise ValueError(msg)
    only_a = int((x & ~y).sum())
    only_b = int((~x & y).sum())
    n = only_a + only_b
    return TestResult(float(min(only_a, only_b)), _binom_two_sided(only_a, n), n)


def _paired_diff(a: Sequence[float], b: Sequence[float]) -> np.ndarray:
    x = np.asarray(a, dtype=float).ravel()
    y = np.asarray(b, dtype=float).ravel()
    if x.shape != y.shape:
        msg = f"paired samples differ in length: {x.size} and {y.size}"
        raise ValueError(msg)
    d = x - y
    return d[np.isfinite(d)]


def _midranks(values: np.ndarray) -> np.ndarray:
    """Ranks 1..n of ``values``, ties given their mean rank."""
    order = np.argsort(values, kind="stable")
    ranks = np.empty(values.size, dtype=float)
    sorted_v = values[order]
    i = 0
    while i < values.size:
        j = i
        while j + 1 < values.size and sorted_v[j + 1] == sorted_v[i]:
            j += 1
        ranks[order[i : j + 1]] = (i + j) / 2 + 1
        i = j + 1
    return ranks


def wilcoxon_signed_rank(a: Sequence[float], b: Sequence[float]) -> TestResult:
    """Exact two-sided Wilcoxon signed-rank test of paired ``a`` and ``b`` (module doc).

    NaN pairs and zero differences are dropped; no difference left: p = 1.
    """
    d = _paired_diff(a, b)
    d = d[d != 0]
    n = d.size
    if n == 0:
        return TestResult(0.0, 1.0, 0)
    ranks2 = np.rint(2 * _midranks(np.abs(d))).astype(int)  # doubled: whole numbers
    w2 = int(ranks2[d > 0].sum())
    total = int(ranks2.sum())
    # the null distribution of 2 W+ over the 2**n equally likely sign patterns, as
    # probabilities (halved at each rank: no big integers; exact to float rounding)
    prob = np.zeros(total + 1)
    prob[0] = 1.0
    for r in ranks2.tolist():
        shifted = np.zeros_like(prob)
        shifted[r:] = prob[: total + 1 - r]
        prob = (prob + shifted) / 2
    below = float(prob[: w2 + 1].sum())
    above = float(prob[w2:].sum())
    p = min(1.0, 2 * min(below, above))
    return TestResult(w2 / 2, p, n)


def holm(p_values: Sequence[float]) -> list[float]:
    """Holm-adjusted p-values in the order given (NaN stays NaN and is not counted)."""
    p = np.asarray(p_values, dtype=float)
    out = np.full(p.size, math.nan)
    idx = [i for i in np.argsort(p, kind="stable").tolist() if math.isfinite(p[i])]
    m = len(idx)
    running = 0.0
    for rank, i in enumerate(idx):
        running = max(running, min(1.0, (m - rank) * float(p[i])))
        out[i] = running
    return out.tolist()


def min_pairs_for(alpha: float = 0.05, comparisons: int = 1) -> int:
    """The fewest pairs with which an exact two-sided paired test (sign, Wilcoxon,
    McNemar) can reach ``alpha`` at all, the first of ``comparisons`` under Holm:
    the smallest n with ``2 / 2**n < alpha / comparisons``."""
    bound = alpha / max(1, comparisons)
    n = 1
    while 2.0 / 2**n >= bound:
        n += 1
    return n
