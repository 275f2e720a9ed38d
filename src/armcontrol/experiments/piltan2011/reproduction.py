"""What a reproduction of the paper's study produced (:class:`Reproduction`): the report is
written from it."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..records import BatchOutput, Design, RunOutput
from ..tuning import EquivalentPID, TuningResult
from .definition import ExperimentDefinition

__all__ = ["Reproduction"]


@dataclass
class Reproduction:
    """Everything a reproduction produced: the definition, the design, tuning, every run.

    Attributes
    ----------
    definition : ExperimentDefinition
        The experiment file, as run.
    design : Design
        The nominal inertias and the shared gains.
    tuning : dict of str -> TuningResult
        Each tuned controller's tuning.
    equivalents : dict of str -> EquivalentPID
        The PID equivalents (``equivalent_of``), by controller key.
    runs : dict of str -> RunOutput
        Task key (``main/<scenario>/<controller>``, ``base/<scenario>/<base>``,
        ``sweep/<sweep>/<i>/<controller>``, ``drift/<variant>``, ``check/<controller>``) ->
        its output.
    seeds : dict of str -> BatchOutput
        ``<scenario>/<controller>`` of every noisy scenario -> its runs over the noise seeds.
    figures : dict of str -> Path
        Figure name -> its file.
    noise_std : dict of str -> list of float
        Each noisy scenario's per-joint noise std, N·m.
    out : Path
        The result folder.
    jobs : int
        Worker processes used.
    duration_scale : float
        The factor of every simulated horizon.
    runtime : float, s
        Wall time of the whole reproduction.
    params : dict of str -> dict
        Each controller's parameters as run (fixed, shared and tuned).
    report : dict
        The report's data (``claims``, ``findings``, tables), filled in by the report.
    """

    definition: ExperimentDefinition
    design: Design
    tuning: dict[str, TuningResult]
    equivalents: dict[str, EquivalentPID]
    runs: dict[str, RunOutput]
    seeds: dict[str, BatchOutput]
    figures: dict[str, Path]
    noise_std: dict[str, list[float]]
    out: Path
    jobs: int
    duration_scale: float
    runtime: float
    params: dict[str, dict[str, Any]]
    report: dict[str, Any] = field(default_factory=dict)
