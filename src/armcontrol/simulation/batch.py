"""Many closed loops in one call: :func:`simulate_batch` and its :class:`BatchResult`.

A batch is B members, each a (plant, gain set, seed) triple that share one compiled control
law, one nominal model and one reference; members are independent, so member b's numbers
are those of ``simulate(plants[b], controllers[b], reference, seed=seeds[b], ...)`` bit for
bit, whatever B and however the batch is split into chunks.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._types import Array
from .._validation import (
    as_flag,
    as_int,
    as_positive,
    as_vector,
    check_type,
    format_bytes,
    format_seconds,
    one_of,
    whole_samples,
)
from ..controllers.compiled import CompiledController, batch_parameters
from ..disturbances import BandLimitedNoise, ConstantDisturbance, Disturbance, SensorNoise
from ..errors import InvalidParameterError, InvalidTypeError
from ..models import Manipulator
from ..models.kernels import ChainDynamics
from ..references import Reference
from . import engine
from .integrators import pack_friction
from .plant import Plant, VaryingPlant

#: Logging modes of :func:`simulate_batch`.
LOG_MODES = ("full", "decimated", "metrics")

#: Metrics accumulated online for every member (definitions as in :mod:`armcontrol.metrics`).
ONLINE_METRICS = (
    "overshoot",
    "iae",
    "ise",
    "itae",
    "rms_error",
    "torque_rms",
    "peak_torque",
    "torque_variation",
)

#: Bytes per float.
_F8 = 8

#: The most memory one call of :func:`~armcontrol.simulation.simulate` or
#: :func:`simulate_batch` may allocate for its arrays, bytes: the reference on the sample grid,
#: the logs of every member and the noise tables of one chunk of members. Checked, with the
#: estimate in the message, before any of it is allocated; ``simulate_batch(max_log_bytes=)``
#: sets another limit for one call.
MAX_RUN_BYTES = 4 * 2**30

#: The most RK4 steps (samples × sub-steps × members) one call may take: about 2.5 h of one
#: core at the 3-joint PUMA's ~9 µs per step. Checked, with the time estimate, before any work.
MAX_RUN_STEPS = 10**9

#: Default ``limit_margin`` of :func:`~armcontrol.simulation.simulate` and
#: :func:`simulate_batch`, (position, velocity): a run fails at the first sample where a joint
#: leaves its position range widened to (1 + 0.25) times its width about its middle (an eighth
#: of the width past either end) or exceeds (1 + 1.0) times its velocity limit (see
#: :func:`joint_bounds`). No closed-loop run of the test suite or of the paper's reproduction
#: (tuning included) leaves a stated range at all, and none comes closer than 1.73 times a
#: velocity limit (the PUMA 560's "typical" speeds are not hardware limits).
LIMIT_MARGIN = (0.25, 1.0)

#: What ``limit_margin`` may be: one margin for both, (position, velocity), or None (no check).
Margin = float | tuple[float, float] | None


@dataclass(frozen=True)
class BatchMetrics:
    """Online metrics of every member: ``per_joint`` (B, n) arrays and ``totals`` (B,).

    Definitions follow :func:`armcontrol.metrics.compute_metrics` (trapezoidal error
    integrals over the N + 1 samples, RMS over the samples, torque metrics over the N held
    intervals, overshoot of the move q0 → q_ref[-1]); totals combine joints the same way
    (sums of integrals and variation, RMS over joints, max of peaks and of the overshoot
    over moving joints). For a member that failed they cover the samples before the failure.
    """

    per_joint: dict[str, Array]
    totals: dict[str, Array]

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly: name -> list over members (totals) and name -> (B, n) lists."""
        return {
            "totals": {k: [_json(x) for x in v] for k, v in self.totals.items()},
            "per_joint": {
                k: [[_json(x) for x in row] for row in v] for k, v in self.per_joint.items()
            },
        }


