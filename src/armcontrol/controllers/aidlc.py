"""C4 — Adaptive fuzzy sliding inverse dynamic like control, AIDLC (the paper's proposal).

Eq 44–64 and Fig. 5 of the paper, in the reading of method.md C4:

    τ = M̂(q) q̈_r + N̂_base(q, q̇) + A S + K(S)
    K_j(S_j) = θ_jᵀ ζ_j(S_j)                      (eq 53)
    ζ_j^i(S_j) = μ_i(S_j) / Σ_k μ_k(S_j)           (eq 54)
    θ̇_j = γ_j S_j ζ_j(S_j)                        (eq 55)
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validation import as_fraction, as_gain, as_int, as_positive, one_of
from ..errors import InvalidParameterError
from ..fuzzy import evenly_spaced_gaussians, normalized_gaussian_basis
from ..models import Manipulator
from .base import Controller
from .fidlc import FuzzyNonlinearEstimator
from .sliding import SlotineLiTerm, check_sampled_stability, sliding_variables

Array = NDArray[np.float64]

#: Choices of the inverse-dynamic-like part N̂_base.
BASES = ("fuzzy", "model", "gravity", "none")


def _theta_array(name: str, value: ArrayLike | None, n: int, m: int) -> Array | None:
    """θ-shaped (n, M) array from a scalar, a per-joint (n,) vector or an (n, M) array."""
    if value is None:
        return None
    arr = np.array(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full((n, m), float(arr))
    elif arr.shape == (n,):
        arr = np.repeat(arr[:, None], m, axis=1)
    if arr.shape != (n, m) or not np.all(np.isfinite(arr)):
        raise InvalidParameterError(
            f"{name} must be finite and a scalar, ({n},) or ({n}, {m}), got shape {arr.shape}"
        )
    return arr


class AdaptiveFuzzySlidingControl(Controller):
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
    lam : float or (n,) array, > 0
        Λ of S = ė + Λe (1/s).
    a : float or (n,) array, > 0
        A, linear feedback on S (N·m·s/rad).
    adaptation_rate : float or (n,) array, > 0
        γ_j of eq 55, N·m/rad (θ̇ = γ S ζ with θ in N·m and S in rad/s).
    n_sets : int, >= 2
        M, Gaussian sets per joint on S_j.
    s_range : float or (n,) array, > 0
        Half-width (rad/s) of the interval of S_j covered by the sets.
    overlap : float in (0, 1)
        Membership at which neighbouring sets cross.
    base : "fuzzy", "model", "gravity" or "none"
        N̂_base: the FIDLC fuzzy estimator of N̂(q, q̇) (the paper's "fuzzy compensator to
        estimate the nonlinear equivalent part"), the Slotine–Li model term Ĉ(q, q̇) q̇_r + Ĝ(q),
        gravity Ĝ(q) only, or nothing (the adaptive part then learns all of it online).
    base_estimator : FuzzyNonlinearEstimator, optional
        For ``base="fuzzy"``: a ready estimator (else one is built with ``estimator_options``).
    estimator_options : dict, optional
        Keyword arguments of :class:`FuzzyNonlinearEstimator` for ``base="fuzzy"``.
    theta0 : float, (n,) or (n, M) array
        Initial θ (N·m).
    theta_bound : float or (n,) array, optional
        Parameter projection onto [−bound_j, bound_j] (N·m); None (default) is the paper's
        plain law.
    sigma : float, >= 0
        σ-modification: θ̇_j = γ_j (S_j ζ_j − σ θ_j); 0 (default) is the plain law.
    dead_zone : float or (n,) array, >= 0
        No adaptation while |S_j| <= dead_zone_j (rad/s); 0 (default) is the plain law.
    theta_star : float, (n,) or (n, M) array, optional
        The ideal θ* used in the logged Lyapunov function V (eq 57–64); without it V is
        logged about θ* = 0, i.e. its θ term then measures parameter growth.

    ``reset(sample_time)`` rejects an A that the sampled loop cannot sustain
    (T_s λ_max(M̂⁻¹A) >= 2, see :func:`~armcontrol.controllers.sliding.check_sampled_stability`).
    """

    name = "aidlc"

    def __init__(
        self,
        model: Manipulator,
        lam: float | ArrayLike = 10.0,
        a: float | ArrayLike = 20.0,
        adaptation_rate: float | ArrayLike = 50.0,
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
        self.a = as_gain("a", a, n)
        self.adaptation_rate = as_gain("adaptation_rate", adaptation_rate, n)
        self.n_sets = as_int("n_sets", n_sets, minimum=2)
        self.s_range = as_gain("s_range", s_range, n)
        self.overlap = as_fraction("overlap", overlap)
        self.base = one_of("base", base, BASES)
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
        self._term = SlotineLiTerm(model)
        self.base_estimator: FuzzyNonlinearEstimator | None = None
        if self.base == "fuzzy":
            if base_estimator is None:
                base_estimator = FuzzyNonlinearEstimator(model, **(estimator_options or {}))
            elif not isinstance(base_estimator, FuzzyNonlinearEstimator):
                raise InvalidParameterError(
                    f"base_estimator must be a FuzzyNonlinearEstimator, got "
                    f"{type(base_estimator).__name__}"
                )
            self.base_estimator = base_estimator
        elif base_estimator is not None or estimator_options:
            raise InvalidParameterError("base_estimator/estimator_options need base='fuzzy'")
        self._theta = self.theta0.copy()
        self._lo = None if self.theta_bound is None else -self.theta_bound[:, None]
        self._hi = None if self.theta_bound is None else self.theta_bound[:, None]
        self._gamma_col = self.adaptation_rate[:, None]

    # -- state -----------------------------------------------------------------------------
    def _reset_state(self) -> None:
        check_sampled_stability(self.model, self.a, self.sample_time, "a")  # type: ignore[arg-type]
        self._theta = self.theta0.copy()

    @property
    def state(self) -> dict[str, Array]:
        return {"theta": self._theta.copy()}

    @property
    def theta(self) -> Array:
        """Adapted consequents θ, shape (n, M), N·m (a copy)."""
        return self._theta.copy()

    @property
    def n_rules(self) -> int:
        """Adjustable rules n·M (plus the fixed rules of a fuzzy N̂_base, if any)."""
        extra = 0 if self.base_estimator is None else self.base_estimator.n_rules
        return self.n_joints * self.n_sets + extra

    def parameters(self) -> dict[str, Any]:
        return {
            "lam": self.lam.tolist(),
            "a": self.a.tolist(),
            "adaptation_rate": self.adaptation_rate.tolist(),
            "n_sets": self.n_sets,
            "s_range": self.s_range.tolist(),
            "overlap": self.overlap,
            "base": self.base,
            "theta_bound": None if self.theta_bound is None else self.theta_bound.tolist(),
            "sigma": self.sigma,
            "dead_zone": self.dead_zone.tolist(),
            "theta0": self.theta0.tolist(),
            "theta_star": None if self.theta_star is None else self.theta_star.tolist(),
            "estimator_options": self.estimator_options or None,
        }

    # -- the law -----------------------------------------------------------------------------
    def basis(self, S: Array) -> Array:
        """ζ_j(S_j) for every joint, shape (n, M) (eq 54)."""
        return normalized_gaussian_basis(S, self.centers, self.widths, validate=False)

    def compensation(self, S: Array, zeta: Array | None = None) -> Array:
        """K_j(S_j) = θ_jᵀ ζ_j(S_j), shape (n,) (eq 53), with the current θ.

        ``zeta`` is ζ(S) if already computed.
        """
        return np.einsum("ij,ij->i", self._theta, self.basis(S) if zeta is None else zeta)

    def adaptation(self, S: Array, zeta: Array) -> Array:
        """θ̇ of eq 55 with the enabled safeguards (σ-modification, dead zone), (n, M).

        Inside the dead zone (|S_j| <= dead_zone_j) joint j does not adapt at all, the σ leak
        included.
        """
        rate = S[:, None] * zeta
        if self.sigma > 0.0:
            rate = rate - self.sigma * self._theta
        adapting = (np.abs(S) > self.dead_zone) | (self.dead_zone == 0.0)
        return np.where(adapting[:, None], self._gamma_col * rate, 0.0)

    def base_term(self, q: Array, dq: Array, dq_r: Array) -> Array:
        """N̂_base(q, q̇) for the configured base."""
        if self.base == "model":
            return self._term.coriolis_gravity(q, dq, dq_r)
        if self.base == "fuzzy":
            assert self.base_estimator is not None
            return self.base_estimator(q, dq)
        if self.base == "gravity":
            return self._term.gravity(q)
        return np.zeros(self.n_joints)

    def compute(
        self, t: float, q: Array, dq: Array, q_d: Array, dq_d: Array, ddq_d: Array
    ) -> Array:
        S, dq_r, ddq_r = sliding_variables(self.lam, q, dq, q_d, dq_d, ddq_d)
        zeta = self.basis(S)
        K = self.compensation(S, zeta)
        M = self._term.mass_matrix(q)
        tau = M @ ddq_r + self.base_term(q, dq, dq_r) + self.a * S + K
        if self.logging:
            phi = self._theta if self.theta_star is None else self._theta - self.theta_star
            V = 0.5 * S @ M @ S + float(np.sum(np.sum(phi**2, axis=1) / (2 * self.adaptation_rate)))
            self._signals = {
                "sliding_surface": S,
                "theta": self._theta.copy(),
                "compensation": K,
                "lyapunov": np.array(V),
            }
        theta = self._theta + self.sample_time * self.adaptation(S, zeta)  # type: ignore[operator]
        if self._lo is not None:
            theta = np.clip(theta, self._lo, self._hi)
        self._theta = theta
        return tau
