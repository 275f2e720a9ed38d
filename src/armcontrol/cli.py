"""Command line: ``armcontrol simulate`` and ``armcontrol reproduce``.

The CLI parses arguments and delegates; bad input is reported as one line naming the argument,
never as a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ArmControlError, SimulationError
from .references import REFERENCES

_EXIT_USAGE = 2


class _UsageError(Exception):
    pass


def _number(text: str) -> int | float:
    try:
        return int(text)
    except ValueError:
        return float(text)


def _value(text: str) -> Any:
    """Parse a parameter value: an integer or float, a comma list of numbers, a JSON array
    (e.g. ``[[-1, 1], [-0.5, 0.5]]``), true/false/none, or else a string."""
    stripped = text.strip()
    low = stripped.lower()
    if low in ("true", "false"):
        return low == "true"
    if low == "none":
        return None
    if stripped.startswith("["):
        try:
            return json.loads(stripped)
        except json.JSONDecodeError as exc:
            raise _UsageError(f"--param: {stripped!r} is not a valid JSON array: {exc}") from exc
    parts = [p.strip() for p in stripped.split(",")]
    try:
        nums = [_number(p) for p in parts]
    except ValueError:
        return stripped
    return nums[0] if len(nums) == 1 else nums


def _params(items: Sequence[str], arg: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items:
        if "=" not in item:
            raise _UsageError(f"{arg}: expected KEY=VALUE, got {item!r}")
        key, val = item.split("=", 1)
        out[key.strip().replace("-", "_")] = _value(val)
    return out


def _joint_vector(text: str, robot: Any, arg: str) -> np.ndarray:
    if text in robot.poses:
        return robot.poses[text].copy()
    if text == "zero":
        return np.zeros(robot.n_joints)
    val = _value(text)
    if isinstance(val, str) or val is None or isinstance(val, bool):
        raise _UsageError(
            f"{arg}: expected a number, a comma list of {robot.n_joints} numbers (rad) or a pose "
            f"name {sorted(robot.poses)}, got {text!r}"
        )
    arr = (
        np.broadcast_to(np.asarray(val, dtype=float), (robot.n_joints,))
        if np.ndim(val) == 0
        else np.asarray(val)
    )
    if arr.shape != (robot.n_joints,):
        raise _UsageError(f"{arg}: expected {robot.n_joints} values, got {len(np.atleast_1d(val))}")
    return np.array(arr, dtype=float)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="armcontrol", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser(
        "simulate", help="run one closed-loop simulation, print metrics, write figures"
    )
    s.add_argument("--robot", default="puma560-3dof", help="shipped robot name or path to a .urdf")
    s.add_argument("--controller", default="idc", help="registered controller name")
    s.add_argument(
        "--param",
        "-p",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="controller parameter, e.g. -p kp=100 -p kv=20 (lists: kp=100,80,60; arrays as JSON)",
    )
    s.add_argument("--reference", default="ramp", choices=sorted(REFERENCES))
    s.add_argument("--start", default="zero", help="start pose: name, number or comma list (rad)")
    s.add_argument("--goal", default="0.5", help="goal pose: name, number or comma list (rad)")
    s.add_argument("--move-time", type=float, default=2.0, help="ramp/quintic duration (s)")
    s.add_argument("--blend", type=float, default=0.0, help="ramp corner blend (s); 0 = q̈_d = 0")
    s.add_argument("--frequency", type=float, default=0.5, help="sinusoid frequency (Hz)")
    s.add_argument("--mass-scale", type=float, default=1.0, help="plant link masses × factor")
    s.add_argument("--inertia-scale", type=float, default=1.0, help="plant link inertias × factor")
    s.add_argument("--payload", type=float, default=0.0, help="plant payload at the last link (kg)")
    s.add_argument(
        "--friction", default="none", choices=["none", "puma"], help="plant-only joint friction"
    )
    s.add_argument(
        "--disturbance",
        type=float,
        default=0.0,
        help="torque noise std as a fraction of the nominal torque RMS (paper: 0.4)",
    )
    s.add_argument("--correlation-time", type=float, default=0.01, help="noise hold time (s)")
    s.add_argument("--duration", type=float, default=5.0, help="simulated time (s)")
    s.add_argument("--sample-time", type=float, default=1e-3, help="control period T_s (s)")
    s.add_argument(
        "--substeps",
        type=int,
        default=None,
        help="RK4 steps per T_s (default: the fewest that keep the plant's friction stable)",
    )
    s.add_argument(
        "--plant",
        default="builtin",
        choices=["builtin", "mujoco"],
        help="plant dynamics: built-in RK4 (Pinocchio) or MuJoCo (needs the extra)",
    )
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--out", default="results/simulate", help="output folder")
    s.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    s.add_argument(
        "--plot",
        action="store_true",
        help="also write tracking, error, torque (and signals) PNG figures",
    )

    r = sub.add_parser(
        "reproduce", help="reproduce the paper's Section 4 (figures, tables, report)"
    )
    r.add_argument(
        "experiment",
        nargs="?",
        default=None,
        help="experiment file (TOML/YAML); default: the shipped paper experiment",
    )
    r.add_argument("--out", default="results/reproduce", help="output folder")
    r.add_argument("--jobs", type=int, default=0, help="worker processes (0 = all cores)")
    r.add_argument(
        "--duration-scale",
        type=float,
        default=1.0,
        help="scale every horizon (e.g. 0.2 for a quick check)",
    )
    r.add_argument("--no-progress", action="store_true")
    return p


def _simulate(args: argparse.Namespace) -> int:
    from .controllers import make_controller
    from .disturbances import BandLimitedNoise
    from .metrics import compute_metrics
    from .models import load_robot
    from .references import make_reference
    from .simulation import make_plant, simulate

    nominal = load_robot(args.robot)
    n = nominal.n_joints
    start = _joint_vector(args.start, nominal, "--start")
    goal = _joint_vector(args.goal, nominal, "--goal")
    reference = make_reference(
        args.reference,
        start,
        goal,
        move_time=args.move_time,
        blend=args.blend,
        frequency=args.frequency,
    )
    end = reference.end_time
    if end is not None and np.isfinite(args.duration) and end > args.duration:
        print(
            f"note: the move ends at {end:g} s, after the {args.duration:g} s horizon "
            "(--move-time, --duration): the metrics are those of an unfinished move",
            file=sys.stderr,
        )
    if args.friction == "puma" and not (n in (3, 6) and nominal.name.startswith("puma")):
        raise _UsageError("--friction puma: only for the PUMA 560 robots")
    friction_scale = 1.0 if args.friction == "puma" else 0.0
    if args.plant == "mujoco" and friction_scale > 0:
        # the inertia repair is exact (docs/mujoco.md); MuJoCo's frictionloss is symmetric
        print("note: MuJoCo plant: Coulomb friction made symmetric (mean magnitude)")
    plant = make_plant(
        nominal,
        mass_scale=args.mass_scale,
        inertia_scale=args.inertia_scale,
        payload_mass=args.payload,
        friction_scale=friction_scale,
        engine="mujoco" if args.plant == "mujoco" else "builtin",
    )
    params = _params(args.param, "--param")
    try:
        controller = make_controller(args.controller, nominal, **params)
    except TypeError as exc:
        raise _UsageError(f"--param: {exc}") from exc
    disturbance = None
    if not np.isfinite(args.disturbance) or args.disturbance < 0:
        raise _UsageError(f"--disturbance must be a finite number >= 0, got {args.disturbance}")
    if args.disturbance > 0:
        disturbance = BandLimitedNoise.relative_to_nominal(
            nominal,
            reference,
            args.duration,
            level=args.disturbance,
            correlation_time=args.correlation_time,
            sample_time=args.sample_time,
        )
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise _UsageError(f"--out: cannot create {out}: {exc.strerror or exc}") from exc
    settings = {k: v for k, v in vars(args).items() if k != "command"}
    settings["controller_parameters"] = controller.parameters()
    settings["disturbance_std"] = None if disturbance is None else disturbance.std.tolist()
    try:
        result = simulate(
            plant,
            controller,
            reference,
            duration=args.duration,
            sample_time=args.sample_time,
            substeps=args.substeps,
            disturbance=disturbance,
            seed=args.seed,
            progress=not args.no_progress,
        )
    except SimulationError as exc:
        # Keep what was logged up to the failure, for diagnosis.
        if exc.result is not None and exc.result.tau.shape[0] > 0:
            settings["failed"] = str(exc)
            _write_run(out, exc.result, compute_metrics(exc.result), settings, plot=args.plot)
            print(f"wrote the log up to the failure to {out}/", file=sys.stderr)
        raise
    metrics = compute_metrics(result)
    print(f"{nominal.name}, {args.controller}, {args.duration:g} s, seed {args.seed}")
    print(metrics.table(nominal.joint_names))
    _write_run(out, result, metrics, settings, plot=args.plot)
    print(f"wrote {out}/")
    return 0


def _write_run(
    out: Path, result: Any, metrics: Any, settings: dict[str, Any], *, plot: bool
) -> None:
    result.to_npz(str(out / "run.npz"))
    (out / "settings.json").write_text(json.dumps(settings, indent=2))
    (out / "metrics.json").write_text(json.dumps(metrics.as_dict(), indent=2))
    if not plot:
        return
    from . import plotting  # Matplotlib only when figures are asked for

    figures = {
        "tracking": plotting.plot_tracking(result),
        "error": plotting.plot_error(result),
        "torque": plotting.plot_torque(result),
    }
    if any(k != "error" for k in result.signals):
        figures["signals"] = plotting.plot_signals(result)
    for name, fig in figures.items():
        fig.savefig(out / f"{name}.png", dpi=110)


def _reproduce(args: argparse.Namespace) -> int:
    from .experiments import run_experiment_file

    run_experiment_file(
        args.experiment,
        out=Path(args.out),
        jobs=args.jobs,
        duration_scale=args.duration_scale,
        progress=not args.no_progress,
    )
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``armcontrol`` command."""
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        if args.command == "simulate":
            return _simulate(args)
        return _reproduce(args)
    except OSError as exc:
        print(f"armcontrol {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except (_UsageError, ArmControlError, ValueError) as exc:
        if isinstance(exc, ArmControlError) and hasattr(exc, "result") and exc.result is not None:
            print(f"armcontrol: {exc}", file=sys.stderr)
            return 1
        print(f"armcontrol {args.command}: error: {exc}", file=sys.stderr)
        return _EXIT_USAGE


if __name__ == "__main__":
    raise SystemExit(main())
