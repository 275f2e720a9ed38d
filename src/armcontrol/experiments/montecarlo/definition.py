"""The Monte Carlo study's file: robot, move, noise, the distributions of the uncertain plants,
the controllers and their gains, the comparison and how the work is split.

Read with the same key checks as the reproduction's file: an unknown, missing or invalid key
raises :class:`~armcontrol.errors.ExperimentFileError` naming the file and the dotted key,
before anything runs. The shipped example is ``montecarlo/puma560.toml``
(:func:`montecarlo_experiment_path`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ...controllers import CONTROLLERS
from ...errors import ArmControlError, ExperimentFileError
from ...models import ROBOTS, load_robot
from ..definition import (
    DisturbanceSpec,
    ReferenceSpec,
    controller_params,
    parse_disturbance,
    parse_reference,
)
from ..schema import (
    Table,
    boolean,
    bounded_integer,
    constructor_parameters,
    fraction,
    integer,
    nonneg,
    number,
    one_of,
    positive,
    read_file,
    string,
)
from .sampling import (
    CHANGE_PREFIX,
    CHANGE_QUANTITIES,
    DISTRIBUTIONS,
    QUANTITIES,
    Distribution,
    check_support,
)

__all__ = [
    "ChangeSpec",
    "ComparisonSpec",
    "MonteCarloDefinition",
    "RunSpec",
    "load_montecarlo",
    "montecarlo_experiment_path",
    "parse_montecarlo",
]

#: Metrics a comparison may rank by (lower is better), as in :mod:`armcontrol.metrics`.
RANKED_METRICS = ("iae", "ise", "itae", "rms_error", "peak_torque", "torque_variation")


def montecarlo_experiment_path() -> Path:
    """The shipped Monte Carlo study of the 3-joint PUMA 560."""
    return Path(__file__).with_name("puma560.toml")


@dataclass(frozen=True)
class McControllerSpec:
    """A controller of the study: registry ``type``, ``label`` and its fixed ``params``."""

    key: str
    type: str
    label: str
    params: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class ComparisonSpec:
    """How controllers are compared: by ``metric`` (lower is better), at ``confidence``, with
    a practical ``margin`` on the median paired ratio, with ``n_resamples`` bootstrap draws
    (see :func:`armcontrol.experiments.statistics.paired_comparison`)."""

    metric: str = "iae"
    confidence: float = 0.95
    margin: float = 0.05
    n_resamples: int = 2000


@dataclass(frozen=True)
class RunSpec:
    """How the work is split: ``chunk_size`` plants per task (one batch of the compiled
    engine); results do not depend on it."""

    chunk_size: int = 100


@dataclass(frozen=True)
class ChangeSpec:
    """Every plant changes during the run ([change]): from its ``start`` over its ``ramp``
    (s; 0 = a step) its numbers in ``distributions`` move to values drawn for each plant (a
    payload picked up or dropped, masses that drift, friction that steps; see
    :class:`armcontrol.simulation.PlantChange`). ``distributions`` holds ``start`` and any of
    :data:`~.sampling.CHANGE_QUANTITIES`; a time given as a number is a constant."""

    distributions: Mapping[str, Distribution]


@dataclass(frozen=True)
class MonteCarloDefinition:
    """A parsed and checked Monte Carlo study (plain, picklable data).

    The fields mirror the keys of the study file (docs/montecarlo.md, "The study file").

    Attributes
    ----------
    name : str
        The study's name (``[experiment] name``).
    robot : str
        A shipped robot (``[experiment] robot``).
    duration : float, s
        Horizon of every run, a whole number of samples.
    sample_time : float, s
        Control period.
    seed : int, >= 0
        The study's seed: the plants' random streams and their noise seeds
        (:func:`~.sampling.draw_plants`).
    count : int
        Number of plants N (``[plants] count``).
    reference : ReferenceSpec
        The move ([reference], as in the reproduction's file).
    disturbance : DisturbanceSpec or None
        The band-limited torque noise ([disturbance]); None: no noise.
    distributions : mapping of str to Distribution
        The distribution of each uncertain quantity given in [plants]; the others keep their
        defaults.
    controllers : mapping of str to McControllerSpec
        The compared controllers by key ([controllers.KEY]), in the file's order.
    comparison : ComparisonSpec
        How they are compared ([compare]).
    run : RunSpec
        How the work is split ([run]).
    dpi : int
        Resolution of the figures ([report] dpi).
    source : str
        The file's name, used in error messages.
    text : str
        The file's text as read ("" when parsed from memory); the fingerprint of finished
        chunks leaves it out.
    change : ChangeSpec or None
        How every plant changes during the run ([change]); None: it does not.
    """

    name: str
    robot: str
    duration: float
    sample_time: float
    seed: int
    count: int
    reference: ReferenceSpec
    disturbance: DisturbanceSpec | None
    distributions: Mapping[str, Distribution]
    controllers: Mapping[str, McControllerSpec]
    comparison: ComparisonSpec
    run: RunSpec
    dpi: int
    source: str
    text: str = ""
    change: ChangeSpec | None = None


def _distribution(name: str, t: Table, quantities: Mapping[str, Any] = QUANTITIES) -> Distribution:
    kind = t.get("distribution", one_of(sorted(DISTRIBUTIONS)))
    params = {p: t.get(p, number) for p in DISTRIBUTIONS[kind]}
    shape = quantities[name][1]
    independent = False
    if shape == "link":
        independent = t.get("per_link", boolean, False)
    elif shape == "axis":
        independent = t.get("per_axis", boolean, True)
    t.finish()
    try:
        dist = Distribution(kind, params, independent)
        check_support(name if quantities is QUANTITIES else CHANGE_PREFIX + name, dist)
    except ArmControlError as exc:
        raise t.error("distribution", str(exc)) from None
    return dist


def _change(t: Table, duration: float) -> ChangeSpec:
    """[change]: ``start`` and ``ramp`` (a number of seconds or a distribution table) and the
    numbers after the change (distribution tables, as in [plants])."""
    dists: dict[str, Distribution] = {}
    for name in ("start", "ramp"):
        if not t.has(name) and name == "ramp":
            continue
        if isinstance(t.data.get(name), Mapping):
            sub = t.table(name)
            dists[name] = _distribution(name, sub, CHANGE_QUANTITIES)
        else:
            dists[name] = Distribution("constant", {"value": t.get(name, nonneg)})
    for name in list(CHANGE_QUANTITIES)[2:]:
        if isinstance(t.data.get(name), (int, float)) and not isinstance(t.data[name], bool):
            raise t.error(
                name,
                f"must be a distribution table ([{t.key(name)}] with distribution = ...), as "
                f'in [plants]; a fixed value is distribution = "constant", value = '
                f"{t.data[name]!r}",
                wrong_type=True,
            )
        optional = t.optional_table(name)
        if optional is not None:
            dists[name] = _distribution(name, optional, CHANGE_QUANTITIES)
    t.finish()
    if len(set(dists) - {"start", "ramp"}) == 0:
        raise t.error_at(
            t.path,
            "must set at least one of "
            + ", ".join(list(CHANGE_QUANTITIES)[2:])
            + " (the plant's numbers after the change)",
        )
    high = dists["start"].support_high()
    if not high < duration:
        raise t.error(
            "start",
            f"the change must begin inside the horizon of {duration:g} s, but its start can "
            f"reach {high:g} s"
            + (
                " (a log-normal has no upper end: use a uniform)"
                if dists["start"].kind == "lognormal"
                else ""
            ),
        )
    return ChangeSpec(dists)


def _controller(key: str, t: Table) -> McControllerSpec:
    ctype = t.get("type", one_of(sorted(CONTROLLERS)))
    params = controller_params(t, ctype)
    spec = McControllerSpec(key, ctype, t.get("label", string, key.upper()), params)
    t.finish()
    allowed = constructor_parameters(CONTROLLERS[ctype])
    for name in params:
        if name not in allowed:
            raise t.error_at(
                f"{t.path}.params.{name}",
                f"not a parameter of {ctype!r}; allowed: {', '.join(allowed)}",
            )
    return spec


def parse_montecarlo(
    data: Mapping[str, Any], source: str = "<memory>", text: str = ""
) -> MonteCarloDefinition:
    """Build a :class:`MonteCarloDefinition` from a parsed file, checking every key.

    Parameters
    ----------
    data : mapping
        The parsed TOML (or YAML) document.
    source : str
        The file's name, used in error messages.
    text : str
        The file's text as read, held on the definition; the fingerprint of finished chunks
        leaves it out, so an edited comment does not void ``--resume``.
    """
    top = Table(data, "", source)
    exp = top.table("experiment")
    name = exp.get("name", string)
    robot = exp.get("robot", one_of(sorted(ROBOTS)))
    duration = exp.get("duration", positive)
    sample_time = exp.get("sample_time", positive, 1e-3)
    seed = exp.get("seed", integer(0))
    exp.finish()
    steps = duration / sample_time
    if abs(steps - round(steps)) > 1e-9 * max(1.0, steps):
        raise exp.error("duration", f"must be whole samples of {sample_time:g} s, got {duration:g}")
    ref_t = top.table("reference")
    reference = parse_reference(ref_t)
    if reference.t_start + reference.move_time > duration:
        raise ref_t.error(
            "move_time",
            f"the move ends at {reference.t_start + reference.move_time:g} s, after the "
            f"horizon of {duration:g} s",
        )
    dist_t = top.optional_table("disturbance")
    disturbance = None
    if dist_t is not None:
        disturbance = parse_disturbance(dist_t)
        if disturbance.level > 10:
            raise dist_t.error(
                "level", f"must be <= 10 (× the nominal torque RMS), got {disturbance.level:g}"
            )
    plants = top.table("plants")
    count = plants.get("count", integer(1), 1000)
    distributions: dict[str, Distribution] = {}
    for qname in QUANTITIES:
        sub = plants.optional_table(qname)
        if sub is not None:
            distributions[qname] = _distribution(qname, sub)
    plants.finish()
    change_t = top.optional_table("change")
    change = None if change_t is None else _change(change_t, duration)
    ctrl_t = top.table("controllers")
    if not ctrl_t.data:
        raise ctrl_t.error_at("controllers", "must name at least one controller")
    controllers = {}
    for key in ctrl_t.data:
        sub = ctrl_t.table(key)
        controllers[key] = _controller(key, sub)
    ctrl_t.finish()
    cmp_t = top.optional_table("compare")
    comparison = ComparisonSpec()
    if cmp_t is not None:
        comparison = ComparisonSpec(
            metric=cmp_t.get("metric", one_of(RANKED_METRICS), "iae"),
            confidence=cmp_t.get("confidence", fraction, 0.95),
            margin=cmp_t.get("margin", _margin, 0.05),
            n_resamples=cmp_t.get("n_resamples", bounded_integer(100, 100_000), 2000),
        )
        cmp_t.finish()
    run_t = top.optional_table("run")
    run = RunSpec()
    if run_t is not None:
        run = RunSpec(chunk_size=run_t.get("chunk_size", bounded_integer(1, 100_000), 100))
        run_t.finish()
    rep_t = top.optional_table("report")
    dpi = 110
    if rep_t is not None:
        dpi = rep_t.get("dpi", bounded_integer(20, 600), 110)
        rep_t.finish()
    top.finish()
    return MonteCarloDefinition(
        name=name,
        robot=robot,
        duration=duration,
        sample_time=sample_time,
        seed=seed,
        count=count,
        reference=reference,
        disturbance=disturbance,
        distributions=distributions,
        controllers=controllers,
        comparison=comparison,
        run=run,
        dpi=dpi,
        source=source,
        text=text,
        change=change,
    )


def _margin(value: Any) -> float:
    x = number(value)
    if not 0 <= x < 1:
        raise ValueError(f"must lie in [0, 1), got {value!r}")
    return x


def validate_montecarlo(defn: MonteCarloDefinition) -> None:
    """The checks that need the robot and the controllers: joint counts, friction only on the
    PUMA 560, and every controller built once with the nominal model."""
    from ...simulation.plant import MAX_PAYLOAD_RATIO, friction_model

    robot = load_robot(defn.robot)
    n = robot.n_joints
    src = defn.source
    for key, value in (
        ("start_deg", defn.reference.start_deg),
        ("goal_deg", defn.reference.goal_deg),
    ):
        if len(value) != n:
            raise ExperimentFileError(
                f"{src}: key 'reference.{key}': must have {n} entries ({defn.robot}), got {len(value)}"
            )
    change = {} if defn.change is None else defn.change.distributions
    for table, dists in (("plants", defn.distributions), ("change", change)):
        if "friction_scale" in dists:
            try:
                friction_model(robot, 1.0)
            except ArmControlError as exc:
                raise ExperimentFileError(f"{src}: key '{table}.friction_scale': {exc}") from None
        if "payload_mass" in dists:
            heaviest = MAX_PAYLOAD_RATIO * float(sum(robot.link_masses()))
            high = dists["payload_mass"].support_high()
            if math.isfinite(high) and high > heaviest:  # unbounded: each draw is checked
                raise ExperimentFileError(
                    f"{src}: key '{table}.payload_mass': its distribution reaches {high:g} kg, "
                    f"more than MAX_PAYLOAD_RATIO × the mass of {defn.robot} = {heaviest:.4g} kg"
                )
    from ...controllers.compiled import CompiledController

    for key, c in defn.controllers.items():
        if not issubclass(CONTROLLERS[c.type], CompiledController):
            raise ExperimentFileError(
                f"{src}: key 'controllers.{key}.type': the study runs compiled controllers "
                f"(the batch engine), and {c.type!r} is not one"
            )
        try:
            CONTROLLERS[c.type](robot, **dict(c.params)).reset(defn.sample_time)
        except (ArmControlError, TypeError) as exc:
            raise ExperimentFileError(f"{src}: key 'controllers.{key}.params': {exc}") from None
    steps = round(defn.duration / defn.sample_time)
    if not math.isfinite(steps) or steps > 10_000_000:
        raise ExperimentFileError(
            f"{src}: key 'experiment.duration': {steps} samples is more than 10⁷ per plant"
        )


def load_montecarlo(path: str | Path | None = None) -> MonteCarloDefinition:
    """Read, parse and validate a Monte Carlo study (default: the shipped PUMA 560 study).

    Parameters
    ----------
    path : str or Path, optional
        A ``.toml`` (or ``.yaml`` with PyYAML) file.

    Raises
    ------
    ExperimentFileError
        For an unreadable file or an unknown, missing or invalid key (named with the file).
    """
    p = montecarlo_experiment_path() if path is None else Path(path)
    data, text = read_file(p)
    defn = parse_montecarlo(data, source=str(p), text=text)
    validate_montecarlo(defn)
    return defn
