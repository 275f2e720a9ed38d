"""The true plant: the manipulator the controller does not know exactly."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from .._types import Array
from ..errors import InvalidParameterError
from ..models import JointFriction, Manipulator


@runtime_checkable
class StepIntegrator(Protocol):
    """Advances a plant's state in place over one step with the joint torque held."""

    def step(self, q: Array, dq: Array, u: Array, h: float) -> None:
        """Advance (q, q̇) in place by ``h`` seconds with joint input torque ``u`` (N·m)."""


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
        if not isinstance(self.model, Manipulator):
            raise InvalidParameterError(f"model must be a Manipulator, got {type(self.model)}")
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
        """q̈ = M⁻¹(τ − N − F), where ``tau`` already includes the disturbance."""
        if self.friction is not None:
            tau = tau - self.friction.torque(dq)
        return self.model.forward_dynamics(q, dq, tau)

    def energy(self, q: Array, dq: Array) -> float:
        """Kinetic plus potential energy, J."""
        return self.model.kinetic_energy(q, dq) + self.model.potential_energy(q)
