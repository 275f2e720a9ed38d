"""Command line: ``armcontrol simulate``, ``tune``, ``reproduce``, ``montecarlo``, ``list``,
``describe``.

The CLI parses arguments and delegates; bad input is reported as one line naming the argument
(and, for a misspelt name, the closest valid ones), never as a traceback. ``list`` and
``describe`` read the registries and the constructors' docstrings, so what they print is what
the code accepts.
"""

from __future__ import annotations

import argparse
import gc
import importlib.metadata
import importlib.util
import inspect
import json
import os
import re
import signal
import sys
import textwrap
import threading
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from ._docstrings import constructor_parameters
from ._io import (
    MARKER,
    atomic_open,
    atomic_write,
    check_folder,
    finish_folder,
    prepare_folder,
    remove_unfinished,
)
from ._names import did_you_mean, unknown_name
from .controllers import CONTROLLERS
from .errors import ArmControlError, OutputError, SimulationError
from .models import ROBOTS
from .references import REFERENCES
from .simulation import PLANT_ENGINES

_EXIT_USAGE = 2
_REPLACE_HELP = "replace the earlier result in --out (else a folder that holds one is refused)"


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


#: What ``armcontrol list`` lists.
_KINDS = ("robots", "controllers", "references", "plants")


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows each option's default, unless it has none to show or its help says it already."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        nothing = action.default is None or action.default is False or action.default == []
        if nothing or action.default is argparse.SUPPRESS or "default" in text:
            return text
        return super()._get_help_string(action)


def _version() -> str:
    try:
        return importlib.metadata.version("armcontrol")
    except importlib.metadata.PackageNotFoundError:  # run from a source tree
        from . import __version__

        return __version__


def _name(what: str, valid: Sequence[str], urdf: bool = False) -> Any:
    """An argparse ``type`` that accepts a name of ``valid`` (or a .urdf path if ``urdf``) and
    otherwise lists the valid names with the closest ones."""

    def check(text: str) -> str:
        if text in valid or (urdf and text.lower().endswith(".urdf")):
            return text
        if urdf:
            raise argparse.ArgumentTypeError(
                f"unknown {what} {text!r}; valid: {', '.join(valid)} or a path to a .urdf file"
                f"{did_you_mean(text, valid)}"
            )
        raise argparse.ArgumentTypeError(unknown_name(what, text, valid))

    check.__name__ = what  # argparse names the type in some messages
    return check


def _add_robot_arguments(s: argparse.ArgumentParser) -> None:
    s.add_argument(
        "--robot",
        default="puma560-3dof",
        type=_name("robot", list(ROBOTS), urdf=True),
        help=f"shipped robot ({', '.join(ROBOTS)}) or path to a .urdf file",
    )
    s.add_argument(
        "--lock",
        action="append",
        default=[],
        metavar="JOINT=VALUE",
        help="lock a joint at a value (rad or m), e.g. --lock panda_finger_joint1=0 (repeatable)",
    )
    s.add_argument(
        "--tip",
        default=None,
        metavar="LINK",
        help="URDF tree: keep the chain from the base to LINK; other branches ride as rigid loads",
    )


def _add_gain_arguments(s: argparse.ArgumentParser) -> None:
    s.add_argument(
        "--param",
        "-p",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="controller parameter, e.g. -p kp=100 -p kv=20 (lists: kp=100,80,60; arrays as "
        "JSON); the gains not given are suggested for the arm and the move (--bandwidth), the "
        "other parameters keep the defaults that 'armcontrol describe CONTROLLER' shows",
    )
    s.add_argument(
        "--bandwidth",
        type=float,
        default=10.0,
        help="rad/s: the gains not given place the linearised poles at -bandwidth, with "
        "torque-level gains scaled by each joint's inertia along the move "
        "(armcontrol.controllers.suggest_gains)",
    )


