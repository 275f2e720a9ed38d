"""The sampled closed loop: plant, simulator, result."""

from .plant import Plant, PlantLike, StepIntegrator
from .result import SimulationResult
from .integrators import rk4_step
from .simulator import simulate

__all__ = ["Plant", "PlantLike", "StepIntegrator", "SimulationResult", "rk4_step", "simulate"]
