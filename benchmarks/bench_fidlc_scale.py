"""FIDLC's estimators of N̂(q, q̇) against their size: the full grid and the decomposed one.

Run: ``python benchmarks/bench_fidlc_scale.py [--quick]`` (about 2 minutes; ``--quick`` skips
the largest grids). Needs example-robot-data for the UR5 (its installed URDF, loaded with
``armcontrol.models.from_urdf``).

For each estimator it prints the rule count, the consequent table (rules × n × 8 bytes), the
evaluations of the nominal N̂ its fit makes, the fit's wall time, the CPU time of one
evaluation by the compiled kernel the law uses (median of 5 timings; CPU time, since the
shared machine's wall clock includes waits for a core), and its error against N̂ at 4000
uniform random states in its ranges (seed 12345): RMS and maximum of |N̂_F − N̂| over all
joints, relative to the RMS of N̂, and the worst joint's RMS error relative to that joint's
RMS of N̂.

1. The 3-joint PUMA 560 over the reproduction's working ranges (the paper's ramp to
   (45°, 60°, −60°) in 2 s with the "auto" margins of ``[fuzzy_ranges]``): the full grid
   (m = 2 … 7) against the decomposed estimator (m = 3 … 9; K = 12 of the 15 pairs, and all).
2. The 6-joint UR5 around a working pose (q ± 0.55 rad about (0, −1.2, 1.4, −1.8, −1.57, 0)
   widened to the move below, q̇ ∈ ±1 rad/s): the full grid's size (fitted only for m = 2, 3),
   the decomposed estimator for m = 3 … 9 and K = 0, 12, 24 (the default), 66 (all) pairs.
3. The UR5's 1 s quintic move of all six joints (the test's) at 1 kHz under FIDLC with the
   default decomposed estimator and under IDC: tracking error and CPU time per closed-loop
   step (law, RK4 with four articulated-body passes, logging).
"""

from __future__ import annotations

import argparse
import importlib.metadata
import pathlib
import statistics
import time
from typing import Any

import numpy as np

from armcontrol.controllers import (
    DecomposedNonlinearEstimator,
    FuzzyInverseDynamicControl,
    FuzzyNonlinearEstimator,
    InverseDynamicControl,
)
from armcontrol.fuzzy import grid_fit_size
from armcontrol.fuzzy.kernels import sum_seconds_per_call
from armcontrol.models import Manipulator, from_urdf, puma560_3dof
from armcontrol.models.kernels import ChainDynamics
from armcontrol.references import Quintic
from armcontrol.simulation import Plant, simulate

N_TEST = 4000
TEST_SEED = 12345


def puma_ranges() -> tuple[np.ndarray, np.ndarray]:
    """The reproduction's "auto" ranges for its ramp: q over the move ± max(20 % of the span,
    5°); q̇ between 0 and the cruise speed ± max(50 % of the span, 0.2 rad/s)."""
    goal = np.deg2rad([45.0, 60.0, -60.0])
    lo, hi = np.minimum(0.0, goal), np.maximum(0.0, goal)
    margin = np.maximum(0.2 * (hi - lo), np.deg2rad(5.0))
    q_range = np.column_stack([lo - margin, hi + margin])
    speed = goal / 2.0
    vlo, vhi = np.minimum(0.0, speed), np.maximum(0.0, speed)
    vmargin = np.maximum(0.5 * (vhi - vlo), 0.2)
    return q_range, np.column_stack([vlo - vmargin, vhi + vmargin])


UR5_START = np.array([0.0, -1.2, 1.4, -1.8, -1.57, 0.0])
UR5_GOAL = UR5_START + np.array([0.4, -0.3, 0.3, 0.3, -0.3, 0.4])


def ur5() -> Manipulator | None:
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        return None
    path = pathlib.Path(
        str(
            dist.locate_file(
                "cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"
            )
        )
    )
    return from_urdf(path) if path.is_file() else None


def ur5_ranges() -> tuple[np.ndarray, np.ndarray]:
    q_range = np.column_stack(
        [np.minimum(UR5_START, UR5_GOAL) - 0.2, np.maximum(UR5_START, UR5_GOAL) + 0.2]
    )
    return q_range, np.array([[-1.0, 1.0]] * 6)


