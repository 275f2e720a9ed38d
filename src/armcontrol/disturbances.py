"""External torque disturbance and sensor noise (method.md, "Disturbance").

A disturbance is a frozen description; the simulator draws its samples from a
``numpy.random.Generator`` derived from the run's seed, so the same seed gives the same noise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ._types import Array
from ._validation import as_positive, as_vector, check_numbers, check_type, format_bytes
from .errors import InvalidParameterError
from .models import Manipulator
from .references import Reference

#: The largest noise level :meth:`BandLimitedNoise.relative_to_nominal` accepts: a noise std
#: ten times the RMS of the torque the move needs (the paper's is 0.4). Beyond it a run only
#: measures how fast the noise throws the arm out of its range.
MAX_DISTURBANCE_LEVEL = 10.0

#: The most memory the nominal torque along a horizon (:func:`nominal_torque_rms`) may take,
#: bytes (q_d, q̇_d, q̈_d and τ at every sample, before the RMS); checked before allocation.
MAX_NOMINAL_BYTES = 4 * 2**30


@dataclass(frozen=True)
class BandLimitedNoise:
    """Zero-mean Gaussian torque noise held constant over each correlation time T_n.

    This is what Simulink's Band-Limited White Noise block produces: a new independent
    Gaussian sample every T_n seconds, held in between. The power spectral density of the
    equivalent white noise is std² · T_n.

    Parameters
    ----------
    std : (n,) array, N·m, >= 0
        Per-joint standard deviation.
    correlation_time : float, s, > 0
        Hold time T_n of each sample. The simulator requires it to be a whole number of
        integration steps so that the torque is constant within each step.
    """

    std: Array
    correlation_time: float = 0.01

    def __post_init__(self) -> None:
        s = as_vector("std", self.std)
        if np.any(s < 0):
            raise InvalidParameterError(f"std must be >= 0 for every joint, got {s}")
        object.__setattr__(self, "std", s)
        as_positive("correlation_time", self.correlation_time)

    @property
    def n_joints(self) -> int:
        return int(self.std.shape[0])

    def hold_steps(self, step: float) -> int:
        """Number of integration steps of length ``step`` that each sample is held for."""
        ratio = self.correlation_time / step
        k = int(round(ratio))
        if k < 1 or abs(ratio - k) > 1e-6:
            raise InvalidParameterError(
                f"correlation_time must be a whole number of integration steps "
                f"h = sample_time / substeps = {step:g} s, got {self.correlation_time:g} s"
            )
        return k

    def samples(self, duration: float, rng: np.random.Generator) -> Array:
        """Held values, shape (K, n), K = ceil(duration / T_n) + 1; sample k holds on
        [k T_n, (k + 1) T_n)."""
        k = int(np.ceil(as_positive("duration", duration) / self.correlation_time - 1e-9)) + 1
        return rng.standard_normal((k, self.n_joints)) * self.std

    @classmethod
    def relative_to_nominal(
        cls,
        model: Manipulator,
        reference: Reference,
        duration: float,
        *,
        level: float = 0.4,
        correlation_time: float = 0.01,
        sample_time: float = 1e-3,
    ) -> BandLimitedNoise:
        """Noise with per-joint std = ``level`` × RMS of the nominal torque (method.md).

        The nominal torque is τ_nom(t) = M̂(q_d) q̈_d + N̂(q_d, q̇_d), the torque that the
        nominal ``model`` needs to follow ``reference``, sampled every ``sample_time`` over
        [0, duration]. The paper's "40 % of the input signal" is ``level = 0.4``;
        ``correlation_time`` is the hold time T_n of each noise sample (s).
        """
        x = as_positive("level", level, allow_zero=True)
        if x > MAX_DISTURBANCE_LEVEL:
            raise InvalidParameterError(
                f"level = {x:g} exceeds MAX_DISTURBANCE_LEVEL = {MAX_DISTURBANCE_LEVEL:g}: the "
                f"noise std would be {x:g} times the RMS of the torque the move needs "
                f"(the paper's level is 0.4)"
            )
        rms = nominal_torque_rms(model, reference, duration, sample_time=sample_time)
        return cls(std=level * rms, correlation_time=correlation_time)


@dataclass(frozen=True)
class ConstantDisturbance:
    """A constant external torque d, N·m, shape (n,) (e.g. an unmodelled load)."""

    torque: Array

    def __post_init__(self) -> None:
        object.__setattr__(self, "torque", as_vector("torque", self.torque))

    @property
    def n_joints(self) -> int:
        return int(self.torque.shape[0])

    def hold_steps(self, step: float) -> int:
        """Held for the whole run."""
        return 2**62

    def samples(self, duration: float, rng: np.random.Generator) -> Array:
        """The single held value, shape (1, n); ``rng`` is not used."""
        return self.torque[None, :].copy()


#: Anything the simulator accepts as an external torque disturbance.
Disturbance = BandLimitedNoise | ConstantDisturbance


def nominal_torque_rms(
    model: Manipulator, reference: Reference, duration: float, *, sample_time: float = 1e-3
) -> Array:
    """Per-joint RMS (N·m) of τ_nom = M̂(q_d) q̈_d + N̂(q_d, q̇_d) over [0, duration], sampled
    every ``sample_time`` on the nominal ``model`` along ``reference`` (at most
    :data:`MAX_NOMINAL_BYTES` of arrays)."""
    check_type("model", model, Manipulator, "a Manipulator")
    check_type("reference", reference, Reference, "a Reference")
    as_positive("duration", duration)
    as_positive("sample_time", sample_time)
    samples = duration / sample_time + 1
    need = samples * (1 + 4 * model.n_joints) * 8
    if need > MAX_NOMINAL_BYTES:
        raise InvalidParameterError(
            f"duration = {duration:g} s at sample_time = {sample_time:g} s is {samples:.3g} "
            f"samples; the nominal torque along it would take {format_bytes(need)} "
            f"(> MAX_NOMINAL_BYTES = {format_bytes(MAX_NOMINAL_BYTES)})"
        )
    t = np.arange(0.0, duration + 0.5 * sample_time, sample_time)
    qd, dqd, ddqd = reference.evaluate(t)
    from .models.kernels import ChainDynamics

    tau = ChainDynamics.from_model(model).inverse_dynamics(qd, dqd, ddqd)
    return np.sqrt(np.mean(tau**2, axis=0))


@dataclass(frozen=True)
class SensorNoise:
    """White Gaussian noise on the measured q and q̇, drawn anew at every control sample.

    Parameters
    ----------
    q_std : (n,) array or float, rad, >= 0
    dq_std : (n,) array or float, rad/s, >= 0
    """

    q_std: ArrayLike = 0.0
    dq_std: ArrayLike = 0.0

    def __post_init__(self) -> None:
        # types at once; signs and shapes when the joint count is known (arrays())
        check_numbers("q_std", self.q_std)
        check_numbers("dq_std", self.dq_std)

    def arrays(self, n: int) -> tuple[Array, Array]:
        """The two std vectors as (n,) arrays, checked."""
        q = as_vector("q_std", self.q_std, n)
        dq = as_vector("dq_std", self.dq_std, n)
        if np.any(q < 0) or np.any(dq < 0):
            raise InvalidParameterError(f"q_std and dq_std must be >= 0, got {q}, {dq}")
        return q, dq
