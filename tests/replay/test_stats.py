"""replay.report.stats against hand-computed values on small fixed inputs, and against scipy and
statsmodels (test dependencies) on more."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from replay.report import stats as S


# -- bootstrap ---------------------------------------------------------------------------
def test_bootstrap_degenerate_inputs() -> None:
    assert S.bootstrap_median_ci([4.0]) == (4.0, 4.0, 4.0)
    assert S.bootstrap_median_ci([2.5, 2.5, 2.5]) == (2.5, 2.5, 2.5)
    assert all(math.isnan(v) for v in S.bootstrap_median_ci([]))
    assert all(math.isnan(v) for v in S.bootstrap_median_ci([math.nan, math.inf]))
    assert S.bootstrap_median_ci([1.0, math.nan, 3.0]).estimate == 2.0


def _exact_bootstrap_cdf(n: int, k: int) -> float:
    """P(median of a resample of n distinct values <= the k-th smallest), n odd: at least
    (n + 1) / 2 of the n draws fall on the k smallest, each with probability k / n."""
    p = k / n
    return sum(math.comb(n, j) * p**j * (1 - p) ** (n - j) for j in range((n + 1) // 2, n + 1))


@pytest.mark.parametrize("n", [5, 11, 17])
def test_bootstrap_matches_the_exact_bootstrap_quantiles(n: int) -> None:
    """For odd n the bootstrap distribution of the median is known in closed form (order
    statistics); the percentile interval's ends are its 2.5 % and 97.5 % quantiles."""
    values = np.arange(1, n + 1, dtype=float) ** 1.5  # distinct, unevenly spaced
    cdf = [_exact_bootstrap_cdf(n, k) for k in range(1, n + 1)]
    lo_k = next(k for k, c in enumerate(cdf, 1) if c >= 0.025)
    hi_k = next(k for k, c in enumerate(cdf, 1) if c >= 0.975)
    # the Monte Carlo error of 10 000 resamples (~0.0016 at 2.5 %) is far from the edges
    for c in (cdf[lo_k - 1], cdf[lo_k - 2] if lo_k > 1 else 0.0):
        assert abs(c - 0.025) > 0.006
    for c in (cdf[hi_k - 1], cdf[hi_k - 2]):
        assert abs(c - 0.975) > 0.006
    got = S.bootstrap_median_ci(values)
    assert got == (values[n // 2], values[lo_k - 1], values[hi_k - 1])
    if n == 5:  # by hand: P(<= x1) = 0.05792 >= 0.025, P(<= x4) = 0.94208 < 0.975
        assert (lo_k, hi_k) == (1, 5)


def test_bootstrap_is_seeded_and_stratified() -> None:
    rng = np.random.default_rng(7)
    x = rng.normal(10, 3, size=9)
    assert S.bootstrap_median_ci(x) == S.bootstrap_median_ci(x.copy())
    assert {S.bootstrap_median_ci(x).low, S.bootstrap_median_ci(x).high} <= set(x)  # odd n
    # two strata of five constants each: every stratified resample has five 1s and five 3s
    values = [1.0] * 5 + [3.0] * 5
    strata = ["a"] * 5 + ["b"] * 5
    assert S.bootstrap_median_ci(values, strata=strata) == (2.0, 2.0, 2.0)
    pooled = S.bootstrap_median_ci(values)
    assert pooled.estimate == 2.0 and (pooled.low, pooled.high) == (1.0, 3.0)


# -- Wilson ------------------------------------------------------------------------------
def test_wilson_by_hand() -> None:
    z2 = 1.959963984540054**2
    est, lo, hi = S.wilson_interval(0, 10)
    assert (est, lo) == (0.0, 0.0) and hi == pytest.approx(z2 / (10 + z2))  # 0.27753
    est, lo, hi = S.wilson_interval(5, 10)
    assert est == 0.5 and lo == pytest.approx(0.236593, abs=1e-6)
    assert hi == pytest.approx(0.763407, abs=1e-6)
    assert S.wilson_interval(3, 3)[1:] == (pytest.approx(0.438503, abs=1e-6), 1.0)
    assert all(math.isnan(v) for v in S.wilson_interval(0, 0))
    with pytest.raises(ValueError):
        S.wilson_interval(4, 3)


def test_wilson_matches_statsmodels() -> None:
    from statsmodels.stats import proportion

    for n in (1, 2, 5, 12, 40):
        for k in range(n + 1):
            lo, hi = proportion.proportion_confint(k, n, alpha=0.05, method="wilson")
            got = S.wilson_interval(k, n)
            assert got.low == pytest.approx(lo, abs=1e-12)
            assert got.high == pytest.approx(hi, abs=1e-12)


# -- paired tests ------------------------------------------------------------------------
def test_wilcoxon_by_hand() -> None:
    zeros = [0.0] * 6
    assert S.wilcoxon_signed_rank([1, 2, 3, 4, 5, 6], zeros) == (21.0, 2 / 64, 6)
    assert S.wilcoxon_signed_rank([1, 2, 3, 4, 5], zeros[:5]).p_value == 2 / 32
    # d = 1, -2, 3, 4: W+ = 8; of the 16 sign patterns 3 give W+ >= 8: p = 2 * 3/16
    assert S.wilcoxon_signed_rank([1, -2, 3, 4], [0, 0, 0, 0]) == (8.0, 0.375, 4)
    # zero differences and NaN pairs are dropped; nothing left: p = 1
    assert S.wilcoxon_signed_rank([1, 1, math.nan], [1, 1, 2]) == (0.0, 1.0, 0)
    assert S.wilcoxon_signed_rank([5, 3, 1, 9], [5, 2, 0, 8]).n == 3


def _brute_force_wilcoxon(d: list[float]) -> float:
    """Every sign pattern of the absolute differences (midranks), counted."""
    d = [x for x in d if x != 0]
    a = np.abs(d)
    ranks = np.array([np.mean([1 + j for j, v in enumerate(sorted(a)) if v == x]) for x in a])
    w = ranks[np.asarray(d) > 0].sum()
    sums = [
        ranks[list(s)].sum()
        for s in itertools.product([False, True], repeat=len(d))
        for s in [np.array(s)]
    ]
    sums_a = np.array(sums)
    tail = min((sums_a <= w + 1e-9).mean(), (sums_a >= w - 1e-9).mean())
    return min(1.0, 2 * tail)


def test_wilcoxon_with_ties_against_brute_force() -> None:
    for d in (
        [1, 1, -1, 2, 2, 2, -3, 4],
        [0.5, -0.5, 0.5, 0.5, 1.5, 1.5, -1.5],
        [2, 2, 2, 2, 2, -2, 3, 3, 0, 0, 1],
    ):
        got = S.wilcoxon_signed_rank(d, [0] * len(d))
        assert got.p_value == pytest.approx(_brute_force_wilcoxon(d), abs=1e-12)


def test_wilcoxon_matches_scipy_exact() -> None:
    from scipy import stats as scipy_stats

    rng = np.random.default_rng(3)
    for n in (5, 8, 13, 20):
        a, b = rng.normal(0.4, 1, n), rng.normal(0, 1, n)
        ref = scipy_stats.wilcoxon(a, b, method="exact", alternative="two-sided")
        got = S.wilcoxon_signed_rank(a, b)
        assert got.p_value == pytest.approx(ref.pvalue, rel=1e-9)
        w_minus = n * (n + 1) / 2 - got.statistic
        assert min(got.statistic, w_minus) == ref.statistic


def test_sign_and_mcnemar() -> None:
    from scipy import stats as scipy_stats

    assert S.sign_test([1, 2, 3, 4, 5, 6], [0] * 6) == (0.0, 2 / 64, 6)
    a = [3, 1, 4, 1, 5, 9, 2, 6, 5, 3]
    b = [2, 7, 1, 8, 2, 8, 1, 8, 2, 8]
    got = S.sign_test(a, b)  # 6 up, 4 down: 2 * (1 + 10 + 45 + 120 + 210) / 1024
    assert got == (4.0, 0.75390625, 10)
    assert S.sign_test(a[:7], [0] * 7).p_value == scipy_stats.binomtest(7, 7).pvalue
    # McNemar: only the discordant pairs count; 6 against 0 -> 2 / 2**6
    fa = [True] * 6 + [True, False, False]
    fb = [False] * 6 + [True, False, False]
    assert S.mcnemar_exact(fa, fb) == (0.0, 0.03125, 6)
    assert S.mcnemar_exact(fa, fa) == (0.0, 1.0, 0)
    from statsmodels.stats import contingency_tables as contingency

    rng = np.random.default_rng(5)
    x, y = rng.random(30) < 0.5, rng.random(30) < 0.3
    table = [[int((x & y).sum()), int((x & ~y).sum())], [int((~x & y).sum()), int((~x & ~y).sum())]]
    ref = contingency.mcnemar(table, exact=True)
    assert S.mcnemar_exact(x, y).p_value == pytest.approx(ref.pvalue, rel=1e-12)
    with pytest.raises(ValueError, match="differ in length"):
        S.mcnemar_exact([True], [True, False])


# -- Holm --------------------------------------------------------------------------------
def test_holm_by_hand_and_against_statsmodels() -> None:
    assert S.holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    got = S.holm([0.5, math.nan, 0.01])
    assert got[0] == 0.5 and math.isnan(got[1]) and got[2] == 0.02
    assert S.holm([0.6, 0.9]) == [1.0, 1.0]
    from statsmodels.stats import multitest

    p = np.random.default_rng(11).random(12) ** 3
    ref = multitest.multipletests(p, method="holm")[1]
    assert S.holm(p.tolist()) == pytest.approx(ref.tolist(), abs=1e-15)


def test_min_pairs() -> None:
    assert S.min_pairs_for(0.05) == 6  # 2/64 = 0.031 < 0.05 <= 2/32
    assert S.min_pairs_for(0.05, comparisons=28) == 11  # 0.05/28 = 0.0018; 2/2048 < it
    assert S.min_pairs_for(0.05, comparisons=3) == 7
