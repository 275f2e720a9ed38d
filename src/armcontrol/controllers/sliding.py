"""Sliding variables shared by the sliding-mode family (method.md, "Conventions").

S = ė + Λe, q̇_r = q̇_d + Λe, q̈_r = q̈_d + Λė, so S = q̇_r − q̇ (eq 18, 51).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..errors import InvalidParameterError
from ..models import Manipulator
from ..models.manipulator import crba_symmetric

Array = NDArray[np.float64]


def sliding_variables(
    lam: Array, q: Array, dq: Array, q_d: Array, dq_d: Array, ddq_d: Array
) -> tuple[Array, Array, Array]:
    """S = ė + Λe (eq 18), q̇_r = q̇_d + Λe and q̈_r = q̈_d + Λė, with e = q_d − q.

    Returns
    -------
    S, dq_r, ddq_r : (n,) arrays
    """
    e = q_d - q
    de = dq_d - dq
    lam_e = lam * e
    return de + lam_e, dq_d + lam_e, ddq_d + lam * de


class SlotineLiTerm:
    """The nominal model term M̂(q) q̈_r + Ĉ(q, q̇) q̇_r + Ĝ(q) of eq 21, and its parts.

    Pinocchio's Coriolis matrix is the one with Ṁ − 2C skew-symmetric, which the Lyapunov
    argument (eq 24–27) needs.
    """

    def __init__(self, model: Manipulator) -> None:
        self._model = model.pinocchio_model
        self._data = self._model.createData()

    def mass_matrix(self, q: Array) -> Array:
        """M̂(q), symmetric."""
        return crba_symmetric(self._model, self._data, q)

    def inertial(self, q: Array, ddq_r: Array) -> Array:
        """M̂(q) q̈_r."""
        return self.mass_matrix(q) @ ddq_r

    def full(self, q: Array, dq: Array, dq_r: Array, ddq_r: Array) -> Array:
        """M̂ q̈_r + Ĉ(q, q̇) q̇_r + Ĝ."""
        C = pin.computeCoriolisMatrix(self._model, self._data, q, dq)
        g = pin.computeGeneralizedGravity(self._model, self._data, q)
        return self.inertial(q, ddq_r) + C @ dq_r + g

    def coriolis_gravity(self, q: Array, dq: Array, dq_r: Array) -> Array:
        """Ĉ(q, q̇) q̇_r + Ĝ(q): the Slotine–Li model part without inertia."""
        C = pin.computeCoriolisMatrix(self._model, self._data, q, dq)
        return C @ dq_r + pin.computeGeneralizedGravity(self._model, self._data, q)

    def gravity(self, q: Array) -> Array:
        """Ĝ(q)."""
        return pin.computeGeneralizedGravity(self._model, self._data, q)


def check_sampled_stability(model: Manipulator, gain: Array, sample_time: float, what: str) -> None:
    """Reject a torque-level feedback gain that the sampled loop cannot sustain.

    A feedback τ = g·S on a joint of inertia M makes, sampled every T_s with zero-order hold,
    S_{k+1} ≈ (I − T_s M⁻¹ G) S_k, which diverges once T_s λ_max(M⁻¹ G) ≥ 2. The check uses
    M̂ at q = 0 (a necessary condition there, not a proof of stability elsewhere).
    """
    M = model.mass_matrix(np.zeros(model.n_joints))
    lam_max = float(np.max(np.abs(np.linalg.eigvals(np.linalg.solve(M, np.diag(gain))))))
    if sample_time * lam_max >= 2.0:
        raise InvalidParameterError(
            f"{what} is too large for sample_time = {sample_time:g} s on {model.name}: "
            f"T_s·λ_max(M̂⁻¹·gain) = {sample_time * lam_max:.3g} >= 2 makes the sampled loop "
            f"diverge; lower it (per joint, in proportion to the joint inertia) or the sample time"
        )
