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
    metrics of :func:`~armcontrol.simulation.simulate_batch`)."""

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
    settings."""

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
    robot_lock: tuple[tuple[str, float], ...] = ()
    robot_tip_link: str | None = None


@dataclass
class RunOutput:
    """What a run returns: its metrics (``Metrics.as_dict()``), facts about the controller, and
    the result or a θ trace if asked for."""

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
    """One figure, drawn and saved by a worker (see :func:`.figures.render_figure`)."""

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
