"""C4 — Adaptive fuzzy sliding inverse dynamic like control, AIDLC (the paper's proposal).

Eq 44–64 and Fig. 5 of the paper, in the reading of method.md C4:

    τ = M̂(q) q̈_r + N̂_base(q, q̇) + A S + K(S)
    K_j(S_j) = θ_jᵀ ζ_j(S_j)                      (eq 53)
    ζ_j^i(S_j) = μ_i(S_j) / Σ_k μ_k(S_j)           (eq 54)
    θ̇_j = γ_j S_j ζ_j(S_j)                        (eq 55)
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._types import Array
from .._validation import (
    as_float_array,
    as_fraction,
    as_gain,
    as_int,
    as_positive,
    check_type,
    one_of,
)
from ..errors import InvalidParameterError
from ..fuzzy import evenly_spaced_gaussians
from ..fuzzy.kernels import grid_scratch_size, pack_grid
from ..models import Manipulator
from . import laws
from .base import ControllerFacts, Layout
from .compiled import CompiledController
from .fidlc import FuzzyInverseDynamicControl, FuzzyNonlinearEstimator
from .gains import suggest_gains
from .sliding import check_sampled_stability

#: Choices of the inverse-dynamic-like part N̂_base.
BASES = ("fuzzy", "model", "gravity", "none")
_BASE_CODES = {
    "fuzzy": laws.BASE_FUZZY,
    "model": laws.BASE_MODEL,
    "gravity": laws.BASE_GRAVITY,
    "none": laws.BASE_NONE,
}


def _theta_array(name: str, value: ArrayLike | None, n: int, m: int) -> Array | None:
    """θ-shaped (n, M) array from a scalar, a per-joint (n,) vector or an (n, M) array."""
    if value is None:
        return None
    arr = as_float_array(name, value, copy=True)
    if arr.ndim == 0:
        arr = np.full((n, m), float(arr))
    elif arr.shape == (n,):
        arr = np.repeat(arr[:, None], m, axis=1)
    if arr.shape != (n, m) or not np.all(np.isfinite(arr)):
        raise InvalidParameterError(
            f"{name} must be finite and a scalar, ({n},) or ({n}, {m}), got shape {arr.shape}"
        )
    return arr


class AdaptiveFuzzySlidingControl(CompiledController):
    """AIDLC: per-joint SISO adaptive fuzzy compensators on the sliding surface (method.md C4).

    Each joint j has one small zero-order TSK system with the single input S_j and M Gaussian
    sets spread evenly over [−s_range_j, s_range_j]; its M consequents θ_j are adapted by
    eq 55. The law is integrated exactly once per control sample by forward Euler:
    τ_k uses θ_k, then θ_{k+1} = θ_k + T_s θ̇_k (with the safeguards below applied).

    Sign check: K enters τ with +; when S_j > 0 (the joint lags) θ̇_j > 0, K_j grows, τ_j grows.

    Parameters
    ----------
    model : Manipulator
        Nominal model (M̂, and N̂_base).
    lam : float or (n,) array, > 0 [1/s]
        Λ of S = ė + Λe.
    a : float or (n,) array, > 0, optional [N·m·s/rad]
        A, linear feedback on S. Default: 2ω M̂_jj with ω = 10 rad/s and M̂_jj = 1/(M̂⁻¹)_jj at the
        neutral configuration (:func:`~armcontrol.controllers.gains.suggest_gains`).
    adaptation_rate : float or (n,) array, > 0, optional [N·m/rad]
        γ_j of eq 55 (θ̇ = γ S ζ with θ in N·m and S in rad/s). Default: ω² M̂_jj / c_j with
        c_j = Σ_i ζ_ji(0)², so that the law linearised at S = 0 has a triple pole at −ω.
    n_sets : int, >= 2
        M, Gaussian sets per joint on S_j.
    s_range : float or (n,) array, > 0 [rad/s]
        Half-width of the interval of S_j covered by the sets.
    overlap : float in (0, 1) [dimensionless]
        Membership at which neighbouring sets cross.
    base : "fuzzy", "model", "gravity" or "none"
        N̂_base: the FIDLC fuzzy estimator of N̂(q, q̇) (the paper's "fuzzy compensator to
        estimate the nonlinear equivalent part"), the Slotine–Li model term Ĉ(q, q̇) q̇_r + Ĝ(q),
        gravity Ĝ(q) only, or nothing (the adaptive part then learns all of it online).
    base_estimator : FuzzyNonlinearEstimator, optional
        For ``base="fuzzy"``: a ready estimator (else one is built with ``estimator_options``).
    estimator_options : dict, optional
        Keyword arguments of :class:`FuzzyNonlinearEstimator` for ``base="fuzzy"``.
    theta0 : float, (n,) or (n, M) array [N·m]
        Initial θ.
    theta_bound : float or (n,) array, optional [N·m]
        Parameter projection onto [−bound_j, bound_j]; None (default) is the paper's plain law.
    sigma : float, >= 0 [rad/(N·m·s)]
        σ-modification: θ̇_j = γ_j (S_j ζ_j − σ θ_j); 0 (default) is the plain law.
    dead_zone : float or (n,) array, >= 0 [rad/s]
        No adaptation while ``|S_j| <= dead_zone_j``; 0 (default) is the plain law.
    theta_star : float, (n,) or (n, M) array, optional [N·m]
        The ideal θ* used in the logged Lyapunov function V (eq 57–64); without it V is
        logged about θ* = 0, i.e. its θ term then measures parameter growth.

    Notes
    -----
    ``reset(sample_time)`` rejects an A that the sampled loop cannot sustain
    (T_s λ_max(M̂⁻¹A) >= 2, see :func:`~armcontrol.controllers.sliding.check_sampled_stability`).
    The law is :func:`armcontrol.controllers.laws.aidlc_law`; its state is θ, shape (n, M).
    """

    name = "aidlc"
    kind = laws.AIDLC
    step_seconds = 11e-6

    def __init__(
        self,
        model: Manipulator,
        lam: float | ArrayLike = 10.0,
        a: float | ArrayLike | None = None,
        adaptation_rate: float | ArrayLike | None = None,
        *,
        n_sets: int = 7,
        s_range: float | ArrayLike = 1.0,
        overlap: float = 0.5,
        base: str = "model",
        base_estimator: FuzzyNonlinearEstimator | None = None,
        estimator_options: dict[str, Any] | None = None,
        theta0: float | ArrayLike = 0.0,
        theta_bound: float | ArrayLike | None = None,
        sigma: float = 0.0,
        dead_zone: float | ArrayLike = 0.0,
        theta_star: float | ArrayLike | None = None,
    ) -> None:
        super().__init__(model)
        n = self.n_joints
        self.lam = as_gain("lam", lam, n)
        self.n_sets = as_int("n_sets", n_sets, minimum=2)
        self.s_range = as_gain("s_range", s_range, n)
        self.overlap = as_fraction("overlap", overlap)
        if a is None or adaptation_rate is None:
            fit = suggest_gains(
                "aidlc", model, n_sets=self.n_sets, overlap=self.overlap, s_range=self.s_range
            )
            a = fit["a"] if a is None else a
            adaptation_rate = fit["adaptation_rate"] if adaptation_rate is None else adaptation_rate
        self.a = as_gain("a", a, n)
        self.adaptation_rate = as_gain("adaptation_rate", adaptation_rate, n)
        self.base = one_of("base", base, BASES)
        if estimator_options is not None:
            check_type("estimator_options", estimator_options, Mapping, "a dict of options")
        self.estimator_options = dict(estimator_options or {})
        parts = [evenly_spaced_gaussians(-r, r, self.n_sets, overlap) for r in self.s_range]
        self.centers = np.array([c for c, _ in parts])
        self.widths = np.array([w for _, w in parts])
        theta0_arr = _theta_array("theta0", theta0, n, self.n_sets)
        assert theta0_arr is not None
        self.theta0 = theta0_arr
        self.theta_bound = None if theta_bound is None else as_gain("theta_bound", theta_bound, n)
        if self.theta_bound is not None and np.any(np.abs(self.theta0) > self.theta_bound[:, None]):
            raise InvalidParameterError("theta0 must lie within [-theta_bound, theta_bound]")
        self.sigma = as_positive("sigma", sigma, allow_zero=True)
        self.dead_zone = as_gain("dead_zone", dead_zone, n, allow_zero=True)
        self.theta_star = _theta_array("theta_star", theta_star, n, self.n_sets)
        self.base_estimator: FuzzyNonlinearEstimator | None = None
        if self.base == "fuzzy":
            if base_estimator is None:
                base_estimator = FuzzyNonlinearEstimator(model, **(estimator_options or {}))
            check_type(
                "base_estimator",
                base_estimator,
                FuzzyNonlinearEstimator,
                "a FuzzyNonlinearEstimator",
            )
            self.base_estimator = base_estimator.fit()  # a no-op for a fitted estimator
        elif base_estimator is not None or estimator_options:
            raise InvalidParameterError("base_estimator/estimator_options need base='fuzzy'")
        m = self.n_sets
        zeros = np.zeros(n)
        self._p = np.concatenate(
            [
                [
                    float(m),
                    float(self.theta_bound is not None),
                    float(self.theta_star is not None),
                    float(_BASE_CODES[self.base]),
                    self.sigma,
                ],
                self.lam,
                self.a,
                self.adaptation_rate,
                self.centers.reshape(-1),
                self.widths.reshape(-1),
                zeros if self.theta_bound is None else self.theta_bound,
                self.dead_zone,
                np.zeros(n * m) if self.theta_star is None else self.theta_star.reshape(-1),
            ]
        )
        if self.base_estimator is not None:
            self._aux = pack_grid(self.base_estimator.rule_base)
        self._cwork_size = 8 * n + n * m + grid_scratch_size(self._aux)
        self._state_layout = Layout((("theta", (n, m)),))
        self._signal_layout = Layout(
            (
                ("sliding_surface", (n,)),
                ("theta", (n, m)),
                ("compensation", (n,)),
                ("lyapunov", ()),
            )
        )

    # -- state -----------------------------------------------------------------------------
    def check_sample_time(self, sample_time: float) -> float:
        ts = super().check_sample_time(sample_time)
        check_sampled_stability(self.model, self.a, ts, "a")
        return ts

    def initial_state(self, sample_time: float) -> Array:
        """θ(0) = ``theta0``, flattened (row j = joint j), after the checks against ``sample_time``."""
        self.check_sample_time(sample_time)
        return self.theta0.reshape(-1).copy()

    @property
    def theta(self) -> Array:
        """The held θ, shape (n, M), N·m (a copy)."""
        return self.state["theta"]

    @property
    def n_rules(self) -> int:
        """Adjustable rules n·M (plus the fixed rules of a fuzzy N̂_base, if any)."""
        extra = 0 if self.base_estimator is None else self.base_estimator.n_rules
        return self.n_joints * self.n_sets + extra

    def facts(self) -> ControllerFacts:
        units = {"sliding_surface": "rad/s", "theta": "N·m", "compensation": "N·m"}
        # V = ½ Sᵀ M̂ S + Σ θ̃²/(2γ): kg·m²·(rad/s)², i.e. J
        return ControllerFacts(
            n_rules=self.n_rules,
            estimator=self.base_estimator,
            signal_units={**units, "lyapunov": "J"},
        )

    @classmethod
    def estimated_step_seconds(cls, params: Mapping[str, Any]) -> float:
        """Rough cost of one closed-loop sample with these constructor ``params``, s."""
        # a fuzzy N̂_base adds one rule-base evaluation per sample
        fuzzy = params.get("base", "model") == "fuzzy"
        return cls.step_seconds + (FuzzyInverseDynamicControl.step_seconds if fuzzy else 0.0)

    def _parameter(self, name: str) -> Any:
        if name == "estimator_options":
            return self.estimator_options or None
        return super()._parameter(name)
