"""The plain data an experiment passes around: run and figure tasks, run outputs, the design of
shared gains, and the whole reproduction (what the report is written from)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from .._types import Array
from .definition import ExperimentDefinition, PlantSpec, ReferenceSpec
from .tuning import EquivalentPID, TuningResult

__all__ = ["Design", "FigureTask", "Reproduction", "RunOutput", "RunTask"]


@dataclass(frozen=True)
class RunTask:
    """One closed-loop run, as plain data (built into models inside the worker).

    ``keep``: "none" (metrics only), "full" (the whole :class:`SimulationResult` with the
    controller's signals) or "theta" (metrics plus the trace of max |θ| every ``trace_step``).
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
    """Gains shared by the structures (acceleration units) and their torque-unit matches.

    ``inertia``: each joint's nominal M̂_jj averaged along the main trajectory (kg·m²).
    ``lam``, ``a``: Λ and A of SMC/AIDLC matched to (kp, kv), see
    :func:`~armcontrol.experiments.tuning.match_sliding_gains`.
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


@dataclass
class Reproduction:
    """Everything a reproduction produced: the definition, the design, tuning, every run.

    ``runs`` maps a task key (``main/<scenario>/<controller>``, ``base/<scenario>/<base>``,
    ``sweep/<sweep>/<i>/<controller>``, ``drift/<variant>``, ``tune/<controller>/<i>``) to its
    :class:`RunOutput`; ``figures`` maps a figure name to its file.
    """

    definition: ExperimentDefinition
    design: Design
    tuning: dict[str, TuningResult]
    equivalents: dict[str, EquivalentPID]
    runs: dict[str, RunOutput]
    figures: dict[str, Path]
    noise_std: dict[str, list[float]]
    out: Path
    jobs: int
    duration_scale: float
    runtime: float
    params: dict[str, dict[str, Any]]
    report: dict[str, Any] = field(default_factory=dict)