def _add_scenario_arguments(
    s: argparse.ArgumentParser,
    *,
    mass_scale: float = 1.0,
    inertia_scale: float = 1.0,
    payload: float = 0.0,
    disturbance: float = 0.0,
) -> None:
    """The move, the plant and the noise: the options ``simulate`` and ``tune`` share."""
    s.add_argument(
        "--reference",
        default="ramp",
        type=_name("reference", list(REFERENCES)),
        help=f"desired trajectory ({', '.join(REFERENCES)})",
    )
    s.add_argument("--start", default="zero", help="start pose: name, number or comma list (rad)")
    s.add_argument("--goal", default="0.5", help="goal pose: name, number or comma list (rad)")
    s.add_argument("--move-time", type=float, default=2.0, help="ramp/quintic duration (s)")
    s.add_argument("--blend", type=float, default=0.0, help="ramp corner blend (s); 0 = q̈_d = 0")
    s.add_argument("--frequency", type=float, default=0.5, help="sinusoid frequency (Hz)")
    s.add_argument(
        "--mass-scale", type=float, default=mass_scale, help="plant link masses × factor"
    )
    s.add_argument(
        "--inertia-scale", type=float, default=inertia_scale, help="plant link inertias × factor"
    )
    s.add_argument(
        "--payload", type=float, default=payload, help="plant payload at the last link (kg)"
    )
    s.add_argument(
        "--friction", default="none", choices=["none", "puma"], help="plant-only joint friction"
    )
    s.add_argument(
        "--disturbance",
        type=float,
        default=disturbance,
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
    s.add_argument("--seed", type=int, default=0, help="seed of every random number of the run")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="armcontrol",
        description="Nonlinear, adaptive and fuzzy control of robot manipulators.",
        epilog="armcontrol list shows the robots, controllers, references and plants; "
        "armcontrol describe CONTROLLER shows a controller's parameters.",
        formatter_class=_HelpFormatter,
    )
    p.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    s = sub.add_parser(
        "simulate",
        help="run one closed-loop simulation, print metrics, write figures",
        formatter_class=_HelpFormatter,
    )
    _add_robot_arguments(s)
    s.add_argument(
        "--controller",
        default=None,
        type=_name("controller", list(CONTROLLERS)),
        help=f"controller ({', '.join(CONTROLLERS)}; default: the --gains file's, else idc); "
        "'armcontrol describe NAME' lists its parameters",
    )
    _add_gain_arguments(s)
    s.add_argument(
        "--gains",
        default=None,
        metavar="FILE",
        help="a gains file written by 'armcontrol tune' (-p overrides its values)",
    )
    _add_scenario_arguments(s)
    s.add_argument(
        "--plant",
        default="builtin",
        type=_name("plant", list(PLANT_ENGINES)),
        help="plant dynamics: built-in RK4 (Pinocchio) or MuJoCo (needs the extra)",
    )
    s.add_argument("--out", default="results/simulate", help="output folder")
    s.add_argument("--replace", action="store_true", help=_REPLACE_HELP)
    s.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    s.add_argument(
        "--plot",
        action="store_true",
        help="also write tracking, error, torque (and signals) PNG figures",
    )

    t = sub.add_parser(
        "tune",
        help="tune a controller's gains on any robot within an effort budget; write a gains file",
        description="Run the reproduction's tuning procedure (one space-filling design over all "
        "of the controller's gains, judged by total IAE within an effort budget) on the scenario "
        "the options describe, and write the winner as a gains file for 'simulate --gains' and "
        "experiment files. The budget follows the reproduction's rule: twice the peak torque and "
        "five times the torque variation of an IDC with kp = 400, kv = 40 on the same scenario.",
        formatter_class=_HelpFormatter,
    )
    _add_robot_arguments(t)
    t.add_argument(
        "--controller",
        required=True,
        help="a controller of the --settings file ([controllers.NAME]: idc, idc_pid, fidlc, "
        "smc, aidlc in the shipped one), whose search space is used",
    )
    t.add_argument(
        "--settings",
        default=None,
        metavar="FILE",
        help="experiment file whose [controllers.NAME.tune] space and [tuning] procedure are "
        "used (default: the reproduction's paper.toml)",
    )
    t.add_argument(
        "--param",
        "-p",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a fixed controller parameter (one that is not searched), e.g. -p n_sets=5",
    )
    t.add_argument(
        "--evaluations",
        type=int,
        default=None,
        help="points of the design's first stage (default: the settings file's, 96)",
    )
    t.add_argument(
        "--refine-evaluations",
        type=int,
        default=None,
        help="points of its second stage (default: the settings file's, 32)",
    )
    # the reproduction's kind of tuning scenario: an uncertain plant with the 40 % noise
    _add_scenario_arguments(t, mass_scale=1.2, inertia_scale=1.2, payload=1.0, disturbance=0.4)
    t.add_argument("--out", default="gains.toml", help="the gains file to write")
    t.add_argument("--replace", action="store_true", help="overwrite an existing gains file")

    r = sub.add_parser(
        "reproduce",
        help="reproduce the paper's Section 4 (figures, tables, report)",
        formatter_class=_HelpFormatter,
    )
    r.add_argument(
        "experiment",
        nargs="?",
        default=None,
        help="experiment file (TOML/YAML); default: the shipped paper experiment",
    )
    r.add_argument("--out", default="results/reproduce", help="output folder")
    r.add_argument("--replace", action="store_true", help=_REPLACE_HELP)
    r.add_argument("--jobs", type=int, default=0, help="worker processes (0 = all cores)")
    r.add_argument(
        "--duration-scale",
        type=float,
        default=1.0,
        help="scale every horizon (e.g. 0.2 for a quick check)",
    )
    r.add_argument("--no-progress", action="store_true", help="hide the progress bars")

    ls = sub.add_parser(
        "list",
        help="list the robots, controllers, references and plant engines",
        formatter_class=_HelpFormatter,
    )
    ls.add_argument("kind", nargs="?", choices=_KINDS, help="list only this kind (default: all)")

    d = sub.add_parser(
        "describe",
        help="a controller's parameters: default, unit and meaning",
        formatter_class=_HelpFormatter,
    )
    d.add_argument(
        "controller", type=_name("controller", list(CONTROLLERS)), help="controller name"
    )

    m = sub.add_parser(
        "montecarlo",
        help="run every controller on N uncertain plants (paired), with statistics and a report",
        formatter_class=_HelpFormatter,
    )
    m.add_argument(
        "experiment",
        nargs="?",
        default=None,
        help="Monte Carlo file (TOML/YAML); default: the shipped PUMA 560 study",
    )
    m.add_argument("--out", default="results/montecarlo", help="output folder")
    m.add_argument(
        "--plants", type=int, default=None, help="number of plants (default: the file's)"
    )
    m.add_argument(
        "--chunk-size", type=int, default=None, help="plants per task (default: the file's)"
    )
    m.add_argument("--jobs", type=int, default=0, help="local worker processes (0 = all cores)")
    m.add_argument(
        "--scheduler", default=None, help="address of a Dask scheduler, e.g. tcp://host:8786"
    )
    m.add_argument(
        "--dask-workers",
        type=int,
        default=None,
        help="run on a local Dask cluster of this many worker processes",
    )
    m.add_argument("--resume", action="store_true", help="continue an interrupted run in --out")
    m.add_argument("--replace", action="store_true", help=_REPLACE_HELP)
    m.add_argument("--no-figures", action="store_true", help="tables and report only")
    m.add_argument("--no-progress", action="store_true", help="hide the progress bars")
    return p


