"""C2 — Sliding mode control (Slotine–Li structure), eq 17–29."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .._validation import as_gain, one_of
from ..models import Manipulator
from .base import ControllerFacts, Layout
from .compiled import CompiledController
from .gains import suggest_gains
from .laws import SMC
from .sliding import check_sampled_stability


class SlidingModeControl(CompiledController):
    """Sliding mode control with the nominal M̂, Ĉ, Ĝ (method.md C2).

        τ = M̂(q) q̈_r + Ĉ(q, q̇) q̇_r + Ĝ(q) + A S + K sgn(S)        (eq 21)
        τ = M̂(q) q̈_r + Ĉ(q, q̇) q̇_r + Ĝ(q) + A S + K sat(S / Φ)    (eq 28)

    with S = ė + Λe, q̇_r = q̇_d + Λe, q̈_r = q̈_d + Λė and e = q_d − q. The closed loop is
    M Ṡ = Δf − (C + A) S − K sgn(S); with k_j ≥ ``|Δf_j|`` the surface is reached and kept
    (V = ½SᵀMS, V̇ ≤ −SᵀAS, eq 24–27). With sat, S is driven into the boundary layer
    ``|S_j| ≤ Φ_j`` and stays there.

    Parameters
    ----------
    model : Manipulator
        Nominal model.
    lam : float or (n,) array, > 0 [1/s]
        Λ, slope of the sliding surface.
    a : float or (n,) array, > 0, optional [N·m·s/rad]
        A, linear feedback on S. Default: ω M̂_jj with ω = 10 rad/s and M̂_jj = 1/(M̂⁻¹)_jj at the
        neutral configuration (:func:`~armcontrol.controllers.gains.suggest_gains`).
    k : float or (n,) array, >= 0, optional [N·m]
        K, switching gain; should bound the model error ``|Δf_j|``. Default: ω Φ_j M̂_jj, so
        that inside the boundary layer K/Φ adds as much as A.
    switching : "sat" or "sgn"
        Boundary-layer saturation (default) or the discontinuous sign function.
    boundary_layer : float or (n,) array, > 0 [rad/s]
        Φ, used with ``switching="sat"``.

    Notes
    -----
    ``reset(sample_time)`` rejects gains the sampled loop cannot sustain: inside the boundary
    layer the feedback gain is A + K/Φ, and T_s λ_max(M̂⁻¹(A + K/Φ)) must stay below 2 (see
    :func:`~armcontrol.controllers.sliding.check_sampled_stability`). The law is
    :func:`armcontrol.controllers.laws.smc_law`.
    """

    name = "smc"
    kind = SMC
    step_seconds = 9e-6

    def __init__(
        self,
        model: Manipulator,
        lam: float | ArrayLike = 10.0,
        a: float | ArrayLike | None = None,
        k: float | ArrayLike | None = None,
        switching: str = "sat",
        boundary_layer: float | ArrayLike = 0.2,
    ) -> None:
        super().__init__(model)
        n = self.n_joints
        self.lam = as_gain("lam", lam, n)
        self.switching = one_of("switching", switching, ("sat", "sgn"))
        self.boundary_layer = as_gain("boundary_layer", boundary_layer, n)
        if a is None or k is None:
            fit = suggest_gains("smc", model, boundary_layer=self.boundary_layer)
            a = fit["a"] if a is None else a
            k = fit["k"] if k is None else k
        self.a = as_gain("a", a, n)
        self.k = as_gain("k", k, n, allow_zero=True)
        self._p = np.concatenate(
            [self.lam, self.a, self.k, self.boundary_layer, [float(self.switching == "sgn")]]
        )
        self._signal_layout = Layout((("sliding_surface", (n,)),))

    def facts(self) -> ControllerFacts:
        return ControllerFacts(signal_units={"sliding_surface": "rad/s"})

    def check_sample_time(self, sample_time: float) -> float:
        ts = super().check_sample_time(sample_time)
        gain = self.a if self.switching == "sgn" else self.a + self.k / self.boundary_layer
        what = "a" if self.switching == "sgn" else "a + k / boundary_layer"
        check_sampled_stability(self.model, gain, ts, what)
        return ts
