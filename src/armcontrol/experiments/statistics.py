"""Statistics of a comparison over many runs: percentiles, bootstrap intervals, paired verdicts.

A study compares controllers on the *same* plants and noise (a paired design), so each
comparison works on the per-plant pairs (a_i, b_i):

- :func:`paired_comparison` gives P(A beats B) — the fraction of pairs where A's metric is
  lower — with its Wilson score interval (:func:`scipy.stats.binomtest`), and the median of
  the per-pair ratios a_i / b_i with a bootstrap interval (:func:`scipy.stats.bootstrap`).
  The verdict is "A lower" or "B lower" only when the interval of P excludes ½ *and* the
  interval of the median ratio lies beyond a practical margin (default 5 %: below 1/1.05 or
  above 1.05); otherwise it is "no difference". Ties count half. The margin keeps a
  consistent but negligible difference (0.1 % on every plant) from being called a win.
- A member that failed (diverged) has an infinite metric: it loses every pair against a
  member that did not fail and ties with another failure, so a failure is never dropped.

Both libraries are used rather than hand-written resampling because their intervals are the
ones a reviewer knows how to read; the percentile bootstrap is used (not BCa) because BCa's
jackknife is undefined when a sample holds infinite values.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._types import Array
from ..errors import InvalidParameterError

__all__ = [
    "PERCENTILES",
    "Interval",
    "PairedComparison",
    "bootstrap_interval",
    "paired_comparison",
    "proportion_interval",
    "summarize",
]

#: Percentiles reported for every metric.
PERCENTILES = (5.0, 25.0, 50.0, 75.0, 95.0)


@dataclass(frozen=True)
class Interval:
    """A point estimate and its two-sided confidence interval at ``confidence``.

    Attributes
    ----------
    estimate : float
        The point estimate (in the unit of the estimated quantity).
    low, high : float
        The interval's lower and upper end.
    confidence : float
        Its two-sided confidence level (e.g. 0.95).
    """

    estimate: float
    low: float
    high: float
    confidence: float

    def excludes(self, value: float) -> bool:
        """True when ``value`` lies outside [low, high]."""
        return not self.low <= value <= self.high


def _sample(name: str, values: ArrayLike) -> Array:
    x = np.asarray(values, dtype=float).ravel()
    if x.size == 0:
        raise InvalidParameterError(f"{name} must hold at least one value")
    if np.any(np.isnan(x)):
        raise InvalidParameterError(f"{name} holds NaN (a failed run must be +inf, not NaN)")
    return x


def _check_confidence(confidence: float) -> float:
    if not 0.0 < confidence < 1.0:
        raise InvalidParameterError(f"confidence must lie in (0, 1), got {confidence!r}")
    return float(confidence)


def bootstrap_interval(
    values: ArrayLike,
    statistic: str = "median",
    *,
    confidence: float = 0.95,
    n_resamples: int = 2000,
    seed: int = 0,
) -> Interval:
    """Percentile-bootstrap interval of the median or the mean of ``values``.

    Parameters
    ----------
    values : (N,) array
        The sample; +inf is allowed for the median (a failed run), NaN is refused.
    statistic : {"median", "mean"}
        The statistic.
    confidence : float
        Two-sided confidence level.
    n_resamples : int
        Bootstrap resamples.
    seed : int
        Seed of the resampling (same seed, same interval).

    Returns
    -------
    Interval
    """
    from scipy.stats import bootstrap

    x = _sample("values", values)
    conf = _check_confidence(confidence)
    funcs: dict[str, Callable[..., Any]] = {"median": np.median, "mean": np.mean}
    if statistic not in funcs:
        raise InvalidParameterError(f"statistic must be 'median' or 'mean', got {statistic!r}")
    func = funcs[statistic]
    estimate = float(func(x))
    if x.size == 1 or np.all(x == x[0]):
        return Interval(estimate, estimate, estimate, conf)
    with np.errstate(invalid="ignore"):  # scipy's spread check of resamples that hold +inf
        res = bootstrap(
            (x,),
            lambda s, axis: func(s, axis=axis),
            confidence_level=conf,
            n_resamples=n_resamples,
            method="percentile",
            rng=np.random.default_rng(seed),
        )
    ci = res.confidence_interval
    return Interval(estimate, float(ci.low), float(ci.high), conf)


def proportion_interval(successes: float, trials: int, *, confidence: float = 0.95) -> Interval:
    """A proportion with its Wilson score interval (ties may add halves to ``successes``).

    Parameters
    ----------
    successes : float in [0, trials]
        Successes, a whole number or a half (a tie counts half).
    trials : int, >= 1
        Trials.
    confidence : float in (0, 1)
        Two-sided confidence level; with half a success the interval covers those of both
        neighbouring whole counts.

    Returns
    -------
    Interval
        ``successes / trials`` with its interval.
    """
    from scipy.stats import binomtest

    conf = _check_confidence(confidence)
    if trials <= 0:
        raise InvalidParameterError(f"trials must be >= 1, got {trials}")
    if not 0 <= successes <= trials:
        raise InvalidParameterError(f"successes must lie in [0, {trials}], got {successes}")
    # Wilson's interval needs whole successes: with half ties, take the interval that
    # covers both neighbouring integers (conservative).
    lo_k, hi_k = math.floor(successes), math.ceil(successes)
    lo = binomtest(lo_k, trials).proportion_ci(confidence_level=conf, method="wilson").low
    hi = binomtest(hi_k, trials).proportion_ci(confidence_level=conf, method="wilson").high
    return Interval(successes / trials, float(lo), float(hi), conf)


@dataclass(frozen=True)
class PairedComparison:
    """The paired comparison of metric values of A and B over the same N plants.

    Attributes
    ----------
    a, b : str
        Names of the two sides.
    n_pairs : int
        Number of pairs.
    p_a_better : Interval
        P(A's metric < B's), ties counting half, with its Wilson interval.
    median_ratio : Interval
        Median over pairs of a_i / b_i, with its bootstrap interval (inf when A failed and B
        did not; pairs where both failed are left out of the ratio and counted as ties above).
    verdict : str
        ``"A lower"``, ``"B lower"`` or ``"no difference"`` (with A and B's names).
    """

    a: str
    b: str
    n_pairs: int
    p_a_better: Interval
    median_ratio: Interval
    verdict: str

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly dict (infinite numbers as None)."""

        def clean(v: Any) -> Any:
            if isinstance(v, dict):
                return {k: clean(x) for k, x in v.items()}
            if isinstance(v, float) and not math.isfinite(v):
                return None
            return v

        return clean(asdict(self))


def paired_comparison(
    a: ArrayLike,
    b: ArrayLike,
    *,
    names: tuple[str, str] = ("A", "B"),
    confidence: float = 0.95,
    margin: float = 0.05,
    n_resamples: int = 2000,
    seed: int = 0,
) -> PairedComparison:
    """Compare paired samples (lower is better): P(A beats B), the median ratio, a verdict.

    Parameters
    ----------
    a, b : (N,) arrays
        The metric of A and of B on the same N plants; +inf marks a failed run.
    names : (str, str)
        Names used in the verdict.
    confidence : float
        Level of both intervals.
    margin : float
        Smallest relative difference of the median ratio that counts (0.05: 5 %).
    n_resamples : int
        Bootstrap resamples of the median ratio.
    seed : int
        Seed of the bootstrap.

    Returns
    -------
    PairedComparison
        The verdict names a winner only when the interval of P(A beats B) excludes ½ and
        the interval of the median ratio lies beyond ``margin`` on the same side.
    """
    xa, xb = _sample("a", a), _sample("b", b)
    if not 0.0 <= margin < 1.0:
        raise InvalidParameterError(f"margin must lie in [0, 1), got {margin!r}")
    if xa.shape != xb.shape:
        raise InvalidParameterError(f"a and b must pair up, got {xa.size} and {xb.size} values")
    n = xa.size
    wins = float(np.sum(xa < xb) + 0.5 * np.sum(xa == xb))
    p = proportion_interval(wins, n, confidence=confidence)
    both_failed = np.isinf(xa) & np.isinf(xb)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(xb > 0, xa / xb, np.where(xa > 0, np.inf, 1.0))[~both_failed]
    if ratio.size == 0:
        mr = Interval(1.0, 1.0, 1.0, p.confidence)
    else:
        mr = bootstrap_interval(
            ratio, "median", confidence=confidence, n_resamples=n_resamples, seed=seed
        )
    if p.low > 0.5 and mr.high < 1.0 / (1.0 + margin):
        verdict = f"{names[0]} lower"
    elif p.high < 0.5 and mr.low > 1.0 + margin:
        verdict = f"{names[1]} lower"
    else:
        verdict = "no difference"
    return PairedComparison(names[0], names[1], n, p, mr, verdict)


def summarize(
    values: ArrayLike,
    *,
    percentiles: Sequence[float] = PERCENTILES,
    confidence: float = 0.95,
    n_resamples: int = 2000,
    seed: int = 0,
    intervals: bool = True,
) -> dict[str, Any]:
    """Percentiles, mean and median (with bootstrap intervals) and the count of failures.

    Failed runs (+inf) are counted and enter the percentiles and the median as +inf; the mean
    and its interval are over the finished runs only (and say how many).

    Parameters
    ----------
    values : (N,) array
        One metric over N runs.
    percentiles : sequence of float
        Percentiles to report, in [0, 100].
    confidence : float
        Level of the intervals.
    n_resamples : int
        Bootstrap resamples.
    seed : int
        Seed of the bootstrap.
    intervals : bool
        Bootstrap the intervals of the median and the mean (else their bounds are NaN).

    Returns
    -------
    dict
        ``n``, ``failures``, ``p<k>`` for each percentile, ``median`` and ``mean`` as
        (estimate, low, high) dicts.
    """
    x = _sample("values", values)
    finite = x[np.isfinite(x)]
    out: dict[str, Any] = {"n": int(x.size), "failures": int(x.size - finite.size)}
    for q in percentiles:
        value = float(np.percentile(x, q)) if finite.size else math.inf
        out[f"p{q:g}"] = math.inf if math.isnan(value) else value  # interpolated towards +inf
    med = bootstrap_interval(x, "median", confidence=confidence, n_resamples=n_resamples, seed=seed)
    out["median"] = {"estimate": med.estimate, "low": med.low, "high": med.high}
    if finite.size:
        mean = bootstrap_interval(
            finite, "mean", confidence=confidence, n_resamples=n_resamples, seed=seed
        )
        out["mean"] = {"estimate": mean.estimate, "low": mean.low, "high": mean.high}
    else:
        out["mean"] = {"estimate": math.inf, "low": math.inf, "high": math.inf}
    return out
