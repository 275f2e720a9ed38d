"""The paper's experiment file: the data of the reproduction, loaded from TOML (or YAML) and
validated.

The file (``paper.toml``, :func:`paper_experiment_path`) describes everything the
reproduction runs — robot, trajectory, plants, disturbance, scenarios, shared gains,
controllers and their tuning search spaces, the tuning procedure, the studies of the
estimator base, of sensitivity and of parameter drift, the tolerances of the claims and the
report — and nothing else: no code path holds a number of its own. The sections the studies
share (reference, plants, disturbance, scenarios, controllers, tuning) are parsed by
:mod:`armcontrol.experiments.definition`, on the reader of :mod:`armcontrol.experiments.schema`;
this module adds the study's own sections and the checks that need several of them.
:func:`load_experiment` reads a file, checks every key (an unknown or wrong key raises
:class:`~armcontrol.errors.ExperimentFileError` naming the key and the file), checks every
controller parameter name against the constructor's signature (with :mod:`inspect`) and
builds each controller once with the nominal model, so that a bad value fails here, before
anything runs.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..._validation import format_bytes, format_seconds
from ...controllers import CONTROLLERS, FuzzyNonlinearEstimator
from ...disturbances import MAX_DISTURBANCE_LEVEL
from ...errors import ArmControlError, ExperimentFileError, JointLockError
from ...models import ROBOTS, Manipulator, load_robot
from ...simulation.batch import MAX_RUN_BYTES, MAX_RUN_STEPS, RunSize, run_bytes
from ...simulation.plant import MAX_PAYLOAD_RATIO
from ..definition import (
    AUTO_RANGE_PARAMETERS,
    MAX_TUNING_EVALUATIONS,
    SHARED_GAINS,
    ControllerSpec,
    DisturbanceSpec,
    FuzzyRangeSpec,
    PlantSpec,
    ReferenceSpec,
    ScenarioSpec,
    SearchDimension,
    TuningSpec,
    parse_controller,
    parse_disturbance,
    parse_fuzzy_ranges,
    parse_plant,
    parse_reference,
    parse_scenario,
    parse_tuning,
)
from ..schema import (
    Table,
    boolean,
    constructor_parameters,
    file_error,
    fraction,
    gain_vector,
    integer,
    nonneg,
    number,
    numbers,
    one_of,
    plain,
    positive,
    read_file,
    string,
    strings,
    suggest,
    type_error,
)

__all__ = [
    "BaseStudySpec",
    "ClaimSettings",
    "DriftSpec",
    "ExperimentDefinition",
    "ReportSpec",
    "SensitivitySpec",
    "SweepSpec",
    "load_experiment",
    "paper_experiment_path",
    "parse_experiment",
    "validate_experiment",
]

#: Plant quantities a sensitivity sweep may vary, plus the trajectory amplitude.
SWEEP_PARAMETERS = (
    "mass_scale",
    "inertia_scale",
    "mass_inertia_scale",
    "payload_mass",
    "friction_scale",
    "amplitude",
    "disturbance_level",
)

#: The highest ``report.dpi``: a figure of the report is held as RGBA pixels while it is drawn,
#: 4 bytes × (width × dpi) × (height × dpi); at 600 dpi the largest of the shipped report (the
#: torque figure, a column per compared controller: 11.2 × 7.4 in) takes 119 MB.
MAX_DPI = 600


def paper_experiment_path() -> Path:
    """Path of the shipped experiment definition (the paper's study, ``piltan2011/paper.toml``)."""
    return Path(__file__).with_name("paper.toml")


# ------------------------------------------------------------------------------------------
# the study's own sections (plain, picklable data)
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class BaseStudySpec:
    """The study of the estimator base ([base_study]): AIDLC with each N̂_base on the named
    scenarios (same gains). Criterion: the lowest total IAE summed over them; bases within
    ``tie`` of the lowest count as equal, and of those the one that computes least wins
    (order: none, gravity, model, fuzzy).

    Attributes
    ----------
    controller : str
        The key of the AIDLC controller run with each base.
    bases : tuple of str
        The bases compared (of ``armcontrol.controllers.aidlc.BASES``).
    scenarios : tuple of str
        The scenarios they run.
    tie : float
        The fraction of the lowest total IAE within which bases count as equal.
    """

    controller: str
    bases: tuple[str, ...]
    scenarios: tuple[str, ...]
    tie: float = 0.05


@dataclass(frozen=True)
class SweepSpec:
    """One sensitivity sweep ([[sensitivity.sweeps]]).

    Attributes
    ----------
    name : str
        The sweep's name.
    parameter : str
        The quantity varied (one of :data:`SWEEP_PARAMETERS`).
    values : tuple of float
        The values it takes.
    plant : str
        The plant it is varied on.
    disturbance : bool
        Whether the runs have the torque noise.
    """

    name: str
    parameter: str
    values: tuple[float, ...]
    plant: str
    disturbance: bool = False


@dataclass(frozen=True)
class SensitivitySpec:
    """The sensitivity study ([sensitivity]).

    Attributes
    ----------
    controllers : tuple of str
        The controllers every sweep runs.
    duration : float, s
        The horizon of each run.
    sweeps : tuple of SweepSpec
        The sweeps.
    """

    controllers: tuple[str, ...]
    duration: float
    sweeps: tuple[SweepSpec, ...]


@dataclass(frozen=True)
class DriftSpec:
    """The parameter-drift study ([drift]): a long noisy run of the adaptive controller with
    each safeguard variant.

    Attributes
    ----------
    controller : str
        The key of the AIDLC controller.
    duration : float, s
        The horizon of the long run.
    plant : str
        The plant it runs on.
    disturbance : bool
        Whether the run has the torque noise.
    variants : mapping of str -> mapping
        Variant name -> constructor overrides (e.g. ``{"sigma": 0.1}``; ``{}`` is the plain
        law).
    trace_step : float, s
        The interval at which max |θ| is traced.
    """

    controller: str
    duration: float
    plant: str
    disturbance: bool
    variants: Mapping[str, Mapping[str, Any]]
    trace_step: float = 0.05


@dataclass(frozen=True)
class ClaimSettings:
    """Tolerances with which the paper's claims are judged ([claims]).

    Attributes
    ----------
    ratio_factor : float
        A measured ratio "matches" the paper's if within this factor of it (>= 1).
    rise_time_tolerance : float
        "About the same rise time" means within this fraction.
    zero_overshoot : float, %
        An overshoot at most this counts as the paper's "0 %".
    margin : float
        The practical margin of an ordering: A is lower than B only if A/B is below
        1/(1 + margin) (in every noise-free run; over the seeds of a noisy scenario, the
        median paired ratio's interval, and P(A beats B) beyond ½ — see
        :func:`armcontrol.experiments.statistics.paired_comparison`).
    confidence : float
        The level of those intervals.
    noise_seeds : int
        How many noise seeds each noisy scenario runs (the scenario's seed and the ones after
        it).
    """

    ratio_factor: float = 1.5
    rise_time_tolerance: float = 0.2
    zero_overshoot: float = 0.5
    margin: float = 0.05
    confidence: float = 0.95
    noise_seeds: int = 20


@dataclass(frozen=True)
class ReportSpec:
    """The report's figures ([report]).

    Attributes
    ----------
    figures_plant : str
        The plant the figures show.
    figure_controllers : tuple of str
        The controllers that appear in Fig. 6–8.
    dpi : int
        The figures' resolution (at most :data:`MAX_DPI`).
    """

    figures_plant: str
    figure_controllers: tuple[str, ...]
    dpi: int = 100


@dataclass(frozen=True)
class ExperimentDefinition:
    """Everything a reproduction runs, as plain data (see ``paper.toml`` for each key).

    Attributes
    ----------
    name, description : str
        ``experiment.name`` and ``experiment.description``.
    robot : str
        ``experiment.robot``: a name of :data:`armcontrol.models.ROBOTS` or the absolute path
        of a URDF file.
    seed : int
        ``experiment.seed``: the noise seed of the scenarios that have none of their own.
    sample_time : float, s
        The controller's sample time.
    substeps : int
        RK4 steps per sample.
    duration : float, s
        The horizon of the scenarios that have none of their own.
    reference : ReferenceSpec
        [reference].
    disturbance : DisturbanceSpec
        [disturbance].
    plants : mapping of str -> PlantSpec
        [plants].
    scenarios : tuple of ScenarioSpec
        [[scenarios]].
    kp, kv : tuple of float
        The shared PD gains of [gains] (one value, or one per joint; empty without [gains]).
    controllers : mapping of str -> ControllerSpec
        [controllers], in the file's order.
    fuzzy_ranges : FuzzyRangeSpec
        [fuzzy_ranges].
    tuning : TuningSpec
        [tuning].
    base_study : BaseStudySpec or None
        [base_study].
    sensitivity : SensitivitySpec or None
        [sensitivity].
    drift : DriftSpec or None
        [drift].
    claims : ClaimSettings
        [claims].
    report : ReportSpec
        [report].
    source : str
        The file's name (``"<memory>"`` for a parsed dict), which every error starts with.
    text : str
        The file's text, copied into the results.
    robot_lock : tuple of (str, float)
        ``[experiment.lock]``: joints of the robot locked at these values (rad or m).
    robot_tip_link : str or None
        ``experiment.tip_link``: for a URDF tree, the link the kept chain ends at.
    """

    name: str
    description: str
    robot: str
    seed: int
    sample_time: float
    substeps: int
    duration: float
    reference: ReferenceSpec
    disturbance: DisturbanceSpec
    plants: Mapping[str, PlantSpec]
    scenarios: tuple[ScenarioSpec, ...]
    kp: tuple[float, ...]
    kv: tuple[float, ...]
    controllers: Mapping[str, ControllerSpec]
    fuzzy_ranges: FuzzyRangeSpec
    tuning: TuningSpec
    base_study: BaseStudySpec | None
    sensitivity: SensitivitySpec | None
    drift: DriftSpec | None
    claims: ClaimSettings
    report: ReportSpec
    source: str = "<memory>"
    text: str = ""
    robot_lock: tuple[tuple[str, float], ...] = ()
    robot_tip_link: str | None = None

    def scenario(self, name: str) -> ScenarioSpec:
        """The scenario called ``name``.

        Parameters
        ----------
        name : str
            A scenario's name.
        """
        for s in self.scenarios:
            if s.name == name:
                return s
        raise KeyError(name)


# ------------------------------------------------------------------------------------------
# parsing
# ------------------------------------------------------------------------------------------


def _sweep(t: Table) -> SweepSpec:
    spec = SweepSpec(
        name=t.get("name", string),
        parameter=t.get("parameter", one_of(SWEEP_PARAMETERS)),
        values=t.get("values", numbers),
        plant=t.get("plant", string),
        disturbance=t.get("disturbance", boolean, False),
    )
    t.finish()
    bad = [
        v
        for v in spec.values
        if v < 0
        or (
            v == 0 and spec.parameter not in ("payload_mass", "friction_scale", "disturbance_level")
        )
    ]
    if bad:
        raise t.error(
            "values",
            f"must be > 0 for {spec.parameter} (>= 0 for payload, friction "
            f"and noise level), got {list(spec.values)}",
        )
    return spec


def parse_experiment(
    data: Mapping[str, Any], source: str = "<memory>", text: str = ""
) -> ExperimentDefinition:
    """Build an :class:`ExperimentDefinition` from a parsed file (dict), checking every key.

    This checks the file's structure and the type and sign of every value; the cross-checks
    that need the robot and the controllers (joint counts, joint limits, controller parameter
    names and values) are done by :func:`validate_experiment`, which :func:`load_experiment`
    calls.

    Parameters
    ----------
    data : mapping
        The parsed TOML (or YAML) document.
    source : str
        The file's name, which every error starts with (relative paths in the file, a URDF
        robot's or a gains file's, are relative to its folder).
    text : str
        The file's text, copied into the results.

    Raises
    ------
    ExperimentFileError
        For an unknown, missing or invalid key; the message names the file and the key.
    """
    top = Table(data, "", source)
    exp = top.table("experiment")
    name = exp.get("name", string)
    description = exp.get("description", string, "")
    robot = exp.get("robot", string)
    if robot.lower().endswith(".urdf") and source != "<memory>":
        # A URDF path is relative to the experiment file, like any path a user writes there.
        robot = str((Path(source).parent / robot).resolve())
    lock_t = exp.optional_table("lock")
    robot_lock: tuple[tuple[str, float], ...] = ()
    if lock_t is not None:
        robot_lock = tuple((str(j), lock_t.get(str(j), number)) for j in lock_t.data)
        lock_t.finish()
    robot_tip_link = exp.get("tip_link", string, None)
    exp.get("units", one_of(("rad",)), "rad")
    seed = exp.get("seed", integer(0))
    sample_time = exp.get("sample_time", positive)
    substeps = exp.get("substeps", integer(1), 1)
    duration = exp.get("duration", positive)
    exp.finish()

    ref_t = top.table("reference")
    reference = parse_reference(ref_t)

    dist_t = top.table("disturbance")
    disturbance = parse_disturbance(dist_t)

    plants_t = top.table("plants")
    plants: dict[str, PlantSpec] = {}
    for pname in plants_t.data:
        p = plants_t.table(pname)
        plants[pname] = parse_plant(pname, p)
    if not plants:
        raise plants_t.error_at("plants", "must define at least one plant")

    scenarios = tuple(parse_scenario(s) for s in top.tables("scenarios"))

    # [gains] is needed only by controllers that take shared gains (shared = "pd"/"sliding")
    gains_t = top.optional_table("gains")
    kp: tuple[float, ...] = ()
    kv: tuple[float, ...] = ()
    if gains_t is not None:
        kp = gains_t.get("kp", gain_vector)
        kv = gains_t.get("kv", gain_vector)
        gains_t.finish()

    ctrl_t = top.table("controllers")
    controllers: dict[str, ControllerSpec] = {}
    for key in ctrl_t.data:
        sub = ctrl_t.table(key)
        controllers[key] = parse_controller(key, sub)

    fr_t = top.optional_table("fuzzy_ranges")
    fuzzy_ranges = FuzzyRangeSpec() if fr_t is None else parse_fuzzy_ranges(fr_t)

    tun_t = top.table("tuning")
    tuning = parse_tuning(tun_t)

    bs_t = top.optional_table("base_study")
    base_study = None
    if bs_t is not None:
        base_study = BaseStudySpec(
            controller=bs_t.get("controller", string),
            bases=bs_t.get("bases", strings),
            scenarios=bs_t.get("scenarios", strings),
            tie=bs_t.get("tie", nonneg, 0.05),
        )
        bs_t.finish()

    sens_t = top.optional_table("sensitivity")
    sensitivity = None
    if sens_t is not None:
        sensitivity = SensitivitySpec(
            controllers=sens_t.get("controllers", strings),
            duration=sens_t.get("duration", positive),
            sweeps=tuple(_sweep(s) for s in sens_t.tables("sweeps")),
        )
        sens_t.finish()

    drift_t = top.optional_table("drift")
    drift = None
    if drift_t is not None:
        var_t = drift_t.table("variants")
        variants: dict[str, dict[str, Any]] = {}
        for vname in var_t.data:
            vt = var_t.table(vname)
            variants[vname] = {k: plain(v) for k, v in vt.data.items()}
        if not variants:
            raise drift_t.error("variants", "must name at least one variant")
        drift = DriftSpec(
            controller=drift_t.get("controller", string),
            duration=drift_t.get("duration", positive),
            plant=drift_t.get("plant", string),
            disturbance=drift_t.get("disturbance", boolean),
            variants=variants,
            trace_step=drift_t.get("trace_step", positive, 0.05),
        )
        drift_t.finish()

    cl_t = top.optional_table("claims")
    claims = ClaimSettings()
    if cl_t is not None:
        claims = ClaimSettings(
            ratio_factor=cl_t.get("ratio_factor", positive, 1.5),
            rise_time_tolerance=cl_t.get("rise_time_tolerance", positive, 0.2),
            zero_overshoot=cl_t.get("zero_overshoot", nonneg, 0.5),
            margin=cl_t.get("margin", fraction, 0.05),
            confidence=cl_t.get("confidence", fraction, 0.95),
            noise_seeds=cl_t.get("noise_seeds", integer(1), 20),
        )
        if claims.ratio_factor < 1:
            raise cl_t.error("ratio_factor", f"must be >= 1, got {claims.ratio_factor:g}")
        cl_t.finish()

    rep_t = top.table("report")
    report = ReportSpec(
        figures_plant=rep_t.get("figures_plant", string),
        figure_controllers=rep_t.get("figure_controllers", strings),
        dpi=rep_t.get("dpi", integer(30), 100),
    )
    rep_t.finish()
    top.finish()

    defn = ExperimentDefinition(
        name=name,
        description=description,
        robot=robot,
        seed=seed,
        sample_time=sample_time,
        substeps=substeps,
        duration=duration,
        reference=reference,
        disturbance=disturbance,
        plants=plants,
        scenarios=scenarios,
        kp=kp,
        kv=kv,
        controllers=controllers,
        fuzzy_ranges=fuzzy_ranges,
        tuning=tuning,
        base_study=base_study,
        sensitivity=sensitivity,
        drift=drift,
        claims=claims,
        report=report,
        source=source,
        text=text,
        robot_lock=robot_lock,
        robot_tip_link=robot_tip_link,
    )
    _check_sizes(defn)
    return defn


def _move_end(ref: ReferenceSpec) -> float | None:
    """When the reference reaches its goal, s (None for a sinusoid, which never does)."""
    if ref.type == "sinusoid":
        return None
    return ref.t_start + (0.0 if ref.type == "step" else ref.move_time)


def _swept_values(defn: ExperimentDefinition, parameter: str) -> list[tuple[str, float]]:
    """(dotted key, value) of every value the sensitivity sweeps give ``parameter``."""
    if defn.sensitivity is None:
        return []
    return [
        (f"sensitivity.sweeps[{i}].values", v)
        for i, sw in enumerate(defn.sensitivity.sweeps)
        if sw.parameter == parameter
        for v in sw.values
    ]


def _check_sizes(defn: ExperimentDefinition) -> None:
    """The checks of a parsed file that need several of its keys: every horizon is whole
    samples, holds its move and fits :data:`~armcontrol.simulation.batch.MAX_RUN_BYTES` and
    :data:`~armcontrol.simulation.batch.MAX_RUN_STEPS`; the noise's correlation time is whole
    RK4 steps; the tuning budget, the noise level and the dpi are within their limits. Each
    error names the key and says what the value would cost."""
    src = defn.source

    def err(key: str, message: str) -> ExperimentFileError:
        return file_error(src, key, message)

    ts, n = defn.sample_time, len(defn.reference.start_deg)

    def samples(key: str, value: float, what: str = "a horizon") -> int:
        steps = round(value / ts)
        if steps < 1 or abs(steps * ts - value) > 1e-9 * max(1.0, value):
            raise err(
                key,
                f"{what} must be a whole number of experiment.sample_time = {ts:g} s, got "
                f"{value:.12g} s (nearest: {max(1, steps) * ts:.12g} s); nothing is rounded",
            )
        return int(steps)

    def horizon(key: str, value: float, ref: ReferenceSpec, ref_key: str) -> int:
        steps = samples(key, value)
        end = _move_end(ref)
        if end is not None and end > value * (1 + 1e-12):
            raise err(
                key,
                f"the horizon of {value:g} s ends before the move of '{ref_key}' does "
                f"(t_start + move_time = {end:g} s): its metrics and the claims would be "
                f"those of an unfinished move; lengthen the horizon or shorten the move",
            )
        work = steps * defn.substeps
        if work > MAX_RUN_STEPS:
            raise err(
                key,
                f"{value:g} s is {steps:,} samples × {defn.substeps} RK4 sub-steps = "
                f"{work:.3g} RK4 steps per run (> MAX_RUN_STEPS = {MAX_RUN_STEPS:.3g}): about "
                f"{format_seconds(work * 10e-6)} per run at ~10 µs per step",
            )
        need = run_bytes(steps, n, RunSize())
        if need > MAX_RUN_BYTES:
            raise err(
                key,
                f"{value:g} s is {steps:,} samples: the reference and the logs of one run take "
                f"at least {format_bytes(need)} (> MAX_RUN_BYTES = {format_bytes(MAX_RUN_BYTES)})",
            )
        return steps

    horizon("experiment.duration", defn.duration, defn.reference, "reference")
    for i, sc in enumerate(defn.scenarios):
        key = f"scenarios[{i}].duration" if sc.duration is not None else "experiment.duration"
        ref_key = f"scenarios[{i}].reference" if sc.reference is not None else "reference"
        horizon(key, sc.duration or defn.duration, sc.reference or defn.reference, ref_key)
    tsc = defn.tuning.scenario
    tune_steps = horizon(
        "tuning.scenario.duration" if tsc.duration is not None else "experiment.duration",
        tsc.duration or defn.duration,
        tsc.reference or defn.reference,
        "tuning.scenario.reference" if tsc.reference is not None else "reference",
    )
    if defn.sensitivity is not None:
        horizon("sensitivity.duration", defn.sensitivity.duration, defn.reference, "reference")
    if defn.drift is not None:
        horizon("drift.duration", defn.drift.duration, defn.reference, "reference")
        samples("drift.trace_step", defn.drift.trace_step, "the trace step")

    h = ts / defn.substeps
    ratio = defn.disturbance.correlation_time / h
    if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-6:
        raise err(
            "disturbance.correlation_time",
            f"must be a whole number of RK4 steps h = sample_time / substeps = {h:g} s, "
            f"got {defn.disturbance.correlation_time:g} s",
        )
    levels = [("disturbance.level", defn.disturbance.level)]
    for key, level in levels + _swept_values(defn, "disturbance_level"):
        if level > MAX_DISTURBANCE_LEVEL:
            raise err(
                key,
                f"noise level {level:g} exceeds MAX_DISTURBANCE_LEVEL = "
                f"{MAX_DISTURBANCE_LEVEL:g}: its std would be {level:g} times the RMS of the "
                f"torque the move needs (the paper's is 0.4)",
            )

    evals = defn.tuning.evaluations
    if evals > MAX_TUNING_EVALUATIONS:
        per_eval = sum(
            tune_steps * defn.substeps * CONTROLLERS[c.type].estimated_step_seconds({**c.params})
            for c in defn.controllers.values()
            if c.tune
        )
        raise err(
            "tuning.evaluations",
            f"{evals:,} exceeds MAX_TUNING_EVALUATIONS = {MAX_TUNING_EVALUATIONS:,}: one run "
            f"of the tuning scenario per point and tuned controller, about "
            f"{format_seconds(evals * per_eval)} of compute",
        )

    dpi = defn.report.dpi
    if dpi > MAX_DPI:
        from ..figures import report_figure_sizes

        sweeps = len(defn.sensitivity.sweeps) if defn.sensitivity is not None else 0
        sizes = report_figure_sizes(n, len(defn.report.figure_controllers), sweeps).values()
        w, hgt = max(sizes, key=lambda wh: wh[0] * wh[1])
        raise err(
            "report.dpi",
            f"{dpi} exceeds MAX_DPI = {MAX_DPI}: the largest figure ({w:g} × {hgt:g} in) "
            f"would be {w * dpi:,.0f} × {hgt * dpi:,.0f} px, "
            f"{format_bytes(4 * w * hgt * dpi * dpi)} of RGBA while it is drawn",
        )


# ------------------------------------------------------------------------------------------
# cross-checks against the robot and the controllers
# ------------------------------------------------------------------------------------------


def validate_experiment(defn: ExperimentDefinition) -> Manipulator:
    """Cross-check a parsed definition; return the nominal robot model.

    Checks: the robot exists and the trajectories match its joint count and stay within its
    joint limits (for every amplitude of a sweep); every named plant, scenario and controller
    exists; friction is only asked of the PUMA 560; every controller parameter (fixed, tuned,
    drift override, ``estimator_options``) is a parameter of its constructor (by
    :func:`inspect.signature`) and not also set by the shared gains; and every controller can be
    built with the nominal model at its fixed parameters, at both ends of each range of its
    search space and at each of its choices.

    Parameters
    ----------
    defn : ExperimentDefinition
        From :func:`parse_experiment`.

    Raises
    ------
    ExperimentFileError
        Naming the file and the key.
    """
    src = defn.source

    def err(key: str, message: str) -> ExperimentFileError:
        return file_error(src, key, message)

    if defn.robot.lower().endswith(".urdf"):
        if not Path(defn.robot).is_file():
            raise err("experiment.robot", f"URDF file not found: {defn.robot}")
    elif defn.robot not in ROBOTS:
        raise err(
            "experiment.robot",
            f"must be one of {sorted(ROBOTS)} or a path to a .urdf file, got {defn.robot!r}",
        )
    robot = _load_robot(defn, err)
    n = robot.n_joints
    lim = np.rad2deg(robot.joint_limits)

    def check_reference(ref: ReferenceSpec, key: str, amplitudes: Sequence[float] = (1.0,)) -> None:
        if len(ref.start_deg) != n:
            raise err(f"{key}.start_deg", f"must have {n} entries (one per joint of {defn.robot})")
        for amp in amplitudes:
            r = ref.scaled(amp)
            for what, vec in (("start_deg", r.start_deg), ("goal_deg", r.goal_deg)):
                for j, v in enumerate(vec):
                    if not lim[j, 0] <= v <= lim[j, 1]:
                        scale = "" if amp == 1.0 else f" at amplitude {amp:g}"
                        raise err(
                            f"{key}.{what}",
                            f"joint {j + 1} = {v:g} deg{scale} is outside "
                            f"the joint limits [{lim[j, 0]:g}, {lim[j, 1]:g}] deg",
                        )

    amps = [1.0]
    if defn.sensitivity is not None:
        for sw in defn.sensitivity.sweeps:
            if sw.parameter == "amplitude":
                amps.extend(sw.values)
    check_reference(defn.reference, "reference", amps)
    sharing = [k for k, c in defn.controllers.items() if c.shared != "none"]
    if sharing and not defn.kp:
        raise err(
            f"controllers.{sharing[0]}.shared",
            "takes the shared gains of [gains], but the file has no [gains] table",
        )
    for gname, g in (("kp", defn.kp), ("kv", defn.kv)):
        if len(g) not in (0, 1, n):
            raise err(f"gains.{gname}", f"must be a number or a list of {n}, got {len(g)} values")

    kp_v = np.broadcast_to(np.array(defn.kp or (1.0,)), (n,))
    kv_v = np.broadcast_to(np.array(defn.kv or (2.0,)), (n,))
    if any(c.shared == "sliding" for c in defn.controllers.values()) and np.any(
        kv_v**2 < 4 * kp_v - 1e-12
    ):
        raise err(
            "gains.kv",
            "λ and A are matched to the PD only if kv² >= 4 kp (real poles); "
            f"got kp = {list(defn.kp)}, kv = {list(defn.kv)}",
        )
    is_puma = defn.robot.startswith("puma")
    heaviest = MAX_PAYLOAD_RATIO * float(np.sum(robot.link_masses()))
    payloads = [
        (f"plants.{pname}.payload_mass", p.payload_mass) for pname, p in defn.plants.items()
    ] + [
        (f"plants.{pname}.change.payload_mass", p.change.payload_mass)
        for pname, p in defn.plants.items()
        if p.change is not None and p.change.payload_mass is not None
    ]
    for key, mass in payloads + _swept_values(defn, "payload_mass"):
        if mass > heaviest:
            raise err(
                key,
                f"payload {mass:g} kg exceeds MAX_PAYLOAD_RATIO × the mass of {defn.robot} = "
                f"{heaviest:.4g} kg",
            )
    for pname, p in defn.plants.items():
        frictions = [(f"plants.{pname}.friction_scale", p.friction_scale)]
        if p.change is not None and p.change.friction_scale is not None:
            frictions.append((f"plants.{pname}.change.friction_scale", p.change.friction_scale))
        for key, scale in frictions:
            if scale > 0 and not is_puma:
                raise err(
                    key, "plant friction uses the PUMA 560 data; it must be 0 for " + defn.robot
                )
            if scale > 0 and defn.robot_lock:
                # The published friction is per joint of the unlocked arm; after a lock the
                # joints it would be given to are not those.
                raise err(
                    key,
                    "plant friction uses the PUMA 560 data of the unlocked arm; it must be 0 "
                    'with [experiment.lock] (use robot = "puma560-3dof" for the arm of the '
                    "paper)",
                )

    def check_plant(name: str, key: str) -> None:
        if name not in defn.plants:
            raise err(key, f"unknown plant {name!r}; defined: {sorted(defn.plants)}")

    names = [s.name for s in defn.scenarios]
    if len(set(names)) != len(names):
        raise err("scenarios", f"scenario names must be unique, got {names}")
    for i, s in enumerate(defn.scenarios):
        check_plant(s.plant, f"scenarios[{i}].plant")
        if s.reference is not None:
            check_reference(s.reference, f"scenarios[{i}].reference")
    check_plant(defn.tuning.scenario.plant, "tuning.scenario.plant")
    if defn.tuning.scenario.reference is not None:
        check_reference(defn.tuning.scenario.reference, "tuning.scenario.reference")

    # a change must happen in every run on its plant: it must start by the run's last sample
    uses = [
        (s.plant, s.duration or defn.duration, f"scenarios[{i}]")
        for i, s in enumerate(defn.scenarios)
    ] + [(defn.tuning.scenario.plant, defn.tuning.scenario.duration or defn.duration, "tuning")]
    if defn.sensitivity is not None:
        uses += [
            (sw.plant, defn.sensitivity.duration, f"sensitivity.sweeps[{i}]")
            for i, sw in enumerate(defn.sensitivity.sweeps)
        ]
    if defn.drift is not None:
        uses.append((defn.drift.plant, defn.drift.duration, "drift"))
    for pname, horizon, where in uses:
        change = defn.plants[pname].change
        last = horizon - defn.sample_time
        if change is not None and change.start > last + 1e-9 * max(1.0, last):
            raise err(
                f"plants.{pname}.change.start",
                f"the change starts at {change.start:g} s, after the last sample instant "
                f"({last:g} s) of the {horizon:g} s run of {where} on plant {pname!r}: it "
                f"would not happen in it",
            )

    ctrls = defn.controllers
    if not ctrls:
        raise err("controllers", "must define at least one controller")
    for c in ctrls.values():
        _check_controller(defn, c, robot, err)

    def check_ctrl(name: str, key: str, ctype: str | None = None) -> None:
        if name not in ctrls:
            raise err(key, f"unknown controller {name!r}; defined: {sorted(ctrls)}")
        if ctype is not None and ctrls[name].type != ctype:
            raise err(
                key, f"controller {name!r} must be of type {ctype!r}, is {ctrls[name].type!r}"
            )

    def integral(c: ControllerSpec) -> bool:
        return "ki" in c.params or any(d.name == "ki" for d in c.tune)

    if not any(
        c.type == "idc" and not integral(c) and c.equivalent_of is None for c in ctrls.values()
    ):
        raise err("controllers", "the comparison needs a plain IDC (type 'idc', no ki)")
    if not any(c.type == "aidlc" for c in ctrls.values()):
        raise err("controllers", "the comparison needs a controller of type 'aidlc'")

    rep = defn.report
    check_plant(rep.figures_plant, "report.figures_plant")
    for k in rep.figure_controllers:
        check_ctrl(k, "report.figure_controllers")
    if not any(
        s.plant == rep.figures_plant and not s.disturbance for s in defn.scenarios
    ) or not any(s.plant == rep.figures_plant and s.disturbance for s in defn.scenarios):
        raise err(
            "report.figures_plant",
            f"needs a scenario on plant {rep.figures_plant!r} without and one with disturbance",
        )

    if defn.base_study is not None:
        bs = defn.base_study
        check_ctrl(bs.controller, "base_study.controller", "aidlc")
        from ...controllers.aidlc import BASES

        for b in bs.bases:
            if b not in BASES:
                raise err("base_study.bases", f"must be among {list(BASES)}, got {b!r}")
        for sname in bs.scenarios:
            if sname not in names:
                raise err("base_study.scenarios", f"unknown scenario {sname!r}; defined: {names}")
        if "fuzzy" in bs.bases and not any(c.type == "fidlc" for c in ctrls.values()):
            raise err("base_study.bases", "base 'fuzzy' uses the FIDLC estimator: define a fidlc")

    if defn.sensitivity is not None:
        for k in defn.sensitivity.controllers:
            check_ctrl(k, "sensitivity.controllers")
        for i, sw in enumerate(defn.sensitivity.sweeps):
            check_plant(sw.plant, f"sensitivity.sweeps[{i}].plant")
            if sw.parameter == "disturbance_level" and not sw.disturbance:
                raise err(
                    f"sensitivity.sweeps[{i}].disturbance",
                    "a sweep of disturbance_level needs disturbance = true",
                )
            if sw.parameter == "friction_scale" and not is_puma and any(sw.values):
                raise err(f"sensitivity.sweeps[{i}].values", "friction needs the PUMA 560")

    if defn.drift is not None:
        d = defn.drift
        check_ctrl(d.controller, "drift.controller", "aidlc")
        check_plant(d.plant, "drift.plant")
        allowed = constructor_parameters(CONTROLLERS["aidlc"])
        base_params = _fixed_params(ctrls[d.controller], robot)
        for vname, over in d.variants.items():
            for pk in over:
                if pk not in allowed:
                    raise err(
                        f"drift.variants.{vname}.{pk}",
                        f"unknown parameter of AdaptiveFuzzySlidingControl{suggest(pk, allowed)}",
                    )
            _try_build(
                ctrls[d.controller], {**base_params, **over}, robot, err, f"drift.variants.{vname}"
            )
    return robot


def _load_robot(
    defn: ExperimentDefinition, err: Callable[[str, str], ExperimentFileError]
) -> Manipulator:
    """The nominal robot with ``[experiment.lock]`` and ``experiment.tip_link`` applied."""
    try:
        return load_robot(
            defn.robot, lock_joints=dict(defn.robot_lock) or None, tip_link=defn.robot_tip_link
        )
    except JointLockError as exc:
        # The key the error is about, without the Python argument the message starts with.
        message = str(exc)
        if exc.joint is not None:
            key, prefix = f"experiment.lock.{exc.joint}", f"lock_joints[{exc.joint!r}]: "
        elif exc.argument == "tip_link":
            key, prefix = "experiment.tip_link", "tip_link: "
        else:
            key, prefix = "experiment.lock", "lock_joints: "
        raise err(key, message.removeprefix(prefix)) from exc
    except ValueError as exc:
        raise err("experiment.robot", str(exc)) from exc


def _fixed_params(c: ControllerSpec, robot: Manipulator) -> dict[str, Any]:
    """Fixed params with placeholder shared gains and ranges, for a trial build."""
    n = robot.n_joints
    out: dict[str, Any] = {k: v for k, v in c.params.items()}
    for k in SHARED_GAINS[c.shared]:
        out[k] = 10.0
    for k in AUTO_RANGE_PARAMETERS:
        if out.get(k) == "auto":
            out[k] = np.column_stack([-np.ones(n), np.ones(n)])
    est = out.get("estimator_options")
    if isinstance(est, dict):
        est = dict(est)
        for k in AUTO_RANGE_PARAMETERS:
            if est.get(k) == "auto":
                est[k] = np.column_stack([-np.ones(n), np.ones(n)])
        est.setdefault("sets_per_input", 2)
        out["estimator_options"] = est
    return out


def _try_build(
    c: ControllerSpec,
    params: dict[str, Any],
    robot: Manipulator,
    err: Callable[[str, str], ExperimentFileError],
    key: str,
) -> None:
    """Build the controller once with the nominal model; a rejection names ``key``."""
    try:
        CONTROLLERS[c.type](robot, **params)
    except (ArmControlError, TypeError, ValueError) as exc:
        message = f"controller {c.type!r} rejects these values: {exc}"
        if isinstance(exc, TypeError):
            raise type_error(err(key, message)) from None
        raise err(key, message) from None


def _check_controller(
    defn: ExperimentDefinition,
    c: ControllerSpec,
    robot: Manipulator,
    err: Callable[[str, str], ExperimentFileError],
) -> None:
    key = f"controllers.{c.key}"
    cls = CONTROLLERS[c.type]
    allowed = constructor_parameters(cls)
    shared = SHARED_GAINS[c.shared]
    if c.type in ("idc", "fidlc") and c.shared == "sliding":
        raise err(f"{key}.shared", f"type {c.type!r} takes the PD gains: use shared = 'pd'")
    if c.type in ("smc", "aidlc") and c.shared == "pd":
        raise err(f"{key}.shared", f"type {c.type!r} takes lam and a: use shared = 'sliding'")
    for pk in list(c.params) + [d.name for d in c.tune]:
        where = f"{key}.params.{pk}" if pk in c.params else f"{key}.tune.{pk}"
        if pk not in allowed:
            raise err(where, f"unknown parameter of {cls.__name__}{suggest(pk, allowed)}")
        if pk in shared:
            raise err(where, f"{pk} is set by [gains] (shared = {c.shared!r}); remove it here")
    tuned = [d.name for d in c.tune]
    both = sorted(set(tuned) & set(c.params))
    if both:
        raise err(f"{key}.tune.{both[0]}", "is also fixed in params; keep one of the two")
    for pk, v in c.params.items():
        if v == "auto" and pk not in AUTO_RANGE_PARAMETERS:
            raise type_error(err(f"{key}.params.{pk}", "only q_range and dq_range may be 'auto'"))
    est = c.params.get("estimator_options")
    if est is not None:
        if not isinstance(est, dict):
            raise type_error(err(f"{key}.params.estimator_options", "must be a table"))
        eallowed = constructor_parameters(FuzzyNonlinearEstimator)
        for ek in est:
            if ek not in eallowed:
                raise err(
                    f"{key}.params.estimator_options.{ek}",
                    f"unknown parameter of FuzzyNonlinearEstimator{suggest(ek, eallowed)}",
                )
    if c.equivalent_of is not None:
        if c.type != "idc":
            raise err(f"{key}.equivalent_of", "only an 'idc' controller can be a PID equivalent")
        if (
            c.equivalent_of not in defn.controllers
            or defn.controllers[c.equivalent_of].type != "aidlc"
        ):
            raise err(
                f"{key}.equivalent_of",
                f"must name a controller of type 'aidlc', got {c.equivalent_of!r}",
            )
        if c.tune or c.shared != "none" or any(k in c.params for k in ("kp", "kv", "ki")):
            raise err(
                f"{key}.equivalent_of",
                "an equivalent PID takes kp, kv, ki from the adaptive "
                "law: no tune, shared = 'none', no kp/kv/ki in params",
            )
    elif (
        c.type == "idc"
        and c.shared != "pd"
        and not {"kp", "kv"} <= set(c.params) | {d.name for d in c.tune}
    ):
        raise err(
            f"{key}.shared", "an IDC needs kp and kv: tune them, fix them or use shared = 'pd'"
        )

    base = _fixed_params(c, robot)
    if c.equivalent_of is not None:
        base.update(kp=10.0, kv=10.0, ki=1.0)

    def middle(d: SearchDimension) -> Any:
        if d.choices is not None:
            return d.choices[0]
        assert d.low is not None and d.high is not None
        return math.sqrt(d.low * d.high) if d.scale == "log" else 0.5 * (d.low + d.high)

    mid = {d.name: middle(d) for d in c.tune}
    _try_build(c, {**base, **mid}, robot, err, f"{key}.params")
    for d in c.tune:
        # every choice (the search may draw any), or both ends of a range
        ends = list(d.choices) if d.choices is not None else [d.low, d.high]
        for v in ends:
            _try_build(c, {**base, **mid, d.name: v}, robot, err, f"{key}.tune.{d.name}")


# ------------------------------------------------------------------------------------------
# loading
# ------------------------------------------------------------------------------------------


def load_experiment(path: str | Path | None = None) -> ExperimentDefinition:
    """Read, parse and validate an experiment file (default: the shipped ``paper.toml``).

    Parameters
    ----------
    path : str or Path, optional
        A ``.toml`` (or ``.yaml`` with PyYAML) file.

    Raises
    ------
    ExperimentFileError
        For an unreadable file, invalid TOML/YAML, or an unknown, missing or invalid key; the
        message names the file and the key.
    """
    p = paper_experiment_path() if path is None else Path(path)
    data, text = read_file(p)
    defn = parse_experiment(data, source=str(p), text=text)
    validate_experiment(defn)
    return defn
