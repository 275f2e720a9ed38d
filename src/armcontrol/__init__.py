"""armcontrol: nonlinear, adaptive and fuzzy control of robot manipulators.

Submodules follow the method: :mod:`~armcontrol.models`, :mod:`~armcontrol.references`,
:mod:`~armcontrol.fuzzy`, :mod:`~armcontrol.controllers`, :mod:`~armcontrol.disturbances`,
:mod:`~armcontrol.simulation`, :mod:`~armcontrol.metrics`, :mod:`~armcontrol.experiments`,
:mod:`~armcontrol.plotting` (imported on first use of ``armcontrol.plotting``, so that importing
the package loads no Matplotlib).
"""

from types import ModuleType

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


def __getattr__(name: str) -> ModuleType:
    # armcontrol.plotting on first use, so that importing armcontrol loads no Matplotlib
    if name == "plotting":
        import importlib

        return importlib.import_module(".plotting", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), "plotting"])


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
