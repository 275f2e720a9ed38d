"""The controller interface shared by every control law.

A controller is a discrete-time system: it is reset once with its sample time T_s, then called
once per sample with the time, the measured state and the reference, and returns the torque to
hold until the next sample. Internal state (integrals, adapted parameters) is its own, explicit
and inspectable through :attr:`Controller.state`. It knows nothing about the simulator, so the
same object runs in :func:`armcontrol.simulation.simulate` or in anybody's loop::

    ctrl.reset(sample_time=1e-3)
    while running:
        tau = ctrl(t, q, dq, *reference.evaluate(t))
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validation import as_positive, as_vector
from ..errors import InvalidParameterError
from ..models import Manipulator

Array = NDArray[np.float64]


class Controller(ABC):
    """Base class of all controllers.

    Subclasses implement :meth:`compute` (the control law, called with validated float arrays)
    and, if they have internal state, :meth:`_reset_state`. A controller that logs signals
    writes them into ``self._signals`` (name -> array) during :meth:`compute` when
    ``self.logging`` is True.

    Parameters
    ----------
    model : Manipulator
        The controller's nominal model (M̂, Ĉ, Ĝ). Never the plant's true parameters.
    """

    #: Registry name (e.g. "idc").
    name: ClassVar[str] = "controller"

    def __init__(self, model: Manipulator) -> None:
        if not isinstance(model, Manipulator):
            raise InvalidParameterError(f"model must be a Manipulator, got {type(model).__name__}")
        self.model = model
        self.sample_time: float | None = None
        self.logging = False
        self._signals: dict[str, Array] = {}

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return self.model.n_joints

    # -- life cycle ---------------------------------------------------------------------------
    def reset(self, sample_time: float, *, log: bool = False) -> None:
        """Set the sample time T_s (s), clear the internal state and choose whether to log."""
        self.sample_time = as_positive("sample_time", sample_time)
        self.logging = bool(log)
        self._signals = {}
        self._reset_state()

    def _reset_state(self) -> None:  # noqa: B027 - optional hook, a static law has no state
        """Initialise internal state; the default has none."""

    @property
    def state(self) -> dict[str, Array]:
        """A copy of the internal state (empty for a static law)."""
        return {}

    @property
    def signals(self) -> dict[str, Array]:
        """Signals logged at the last call (only while ``logging`` is True)."""
        return self._signals

    def parameters(self) -> dict[str, Any]:
        """The constructor parameters, JSON-friendly (for the run's settings file)."""
        return {}

    # -- the law ------------------------------------------------------------------------------
    @abstractmethod
    def compute(
        self, t: float, q: Array, dq: Array, q_d: Array, dq_d: Array, ddq_d: Array
    ) -> Array:
        """The control law: torque τ, shape (n,), N·m, to hold until the next sample.

        Arguments are float arrays of shape (n,) (no checks: this is the fast path used by the
        simulator; :meth:`__call__` validates). Advances the internal state by one sample.
        """

    def __call__(
        self,
        t: float,
        q: ArrayLike,
        dq: ArrayLike,
        q_d: ArrayLike,
        dq_d: ArrayLike,
        ddq_d: ArrayLike,
    ) -> Array:
        """Validate the inputs and return :meth:`compute` (for use in anybody's loop)."""
        if self.sample_time is None:
            raise InvalidParameterError(
                "sample_time is not set: call reset(sample_time) before the first call"
            )
        n = self.n_joints
        return self.compute(
            float(t),
            as_vector("q", q, n),
            as_vector("dq", dq, n),
            as_vector("q_d", q_d, n),
            as_vector("dq_d", dq_d, n),
            as_vector("ddq_d", ddq_d, n),
        )


def check_no_extra(name: str, kwargs: dict[str, Any]) -> None:
    """Raise TypeError for unknown keyword arguments (like Python itself does)."""
    if kwargs:
        raise TypeError(f"{name}() got unexpected keyword argument(s): {sorted(kwargs)}")
