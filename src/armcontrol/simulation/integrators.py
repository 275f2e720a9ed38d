# mypy: disable-error-code="no-untyped-def"
"""Fixed-step RK4 for the plant q̈ = M⁻¹(τ + τ_dist − N − F) with the input held over a step.

:func:`rk4_plant_step` is the plant integrator of every built-in run, compiled: four
articulated-body evaluations (:func:`armcontrol.models.kernels.aba`, the algorithm of
Pinocchio's ``aba``) with the friction torque taken at each stage's velocity. The compiled
closed loop calls it directly; :class:`RK4Plant` calls it from Python for the Python loop
of :func:`~armcontrol.simulation.simulate`, so both loops integrate the same way.
"""

from __future__ import annotations

from collections.abc import Callable

import numba
import numpy as np

from .._borrowed import borrow
from .._types import Array
from ..models import JointFriction, Manipulator
from ..models.kernels import WORK_COLS, ChainDynamics, aba


def rk4_step(f: Callable[[Array], Array], x: Array, h: float) -> Array:
    """One classical Runge–Kutta step of ẋ = f(x) (autonomous over the step); reference form."""
    k1 = f(x)
    k2 = f(x + 0.5 * h * k1)
    k3 = f(x + 0.5 * h * k2)
    k4 = f(x + h * k3)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


@numba.njit(cache=True, inline="always")
def _net_torque(u, visc, c_odd, c_even, v):
    """u − F(v): the input less viscous B v and Coulomb friction, odd and even parts in sign(v)."""
    s = 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)
    return u - visc * v - s * (c_odd + c_even * s)


@numba.njit(cache=True)
def rk4_plant_step(kin, inert, g, visc, c_odd, c_even, q, dq, u, h, w, dwork):
    """One RK4 step of q̈ = M⁻¹(u − N − F(q̇)) in place; ``w`` is (11, n) scratch.

    Stage torques subtract friction at the stage velocity, exactly as the reference form
    :func:`armcontrol.simulation.integrators.rk4_step` with f(x) = (q̇, q̈(x)). The arrays
    are borrowed for the call (see :mod:`armcontrol._borrowed`).
    """
    kin, inert, g, visc, c_odd, c_even = (
        borrow(kin), borrow(inert), borrow(g), borrow(visc), borrow(c_odd), borrow(c_even)
    )  # fmt: skip
    q, dq, u, w, dwork = borrow(q), borrow(dq), borrow(u), borrow(w), borrow(dwork)
    n = q.shape[0]
    q1, q2, q3, v2, v3, v4, a1, a2, a3, a4, us = (
        w[0],
        w[1],
        w[2],
        w[3],
        w[4],
        w[5],
        w[6],
        w[7],
        w[8],
        w[9],
        w[10],
    )
    for j in range(n):
        us[j] = _net_torque(u[j], visc[j], c_odd[j], c_even[j], dq[j])
    aba(kin, inert, g, q, dq, us, dwork, a1)
    c = 0.5 * h
    for j in range(n):
        q1[j] = q[j] + c * dq[j]
        v = dq[j] + c * a1[j]
        v2[j] = v
        us[j] = _net_torque(u[j], visc[j], c_odd[j], c_even[j], v)
    aba(kin, inert, g, q1, v2, us, dwork, a2)
    for j in range(n):
        q2[j] = q[j] + c * v2[j]
        v = dq[j] + c * a2[j]
        v3[j] = v
        us[j] = _net_torque(u[j], visc[j], c_odd[j], c_even[j], v)
    aba(kin, inert, g, q2, v3, us, dwork, a3)
    for j in range(n):
        q3[j] = q[j] + h * v3[j]
        v = dq[j] + h * a3[j]
        v4[j] = v
        us[j] = _net_torque(u[j], visc[j], c_odd[j], c_even[j], v)
    aba(kin, inert, g, q3, v4, us, dwork, a4)
    h6 = h / 6.0
    for j in range(n):
        q[j] += h6 * (dq[j] + 2.0 * (v2[j] + v3[j]) + v4[j])
        dq[j] += h6 * (a1[j] + 2.0 * (a2[j] + a3[j]) + a4[j])


class RK4Plant:
    """RK4 integrator of one manipulator with plant-only friction; owns its scratch buffers.

    Parameters
    ----------
    model : Manipulator
        True dynamics.
    friction : JointFriction, optional
    """

    def __init__(self, model: Manipulator, friction: JointFriction | None) -> None:
        n = model.n_joints
        dynamics = ChainDynamics.from_model(model)  # the true model, packed
        self._kin = dynamics.kin
        self._inert = dynamics.inert[0]
        self._gravity = dynamics.gravity
        if friction is None:
            self._visc = np.zeros(n)
            self._odd = np.zeros(n)
            self._even = np.zeros(n)
        else:
            self._visc = friction.viscous.copy()
            self._odd = 0.5 * (friction.coulomb_positive - friction.coulomb_negative)
            self._even = 0.5 * (friction.coulomb_positive + friction.coulomb_negative)
        self._w = np.empty((11, n))
        self._dwork = np.empty((n, WORK_COLS))

    def step(self, q: Array, dq: Array, u: Array, h: float) -> None:
        """Advance (q, q̇) in place by one step h with joint input torque ``u`` held."""
        rk4_plant_step(
            self._kin,
            self._inert,
            self._gravity,
            self._visc,
            self._odd,
            self._even,
            q,
            dq,
            np.asarray(u, dtype=float),
            float(h),
            self._w,
            self._dwork,
        )
