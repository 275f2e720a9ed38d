"""The true plant: the manipulator the controller does not know exactly.

:class:`Plant` is fixed for a run; :class:`VaryingPlant` changes during it (a payload picked
up or dropped, parameters that drift, a step in friction); :func:`make_plant` builds either
from plain numbers (:class:`PlantChange` says what changes and when).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .._types import Array
from .._validation import as_positive, check_numbers, check_type, one_of
from ..errors import InvalidParameterError, ModelError
from ..models import JointFriction, Manipulator
from ..models.kernels import ChainDynamics

#: Relative tolerance of "at or after the start" of a change: a sample instant k T_s that
#: misses ``start`` by rounding alone (k T_s = 0.3 s computed as 0.29999999999999999) counts
#: as at it.
TIME_TOLERANCE = 1e-9

#: The heaviest payload :func:`make_plant` accepts, as a multiple of the arm's own mass (the
#: sum of its link masses): beyond it the "arm" is a counterweight and the run says nothing
#: about the controller.
MAX_PAYLOAD_RATIO = 10.0


@runtime_checkable
class StepIntegrator(Protocol):
    """Advances a plant's state in place over one step with the joint torque held.

    An integrator of a plant whose parameters change during a run also has ``set_time(t)``;
    the simulator calls it at every sample instant t_k, before the steps of [t_k, t_{k+1}),
    and the integrator uses the parameters of t_k over them (:class:`VaryingPlant`).
    """

    def step(self, q: Array, dq: Array, u: Array, h: float) -> None:
        """Advance ``q``, ``dq`` in place by ``h`` seconds with joint input torque ``u`` (N·m)."""


@runtime_checkable
class PlantLike(Protocol):
    """What the simulator needs of a plant: its joint count and a fresh integrator.

    :class:`Plant` (Pinocchio dynamics, RK4) is the built-in one; a physics engine can be
    another (see :mod:`armcontrol.simulation.mujoco_plant`).
    """

    @property
    def n_joints(self) -> int: ...

    def make_integrator(self) -> StepIntegrator:
        """A new integrator of this plant (its own scratch data; one per run)."""
        ...


@dataclass(frozen=True)
class Plant:
    """M(q) q̈ + C(q, q̇) q̇ + G(q) + F(q̇) = τ + τ_dist (method.md, "Plant").

    Parameters
    ----------
    model : Manipulator
        The true rigid-body dynamics (e.g. ``nominal.perturbed(...)``).
    friction : JointFriction, optional
        Plant-only joint friction F(q̇).
    """

    model: Manipulator
    friction: JointFriction | None = None

    def __post_init__(self) -> None:
        check_type("model", self.model, Manipulator, "a Manipulator")
        if self.friction is not None:
            check_type("friction", self.friction, JointFriction, "a JointFriction or None")
        if self.friction is not None and self.friction.n_joints != self.model.n_joints:
            raise InvalidParameterError(
                f"friction has {self.friction.n_joints} joints, model has {self.model.n_joints}"
            )

    @property
    def n_joints(self) -> int:
        return self.model.n_joints

    def make_integrator(self) -> StepIntegrator:
        """A fixed-step RK4 integrator of this plant with its own scratch data."""
        from .integrators import RK4Plant

        return RK4Plant(self.model, self.friction)

    def acceleration(self, q: Array, dq: Array, tau: Array) -> Array:
        """q̈ = M⁻¹(τ − N − F) at ``q``, ``dq``, where ``tau`` already includes the disturbance."""
        if self.friction is not None:
            tau = tau - self.friction.torque(dq)
        return self.model.forward_dynamics(q, dq, tau)

    def energy(self, q: Array, dq: Array) -> float:
        """Kinetic plus potential energy at ``q``, ``dq``, J."""
        return self.model.kinetic_energy(q, dq) + self.model.potential_energy(q)


@dataclass(frozen=True)
class VaryingPlant:
    """A plant whose parameters change during a run ("time variant" parameters).

    Its parameters — each link's ten inertial parameters, the rotor inertias (armature) and
    every friction coefficient — are those of ``before`` until ``start``, then move linearly
    to those of ``after`` over [start, start + ramp], and are those of ``after`` from then
    on; ``ramp = 0`` is a step at ``start``. The state (q, q̇) is continuous across the
    change: the plant's parameters change, there is no impact (a payload picked up at a joint
    velocity q̇ keeps q̇, so the kinetic energy jumps by ½ q̇ᵀ(M₁ − M₀)q̇).

    The inertial parameters are blended in Pinocchio's lumped form — mass m, first moment
    m c, rotational inertia I_O about the joint frame's origin (``pin.Inertia``'s dynamic
    parameters) — not as centre of mass and inertia about it. A convex combination of
    physical inertials in this form is physical: (m, m c, I_O) is the inertial of a real mass
    distribution exactly when its pseudo-inertia [[½ tr(I_O) 1 − I_O, m c], [(m c)ᵀ, m]] is
    positive semidefinite; the pseudo-inertia is linear in (m, m c, I_O) and positive
    semidefinite matrices form a convex cone, so every plant part way through a change
    between two physical plants is physical too. And M(q), C(q, q̇) and G(q) are linear in
    these parameters, so at weight w the plant's M(q) is exactly (1 − w) M₀(q) + w M₁(q), and
    likewise C, G and the friction (linear in its coefficients): part way through, the plant
    is that blend of the two plants. Blending c and the inertia about the centre of mass
    would also give physical bodies, but not this: m c c-terms make M(q) a cubic
    in w, and a payload picked up over a ramp would not add its weight linearly.

    When the parameters change: the plant is integrated with the parameters of the last
    sample instant, held over the sample's RK4 steps (as the torque is). So a step at
    ``start`` is seen from the first sample instant at or after ``start`` (exactly at it when
    ``start`` is a sample instant), each RK4 step integrates a fixed plant (and keeps its
    order), and the compiled and Python loops agree bit for bit; a ramp is followed as a
    staircase of samples (its parameters lag the straight line by half a sample on average).
    A change that starts after the last sample instant of a run does not happen in it (the
    same plant can serve runs of different lengths).

    Built-in plants only (a MuJoCo plant is fixed for a run). Build the usual cases with
    :func:`make_plant` and a :class:`PlantChange`, or directly: a payload picked up is
    ``VaryingPlant(nominal, with_payload, t)``, dropped ``VaryingPlant(with_payload,
    nominal, t)``, a drift over the whole run ``VaryingPlant(p0, p1, 0.0, ramp=duration)``,
    a step in friction ``VaryingPlant(Plant(m, f), Plant(m, f.scaled(2)), t)``.

    Parameters
    ----------
    before : Plant
        The plant until ``start``.
    after : Plant
        The plant from ``start + ramp`` on; the same kinematic chain, gravity and joint
        limits as ``before``.
    start : float, >= 0 [s]
        When the change begins.
    ramp : float, >= 0 [s]
        How long it takes (0: a step at ``start``).
    """

    before: Plant
    after: Plant
    start: float
    ramp: float = 0.0

    def __post_init__(self) -> None:
        check_type("before", self.before, Plant, "a Plant (the built-in plant)")
        check_type("after", self.after, Plant, "a Plant (the built-in plant)")
        object.__setattr__(self, "start", as_positive("start", self.start, allow_zero=True))
        object.__setattr__(self, "ramp", as_positive("ramp", self.ramp, allow_zero=True))
        if self.after.n_joints != self.before.n_joints:
            raise InvalidParameterError(
                f"after has {self.after.n_joints} joints, before has {self.before.n_joints}: "
                f"a varying plant changes its parameters, not its kinematic chain"
            )
        try:
            ChainDynamics.from_models([self.before.model, self.after.model])
        except ModelError as exc:
            raise InvalidParameterError(
                f"after must share before's kinematic chain and gravity (only inertial "
                f"parameters, rotor inertias and friction may change): {exc}"
            ) from exc
        m0, m1 = self.before.model, self.after.model
        for what in ("joint_limits", "velocity_limits"):
            a, b = getattr(m0, what), getattr(m1, what)
            if not np.array_equal(a, b):
                j = int(np.argmax(np.asarray(a != b).reshape(a.shape[0], -1).any(axis=1)))
                raise InvalidParameterError(
                    f"after's {what} differ from before's (joint {j + 1}): the run checks one "
                    f"set of limits, and a change of parameters leaves the arm's limits as they are"
                )

    @property
    def n_joints(self) -> int:
        return self.before.n_joints

    def weight(self, t: float) -> float:
        """How far the change has gone at instant ``t`` (s): 0 before ``start``, 1 from
        ``start + ramp`` on, linear in between (1 from ``start`` for a step)."""
        if t < self.start - TIME_TOLERANCE * max(1.0, self.start):
            return 0.0
        if self.ramp == 0.0:
            return 1.0
        # the same expression as the compiled loop's, so both loops agree bit for bit
        return min(1.0, max(0.0, (t - self.start) / self.ramp))

    def at(self, t: float) -> Plant:
        """The plant of instant ``t`` (s): ``before``, ``after`` or the blend between them.

        The blend is made with Pinocchio's lumped inertial parameters
        (``pin.Inertia.toDynamicParameters``); it is the reference that the compiled blend
        (:func:`~armcontrol.simulation.integrators.blend_inertials`) is tested against.
        """
        w = self.weight(t)
        if w <= 0.0:
            return self.before
        if w >= 1.0:
            return self.after
        m0, m1 = self.before.model, self.after.model
        p0, p1 = m0.pinocchio_model, m1.pinocchio_model
        pm = p0.copy()
        for i in range(1, pm.njoints):
            lumped = (1.0 - w) * p0.inertias[i].toDynamicParameters() + w * (
                p1.inertias[i].toDynamicParameters()
            )
            pm.inertias[i] = _inertia_from_lumped(lumped)
        pm.armature = (1.0 - w) * np.asarray(p0.armature) + w * np.asarray(p1.armature)
        model = Manipulator(
            pm,
            f"{m0.name} → {m1.name} ({w:.3g})",
            joint_limits=m0.joint_limits,
            velocity_limits=m0.velocity_limits,
            poses=dict(m0.poses),
            tool_placement=m0.tool_placement,
        )
        f0, f1 = self.before.friction, self.after.friction
        if f0 is None and f1 is None:
            return Plant(model)
        n = self.n_joints
        zero = JointFriction(np.zeros(n), np.zeros(n), np.zeros(n))
        f0, f1 = f0 or zero, f1 or zero
        friction = JointFriction(
            (1.0 - w) * f0.viscous + w * f1.viscous,
            (1.0 - w) * f0.coulomb_positive + w * f1.coulomb_positive,
            (1.0 - w) * f0.coulomb_negative + w * f1.coulomb_negative,
        )
        return Plant(model, friction)

    def make_integrator(self) -> StepIntegrator:
        """A fixed-step RK4 integrator of this plant (with ``set_time``) and its own scratch."""
        from .integrators import RK4VaryingPlant

        return RK4VaryingPlant(self)

    def energy(self, q: Array, dq: Array, t: float) -> float:
        """Kinetic plus potential energy at ``q``, ``dq`` of the plant of instant ``t``, J."""
        return self.at(t).energy(q, dq)

    def first_sample(self, t_grid: Array) -> int:
        """Index of the first instant of ``t_grid`` at or after ``start``, where the change
        is first seen (``len(t_grid)`` if none)."""
        began = ~(t_grid < self.start - TIME_TOLERANCE * max(1.0, self.start))
        return int(np.argmax(began)) if began.any() else int(t_grid.shape[0])

    def describe(self) -> dict[str, Any]:
        """What a result records about the change, as plain data: the models before and
        after, ``start`` and ``ramp`` (s)."""
        return {
            "before": self.before.model.name,
            "after": self.after.model.name,
            "start": self.start,
            "ramp": self.ramp,
        }


def _inertia_from_lumped(lumped: Array) -> pin.Inertia:
    """``pin.Inertia.FromDynamicParameters``, and for a massless body (whose centre of mass
    is undefined) the rotational inertia alone."""
    if lumped[0] > 0.0:
        return pin.Inertia.FromDynamicParameters(lumped)
    xx, xy, yy, xz, yz, zz = lumped[4:10]
    tensor = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    return pin.Inertia(0.0, np.zeros(3), tensor)


#: The numbers of :func:`make_plant` that a :class:`PlantChange` may give new values.
CHANGE_FIELDS = ("mass_scale", "inertia_scale", "payload_mass", "friction_scale")


@dataclass(frozen=True)
class PlantChange:
    """How the plant of :func:`make_plant` changes during a run, as plain numbers.

    The plant's numbers after the change are those given here; a field left ``None`` keeps
    its value before the change (at least one must be given). The four usual cases, for
    ``make_plant(nominal, ...)``:

    - a payload picked up at 2 s: ``change=PlantChange(2.0, payload_mass=1.0)``;
    - dropped: ``payload_mass=1.0, change=PlantChange(2.0, payload_mass=0.0)``;
    - masses drifting by 30 % over a 5 s run: ``change=PlantChange(0.0, ramp=5.0,
      mass_scale=1.3)``;
    - friction doubling at 2 s: ``friction_scale=0.5, change=PlantChange(2.0,
      friction_scale=1.0)``.

    The payload sits where ``make_plant``'s ``payload_com`` says, before and after.

    Parameters
    ----------
    start : float, >= 0 [s]
        When the change begins; seen from the first sample instant at or after it.
    ramp : float, >= 0 [s]
        How long it takes; 0 is a step at ``start``.
    mass_scale, inertia_scale : float or (n,) array, > 0, optional
        Factors on each link's mass and rotational inertia after the change.
    payload_mass : float, >= 0, optional [kg]
        Point mass at the tool frame after the change.
    friction_scale : float, >= 0, optional
        Factor on the PUMA 560's published friction after the change.
    """

    start: float
    ramp: float = 0.0
    mass_scale: float | ArrayLike | None = None
    inertia_scale: float | ArrayLike | None = None
    payload_mass: float | None = None
    friction_scale: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", as_positive("change.start", self.start, allow_zero=True))
        object.__setattr__(self, "ramp", as_positive("change.ramp", self.ramp, allow_zero=True))
        for name in ("mass_scale", "inertia_scale"):
            value = getattr(self, name)
            if value is not None:
                check_numbers(f"change.{name}", value)
                arr = np.asarray(value, dtype=float)
                if not np.all(np.isfinite(arr) & (arr > 0)):
                    raise InvalidParameterError(
                        f"change.{name} must be finite and > 0, got {value!r}"
                    )
        for name in ("payload_mass", "friction_scale"):
            value = getattr(self, name)
            if value is not None:
                as_positive(f"change.{name}", value, allow_zero=True)
        if all(getattr(self, name) is None for name in CHANGE_FIELDS):
            raise InvalidParameterError(
                f"change sets nothing: give at least one of {', '.join(CHANGE_FIELDS)}"
            )


#: The plant engines of :func:`make_plant` by name, with what each one is.
PLANT_ENGINES: dict[str, str] = {
    "builtin": "fixed-step RK4 on the model's rigid-body dynamics (Plant)",
    "mujoco": "MuJoCo does the dynamics and integration (MujocoPlant; needs the 'mujoco' extra)",
}


def friction_model(nominal: Manipulator, friction_scale: float) -> JointFriction | None:
    """The plant's joint friction: the PUMA 560's published friction times ``friction_scale``.

    Parameters
    ----------
    nominal : Manipulator
        The model (a PUMA 560 model with 3 or 6 joints when ``friction_scale`` > 0).
    friction_scale : float
        Factor on the published friction; 0 gives no friction (None).
    """
    from ..models import puma560_friction

    friction_scale = as_positive("friction_scale", friction_scale, allow_zero=True)
    if friction_scale == 0:
        return None
    n = nominal.n_joints
    if n not in (3, 6) or not nominal.name.startswith("puma"):
        raise InvalidParameterError(
            f"friction_scale: the published joint friction is the PUMA 560's, and "
            f"{nominal.name!r} ({n} joints) is not a PUMA 560 model"
        )
    return puma560_friction(n).scaled(friction_scale)


def make_plant(
    nominal: Manipulator,
    *,
    mass_scale: float | Array = 1.0,
    inertia_scale: float | Array = 1.0,
    payload_mass: float = 0.0,
    payload_com: Array | None = None,
    friction_scale: float = 0.0,
    engine: str = "builtin",
    name: str | None = None,
    change: PlantChange | None = None,
) -> PlantLike:
    """The uncertain plant of a study or a command, from one set of numbers.

    The one builder used by the CLI, experiment files and scripts: the nominal model with its
    link masses and inertias scaled, a point payload at the tool frame
    (:meth:`Manipulator.perturbed`), and the published PUMA 560 joint friction
    (:func:`friction_model`) times ``friction_scale`` (0: none). With ``change``, a
    :class:`VaryingPlant` from that plant to the one made of the same numbers with
    ``change``'s in their place, e.g. a payload picked up at 2 s:
    ``make_plant(nominal, change=PlantChange(2.0, payload_mass=1.0))``.

    Parameters
    ----------
    nominal : Manipulator
        The model the controller knows.
    mass_scale, inertia_scale : float or (n,) array
        Factors on each link's mass and rotational inertia.
    payload_mass : float
        Point mass at the tool frame, kg; at most :data:`MAX_PAYLOAD_RATIO` times the arm's mass.
    payload_com : (3,) array, optional
        Where the payload sits in the last joint's frame, m (default: the tool frame's origin).
    friction_scale : float
        Factor on the PUMA 560's published friction (only for the PUMA 560 models).
    engine : {"builtin", "mujoco"}
        RK4 on Pinocchio's dynamics (:class:`Plant`) or MuJoCo (:class:`MujocoPlant`, with the
        exact inertia repair and, if needed, the Coulomb friction made symmetric).
    name : str, optional
        Name of the perturbed model (default: the nominal's).
    change : PlantChange, optional
        What changes during the run and when (built-in engine only): the result is then a
        :class:`VaryingPlant`, whose ``before`` is the plant of the numbers above and
        ``after`` that of ``change``'s numbers.
    """
    check_type("nominal", nominal, Manipulator, "a Manipulator")
    one_of("engine", engine, tuple(PLANT_ENGINES))
    if change is None:
        return _fixed_plant(
            nominal, mass_scale, inertia_scale, payload_mass, payload_com, friction_scale,
            engine, name,
        )  # fmt: skip
    check_type("change", change, PlantChange, "a PlantChange or None")
    if engine != "builtin":
        raise InvalidParameterError(
            "change: a plant that changes during the run needs engine='builtin' (a MuJoCo "
            "plant is fixed for a run)"
        )
    before = _fixed_plant(
        nominal, mass_scale, inertia_scale, payload_mass, payload_com, friction_scale,
        engine, name,
    )  # fmt: skip
    after = _fixed_plant(
        nominal,
        mass_scale if change.mass_scale is None else change.mass_scale,
        inertia_scale if change.inertia_scale is None else change.inertia_scale,
        payload_mass if change.payload_mass is None else change.payload_mass,
        payload_com,
        friction_scale if change.friction_scale is None else change.friction_scale,
        engine,
        f"{name or nominal.name} (after the change)",
        prefix="change.",
    )
    assert isinstance(before, Plant) and isinstance(after, Plant)
    return VaryingPlant(before, after, change.start, change.ramp)


def _fixed_plant(
    nominal: Manipulator,
    mass_scale: float | ArrayLike,
    inertia_scale: float | ArrayLike,
    payload_mass: float,
    payload_com: Array | None,
    friction_scale: float,
    engine: str,
    name: str | None,
    prefix: str = "",
) -> PlantLike:
    """:func:`make_plant` without a change; ``prefix`` starts the names in its errors."""
    check_numbers(prefix + "mass_scale", mass_scale)
    check_numbers(prefix + "inertia_scale", inertia_scale)
    payload_mass = as_positive(prefix + "payload_mass", payload_mass, allow_zero=True)
    arm = float(np.sum(nominal.link_masses()))
    if payload_mass > MAX_PAYLOAD_RATIO * arm:
        raise InvalidParameterError(
            f"{prefix}payload_mass = {payload_mass:g} kg exceeds MAX_PAYLOAD_RATIO × the arm's "
            f"mass = {MAX_PAYLOAD_RATIO:g} × {arm:.4g} kg = {MAX_PAYLOAD_RATIO * arm:.4g} kg"
        )
    if name is not None:
        check_type("name", name, str, "a string or None")
    friction = friction_model(nominal, friction_scale)
    model = nominal.perturbed(
        mass_scale=mass_scale,
        inertia_scale=inertia_scale,
        payload_mass=payload_mass,
        payload_com=payload_com,
        name=name,
    )
    if engine == "builtin":
        return Plant(model, friction)
    from .mujoco_plant import MujocoPlant

    symmetric = friction is not None and not np.allclose(
        friction.coulomb_positive, -friction.coulomb_negative
    )
    return MujocoPlant(model, friction, repair_inertials=True, symmetric_coulomb=symmetric)
