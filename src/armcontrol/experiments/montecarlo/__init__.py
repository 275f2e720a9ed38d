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
    :meth:`Executor.dask`; the file is checked before any worker starts.

    Parameters
    ----------
    path : path or None
        The study file (None: the shipped ``puma560.toml``).
    out : path
        Output folder.
    count : int, optional
        Number of plants (default the file's ``plants.count``).
    chunk_size : int, optional
        Plants per task (default the file's ``run.chunk_size``).
    jobs : int
        Workers of the local pool (0: every core; 1: this process); unused on Dask.
    scheduler : str, optional
        Address of a Dask scheduler to run on (e.g. ``tcp://10.0.0.5:8786``).
    dask_workers : int, optional
        Without ``scheduler``: worker processes of a local Dask cluster.
    resume : bool
        Load the finished chunks of an earlier run of the study in ``out``, run only the rest.
    replace : bool
        Replace another result in ``out`` instead of refusing the folder.
    figures : bool
        Draw the figures (see :func:`write_report`).
    progress : bool
        A progress bar over chunks.

    Returns
    -------
    dict
        The summary, as in ``summary.json``.
    """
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