def _json(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


@dataclass
class BatchResult:
    """Logs, status and metrics of B closed loops.

    Attributes
    ----------
    t : (L,) array, s -- instants of the logged states (every ``log_every``-th sample; empty
        with ``log="metrics"``).
    q, dq : (B, L, n) arrays -- true plant states; NaN after a member's failure.
    q_ref, dq_ref, ddq_ref : (L, n) arrays -- the shared reference at ``t``.
    tau, disturbance : (B, L_τ, n) arrays -- held torque and external disturbance at the
        logged control instants ``t_control``.
    signals : dict name -> (B, L_τ, ...) arrays -- the law's logged signals.
    metrics : BatchMetrics -- online metrics of every member.
    steps_completed : (B,) int array -- intervals run (N for a completed member).
    failure_time : (B,) array, s -- NaN for a completed member.
    failure_joint : (B,) int array -- 0-based joint, −1 if none.
    failure_reason : list of str -- '' for a completed member.
    controller_state : dict name -> (B, ...) arrays -- each member's final state.
    q_final, dq_final : (B, n) arrays -- the state where each member stopped.
    sample_time, log_every : the run's T_s and decimation.
    info : dict -- settings (controller, parameters, substeps, seeds).
    """

    t: Array
    q: Array
    dq: Array
    q_ref: Array
    dq_ref: Array
    ddq_ref: Array
    tau: Array
    disturbance: Array
    signals: dict[str, Array]
    metrics: BatchMetrics
    steps_completed: NDArray[np.int64]
    failure_time: Array
    failure_joint: NDArray[np.int64]
    failure_reason: list[str]
    controller_state: dict[str, Array]
    q_final: Array
    dq_final: Array
    sample_time: float
    log_every: int
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def n_members(self) -> int:
        return int(self.q_final.shape[0])

    @property
    def completed(self) -> NDArray[np.bool_]:
        """(B,) True where the member ran to the end."""
        return np.array([r == "" for r in self.failure_reason])

    @property
    def t_control(self) -> Array:
        """Logged control instants, shape (L_τ,), s."""
        return self.t[: self.tau.shape[1]]

    def failures(self) -> list[dict[str, Any]]:
        """One record per failed member: index, time, joint (1-based) and reason."""
        return [
            {
                "member": i,
                "time": float(self.failure_time[i]),
                "joint": int(self.failure_joint[i]) + 1,
                "reason": self.failure_reason[i],
            }
            for i in range(self.n_members)
            if self.failure_reason[i]
        ]


@dataclass(frozen=True)
class _Prepared:
    """Everything the compiled loop needs that does not depend on the member chunk."""

    controllers: list[CompiledController]
    plants: list[Plant | VaryingPlant]
    seeds: list[int]
    disturbances: list[Disturbance | None]
    sensor_noise: SensorNoise | None
    ts: float
    m_sub: int
    n_steps: int
    t_grid: Array
    q_ref: Array
    dq_ref: Array
    ddq_ref: Array
    q0: Array
    dq0: Array
    hold: int
    qb: float
    vb: float
    margin: tuple[float, float] | None
    bounds: Array  # (B, 3, n), see joint_bounds()
    move_end: float | None  # reference.end_time


def _broadcast(value: Any, b: int) -> list[Any]:
    items = list(value) if isinstance(value, Sequence) and not isinstance(value, str) else [value]
    return items * b if len(items) == 1 else items


def _members(**members: Any) -> int:
    """The batch size B: every argument has one member (shared) or B of them."""
    sizes = {
        name: len(x) if isinstance(x, Sequence) and not isinstance(x, str) else 1
        for name, x in members.items()
    }
    big = {name: k for name, k in sizes.items() if k != 1}
    if len(set(big.values())) > 1:
        said = ", ".join(f"{name} has {k}" for name, k in big.items())
        raise InvalidParameterError(
            f"batch members disagree: {said}; each must have 1 member (shared) or the same number B"
        )
    return max(sizes.values())


def stable_substeps(plant: Plant | VaryingPlant, sample_time: float, q_samples: Array) -> int:
    """The fewest RK4 sub-steps per sample of ``sample_time`` (s) that keep the ``plant``'s
    viscous friction stable at the configurations ``q_samples`` (K, n).

    Viscous friction B q̇ makes the velocity decay with rates λ = eig(M(q)⁻¹ B); RK4 is
    stable for h λ below about 2.785 on the real axis. This asks h λ_max ≤ 2.5 over the given
    configurations (for a stiff wrist, e.g. the 6-joint PUMA with its published friction:
    h B/M ≈ 4.5 at h = 1 ms, so 2 sub-steps). A :class:`VaryingPlant` needs what the stiffer
    of its two ends needs: λ_max = max over x of xᵀBx / xᵀMx, and with M and B both linear
    in the blend weight, that ratio is monotonic in it for every x.
    """
    if isinstance(plant, VaryingPlant):
        return max(stable_substeps(p, sample_time, q_samples) for p in (plant.before, plant.after))
    if plant.friction is None or not np.any(plant.friction.viscous > 0):
        return 1
    if len(q_samples) == 0:
        return 1
    visc = np.diag(plant.friction.viscous)
    masses = np.array([plant.model.mass_matrix(q) for q in q_samples])
    # stacked: LAPACK solves and decomposes each configuration's matrix as one at a time would
    lam = max(0.0, float(np.max(np.real(np.linalg.eigvals(np.linalg.solve(masses, visc))))))
    return max(1, math.ceil(sample_time * lam / RK4_VISCOUS_LIMIT))


#: The largest h·λ (viscous decay rate) :func:`stable_substeps` allows per RK4 step.
RK4_VISCOUS_LIMIT = 2.5


@dataclass(frozen=True)
class RunGrid:
    """The checked settings every sampled run shares (one member or a batch)."""

    ts: float
    n_steps: int
    substeps: int
    t_grid: Array
    q_ref: Array
    dq_ref: Array
    ddq_ref: Array
    q0: Array
    dq0: Array
    position_bound: float
    velocity_bound: float
    limit_margin: tuple[float, float] | None = None
    bounds: Array = field(default_factory=lambda: np.zeros((0, 3, 0)))

    @property
    def h(self) -> float:
        """Integration step T_s / substeps, s."""
        return self.ts / self.substeps


@dataclass(frozen=True)
class RunSize:
    """What a run will allocate besides its reference, for the estimate of :func:`check_run`.

    Attributes
    ----------
    members : int -- closed loops whose logs are kept.
    log_every : int -- every how many samples a state is logged (0: no logs).
    n_signals : int -- floats of the controller's signals per logged sample.
    chunk : int -- members whose noise tables exist at once.
    copies : int -- how many times the logs are held (the Python loop copies them into its
        result).
    step_seconds : float -- rough cost of one RK4 step with the law, s (for the time estimate).
    """

    members: int = 1
    log_every: int = 1
    n_signals: int = 0
    chunk: int = 1
    copies: int = 1
    step_seconds: float = 10e-6


def run_bytes(
    n_steps: int,
    n: int,
    size: RunSize,
    *,
    noise_rows: int = 0,
    sensor_noise: bool = False,
) -> int:
    """Bytes the arrays of a run take: the reference on the grid of ``n_steps`` + 1 samples of
    ``n`` joints (and its copy on the log grid in the result), the logs of
    :attr:`RunSize.members` members and the noise tables of one chunk (``noise_rows`` held
    disturbance values per member, sensor noise at every sample; each drawn, then gathered
    into the chunk's table).

    A sample of the reference is t, q_d, q̇_d and q̈_d (1 + 3n floats). A member's logs are
    counted, :attr:`RunSize.copies` times, as rows of 4n + ``n_signals`` + 1 floats (q, q̇, τ,
    the disturbance, the signals and the controller time) at each of the
    ``n_steps // log_every + 1`` logged instants: the logs of the intervals (τ, disturbance,
    signals, controller time) have a row fewer when the run ends on a logged instant and a
    batch keeps no controller time, so the estimate exceeds those arrays by that much. A run
    without disturbance has ``noise_rows`` = 0 (the one row of zeros it holds is not counted).
    """
    samples = n_steps + 1
    rows = n_steps // size.log_every + 1 if size.log_every > 0 else 0
    reference = (samples + rows) * (1 + 3 * n)
    logs = size.copies * size.members * rows * (4 * n + size.n_signals + 1)
    noise = 2 * size.chunk * (noise_rows * n + (2 * n * n_steps if sensor_noise else 0))
    return _F8 * (reference + logs + noise)


def check_margin(limit_margin: Any) -> tuple[float, float] | None:
    """``limit_margin`` as (position, velocity) margins, each a finite number >= 0, or None."""
    if limit_margin is None:
        return None
    if isinstance(limit_margin, (tuple, list)):
        if len(limit_margin) != 2:
            raise InvalidParameterError(
                f"limit_margin must be a number, a (position, velocity) pair or None, got "
                f"{len(limit_margin)} values"
            )
        pos, vel = limit_margin
    else:
        pos = vel = limit_margin
    return (
        as_positive("limit_margin (position)", pos, allow_zero=True),
        as_positive("limit_margin (velocity)", vel, allow_zero=True),
    )


def joint_bounds(plants: Sequence[Any], n: int, margin: tuple[float, float] | None) -> Array:
    """The limits a run checks at every sample, shape (P, 3, n): lowest q, highest q and
    largest |q̇| of each of the ``plants`` of ``n`` joints (inf where there is none).

    A plant with a :class:`~armcontrol.models.Manipulator` ``model`` states each joint's range
    [lo, hi] (:attr:`~armcontrol.models.Manipulator.joint_limits`, a URDF's ``<limit lower
    upper>``) and speed v (:attr:`~armcontrol.models.Manipulator.velocity_limits`, ``<limit
    velocity>``). With ``margin`` (m_q, m_v) the run may reach the range widened to
    (1 + m_q) times its width about its middle, [lo − m_q (hi − lo)/2, hi + m_q (hi − lo)/2],
    and |q̇| <= (1 + m_v) v; ``margin=None`` (or a plant without a model) checks nothing here.
    A :class:`VaryingPlant` has the limits of its arm before and after the change (the same:
    its kinematic chain and limits do not change), so the check is the same on both sides.
    """
    out = np.full((len(plants), 3, n), np.inf)
    out[:, 0] = -np.inf
    if margin is None:
        return out
    m_q, m_v = margin
    for i, plant in enumerate(plants):
        model = (
            plant.before.model if isinstance(plant, VaryingPlant) else getattr(plant, "model", None)
        )
        if not isinstance(model, Manipulator) or model.n_joints != n:
            continue
        lo, hi = model.joint_limits[:, 0], model.joint_limits[:, 1]
        half = 0.5 * (hi - lo)
        out[i, 0] = lo - m_q * half
        out[i, 1] = hi + m_q * half
        speed = np.abs(model.velocity_limits)
        out[i, 2] = np.where(speed > 0, (1.0 + m_v) * speed, np.inf)
    return out


def describe_fault(
    reason: int,
    joint: int,
    q: Array,
    dq: Array,
    bound: tuple[float, float],
    limits: Array,
    margin: tuple[float, float] | None,
) -> str:
    """The words of a failure ``reason`` (an :data:`~armcontrol.simulation.engine.REASONS`
    code) at ``joint`` (0-based) with the state ``q``, ``dq`` where the run stopped, its
    absolute ``bound`` (position, velocity) and its ``limits`` (3, n) (see
    :func:`joint_bounds`) for ``margin``."""
    j = joint
    if reason == engine.TAU_NOT_FINITE:
        return f"the controller returned a non-finite torque on joint {j + 1}"
    if reason in (engine.Q_NOT_FINITE, engine.DQ_NOT_FINITE):
        name, x = ("q", q[j]) if reason == engine.Q_NOT_FINITE else ("dq", dq[j])
        return f"joint {j + 1} {name} = {x:.6g} is not finite"
    if reason == engine.Q_BOUND:
        return f"joint {j + 1} q = {q[j]:.6g} exceeds the bound {bound[0]:g} rad"
    if reason == engine.DQ_BOUND:
        return f"joint {j + 1} dq = {dq[j]:.6g} exceeds the bound {bound[1]:g} rad/s"
    m_q, m_v = (0.0, 0.0) if margin is None else margin
    off = "pass limit_margin=None to check only position_bound and velocity_bound"
    if reason == engine.Q_LIMIT:
        a, b = limits[0, j], limits[1, j]
        half = 0.5 * (b - a) / (1.0 + m_q)
        mid = 0.5 * (a + b)
        return (
            f"joint {j + 1} q = {q[j]:.6g} rad left its range [{mid - half:.4g}, "
            f"{mid + half:.4g}] rad widened by limit_margin = {m_q:g} to [{a:.4g}, {b:.4g}] "
            f"rad (the loop diverged, or it drives the joint through its stops; {off})"
        )
    v = limits[2, j]
    return (
        f"joint {j + 1} dq = {dq[j]:.6g} rad/s exceeds its velocity limit "
        f"{v / (1.0 + m_v):.4g} rad/s widened by limit_margin = {m_v:g} to {v:.4g} rad/s (the "
        f"loop diverged, or it drives the joint far faster than the model states; {off})"
    )


def check_run(
    n: int,
    reference: Reference,
    *,
    controller_joints: int,
    duration: float,
    sample_time: float,
    substeps: int | None,
    plants: Sequence[Any],
    disturbances: Sequence[Disturbance | None],
    sensor_noise: SensorNoise | None,
    seeds: Sequence[Any],
    q0: ArrayLike | None,
    dq0: ArrayLike | None,
    position_bound: float,
    velocity_bound: float,
    limit_margin: Margin = LIMIT_MARGIN,
    size: RunSize | None = None,
    max_bytes: float | None = None,
) -> RunGrid:
    """Check the settings of a run of ``n`` joints (both loops use this), before any work.

    ``n`` is the plants' joint count; the controller's (``controller_joints``) and the
    reference's must match it. ``plants`` are the distinct plants of the run and ``seeds``,
    ``disturbances`` one per member; the remaining settings are those of
    :func:`~armcontrol.simulation.simulate`.

    ``substeps=None`` takes the fewest that every built-in :class:`Plant` among ``plants``
    needs (:func:`stable_substeps`; 1 for other plants); fewer than that raise. The arrays the
    run will allocate (``size``, see :func:`run_bytes`) must fit in ``max_bytes`` (default
    :data:`MAX_RUN_BYTES`) and its RK4 steps in :data:`MAX_RUN_STEPS`; both are checked before
    the reference is sampled. The returned grid holds :func:`joint_bounds` of ``plants`` for
    ``limit_margin``.
    """
    if controller_joints != n or reference.n_joints != n:
        raise InvalidParameterError(
            f"joint counts differ: plant {n}, controller {controller_joints}, "
            f"reference {reference.n_joints}"
        )
    ts = as_positive("sample_time", sample_time)
    n_steps = whole_samples(duration, ts)
    for s in seeds:
        if isinstance(s, (bool, np.bool_)) or not isinstance(s, (int, np.integer)):
            raise InvalidTypeError(f"seed must be an integer >= 0, got {s!r}")
        if s < 0:
            raise InvalidParameterError(f"seed must be an integer >= 0, got {s!r}")
    qb = as_positive("position_bound", position_bound)
    vb = as_positive("velocity_bound", velocity_bound)
    margin = check_margin(limit_margin)
    for d in disturbances:
        if d is not None and not isinstance(d, (BandLimitedNoise, ConstantDisturbance)):
            raise InvalidTypeError(
                f"disturbance must be a BandLimitedNoise or ConstantDisturbance, "
                f"got {type(d).__name__}"
            )
        if d is not None and d.n_joints != n:
            raise InvalidParameterError(f"disturbance has {d.n_joints} joints, plant has {n}")
    if sensor_noise is not None:
        check_type("sensor_noise", sensor_noise, SensorNoise, "a SensorNoise")
        sensor_noise.arrays(n)
    start = None if q0 is None else as_vector("q0", q0, n)
    vel = None if dq0 is None else as_vector("dq0", dq0, n)
    # the sub-steps the stiffest plant needs, checked on configurations along the reference
    stride = max(1, n_steps // 20)
    probe, _, _ = reference.evaluate(np.arange(0, n_steps + 1, stride, dtype=float) * ts)
    # a plant shared by several members (seeds, gain sets) is checked once
    built_in = {id(p): p for p in plants if isinstance(p, (Plant, VaryingPlant))}
    need = max([stable_substeps(p, ts, probe) for p in built_in.values()] + [1])
    if substeps is None:
        m_sub = need
    else:
        m_sub = as_int("substeps", substeps)
        if m_sub < need:
            raise InvalidParameterError(
                f"substeps = {m_sub} is too few for the plant's viscous friction: RK4 at "
                f"h = {ts / m_sub:g} s would be unstable (h·λ_max(M⁻¹B) > "
                f"{RK4_VISCOUS_LIMIT}); use substeps >= {need} (or None to choose it)"
            )
    _check_size(n, n_steps, m_sub, ts, size or RunSize(), disturbances, sensor_noise, max_bytes)
    t_grid: Array = np.arange(n_steps + 1, dtype=float) * ts
    q_ref, dq_ref, ddq_ref = reference.evaluate(t_grid)
    # Default start: where the reference starts (for a step at t = 0, before the step).
    start = as_vector("q0", reference.start, n).copy() if start is None else start.copy()
    vel = dq_ref[0].copy() if vel is None else vel.copy()
    bounds = joint_bounds(plants, n, margin)
    return RunGrid(
        ts, n_steps, m_sub, t_grid, q_ref, dq_ref, ddq_ref, start, vel, qb, vb, margin, bounds
    )


def _check_size(
    n: int,
    n_steps: int,
    m_sub: int,
    ts: float,
    size: RunSize,
    disturbances: Sequence[Disturbance | None],
    sensor_noise: SensorNoise | None,
    max_bytes: float | None,
) -> None:
    """Refuse a run whose arrays or RK4 steps exceed the limits, with the estimate."""
    horizon = f"{n_steps:,} samples of {ts:g} s"
    steps = n_steps * m_sub * size.members
    if steps > MAX_RUN_STEPS:
        raise InvalidParameterError(
            f"duration: {horizon} × {m_sub} RK4 sub-steps × {size.members} member(s) = "
            f"{steps:.3g} RK4 steps exceeds MAX_RUN_STEPS = {MAX_RUN_STEPS:.3g}: about "
            f"{format_seconds(steps * size.step_seconds)} of compute at "
            f"{size.step_seconds * 1e6:.3g} µs per step; shorten the horizon or use fewer "
            f"members (a stiff plant needs many sub-steps: check its friction and masses)"
        )
    rows = 0
    for d in disturbances:
        if isinstance(d, BandLimitedNoise):
            rows = max(rows, math.ceil(n_steps * ts / d.correlation_time - 1e-9) + 1)
        elif d is not None:
            rows = max(rows, 1)
    need = run_bytes(n_steps, n, size, noise_rows=rows, sensor_noise=sensor_noise is not None)
    limit = MAX_RUN_BYTES if max_bytes is None else max_bytes
    if need > limit:
        raise InvalidParameterError(
            f"duration: {horizon} of {n} joints would take {format_bytes(need)} of arrays "
            f"(reference, logs of {size.members} member(s), noise) > the limit "
            f"{format_bytes(limit)} (MAX_RUN_BYTES, or max_log_bytes): shorten the horizon, or "
            f"in simulate_batch use log='decimated' with a larger log_every, log='metrics', "
            f"log_signals=False, a smaller chunk_size or fewer members"
        )


def prepare(
    plants: Plant | VaryingPlant | Sequence[Plant | VaryingPlant],
    controllers: CompiledController | Sequence[CompiledController],
    reference: Reference,
    *,
    duration: float,
    sample_time: float,
    substeps: int | None,
    disturbance: Disturbance | Sequence[Disturbance | None] | None,
    sensor_noise: SensorNoise | None,
    seeds: int | Sequence[int],
    q0: ArrayLike | None,
    dq0: ArrayLike | None,
    position_bound: float,
    velocity_bound: float,
    limit_margin: Margin = LIMIT_MARGIN,
    log_every: int = 1,
    log_signals: bool = True,
    chunk: int = 256,
    max_bytes: float | None = None,
) -> _Prepared:
    """Check every argument and build what the members share, before any work.

    ``log_every`` (0: no logs), ``log_signals`` and ``chunk`` say what the run will log, for
    the memory check against ``max_bytes`` (default :data:`MAX_RUN_BYTES`).
    """
    b = _members(plants=plants, controllers=controllers, seeds=seeds, disturbance=disturbance)
    plant_list = _broadcast(plants, b)
    ctrl_list = _broadcast(controllers, b)
    seed_list = _broadcast(seeds, b)
    dist_list = _broadcast(disturbance, b)
    for p in plant_list:
        check_type(
            "plants", p, (Plant, VaryingPlant), "Plant or VaryingPlant objects (the built-in plant)"
        )
    for c in ctrl_list:
        if not isinstance(c, CompiledController):
            raise InvalidTypeError(
                f"controller must be a compiled controller ({', '.join(_compiled_names())}), "
                f"got {type(c).__name__}; run other controllers with simulate()"
            )
    check_type("reference", reference, Reference, "a Reference")
    n = plant_list[0].n_joints
    for p in plant_list:
        if p.n_joints != n:
            raise InvalidParameterError(f"plants must all have {n} joints, got {p.n_joints}")
    run = check_run(
        n,
        reference,
        controller_joints=ctrl_list[0].n_joints,
        duration=duration,
        sample_time=sample_time,
        substeps=substeps,
        plants=_distinct(plant_list),
        disturbances=dist_list,
        sensor_noise=sensor_noise,
        seeds=seed_list,
        q0=q0,
        dq0=dq0,
        position_bound=position_bound,
        velocity_bound=velocity_bound,
        limit_margin=limit_margin,
        size=RunSize(
            members=b,
            log_every=log_every,
            n_signals=ctrl_list[0].signal_layout.size if log_signals else 0,
            chunk=min(b, chunk),
            step_seconds=type(ctrl_list[0]).estimated_step_seconds(ctrl_list[0].parameters()),
        ),
        max_bytes=max_bytes,
    )
    holds = {d.hold_steps(run.h) for d in dist_list if d is not None}
    if len(holds) > 1:
        raise InvalidParameterError(
            "disturbances of one batch must have one correlation time, got several"
        )
    hold = holds.pop() if holds else run.n_steps * run.substeps + 1
    batch_parameters(ctrl_list)  # checks that the controllers can share one batch
    for c in _distinct(ctrl_list):
        c.check_sample_time(run.ts)
    return _Prepared(
        ctrl_list,
        plant_list,
        [int(s) for s in seed_list],
        dist_list,
        sensor_noise,
        run.ts,
        run.substeps,
        run.n_steps,
        run.t_grid,
        run.q_ref,
        run.dq_ref,
        run.ddq_ref,
        run.q0,
        run.dq0,
        hold,
        run.position_bound,
        run.velocity_bound,
        run.limit_margin,
        joint_bounds(plant_list, n, run.limit_margin),
        reference.end_time,
    )


def move_info(end_time: float | None, horizon: float) -> dict[str, Any]:
    """What a run's ``info`` states about its move: ``move_end_time`` (the reference's
    :attr:`~armcontrol.references.Reference.end_time`, s, or None) and ``move_finished``
    (False when the ``horizon`` (s) ends before the move does: metrics such as the settling
    time are then those of an unfinished move)."""
    finished = end_time is None or end_time <= horizon * (1 + 1e-12)
    return {"move_end_time": end_time, "move_finished": bool(finished)}


def _distinct(items: list[Any]) -> list[Any]:
    seen: dict[int, Any] = {}
    for x in items:
        seen.setdefault(id(x), x)
    return list(seen.values())


def _compiled_names() -> list[str]:
    from ..controllers import CONTROLLERS

    return sorted(k for k, v in CONTROLLERS.items() if issubclass(v, CompiledController))


def _noise(prep: _Prepared, members: range) -> tuple[Array, Array]:
    """Held disturbance (b, K, n) and sensor noise (b, N, 2, n) of the given members.

    Each member draws from its own seed exactly as simulate() does: two independent
    streams spawned from SeedSequence(seed), the first for the disturbance.
    """
    n = prep.q0.shape[0]
    held, meas = [], []
    for i in members:
        noise_rng, sensor_rng = (
            np.random.default_rng(s) for s in np.random.SeedSequence(prep.seeds[i]).spawn(2)
        )
        d = prep.disturbances[i]
        held.append(np.zeros((1, n)) if d is None else d.samples(prep.n_steps * prep.ts, noise_rng))
        if prep.sensor_noise is not None:
            q_std, dq_std = prep.sensor_noise.arrays(n)
            meas.append(
                sensor_rng.standard_normal((prep.n_steps, 2, n)) * np.stack([q_std, dq_std])
            )
    k = max(x.shape[0] for x in held)
    dist = np.zeros((len(held), k, n))
    for i, x in enumerate(held):
        dist[i, : x.shape[0]] = x
    if prep.sensor_noise is None:
        return dist, np.zeros((len(held), 0, 2, n))
    return dist, np.stack(meas)


def run_prepared(
    prep: _Prepared, members: range, *, log_every: int, log_signals: bool
) -> dict[str, Any]:
    """Run the given members of a prepared batch; raw arrays keyed by name."""
    b = len(members)
    ctrl0 = prep.controllers[members[0]]
    n = prep.q0.shape[0]
    p_all, aux = batch_parameters([prep.controllers[i] for i in members])
    if np.all(p_all == p_all[0]):
        p_all = p_all[:1]
    before = [_before(prep.plants[i]) for i in members]
    dyn = ChainDynamics.from_models([p.model for p in before])
    kin, nom_inert, gravity = ctrl0.nominal_arrays()
    if not np.allclose(kin, dyn.kin, rtol=1e-12, atol=1e-12):
        raise InvalidParameterError(
            "the controller's nominal model and the plant must share one kinematic chain"
        )
    fric = np.stack([pack_friction(p.friction, n) for p in before], axis=1)
    inert1, fric1, change = _changes(prep, members, dyn.inert, fric)
    dist, meas = _noise(prep, members)
    # one initial state per distinct controller (its sample-time checks ran in prepare())
    first: dict[int, Array] = {}
    for i in members:
        c = prep.controllers[i]
        if id(c) not in first:
            first[id(c)] = c.initial_state(prep.ts)
    s0 = np.stack([first[id(prep.controllers[i])] for i in members])
    n_sig = ctrl0.signal_layout.size if log_signals else 0
    if log_every > 0:
        rows, rows_tau = prep.n_steps // log_every + 1, -(-prep.n_steps // log_every)
    else:
        rows, rows_tau = 0, 0
    q_log = np.full((b, rows, n), np.nan)
    dq_log = np.full((b, rows, n), np.nan)
    tau_log = np.full((b, rows_tau, n), np.nan)
    dist_log = np.full((b, rows_tau, n), np.nan)
    sig_log = np.full((b, rows_tau if log_signals else 0, n_sig), np.nan)
    acc = np.zeros((b, n, engine.N_ACC))
    s_out = np.empty_like(s0)
    q_out = np.empty((b, n))
    dq_out = np.empty((b, n))
    status = np.empty((b, 5))
    target = prep.q_ref[-1].copy()
    direction = np.sign(target - prep.q0)
    engine.run_batch(
        ctrl0.kind,
        prep.ts,
        prep.m_sub,
        prep.n_steps,
        prep.t_grid,
        prep.q_ref,
        prep.dq_ref,
        prep.ddq_ref,
        np.broadcast_to(prep.q0, (b, n)).copy(),
        np.broadcast_to(prep.dq0, (b, n)).copy(),
        p_all,
        aux,
        s0,
        kin,
        nom_inert,
        gravity,
        dyn.inert,
        fric[0],
        fric[1],
        fric[2],
        inert1,
        fric1,
        change,
        dist,
        prep.hold,
        meas,
        prep.qb,
        prep.vb,
        np.ascontiguousarray(prep.bounds[members.start : members.stop]),
        target,
        direction,
        max(log_every, 1),
        bool(log_signals and rows_tau > 0),
        ctrl0.cwork_size,
        q_log,
        dq_log,
        tau_log,
        dist_log,
        sig_log,
        acc,
        s_out,
        q_out,
        dq_out,
        status,
    )
    return {
        "q": q_log,
        "dq": dq_log,
        "tau": tau_log,
        "disturbance": dist_log,
        "signals": sig_log,
        "acc": acc,
        "state": s_out,
        "q_final": q_out,
        "dq_final": dq_out,
        "status": status,
        "direction": direction,
        "target": target,
    }


def _before(plant: Plant | VaryingPlant) -> Plant:
    """The plant at the start of the run."""
    return plant.before if isinstance(plant, VaryingPlant) else plant


def _changes(
    prep: _Prepared, members: range, inert0: Array, fric0: Array
) -> tuple[Array, Array, Array]:
    """The engine's ``inert1`` (b, n, 11), ``fric1`` (b, 3, n) and ``change`` (b, 3) rows.

    A fixed member gets its own parameters as the "after" ones and a first changed sample
    past the end of the run, so the loop never looks at them.
    """
    b, n = len(members), prep.q0.shape[0]
    inert1 = inert0.copy()
    fric1 = fric0.transpose(1, 0, 2).copy()  # (b, 3, n), its own memory
    change = np.empty((b, 3))
    change[:, 0] = prep.n_steps + 1
    change[:, 1:] = 0.0
    for row, i in enumerate(members):
        plant = prep.plants[i]
        if isinstance(plant, VaryingPlant):
            inert1[row] = ChainDynamics.from_model(plant.after.model).inert[0]
            fric1[row] = pack_friction(plant.after.friction, n)
            change[row] = plant.first_sample(prep.t_grid), plant.start, plant.ramp
    return inert1, fric1, change


def metrics_from_accumulators(
    acc: Array,
    steps: NDArray[np.int64],
    samples: NDArray[np.int64],
    t_grid: Array,
    direction: Array,
    target: Array,
    q0: Array,
) -> BatchMetrics:
    """BatchMetrics from the online accumulators (B, n, N_ACC), the intervals (B,) and the
    error samples (B,) each member accumulated."""
    size = np.abs(target - q0)
    moving = direction != 0
    with np.errstate(invalid="ignore", divide="ignore"):
        overshoot = np.where(
            moving, 100.0 * np.maximum(0.0, acc[..., engine.ACC_EXCESS]) / size, np.nan
        )
        span = (t_grid[steps] - t_grid[0])[:, None]
        per_joint = {
            "overshoot": overshoot,
            "iae": acc[..., engine.ACC_IAE].copy(),
            "ise": acc[..., engine.ACC_ISE].copy(),
            "itae": acc[..., engine.ACC_ITAE].copy(),
            "rms_error": np.sqrt(acc[..., engine.ACC_E2] / samples[:, None]),
            "torque_rms": np.sqrt(acc[..., engine.ACC_TAU2] / span),
            "peak_torque": acc[..., engine.ACC_PEAK].copy(),
            "torque_variation": acc[..., engine.ACC_TV].copy(),
        }
    if np.any(moving):
        over = np.max(overshoot[:, moving], axis=1)
    else:
        over = np.full(acc.shape[0], np.nan)
    totals = {
        "overshoot": over,
        "iae": per_joint["iae"].sum(axis=1),
        "ise": per_joint["ise"].sum(axis=1),
        "itae": per_joint["itae"].sum(axis=1),
        "rms_error": np.sqrt(np.mean(per_joint["rms_error"] ** 2, axis=1)),
        "torque_rms": np.sqrt(np.mean(per_joint["torque_rms"] ** 2, axis=1)),
        "peak_torque": per_joint["peak_torque"].max(axis=1),
        "torque_variation": per_joint["torque_variation"].sum(axis=1),
    }
    return BatchMetrics(per_joint, totals)


def simulate_batch(
    plants: Plant | VaryingPlant | Sequence[Plant | VaryingPlant],
    controller: CompiledController | Sequence[CompiledController],
    reference: Reference,
    *,
    duration: float,
    sample_time: float = 1e-3,
    substeps: int | None = None,
    disturbance: Disturbance | Sequence[Disturbance | None] | None = None,
    sensor_noise: SensorNoise | None = None,
    seeds: int | Sequence[int] = 0,
    q0: ArrayLike | None = None,
    dq0: ArrayLike | None = None,
    position_bound: float = 100.0,
    velocity_bound: float = 1000.0,
    limit_margin: Margin = LIMIT_MARGIN,
    log: str = "full",
    log_every: int = 10,
    log_signals: bool = True,
    chunk_size: int = 256,
    max_log_bytes: float | None = None,
) -> BatchResult:
    """Run B closed loops in one compiled call (in chunks of members) and return them all.

    Parameters
    ----------
    plants : Plant, VaryingPlant or a sequence of B of them
        True plants; they must share one kinematic chain (they may differ in masses,
        inertias, payload, rotor inertia and friction — e.g. ``nominal.perturbed(...)`` —
        and change during the run, each in its own way: :class:`VaryingPlant`).
    controller : compiled controller or sequence of B of them
        One configuration for all, or B gain sets of one controller type on one nominal
        model (same rule base, same state layout).
    reference : Reference
        Shared by all members.
    duration, sample_time, disturbance, sensor_noise, q0, dq0, position_bound, velocity_bound
        As in :func:`~armcontrol.simulation.simulate`; ``disturbance`` may be one per member.
    limit_margin : float, (float, float) or None
        As in :func:`~armcontrol.simulation.simulate` (default :data:`LIMIT_MARGIN`): a member
        that leaves its plant's joint limits widened by this margin is marked failed there.
    substeps : int, optional
        RK4 steps per sample; default the fewest that keep the plants' viscous friction
        stable (see :func:`stable_substeps`). Too few for a plant raises.
    seeds : int or sequence of B ints
        Each member's seed (its disturbance and sensor-noise streams, as in ``simulate``).
        One int gives every member the same noise (a paired comparison across plants).
    log : "full", "decimated" or "metrics"
        Every sample, every ``log_every``-th sample, or no logs (metrics only).
    log_every : int
        Decimation of ``log="decimated"``.
    log_signals : bool
        Log the controller's signals (θ, S, V, ...) with the torques.
    chunk_size : int
        Members per compiled call; the noise of one chunk is drawn at a time. Results do not
        depend on it.
    max_log_bytes : float, optional
        Refuse, before any work, a run whose arrays (reference, logs, the noise of one chunk)
        would exceed this many bytes (default :data:`MAX_RUN_BYTES`, 4 GiB); the RK4 steps
        are bounded by :data:`MAX_RUN_STEPS`.

    Returns
    -------
    BatchResult
        Nothing raises for a member that fails: it is marked (time, joint, reason) and its
        logs end there.
    """
    one_of("log", log, LOG_MODES)
    every = {"full": 1, "decimated": as_int("log_every", log_every), "metrics": 0}[log]
    chunk = as_int("chunk_size", chunk_size)
    log_signals = as_flag("log_signals", log_signals)
    if max_log_bytes is not None:
        as_positive("max_log_bytes", max_log_bytes)
    prep = prepare(
        plants,
        controller,
        reference,
        duration=duration,
        sample_time=sample_time,
        substeps=substeps,
        disturbance=disturbance,
        sensor_noise=sensor_noise,
        seeds=seeds,
        q0=q0,
        dq0=dq0,
        position_bound=position_bound,
        velocity_bound=velocity_bound,
        limit_margin=limit_margin,
        log_every=every,
        log_signals=log_signals,
        chunk=chunk,
        max_bytes=max_log_bytes,
    )
    b = len(prep.plants)
    parts = [
        run_prepared(prep, range(i, min(b, i + chunk)), log_every=every, log_signals=log_signals)
        for i in range(0, b, chunk)
    ]
    return assemble(prep, parts, every, log_signals)


def assemble(
    prep: _Prepared, parts: list[dict[str, Any]], every: int, log_signals: bool
) -> BatchResult:
    """The BatchResult of chunks run by :func:`run_prepared`, in member order."""

    def cat(key: str) -> Array:
        return parts[0][key] if len(parts) == 1 else np.concatenate([p[key] for p in parts])

    ctrl0 = prep.controllers[0]
    status = cat("status")
    steps = status[:, 0].astype(np.int64)
    reasons = status[:, 1].astype(int)
    joints = status[:, 3].astype(np.int64)
    failure_reason = [
        "" if r == engine.OK else f"joint {j + 1}: {engine.REASONS[r]}"
        for r, j in zip(reasons, joints, strict=True)
    ]
    t_log = prep.t_grid[::every] if every > 0 else np.zeros(0)
    rows = t_log.shape[0]
    sig = cat("signals")
    signals = ctrl0.signal_layout.unpack(sig) if log_signals and sig.shape[1] > 0 else {}
    metrics = metrics_from_accumulators(
        cat("acc"),
        steps,
        status[:, 4].astype(np.int64),
        prep.t_grid,
        parts[0]["direction"],
        parts[0]["target"],
        prep.q0,
    )
    return BatchResult(
        t=t_log.copy(),
        q=cat("q"),
        dq=cat("dq"),
        q_ref=prep.q_ref[::every][:rows].copy() if every > 0 else np.zeros((0, prep.q0.size)),
        dq_ref=prep.dq_ref[::every][:rows].copy() if every > 0 else np.zeros((0, prep.q0.size)),
        ddq_ref=prep.ddq_ref[::every][:rows].copy() if every > 0 else np.zeros((0, prep.q0.size)),
        tau=cat("tau"),
        disturbance=cat("disturbance"),
        signals=signals,
        metrics=metrics,
        steps_completed=steps,
        failure_time=status[:, 2].copy(),
        failure_joint=joints,
        failure_reason=failure_reason,
        controller_state=ctrl0.unpack_state(cat("state")),
        q_final=cat("q_final"),
        dq_final=cat("dq_final"),
        sample_time=prep.ts,
        log_every=every,
        info={
            "controller": ctrl0.name,
            "controller_parameters": ctrl0.parameters(),
            "substeps": prep.m_sub,
            "seeds": prep.seeds,
            "position_bound": prep.qb,
            "velocity_bound": prep.vb,
            "limit_margin": None if prep.margin is None else list(prep.margin),
            **move_info(prep.move_end, float(prep.t_grid[-1])),
        },
    )
