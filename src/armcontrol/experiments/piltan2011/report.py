"""The reproduction's output: figures, the paper's tables beside the measured numbers, the
claims judged from those numbers, and a Markdown report (plus CSV and JSON for scripts).

Everything the report says is computed here from the runs: a claim's verdict is a comparison of
measured numbers with margins (:mod:`.claims`), never text written in advance.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..._io import atomic_open, atomic_write
from ...simulation.plant import CHANGE_FIELDS
from .claims import PAPER, compare, evaluate_claims, evaluate_findings, ordering, sample

if TYPE_CHECKING:
    from .reproduction import Reproduction

__all__ = ["PAPER", "bottom_line", "evaluate_claims", "evaluate_findings", "write_report"]

#: Metrics of the full per-scenario table: (name in Metrics.totals, header).
_TABLE_METRICS = (
    ("iae", "IAE [rad·s]"),
    ("rms_error", "RMS e [rad]"),
    ("overshoot", "overshoot [%]"),
    ("rise_time", "rise [s]"),
    ("settling_time", "settling [s]"),
    ("steady_state_error", "e_ss [rad]"),
    ("torque_rms", "τ RMS [N·m]"),
    ("peak_torque", "τ peak [N·m]"),
    ("torque_variation", "τ TV [N·m]"),
)


# ------------------------------------------------------------------------------------------
# numbers
# ------------------------------------------------------------------------------------------


def _num(x: Any) -> float:
    return float("nan") if x is None else float(x)


def _fmt(x: Any, digits: int = 3) -> str:
    v = _num(x)
    if not math.isfinite(v):
        return "n/a"
    return f"{v:.{digits}g}"


def _span(values: Any, digits: int = 3) -> str:
    """ "a" if all values print alike, else "a–b" (min to max)."""
    arr = np.asarray(values, dtype=float)
    lo, hi = _fmt(float(np.min(arr)), digits), _fmt(float(np.max(arr)), digits)
    return lo if lo == hi else f"{lo}–{hi}"


def _pct(x: Any) -> str:
    v = _num(x)
    return "n/a" if not math.isfinite(v) else f"{v:.2f} %"


def _ratio(a: Any, b: Any) -> float:
    x, y = _num(a), _num(b)
    return x / y if math.isfinite(x) and math.isfinite(y) and y != 0 else float("nan")


def roles(definition: Any) -> dict[str, str]:
    """Which controller key plays which part in the paper's comparison."""
    out: dict[str, str] = {}
    for key, c in definition.controllers.items():
        if c.type == "idc" and c.equivalent_of is not None:
            out.setdefault("idc_pid_equivalent", key)
        elif c.type == "idc" and ("ki" in c.params or any(d.name == "ki" for d in c.tune)):
            out.setdefault("idc_pid", key)
        elif c.type == "idc":
            out.setdefault("idc", key)
        else:
            out.setdefault(c.type, key)
    return out


def _get(
    main: Mapping[str, Any],
    scen: str,
    ctrl: str | None,
    metric: str,
    seeds: Mapping[str, Any] | None = None,
) -> float:
    """One number of a table: the one run's, or the median over the noise seeds of a noisy
    scenario (given ``seeds``); nan if a run failed or the number is undefined."""
    x = sample(main, seeds or {}, scen, ctrl, metric)
    if np.any(np.isinf(x)) and x.size == 1:
        return float("nan")
    return float(np.median(x))


#: N̂_base choices from least to most computation per call (for the base-study tie rule).
BASE_COST_ORDER = ("none", "gravity", "model", "fuzzy")


def choose_base(rows: Sequence[Mapping[str, Any]], tie: float, default: str) -> dict[str, Any]:
    """The base-study criterion: lowest summed IAE; bases within ``tie`` of it are equal and
    the one that computes least (:data:`BASE_COST_ORDER`) of those is chosen."""
    finite = [r for r in rows if r["iae_sum"] is not None]
    if not finite:
        return {
            "lowest": None,
            "tied": [],
            "chosen": None,
            "default_meets_criterion": False,
            "criterion": "no base completed",
        }
    lowest = min(finite, key=lambda r: r["iae_sum"])
    tied = [r["base"] for r in finite if r["iae_sum"] <= (1 + tie) * lowest["iae_sum"]]
    chosen = min(tied, key=lambda b: BASE_COST_ORDER.index(b) if b in BASE_COST_ORDER else 99)
    return {
        "lowest": lowest["base"],
        "tied": tied,
        "chosen": chosen,
        "default_meets_criterion": chosen == default,
        "criterion": (
            f"lowest total IAE summed over the scenarios; bases within {tie:.0%} of "
            "it count as equal, and of those the one that computes least wins "
            f"({' < '.join(BASE_COST_ORDER)})"
        ),
    }


# ------------------------------------------------------------------------------------------
# collecting the numbers
# ------------------------------------------------------------------------------------------


def _run_total(o: Any, metric: str) -> float:
    """A total metric of one run (nan if it failed or the metric is undefined)."""
    if not o.completed:
        return float("nan")
    return _num((o.metrics or {}).get("total", {}).get(metric))


def _timing(ct: Mapping[str, Any]) -> dict[str, Any]:
    """The measurements of a run's time per controller call (s), their median, min and max:
    the run's repeats if it has them, else its one mean."""
    reps = [float(x) for x in ct.get("repeats") or [] if x is not None]
    if not reps and ct.get("mean") is not None:
        reps = [float(ct["mean"])]
    if not reps:
        return {"repeats": [], "median": None, "min": None, "max": None}
    return {
        "repeats": reps,
        "median": float(np.median(reps)),
        "min": min(reps),
        "max": max(reps),
    }


def _fmt_timing(t: Mapping[str, Any] | None, counts: bool = False) -> str:
    """A time per call in µs as "median [min–max]" (and "(k)" measurements if ``counts``)."""
    if not t or t.get("median") is None:
        return "n/a"
    k = len(t["repeats"])
    med, lo, hi = (_fmt(t[x] * 1e6) for x in ("median", "min", "max"))
    text = med if k == 1 else f"{med} [{lo}–{hi}]"
    return f"{text} ({k})" if counts else text


def _timing_header(entries: Iterable[Mapping[str, Any] | None]) -> tuple[str, bool]:
    """The header of a time-per-call column, and whether each cell must give its count."""
    counts = {len(t["repeats"]) for t in entries if t and t.get("repeats")}
    if len(counts) == 1:
        k = counts.pop()
        return (f"time/call [µs], median [min–max] of {k}" if k > 1 else "time/call [µs]"), False
    return "time/call [µs], median [min–max] (measurements)", True


def _run_entry(o: Any) -> dict[str, Any]:
    m = o.metrics or {}
    return {
        "label": o.label,
        "completed": o.completed,
        "message": o.message,
        "total": m.get("total", {}),
        "per_joint": m.get("per_joint", {}),
        "controller_time_mean": m.get("controller_time", {}).get("mean"),
        # every measurement of the time per call (its spread is shown with the median)
        "controller_time": _timing(m.get("controller_time", {})),
        "info": o.info,
        "wall_time": o.wall_time,
    }


