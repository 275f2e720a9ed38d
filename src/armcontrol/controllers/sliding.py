"""Sliding variables shared by the sliding-mode family (method.md, "Conventions").

S = ė + Λe, q̇_r = q̇_d + Λe, q̈_r = q̈_d + Λė, so S = q̇_r − q̇ (eq 18, 51).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..models import Manipulator

Array = NDArray[np.float64]


def sliding_surface(lam: Array, e: Array, de: Array) -> Array:
    """S = ė + Λe (eq 18), with e = q_d − q."""
    return de + lam * e


def _crba_fills_lower() -> bool:
    model = pin.buildSampleModelManipulator()
    M = pin.crba(model, model.createData(), pin.neutral(model))
    return bool(np.allclose(M, M.T))


_CRBA_FILLS_LOWER = _crba_fills_lower()


class SlotineLiTerm:
    """The nominal model term M̂(q) q̈_r + Ĉ(q, q̇) q̇_r + Ĝ(q) of eq 21, and its parts.

    Pinocchio's Coriolis matrix is the one with Ṁ − 2C skew-symmetric, which the Lyapunov
    argument (eq 24–27) needs.
    """

    def __init__(self, model: Manipulator) -> None:
        self._model = model.pinocchio_model
        self._data = self._model.createData()

    def mass_matrix(self, q: Array) -> Array:
        """M̂(q), symmetric (older Pinocchio fills only the upper triangle)."""
        M = pin.crba(self._model, self._data, q)
        if _CRBA_FILLS_LOWER:
            return M
        return np.triu(M) + np.triu(M, 1).T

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