def _summary(obj: Any, width: int = 80) -> str:
    """The first sentence of ``obj``'s docstring, without reST markup."""
    first = (inspect.getdoc(obj) or "").split("\n\n")[0]
    text = re.sub(r":\w+:`~?([^`]+)`", r"\1", " ".join(first.split())).replace("``", "")
    if len(text) > width and " (" in text:
        text = text.split(" (")[0] + "."
    return text


def _list(args: argparse.Namespace) -> int:
    kinds = [args.kind] if args.kind else list(_KINDS)
    blocks: list[tuple[str, list[tuple[str, str]]]] = []
    if "robots" in kinds:
        rows = []
        for name, build in ROBOTS.items():
            rows.append((name, f"{build().n_joints} joints. {_summary(build)}"))
        blocks.append(("robots (--robot NAME, or a path to a .urdf file)", rows))
    if "controllers" in kinds:
        rows = [(name, _summary(cls)) for name, cls in CONTROLLERS.items()]
        blocks.append(("controllers (--controller NAME; 'armcontrol describe NAME')", rows))
    if "references" in kinds:
        rows = [(name, _summary(cls)) for name, cls in REFERENCES.items()]
        blocks.append(("references (--reference NAME)", rows))
    if "plants" in kinds:
        rows = []
        for name, what in PLANT_ENGINES.items():
            if name == "mujoco" and importlib.util.find_spec("mujoco") is None:
                what += " [not installed: pip install 'armcontrol[mujoco]']"
            rows.append((name, what))
        blocks.append(("plants (--plant NAME)", rows))
    for i, (heading, rows) in enumerate(blocks):
        width = max(len(name) for name, _ in rows) + 2
        print(("\n" if i else "") + heading + ":")
        for name, text in rows:
            lines = textwrap.wrap(text, 98 - width) or [""]
            print(f"  {name:<{width}}{lines[0]}")
            for line in lines[1:]:
                print(" " * (width + 2) + line)
    return 0


