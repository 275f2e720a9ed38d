"""Compare IDC and the adaptive fuzzy sliding controller on the uncertain 3-joint PUMA 560.

Run: ``python examples/quickstart.py [duration]`` (default 3 s).
"""

from __future__ import annotations

import sys

import armcontrol as ac


def main(duration: float = 3.0) -> dict[str, float]:
    nominal = ac.models.puma560_3dof()
    plant = ac.simulation.Plant(
        nominal.perturbed(mass_scale=1.2, payload_mass=1.0), ac.models.puma560_friction(3)
    )
    reference = ac.references.Ramp([0.0, 0.0, 0.0], [0.6, 0.5, -0.4], duration=0.5 * duration)
    noise = ac.disturbances.BandLimitedNoise.relative_to_nominal(
        nominal, reference, duration, level=0.4
    )
    iae = {}
    for name, params in {
        "idc": {"kp": 100.0, "kv": 20.0},
        "aidlc": {"lam": 10.0, "a": 20.0, "adaptation_rate": 50.0},
    }.items():
        controller = ac.controllers.make_controller(name, nominal, **params)
        result = ac.simulation.simulate(
            plant, controller, reference, duration=duration, disturbance=noise, seed=1
        )
        metrics = ac.metrics.compute_metrics(result)
        iae[name] = metrics.totals["iae"]
        print(f"{name:6s} IAE = {metrics.totals['iae']:.4f} rad·s")
    return iae


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 3.0)
