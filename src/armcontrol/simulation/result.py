"""The record of one closed-loop run."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._io import atomic_open
from .._types import Array


@dataclass
class SimulationResult:
    """Time-major log of a sampled closed-loop simulation.

    With N control intervals of length ``sample_time`` there are N + 1 sample instants
    ``t[k] = k * sample_time``. States and the reference are logged at every instant; the
    torque ``tau[k]`` is the value the controller computed at ``t[k]`` and held (zero-order
    hold) over ``[t[k], t[k + 1])``, so interval quantities have N rows.

    Attributes
    ----------
    t : (N + 1,) array, s
    q, dq : (N + 1, n) arrays, rad and rad/s -- true plant state.
    q_ref, dq_ref, ddq_ref : (N + 1, n) arrays -- reference q_d, q̇_d, q̈_d.
    tau : (N, n) array, N·m -- controller torque, held over each interval.
    disturbance : (N, n) array, N·m -- external torque disturbance at the start of each interval
        (it is piecewise constant on a grid of its own correlation time, a multiple of the
        integration step).
    controller_time : (N,) array, s -- wall-clock time of each controller call.
    signals : dict of name -> (N, ...) array -- whatever the controller chose to log at each call
        (e.g. ``"sliding_surface"``, ``"theta"``, ``"lyapunov"``).
    sample_time : float, s
    info : dict -- the settings of the run (robot, controller, seed, ...), JSON-serialisable.
    completed : bool -- False if the run stopped early (see :class:`SimulationError`).
    controller_state : dict -- the controller's internal state at the end of the run.
    """

    t: Array
    q: Array
    dq: Array
    q_ref: Array
    dq_ref: Array
    ddq_ref: Array
    tau: Array
    disturbance: Array
    controller_time: Array
    signals: dict[str, Array] = field(default_factory=dict)
    sample_time: float = 1e-3
    info: dict[str, Any] = field(default_factory=dict)
    completed: bool = True
    controller_state: dict[str, Array] = field(default_factory=dict)

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return int(self.q.shape[1])

    @property
    def error(self) -> Array:
        """Tracking error e = q_d − q, shape (N + 1, n), rad."""
        return self.q_ref - self.q

    @property
    def error_rate(self) -> Array:
        """ė = q̇_d − q̇, shape (N + 1, n), rad/s."""
        return self.dq_ref - self.dq

    @property
    def t_control(self) -> Array:
        """Instants of the controller calls, shape (N,), s."""
        return self.t[:-1]

    def to_npz(self, path: str) -> None:
        """Write every array (and the signals, prefixed ``signal_``) to the NPZ file ``path``
        (``.npz`` is appended if missing, as :func:`numpy.savez` does).

        The file is written atomically (a temporary file beside it, then renamed): an error,
        a full disk or a kill leaves the earlier file, never a truncated one. Raises
        :class:`~armcontrol.errors.OutputError` naming ``path`` if it cannot be written.
        """
        arrays = {
            name: getattr(self, name)
            for name in (
                "t",
                "q",
                "dq",
                "q_ref",
                "dq_ref",
                "ddq_ref",
                "tau",
                "disturbance",
                "controller_time",
            )
        }
        arrays.update({f"signal_{k}": v for k, v in self.signals.items()})
        # uncompressed: zlib took longer than the 10 s run itself; the logs are a few MB
        target = str(path) if str(path).endswith(".npz") else f"{path}.npz"  # as np.savez does
        with atomic_open(target, "wb") as fh:
            np.savez(fh, sample_time=self.sample_time, completed=self.completed, **arrays)
