"""Fuzzy inference of the adaptive fuzzy controllers (Piltan et al. 2011, eq 38-45, 53-54).

Membership functions (:mod:`~armcontrol.fuzzy.membership`): the Gaussian of eq 40 (without a
factor 1/2), triangular and trapezoidal sets, and even Gaussian partitions.  Zero-order
Takagi-Sugeno systems (:mod:`~armcontrol.fuzzy.rulebase`): full-grid rule bases of Gaussian or
triangular sets evaluated by tensor contractions, general sparse rule bases, and the per-joint
normalised basis of eq 54.  Sums of small grids over subsets of the inputs
(:mod:`~armcontrol.fuzzy.additive`), and rule bases fitted to a function with their size known
before the fit (:mod:`~armcontrol.fuzzy.fit`).
"""

from __future__ import annotations

from .additive import AdditiveRuleBase
from .fit import AnovaFit, FitSize, anova_fit_size, fit_anova, fit_grid, grid_fit_size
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
from .rulebase import MEMBERSHIPS, GridRuleBase, RuleBase, normalized_gaussian_basis

__all__ = [
    "MEMBERSHIPS",
    "AdditiveRuleBase",
    "AnovaFit",
    "FitSize",
    "GaussianMF",
    "GridRuleBase",
    "MembershipFunction",
    "RuleBase",
    "TrapezoidalMF",
    "TriangularMF",
    "anova_fit_size",
    "evenly_spaced_gaussians",
    "fit_anova",
    "fit_grid",
    "gaussian",
    "grid_fit_size",
    "log_gaussian",
    "normalized_gaussian_basis",
    "trapezoidal",
    "triangular",
]
