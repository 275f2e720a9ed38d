"""Fuzzy inference of the adaptive fuzzy controllers (Piltan et al. 2011, eq 38-45, 53-54).

Membership functions (:mod:`~armcontrol.fuzzy.membership`): the Gaussian of eq 40 (without a
factor 1/2), triangular and trapezoidal sets, and even Gaussian partitions.  Zero-order
Takagi-Sugeno systems (:mod:`~armcontrol.fuzzy.rulebase`): full-grid rule bases evaluated by
tensor contractions, general sparse rule bases, and the per-joint normalised basis of eq 54.
"""

from __future__ import annotations

from .membership import (
    GaussianMF,
    MembershipFunction,
    TrapezoidalMF,
    TriangularMF,
    evenly_spaced_gaussians,
    gaussian,
    log_gaussian,
    trapezoidal,
    triangular,
)
from .rulebase import GridRuleBase, RuleBase, normalized_gaussian_basis

__all__ = [
    "GaussianMF",
    "GridRuleBase",
    "MembershipFunction",
    "RuleBase",
    "TrapezoidalMF",
    "TriangularMF",
    "evenly_spaced_gaussians",
    "gaussian",
    "log_gaussian",
    "normalized_gaussian_basis",
    "trapezoidal",
    "triangular",
]
