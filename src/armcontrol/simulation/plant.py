"""The true plant: the manipulator the controller does not know exactly."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from .._types import Array
from .._validation import as_positive, check_numbers, check_type, one_of
from ..errors import InvalidParameterError
from ..models import JointFriction, Manipulator

#: The heaviest payload :func:`make_plant` accepts, as a multiple of the arm's own mass (the
#: sum of its link masses): beyond it the "arm" is a counterweight and the run says nothing
#: about the controller.
MAX_PAYLOAD_RATIO = 10.0


@runtime_checkable
class StepIntegrator(Protocol):
    """Advances a plant's state in place over one step with the joint torque held."""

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
) -> PlantLike:
    """The uncertain plant of a study or a command, from one set of numbers.

    The one builder used by the CLI, experiment files and scripts: the nominal model with its
    link masses and inertias scaled, a point payload at the tool frame
    (:meth:`Manipulator.perturbed`), and the published PUMA 560 joint friction
    (:func:`friction_model`) times ``friction_scale`` (0: none).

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
    """
    check_type("nominal", nominal, Manipulator, "a Manipulator")
    one_of("engine", engine, tuple(PLANT_ENGINES))
    check_numbers("mass_scale", mass_scale)
    check_numbers("inertia_scale", inertia_scale)
    payload_mass = as_positive("payload_mass", payload_mass, allow_zero=True)
    arm = float(np.sum(nominal.link_masses()))
    if payload_mass > MAX_PAYLOAD_RATIO * arm:
        raise InvalidParameterError(
            f"payload_mass = {payload_mass:g} kg exceeds MAX_PAYLOAD_RATIO × the arm's mass = "
            f"{MAX_PAYLOAD_RATIO:g} × {arm:.4g} kg = {MAX_PAYLOAD_RATIO * arm:.4g} kg"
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