def collect(repro: Reproduction) -> dict[str, Any]:
    """Every number of the reproduction as JSON-ready data (what ``results.json`` holds)."""
    defn = repro.definition
    role = roles(defn)
    label = {k: c.label for k, c in defn.controllers.items()}
    main: dict[str, dict[str, Any]] = {}
    for key, o in repro.runs.items():
        if key.startswith("main/"):
            _, s, c = key.split("/")
            main.setdefault(s, {})[c] = _run_entry(o)
    main = {s.name: main.get(s.name, {}) for s in defn.scenarios}
    pairs = []
    for plant in defn.plants:
        clean = next(
            (s.name for s in defn.scenarios if s.plant == plant and not s.disturbance), None
        )
        noisy = next((s.name for s in defn.scenarios if s.plant == plant and s.disturbance), None)
        if clean and noisy:
            pairs.append((plant, clean, noisy))
    seeds: dict[str, dict[str, Any]] = {}
    for key, b in repro.seeds.items():
        s, c = key.split("/")
        seeds.setdefault(s, {})[c] = {
            "label": b.label,
            "seeds": list(b.seeds),
            "completed": list(b.completed),
            "messages": list(b.messages),
            "total": {k: list(v) for k, v in b.totals.items()},
        }
    seeds = {s.name: seeds[s.name] for s in defn.scenarios if s.name in seeds}
    cs = defn.claims
    settings = {
        "ratio_factor": cs.ratio_factor,
        "rise_time_tolerance": cs.rise_time_tolerance,
        "zero_overshoot": cs.zero_overshoot,
        "margin": cs.margin,
        "confidence": cs.confidence,
        "noise_seeds": cs.noise_seeds,
    }
    claims = evaluate_claims(main, seeds, role, pairs, settings)
    findings = evaluate_findings(main, seeds, role, [s.name for s in defn.scenarios], settings)
    ranking = {
        s.name: ordering(
            {
                label[k]: sample(main, seeds, s.name, k, "iae")
                for k, c in defn.controllers.items()
                if c.tune
            },
            settings,
        )
        for s in defn.scenarios
    }

    tuning = {}
    for key, tr in repro.tuning.items():
        spec = defn.controllers[key]
        best = tr.best_evaluation
        tuning[key] = {
            "label": spec.label,
            "budget": len(tr.evaluations),
            "stages": list(tr.stage_sizes),
            "best_index": tr.best,
            "best_params": tr.best_params,
            "best_objective": tr.best_objective,
            "best_peak_torque": best.peak_torque,
            "best_torque_variation": best.torque_variation,
            "at_edge": tr.at_edge(),
            "limits": tr.budget.as_dict() if tr.budget is not None else {},
            "binding": tr.binding(),
            "pareto": tr.pareto(),
            "feasible_found": tr.feasible_found,
            "feasible": sum(e.feasible for e in tr.evaluations),
            "failed": sum(not e.completed for e in tr.evaluations),
            "space": [
                {
                    "name": d.name,
                    "low": d.low,
                    "high": d.high,
                    "scale": d.scale,
                    "choices": list(d.choices) if d.choices else None,
                    "times_inertia": d.times_inertia,
                }
                for d in spec.tune
            ],
            "evaluations": [
                {
                    "index": e.index,
                    "params": dict(e.params),
                    "objective": e.objective if math.isfinite(e.objective) else None,
                    "completed": e.completed,
                    "feasible": e.feasible,
                    "peak_torque": e.peak_torque,
                    "torque_variation": e.torque_variation,
                    "violations": list(e.violations),
                    "stage": e.stage,
                    "message": e.message,
                }
                for e in tr.evaluations
            ],
        }
    eff = defn.tuning.effort
    checks = {}
    for key, o in repro.runs.items():
        if key.startswith("check/"):
            ckey = key.split("/", 1)[1]
            peak, tv = _run_total(o, "peak_torque"), _run_total(o, "torque_variation")
            checks[ckey] = {
                "label": o.label,
                "completed": o.completed,
                "iae": _run_total(o, "iae"),
                "peak_torque": peak,
                "torque_variation": tv,
                "within_budget": None
                if eff is None
                else bool(peak <= eff.peak_torque and tv <= eff.torque_variation),
            }

    base_study = _base_study(repro)
    sensitivity = _sensitivity(repro, label)
    drift = _drift(repro)
    growing = _growing_gain(repro)

    return {
        "growing_gain": growing,
        "experiment": {
            "name": defn.name,
            "description": defn.description,
            "source": defn.source,
            "robot": defn.robot,
            "seed": defn.seed,
            "sample_time": defn.sample_time,
            "substeps": defn.substeps,
            "duration": defn.duration,
        },
        "duration_scale": repro.duration_scale,
        "jobs": repro.jobs,
        "runtime_s": repro.runtime,
        "claim_settings": settings,
        "roles": role,
        "controllers": {
            k: {"label": c.label, "type": c.type, "params": repro.params.get(k)}
            for k, c in defn.controllers.items()
        },
        "design": repro.design.as_dict(),
        "equivalent_pid": {k: v.as_dict() for k, v in repro.equivalents.items()},
        "noise_std": repro.noise_std,
        "tuning": tuning,
        "budget_checks": checks,
        "main": main,
        "seeds": seeds,
        "ranking": ranking,
        "pairs": [list(p) for p in pairs],
        "claims": claims,
        "findings": findings,
        "base_study": base_study,
        "sensitivity": sensitivity,
        "drift": drift,
        "figures": {k: p.name for k, p in repro.figures.items()},
        "assumptions": assumptions(repro),
    }


def _base_study(repro: Reproduction) -> dict[str, Any] | None:
    """AIDLC with every N̂_base on the base-study scenarios, and the criterion's choice."""
    import inspect

    from ...controllers import AdaptiveFuzzySlidingControl

    defn = repro.definition
    if defn.base_study is None:
        return None
    bs = defn.base_study
    fallback = inspect.signature(AdaptiveFuzzySlidingControl.__init__).parameters["base"].default
    default = defn.controllers[bs.controller].params.get("base", fallback)
    rows: list[dict[str, Any]] = []
    for base in bs.bases:
        per: dict[str, float] = {}
        times = []
        repeats: list[float] = []
        for s in bs.scenarios:
            o = repro.runs[f"main/{s}/{bs.controller}" if base == default else f"base/{s}/{base}"]
            per[s] = _run_total(o, "iae")
            times.append(_num((o.metrics or {}).get("controller_time", {}).get("mean")))
            repeats += _timing((o.metrics or {}).get("controller_time", {}))["repeats"]
        total = float(sum(per.values()))
        rows.append(
            {
                "base": base,
                "iae": per,
                "iae_sum": total if math.isfinite(total) else None,
                "controller_time_mean": float(np.nanmean(times)) if times else None,
                "controller_time": _timing({"repeats": repeats}),
            }
        )
    return {
        "controller": bs.controller,
        "scenarios": list(bs.scenarios),
        "default": default,
        "tie": bs.tie,
        "rows": rows,
        **choose_base(rows, bs.tie, default),
    }


def _sensitivity(repro: Reproduction, label: Mapping[str, str]) -> dict[str, Any] | None:
    """Total IAE of every sweep value and controller, and the ordering at each value."""
    sens = repro.definition.sensitivity
    if sens is None:
        return None
    sweeps = []
    for sw in sens.sweeps:
        rows: list[dict[str, Any]] = []
        for i, v in enumerate(sw.values):
            iae = {
                k: _run_total(repro.runs[f"sweep/{sw.name}/{i}/{k}"], "iae")
                for k in sens.controllers
            }
            rows.append(
                {
                    "value": v,
                    "iae": {k: (x if math.isfinite(x) else None) for k, x in iae.items()},
                    "ordering": ordering({label[k]: [x] for k, x in iae.items()}, _settings(repro)),
                }
            )
        sweeps.append(
            {
                "name": sw.name,
                "parameter": sw.parameter,
                "plant": sw.plant,
                "disturbance": sw.disturbance,
                "rows": rows,
            }
        )
    return {
        "controllers": list(sens.controllers),
        "duration": sens.duration * repro.duration_scale,
        "sweeps": sweeps,
    }


def _settings(repro: Reproduction) -> dict[str, float]:
    cs = repro.definition.claims
    return {"margin": cs.margin, "confidence": cs.confidence}


