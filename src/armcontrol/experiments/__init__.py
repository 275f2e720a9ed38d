"""Experiments: studies as data, run in parallel on worker processes, reported.

The generic layer is the experiment file and its schema (:mod:`.definition`), the task graph
and its workers (:mod:`.tasks`), one run in a worker (:mod:`.runs`), figures
(:mod:`.figures`), the plain records they pass around (:mod:`.records`) and the tuning
procedure (:mod:`.tuning`). A study is a folder on top of it: :mod:`.piltan2011` is Section 4
of Piltan et al. (2011) on the 3-joint PUMA 560 — its plan, claims, report and its file,
``piltan2011/paper.toml``, every number of the reproduction. ``armcontrol reproduce [file]``
runs it::

    from armcontrol.experiments import load_experiment, run_experiment

    definition = load_experiment()                  # or load_experiment("my-experiment.toml")
    repro = run_experiment(definition, out="results/reproduce", jobs=0)
    repro.report["claims"]                          # each claim with holds: bool

See docs/reproduction.md for the choices the paper leaves open and how they were made.
"""

from __future__ import annotations

from pathlib import Path

from .piltan2011 import PAPER, evaluate_claims, evaluate_findings, run_experiment
from .piltan2011.definition import (
    ExperimentDefinition,
    load_experiment,
    paper_experiment_path,
    parse_experiment,
    validate_experiment,
)
from .piltan2011.reproduction import Reproduction
from .tasks import start_workers
from .tuning import equivalent_pid, match_sliding_gains

__all__ = [
    "PAPER",
    "ExperimentDefinition",
    "Reproduction",
    "equivalent_pid",
    "evaluate_claims",
    "evaluate_findings",
    "load_experiment",
    "match_sliding_gains",
    "paper_experiment_path",
    "parse_experiment",
    "run_experiment",
    "run_experiment_file",
    "validate_experiment",
]


def run_experiment_file(
    path: str | Path | None,
    *,
    out: str | Path,
    jobs: int = 0,
    duration_scale: float = 1.0,
    progress: bool = True,
    replace: bool = False,
) -> Reproduction:
    """Load, validate and run an experiment file (None: the shipped ``paper.toml``).

    The whole file is validated before anything runs; an unknown or wrong key raises
    :class:`~armcontrol.errors.ExperimentFileError` naming the key and the file. Writes
    ``report.md``, ``results.json``, CSV tables and PNG figures into ``out`` (marked
    ``INCOMPLETE`` until ``manifest.json`` is written last) and prints where. An error or an
    interruption stops the worker processes at once.

    Parameters
    ----------
    path : path or None
        The experiment file.
    out : path
        Output folder.
    jobs : int
        Worker processes (0 = every core, 1 = in this process).
    duration_scale : float
        Multiplies every simulated horizon (a quick check when < 1).
    progress : bool
        Show a progress bar.
    replace : bool
        Replace an earlier result in ``out`` (else a folder that holds one is refused).
    """
    # the workers start while this process reads and checks the file; an error or an
    # interruption stops them at once
    with start_workers(jobs) as pool:
        definition = load_experiment(path)
        repro = run_experiment(
            definition,
            out=out,
            jobs=jobs,
            duration_scale=duration_scale,
            progress=progress,
            pool=pool,
            replace=replace,
        )
    # claims that are true by construction are reported but not counted
    counted = [c for c in repro.report["claims"] if not c.get("construction")]
    held = sum(c["holds"] for c in counted)
    print(
        f"{definition.name}: {held} of {len(counted)} claims of the paper hold; "
        f"{repro.runtime:.1f} s; wrote {Path(out) / 'report.md'}"
    )
    return repro