def _describe(args: argparse.Namespace) -> int:
    cls = CONTROLLERS[args.controller]
    print(f"{args.controller}: {cls.__name__} ({cls.__module__})")
    print(textwrap.fill(_summary(cls, width=10**6), 98))
    print()
    how = (
        f"Parameters, set with armcontrol simulate --controller {args.controller} "
        "-p NAME=VALUE (per-joint values as a comma list, e.g. 100,80,60; arrays as JSON) or "
        f"from Python as CONTROLLERS[{args.controller!r}](model, NAME=VALUE, ...), where model "
        "is the nominal robot (--robot). The gains not given are, in simulate, suggested "
        "for the arm and the move at --bandwidth (default 10 rad/s; "
        "armcontrol.controllers.suggest_gains) and, in Python, the defaults below. Units in [ ]:"
    )
    print(textwrap.fill(how, 98))
    for param in constructor_parameters(cls, skip=("self", "model")):
        default = "(required)" if param.required else repr(param.default)
        doc = param.doc
        unit = f"  [{doc.unit}]" if doc is not None and doc.unit else ""
        print(f"\n  {param.name} = {default}{unit}")
        if doc is None:
            print("      (not documented)")
            continue
        if doc.type:
            print(f"      {doc.type}")
        text = re.sub(
            r":\w+:`~?([\w.]+)`", lambda m: m.group(1).rsplit(".", 1)[-1] + "()", doc.description
        )
        for paragraph in text.replace("``", "").split("\n\n"):
            print(textwrap.fill(paragraph, 98, initial_indent=" " * 6, subsequent_indent=" " * 6))
    return 0


def _check_params(controller: str, params: dict[str, Any]) -> None:
    """Every ``-p`` name must be a parameter of the controller's constructor."""
    valid = [p.name for p in constructor_parameters(CONTROLLERS[controller], ("self", "model"))]
    for key in params:
        if key not in valid:
            raise _UsageError(
                f"-p {key}: {controller} has no parameter {key!r}; valid: {', '.join(valid)}"
                f"{did_you_mean(key, valid)} ('armcontrol describe {controller}' explains each)"
            )


def _scenario(args: argparse.Namespace) -> str:
    """The run's reference, plant and noise in words, for figure titles."""
    reference = {
        "ramp": f"ramp over {args.move_time:g} s",
        "quintic": f"quintic move over {args.move_time:g} s",
        "step": "step",
        "sinusoid": f"sinusoid at {args.frequency:g} Hz",
    }.get(args.reference, args.reference)
    plant = []
    if args.mass_scale != 1:
        plant.append(f"masses ×{args.mass_scale:g}")
    if args.inertia_scale != 1:
        plant.append(f"inertias ×{args.inertia_scale:g}")
    if args.payload:
        plant.append(f"{args.payload:g} kg payload")
    if args.friction != "none":
        plant.append(f"{args.friction} friction")
    parts = [reference, ("plant: " + ", ".join(plant)) if plant else "nominal plant"]
    if getattr(args, "plant", "builtin") != "builtin":
        parts.append(f"{args.plant} engine")
    if args.disturbance > 0:
        parts.append(f"{100 * args.disturbance:g} % torque noise")
    return "; ".join(parts)


def _locks(items: Sequence[str]) -> dict[str, float]:
    out: dict[str, float] = {}
    for item in items:
        joint, sep, text = item.partition("=")
        joint = joint.strip()
        if not sep or not joint:
            raise _UsageError(f"--lock: expected JOINT=VALUE, got {item!r}")
        if joint in out:
            raise _UsageError(f"--lock: joint {joint!r} is given twice")
        try:
            out[joint] = float(text)
        except ValueError:
            raise _UsageError(f"--lock {item}: the value must be a number (rad or m)") from None
    return out


def _load_robot(args: argparse.Namespace) -> Any:
    """The nominal model of ``--robot`` with ``--lock`` and ``--tip`` applied."""
    from .errors import JointLockError
    from .models import load_robot

    locks = _locks(args.lock)
    try:
        return load_robot(args.robot, lock_joints=locks or None, tip_link=args.tip)
    except JointLockError as exc:
        # Name the option instead of the Python argument the message starts with.
        message = str(exc)
        if exc.joint is not None:
            arg, prefix = (
                f"--lock {exc.joint}={locks.get(exc.joint, '')}",
                f"lock_joints[{exc.joint!r}]: ",
            )
        elif exc.argument == "tip_link":
            arg, prefix = "--tip", "tip_link: "
        else:
            arg, prefix = "--lock", "lock_joints: "
        raise _UsageError(f"{arg}: {message.removeprefix(prefix)}") from exc


