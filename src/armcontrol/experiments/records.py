"""The plain data an experiment passes around: run, tuning and figure tasks, run outputs and
the design (inertias, shared gains). What a study produced as a whole is the study's own record
(:class:`~armcontrol.experiments.piltan2011.reproduction.Reproduction`)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

from .._types import Array
from .definition import EffortSpec, PlantSpec, ReferenceSpec, SearchDimension

__all__ = [
    "BatchOutput",
    "Design",
    "FigureTask",
    "RunOutput",
    "RunTask",
    "TuneTask",
]


@dataclass(frozen=True)
class RunTask:
    """One closed-loop run, as plain data (built into models inside the worker).

    ``keep``: "none" (metrics only), "full" (the whole :class:`SimulationResult` with the
    controller's signals) or "theta" (metrics plus the trace of max |θ| every ``trace_step``).
    ``seeds``: if given, the run is repeated with each of these noise seeds as one batch
    (metrics only, ``seed`` and ``keep`` unused) and returns a :class:`BatchOutput`.

    Attributes
    ----------
    key : str
        The task's key in the plan's graph (e.g. ``main/<scenario>/<controller>``).
    controller_type : str
        A name of :data:`armcontrol.controllers.CONTROLLERS`.
    label : str
        The controller's label in tables and figures (``[controllers.<key>] label``).
    params : mapping
        The controller's constructor parameters as plain data (see :func:`.runs.param_arrays`).
    robot : str
        The robot, a shipped name or a URDF path (``[experiment] robot``).
    plant : PlantSpec
        How the true plant differs from the nominal model.
    reference : ReferenceSpec
        The trajectory.
    duration : float, s
        Horizon (a whole number of samples).
    sample_time : float, s
        Control period.
    substeps : int
        RK4 steps per sample.
    noise_std : tuple of float, N·m, or None
        Per-joint std of the band-limited torque noise; None: no noise.
    correlation_time : float, s
        How long each sample of the noise is held.
    seed : int
        Noise seed of a single run.
    keep : str
        What a single run returns, see above.
    trace_step : float, s
        Spacing of the θ trace of ``keep = "theta"``.
    robot_lock : tuple of (joint name, value) pairs, rad or m
        Joints of the robot locked at values (``[experiment.lock]``).
    robot_tip_link : str or None
        The link the kept chain ends at (``[experiment] tip_link``); None: the whole robot.
    seeds : tuple of int
        Noise seeds of a run over many seeds, see above.
    """

    key: str
    controller_type: str
    label: str
    params: Mapping[str, Any]
    robot: str
    plant: PlantSpec
    reference: ReferenceSpec
    duration: float
    sample_time: float
    substeps: int
    noise_std: tuple[float, ...] | None
    correlation_time: float
    seed: int
    keep: str = "none"
    trace_step: float = 0.05
    #: The robot's locked joints and tip link (``[experiment.lock]``, ``experiment.tip_link``).
    robot_lock: tuple[tuple[str, float], ...] = ()
    robot_tip_link: str | None = None
    seeds: tuple[int, ...] = ()


@dataclass
class BatchOutput:
    """What a run over many noise seeds returns: per seed, whether it completed (else why
    not) and its total metrics (``totals[name][i]`` for ``seeds[i]``; those of the online
    metrics of :func:`~armcontrol.simulation.simulate_batch`).

    Attributes
    ----------
    key, label : str
        Those of the :class:`RunTask`.
    seeds : list of int
        The noise seeds, in the task's order.
    completed : list of bool
        Per seed, whether the run reached the end of the horizon.
    messages : list of str or None
        Per seed, None if it completed, else why not (the engine's failure reason, or the
        controller's rejection of its parameters).
    totals : dict of str to list of float
        Total metrics per seed (empty when the controller rejected its parameters).
    wall_time : float, s
        Wall-clock time of the whole batch.
    """

    key: str
    label: str
    seeds: list[int]
    completed: list[bool]
    messages: list[str | None]
    totals: dict[str, list[float]]
    wall_time: float


@dataclass(frozen=True)
class TuneTask:
    """The tuning of one controller, as plain data (run by
    :func:`~armcontrol.experiments.tuning.tune` in a worker): the controller's type, fixed
    parameters and search space, the budget, the tuning scenario and the procedure's
    settings.

    Attributes
    ----------
    key : str
        The controller's key in ``[controllers]`` (the tuning's name in its result).
    controller_type : str
        A name of :data:`armcontrol.controllers.CONTROLLERS`.
    label : str
        The controller's label.
    fixed : mapping
        Parameters that are not searched, as plain data.
    space : tuple of SearchDimension
        The search space (``[controllers.<key>] tune``).
    inertia : tuple of float, kg·m²
        Per-joint nominal M̂_jj of the design (:attr:`Design.inertia`), for dimensions with
        ``times_inertia``.
    budget : EffortSpec or None
        The effort budget (``[tuning.effort]``); None: every completed point is feasible.
    robot, plant, reference, duration, sample_time, substeps, noise_std, correlation_time
        The tuning scenario (``[tuning.scenario]``), as in :class:`RunTask`.
    noise_seed : int
        Seed of the tuning scenario's noise.
    evaluations, refine_evaluations, refine_width, seed, sampler, objective
        The procedure's settings (``[tuning]``, see docs/reproduction.md), passed to
        :func:`~armcontrol.experiments.tuning.tune`; ``seed`` is the design's seed.
    designs : (first, second)
        The stages' unit designs (:func:`~armcontrol.experiments.tuning.stage_designs` of the
        settings above; ``second`` None without a second stage), drawn by the main process.
    robot_lock, robot_tip_link
        As in :class:`RunTask`.
    """

    key: str
    controller_type: str
    label: str
    fixed: Mapping[str, Any]
    space: tuple[SearchDimension, ...]
    inertia: tuple[float, ...]
    budget: EffortSpec | None
    robot: str
    plant: PlantSpec
    reference: ReferenceSpec
    duration: float
    sample_time: float
    substeps: int
    noise_std: tuple[float, ...] | None
    correlation_time: float
    noise_seed: int
    evaluations: int
    refine_evaluations: int
    refine_width: float
    seed: int
    sampler: str
    objective: str
    #: The robot's locked joints and tip link, as in :class:`RunTask`.
    designs: tuple[Array, Array | None]
    robot_lock: tuple[tuple[str, float], ...] = ()
    robot_tip_link: str | None = None


@dataclass
class RunOutput:
    """What a run returns: its metrics (``Metrics.as_dict()``), facts about the controller, and
    the result or a θ trace if asked for.

    Attributes
    ----------
    key, label : str
        Those of the :class:`RunTask`.
    completed : bool
        Whether the run reached the end of the horizon.
    message : str or None
        None if it completed, else why not (the simulation error, or the controller's
        rejection of its parameters).
    metrics : dict
        ``Metrics.as_dict()`` of the run (up to a failure; empty if it has too few samples or
        was rejected), with ``controller_time["repeats"]`` the law's time per call (s) for a
        compiled controller.
    info : dict
        Facts about the controller and the run, when they apply: ``n_rules``,
        ``estimator_error``, ``theta_final_max_abs``, ``theta_max_abs``,
        ``rms_error_last_fifth``, ``integral_S2`` (per joint, (rad/s)²·s).
    wall_time : float, s
        Wall-clock time of the run.
    result : SimulationResult or None
        The whole run, for ``keep = "full"``.
    trace : dict or None
        For ``keep = "theta"``: ``t`` (s) and ``theta_max_abs`` (N·m), every ``trace_step``.
    """

    key: str
    label: str
    completed: bool
    message: str | None
    metrics: dict[str, Any]
    info: dict[str, Any]
    wall_time: float
    result: Any = None
    trace: dict[str, list[float]] | None = None


@dataclass(frozen=True)
class FigureTask:
    """One figure, drawn and saved by a worker (see :func:`.figures.render_figure`).

    Attributes
    ----------
    key : str
        The figure's name (its file is ``<key>.png``).
    path : str
        The PNG file to write.
    kind : str
        What to draw (see :func:`.figures.make_figure`).
    title : str
        The figure's title.
    runs : mapping of str to SimulationResult
        The runs to draw, by their label in the legend.
    data : mapping
        Other numbers the kind needs (e.g. ``styles``: label -> line style index).
    dpi : int
        Resolution of the PNG (``[report] dpi``).
    """

    key: str
    path: str
    kind: str
    title: str
    runs: Mapping[str, Any] = field(default_factory=dict)
    data: Mapping[str, Any] = field(default_factory=dict)
    dpi: int = 100


@dataclass(frozen=True)
class Design:
    """The nominal inertias of the design, and the shared gains if the file has any.

    ``inertia``: each joint's nominal M̂_jj averaged along the main trajectory (kg·m²); it
    scales the search dimensions with ``times_inertia``.
    ``kp``, ``kv``: the shared gains of [gains] (acceleration units; empty without [gains]).
    ``lam``, ``a``: Λ and A of SMC/AIDLC matched to (kp, kv), see
    :func:`~armcontrol.experiments.tuning.match_sliding_gains` (empty without [gains]).
    ``coupling``: (M̂⁻¹)_jj·M̂_jj along the trajectory (1 = an uncoupled joint).
    """

    inertia: Array
    kp: Array
    kv: Array
    lam: Array
    a: Array
    coupling: Array

    def as_dict(self) -> dict[str, list[float]]:
        """Every field as a list of floats (for JSON)."""
        return {f.name: [float(x) for x in getattr(self, f.name)] for f in fields(self)}
