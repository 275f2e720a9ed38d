"""The Monte Carlo study's outputs: per-plant tables, statistics, figures and report.md.

Written into the output folder:

- ``plants.csv`` — every plant's drawn parameters and noise seed;
- ``metrics.csv`` — one row per (plant, controller): every metric, +inf (``inf``) for a plant
  that failed, and the failure's time, joint and reason;
- ``summary.json`` — per controller and metric: percentiles, median and mean with bootstrap
  intervals, failures with the failure rate's interval; every pairwise comparison; settings;
- figures: ``distribution.png`` (box plots per controller), ``cdf.png`` (empirical CDF of
  the ranked metric), ``sensitivity.png`` (the metric against each uncertain parameter),
  ``worst.png`` (each controller's worst plant, tracking error over time);
- ``report.md`` — the bottom line first, then the tables.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Sequence
from itertools import combinations
from pathlib import Path
from typing import Any

import numpy as np

from ..._io import atomic_open, atomic_write, finish_folder
from ..statistics import PairedComparison, paired_comparison, proportion_interval, summarize
from .study import METRICS, StudyResult, build_plants

__all__ = ["write_report"]

_UNITS = {
    "iae": "rad·s",
    "ise": "rad²·s",
    "itae": "rad·s²",
    "rms_error": "rad",
    "overshoot": "%",
    "peak_torque": "N·m",
    "torque_variation": "N·m",
}


def _json(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _json(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def comparisons(res: StudyResult) -> list[PairedComparison]:
    """Every pair of controllers, on the ranked metric."""
    c = res.definition.comparison
    labels = {k: v.label for k, v in res.definition.controllers.items()}
    return [
        paired_comparison(
            res.metrics[a][c.metric],
            res.metrics[b][c.metric],
            names=(labels[a], labels[b]),
            confidence=c.confidence,
            margin=c.margin,
            n_resamples=c.n_resamples,
            seed=res.definition.seed,
        )
        for a, b in combinations(res.definition.controllers, 2)
    ]


def summaries(res: StudyResult) -> dict[str, dict[str, Any]]:
    """Per controller and metric: :func:`~armcontrol.experiments.statistics.summarize`, plus
    the failure rate with its Wilson interval."""
    c = res.definition.comparison
    out: dict[str, dict[str, Any]] = {}
    for key in res.definition.controllers:
        per = {
            m: summarize(
                res.metrics[key][m],
                confidence=c.confidence,
                n_resamples=c.n_resamples,
                seed=res.definition.seed,
                intervals=m == c.metric,  # intervals of the ranked metric only: the cost
            )
            for m in METRICS
        }
        n = res.samples.count
        k = len(res.failures[key])
        fr = proportion_interval(k, n, confidence=c.confidence)
        per["failure_rate"] = {"estimate": fr.estimate, "low": fr.low, "high": fr.high}
        out[key] = per
    return out


def bottom_line(res: StudyResult, cmps: Sequence[PairedComparison]) -> list[str]:
    """The first lines of the report: the ranking on the median, what the pairs say."""
    d = res.definition
    m = d.comparison.metric
    labels = {k: v.label for k, v in d.controllers.items()}
    med = {k: float(np.median(res.metrics[k][m])) for k in d.controllers}
    order = sorted(d.controllers, key=lambda k: med[k])
    lines = [
        f"**Bottom line** ({res.samples.count} uncertain plants, the same plants and noise for "
        f"every controller; {m.upper()} [{_UNITS[m]}], lower is better): by the median, "
        + " < ".join(f"{labels[k]} ({med[k]:.3g})" for k in order)
        + "."
    ]
    wins = [c for c in cmps if c.verdict != "no difference"]
    ties = [c for c in cmps if c.verdict == "no difference"]
    if wins:
        parts = []
        for c in wins:
            a_lower = c.verdict == f"{c.a} lower"
            lo, hi = (c.a, c.b) if a_lower else (c.b, c.a)
            share = c.p_a_better.estimate if a_lower else 1.0 - c.p_a_better.estimate
            parts.append(f"{lo} < {hi} on {100 * share:.0f} % of plants")
        lines.append("Differences beyond the noise: " + "; ".join(parts) + ".")
    if ties:
        lines.append(
            "No difference (inside the noise or the "
            f"{100 * d.comparison.margin:g} % margin): "
            + "; ".join(f"{c.a} vs {c.b}" for c in ties)
            + "."
        )
    failed = {labels[k]: len(v) for k, v in res.failures.items() if v}
    lines.append(
        "Failures (diverged plants, counted and listed, never dropped): "
        + (", ".join(f"{k} {v}" for k, v in failed.items()) if failed else "none")
        + "."
    )
    return lines


def _csv_text(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for r in rows:
        w.writerow([f"{x:.9g}" if isinstance(x, float) else x for x in r])
    return buf.getvalue()


def _tables(res: StudyResult, out: Path) -> None:
    cols = res.samples.columns()
    names = list(cols)
    rows = [
        [i, int(res.samples.seeds[i])] + [float(cols[c][i]) for c in names]
        for i in range(res.samples.count)
    ]
    atomic_write(out / "plants.csv", _csv_text(["plant", "noise_seed", *names], rows))
    fails = {k: {f["plant"]: f for f in v} for k, v in res.failures.items()}
    header = ["plant", "controller", *METRICS, "failure_time", "failure_joint", "failure_reason"]
    mrows = []
    for i in range(res.samples.count):
        for key in res.definition.controllers:
            f = fails[key].get(i)
            mrows.append(
                [i, key]
                + [float(res.metrics[key][m][i]) for m in METRICS]
                + ([f["time"], f["joint"], f["reason"]] if f else ["", "", ""])
            )
    atomic_write(out / "metrics.csv", _csv_text(header, mrows))
    per_plant = {
        key: {
            "metrics": {m: res.metrics[key][m].tolist() for m in METRICS},
            "iae_joint": res.iae_joint[key].tolist(),
            "failures": res.failures[key],
        }
        for key in res.definition.controllers
    }
    atomic_write(out / "metrics.json", json.dumps(_json(per_plant)) + "\n")


def _figures(res: StudyResult, out: Path) -> list[str]:
    from matplotlib.figure import Figure

    d = res.definition
    m = d.comparison.metric
    unit = _UNITS[m]
    keys = list(d.controllers)
    labels = [d.controllers[k].label for k in keys]
    written = []

    def save(fig: Any, name: str) -> None:
        with atomic_open(out / name, "wb") as fh:
            fig.savefig(fh, dpi=d.dpi, format="png")
        written.append(name)

    finite = {k: res.metrics[k][m][np.isfinite(res.metrics[k][m])] for k in keys}
    # distributions
    fig = Figure(figsize=(1.6 * len(keys) + 2, 4), constrained_layout=True)
    ax = fig.subplots()
    ax.boxplot([finite[k] for k in keys], showfliers=True, whis=(5, 95))
    ax.set_xticks(range(1, len(keys) + 1), labels)
    ax.set_yscale("log")
    ax.set_ylabel(f"{m.upper()} [{unit}]")
    ax.set_title(f"{m.upper()} over {res.samples.count} plants (box: quartiles, whiskers: 5–95 %)")
    ax.grid(alpha=0.3, which="both", axis="y")
    save(fig, "distribution.png")
    # CDF
    fig = Figure(figsize=(7, 4), constrained_layout=True)
    ax = fig.subplots()
    styles = ["-", "--", "-.", ":", (0, (5, 1)), (0, (3, 1, 1, 1))]
    for i, (k, lab) in enumerate(zip(keys, labels, strict=True)):
        x = np.sort(res.metrics[k][m])
        y = np.arange(1, x.size + 1) / x.size
        ax.step(
            x[np.isfinite(x)],
            y[np.isfinite(x)],
            where="post",
            ls=styles[i % len(styles)],
            label=lab,
        )
    ax.set_xscale("log")
    ax.set_xlabel(f"{m.upper()} [{unit}]")
    ax.set_ylabel("fraction of plants ≤ x")
    ax.set_title("Empirical CDF (a curve that stops below 1: failed plants)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    save(fig, "cdf.png")
    # metric against each uncertain parameter that varies
    cols = {c: v for c, v in res.samples.columns().items() if np.ptp(v) > 0}
    if cols:
        ncol = min(4, len(cols))
        nrow = math.ceil(len(cols) / ncol)
        fig = Figure(figsize=(3.3 * ncol, 2.8 * nrow), constrained_layout=True)
        axes = np.atleast_1d(fig.subplots(nrow, ncol)).ravel()
        for ax, (cname, v) in zip(axes, cols.items(), strict=False):
            for i, (k, lab) in enumerate(zip(keys, labels, strict=True)):
                y = res.metrics[k][m]
                ok = np.isfinite(y)
                ax.plot(v[ok], y[ok], ".", ms=2, alpha=0.5, label=lab, color=f"C{i}")
            ax.set_yscale("log")
            ax.set_xlabel(cname.replace("_", " "))
            ax.grid(alpha=0.3)
        for ax in axes[len(cols) :]:
            ax.set_visible(False)
        axes[0].set_ylabel(f"{m.upper()} [{unit}]")
        axes[0].legend(fontsize=7, markerscale=4)
        fig.suptitle(f"{m.upper()} against each uncertain parameter")
        save(fig, "sensitivity.png")
    # each controller's worst plant
    worst = _worst_runs(res)
    fig = Figure(figsize=(8, 2.3 * len(keys)), constrained_layout=True)
    axes = np.atleast_1d(fig.subplots(len(keys), 1, sharex=True))
    for ax, k, lab in zip(axes, keys, labels, strict=True):
        i, r = worst[k]
        if r is not None:
            for j in range(r.error.shape[1]):
                ax.plot(r.t, np.rad2deg(r.error[:, j]), lw=1, label=f"joint {j + 1}")
        ax.set_ylabel("e [deg]")
        ax.set_title(
            f"{lab}: worst plant #{i} ({m.upper()} {res.metrics[k][m][i]:.3g} {unit})", fontsize=9
        )
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=3)
    axes[-1].set_xlabel("t [s]")
    save(fig, "worst.png")
    return written


def _worst_runs(res: StudyResult) -> dict[str, tuple[int, Any]]:
    """Each controller's worst plant, run again with full logs (same plant, same seed)."""
    from ...controllers import CONTROLLERS
    from ...disturbances import BandLimitedNoise
    from ...errors import SimulationError
    from ...models import load_robot
    from ...simulation import simulate
    from ..runs import param_arrays

    d = res.definition
    nominal = load_robot(d.robot)
    out: dict[str, tuple[int, Any]] = {}
    for key, spec in d.controllers.items():
        i = int(np.argmax(res.metrics[key][d.comparison.metric]))
        (plant,) = build_plants(nominal, res.samples.rows(i, i + 1))
        ctrl = CONTROLLERS[spec.type](nominal, **param_arrays(spec.params))
        dist = None
        if res.noise_std is not None and d.disturbance is not None:
            dist = BandLimitedNoise(res.noise_std, d.disturbance.correlation_time)
        try:
            r = simulate(
                plant,
                ctrl,
                d.reference.build(),
                duration=d.duration,
                sample_time=d.sample_time,
                disturbance=dist,
                seed=int(res.samples.seeds[i]),
                log_signals=False,
            )
        except SimulationError as exc:
            r = exc.result
        out[key] = (i, r)
    return out