def _drift(repro: Reproduction) -> dict[str, Any] | None:
    """The long noisy runs of the adaptive law with each safeguard."""
    dr = repro.definition.drift
    if dr is None:
        return None
    rows: list[dict[str, Any]] = []
    for vname, over in dr.variants.items():
        o = repro.runs[f"drift/{vname}"]
        rows.append(
            {
                "variant": vname,
                "overrides": dict(over),
                "completed": o.completed,
                "iae": _run_total(o, "iae"),
                "rms_error": _run_total(o, "rms_error"),
                "rms_error_last_fifth": o.info.get("rms_error_last_fifth"),
                "theta_max_abs": o.info.get("theta_max_abs"),
                "theta_final_max_abs": o.info.get("theta_final_max_abs"),
                "torque_variation": _run_total(o, "torque_variation"),
            }
        )
    return {
        "controller": dr.controller,
        "duration": dr.duration * repro.duration_scale,
        "plant": dr.plant,
        "disturbance": dr.disturbance,
        "rows": rows,
    }


def _growing_gain(repro: Reproduction) -> dict[str, Any]:
    """γ d ∫S² dt of each adaptive controller at the end of the noisy figure scenario."""
    defn = repro.definition
    noisy = next(
        (s.name for s in defn.scenarios if s.plant == defn.report.figures_plant and s.disturbance),
        None,
    )
    out = {}
    for key, eq in repro.equivalents.items():
        run = repro.runs.get(f"main/{noisy}/{key}")
        if run is not None and "integral_S2" in run.info:
            s2 = np.array(run.info["integral_S2"])
            out[key] = {
                "scenario": noisy,
                "integral_S2": s2.tolist(),
                "gain": eq.growing_gain(s2).tolist(),
            }
    return out


def assumptions(repro: Reproduction) -> list[dict[str, str]]:
    """Every choice the paper left open, with the numbers used (printed beside the tables)."""
    defn = repro.definition
    r = defn.reference

    def vec(x: Iterable[float], digits: int = 3) -> str:
        return "(" + ", ".join(_fmt(v, digits) for v in x) + ")"

    def changed(p: Any) -> str:
        c = p.change
        if c is None:
            return ""
        after = ", ".join(
            f"{k} {getattr(c, k):g}" for k in CHANGE_FIELDS if getattr(c, k) is not None
        )
        how = f"at {c.start:g} s" if c.ramp == 0 else f"from {c.start:g} s over {c.ramp:g} s"
        return f", changing {how} to {after}"

    plants = "; ".join(
        f"{p.name}: masses ×{p.mass_scale:g}, inertias ×{p.inertia_scale:g}, payload "
        f"{p.payload_mass:g} kg, friction ×{p.friction_scale:g}{changed(p)}"
        for p in defn.plants.values()
    )
    fr = ""
    if any(p.friction_scale > 0 for p in defn.plants.values()) and defn.robot.startswith("puma"):
        from ...models import puma560_friction

        f = puma560_friction(3 if "3dof" in defn.robot else 6)
        fr = (
            f"published PUMA 560 link-side friction at scale 1: viscous {vec(f.viscous)} "
            f"N·m·s/rad, Coulomb + {vec(f.coulomb_positive)} / − {vec(f.coulomb_negative)} N·m"
        )
    noise = "; ".join(f"{k}: std {vec(v)} N·m" for k, v in repro.noise_std.items())
    out = [
        (
            "units",
            "rad, rad/s, N·m; e = q_d − q; IAE and ITAE in rad·s summed over the joints; "
            "RMS error over all joints and samples; overshoot and rise time: the largest "
            "over the joints. The paper states no units, so only ratios compare.",
        ),
        (
            "robot",
            f"{defn.robot}: link-only dynamics (no rotor inertia); the controllers' model "
            "is the nominal robot",
        ),
        (
            "trajectory",
            f"ramp from {vec(r.start_deg)} to {vec(r.goal_deg)} deg over "
            f"{r.move_time:g} s from t = {r.t_start:g} s, then hold; "
            + (
                "q̈_d = 0 at the corners (Simulink ramp)"
                if r.blend == 0
                else f"parabolic corner blends of {r.blend:g} s"
            ),
        ),
        (
            "horizon",
            f"{defn.duration * repro.duration_scale:g} s"
            + (
                ""
                if repro.duration_scale == 1
                else f" (duration_scale {repro.duration_scale:g}: a quick check, not the "
                "reproduction's numbers)"
            ),
        ),
        (
            "sampling",
            f"digital control at T_s = {defn.sample_time * 1e3:g} ms with zero-order "
            f"hold, RK4 with {defn.substeps} step(s) per sample",
        ),
        ("plants", plants),
        (
            "disturbance",
            f"band-limited Gaussian torque noise at the plant input, std = "
            f"{defn.disturbance.level:.0%} of the RMS nominal torque along the "
            f"trajectory, held {defn.disturbance.correlation_time * 1e3:g} ms; each noisy "
            f"scenario runs over {defn.claims.noise_seeds} seeds ({defn.seed}, "
            f"{defn.seed + 1}, ...; the same for every controller), its figures show seed "
            f"{defn.seed}; {noise}",
        ),
        ("gains", _gains_text(repro, vec)),
        ("tuning", _tuning_text(defn)),
    ]
    if fr:
        out.insert(6, ("friction", fr))
    for key, p in repro.params.items():
        c = defn.controllers[key]
        if c.type == "fidlc":
            out.append(
                (
                    "FIDLC rules",
                    f"{p.get('sets_per_input')} sets per input over "
                    f"q ∈ {_ranges(p.get('q_range'))} rad, q̇ ∈ {_ranges(p.get('dq_range'))} "
                    "rad/s (the trajectory's working range plus margin), consequents from "
                    "the nominal model",
                )
            )
        if c.type == "aidlc":
            out.append(
                (
                    "AIDLC",
                    f"N̂_base = {p.get('base')}, {p.get('n_sets', 7)} sets on S_j, "
                    "θ(0) = 0, plain adaptation law (no projection, σ or dead zone) in the "
                    "test scenarios",
                )
            )
    return [{"name": k, "value": v} for k, v in out]


def _gains_text(repro: Reproduction, vec: Any) -> str:
    d = repro.definition
    des = repro.design
    text = (
        "every gain of every compared controller is tuned (below); search dimensions marked "
        f"×M̂_jj are drawn in acceleration units and scaled by M̂_jj = {vec(des.inertia)} "
        "kg·m² (the nominal diagonal averaged along the trajectory)"
    )
    if d.kp:
        text += (
            f"; shared gains kp = {vec(des.kp)} 1/s², kv = {vec(des.kv)} 1/s, "
            f"λ = {vec(des.lam)} 1/s, a = {vec(des.a)} N·m·s/rad for the controllers that "
            "take them"
        )
    return text


def _tuning_text(defn: Any) -> str:
    tun = defn.tuning
    sampler = {"latin-hypercube": "a scrambled Latin hypercube", "sobol": "a scrambled Sobol"}[
        tun.sampler
    ]
    stages = f"{tun.evaluations} points of {sampler} (scipy.stats.qmc, seed {tun.seed})"
    if tun.refine_evaluations:
        stages += (
            f", then {tun.refine_evaluations} more in a box {tun.refine_width:g} wide around "
            "the first stage's winner"
        )
    eff = tun.effort
    budget = (
        "no effort budget"
        if eff is None
        else f"within peak |τ| <= {eff.peak_torque:g} N·m and Σ|Δτ| <= {eff.torque_variation:g} N·m"
    )
    sc = tun.scenario
    return (
        f"one procedure for every controller: {stages}, the same count for all, minimising "
        f"total {tun.objective.upper()} {budget} on the tuning scenario (plant {sc.plant}, "
        f"{'with' if sc.disturbance else 'without'} noise, seed {sc.seed}, its own trajectory)"
    )


def _ranges(r: Any) -> str:
    if not isinstance(r, list):
        return str(r)
    return "[" + ", ".join(f"[{a:.2f}, {b:.2f}]" for a, b in r) + "]"