class _Scenario:
    """The objects of the options of :func:`_add_scenario_arguments`."""

    def __init__(self, args: argparse.Namespace, *, engine: str = "builtin") -> None:
        from .disturbances import BandLimitedNoise
        from .references import make_reference
        from .simulation import make_plant

        self.nominal = nominal = _load_robot(args)
        n = nominal.n_joints
        start = _joint_vector(args.start, nominal, "--start")
        goal = _joint_vector(args.goal, nominal, "--goal")
        self.reference = make_reference(
            args.reference,
            start,
            goal,
            move_time=args.move_time,
            blend=args.blend,
            frequency=args.frequency,
        )
        end = self.reference.end_time
        if end is not None and np.isfinite(args.duration) and end > args.duration:
            print(
                f"note: the move ends at {end:g} s, after the {args.duration:g} s horizon "
                "(--move-time, --duration): the metrics are those of an unfinished move",
                file=sys.stderr,
            )
        if args.friction == "puma" and not (n in (3, 6) and nominal.name.startswith("puma")):
            raise _UsageError("--friction puma: only for the PUMA 560 robots")
        if args.friction == "puma" and args.lock:
            # the published friction is per joint of the unlocked arm
            raise _UsageError("--friction puma: not with --lock (use --robot puma560-3dof)")
        friction_scale = 1.0 if args.friction == "puma" else 0.0
        if engine == "mujoco" and friction_scale > 0:
            # the inertia repair is exact (docs/mujoco.md); MuJoCo's frictionloss is symmetric
            print("note: MuJoCo plant: Coulomb friction made symmetric (mean magnitude)")
        self.plant = make_plant(
            nominal,
            mass_scale=args.mass_scale,
            inertia_scale=args.inertia_scale,
            payload_mass=args.payload,
            friction_scale=friction_scale,
            engine=engine,
        )
        self.disturbance = None
        if not np.isfinite(args.disturbance) or args.disturbance < 0:
            raise _UsageError(f"--disturbance must be a finite number >= 0, got {args.disturbance}")
        if args.disturbance > 0:
            self.disturbance = BandLimitedNoise.relative_to_nominal(
                nominal,
                self.reference,
                args.duration,
                level=args.disturbance,
                correlation_time=args.correlation_time,
                sample_time=args.sample_time,
            )


def _gains_file(path: str) -> Any:
    from .experiments.gainfile import read_gains

    try:
        return read_gains(path)
    except ArmControlError as exc:
        raise _UsageError(f"--gains: {exc}") from exc


def _suggested(
    controller: str, given: dict[str, Any], scenario: _Scenario, args: argparse.Namespace
) -> dict[str, Any]:
    """The gains ``given`` leaves out, from :func:`~armcontrol.controllers.suggest_gains`."""
    from .controllers import suggest_gains

    basis = {k: given[k] for k in ("boundary_layer", "n_sets", "overlap", "s_range") if k in given}
    try:
        gains = suggest_gains(
            controller,
            scenario.nominal,
            scenario.reference,
            bandwidth=args.bandwidth,
            duration=args.duration,
            integral=False,
            **{k: v for k, v in basis.items() if k != "boundary_layer" or controller == "smc"},
        )
    except ArmControlError as exc:
        raise _UsageError(f"--bandwidth: {exc}") from exc
    return {k: v.tolist() for k, v in gains.items() if k not in given}