def _change_line(res: StudyResult) -> str:
    """The setup's line on the change during the run."""
    d = res.definition
    if d.change is None:
        return "- The plants do not change during the run."
    parts = []
    for name, dist in d.change.distributions.items():
        what = (
            f"{dist.parameters['value']:g}"
            if dist.kind == "constant"
            else f"{dist.kind} {dict(dist.parameters)}"
        )
        unit = {"start": " s", "ramp": " s", "payload_mass": " kg"}.get(name, "")
        parts.append(f"{name} {what}{unit if dist.kind == 'constant' else ''}")
    return (
        "- Every plant changes during the run (a step when the ramp is 0; seen from the first "
        "sample at or after its start), to its own drawn numbers: " + "; ".join(parts) + "."
    )


def _fmt(x: float) -> str:
    return "∞" if not math.isfinite(x) else f"{x:.3g}"


def markdown(
    res: StudyResult,
    summ: dict[str, dict[str, Any]],
    cmps: Sequence[PairedComparison],
    figures: Sequence[str],
) -> str:
    """report.md."""
    d = res.definition
    m = d.comparison.metric
    labels = {k: v.label for k, v in d.controllers.items()}
    conf = f"{100 * d.comparison.confidence:g} %"
    lines = [f"# {d.name}", ""]
    lines += [*bottom_line(res, cmps), ""]
    lines += [
        "## Setup",
        "",
        f"- Robot `{d.robot}`, horizon {d.duration:g} s, T_s = {1e3 * d.sample_time:g} ms, "
        f"reference {d.reference.type} to {list(d.reference.goal_deg)} deg in {d.reference.move_time:g} s.",
        "- Noise: "
        + (
            f"{100 * d.disturbance.level:g} % band-limited torque noise "
            f"(std {', '.join(f'{x:.3g}' for x in res.noise_std)} N·m, held {1e3 * d.disturbance.correlation_time:g} ms), "
            "one seed per plant"
            if d.disturbance is not None and res.noise_std is not None
            else "none"
        )
        + ".",
        f"- {res.samples.count} plants drawn with seed {d.seed}: "
        + (
            "; ".join(
                f"{name} {dist.kind} {dict(dist.parameters)}"
                + (
                    " per link"
                    if dist.independent and name in ("mass_scale", "inertia_scale")
                    else ""
                )
                for name, dist in d.distributions.items()
            )
            or "the nominal plant only"
        )
        + ".",
        _change_line(res),
        f"- Verdicts: paired on {m.upper()}; a winner only when the {conf} Wilson interval of "
        f"P(A beats B) excludes 1/2 and the {conf} bootstrap interval of the median paired ratio "
        f"lies beyond a {100 * d.comparison.margin:g} % margin.",
        f"- Chunks run: {res.chunks_run}, loaded from an earlier run: {res.chunks_loaded}.",
        "",
        f"## {m.upper()} [{_UNITS[m]}] per controller",
        "",
        "| controller | median [CI] | mean [CI] | p5 | p25 | p75 | p95 | failures [CI of rate] |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for k in d.controllers:
        s = summ[k][m]
        fr = summ[k]["failure_rate"]
        lines.append(
            f"| {labels[k]} | {_fmt(s['median']['estimate'])} [{_fmt(s['median']['low'])}, {_fmt(s['median']['high'])}] "
            f"| {_fmt(s['mean']['estimate'])} [{_fmt(s['mean']['low'])}, {_fmt(s['mean']['high'])}] "
            f"| {_fmt(s['p5'])} | {_fmt(s['p25'])} | {_fmt(s['p75'])} | {_fmt(s['p95'])} "
            f"| {s['failures']} [{100 * fr['low']:.2g}–{100 * fr['high']:.2g} %] |"
        )
    lines += [
        "",
        "The mean is over the plants that did not fail; the percentiles and the median count a "
        "failure as +∞.",
        "",
        "## Paired comparisons",
        "",
        f"| A | B | P(A beats B) [{conf} CI] | median A/B [{conf} CI] | verdict |",
        "| --- | --- | --- | --- | --- |",
    ]
    for c in cmps:
        lines.append(
            f"| {c.a} | {c.b} | {c.p_a_better.estimate:.3f} [{c.p_a_better.low:.3f}, {c.p_a_better.high:.3f}] "
            f"| {_fmt(c.median_ratio.estimate)} [{_fmt(c.median_ratio.low)}, {_fmt(c.median_ratio.high)}] | {c.verdict} |"
        )
    lines += ["", "## Other metrics (median over plants)", ""]
    lines.append("| controller | " + " | ".join(f"{x} [{_UNITS[x]}]" for x in METRICS) + " |")
    lines.append("| --- |" + " --- |" * len(METRICS))
    for k in d.controllers:
        lines.append(
            f"| {labels[k]} | "
            + " | ".join(_fmt(summ[k][x]["median"]["estimate"]) for x in METRICS)
            + " |"
        )
    lines += ["", "## Failures", ""]
    any_fail = False
    for k in d.controllers:
        for f in res.failures[k]:
            any_fail = True
            lines.append(
                f"- {labels[k]}, plant {f['plant']}: at t = {f['time']:.4g} s, joint {f['joint']}: {f['reason']}"
            )
    if not any_fail:
        lines.append("None: every plant finished under every controller.")
    lines += ["", "## Figures", ""]
    lines += [f"![{f[:-4]}]({f})" for f in figures]
    lines += [
        "",
        "Per-plant numbers: `plants.csv`, `metrics.csv`, `metrics.json`; statistics: `summary.json`.",
        "",
    ]
    return "\n".join(lines)


def write_report(res: StudyResult, out: str | Path, *, figures: bool = True) -> dict[str, Any]:
    """Write every output of the study into ``out`` and return the summary (as in
    ``summary.json``).

    Parameters
    ----------
    res : StudyResult
        From :func:`~armcontrol.experiments.montecarlo.run_study`.
    out : path
        The output folder of :func:`~armcontrol.experiments.montecarlo.run_study` (marked
        complete at the end: its manifest is written and ``INCOMPLETE`` removed).
    figures : bool
        Draw the figures (this reruns each controller's worst plant with full logs).
    """
    out = Path(out)
    _tables(res, out)
    summ = summaries(res)
    cmps = comparisons(res)
    written = _figures(res, out) if figures else []
    summary = {
        "name": res.definition.name,
        "plants": res.samples.count,
        "metric": res.definition.comparison.metric,
        "controllers": {k: v.label for k, v in res.definition.controllers.items()},
        "statistics": summ,
        "comparisons": [c.as_dict() for c in cmps],
        "failures": res.failures,
        "bottom_line": bottom_line(res, cmps),
        "noise_std": None if res.noise_std is None else res.noise_std.tolist(),
    }
    atomic_write(out / "summary.json", json.dumps(_json(summary), indent=1) + "\n")
    atomic_write(out / "report.md", markdown(res, summ, cmps, written))
    finish_folder(out, command="montecarlo")  # the manifest last: the folder is complete
    return summary