# ------------------------------------------------------------------------------------------
# tables
# ------------------------------------------------------------------------------------------


def _md_table(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def tables(res: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """Table 1 (RMS), Table 2 (IAE), Table 3 (overshoot, rise time): header + rows each; a
    noisy scenario's numbers are medians over its noise seeds (its rise time: the one run)."""
    main, role, seeds = res["main"], res["roles"], res.get("seeds", {})
    label = {k: v["label"] for k, v in res["controllers"].items()}
    others = [role[r] for r in ("smc", "idc_pid", "idc_pid_equivalent") if r in role]
    idc, fid, ada = role.get("idc"), role.get("fidlc"), role.get("aidlc")

    def g(s: str, k: str | None, m: str) -> float:
        return _get(main, s, k, m, None if m == "rise_time" else seeds)

    def r(s: str, a: str | None, b: str | None, m: str) -> float:
        """A/B: of the one run, or the median of the paired ratios over the seeds."""
        x, y = sample(main, seeds, s, a, m), sample(main, seeds, s, b, m)
        ratio = compare(x, y, res["claim_settings"])["ratio"]
        return float(ratio) if math.isfinite(ratio) else float("nan")

    def name(s: str, text: str | None = None) -> str:
        n = len(seeds.get(s, {}).get(ada or "", {}).get("seeds", []))
        return f"{text or s} (median of {n} seeds)" if n else (text or s)

    t1_header = [
        "condition",
        "plant",
        "paper IDC",
        "paper AIDLC",
        "paper AIDLC/IDC",
        "IDC",
        "AIDLC",
        "AIDLC/IDC",
        *([label[fid]] if fid else []),
        *[label[k] for k in others],
    ]
    t1 = []
    for cond, words in (("clean", "without noise"), ("noise", "with noise")):
        for plant, c, n in res["pairs"]:
            s = c if cond == "clean" else n
            pi, pa = PAPER["rms_error"][cond]["idc"], PAPER["rms_error"][cond]["aidlc"]
            ei, ea = g(s, idc, "rms_error"), g(s, ada, "rms_error")
            t1.append(
                [
                    name(s, words),
                    plant,
                    _fmt(pi),
                    _fmt(pa),
                    _fmt(pa / pi),
                    _fmt(ei),
                    _fmt(ea),
                    _fmt(r(s, ada, idc, "rms_error")),
                    *([_fmt(g(s, fid, "rms_error"))] if fid else []),
                    *[_fmt(g(s, k, "rms_error")) for k in others],
                ]
            )
    t2_header = [
        "scenario",
        "IDC",
        "FIDLC",
        "AIDLC",
        "FIDLC/IDC",
        "AIDLC/IDC",
        *[label[k] for k in others],
    ]
    pi = PAPER["iae"]
    t2 = [
        [
            "paper (Table 2)",
            _fmt(pi["idc"], 4),
            _fmt(pi["fidlc"]),
            _fmt(pi["aidlc"]),
            _fmt(pi["fidlc"] / pi["idc"], 2),
            _fmt(pi["aidlc"] / pi["idc"], 2),
            *["–" for _ in others],
        ]
    ]
    for s in main:
        ii, iff, ia = g(s, idc, "iae"), g(s, fid, "iae"), g(s, ada, "iae")
        t2.append(
            [
                name(s),
                _fmt(ii),
                _fmt(iff),
                _fmt(ia),
                _fmt(r(s, fid, idc, "iae"), 2),
                _fmt(r(s, ada, idc, "iae"), 2),
                *[_fmt(g(s, k, "iae")) for k in others],
            ]
        )
    t3_header = [
        "scenario",
        "overshoot IDC",
        "overshoot AIDLC",
        "rise time IDC [s]",
        "rise time AIDLC [s]",
        *[f"overshoot {label[k]}" for k in ([fid] if fid else []) + others],
    ]
    t3 = [
        [
            "paper, no disturbance",
            "1 %",
            "0 %",
            "about the same",
            "about the same",
            *["–" for _ in ([fid] if fid else []) + others],
        ],
        [
            "paper, with disturbance",
            "10 %",
            "0 %",
            "–",
            "–",
            *["–" for _ in ([fid] if fid else []) + others],
        ],
    ]
    for s in main:
        t3.append(
            [
                name(s),
                _pct(g(s, idc, "overshoot")),
                _pct(g(s, ada, "overshoot")),
                _fmt(g(s, idc, "rise_time")),
                _fmt(g(s, ada, "rise_time")),
                *[_pct(g(s, k, "overshoot")) for k in ([fid] if fid else []) + others],
            ]
        )
    return {
        "table1_rms": {"header": t1_header, "rows": t1},
        "table2_iae": {"header": t2_header, "rows": t2},
        "table3_overshoot_rise": {"header": t3_header, "rows": t3},
    }


def estimated_size(figures: int, dpi: int) -> int:
    """A generous estimate of the bytes a reproduction writes, for the free-space check.

    Measured on the shipped experiment at 100 dpi: 70–190 kB per figure and 0.82 MB for the
    report, the tables, ``results.json`` and the copy of the file; this allows about twice that.

    Parameters
    ----------
    figures : int
        Number of figures.
    dpi : int
        Their resolution (the size grows with its square).
    """
    return int(figures * 400e3 * (dpi / 100) ** 2 + 1.6e6)


def _write_csv(path: Path, header: Sequence[str], rows: Iterable[Sequence[Any]]) -> None:
    with atomic_open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for r in rows:
            w.writerow(["" if v is None else v for v in r])


def _json_safe(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_safe(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(float(x)) else None
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.ndarray):
        return _json_safe(x.tolist())
    return x


# ------------------------------------------------------------------------------------------
# the Markdown report
# ------------------------------------------------------------------------------------------


def _verdict(c: Mapping[str, Any]) -> str:
    if not c["determined"]:
        return "**undecided** (a number is undefined)"
    word = "**holds**" if c["holds"] else "**does not hold**"
    if c.get("construction"):
        word += f" — true by construction ({c['construction']}); not counted"
    return word


def _measured(m: Mapping[str, Any]) -> str:
    return ", ".join(f"{k} {_fmt(v)}" for k, v in m.items())


def _test(c: Mapping[str, Any]) -> str:
    """How a comparison was decided, in one line: the ratio (with its interval over seeds)
    and P(A lower), and the verdict."""
    if c["n"] == 1:
        return f"A/B {_fmt(c['ratio'])} (one run): {c['verdict']}"
    return (
        f"median A/B {_fmt(c['ratio'])} [{_fmt(c['ratio_low'])}, {_fmt(c['ratio_high'])}], "
        f"P(A lower) {_fmt(c['p_a_lower'], 2)} [{_fmt(c['p_low'], 2)}, {_fmt(c['p_high'], 2)}] "
        f"over {c['n']} seeds: {c['verdict']}"
    )


def _tests(c: Mapping[str, Any]) -> str:
    return "; ".join(_test(k) for k in c.get("comparisons", [])) or c.get("method", "")


def _params_of(res: Mapping[str, Any], key: str | None) -> dict[str, Any]:
    if key is None:
        return {}
    return dict(res["controllers"].get(key, {}).get("params") or {})


def _advantage_text(res: Mapping[str, Any]) -> list[str]:
    """Where AIDLC's advantage over IDC comes from, per scenario, from the numbers."""
    main, role, seeds = res["main"], res["roles"], res.get("seeds", {})
    settings = res["claim_settings"]
    if not {"idc", "aidlc", "idc_pid_equivalent"} <= set(role):
        return []
    lines = []
    eq = res["equivalent_pid"].get(role["aidlc"])
    if eq is not None:
        text = (
            f"- Near S = 0 the tuned adaptive law is stiffness and integral action: Kp_eq = "
            f"{_span(eq['kp'])} 1/s², Kv_eq = {_span(eq['kv'])} 1/s, Ki_eq = "
            f"{_span(eq['ki'])} 1/s³"
        )
        pid = _params_of(res, role.get("idc_pid"))
        idc = _params_of(res, role.get("idc"))
        if idc:
            text += (
                f", against the tuned IDC's kp = {_span(np.atleast_1d(idc['kp']))} 1/s², "
                f"kv = {_span(np.atleast_1d(idc['kv']))} 1/s"
            )
        if pid:
            text += (
                f" and the tuned IDC-PID's kp = {_span(np.atleast_1d(pid['kp']))} 1/s², "
                f"kv = {_span(np.atleast_1d(pid['kv']))} 1/s, ki = "
                f"{_span(np.atleast_1d(pid['ki']))} 1/s³"
            )
        grow = res.get("growing_gain", {}).get(role["aidlc"])
        if grow:
            ratio = np.asarray(grow["gain"]) / np.asarray(eq["a"])
            text += (
                f"; the second-order gain γd∫S² reaches {_span(ratio, 2)}× a_j by the end of "
                f"{grow['scenario']}"
            )
        lines.append(text + ".")
        check = res.get("budget_checks", {}).get(role["idc_pid_equivalent"])
        if check and check["within_budget"] is not None:
            lim: dict[str, float] = next(
                (v["limits"] for v in res["tuning"].values() if v["limits"]), {}
            )
            lines.append(
                f"- The PID equivalent is not tuned: on the tuning scenario its peak |τ| is "
                f"{_fmt(check['peak_torque'], 4)} N·m and its Σ|Δτ| "
                f"{_fmt(check['torque_variation'], 4)} N·m (budget {_fmt(lim.get('peak_torque'))}"
                f" and {_fmt(lim.get('torque_variation'))} N·m): "
                + ("within" if check["within_budget"] else "**outside**")
                + " the budget the tuned controllers had to meet."
            )
    for s in main:
        ia = sample(main, seeds, s, role["aidlc"], "iae")
        k_ai = compare(ia, sample(main, seeds, s, role["idc"], "iae"), settings, ("aidlc", "idc"))
        k_ae = compare(
            ia,
            sample(main, seeds, s, role["idc_pid_equivalent"], "iae"),
            settings,
            ("aidlc", "equivalent"),
        )
        if "undecided" in (k_ai["verdict"], k_ae["verdict"]):
            lines.append(f"- **{s}**: undecided (a number is undefined).")
            continue
        if k_ai["verdict"] != "aidlc lower":
            what = "AIDLC's IAE is not lower than IDC's beyond the margin and the noise"
        elif k_ae["verdict"] == "no difference":
            what = (
                "its advantage over IDC is what its linear PID equivalent also gives: the "
                "stiffness and integral action of the adaptive law near S = 0"
            )
        elif k_ae["verdict"] == "aidlc lower":
            what = (
                "it beats its linear PID equivalent too: beyond the PID action, the law's "
                "nonlinear part (the growing gain on S, the sets away from S = 0) adds to it"
            )
        else:
            what = (
                "its linear PID equivalent does even better: the advantage is the PID "
                "action, and the adaptive law's nonlinearity costs some of it"
            )
        lines.append(
            f"- **{s}**: IAE AIDLC/IDC = {_fmt(k_ai['ratio'], 2)}, AIDLC/PID-equivalent = "
            f"{_fmt(k_ae['ratio'], 2)}: {what}."
        )
    return lines


def _names(items: Sequence[str]) -> str:
    """ "a", "a and b", "a, b and c"."""
    items = list(items)
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def bottom_line(res: Mapping[str, Any]) -> str:
    """The report's opening paragraph: who has the lowest IAE in each scenario, AIDLC/IDC
    against the paper's ratio, and how many of the paper's claims hold, from the numbers.

    Parameters
    ----------
    res : mapping
        What :func:`collect` returns (``results.json``).
    """
    parts = []
    if res["duration_scale"] != 1:
        parts.append(
            f"Quick check (every horizon ×{res['duration_scale']:g}): these are not the "
            "reproduction's numbers."
        )
    best: dict[str, list[str]] = {}
    for scen, text in res.get("ranking", {}).items():
        if text:
            best.setdefault(text.split(" < ")[0], []).append(scen)
    if best:
        where = "; ".join(
            (f"{lead.replace(' ≈ ', ' and ')} (tied)" if " ≈ " in lead else lead)
            + f" on {_names(scens)}"
            for lead, scens in best.items()
        )
        lead_in = (
            "Of the tuned controllers (one procedure, one effort budget), the lowest total IAE is: "
        )
        parts.append(lead_in + where + ".")
    role, main, seeds = res["roles"], res["main"], res.get("seeds", {})
    if "aidlc" in role and "idc" in role:
        ratios = [
            compare(
                sample(main, seeds, scen, role["aidlc"], "iae"),
                sample(main, seeds, scen, role["idc"], "iae"),
                res["claim_settings"],
                ("aidlc", "idc"),
            )["ratio"]
            for scen in main
        ]
        paper = PAPER["iae"]["aidlc"] / PAPER["iae"]["idc"]
        parts.append(
            f"AIDLC/IDC total IAE is {_names([_fmt(r, 2) for r in ratios])} on "
            f"{_names(list(main))} (the paper: {paper:.2f})."
        )
    counted = [c for c in res["claims"] if not c.get("construction")]
    held = sum(bool(c["holds"]) for c in counted)
    text = f"{held} of the paper's {len(counted)} claims checked here hold"
    order = [c for c in counted if c["id"].startswith("iae_order")]
    if order:
        ok = sum(bool(c["holds"]) for c in order)
        text += (
            f"; its IAE ordering AIDLC < FIDLC < IDC holds in {ok or 'none'} of the "
            f"{len(order)} scenarios"
        )
    parts.append(text + ".")
    return "**Bottom line.** " + " ".join(parts)


def markdown(res: Mapping[str, Any], tabs: Mapping[str, Mapping[str, Any]]) -> str:
    """The report as Markdown (figures linked relatively)."""
    exp = res["experiment"]
    label = {k: v["label"] for k, v in res["controllers"].items()}
    figs = res["figures"]
    L: list[str] = []
    add = L.append

    def fig(key: str, caption: str) -> None:
        if key in figs:
            add(f"![{caption}]({figs[key]})\n")
            add(f"*{caption}*\n")

    add(f"# Reproduction of Piltan et al. (2011), Section 4 — `{exp['name']}`\n")
    add(bottom_line(res) + "\n")
    add(f"{exp['description']}\n")
    add(
        f"Experiment file: `{Path(exp['source']).name}` (copied to `experiment.toml` here). "
        f"Runtime {res['runtime_s']:.1f} s with {res['jobs']} worker(s).\n"
    )
    if res["duration_scale"] != 1:
        add(
            f"> **Quick check:** every horizon was scaled by {res['duration_scale']:g}. The numbers "
            "below are not the reproduction's; run with `--duration-scale 1`.\n"
        )

    claims = res["claims"]
    st = res["claim_settings"]
    add("## Summary\n")
    tun = res["tuning"]
    if tun:
        add(
            f"Every compared controller ({', '.join(v['label'] for v in tun.values())}) has all "
            f"of its gains tuned by one procedure, with {_counts(tun)} evaluations each and one "
            "effort budget (see Tuning). Total IAE ranking of the tuned controllers, best "
            f"first (`<`: lower beyond a {st['margin']:.0%} margin and, over the "
            f"{st['noise_seeds']} noise seeds of a noisy scenario, beyond the noise; `≈`: no "
            "difference):\n"
        )
        for s_name, text in res.get("ranking", {}).items():
            add(f"- **{s_name}**: {text}")
        add("")
    add("Which of the paper's claims hold:\n")
    for plant in dict.fromkeys(c["group"] for c in claims):
        cs = [c for c in claims if c["group"] == plant and not c.get("construction")]
        ok = [c for c in cs if c["holds"]]
        add(
            f"- **{plant} plant**: {len(ok)} of {len(cs)} claims hold"
            + (": " + "; ".join(c["text"] for c in ok) if ok else "")
            + "."
        )
    built = [c for c in claims if c.get("construction")]
    if built:
        add(
            f"- Not counted: {len({c['text'] for c in built})} claim(s) true by construction ("
            + "; ".join(dict.fromkeys(f"{c['text']}: {c['construction']}" for c in built))
            + ")."
        )
    add("")
    add(
        "Every verdict is a comparison of the measured numbers below (tolerances in "
        f"`[claims]`: ratios within a factor {st['ratio_factor']:g}, rise times within "
        f'{st["rise_time_tolerance"]:.0%}, "0 %" overshoot = at most '
        f"{st['zero_overshoot']:g} %). An ordering holds only beyond a practical margin of "
        f"{st['margin']:.0%}: on a noise-free scenario from its one run (which has no spread), "
        f"on a noisy one from the paired comparison over {st['noise_seeds']} noise seeds "
        f"(P(A lower) with its Wilson interval above ½ and the median paired ratio's bootstrap "
        f"interval beyond the margin, both at {st['confidence']:.0%}); a ratio matches the "
        "paper's when its whole interval lies within the factor. The paper gives no units, "
        "trajectory, gains or uncertainty, so its absolute numbers cannot be matched; its "
        "orderings and ratios can.\n"
    )

    add("## Assumptions\n")
    add("The paper leaves these open; each is a key of the experiment file.\n")
    for a in res["assumptions"]:
        add(f"- **{a['name']}**: {a['value']}")
    add("")

    add("## Table 1 — RMS error [rad]\n")
    t = tabs["table1_rms"]
    add(_md_table(t["header"], t["rows"]) + "\n")
    add("## Table 2 — IAE [rad·s, summed over the 3 joints]\n")
    t = tabs["table2_iae"]
    add(_md_table(t["header"], t["rows"]) + "\n")
    add("## Overshoot and rise time (text of Section 4)\n")
    add(
        "Overshoot: the largest over the joints, % of the move; rise time 10–90 % of the move, "
        f"the largest over the joints (on a noisy scenario from its run with seed {exp['seed']}"
        "). The rise time of a controller that tracks the ramp is the ramp's (0.8 × the move "
        "time): it says little about the controller.\n"
    )
    t = tabs["table3_overshoot_rise"]
    add(_md_table(t["header"], t["rows"]) + "\n")

    add("## Figures\n")
    fig("fig6_tracking", "Fig. 6 — tracking of joints 1–3 without disturbance")
    fig("fig7_tracking_disturbance", "Fig. 7 — tracking with disturbance")
    fig("fig8_error_disturbance", "Fig. 8 — tracking error with disturbance")
    fig("torque_disturbance", "Joint torque with disturbance")
    for k in figs:
        if k.endswith("_theta_lyapunov"):
            fig(
                k,
                f"{label.get(k.rsplit('_theta', 1)[0], 'AIDLC')}: adapted θ(t) (all joints and "
                "sets) and V(t) = ½SᵀM̂S + Σ|θ_j|²/(2γ_j), logged about θ* = 0, so its θ part "
                "measures parameter growth",
            )
    fig("error_pid_comparison", "AIDLC against IDC, the tuned IDC-PID and its PID equivalent")

    add("## The paper's claims, judged\n")
    add(
        "Measured: the one run of a noise-free scenario, medians over the seeds of a noisy "
        "one. Test: each comparison A/B of the claim (A the controller or condition claimed "
        "lower).\n"
    )
    for plant in dict.fromkeys(c["group"] for c in claims):
        add(f"### {plant} plant\n")
        add(
            _md_table(
                ["id", "claim", "paper", "measured", "test", "verdict"],
                [
                    [
                        f"`{c['id']}`",
                        c["text"],
                        c["paper"],
                        _measured(c["measured"]),
                        _tests(c),
                        _verdict(c),
                    ]
                    for c in claims
                    if c["group"] == plant
                ],
            )
            + "\n"
        )

    add("## Where the adaptive controller's advantage comes from\n")
    add(
        "Near S = 0 the adaptive law is a PID (docs/reproduction.md): with "
        "c_j = Σ_i ζ_ji(0)², K_j ≈ γ_j c_j ∫S_j dt, so per joint in acceleration units "
        "Kp_eq = (a_j λ_j + γ_j c_j)/M̂_jj, Kv_eq = λ_j + a_j/M̂_jj, Ki_eq = γ_j c_j λ_j/M̂_jj. "
        "A side study runs an IDC-PID with exactly these gains (not tuned, so not held to the "
        "effort budget; the report says whether it meets it).\n"
    )
    pid = _params_of(res, res["roles"].get("idc_pid"))
    idc_p = _params_of(res, res["roles"].get("idc"))
    for key, eq in res["equivalent_pid"].items():
        grow = res.get("growing_gain", {}).get(key, {})
        gscen, gval = grow.get("scenario"), grow.get("gain")
        rows = []
        for j in range(len(eq["kp"])):
            rows.append(
                [
                    j + 1,
                    _fmt(eq["inertia"][j]),
                    _fmt(eq["lam"][j]),
                    _fmt(eq["a"][j]),
                    _fmt(eq["gamma"][j]),
                    _fmt(eq["c"][j]),
                    _fmt(eq["d"][j]),
                    _fmt(eq["kp"][j]),
                    _fmt(eq["kv"][j]),
                    _fmt(eq["ki"][j]),
                    _fmt(_index(idc_p.get("kp"), j)),
                    _fmt(_index(idc_p.get("kv"), j)),
                    _fmt(_index(pid.get("kp"), j)),
                    _fmt(_index(pid.get("kv"), j)),
                    _fmt(_index(pid.get("ki"), j)),
                    _fmt(None if gval is None else gval[j]),
                ]
            )
        add(
            f"Equivalent PID of {label[key]} (γ, a in N·m units; Kp, Kv, Ki in acceleration "
            "units, comparable with IDC's):\n"
        )
        add(
            _md_table(
                [
                    "joint",
                    "M̂_jj [kg·m²]",
                    "λ [1/s]",
                    "a [N·m·s/rad]",
                    "γ",
                    "c",
                    "d",
                    "Kp_eq [1/s²]",
                    "Kv_eq [1/s]",
                    "Ki_eq [1/s³]",
                    "IDC kp",
                    "IDC kv",
                    "IDC-PID kp",
                    "IDC-PID kv",
                    "IDC-PID ki",
                    f"γ d ∫S² dt at the end of {gscen or '-'} [N·m·s/rad]",
                ],
                rows,
            )
            + "\n"
        )
        coup = res["design"]["coupling"]
        worst = int(np.argmax(coup))
        add(
            "The division by M̂_jj neglects the coupling of the joints: the PID acts through the "
            "full M̂, the adaptive term directly on each joint's torque. Along the trajectory "
            f"(M̂⁻¹)_jj·M̂_jj = ({', '.join(_fmt(c) for c in coup)}) (1 = uncoupled), so the "
            f"equivalence is coarsest for joint {worst + 1}.\n"
        )
        add(
            "To second order the law has one more term, γ_j d_j (∫S_j² dt) S_j with "
            "d_j = Σ_i ζ_ji'(0)²: a gain on S that only grows. It is not in the PID equivalent; "
            "the last column gives its size at the end of a run, to compare with a_j. Under "
            "persistent noise ∫S² grows without bound: the parameter drift of the plain law.\n"
        )
    adv = _advantage_text(res)
    if adv:
        add("\n".join(adv) + "\n")
    findings = res["findings"]
    scen = list(dict.fromkeys(f["group"] for f in findings))
    texts = list(dict.fromkeys(f["text"] for f in findings))
    rows = []
    for text in texts:
        row = [text]
        for s in scen:
            f = next((f for f in findings if f["text"] == text and f["group"] == s), None)
            row.append(
                "–" if f is None else f"`{f['id']}` {_verdict(f)} ({_measured(f['measured'])})"
            )
        rows.append(row)
    add(_md_table(["finding", *scen], rows) + "\n")

    add("## All metrics\n")
    add(
        f"One run per scenario; on a noisy scenario the run with seed {exp['seed']} (one of "
        "the seeds of the tables and claims). Time per call of the compiled law: the median "
        "and the range of repeated measurements after the run, each the mean over about "
        "0.5 ms of calls at the run's first state; the machine may run other jobs, which "
        "lengthen a measurement and never shorten one (the minimum is the closest to the "
        "law's own cost).\n"
    )
    for s, runs in res["main"].items():
        add(f"### {s}\n")
        rows = []
        order = [k for k in res["controllers"] if k in runs]  # the file's order
        head, counts = _timing_header(runs[k].get("controller_time") for k in order)
        for k in order:
            e = runs[k]
            tot = e["total"]
            rows.append(
                [
                    label[k] + ("" if e["completed"] else " (failed)"),
                    *[_fmt(tot.get(m)) for m, _ in _TABLE_METRICS],
                    _fmt_timing(e.get("controller_time"), counts),
                ]
            )
        add(_md_table(["controller", *[h for _, h in _TABLE_METRICS], head], rows) + "\n")
    rules = [
        (label[k], e["info"])
        for s, runs in res["main"].items()
        for k, e in runs.items()
        if "estimator_error" in e["info"]
    ]
    if rules:
        name, info = rules[0]
        err = info["estimator_error"]
        add(
            f"{name}: {info.get('n_rules')} rules; its estimate of N̂ has an RMS error of "
            f"{_fmt(err['rms'])} N·m ({_fmt(100 * err['relative_rms'])} % of N̂'s RMS) on random "
            "states of its ranges.\n"
        )

    add("## Tuning\n")
    tun = res["tuning"]
    if tun:
        add(
            "One procedure for every compared controller, over every one of its gains: "
            f"{_counts(tun)} evaluations of a seeded, scrambled space-filling design "
            "(scipy.stats.qmc; the first stage over the whole space, the second, if any, in a "
            "box around the first stage's winner), the same count for every controller, each "
            "point a run of the tuning scenario; the point with the lowest total IAE within the "
            "effort budget wins. The points of a controller run as one batch (one per fuzzy "
            "rule base). The tuning scenario is not a test scenario (another trajectory and "
            "noise seed). Evaluations: `tuning.csv`.\n"
        )
        lim = next((v["limits"] for v in tun.values() if v["limits"]), None)
        if lim:
            add(
                f"Effort budget, the same absolute limits for every controller: peak |τ| <= "
                f"{_fmt(lim['peak_torque'], 4)} N·m (any joint, any sample) and torque total "
                f"variation Σ|Δτ| <= {_fmt(lim['torque_variation'], 4)} N·m (summed over the "
                "joints). Points beyond it cannot win. *Binds*: how many evaluated points with a "
                "lower IAE than the winner's exceed each limit (a limit binds when that count "
                "is > 0).\n"
            )
        rows = []
        for v in tun.values():
            space = "; ".join(
                (
                    f"{d['name']} ∈ {d['choices']}"
                    if d["choices"]
                    else f"{d['name']} ∈ [{d['low']:g}, {d['high']:g}] {d['scale']}"
                )
                + (" ×M̂_jj" if d["times_inertia"] else "")
                for d in v["space"]
            )
            best = "; ".join(f"{p} = {_fmt_param(x)}" for p, x in v["best_params"].items())
            bind = v.get("binding", {})
            binds = ", ".join(f"{k} ({n})" for k, n in bind.items() if n) or "none"
            rows.append(
                [
                    v["label"],
                    space,
                    " + ".join(str(n) for n in v.get("stages", [v["budget"]])),
                    f"{v['feasible']} ({v['failed']} failed)",
                    best,
                    _fmt(v["best_objective"])
                    + ("" if v["feasible_found"] else " (no point within the budget)"),
                    f"{_fmt(v.get('best_peak_torque'), 4)} / "
                    f"{_fmt(v.get('best_torque_variation'), 4)}",
                    binds,
                    ", ".join(v["at_edge"]) or "–",
                ]
            )
        add(
            _md_table(
                [
                    "controller",
                    "search space",
                    "evaluations",
                    "within budget",
                    "best",
                    "tuning IAE",
                    "its peak |τ| / Σ|Δτ| [N·m]",
                    "binds",
                    "best at the edge of the space",
                ],
                rows,
            )
            + "\n"
        )
        fig(
            "tuning_tradeoff",
            "Tuning: every evaluated point's IAE against its peak torque, each controller's "
            "trade-off front (the best IAE at or below each peak torque), its winner (★) and the "
            "peak-torque limit (dashed)",
        )
        checks = res.get("budget_checks", {})
        if checks:
            rows = [
                [
                    c["label"],
                    _fmt(c["iae"]),
                    _fmt(c["peak_torque"], 4),
                    _fmt(c["torque_variation"], 4),
                    "–"
                    if c["within_budget"] is None
                    else ("yes" if c["within_budget"] else "**no**"),
                ]
                for c in checks.values()
            ]
            add("Controllers that are not tuned, on the tuning scenario:\n")
            add(
                _md_table(
                    ["controller", "IAE", "peak |τ| [N·m]", "Σ|Δτ| [N·m]", "within budget"],
                    rows,
                )
                + "\n"
            )

    bs = res.get("base_study")
    if bs:
        add("## AIDLC's inverse-dynamic-like part N̂_base\n")
        add(
            f"Every base on {', '.join(bs['scenarios'])}, with the gains tuned for the configured "
            f"default `{bs['default']}`. Criterion: {bs['criterion']}.\n"
        )
        head, counts = _timing_header(r.get("controller_time") for r in bs["rows"])
        rows = [
            [
                r["base"],
                *[_fmt(r["iae"][s]) for s in bs["scenarios"]],
                _fmt(r["iae_sum"]),
                _fmt_timing(r.get("controller_time"), counts),
            ]
            for r in bs["rows"]
        ]
        add(_md_table(["base", *[f"IAE {s}" for s in bs["scenarios"]], "sum", head], rows) + "\n")
        verdict = "meets" if bs["default_meets_criterion"] else "does **not** meet"
        add(
            f"Lowest IAE: `{bs['lowest']}`; equal within {bs['tie']:.0%}: "
            f"{', '.join(f'`{b}`' for b in bs['tied'])}; chosen: `{bs['chosen']}`. The "
            f"definition's base `{bs['default']}` {verdict} the criterion.\n"
        )

    sens = res.get("sensitivity")
    if sens:
        add("## Sensitivity\n")
        add(f"Horizon {sens['duration']:g} s. Total IAE [rad·s]; ordering from best to worst.\n")
        for sw in sens["sweeps"]:
            add(
                f"### {sw['name']} ({sw['parameter']} on the {sw['plant']} plant, "
                f"{'with' if sw['disturbance'] else 'without'} noise)\n"
            )
            rows = [
                [_fmt(r["value"]), *[_fmt(r["iae"][k]) for k in sens["controllers"]], r["ordering"]]
                for r in sw["rows"]
            ]
            add(
                _md_table(
                    [sw["parameter"], *[label[k] for k in sens["controllers"]], "ordering"], rows
                )
                + "\n"
            )
        fig("sensitivity", "Total IAE against model error, amplitude and friction")

    dr = res.get("drift")
    if dr:
        add("## Parameter drift of the adaptive law\n")
        add(
            f"{label[dr['controller']]} for {dr['duration']:g} s on the {dr['plant']} plant "
            f"{'with' if dr['disturbance'] else 'without'} noise.\n"
        )
        rows = [
            [
                r["variant"],
                ", ".join(f"{k} = {v}" for k, v in r["overrides"].items()) or "–",
                _fmt(r["iae"]),
                _fmt(r["rms_error_last_fifth"]),
                _fmt(r["theta_max_abs"]),
                _fmt(r["theta_final_max_abs"]),
                _fmt(r["torque_variation"]),
            ]
            for r in dr["rows"]
        ]
        add(
            _md_table(
                [
                    "law",
                    "safeguard",
                    "IAE [rad·s]",
                    "RMS e, last fifth [rad]",
                    "max |θ| [N·m]",
                    "final max |θ| [N·m]",
                    "τ TV [N·m]",
                ],
                rows,
            )
            + "\n"
        )
        fig("drift_theta", "max |θ|(t) with each safeguard")

    add("## Files\n")
    add(
        "`results.json` (every number), `metrics.csv`, `seeds.csv` (every run over the noise "
        "seeds), `table1_rms.csv`, `table2_iae.csv`, "
        "`table3_overshoot_rise.csv`, `claims.csv`, `tuning.csv`, `sensitivity.csv`, "
        "`drift.csv`, `base_study.csv`, `experiment.toml`, the figures above, and "
        "`gains_NAME.toml`, each tuned controller's parameters as a gains file "
        '(`armcontrol simulate --gains`, `gains = "FILE"` in an experiment file).\n'
    )
    return "\n".join(L)


def _counts(tun: Mapping[str, Any]) -> str:
    """The evaluation count of the tuning, e.g. "48 + 16" (one count if all agree)."""
    counts = {" + ".join(str(n) for n in v.get("stages", [v["budget"]])) for v in tun.values()}
    return ", ".join(sorted(counts))


def _index(x: Any, j: int) -> Any:
    if isinstance(x, list):
        return x[j] if j < len(x) else None
    return x


def _fmt_param(x: Any) -> str:
    if isinstance(x, list):
        return "(" + ", ".join(_fmt(v, 4) for v in x) + ")"
    if isinstance(x, float):
        return _fmt(x, 4)
    return str(x)


def _write_gains(repro: Reproduction) -> None:
    """``gains_KEY.toml`` for each tuned controller: the parameters of its test runs (the
    tuned gains with the fixed ones, "auto" ranges resolved), as ``armcontrol tune`` writes
    them, so that ``simulate --gains`` and other experiment files can reuse them."""
    from ..gainfile import write_gains

    defn = repro.definition
    for key, result in repro.tuning.items():
        if key not in repro.params:
            continue
        best = result.best_evaluation
        info = {
            "robot": defn.robot,
            "tuning": {
                "experiment": defn.name,
                "objective": result.objective,
                "best": best.objective,
                "peak_torque": best.peak_torque,
                "torque_variation": best.torque_variation,
                "evaluations": len(result.evaluations),
                "duration_scale": repro.duration_scale,
            },
        }
        comment = (
            f"{defn.controllers[key].label}: tuned by armcontrol reproduce ({defn.name})\n"
            f"use: armcontrol simulate --robot {defn.robot} --gains gains_{key}.toml"
        )
        write_gains(
            repro.out / f"gains_{key}.toml",
            defn.controllers[key].type,
            {k: v for k, v in _json_safe(repro.params[key]).items() if v is not None},
            info=info,
            comment=comment,
        )


def write_report(repro: Reproduction) -> dict[str, Any]:
    """Write ``report.md``, ``results.json`` and the CSV tables into ``repro.out``.

    Each file is written atomically (:func:`armcontrol._io.atomic_open`), the report last.

    Parameters
    ----------
    repro : Reproduction
        Everything the reproduction produced; its ``report`` is set to the results written.
    """
    out = repro.out
    res = collect(repro)
    tabs = tables(res)
    res["tables"] = tabs
    for name, t in tabs.items():
        _write_csv(out / f"{name}.csv", t["header"], t["rows"])
    rows = []
    for s, runs in res["main"].items():
        for k, e in runs.items():
            for m, v in e["total"].items():
                rows.append([s, k, m, "total", v])
            for m, vals in e["per_joint"].items():
                for j, v in enumerate(vals):
                    rows.append([s, k, m, j + 1, v])
            rows.append([s, k, "controller_time_mean", "total", e["controller_time_mean"]])
            for stat in ("median", "min", "max"):
                rows.append([s, k, f"controller_time_{stat}", "total", e["controller_time"][stat]])
    _write_csv(out / "metrics.csv", ["scenario", "controller", "metric", "joint", "value"], rows)
    _write_csv(
        out / "claims.csv",
        ["id", "group", "claim", "paper", "measured", "determined", "holds"],
        [
            [
                c["id"],
                c["group"],
                c["text"],
                c["paper"],
                json.dumps(c["measured"]),
                c["determined"],
                c["holds"],
            ]
            for c in res["claims"] + res["findings"]
        ],
    )
    _write_csv(
        out / "tuning.csv",
        [
            "controller",
            "index",
            "stage",
            "params",
            "objective",
            "completed",
            "peak_torque",
            "torque_variation",
            "violations",
            "feasible",
            "best",
        ],
        [
            [
                k,
                e["index"],
                e["stage"],
                json.dumps(e["params"]),
                e["objective"],
                e["completed"],
                e["peak_torque"],
                e["torque_variation"],
                " ".join(e["violations"]),
                e["feasible"],
                e["index"] == v["best_index"],
            ]
            for k, v in res["tuning"].items()
            for e in v["evaluations"]
        ],
    )
    _write_csv(
        out / "seeds.csv",
        ["scenario", "controller", "seed", "completed", "metric", "value"],
        [
            [s, k, seed, b["completed"][i], m, vals[i]]
            for s, row in res["seeds"].items()
            for k, b in row.items()
            for m, vals in b["total"].items()
            for i, seed in enumerate(b["seeds"])
        ],
    )
    if res["sensitivity"]:
        sens = res["sensitivity"]
        _write_csv(
            out / "sensitivity.csv",
            ["sweep", "parameter", "value", "controller", "iae"],
            [
                [sw["name"], sw["parameter"], r["value"], k, r["iae"][k]]
                for sw in sens["sweeps"]
                for r in sw["rows"]
                for k in sens["controllers"]
            ],
        )
    if res["drift"]:
        d = res["drift"]["rows"]
        keys = [
            "variant",
            "iae",
            "rms_error",
            "rms_error_last_fifth",
            "theta_max_abs",
            "theta_final_max_abs",
            "torque_variation",
        ]
        _write_csv(out / "drift.csv", keys, [[r[k] for k in keys] for r in d])
    if res["base_study"]:
        bs = res["base_study"]
        _write_csv(
            out / "base_study.csv",
            [
                "base",
                *bs["scenarios"],
                "iae_sum",
                "controller_time_mean",
                "controller_time_median",
                "controller_time_min",
                "controller_time_max",
            ],
            [
                [
                    r["base"],
                    *[r["iae"][s] for s in bs["scenarios"]],
                    r["iae_sum"],
                    r["controller_time_mean"],
                    *(r["controller_time"][x] for x in ("median", "min", "max")),
                ]
                for r in bs["rows"]
            ],
        )
    if repro.definition.text:
        suffix = Path(repro.definition.source).suffix or ".toml"
        atomic_write(out / f"experiment{suffix}", repro.definition.text)
    atomic_write(out / "results.json", json.dumps(_json_safe(res), indent=1))
    _write_gains(repro)
    # the report last: it links everything else
    atomic_write(out / "report.md", markdown(res, tabs))
    repro.report = res
    return res