def _simulate(args: argparse.Namespace) -> int:
    from .controllers import make_controller
    from .metrics import compute_metrics
    from .simulation import simulate

    gains = _gains_file(args.gains) if args.gains is not None else None
    if gains is not None and args.controller not in (None, gains.controller):
        raise _UsageError(
            f"--controller {args.controller}: {args.gains} holds gains of {gains.controller!r}"
        )
    args.controller = gains.controller if gains is not None else args.controller or "idc"
    params = dict(gains.params) if gains is not None else {}
    params.update(_params(args.param, "--param"))
    _check_params(args.controller, params)  # before any work
    engine = "mujoco" if args.plant == "mujoco" else "builtin"
    scenario = _Scenario(args, engine=engine)
    nominal, reference = scenario.nominal, scenario.reference
    params = {**_suggested(args.controller, params, scenario, args), **params}
    try:
        controller = make_controller(args.controller, nominal, **params)
    except TypeError as exc:
        raise _UsageError(f"--param: {exc}") from exc
    disturbance = scenario.disturbance
    out = Path(args.out)
    needed = _run_size(args, nominal.n_joints, getattr(controller, "signal_layout", None))
    check_folder(out, replace=args.replace, needed_bytes=needed)  # before the run, not after
    settings = {k: v for k, v in vars(args).items() if k != "command"}
    settings["controller_parameters"] = controller.parameters()
    settings["disturbance_std"] = None if disturbance is None else disturbance.std.tolist()
    try:
        result = simulate(
            scenario.plant,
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
            exc.result.info["scenario"] = _scenario(args)
            settings["failed"] = str(exc)
            _write_run(out, exc.result, compute_metrics(exc.result), settings, args, needed)
            print(f"wrote the log up to the failure to {out}/", file=sys.stderr)
        raise
    result.info["scenario"] = _scenario(args)
    metrics = compute_metrics(result)
    print(f"{nominal.name}, {args.controller}, {args.duration:g} s, seed {args.seed}")
    print(metrics.table(nominal.joint_names))
    _write_run(out, result, metrics, settings, args, needed)
    print(f"wrote {out}/")
    return 0


def _tune(args: argparse.Namespace) -> int:
    from .experiments import load_experiment
    from .experiments.gainfile import write_gains
    from .experiments.tuning import auto_ranges, reference_budget, tune

    try:
        settings = load_experiment(args.settings)
    except ArmControlError as exc:
        raise _UsageError(f"--settings: {exc}") from exc
    spec = settings.controllers.get(args.controller)
    tunable = [k for k, c in settings.controllers.items() if c.tune]
    if spec is None or not spec.tune:
        raise _UsageError(
            f"--controller {args.controller}: not a tuned controller of {settings.source}; "
            f"valid: {', '.join(tunable)}{did_you_mean(args.controller, tunable)}"
        )
    fixed: dict[str, Any] = dict(spec.params)
    fixed.update(_params(args.param, "--param"))
    searched = {d.name for d in spec.tune}
    for key in fixed:
        if key in searched:
            raise _UsageError(f"-p {key}: it is searched by the tuning; drop it or tune another")
    _check_params(spec.type, fixed)
    tun = settings.tuning
    evaluations = tun.evaluations if args.evaluations is None else args.evaluations
    refine = tun.refine_evaluations if args.refine_evaluations is None else args.refine_evaluations
    out = Path(args.out)
    if out.exists() and not args.replace:
        raise _UsageError(f"--out: {out} exists; give --replace to overwrite it")
    scenario = _Scenario(args)
    nominal, reference = scenario.nominal, scenario.reference
    q_range, dq_range = auto_ranges(settings.fuzzy_ranges, reference, args.duration)
    for key, rng in (("q_range", q_range), ("dq_range", dq_range)):
        if fixed.get(key) == "auto":
            fixed[key] = rng
    space = spec.tune
    if spec.type == "fidlc" and nominal.n_joints > 3 and "estimator" not in fixed:
        # a full grid over 2n inputs outgrows memory past three joints (docs/fuzzy.md); the
        # decomposed estimator has no overlap or refinement to search
        fixed["estimator"] = "decomposed"
        dropped = [d.name for d in space if d.name in _GRID_ONLY]
        fixed = {k: v for k, v in fixed.items() if k not in _GRID_ONLY}
        space = tuple(d for d in space if d.name not in _GRID_ONLY)
        print(
            f"note: {nominal.n_joints} joints: FIDLC's decomposed estimator"
            + (f"; not searched: {', '.join(dropped)}" if dropped else "")
        )
    # the settings' times_inertia dimensions scale by each joint's effective inertia, the
    # suggestion's scale (on the PUMA within 30 % of the reproduction's M̂_jj)
    inertia = _joint_inertia(nominal, reference, args.duration)
    common = dict(
        duration=args.duration,
        disturbance=scenario.disturbance,
        noise_seed=args.seed,
        sample_time=args.sample_time,
        substeps=args.substeps,
    )
    budget = reference_budget(nominal, scenario.plant, reference, **common)  # type: ignore[arg-type]
    print(
        f"{nominal.name}, {args.controller}: {evaluations} + {refine} evaluations within "
        f"peak |τ| <= {budget.peak_torque:.4g} N·m, Σ|Δτ| <= {budget.torque_variation:.4g} N·m"
    )
    result = tune(
        spec.type,
        nominal,
        space,
        budget,
        scenario.plant,
        reference,
        evaluations=evaluations,
        refine_evaluations=refine,
        refine_width=tun.refine_width,
        seed=tun.seed,
        sampler=tun.sampler,
        objective=tun.objective,
        fixed=_arrays_of(fixed),
        inertia=inertia,
        name=args.controller,
        **common,  # type: ignore[arg-type]
    )
    if not result.feasible_found:
        raise SimulationError(
            f"no point of the {evaluations + refine} evaluated is within the budget: widen "
            "the search space in --settings or raise --evaluations",
            time=0.0,
            joint=None,
            result=None,
        )
    best = result.best_evaluation
    params = {**fixed, **result.best_params}
    info = {
        "robot": nominal.name,
        "tuning": {
            "objective": result.objective,
            "best": best.objective,
            "peak_torque": best.peak_torque,
            "torque_variation": best.torque_variation,
            "budget_peak_torque": budget.peak_torque,
            "budget_torque_variation": budget.torque_variation,
            "binding": ", ".join(f"{k} ({v})" for k, v in result.binding().items()) or "none",
            "at_edge": ", ".join(result.at_edge()) or "none",
            "evaluations": len(result.evaluations),
            "feasible": sum(e.feasible for e in result.evaluations),
            "settings": str(settings.source),
            "scenario": _scenario(args),
            "seed": args.seed,
        },
    }
    comment = (
        f"armcontrol tune: {args.controller} ({spec.type}) on {nominal.name}\n"
        f"use: armcontrol simulate --robot {args.robot} --gains {out.name}"
    )
    write_gains(out, spec.type, params, info=info, comment=comment)
    print(
        f"best total {result.objective.upper()} {best.objective:.4g} (peak |τ| "
        f"{best.peak_torque:.4g} N·m, Σ|Δτ| {best.torque_variation:.4g} N·m); "
        f"{info['tuning']['feasible']} of {len(result.evaluations)} points within the budget"
    )
    for key, value in result.best_params.items():
        print(f"  {key} = {np.round(np.asarray(value, dtype=float), 4).tolist()}")
    print(f"wrote {out}")
    return 0


#: FIDLC parameters of the full-grid estimator only.
_GRID_ONLY = ("overlap", "refine")


def _joint_inertia(nominal: Any, reference: Any, duration: float) -> Any:
    from .controllers import joint_inertia

    return joint_inertia(nominal, reference, duration=duration)


def _arrays_of(params: dict[str, Any]) -> dict[str, Any]:
    """Nested lists (rule ranges) as arrays, as the constructors take them."""
    return {
        k: np.array(v, dtype=float) if isinstance(v, list) and v and isinstance(v[0], list) else v
        for k, v in params.items()
    }


def _run_size(args: argparse.Namespace, n: int, signal_layout: Any) -> int:
    """Rough bytes of a run's folder: the float64 logs of run.npz, and the figures."""
    steps = args.duration / args.sample_time if args.sample_time > 0 else 0.0
    steps = steps if np.isfinite(steps) and steps > 0 else 0.0  # simulate() refuses it next
    signals = signal_layout.size if signal_layout is not None else 4 * n
    per_step = 5 * n + 1 + 2 * n + 1 + signals  # q, q̇, references, t; τ, noise, timing, signals
    return int(8 * per_step * (steps + 1) + 50e3 + (4 * 250e3 if args.plot else 0))


def _write_run(
    out: Path,
    result: Any,
    metrics: Any,
    settings: dict[str, Any],
    args: argparse.Namespace,
    needed: int,
) -> None:
    # marked INCOMPLETE until every file is written; each file atomically
    prepare_folder(out, command="simulate", replace=args.replace, needed_bytes=needed)
    result.to_npz(str(out / "run.npz"))
    atomic_write(out / "settings.json", json.dumps(settings, indent=2))
    atomic_write(out / "metrics.json", json.dumps(metrics.as_dict(), indent=2))
    if args.plot:
        from . import plotting  # Matplotlib only when figures are asked for

        figures = {
            "tracking": plotting.plot_tracking(result),
            "error": plotting.plot_error(result),
            "torque": plotting.plot_torque(result),
        }
        if any(k != "error" for k in result.signals):
            figures["signals"] = plotting.plot_signals(result)
        for name, fig in figures.items():
            with atomic_open(out / f"{name}.png", "wb") as fh:
                fig.savefig(fh, format="png", dpi=110)
    finish_folder(out, command="simulate")


def _reproduce(args: argparse.Namespace) -> int:
    from .experiments import run_experiment_file

    run_experiment_file(
        args.experiment,
        out=Path(args.out),
        jobs=args.jobs,
        duration_scale=args.duration_scale,
        progress=not args.no_progress,
        replace=args.replace,
    )
    return 0


def _montecarlo(args: argparse.Namespace) -> int:
    from .experiments.montecarlo import run_montecarlo_file

    if args.scheduler is not None and args.dask_workers is not None:
        raise _UsageError("--scheduler and --dask-workers: give one of them")
    summary = run_montecarlo_file(
        args.experiment,
        out=Path(args.out),
        count=args.plants,
        chunk_size=args.chunk_size,
        jobs=args.jobs,
        scheduler=args.scheduler,
        dask_workers=args.dask_workers,
        resume=args.resume,
        replace=args.replace,
        figures=not args.no_figures,
        progress=not args.no_progress,
    )
    print("\n".join(summary["bottom_line"]))
    print(f"wrote {args.out}/")
    return 0


#: Commands that only read the registries.
_INFO_COMMANDS = {"list": _list, "describe": _describe}


class _Stopped(BaseException):
    """A signal asked the command to stop (a BaseException, so that no handler swallows it)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


_STOP_SIGNALS = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name)
)


@contextmanager
def _stop_on_signals() -> Iterator[list[int]]:
    """Turn SIGINT, SIGTERM and SIGHUP into :class:`_Stopped`, so that the ``finally`` and
    ``with`` blocks run (the workers are stopped, no file is left half-written) and the
    command ends with one line. A second signal during that cleanup exits at once (the
    workers then end by themselves). Yields the signals received."""
    received: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield received  # signal handlers can only be set from the main thread
        return

    def handler(signum: int, frame: object) -> None:
        if received:
            os._exit(128 + signum)
        received.append(signum)
        raise _Stopped(signum)

    previous = {s: signal.signal(s, handler) for s in _STOP_SIGNALS}
    try:
        yield received
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``armcontrol`` command.

    Returns the exit status: 0, 1 (the run failed or a file could not be written), 2 (bad
    arguments or an unusable ``--out``, found before any work) or 128 + the signal's number
    when SIGINT (130), SIGTERM (143) or SIGHUP stopped it. Every failure is one line on
    stderr, never a traceback.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments (default: ``sys.argv[1:]``).
    """
    parser = _parser()
    args = parser.parse_args(argv)
    name = f"armcontrol {args.command}"
    with _stop_on_signals() as received:
        try:
            try:
                if args.command == "simulate":
                    return _simulate(args)
                if args.command in _INFO_COMMANDS:
                    return _INFO_COMMANDS[args.command](args)
                if args.command == "montecarlo":
                    return _montecarlo(args)
                if args.command == "tune":
                    return _tune(args)
                return _reproduce(args)
            except BaseException as exc:
                if received:  # whatever the signal interrupted, report the signal
                    raise _Stopped(received[0]) from exc
                raise
        except _Stopped as stop:
            out = getattr(args, "out", None)
            marked = out is not None and (Path(out) / MARKER).exists()
            if out is not None and marked:
                # a signal between a temporary file's creation and the write's own cleanup
                # (atomic_open) would leave it; the folder is this run's, so clear them here
                remove_unfinished(out)
            left = f"; {out} is incomplete (marked {MARKER})" if marked else ""
            reason = "interrupted" if stop.signum == signal.SIGINT else "stopped"
            print(f"{name}: {reason} by {signal.Signals(stop.signum).name}{left}", file=sys.stderr)
            return 128 + stop.signum
        except OutputError as exc:
            where = "--out: " if exc.before_work else ""
            print(f"{name}: error: {where}{exc}", file=sys.stderr)
            return _EXIT_USAGE if exc.before_work else 1
        except (_UsageError, ArmControlError, ValueError, OSError) as exc:
            failed = isinstance(exc, (OSError, RuntimeError)) or (
                getattr(exc, "result", None) is not None
            )
            print(f"{name}: error: {exc}", file=sys.stderr)
            return 1 if failed else _EXIT_USAGE


def console_main() -> int:
    """The ``armcontrol`` console script: :func:`main`, then the objects still alive are frozen
    (:func:`gc.freeze`) so that the interpreter's exit does not walk them with the garbage
    collector's passes, about 0.2 s after a command that loaded compiled code (see
    docs/performance.md). Not done by :func:`main`, which a caller's process outlives."""
    try:
        return main()
    finally:
        gc.freeze()


if __name__ == "__main__":
    raise SystemExit(console_main())
