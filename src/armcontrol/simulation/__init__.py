"""The sampled closed loop: plant, simulator, result."""

from .integrators import rk4_step
from .plant import Plant, PlantLike, StepIntegrator
from .result import SimulationResult
from .simulator import simulate

__all__ = ["Plant", "PlantLike", "SimulationResult", "StepIntegrator", "rk4_step", "simulate"]
