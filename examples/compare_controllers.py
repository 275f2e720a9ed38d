"""One seeded comparison of every controller on the uncertain 3-joint PUMA 560.

Run: ``python examples/compare_controllers.py [duration]`` (default 6 s). Prints, without and
with the paper's 40 % band-limited torque noise, IAE, RMS error and overshoot (totals over the
three joints), the cost of one controller call and the rule count.

Scenario: ramp from 0 to (0.6, 0.5, −0.4) rad in 2 s, then hold; plant masses and inertias
×1.2, a 1 kg payload, PUMA joint friction at 20 % of its published value (plant only);
noise held 10 ms; seed 1. Gains: IDC/FIDLC K_p = 100, K_v = 20; SMC/AIDLC λ = 10, A = 20
(so that their linear part near S = 0 is of the same order as IDC's on joint 2); SMC K = 20,
Φ = 0.05; AIDLC γ = 50, 7 sets on S ∈ [−1, 1]. FIDLC rules span the trajectory's range plus
a margin.
"""

from __future__ import annotations

import sys

import numpy as np

import armcontrol as ac

GOAL = np.array([0.6, 0.5, -0.4])
Q_RANGE = [[-0.3, 0.9], [-0.3, 0.8], [-0.7, 0.3]]
DQ_RANGE = [[-0.8, 0.8]] * 3

CONTROLLERS: dict[str, tuple[str, dict[str, object]]] = {
    "IDC": ("idc", {"kp": 100.0, "kv": 20.0}),
    "SMC": ("smc", {"lam": 10.0, "a": 20.0, "k": 20.0, "boundary_layer": 0.05}),
    "FIDLC": (
        "fidlc",
        {"kp": 100.0, "kv": 20.0, "sets_per_input": 5, "q_range": Q_RANGE, "dq_range": DQ_RANGE},
    ),
    **{
        f"AIDLC ({base})": (
            "aidlc",
            {
                "lam": 10.0,
                "a": 20.0,
                "adaptation_rate": 50.0,
                "base": base,
                **(
                    {"estimator_options": {"q_range": Q_RANGE, "dq_range": DQ_RANGE}}
                    if base == "fuzzy"
                    else {}
                ),
            },
        )
        for base in ("model", "fuzzy", "gravity", "none")
    },
}


def main(duration: float = 6.0) -> dict[str, dict[str, float]]:
    nominal = ac.models.puma560_3dof()
    plant = ac.simulation.Plant(
        nominal.perturbed(mass_scale=1.2, inertia_scale=1.2, payload_mass=1.0),
        ac.models.puma560_friction(3).scaled(0.2),
    )
    reference = ac.references.Ramp(np.zeros(3), GOAL, duration=2.0)
    noise = ac.disturbances.BandLimitedNoise.relative_to_nominal(
        nominal, reference, duration, level=0.4
    )
    rows: dict[str, dict[str, float]] = {}
    for label, (name, params) in CONTROLLERS.items():
        controller = ac.controllers.make_controller(name, nominal, **params)
        row: dict[str, float] = {"rules": float(getattr(controller, "n_rules", 0))}
        for tag, dist in (("clean", None), ("noisy", noise)):
            result = ac.simulation.simulate(
                plant, controller, reference, duration=duration, disturbance=dist, seed=1
            )
            m = ac.metrics.compute_metrics(result)
            row[f"iae_{tag}"] = m.totals["iae"]
            row[f"rms_{tag}"] = m.totals["rms_error"]
            row[f"os_{tag}"] = m.totals["overshoot"]
            row["us_per_call"] = 1e6 * float(np.median(result.controller_time))
        rows[label] = row
    header = (
        f"{'controller':<16}{'IAE':>9}{'RMS e':>10}{'OS %':>7}  |{'IAE':>9}{'RMS e':>10}"
        f"{'OS %':>7}  |{'µs/call':>9}{'rules':>7}"
    )
    print(f"{'':16}{'without disturbance':^26}  |{'with 40 % disturbance':^26}  |")
    print(header)
    for label, r in rows.items():
        print(
            f"{label:<16}{r['iae_clean']:9.4f}{r['rms_clean']:10.5f}{r['os_clean']:7.2f}  |"
            f"{r['iae_noisy']:9.4f}{r['rms_noisy']:10.5f}{r['os_noisy']:7.2f}  |"
            f"{r['us_per_call']:9.1f}{int(r['rules']):7d}"
        )
    return rows


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 6.0)
