"""The sections of an experiment file that the studies share, and their parsers: the
reference, the plants and how they change, the disturbance, the scenarios, the controllers
with their search spaces, the fuzzy rule ranges and the tuning procedure.

Each spec is a frozen dataclass (plain, picklable data); each ``parse_*`` function reads one
table of the file through :class:`~.schema.Table` (every key checked, errors naming the file
and the dotted key) and returns its spec. A study's file parser (``piltan2011/definition.py``,
``montecarlo/definition.py``) puts them together with its own sections; the checks that need
several sections, the robot or the controllers are the study's.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..controllers import CONTROLLERS
from ..errors import ExperimentFileError
from ..references import REFERENCES
from ..simulation.plant import CHANGE_FIELDS, PlantChange
from .gainfile import read_gains
from .schema import (
    Table,
    boolean,
    choices,
    integer,
    nonneg,
    number,
    numbers,
    one_of,
    plain,
    positive,
    string,
    unit_width,
)

__all__ = [
    "ControllerSpec",
    "DisturbanceSpec",
    "EffortSpec",
    "FuzzyRangeSpec",
    "PlantSpec",
    "ReferenceSpec",
    "ScenarioSpec",
    "SearchDimension",
    "TuningSpec",
    "controller_params",
    "parse_controller",
    "parse_dimension",
    "parse_disturbance",
    "parse_fuzzy_ranges",
    "parse_plant",
    "parse_plant_change",
    "parse_reference",
    "parse_scenario",
    "parse_tuning",
]

#: Which shared gains a controller takes: ``pd`` -> kp, kv of [gains]; ``sliding`` -> lam, a
#: matched to that PD (see :func:`armcontrol.experiments.tuning.match_sliding_gains`).
SHARED_GAINS: dict[str, tuple[str, ...]] = {"pd": ("kp", "kv"), "sliding": ("lam", "a"), "none": ()}

#: Controller parameters whose value may be the string "auto" (rule ranges laid over the
#: working range of the trajectory, see [fuzzy_ranges]).
AUTO_RANGE_PARAMETERS = ("q_range", "dq_range")

#: The most points the tuning may try per controller (``tuning.evaluations``); each is one run
#: of the tuning scenario, so the paper's 12 take seconds and this many take hours.
MAX_TUNING_EVALUATIONS = 10_000


# ------------------------------------------------------------------------------------------
# the specs (plain, picklable data)
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ReferenceSpec:
    """A reference of kind ``type`` from ``start_deg`` to ``goal_deg``, then hold; built by
    :func:`armcontrol.references.make_reference`. Angles in degrees in the file, radians
    everywhere else ([reference], or a scenario's own).

    Attributes
    ----------
    start_deg, goal_deg : tuple of float, deg
        Start and goal configuration, one entry per joint.
    move_time : float, s
        Duration of the move (> 0).
    t_start : float, s
        When the move starts.
    blend : float, s
        For the ramp: > 0 replaces the corners by parabolic blends of this length; 0 takes
        q̈_d = 0 there (the paper's Simulink ramp).
    type : str
        Any of :data:`armcontrol.references.REFERENCES`, as on the command line (default the
        paper's ramp).
    frequency : float, Hz
        For a sinusoid, which oscillates about the start with amplitude goal − start.
    """

    start_deg: tuple[float, ...]
    goal_deg: tuple[float, ...]
    move_time: float
    t_start: float = 0.0
    blend: float = 0.0
    type: str = "ramp"
    frequency: float = 0.5

    @property
    def start(self) -> np.ndarray:
        """Start configuration, rad."""
        return np.deg2rad(np.array(self.start_deg, dtype=float))

    @property
    def goal(self) -> np.ndarray:
        """Goal configuration, rad."""
        return np.deg2rad(np.array(self.goal_deg, dtype=float))

    def scaled(self, amplitude: float) -> ReferenceSpec:
        """The same reference with the move (goal − start) times ``amplitude``.

        Parameters
        ----------
        amplitude : float
            Factor of the move; the start is kept.
        """
        start, goal = np.array(self.start_deg), np.array(self.goal_deg)
        new_goal = start + amplitude * (goal - start)
        return replace(self, goal_deg=tuple(float(x) for x in new_goal))

    def build(self) -> Any:
        """The :class:`~armcontrol.references.Reference` (see :func:`make_reference`)."""
        from ..references import make_reference

        return make_reference(
            self.type,
            self.start,
            self.goal,
            move_time=self.move_time,
            t_start=self.t_start,
            blend=self.blend,
            frequency=self.frequency,
        )


@dataclass(frozen=True)
class PlantSpec:
    """How a plant differs from the nominal model ([plants.NAME]).

    Attributes
    ----------
    name : str
        The plant's name (its key in [plants]).
    mass_scale, inertia_scale : float
        Factors of the links' masses and of their inertias.
    payload_mass : float, kg
        A point payload at the tool frame.
    friction_scale : float
        The published PUMA 560 link-side friction (:func:`~armcontrol.models.puma560_friction`)
        times this factor (0 = none).
    change : PlantChange or None
        How those numbers change during the run ([plants.NAME.change]); None: they do not.
    """

    name: str
    mass_scale: float = 1.0
    inertia_scale: float = 1.0
    payload_mass: float = 0.0
    friction_scale: float = 0.0
    change: PlantChange | None = None


@dataclass(frozen=True)
class DisturbanceSpec:
    """Band-limited torque noise ([disturbance]).

    Attributes
    ----------
    level : float
        Per-joint std = ``level`` × RMS of the nominal torque along the scenario's trajectory.
    correlation_time : float, s
        How long each sample of the noise is held.
    """

    level: float = 0.4
    correlation_time: float = 0.01


@dataclass(frozen=True)
class ScenarioSpec:
    """One test condition: a plant, with or without the disturbance ([[scenarios]]).

    Attributes
    ----------
    name : str
        The scenario's name.
    plant : str
        A plant of [plants].
    disturbance : bool
        Whether the run has the torque noise.
    seed : int or None
        Its own noise seed (default: the experiment's).
    duration : float or None, s
        Its own horizon (default: the experiment's).
    reference : ReferenceSpec or None
        Its own trajectory (default: the experiment's).
    """

    name: str
    plant: str
    disturbance: bool
    seed: int | None = None
    duration: float | None = None
    reference: ReferenceSpec | None = None


@dataclass(frozen=True)
class SearchDimension:
    """One tuned parameter ([controllers.NAME.tune.PARAM]).

    Attributes
    ----------
    name : str
        The constructor parameter it sets.
    low, high : float or None
        The range (``low`` < ``high``), or None with ``choices``.
    scale : str
        ``"linear"`` or ``"log"`` (``low`` > 0).
    choices : tuple or None
        The values to choose from, instead of a range.
    times_inertia : bool
        The drawn value is in acceleration units and each joint's parameter is that value
        times the joint's representative inertia M̂_jj.
    """

    name: str
    low: float | None = None
    high: float | None = None
    scale: str = "linear"
    choices: tuple[Any, ...] | None = None
    times_inertia: bool = False


@dataclass(frozen=True)
class ControllerSpec:
    """A controller of the comparison ([controllers.KEY]).

    Attributes
    ----------
    key : str
        Its key in [controllers] (names its runs).
    type : str
        A name of :data:`armcontrol.controllers.CONTROLLERS`.
    label : str
        Its name in the report (default the key in capitals).
    shared : str
        The shared gains it takes (a key of :data:`SHARED_GAINS`: ``"pd"``, ``"sliding"`` or
        ``"none"``).
    params : mapping
        Fixed constructor parameters (its ``gains`` file's, then its [params]).
    tune : tuple of SearchDimension
        The search space of the gains of its own.
    equivalent_of : str or None
        The key of an adaptive controller whose linear PID equivalent near S = 0 this is
        (type ``"idc"`` only).
    """

    key: str
    type: str
    label: str
    shared: str = "none"
    params: Mapping[str, Any] = field(default_factory=dict)
    tune: tuple[SearchDimension, ...] = ()
    equivalent_of: str | None = None


@dataclass(frozen=True)
class FuzzyRangeSpec:
    """``"auto"`` fuzzy rule ranges ([fuzzy_ranges]): the trajectory's range of q (and q̇)
    widened on each side.

    Attributes
    ----------
    q_margin : float
        Widening of the range of q, as a fraction of its span...
    q_margin_min_deg : float, deg
        ... and at least this.
    dq_margin : float
        Widening of the range of q̇, as a fraction of its span...
    dq_margin_min : float, rad/s
        ... and at least this.
    """

    q_margin: float = 0.2
    q_margin_min_deg: float = 5.0
    dq_margin: float = 0.5
    dq_margin_min: float = 0.2


@dataclass(frozen=True)
class EffortSpec:
    """The control-effort budget of the tuning ([tuning.effort]), the same absolute limits for
    every controller.

    Attributes
    ----------
    peak_torque : float, N·m
        A feasible candidate's peak |τ| (largest over joints and samples) is at most this...
    torque_variation : float, N·m
        ... and its torque total variation Σ|Δτ| (summed over the joints; chattering) at most
        this.
    """

    peak_torque: float
    torque_variation: float


@dataclass(frozen=True)
class TuningSpec:
    """The tuning procedure ([tuning]), the same for every controller with a search space.

    Attributes
    ----------
    evaluations : int
        Points of a seeded, scrambled space-filling design (a power of 2 for Sobol).
    seed : int
        One seed for every controller's design.
    scenario : ScenarioSpec
        The tuning scenario ([tuning.scenario]), which differs from the test scenarios.
    objective : str
        What is minimised: ``"iae"``, ``"ise"`` or ``"itae"`` (total over the joints).
    sampler : str
        ``"latin-hypercube"`` or ``"sobol"``.
    effort : EffortSpec or None
        The budget a candidate must keep (None: none).
    refine_evaluations : int
        Then this many points of the same design in a box around the first stage's winner.
    refine_width : float
        Width of that box, in unit coordinates, in (0, 1].
    """

    evaluations: int
    seed: int
    scenario: ScenarioSpec
    objective: str = "iae"
    sampler: str = "latin-hypercube"
    effort: EffortSpec | None = None
    refine_evaluations: int = 0
    refine_width: float = 0.25


# ------------------------------------------------------------------------------------------
# parsing: each reads one table, checks every key and finishes the table
# ------------------------------------------------------------------------------------------


def parse_reference(t: Table) -> ReferenceSpec:
    """A [reference] table (the experiment's or a scenario's).

    Parameters
    ----------
    t : Table
        The table.
    """
    spec = ReferenceSpec(
        start_deg=t.get("start_deg", numbers),
        goal_deg=t.get("goal_deg", numbers),
        move_time=t.get("move_time", positive),
        t_start=t.get("t_start", nonneg, 0.0),
        blend=t.get("blend", nonneg, 0.0),
        type=t.get("type", one_of(sorted(REFERENCES)), "ramp"),
        frequency=t.get("frequency", positive, 0.5),
    )
    t.finish()
    if len(spec.start_deg) != len(spec.goal_deg):
        raise t.error("goal_deg", f"must have as many entries as start_deg ({len(spec.start_deg)})")
    if 2 * spec.blend > spec.move_time:
        raise t.error("blend", f"must be <= move_time / 2 = {spec.move_time / 2:g}")
    return spec


def parse_plant_change(t: Table) -> PlantChange:
    """A [plants.NAME.change] table: when (``start``, ``ramp``, s) and the plant's numbers
    after.

    Parameters
    ----------
    t : Table
        The table.
    """
    start = t.get("start", nonneg)
    ramp = t.get("ramp", nonneg, 0.0)
    after = {
        "mass_scale": t.get("mass_scale", positive, None),
        "inertia_scale": t.get("inertia_scale", positive, None),
        "payload_mass": t.get("payload_mass", nonneg, None),
        "friction_scale": t.get("friction_scale", nonneg, None),
    }
    t.finish()
    if all(v is None for v in after.values()):
        raise t.error_at(
            t.path,
            f"must set at least one of {', '.join(CHANGE_FIELDS)} (the plant's numbers after "
            f"the change)",
        )
    return PlantChange(start, ramp, **after)


def parse_plant(name: str, t: Table) -> PlantSpec:
    """A [plants.NAME] table, with its optional [plants.NAME.change].

    Parameters
    ----------
    name : str
        The plant's name.
    t : Table
        The table.
    """
    change_t = t.optional_table("change")
    spec = PlantSpec(
        name=name,
        mass_scale=t.get("mass_scale", positive, 1.0),
        inertia_scale=t.get("inertia_scale", positive, 1.0),
        payload_mass=t.get("payload_mass", nonneg, 0.0),
        friction_scale=t.get("friction_scale", nonneg, 0.0),
        change=None if change_t is None else parse_plant_change(change_t),
    )
    t.finish()
    return spec


def parse_disturbance(t: Table) -> DisturbanceSpec:
    """A [disturbance] table (``level`` and ``correlation_time`` required).

    Parameters
    ----------
    t : Table
        The table.
    """
    spec = DisturbanceSpec(
        level=t.get("level", nonneg),
        correlation_time=t.get("correlation_time", positive),
    )
    t.finish()
    return spec


def parse_scenario(t: Table, default_name: str | None = None) -> ScenarioSpec:
    """A scenario table ([[scenarios]], or [tuning.scenario]).

    Parameters
    ----------
    t : Table
        The table.
    default_name : str, optional
        The scenario's name, which the table then does not have (the tuning scenario's).
    """
    ref_table = t.optional_table("reference")
    spec = ScenarioSpec(
        name=t.get("name", string) if default_name is None else default_name,
        plant=t.get("plant", string),
        disturbance=t.get("disturbance", boolean),
        seed=t.get("seed", integer(0), None),
        duration=t.get("duration", positive, None),
        reference=None if ref_table is None else parse_reference(ref_table),
    )
    t.finish()
    return spec


def parse_dimension(name: str, t: Table) -> SearchDimension:
    """A [controllers.KEY.tune.NAME] table: a range (``low``, ``high``, ``scale``) or
    ``choices``.

    Parameters
    ----------
    name : str
        The tuned parameter.
    t : Table
        The table.
    """
    if t.has("choices"):
        dim = SearchDimension(
            name=name,
            choices=t.get("choices", choices),
            times_inertia=t.get("times_inertia", boolean, False),
        )
        t.finish()
        return dim
    dim = SearchDimension(
        name=name,
        low=t.get("low", number),
        high=t.get("high", number),
        scale=t.get("scale", one_of(("linear", "log")), "linear"),
        times_inertia=t.get("times_inertia", boolean, False),
    )
    t.finish()
    assert dim.low is not None and dim.high is not None
    if not dim.low < dim.high:
        raise t.error("high", f"must be > low ({dim.low:g}), got {dim.high:g}")
    if dim.scale == "log" and dim.low <= 0:
        raise t.error("low", f"must be > 0 on a log scale, got {dim.low:g}")
    return dim


def controller_params(t: Table, ctype: str) -> dict[str, Any]:
    """A controller table's parameters: those of its ``gains`` file (a path relative to the
    experiment file, as ``armcontrol tune`` writes it), then its ``params`` table, which
    override them.

    Parameters
    ----------
    t : Table
        The controller's table; its ``gains`` and ``params`` keys are read (the caller
        finishes it).
    ctype : str
        The controller's registry name, which a gains file must hold.
    """
    params: dict[str, Any] = {}
    path = t.get("gains", string, None)
    if path is not None:
        where = Path(t.source).parent if t.source not in ("", "<memory>") else Path.cwd()
        try:
            gains = read_gains(where / path)
        except ExperimentFileError as exc:
            raise t.error("gains", str(exc)) from None
        if gains.controller != ctype:
            raise t.error(
                "gains",
                f"{path} holds gains of {gains.controller!r}, this controller is {ctype!r}",
            )
        params.update(gains.params)
    params_t = t.optional_table("params")
    if params_t is not None:
        params.update({k: plain(v) for k, v in params_t.data.items()})
    return params


def parse_controller(key: str, t: Table) -> ControllerSpec:
    """A [controllers.KEY] table: ``type``, ``label``, ``shared``, the parameters (see
    :func:`controller_params`), its search space [controllers.KEY.tune] and
    ``equivalent_of``. The parameter names are checked against the constructor by the study.

    Parameters
    ----------
    key : str
        The controller's key.
    t : Table
        The table.
    """
    ctype = t.get("type", one_of(sorted(CONTROLLERS)))
    params = controller_params(t, ctype)
    tune_t = t.optional_table("tune")
    tune: list[SearchDimension] = []
    if tune_t is not None:
        for name in tune_t.data:
            sub = tune_t.table(name)
            tune.append(parse_dimension(name, sub))
    spec = ControllerSpec(
        key=key,
        type=ctype,
        label=t.get("label", string, key.upper()),
        shared=t.get("shared", one_of(tuple(SHARED_GAINS)), "none"),
        params=params,
        tune=tuple(tune),
        equivalent_of=t.get("equivalent_of", string, None),
    )
    t.finish()
    return spec


def parse_fuzzy_ranges(t: Table) -> FuzzyRangeSpec:
    """A [fuzzy_ranges] table (every key optional).

    Parameters
    ----------
    t : Table
        The table.
    """
    spec = FuzzyRangeSpec(
        q_margin=t.get("q_margin", nonneg, 0.2),
        q_margin_min_deg=t.get("q_margin_min_deg", nonneg, 5.0),
        dq_margin=t.get("dq_margin", nonneg, 0.5),
        dq_margin_min=t.get("dq_margin_min", nonneg, 0.2),
    )
    t.finish()
    return spec


def parse_tuning(t: Table) -> TuningSpec:
    """A [tuning] table, with its [tuning.scenario] and optional [tuning.effort].

    Parameters
    ----------
    t : Table
        The table.
    """
    tscen_t = t.table("scenario")
    eff_t = t.optional_table("effort")
    effort = None
    if eff_t is not None:
        effort = EffortSpec(
            peak_torque=eff_t.get("peak_torque", positive),
            torque_variation=eff_t.get("torque_variation", positive),
        )
        eff_t.finish()
    tuning = TuningSpec(
        evaluations=t.get("evaluations", integer(1)),
        seed=t.get("seed", integer(0)),
        objective=t.get("objective", one_of(("iae", "ise", "itae")), "iae"),
        sampler=t.get("sampler", one_of(("latin-hypercube", "sobol")), "latin-hypercube"),
        scenario=parse_scenario(tscen_t, default_name="tuning"),
        effort=effort,
        refine_evaluations=t.get("refine_evaluations", integer(0), 0),
        refine_width=t.get("refine_width", unit_width, 0.25),
    )
    t.finish()
    for key, count in (
        ("evaluations", tuning.evaluations),
        ("refine_evaluations", tuning.refine_evaluations),
    ):
        if tuning.sampler == "sobol" and count & (count - 1):
            raise t.error(key, f"must be a power of 2 with sampler = 'sobol', got {count}")
    return tuning
