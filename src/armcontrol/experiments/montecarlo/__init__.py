"""The Monte Carlo study: N uncertain plants drawn from stated distributions, every controller
on the same plants and noise, statistics with intervals and paired verdicts.

``armcontrol montecarlo FILE.toml`` runs it; the shipped study is ``puma560.toml``.
"""

from pathlib import Path
from typing import Any

from .definition import (
    ComparisonSpec,
    MonteCarloDefinition,
    RunSpec,
    load_montecarlo,
    montecarlo_experiment_path,
    parse_montecarlo,
)
from .report import write_report
from .sampling import DISTRIBUTIONS, QUANTITIES, Distribution, PlantSamples, draw_plants
from .study import Chunk, ChunkResult, Executor, ResumeError, StudyResult, run_chunk, run_study

__all__ = [
    "DISTRIBUTIONS",
    "QUANTITIES",
    "Chunk",
    "ChunkResult",
    "ComparisonSpec",
    "Distribution",
    "Executor",
    "MonteCarloDefinition",
    "PlantSamples",
    "ResumeError",
    "RunSpec",
    "StudyResult",
    "draw_plants",
    "load_montecarlo",
    "montecarlo_experiment_path",
    "parse_montecarlo",
    "run_chunk",
    "run_montecarlo_file",
    "run_study",
    "write_report",
]


def run_montecarlo_file(
    path: str | Path | None,
    out: str | Path,
    *,
    count: int | None = None,
    chunk_size: int | None = None,
    jobs: int = 0,
    scheduler: str | None = None,
    dask_workers: int | None = None,
    resume: bool = False,
    replace: bool = False,
    figures: bool = True,
    progress: bool = False,
) -> dict[str, Any]:
    """Load a study, run it (local pool, or Dask with ``scheduler`` / ``dask_workers``) and
    write its report; returns the summary. The arguments are those of :func:`run_study` and
    :meth:`Executor.dask`; the file is checked before any worker starts."""
    defn = load_montecarlo(path)

    def run(executor: Executor | None) -> StudyResult:
        return run_study(
            defn,
            out,
            executor=executor,
            jobs=jobs,
            count=count,
            chunk_size=chunk_size,
            resume=resume,
            replace=replace,
            progress=progress,
        )

    if scheduler is not None or dask_workers is not None:
        with Executor.dask(scheduler, workers=dask_workers or 2) as ex:
            res = run(ex)
    else:
        res = run(None)
    return write_report(res, out, figures=figures)
