"""C2 — Sliding mode control (Slotine–Li structure), eq 17–29."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validation import as_gain, one_of
from ..models import Manipulator
from .base import Controller
from .sliding import SlotineLiTerm, check_sampled_stability, sliding_variables

Array = NDArray[np.float64]


class SlidingModeControl(Controller):
    """Sliding mode control with the nominal M̂, Ĉ, Ĝ (method.md C2).

        τ = M̂(q) q̈_r + Ĉ(q, q̇) q̇_r + Ĝ(q) + A S + K sgn(S)        (eq 21)
        τ = M̂(q) q̈_r + Ĉ(q, q̇) q̇_r + Ĝ(q) + A S + K sat(S / Φ)    (eq 28)

    with S = ė + Λe, q̇_r = q̇_d + Λe, q̈_r = q̈_d + Λė and e = q_d − q. The closed loop is
    M Ṡ = Δf − (C + A) S − K sgn(S); with k_j ≥ |Δf_j| the surface is reached and kept
    (V = ½SᵀMS, V̇ ≤ −SᵀAS, eq 24–27). With sat, S is driven into the boundary layer
    |S_j| ≤ Φ_j and stays there.

    Parameters
    ----------
    model : Manipulator
        Nominal model.
    lam : float or (n,) array, > 0
        Λ, slope of the sliding surface (1/s).
    a : float or (n,) array, > 0
        A, linear feedback on S (N·m·s/rad).
    k : float or (n,) array, >= 0
        K, switching gain (N·m); should bound the model error |Δf_j|.
    switching : "sat" or "sgn"
        Boundary-layer saturation (default) or the discontinuous sign function.
    boundary_layer : float or (n,) array, > 0
        Φ (rad/s), used with ``switching="sat"``.

    ``reset(sample_time)`` rejects gains the sampled loop cannot sustain: inside the boundary
    layer the feedback gain is A + K/Φ, and T_s λ_max(M̂⁻¹(A + K/Φ)) must stay below 2 (see
    :func:`~armcontrol.controllers.sliding.check_sampled_stability`).
    """

    name = "smc"

    def __init__(
        self,
        model: Manipulator,
        lam: float | ArrayLike = 10.0,
        a: float | ArrayLike = 20.0,
        k: float | ArrayLike = 10.0,
        switching: str = "sat",
        boundary_layer: float | ArrayLike = 0.2,
    ) -> None:
        super().__init__(model)
        n = self.n_joints
        self.lam = as_gain("lam", lam, n)
        self.a = as_gain("a", a, n)
        self.k = as_gain("k", k, n, allow_zero=True)
        self.switching = one_of("switching", switching, ("sat", "sgn"))
        self.boundary_layer = as_gain("boundary_layer", boundary_layer, n)
        self._term = SlotineLiTerm(model)

    def parameters(self) -> dict[str, Any]:
        return {
            "lam": self.lam.tolist(),
            "a": self.a.tolist(),
            "k": self.k.tolist(),
            "switching": self.switching,
            "boundary_layer": self.boundary_layer.tolist(),
        }

    def _reset_state(self) -> None:
        gain = self.a if self.switching == "sgn" else self.a + self.k / self.boundary_layer
        what = "a" if self.switching == "sgn" else "a + k / boundary_layer"
        check_sampled_stability(self.model, gain, self.sample_time, what)  # type: ignore[arg-type]

    def switching_term(self, S: Array) -> Array:
        """K sgn(S) or K sat(S/Φ)."""
        if self.switching == "sgn":
            return self.k * np.sign(S)
        return self.k * np.clip(S / self.boundary_layer, -1.0, 1.0)

    def compute(
        self, t: float, q: Array, dq: Array, q_d: Array, dq_d: Array, ddq_d: Array
    ) -> Array:
        S, dq_r, ddq_r = sliding_variables(self.lam, q, dq, q_d, dq_d, ddq_d)
        tau = self._term.full(q, dq, dq_r, ddq_r) + self.a * S + self.switching_term(S)
        if self.logging:
            self._signals = {"sliding_surface": S}
        return tau
