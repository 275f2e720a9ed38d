"""Tests of armcontrol.experiments.statistics against closed forms and known distributions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from armcontrol.errors import InvalidParameterError
from armcontrol.experiments.statistics import (
    bootstrap_interval,
    paired_comparison,
    proportion_interval,
    summarize,
)


def _wilson(k: float, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson's score interval written out (Wilson 1927)."""
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return centre - half, centre + half


@pytest.mark.parametrize(("k", "n"), [(0, 10), (3, 10), (50, 100), (999, 1000)])
def test_proportion_interval_is_wilsons(k: int, n: int) -> None:
    iv = proportion_interval(k, n)
    lo, hi = _wilson(k, n)
    assert iv.estimate == k / n
    assert iv.low == pytest.approx(max(lo, 0.0), abs=1e-12)
    assert iv.high == pytest.approx(min(hi, 1.0), abs=1e-12)


def test_half_ties_take_the_covering_interval() -> None:
    iv = proportion_interval(3.5, 10)
    assert iv.low == pytest.approx(_wilson(3, 10)[0]) and iv.high == pytest.approx(
        _wilson(4, 10)[1]
    )


def test_bootstrap_interval_of_the_mean_covers_like_the_t_interval() -> None:
    # normal sample: the percentile bootstrap of the mean is close to mean ± 1.96 s/√N
    x = np.random.default_rng(3).normal(2.0, 0.5, 4000)
    iv = bootstrap_interval(x, "mean", seed=1)
    half = 1.96 * x.std(ddof=1) / math.sqrt(x.size)
    assert iv.estimate == pytest.approx(x.mean())
    assert iv.low == pytest.approx(x.mean() - half, abs=0.15 * half)
    assert iv.high == pytest.approx(x.mean() + half, abs=0.15 * half)
    assert bootstrap_interval(x, "mean", seed=1) == iv  # same seed, same interval


def test_median_interval_allows_failures_but_not_nan() -> None:
    x = np.r_[np.linspace(1.0, 2.0, 99), np.inf]
    iv = bootstrap_interval(x, "median")
    assert iv.estimate == pytest.approx(np.median(x)) and math.isfinite(iv.high)
    with pytest.raises(InvalidParameterError, match="NaN"):
        bootstrap_interval([1.0, math.nan])
    with pytest.raises(InvalidParameterError, match="statistic"):
        bootstrap_interval([1.0, 2.0], "mode")


def test_paired_verdicts() -> None:
    rng = np.random.default_rng(0)
    a = rng.lognormal(0.0, 0.5, 500)
    # B 20 % worse on every plant, with scatter: A lower
    b = a * 1.2 * rng.lognormal(0.0, 0.05, 500)
    c = paired_comparison(a, b, names=("A", "B"))
    assert c.verdict == "A lower" and c.p_a_better.low > 0.5
    assert c.median_ratio.estimate == pytest.approx(np.median(a / b))
    # swapped sides: B lower
    assert paired_comparison(b, a, names=("A", "B")).verdict == "B lower"
    # a consistent but negligible difference (0.1 %) is no difference at a 5 % margin ...
    assert paired_comparison(a, a * 1.001).verdict == "no difference"
    # ... and a win with no margin
    assert paired_comparison(a, a * 1.001, margin=0.0).verdict == "A lower"
    # a coin flip is no difference
    d = a * rng.lognormal(0.0, 0.3, 500)
    assert paired_comparison(a, d).verdict == "no difference"


def test_failures_lose_every_pair_and_are_counted() -> None:
    a = np.ones(20)
    b = np.ones(20) * 2.0
    b[:5] = np.inf
    a[:2] = np.inf  # both failed on plants 0 and 1: ties
    c = paired_comparison(a, b)
    assert c.p_a_better.estimate == pytest.approx((18 + 0.5 * 2) / 20)
    s = summarize(b)
    assert s["failures"] == 5 and s["n"] == 20
    assert s["p95"] == math.inf and s["mean"]["estimate"] == pytest.approx(2.0)


def test_summary_percentiles_are_numpys() -> None:
    x = np.random.default_rng(5).uniform(0, 1, 301)
    s = summarize(x)
    for q in (5, 25, 50, 75, 95):
        assert s[f"p{q}"] == pytest.approx(np.percentile(x, q))
    assert s["median"]["low"] <= np.median(x) <= s["median"]["high"]


def test_bad_arguments_are_named() -> None:
    with pytest.raises(InvalidParameterError, match="pair up"):
        paired_comparison([1.0, 2.0], [1.0])
    with pytest.raises(InvalidParameterError, match="confidence"):
        proportion_interval(1, 2, confidence=1.5)
    with pytest.raises(InvalidParameterError, match="margin"):
        paired_comparison([1.0], [2.0], margin=-1)
