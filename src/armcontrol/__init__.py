"""armcontrol: nonlinear, adaptive and fuzzy control of robot manipulators.

Submodules follow the method: :mod:`~armcontrol.models`, :mod:`~armcontrol.references`,
:mod:`~armcontrol.fuzzy`, :mod:`~armcontrol.controllers`, :mod:`~armcontrol.disturbances`,
:mod:`~armcontrol.simulation`, :mod:`~armcontrol.metrics`, :mod:`~armcontrol.experiments`,
:mod:`~armcontrol.plotting`.
"""

# _lifeline first: in a worker process it ties the worker to its parent before the seconds
# spent importing NumPy, Numba and Pinocchio below
from . import (
    _lifeline,  # noqa: F401
    controllers,
    disturbances,
    fuzzy,
    metrics,
    models,
    references,
    simulation,
)

__version__ = "0.1.0"

__all__ = [
    "__version__",
    "controllers",
    "disturbances",
    "fuzzy",
    "metrics",
    "models",
    "references",
    "simulation",
]
