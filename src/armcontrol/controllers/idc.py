"""C1 — Inverse dynamic control (computed torque), eq 11–16."""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from .._validation import as_gain
from ..models import Manipulator
from .base import Controller

Array = NDArray[np.float64]


class InverseDynamicControl(Controller):
    """Computed-torque control with the nominal model (method.md C1).

        τ = M̂(q) v + N̂(q, q̇)
        v = q̈_d + K_v ė + K_p e (+ K_i ∫e dt)         (eq 12, 13)

    with e = q_d − q. With a perfect model the error obeys ë + K_v ė + K_p e (+ K_i ∫e) = 0
    (eq 14). τ is computed by one recursive Newton–Euler call, rnea(q, q̇, v) = M̂ v + N̂,
    which is the same quantity as crba + nonlinear effects at a fraction of the cost.

    Parameters
    ----------
    model : Manipulator
        Nominal model M̂, N̂.
    kp, kv : float or (n,) array, > 0
        Proportional (1/s²) and derivative (1/s) gains of the error dynamics.
    ki : float or (n,) array, >= 0, optional
        Integral gain (1/s³); 0 (default) is the PD form. The integral is updated once per
        sample by the rectangle rule, I_k = I_{k−1} + T_s e_k, and I_k enters τ_k.
    """

    name = "idc"

    def __init__(
        self,
        model: Manipulator,
        kp: float | ArrayLike = 100.0,
        kv: float | ArrayLike = 20.0,
        ki: float | ArrayLike = 0.0,
    ) -> None:
        super().__init__(model)
        n = self.n_joints
        self.kp = as_gain("kp", kp, n)
        self.kv = as_gain("kv", kv, n)
        self.ki = as_gain("ki", ki, n, allow_zero=True)
        self._pid = bool(np.any(self.ki > 0))
        self._pin_model = model.pinocchio_model
        self._pin_data = self._pin_model.createData()
        self._integral = np.zeros(n)

    def _reset_state(self) -> None:
        self._integral = np.zeros(self.n_joints)

    @property
    def state(self) -> dict[str, Array]:
        return {"error_integral": self._integral.copy()}

    def parameters(self) -> dict[str, Any]:
        return {"kp": self.kp.tolist(), "kv": self.kv.tolist(), "ki": self.ki.tolist()}

    def compute(
        self, t: float, q: Array, dq: Array, q_d: Array, dq_d: Array, ddq_d: Array
    ) -> Array:
        e = q_d - q
        v = ddq_d + self.kv * (dq_d - dq) + self.kp * e
        if self._pid:
            self._integral = self._integral + self.sample_time * e  # type: ignore[operator]
            v = v + self.ki * self._integral
        tau: Array = pin.rnea(self._pin_model, self._pin_data, q, dq, v)
        if self.logging:
            self._signals = {"error": e}
        return tau
