"""C1 — Inverse dynamic control (computed torque), eq 11–16."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .._validation import as_gain
from ..models import Manipulator
from .base import ControllerFacts, Layout
from .compiled import CompiledController
from .laws import IDC


class InverseDynamicControl(CompiledController):
    """Computed-torque control with the nominal model (method.md C1).

        τ = M̂(q) v + N̂(q, q̇)
        v = q̈_d + K_v ė + K_p e (+ K_i ∫e dt)         (eq 12, 13)

    with e = q_d − q. With a perfect model the error obeys ë + K_v ė + K_p e (+ K_i ∫e) = 0
    (eq 14). τ is computed by one recursive Newton–Euler call, rnea(q, q̇, v) = M̂ v + N̂,
    which is the same quantity as crba + nonlinear effects at a fraction of the cost. The law
    is :func:`armcontrol.controllers.laws.idc_law`.

    Parameters
    ----------
    model : Manipulator
        Nominal model M̂, N̂.
    kp : float or (n,) array, > 0 [1/s²]
        Proportional gain of the error dynamics.
    kv : float or (n,) array, > 0 [1/s]
        Derivative gain of the error dynamics.
    ki : float or (n,) array, >= 0, optional [1/s³]
        Integral gain; 0 (default) is the PD form. The integral is updated once per
        sample by the rectangle rule, I_k = I_{k−1} + T_s e_k, and I_k enters τ_k; with
        ki = 0 on every joint (the PD form) it is not accumulated and stays at its start.
    """

    name = "idc"
    kind = IDC
    step_seconds = 8e-6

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
        self._p = np.concatenate([self.kp, self.kv, self.ki, [float(np.any(self.ki > 0))]])
        self._state_layout = Layout((("error_integral", (n,)),))
        self._signal_layout = Layout((("error", (n,)),))

    def facts(self) -> ControllerFacts:
        return ControllerFacts(signal_units={"error": "rad"})
