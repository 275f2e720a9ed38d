"""The sampled closed loop: plant, simulator (one run or a batch), result."""

from .batch import BatchMetrics, BatchResult, simulate_batch, stable_substeps
from .integrators import rk4_step
from .plant import (
    PLANT_ENGINES,
    Plant,
    PlantChange,
    PlantLike,
    StepIntegrator,
    VaryingPlant,
    friction_model,
    make_plant,
)
from .result import SimulationResult
from .simulator import simulate

__all__ = [
    "PLANT_ENGINES",
    "BatchMetrics",
    "BatchResult",
    "Plant",
    "PlantChange",
    "PlantLike",
    "SimulationResult",
    "StepIntegrator",
    "VaryingPlant",
    "friction_model",
    "make_plant",
    "rk4_step",
    "simulate",
    "simulate_batch",
    "stable_substeps",
]
