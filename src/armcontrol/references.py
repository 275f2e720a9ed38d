"""Joint-space references: q_d(t), q̇_d(t), q̈_d(t).

Every reference is a frozen dataclass with :meth:`Reference.evaluate`, vectorised over time:
``evaluate(t)`` with ``t`` of shape (K,) returns three arrays of shape (K, n) (rad, rad/s,
rad/s²); a scalar ``t`` gives arrays of shape (n,).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ._types import Array
from ._validation import as_float_array, as_positive, as_vector, one_of
from .errors import InvalidParameterError


class Reference(ABC):
    """A desired joint trajectory."""

    #: Start and end configurations (rad), shape (n,).
    start: Array
    goal: Array

    @property
    def n_joints(self) -> int:
        return int(np.shape(self.start)[0])

    @property
    def end_time(self) -> float | None:
        """When the move reaches its goal and holds (s); None for a reference that never
        settles (a sinusoid) or does not say. A horizon shorter than this ends mid-move."""
        return None

    @abstractmethod
    def _profile(self, t: Array) -> tuple[Array, Array, Array]:
        """Return s(t), ṡ(t), s̈(t) of shape (K, n) for t of shape (K,)."""

    def evaluate(self, t: ArrayLike) -> tuple[Array, Array, Array]:
        """q_d, q̇_d, q̈_d at time(s) ``t`` (s)."""
        t_arr = as_float_array("t", t)
        scalar = t_arr.ndim == 0
        tt = np.atleast_1d(t_arr)
        if tt.ndim != 1 or not np.all(np.isfinite(tt)):
            raise InvalidParameterError(
                f"t must be a finite scalar or 1-D array, got shape {t_arr.shape}"
            )
        q, dq, ddq = self._profile(tt)
        if scalar:
            return q[0], dq[0], ddq[0]
        return q, dq, ddq


def _endpoints(start: ArrayLike, goal: ArrayLike) -> tuple[Array, Array]:
    s = as_vector("start", start)
    g = as_vector("goal", goal, s.shape[0])
    return s, g


@dataclass(frozen=True)
class Ramp(Reference):
    """Ramp from ``start`` to ``goal`` over [t_start, t_start + duration], then hold (Section 4).

    A linear ramp has a Dirac q̈_d at its corners. With ``blend = 0`` (the paper's Simulink
    ramp) q̈_d is taken as 0 there; with ``blend > 0`` each corner is replaced by a parabolic
    blend of that length (s), keeping the same start, goal and total duration, so q̇_d is
    continuous and q̈_d is piecewise constant.
    """

    start: Array
    goal: Array
    duration: float = 1.0
    t_start: float = 0.0
    blend: float = 0.0

    def __post_init__(self) -> None:
        s, g = _endpoints(self.start, self.goal)
        object.__setattr__(self, "start", s)
        object.__setattr__(self, "goal", g)
        as_positive("duration", self.duration)
        as_positive("t_start", self.t_start, allow_zero=True)
        as_positive("blend", self.blend, allow_zero=True)
        if 2 * self.blend > self.duration:
            raise InvalidParameterError(
                f"blend must be <= duration / 2 = {self.duration / 2}, got {self.blend}"
            )

    @property
    def end_time(self) -> float:
        """t_start + duration, s."""
        return float(self.t_start + self.duration)

    def _profile(self, t: Array) -> tuple[Array, Array, Array]:
        T, b = self.duration, self.blend
        tau = np.clip(t - self.t_start, 0.0, T)
        if b == 0.0:
            s = tau / T
            ds = np.where((t > self.t_start) & (t < self.t_start + T), 1.0 / T, 0.0)
            dds = np.zeros_like(t)
        else:
            v = 1.0 / (T - b)  # cruise speed of the normalised path
            acc = v / b
            s = np.where(
                tau < b,
                0.5 * acc * tau**2,
                np.where(tau > T - b, 1.0 - 0.5 * acc * (T - tau) ** 2, v * (tau - 0.5 * b)),
            )
            inside = (t > self.t_start) & (t < self.t_start + T)
            ds = np.where(tau < b, acc * tau, np.where(tau > T - b, acc * (T - tau), v)) * inside
            dds = np.where(tau < b, acc, np.where(tau > T - b, -acc, 0.0)) * inside
        d = self.goal - self.start
        return (self.start + s[:, None] * d, ds[:, None] * d, dds[:, None] * d)


@dataclass(frozen=True)
class Step(Reference):
    """Step from ``start`` to ``goal`` at ``t_step`` (q̇_d = q̈_d = 0 everywhere)."""

    start: Array
    goal: Array
    t_step: float = 0.0

    def __post_init__(self) -> None:
        s, g = _endpoints(self.start, self.goal)
        object.__setattr__(self, "start", s)
        object.__setattr__(self, "goal", g)
        as_positive("t_step", self.t_step, allow_zero=True)

    @property
    def end_time(self) -> float:
        """t_step, s."""
        return float(self.t_step)

    def _profile(self, t: Array) -> tuple[Array, Array, Array]:
        on = (t >= self.t_step)[:, None]
        q = np.where(on, self.goal, self.start)
        z = np.zeros_like(q)
        return q, z, z.copy()


@dataclass(frozen=True)
class Quintic(Reference):
    """Quintic point-to-point move with zero velocity and acceleration at both ends.

    s(τ) = 10τ³ − 15τ⁴ + 6τ⁵, τ = (t − t_start)/duration ∈ [0, 1], then hold.
    """

    start: Array
    goal: Array
    duration: float = 1.0
    t_start: float = 0.0

    def __post_init__(self) -> None:
        s, g = _endpoints(self.start, self.goal)
        object.__setattr__(self, "start", s)
        object.__setattr__(self, "goal", g)
        as_positive("duration", self.duration)
        as_positive("t_start", self.t_start, allow_zero=True)

    @property
    def end_time(self) -> float:
        """t_start + duration, s."""
        return float(self.t_start + self.duration)

    def _profile(self, t: Array) -> tuple[Array, Array, Array]:
        T = self.duration
        x = np.clip((t - self.t_start) / T, 0.0, 1.0)
        s = x**3 * (10 - 15 * x + 6 * x**2)
        ds = 30 * x**2 * (1 - x) ** 2 / T
        dds = 60 * x * (1 - x) * (1 - 2 * x) / T**2
        d = self.goal - self.start
        return self.start + s[:, None] * d, ds[:, None] * d, dds[:, None] * d


@dataclass(frozen=True)
class Sinusoid(Reference):
    """q_d = offset + amplitude · sin(2π f t + phase), per joint."""

    offset: Array
    amplitude: Array
    frequency: Array
    phase: Array | float = 0.0

    def __post_init__(self) -> None:
        o = as_vector("offset", self.offset)
        n = o.shape[0]
        object.__setattr__(self, "offset", o)
        object.__setattr__(self, "amplitude", as_vector("amplitude", self.amplitude, n))
        f = as_vector("frequency", self.frequency, n)
        if np.any(f < 0):
            raise InvalidParameterError(f"frequency must be >= 0, got {f}")
        object.__setattr__(self, "frequency", f)
        object.__setattr__(self, "phase", as_vector("phase", self.phase, n))

    @property
    def start(self) -> Array:  # type: ignore[override]
        return self.offset + self.amplitude * np.sin(self.phase)

    @property
    def goal(self) -> Array:  # type: ignore[override]
        return self.offset

    def _profile(self, t: Array) -> tuple[Array, Array, Array]:
        w = 2 * np.pi * self.frequency
        arg = t[:, None] * w + self.phase
        a = self.amplitude
        return self.offset + a * np.sin(arg), a * w * np.cos(arg), -a * w**2 * np.sin(arg)


REFERENCES = {"ramp": Ramp, "step": Step, "quintic": Quintic, "sinusoid": Sinusoid}


def make_reference(
    kind: str,
    start: ArrayLike,
    goal: ArrayLike,
    *,
    move_time: float = 1.0,
    t_start: float = 0.0,
    blend: float = 0.0,
    frequency: float = 0.5,
) -> Reference:
    """A point-to-point reference of any kind in :data:`REFERENCES`, from one set of numbers.

    The one builder used by the CLI, experiment files and scripts, so that each accepts every
    kind.

    Parameters
    ----------
    kind : {"ramp", "step", "quintic", "sinusoid"}
    start, goal : (n,) array_like
        Joint configurations, rad. A sinusoid oscillates about ``start`` with amplitude
        ``goal − start``.
    move_time : float
        Duration of the move, s (ramp and quintic).
    t_start : float
        When the move starts (ramp, quintic; the step's time; a sinusoid is shifted by it), s.
    blend : float
        Parabolic blend at the ramp's corners, s (ramp only; 0 is the paper's ramp).
    frequency : float
        Frequency of the sinusoid, Hz.
    """
    one_of("kind", kind, sorted(REFERENCES))
    start, goal = _endpoints(start, goal)
    # checked here, under the names the caller used (a Ramp calls move_time its duration)
    move_time = as_positive("move_time", move_time)
    t_start = as_positive("t_start", t_start, allow_zero=True)
    blend = as_positive("blend", blend, allow_zero=True)
    frequency = as_positive("frequency", frequency)
    if kind == "ramp" and 2 * blend > move_time:
        raise InvalidParameterError(
            f"blend must be <= move_time / 2 = {move_time / 2:g} s, got {blend:g} s"
        )
    if kind == "ramp":
        return Ramp(start, goal, duration=move_time, t_start=t_start, blend=blend)
    if kind == "step":
        return Step(start, goal, t_step=t_start)
    if kind == "quintic":
        return Quintic(start, goal, duration=move_time, t_start=t_start)
    s = np.asarray(start, dtype=float)
    f = frequency
    return Sinusoid(
        s, np.asarray(goal, dtype=float) - s, np.full(s.shape, f), -2 * np.pi * f * t_start
    )
