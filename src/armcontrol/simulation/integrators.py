"""Fixed-step RK4 for the plant q̈ = M⁻¹(τ + τ_dist − N − F) with the input held over a step.

Pinocchio's articulated-body algorithm evaluates q̈; the arithmetic between its four calls
(stage states, friction torque, the weighted sum) runs in small Numba-compiled kernels. For a
3-joint arm a NumPy expression costs ~0.5–1 µs of interpreter overhead per 3-element
operation, which made that glue 3× the cost of the dynamics itself
(``benchmarks/bench_simulation.py`` measures both).
"""

from __future__ import annotations

from collections.abc import Callable

import numba
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..models import JointFriction

Array = NDArray[np.float64]


def rk4_step(f: Callable[[Array], Array], x: Array, h: float) -> Array:
    """One classical Runge–Kutta step of ẋ = f(x) (autonomous over the step); reference form."""
    k1 = f(x)
    k2 = f(x + 0.5 * h * k1)
    k3 = f(x + 0.5 * h * k2)
    k4 = f(x + h * k3)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


@numba.njit(cache=True)
def _stage(q, dq, a, v_prev, c, u, visc, c_odd, c_even, q_out, v_out, u_out):  # type: ignore[no-untyped-def]
    """Stage state (q + c v_prev, q̇ + c a) and the net joint torque u − F(q̇_stage)."""
    for j in range(q.shape[0]):
        q_out[j] = q[j] + c * v_prev[j]
        v = dq[j] + c * a[j]
        v_out[j] = v
        s = 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)
        u_out[j] = u[j] - visc[j] * v - s * (c_odd[j] + c_even[j] * s)


@numba.njit(cache=True)
def _combine(q, dq, v2, v3, v4, a1, a2, a3, a4, h6):  # type: ignore[no-untyped-def]
    """In place: q += h/6 (q̇ + 2 v₂ + 2 v₃ + v₄), q̇ += h/6 (a₁ + 2 a₂ + 2 a₃ + a₄)."""
    for j in range(q.shape[0]):
        q[j] += h6 * (dq[j] + 2.0 * (v2[j] + v3[j]) + v4[j])
        dq[j] += h6 * (a1[j] + 2.0 * (a2[j] + a3[j]) + a4[j])


class RK4Plant:
    """RK4 integrator of one manipulator with plant-only friction; owns its scratch buffers.

    Parameters
    ----------
    model : pinocchio.Model
        True dynamics.
    friction : JointFriction, optional
    """

    def __init__(self, model: pin.Model, friction: JointFriction | None) -> None:
        n = model.nv
        self._model = model
        self._data = model.createData()
        if friction is None:
            self._visc = np.zeros(n)
            self._odd = np.zeros(n)
            self._even = np.zeros(n)
        else:
            self._visc = friction.viscous.copy()
            self._odd = 0.5 * (friction.coulomb_positive - friction.coulomb_negative)
            self._even = 0.5 * (friction.coulomb_positive + friction.coulomb_negative)
        self._zero = np.zeros(n)
        self._buf = np.empty((11, n))

    def step(self, q: Array, dq: Array, u: Array, h: float) -> None:
        """Advance (q, q̇) in place by one step h with joint input torque ``u`` held."""
        model, data, aba = self._model, self._data, pin.aba
        visc, odd, even = self._visc, self._odd, self._even
        q1, q2, q3, v1, v2, v3, v4, u1, u2, u3, u4 = self._buf
        _stage(q, dq, self._zero, self._zero, 0.0, u, visc, odd, even, q1, v1, u1)
        a1 = aba(model, data, q, dq, u1)
        _stage(q, dq, a1, dq, 0.5 * h, u, visc, odd, even, q2, v2, u2)
        a2 = aba(model, data, q2, v2, u2)
        _stage(q, dq, a2, v2, 0.5 * h, u, visc, odd, even, q3, v3, u3)
        a3 = aba(model, data, q3, v3, u3)
        _stage(q, dq, a3, v3, h, u, visc, odd, even, q1, v4, u4)
        a4 = aba(model, data, q1, v4, u4)
        _combine(q, dq, v2, v3, v4, a1, a2, a3, a4, h / 6.0)