def measure(est: Any) -> dict[str, Any]:
    """Fit ``est`` and measure it (see the module docstring)."""
    size = est.size()
    t0 = time.perf_counter()
    est.fit()
    fit_s = time.perf_counter() - t0
    x = est.sample_states(N_TEST, TEST_SEED)
    n = est.model.n_joints
    y = ChainDynamics.from_model(est.model).nonlinear_effects(x[:, :n], x[:, n:])
    err = np.asarray(est.rule_base(x)) - y
    ref = float(np.sqrt(np.mean(y**2)))
    per_joint = np.sqrt(np.mean(err**2, axis=0)) / np.sqrt(np.mean(y**2, axis=0))
    packed = est.pack()
    call = statistics.median(
        sum_seconds_per_call(packed, x[0], budget=0.02, clock=time.process_time) for _ in range(5)
    )
    return {
        "rules": size.n_rules,
        "table": size.table_bytes,
        "evaluations": size.evaluations,
        "fit_s": fit_s,
        "call_us": call * 1e6,
        "rms": float(np.sqrt(np.mean(err**2))) / ref,
        "max": float(np.max(np.abs(err))) / ref,
        "worst_joint": float(per_joint.max()),
        "worst_index": int(per_joint.argmax()),
    }


def size_text(nbytes: float) -> str:
    for unit, scale in (("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if nbytes >= scale:
            return f"{nbytes / scale:.3g} {unit}"
    return f"{nbytes:.0f} B"


HEADER = (
    "| estimator | rules | table | N̂ evaluations | fit [s] | eval [µs] | RMS err / RMS N̂ "
    "| max err / RMS N̂ | worst joint RMS err |\n| --- | --- | --- | --- | --- | --- | --- "
    "| --- | --- |"
)


def row(label: str, r: dict[str, Any]) -> str:
    return (
        f"| {label} | {r['rules']:,} | {size_text(r['table'])} | {r['evaluations']:,} | "
        f"{r['fit_s']:.2f} | {r['call_us']:.2g} | {100 * r['rms']:.2f} % | "
        f"{100 * r['max']:.1f} % | {100 * r['worst_joint']:.0f} % (joint "
        f"{r['worst_index'] + 1}) |"
    )


def size_row(label: str, m: int, n: int) -> str:
    s = grid_fit_size(m, 2 * n, n)
    return (
        f"| {label} | {s.n_rules:,} | {size_text(s.table_bytes)} | {s.evaluations:,} | – | – "
        "| – | – | – |"
    )


def warm(model: Manipulator) -> None:
    """First calls of the compiled dynamics and kernels, so that no fit below times them."""
    for est in (FuzzyNonlinearEstimator(model, 2), DecomposedNonlinearEstimator(model, 2)):
        est.fit()
        sum_seconds_per_call(est.pack(), est.sample_states(1, 0)[0])


def rms_of_n(model: Manipulator, q_range: np.ndarray, dq_range: np.ndarray) -> str:
    """RMS of each joint's N̂ at the test states (N·m)."""
    est = DecomposedNonlinearEstimator(model, 2, q_range=q_range, dq_range=dq_range)
    x = est.sample_states(N_TEST, TEST_SEED)
    n = model.n_joints
    y = ChainDynamics.from_model(model).nonlinear_effects(x[:, :n], x[:, n:])
    return ", ".join(f"{v:.3g}" for v in np.sqrt(np.mean(y**2, axis=0)))


def puma_table(quick: bool) -> None:
    model = puma560_3dof()
    warm(model)
    q_range, dq_range = puma_ranges()
    print("\n## 3-joint PUMA 560, reproduction ranges\n")
    print(f"q_range = {np.round(q_range, 3).tolist()}, dq_range = {np.round(dq_range, 3).tolist()}")
    print(f"RMS of N̂ per joint: {rms_of_n(model, q_range, dq_range)} N·m\n")
    print(HEADER)
    for m in (2, 3, 4, 5) if quick else (2, 3, 4, 5, 6, 7):
        est = FuzzyNonlinearEstimator(model, m, q_range=q_range, dq_range=dq_range)
        print(row(f"grid, m = {m}", measure(est)), flush=True)
    for m in (3, 5, 7, 9):
        for per_joint, label in ((4, "K = 12"), (5, "all 15 pairs")):
            est = DecomposedNonlinearEstimator(
                model, m, q_range=q_range, dq_range=dq_range, pairs_per_joint=per_joint
            )
            print(row(f"decomposed, m = {m}, {label}", measure(est)), flush=True)


def ur5_table(model: Manipulator, quick: bool) -> None:
    warm(model)
    q_range, dq_range = ur5_ranges()
    print("\n## 6-joint UR5, working ranges\n")
    print(f"q_range = {np.round(q_range, 3).tolist()}, dq_range = ±1 rad/s")
    print(f"RMS of N̂ per joint: {rms_of_n(model, q_range, dq_range)} N·m\n")
    print(HEADER)
    for m in (2, 3):
        if quick and m == 3:
            print(size_row("grid, m = 3 (not fitted: --quick)", 3, 6))
            continue
        est = FuzzyNonlinearEstimator(model, m, q_range=q_range, dq_range=dq_range)
        print(row(f"grid, m = {m}", measure(est)), flush=True)
    print(size_row("grid, m = 4 (fits 1 GiB, not fitted here)", 4, 6))
    print(size_row("grid, m = 5 (refused)", 5, 6))
    for m in (3, 5, 7, 9):
        for per_joint in (0, 2, 4, 11):
            if quick and m == 9 and per_joint != 4:
                continue
            est = DecomposedNonlinearEstimator(
                model, m, q_range=q_range, dq_range=dq_range, pairs_per_joint=per_joint
            )
            k = est.max_pairs
            label = f"decomposed, m = {m}, K = {k}" + (" (all)" if k == 66 else "")
            print(row(label, measure(est)), flush=True)


def ur5_move(model: Manipulator) -> None:
    q_range, dq_range = ur5_ranges()
    ref = Quintic(UR5_START, UR5_GOAL, duration=1.0)
    print("\n## UR5, 1 s quintic move, 1.3 s at 1 kHz on the nominal plant\n")
    print(
        "| controller | rules | max abs(e) [rad] | RMS e [rad] | final max abs(e) [rad] "
        "| CPU per step |"
    )
    print("| --- | --- | --- | --- | --- | --- |")
    ctrls: list[tuple[str, Any]] = [
        (
            "FIDLC, decomposed (m = 5, K = 24)",
            FuzzyInverseDynamicControl(
                model, estimator="decomposed", q_range=q_range, dq_range=dq_range
            ),
        ),
        ("IDC (exact N̂)", InverseDynamicControl(model)),
    ]
    notes: list[str] = []
    for label, ctrl in ctrls:
        simulate(Plant(model), ctrl, ref, duration=0.05)  # warm
        times = []
        for _ in range(3):
            t0 = time.process_time()
            res = simulate(Plant(model), ctrl, ref, duration=1.3)
            times.append(time.process_time() - t0)
        e = res.error
        rules = getattr(ctrl, "n_rules", "–")
        if isinstance(ctrl, FuzzyInverseDynamicControl):
            q, dq = res.q[:-1], res.dq[:-1]
            n_true = ChainDynamics.from_model(model).nonlinear_effects(q, dq)
            along = np.abs(res.signals["nonlinear_estimate"] - n_true).max()
            held = ctrl.estimator.approximation_error(n_samples=2000)["max_abs"]
            notes.append(
                f"estimate error along the FIDLC run at most {along:.2g} N·m; the estimator's "
                f"held-out maximum over its ranges (2000 states) {held:.2g} N·m"
            )
        print(
            f"| {label} | {rules} | {np.abs(e).max():.2g} | {np.sqrt(np.mean(e**2)):.2g} | "
            f"{np.abs(e[-1]).max():.2g} | {statistics.median(times) / 1300 * 1e6:.3g} µs |"
        )
    for note in notes:
        print(f"\n{note}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="skip the largest grids")
    args = parser.parse_args()
    puma_table(args.quick)
    model = ur5()
    if model is None:
        print("\nexample-robot-data is not installed: no UR5 tables")
        return
    ur5_table(model, args.quick)
    ur5_move(model)


if __name__ == "__main__":
    main()
