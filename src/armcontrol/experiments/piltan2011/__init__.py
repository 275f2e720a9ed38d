"""The study of Piltan et al. (2011), Section 4: its file's own sections and checks
(:mod:`.definition`), its plan of runs (:mod:`.plan`), what a reproduction produced
(:mod:`.reproduction`), its claims, numbers and report (:mod:`.claims`, :mod:`.report`), and
its experiment file (``paper.toml``)."""

from pathlib import Path

from .plan import make_design, run_experiment
from .report import PAPER, evaluate_claims, evaluate_findings, write_report

#: The study's experiment file.
EXPERIMENT = Path(__file__).with_name("paper.toml")

__all__ = [
    "EXPERIMENT",
    "PAPER",
    "evaluate_claims",
    "evaluate_findings",
    "make_design",
    "run_experiment",
    "write_report",
]
