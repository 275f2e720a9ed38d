"""A move of the UR5 (a URDF arm from example-robot-data) with IDC and AIDLC.

Run: ``python examples/ur5_move.py [--out DIR] [--duration SECONDS]`` (defaults
``results/examples/ur5`` and 2.5 s; needs ``pip install -e '.[docs]'`` for the UR5's files).
Prints the inertias and gains, a metrics line per controller and AIDLC's full metrics table,
and writes the figure ``error.png`` (each joint's tracking error under both controllers) into
``DIR``.

The arm is the UR5 of the installed ``example-robot-data`` package, read from its URDF file by
:func:`armcontrol.models.from_urdf` (six revolute joints, gravity along −z of the base). The
move is a quintic of 1.5 s from the "elbow up" pose, then a hold. The plant's links are 20 %
heavier than the controllers' model and it carries a 1 kg payload; the torque noise is 20 %
of the nominal torque's RMS per joint, held 10 ms, seed 1.

Gains: IDC's K_p = 100 1/s², K_v = 20 1/s act on accelerations (τ = M̂(q̈_d + K_v ė + K_p e)
+ N̂), so the same values suit every joint. AIDLC's A (N·m·s/rad) and adaptation rate γ
(N·m/rad) act on torques, and the UR5's joint inertias span two orders of magnitude
(M̂_11 ≈ 1.4 kg·m², M̂_66 ≈ 0.017 kg·m²), so they are scaled by M̂_jj averaged along the move:
Λ and A/M̂_jj are matched to IDC's PD (both 10 1/s, see
:func:`armcontrol.experiments.match_sliding_gains`) and γ_j = 50 M̂_jj.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import pathlib

import numpy as np

import armcontrol as ac
from armcontrol.experiments import match_sliding_gains

UR5_URDF = "ur_description/urdf/ur5_robot.urdf"
START = np.array([0.0, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0.0])
GOAL = START + np.array([0.6, 0.4, -0.5, 0.3, 0.4, 0.5])
MOVE_TIME = 1.5


def ur5_urdf() -> pathlib.Path:
    """The UR5's URDF file in the installed example-robot-data package."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        raise SystemExit(
            "this example needs the example-robot-data package: pip install -e '.[docs]'"
        ) from None
    path = pathlib.Path(
        str(dist.locate_file(f"cmeel.prefix/share/example-robot-data/robots/{UR5_URDF}"))
    )
    if not path.is_file():
        raise SystemExit(f"example-robot-data {dist.version} has no {UR5_URDF} (looked in {path})")
    return path


def inertia_along(model: ac.models.Manipulator, reference: ac.references.Reference) -> np.ndarray:
    """diag M̂(q_d(t)) averaged over the move (31 instants), kg·m²."""
    q_d, _, _ = reference.evaluate(np.linspace(0.0, MOVE_TIME, 31))
    return np.mean([np.diag(model.mass_matrix(q)) for q in q_d], axis=0)


def main(out: pathlib.Path, duration: float = 2.5) -> dict[str, float]:
    urdf = ur5_urdf()
    nominal = ac.models.from_urdf(urdf)
    plant = ac.simulation.Plant(nominal.perturbed(mass_scale=1.2, payload_mass=1.0))
    reference = ac.references.Quintic(START, GOAL, duration=MOVE_TIME)
    noise = ac.disturbances.BandLimitedNoise.relative_to_nominal(
        nominal, reference, duration, level=0.2
    )

    inertia = inertia_along(nominal, reference)
    lam, a = match_sliding_gains(100.0, 20.0, inertia)
    controllers = {
        "idc": {"kp": 100.0, "kv": 20.0},
        "aidlc": {"lam": lam, "a": a, "adaptation_rate": 50.0 * inertia},
    }
    np.set_printoptions(precision=3, suppress=True)
    print(f"{nominal.name}: {nominal.n_joints} joints from {urdf}")
    print(f"M̂_jj along the move [kg·m²]: {inertia}")
    print(f"AIDLC: Λ = {lam} 1/s, A = {a} N·m·s/rad, γ = {50.0 * inertia} N·m/rad")

    out.mkdir(parents=True, exist_ok=True)
    results: dict[str, ac.simulation.SimulationResult] = {}
    iae: dict[str, float] = {}
    for name, params in controllers.items():
        controller = ac.controllers.make_controller(name, nominal, **params)
        result = ac.simulation.simulate(
            plant, controller, reference, duration=duration, disturbance=noise, seed=1
        )
        metrics = ac.metrics.compute_metrics(result)
        totals = metrics.totals
        results[name.upper()] = result
        iae[name] = totals["iae"]
        print(
            f"{name:6s} IAE = {totals['iae']:.4f} rad·s, RMS error = {totals['rms_error']:.4f} "
            f"rad, overshoot = {totals['overshoot']:.2f} %, peak torque = "
            f"{totals['peak_torque']:.1f} N·m"
        )
    print(f"\n{name.upper()} joint by joint:\n{metrics.table(legend=False)}")
    figure = ac.plotting.plot_error(results, title="UR5, quintic move: tracking error")
    figure.savefig(out / "error.png", dpi=80)
    print(f"wrote {out / 'error.png'}")
    return iae


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("results/examples/ur5"))
    parser.add_argument("--duration", type=float, default=2.5, help="simulated seconds")
    args = parser.parse_args()
    main(args.out, args.duration)
