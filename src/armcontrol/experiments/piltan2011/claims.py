"""The paper's claims, judged from the measured numbers, with margins.

An ordering claim ("A's error is lower than B's") holds only beyond the noise and beyond a
practical margin m (``[claims] margin``):

- on a **noise-free** scenario there is one run per plant and no spread; A is lower when
  A/B < 1/(1 + m), B is lower when A/B > 1 + m, and otherwise there is no difference;
- on a **noisy** scenario every controller runs over the same N noise seeds, and
  :func:`armcontrol.experiments.statistics.paired_comparison` decides: A is lower when
  P(A beats B)'s Wilson interval lies above ½ and the median paired ratio's bootstrap
  interval below 1/(1 + m) (a difference inside the noise is "no difference", not a win).

A ratio claim ("A/B matches the paper's within a factor f") holds when the ratio — on a noisy
scenario the whole interval of the median paired ratio — lies within [paper/f, paper·f]. A
claim that is true by construction (the rise time of any controller that tracks the ramp is
the ramp's) is labelled so and not counted. A failed run counts as +inf (it loses); an
undefined number (a rise time never reached) leaves the claim undecided.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..._types import Array

__all__ = ["PAPER", "compare", "evaluate_claims", "evaluate_findings", "ordering", "sample"]

#: The paper's reported numbers (Section 4: text, Table 1, Table 2). No units are given.
PAPER: dict[str, Any] = {
    "overshoot": {"clean": {"idc": 1.0, "aidlc": 0.0}, "noise": {"idc": 10.0, "aidlc": 0.0}},
    "rms_error": {
        "clean": {"idc": 1.8e-3, "aidlc": 1e-4},
        "noise": {"idc": 0.012, "aidlc": 1.3e-4},
    },
    "iae": {"idc": 490.1, "fidlc": 411.0, "aidlc": 202.0},
}


def sample(
    main: Mapping[str, Any],
    seeds: Mapping[str, Any],
    scenario: str,
    ctrl: str | None,
    metric: str,
) -> Array:
    """One metric of one controller on one scenario: over the noise seeds of a noisy scenario
    (``seeds``), else the one run (``main``); +inf for a failed run, NaN for an undefined
    number or a missing run.

    Parameters
    ----------
    main : scenario -> controller -> {"completed", "total": {metric: value}}
        The one run of each scenario.
    seeds : scenario -> controller -> {"completed": [...], "total": {metric: [...]}}
        The runs over the noise seeds of each noisy scenario.
    scenario : str
        The scenario.
    ctrl : str or None
        The controller key (None: undefined).
    metric : str
        A total metric.

    Returns
    -------
    (N,) array
    """
    if ctrl is None:
        return np.array([math.nan])
    batch = seeds.get(scenario, {}).get(ctrl)
    if batch is not None:
        values = batch.get("total", {}).get(metric)
        if values is None:
            return np.array([math.nan])
        return np.array(
            [
                (math.nan if v is None else float(v)) if ok else math.inf
                for v, ok in zip(values, batch["completed"], strict=True)
            ]
        )
    run = main.get(scenario, {}).get(ctrl)
    if run is None:
        return np.array([math.nan])
    if not run.get("completed", False):
        return np.array([math.inf])
    v = run.get("total", {}).get(metric)
    return np.array([math.nan if v is None else float(v)])


def _pair_ratio(a: float, b: float) -> float:
    """a/b as the paired comparison takes it: 1 when both are 0 or both failed."""
    if math.isinf(a) and math.isinf(b):
        return 1.0
    if b > 0:
        return a / b
    return math.inf if a > 0 else 1.0


def compare(
    a: Sequence[float] | Array,
    b: Sequence[float] | Array,
    settings: Mapping[str, float],
    names: tuple[str, str] = ("A", "B"),
) -> dict[str, Any]:
    """Whether A's metric is lower than B's beyond the margin (and the noise).

    Parameters
    ----------
    a, b : (N,) arrays
        The metric of A and B on the same runs (N = 1: one noise-free run each; N > 1: the
        same noise seeds); +inf for a failed run.
    settings : mapping
        ``margin`` and ``confidence``.
    names : (str, str)
        Names used in the verdict.

    Returns
    -------
    dict
        ``n``, ``method``, ``ratio`` (A/B, or the median paired ratio) with ``ratio_low`` and
        ``ratio_high`` (its interval; equal to the ratio for one run), ``p_a_lower`` with
        ``p_low``, ``p_high`` (None for one run), and ``verdict``: ``"<A> lower"``,
        ``"<B> lower"``, ``"no difference"`` or ``"undecided"`` (an undefined number).
    """
    from ..statistics import paired_comparison

    xa, xb = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    n = int(xa.size)
    out: dict[str, Any] = {
        "n": n,
        "method": "one run (no spread)" if n == 1 else f"paired over {n} seeds",
        "ratio": math.nan,
        "ratio_low": math.nan,
        "ratio_high": math.nan,
        "p_a_lower": None,
        "p_low": None,
        "p_high": None,
        "verdict": "undecided",
    }
    if xa.shape != xb.shape or np.any(np.isnan(xa)) or np.any(np.isnan(xb)):
        return out
    m = settings["margin"]
    if n == 1:
        r = _pair_ratio(float(xa[0]), float(xb[0]))
        verdict = (
            f"{names[0]} lower"
            if r < 1 / (1 + m)
            else f"{names[1]} lower"
            if r > 1 + m
            else "no difference"
        )
        out.update(ratio=r, ratio_low=r, ratio_high=r, verdict=verdict)
        return out
    pc = paired_comparison(xa, xb, names=names, confidence=settings["confidence"], margin=m)
    out.update(
        ratio=pc.median_ratio.estimate,
        ratio_low=pc.median_ratio.low,
        ratio_high=pc.median_ratio.high,
        p_a_lower=pc.p_a_better.estimate,
        p_low=pc.p_a_better.low,
        p_high=pc.p_a_better.high,
        verdict=pc.verdict,
    )
    return out


def _median(x: Array) -> float:
    return float(np.median(x)) if x.size and not np.any(np.isnan(x)) else math.nan


def _claim(
    cid: str,
    text: str,
    paper: str,
    measured: Mapping[str, float],
    holds: bool,
    group: str,
    comparisons: Sequence[Mapping[str, Any]] = (),
    method: str = "",
    construction: str | None = None,
) -> dict[str, Any]:
    determined = all(not math.isnan(v) for v in measured.values()) and all(
        c["verdict"] != "undecided" for c in comparisons
    )
    return {
        "id": cid,
        "group": group,
        "text": text,
        "paper": paper,
        "measured": {k: (v if math.isfinite(v) else None) for k, v in measured.items()},
        "determined": determined,
        "holds": bool(holds) and determined,
        "method": method or (comparisons[0]["method"] if comparisons else ""),
        # JSON-ready: an infinite ratio (a failed run) is None, as in results.json
        "comparisons": [{k: _finite(v) for k, v in c.items()} for c in comparisons],
        "construction": construction,
    }


def _ratio_measured(c: Mapping[str, Any]) -> dict[str, float]:
    """A ratio, with its interval over seeds (one run has none)."""
    if c["n"] == 1:
        return {"ratio": c["ratio"]}
    return {"ratio": c["ratio"], "low": c["ratio_low"], "high": c["ratio_high"]}


def _finite(v: Any) -> Any:
    return None if isinstance(v, float) and not math.isfinite(v) else v


def _within(c: Mapping[str, Any], paper: float, factor: float) -> bool:
    """The ratio (its whole interval over seeds) lies within [paper/factor, paper·factor]."""
    return bool(paper / factor <= c["ratio_low"] and c["ratio_high"] <= paper * factor)


def evaluate_claims(
    main: Mapping[str, Any],
    seeds: Mapping[str, Any],
    role: Mapping[str, str],
    pairs: Sequence[tuple[str, str, str]],
    settings: Mapping[str, float],
) -> list[dict[str, Any]]:
    """The paper's claims judged from the measured totals (see the module docstring).

    Parameters
    ----------
    main : scenario -> controller key -> {"completed", "total": {metric: value}}
        The one run of every scenario.
    seeds : scenario -> controller key -> {"completed": [...], "total": {metric: [...]}}
        The runs over the noise seeds of every noisy scenario.
    role : part ("idc", "fidlc", "aidlc", ...) -> controller key
        Who plays which part.
    pairs : (plant, scenario without noise, scenario with noise) for each plant
        The scenarios of each plant.
    settings : mapping
        ``ratio_factor``, ``rise_time_tolerance``, ``zero_overshoot``, ``margin``,
        ``confidence``.

    Returns
    -------
    list of dict
        ``id`` (``<claim>@<plant>``), text, the paper's figure, the measured numbers (medians
        over the seeds of a noisy scenario), ``comparisons`` (each as :func:`compare`
        returns it), ``method``, ``construction`` (why the claim is true by construction, or
        None), ``holds`` (False also when a number is undefined; then ``determined`` is
        False).
    """
    f = settings["ratio_factor"]
    tol = settings["rise_time_tolerance"]
    z = settings["zero_overshoot"]
    idc, fid, ada = role.get("idc"), role.get("fidlc"), role.get("aidlc")
    p = PAPER
    out: list[dict[str, Any]] = []

    def cmp(x: Array, y: Array, nx: str, ny: str) -> dict[str, Any]:
        return compare(x, y, settings, (nx, ny))

    for plant, c, n in pairs:

        def g(s: str, k: str | None, m: str) -> Array:
            return sample(main, seeds, s, k, m)

        oi_c, oa_c = g(c, idc, "overshoot"), g(c, ada, "overshoot")
        oi_n, oa_n = g(n, idc, "overshoot"), g(n, ada, "overshoot")
        for cond, oi, oa, words, paper in (
            ("clean", oi_c, oa_c, "Without", "1 % vs 0 %"),
            ("noise", oi_n, oa_n, "With", "10 % vs 0 %"),
        ):
            k = cmp(oa, oi, "aidlc", "idc")
            out.append(
                _claim(
                    f"overshoot_{cond}@{plant}",
                    f"{words} disturbance IDC overshoots more than AIDLC",
                    paper,
                    {"idc": _median(oi), "aidlc": _median(oa)},
                    k["verdict"] == "aidlc lower",
                    plant,
                    [k],
                )
            )
        out.append(
            _claim(
                f"aidlc_no_overshoot@{plant}",
                f"AIDLC has no overshoot (<= {z:g} %), without and with disturbance "
                "(with: in every seed)",
                "0 %, 0 %",
                {"clean": _median(oa_c), "noise_max": float(np.max(oa_n))},
                bool(np.all(oa_c <= z) and np.all(oa_n <= z)),
                plant,
                method=f"threshold; {oa_n.size} seeds",
            )
        )
        k = cmp(np.full(oi_n.shape, float(oi_c[0])), oi_n, "clean", "noise")
        out.append(
            _claim(
                f"idc_overshoot_grows@{plant}",
                "The disturbance raises IDC's overshoot",
                "1 % -> 10 %",
                {"clean": _median(oi_c), "noise": _median(oi_n)},
                k["verdict"] == "clean lower",
                plant,
                [k],
            )
        )
        ri, ra = float(g(c, idc, "rise_time")[0]), float(g(c, ada, "rise_time")[0])
        out.append(
            _claim(
                f"same_rise_time@{plant}",
                f"IDC and AIDLC have about the same rise time (within {tol:.0%}), "
                "without disturbance",
                "about the same",
                {"idc": ri, "aidlc": ra},
                abs(ra - ri) <= tol * ri,
                plant,
                method="one run",
                construction=(
                    "the reference is a ramp: any controller that tracks it has the ramp's "
                    "10-90 % rise time (0.8 × the move time)"
                ),
            )
        )
        for cond, s in (("clean", c), ("noise", n)):
            words = "without" if cond == "clean" else "with"
            ei, ea = g(s, idc, "rms_error"), g(s, ada, "rms_error")
            pi, pa = p["rms_error"][cond]["idc"], p["rms_error"][cond]["aidlc"]
            k = cmp(ea, ei, "aidlc", "idc")
            out.append(
                _claim(
                    f"rms_{cond}@{plant}",
                    f"AIDLC's RMS error is lower than IDC's {words} disturbance",
                    f"{pa:g} vs {pi:g}",
                    {"idc": _median(ei), "aidlc": _median(ea)},
                    k["verdict"] == "aidlc lower",
                    plant,
                    [k],
                )
            )
            pr = pa / pi
            out.append(
                _claim(
                    f"rms_ratio_{cond}@{plant}",
                    f"AIDLC/IDC RMS error ratio {words} disturbance matches the paper's "
                    f"(within a factor {f:g})",
                    f"{pr:.3g}",
                    _ratio_measured(k),
                    _within(k, pr, f),
                    plant,
                    [k],
                )
            )
        ei_c, ea_c = g(c, idc, "rms_error"), g(c, ada, "rms_error")
        ei_n, ea_n = g(n, idc, "rms_error"), g(n, ada, "rms_error")
        with np.errstate(divide="ignore", invalid="ignore"):
            gi, ga = ei_n / ei_c[0], ea_n / ea_c[0]
        k = cmp(ga, gi, "aidlc", "idc")
        out.append(
            _claim(
                f"noise_hurts_idc_more@{plant}",
                "The disturbance raises IDC's RMS error by a larger factor than AIDLC's",
                "x6.7 vs x1.3",
                {"idc": _median(gi), "aidlc": _median(ga)},
                k["verdict"] == "aidlc lower",
                plant,
                [k],
            )
        )
        for cond, s in (("clean", c), ("noise", n)):
            words = "without" if cond == "clean" else "with"
            ii, iff, ia = g(s, idc, "iae"), g(s, fid, "iae"), g(s, ada, "iae")
            k1, k2 = cmp(ia, iff, "aidlc", "fidlc"), cmp(iff, ii, "fidlc", "idc")
            out.append(
                _claim(
                    f"iae_order_{cond}@{plant}",
                    f"IAE ordering AIDLC < FIDLC < IDC ({words} disturbance)",
                    "202 < 411 < 490.1",
                    {"aidlc": _median(ia), "fidlc": _median(iff), "idc": _median(ii)},
                    k1["verdict"] == "aidlc lower" and k2["verdict"] == "fidlc lower",
                    plant,
                    [k1, k2],
                )
            )
            for who, x in (("aidlc", ia), ("fidlc", iff)):
                paper_r = p["iae"][who] / p["iae"]["idc"]
                k = cmp(x, ii, who, "idc")
                out.append(
                    _claim(
                        f"iae_ratio_{who}_{cond}@{plant}",
                        f"{who.upper()}/IDC IAE ratio {words} disturbance matches the paper's "
                        f"(within a factor {f:g})",
                        f"{paper_r:.2f}",
                        _ratio_measured(k),
                        _within(k, paper_r, f),
                        plant,
                        [k],
                    )
                )
    return out


#: The controllers AIDLC is compared with in the findings: (role, how the report names it).
FINDING_OTHERS = (
    ("idc", "IDC"),
    ("idc_pid", "IDC-PID"),
    ("smc", "SMC"),
    ("fidlc", "FIDLC"),
    ("idc_pid_equivalent", "its PID equivalent (a side study, not tuned)"),
)


def evaluate_findings(
    main: Mapping[str, Any],
    seeds: Mapping[str, Any],
    role: Mapping[str, str],
    scenarios: Sequence[str],
    settings: Mapping[str, float],
) -> list[dict[str, Any]]:
    """AIDLC against every other controller, per scenario: its IAE is lower beyond the margin
    (and, on a noisy scenario, beyond the noise), by :func:`compare`.

    Parameters
    ----------
    main, seeds, role, settings
        As for :func:`evaluate_claims`.
    scenarios : sequence of str
        The scenarios.

    Returns
    -------
    list of dict
        As :func:`evaluate_claims`; ``id`` is ``aidlc_beats_<role>@<scenario>``.
    """
    ada = role.get("aidlc")
    out = []
    for s in scenarios:
        ia = sample(main, seeds, s, ada, "iae")
        for other, text in FINDING_OTHERS:
            if other not in role:
                continue
            io = sample(main, seeds, s, role[other], "iae")
            k = compare(ia, io, settings, ("aidlc", other))
            out.append(
                _claim(
                    f"aidlc_beats_{other}@{s}",
                    f"AIDLC has a lower IAE than {text} (beyond a {settings['margin']:.0%} "
                    "margin and the noise)",
                    "-",
                    {"aidlc": _median(ia), other: _median(io), "ratio": k["ratio"]},
                    k["verdict"] == "aidlc lower",
                    s,
                    [k],
                )
            )
    return out


def ordering(values: Mapping[str, Sequence[float] | Array], settings: Mapping[str, float]) -> str:
    """Labels from best (lowest median) to worst: ``<`` between neighbours when the better one
    is lower by :func:`compare`, ``≈`` when there is no difference (or it is undecided);
    failed runs last.

    Parameters
    ----------
    values : label -> (N,) array
        One metric per label (N = 1 for one run).
    settings : mapping
        ``margin`` and ``confidence``.

    Returns
    -------
    str
    """
    arrays = {k: np.asarray(v, dtype=float) for k, v in values.items()}
    order = sorted(
        arrays, key=lambda k: (not math.isfinite(_median(arrays[k])), _median(arrays[k]))
    )
    if not order:
        return ""
    text = order[0]
    for prev, nxt in itertools.pairwise(order):
        k = compare(arrays[prev], arrays[nxt], settings, (prev, nxt))
        text += (" < " if k["verdict"] == f"{prev} lower" else " ≈ ") + nxt
    return text
