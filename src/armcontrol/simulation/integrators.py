# mypy: disable-error-code="no-untyped-def"
"""Fixed-step RK4 for the plant q̈ = M⁻¹(τ + τ_dist − N − F) with the input held over a step.

:func:`rk4_plant_step` is the plant integrator of every built-in run, compiled: four
articulated-body evaluations (:func:`armcontrol.models.kernels.aba`, the algorithm of
Pinocchio's ``aba``) with the friction torque taken at each stage's velocity. The compiled
closed loop calls it directly; :class:`RK4Plant` calls it from Python for the Python loop
of :func:`~armcontrol.simulation.simulate`, so both loops integrate the same way.

A plant whose parameters change during the run (:class:`~armcontrol.simulation.VaryingPlant`)
is integrated with the parameters of the last sample instant: :func:`blend_inertials` and
:func:`blend_vector` give the packed parameters part way through a change, and both loops
call them, so they agree bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from .._borrowed import borrow
from .._jit import njit
from .._types import Array
from ..models import JointFriction, Manipulator
from ..models.kernels import WORK_COLS, ChainDynamics, aba

if TYPE_CHECKING:
    from .plant import VaryingPlant


def rk4_step(f: Callable[[Array], Array], x: Array, h: float) -> Array:
    """One classical Runge–Kutta step of ẋ = f(x) (autonomous over the step); reference form."""
    k1 = f(x)
    k2 = f(x + 0.5 * h * k1)
    k3 = f(x + 0.5 * h * k2)
    k4 = f(x + h * k3)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


@njit(inline="always")
def _net_torque(u, visc, c_odd, c_even, v):
    """u − F(v): the input less viscous B v and Coulomb friction, odd and even parts in sign(v)."""
    s = 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)
    return u - visc * v - s * (c_odd + c_even * s)


@njit()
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


def pack_friction(friction: JointFriction | None, n: int) -> Array:
    """The (3, n) rows [B, (T_c⁺ − T_c⁻)/2, (T_c⁺ + T_c⁻)/2] that :func:`rk4_plant_step` takes
    as ``visc``, ``c_odd``, ``c_even`` (zeros for no friction on ``n`` joints)."""
    out = np.zeros((3, n))
    if friction is not None:
        out[0] = friction.viscous
        out[1] = 0.5 * (friction.coulomb_positive - friction.coulomb_negative)
        out[2] = 0.5 * (friction.coulomb_positive + friction.coulomb_negative)
    return out


@njit()
def blend_vector(w, a, b, out):
    """out = (1 − w) a + w b, elementwise (friction coefficients part way through a change)."""
    for j in range(out.shape[0]):
        out[j] = (1.0 - w) * a[j] + w * b[j]


@njit()
def blend_inertials(w, inert0, inert1, out):
    """Packed inertials (n, 11) at weight ``w`` between ``inert0`` and ``inert1``.

    The packed parameters are each link's lumped (linear) ones — mass m, first moment m c,
    rotational inertia I_O about the joint frame's origin — and the armature
    (:func:`armcontrol.models.kernels.pack_inertials`): M(q), C(q, q̇) and G(q) are linear in
    them, so blending them entry by entry gives the same blend of the two plants' dynamics.
    """
    for j in range(out.shape[0]):
        for i in range(out.shape[1]):
            out[j, i] = (1.0 - w) * inert0[j, i] + w * inert1[j, i]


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
        self._fric = pack_friction(friction, n)
        self._w = np.empty((11, n))
        self._dwork = np.empty((n, WORK_COLS))

    def step(self, q: Array, dq: Array, u: Array, h: float) -> None:
        """Advance (q, q̇) in place by one step h with joint input torque ``u`` held."""
        fric = self._fric
        rk4_plant_step(
            self._kin,
            self._inert,
            self._gravity,
            fric[0],
            fric[1],
            fric[2],
            q,
            dq,
            np.asarray(u, dtype=float),
            float(h),
            self._w,
            self._dwork,
        )


class RK4VaryingPlant(RK4Plant):
    """RK4 integrator of a :class:`~armcontrol.simulation.VaryingPlant`.

    :meth:`set_time` sets the parameters of instant t (the simulator calls it at every sample
    instant); :meth:`step` integrates with the parameters last set, those of ``plant.before``
    until the first call.

    Parameters
    ----------
    plant : VaryingPlant
        The plant before and after its change, and when it changes.
    """

    def __init__(self, plant: VaryingPlant) -> None:
        super().__init__(plant.before.model, plant.before.friction)
        n = plant.n_joints
        self._weight = plant.weight
        self._before = (self._inert, self._fric)
        after = ChainDynamics.from_model(plant.after.model)
        self._after = (after.inert[0], pack_friction(plant.after.friction, n))
        self._blend = (np.empty_like(self._inert), np.empty((3, n)))
        self._current = 0.0

    def set_time(self, t: float) -> None:
        """Integrate from now on with the parameters of instant ``t`` (s)."""
        w = self._weight(t)
        if w == self._current:
            return
        self._current = w
        if w <= 0.0:
            self._inert, self._fric = self._before
        elif w >= 1.0:
            self._inert, self._fric = self._after
        else:
            inert, fric = self._blend
            blend_inertials(w, self._before[0], self._after[0], inert)
            for i in range(3):
                blend_vector(w, self._before[1][i], self._after[1][i], fric[i])
            self._inert, self._fric = inert, fric
