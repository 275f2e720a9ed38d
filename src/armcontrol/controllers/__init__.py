"""Controllers of the paper on one small interface (see :class:`Controller`).

=========  ======================================================  ==========
name       controller                                              method.md
=========  ======================================================  ==========
``idc``    inverse dynamic (computed-torque) control, PD / PID     C1
``smc``    sliding mode control, sgn / sat (Slotine–Li)            C2
``fidlc``  fuzzy-estimator inverse dynamic like control            C3
``aidlc``  adaptive fuzzy sliding inverse dynamic like control     C4
=========  ======================================================  ==========

:func:`suggest_gains` gives each controller's gains for an arm and a move from one bandwidth
(``gains.py``).
"""

from __future__ import annotations

from typing import Any

from .._validation import one_of
from ..models import Manipulator
from .aidlc import AdaptiveFuzzySlidingControl
from .base import Controller, ControllerFacts
from .fidlc import (
    DecomposedNonlinearEstimator,
    FuzzyInverseDynamicControl,
    FuzzyNonlinearEstimator,
)
from .gains import joint_inertia, suggest_gains
from .idc import InverseDynamicControl
from .smc import SlidingModeControl

#: Registry of controllers by name; every entry runs in the simulator and the CLI.
CONTROLLERS: dict[str, type[Controller]] = {
    InverseDynamicControl.name: InverseDynamicControl,
    SlidingModeControl.name: SlidingModeControl,
    FuzzyInverseDynamicControl.name: FuzzyInverseDynamicControl,
    AdaptiveFuzzySlidingControl.name: AdaptiveFuzzySlidingControl,
}


def make_controller(name: str, model: Manipulator, **params: Any) -> Controller:
    """Build a registered controller by ``name`` with the nominal ``model`` and its ``params``
    (keyword arguments of its constructor; an unknown one raises
    :class:`~armcontrol.errors.UnknownParameterError`, a TypeError as Python's own, naming the
    valid ones)."""
    cls = CONTROLLERS[one_of("controller", name, sorted(CONTROLLERS))]
    return cls(model, **params)


__all__ = [
    "CONTROLLERS",
    "AdaptiveFuzzySlidingControl",
    "Controller",
    "ControllerFacts",
    "DecomposedNonlinearEstimator",
    "FuzzyInverseDynamicControl",
    "FuzzyNonlinearEstimator",
    "InverseDynamicControl",
    "SlidingModeControl",
    "joint_inertia",
    "make_controller",
    "suggest_gains",
]
