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
from .._validation import as_int, as_positive, as_vector
from ..controllers.compiled import CompiledController, batch_parameters
from ..disturbances import BandLimitedNoise, ConstantDisturbance, Disturbance, SensorNoise
from ..errors import InvalidParameterError
from ..models.kernels import ChainDynamics
from ..references import Reference
from . import engine
from .plant import Plant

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
    plants: list[Plant]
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


def stable_substeps(plant: Plant, sample_time: float, q_samples: Array) -> int:
    """The fewest RK4 sub-steps per sample of ``sample_time`` (s) that keep the ``plant``'s
    viscous friction stable at the configurations ``q_samples`` (K, n).

    Viscous friction B q̇ makes the velocity decay with rates λ = eig(M(q)⁻¹ B); RK4 is
    stable for h λ below about 2.785 on the real axis. This asks h λ_max ≤ 2.5 over the given
    configurations (for a stiff wrist, e.g. the 6-joint PUMA with its published friction:
    h B/M ≈ 4.5 at h = 1 ms, so 2 sub-steps).
    """
    if plant.friction is None or not np.any(plant.friction.viscous > 0):
        return 1
    visc = np.diag(plant.friction.viscous)
    lam = 0.0
    for q in q_samples:
        m = plant.model.mass_matrix(q)
        lam = max(lam, float(np.max(np.real(np.linalg.eigvals(np.linalg.solve(m, visc))))))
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

    @property
    def h(self) -> float:
        """Integration step T_s / substeps, s."""
        return self.ts / self.substeps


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
) -> RunGrid:
    """Check the settings of a run of ``n`` joints (both loops use this), before any work.

    ``n`` is the plants' joint count; the controller's (``controller_joints``) and the
    reference's must match it.

    ``substeps=None`` takes the fewest that every built-in :class:`Plant` among ``plants``
    needs (:func:`stable_substeps`; 1 for other plants); fewer than that raise.
    """
    if controller_joints != n or reference.n_joints != n:
        raise InvalidParameterError(
            f"joint counts differ: plant {n}, controller {controller_joints}, "
            f"reference {reference.n_joints}"
        )
    ts = as_positive("sample_time", sample_time)
    as_positive("duration", duration)
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s < 0:
            raise InvalidParameterError(f"seed must be an integer >= 0, got {s!r}")
    n_steps = int(round(duration / ts))
    if n_steps < 1 or abs(n_steps * ts - duration) > 1e-9 * max(1.0, duration):
        raise InvalidParameterError(
            f"duration must be a whole number (>= 1) of sample_time = {ts:g} s, got {duration:g} s"
        )
    qb = as_positive("position_bound", position_bound)
    vb = as_positive("velocity_bound", velocity_bound)
    for d in disturbances:
        if d is not None and not isinstance(d, (BandLimitedNoise, ConstantDisturbance)):
            raise InvalidParameterError(
                f"disturbance must be a BandLimitedNoise or ConstantDisturbance, "
                f"got {type(d).__name__}"
            )
        if d is not None and d.n_joints != n:
            raise InvalidParameterError(f"disturbance has {d.n_joints} joints, plant has {n}")
    if sensor_noise is not None and not isinstance(sensor_noise, SensorNoise):
        raise InvalidParameterError(
            f"sensor_noise must be a SensorNoise, got {type(sensor_noise).__name__}"
        )
    t_grid: Array = np.arange(n_steps + 1, dtype=float) * ts
    q_ref, dq_ref, ddq_ref = reference.evaluate(t_grid)
    # Default start: where the reference starts (for a step at t = 0, before the step).
    start = as_vector("q0", reference.start if q0 is None else q0, n).copy()
    vel = as_vector("dq0", dq_ref[0] if dq0 is None else dq0, n).copy()
    # the sub-steps the stiffest plant needs, checked on configurations along the reference
    probe = q_ref[:: max(1, n_steps // 20)]
    need = max([stable_substeps(p, ts, probe) for p in plants if isinstance(p, Plant)] + [1])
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
    return RunGrid(ts, n_steps, m_sub, t_grid, q_ref, dq_ref, ddq_ref, start, vel, qb, vb)


def prepare(
    plants: Plant | Sequence[Plant],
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
) -> _Prepared:
    """Check every argument and build what the members share, before any work."""
    b = _members(plants=plants, controllers=controllers, seeds=seeds, disturbance=disturbance)
    plant_list = _broadcast(plants, b)
    ctrl_list = _broadcast(controllers, b)
    seed_list = _broadcast(seeds, b)
    dist_list = _broadcast(disturbance, b)
    for p in plant_list:
        if not isinstance(p, Plant):
            raise InvalidParameterError(
                f"plants must be Plant objects (the built-in plant), got {type(p).__name__}"
            )
    for c in ctrl_list:
        if not isinstance(c, CompiledController):
            raise InvalidParameterError(
                f"controller must be a compiled controller ({', '.join(_compiled_names())}), "
                f"got {type(c).__name__}; run other controllers with simulate()"
            )
    if not isinstance(reference, Reference):
        raise InvalidParameterError(
            f"reference must be a Reference, got {type(reference).__name__}"
        )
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
    )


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


def log_bytes(n_members: int, n_steps: int, n: int, n_signals: int, log_every: int) -> int:
    """Bytes of the logs of a batch (states, torques, disturbances, signals)."""
    if log_every <= 0:
        return 0
    rows = n_steps // log_every + 1
    return n_members * rows * (4 * n + n_signals) * _F8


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
    dyn = ChainDynamics.from_models([prep.plants[i].model for i in members])
    kin, nom_inert, gravity = ctrl0.nominal_arrays()
    if not np.allclose(kin, dyn.kin, rtol=1e-12, atol=1e-12):
        raise InvalidParameterError(
            "the controller's nominal model and the plant must share one kinematic chain"
        )
    fric = np.zeros((3, b, n))
    for row, i in enumerate(members):
        f = prep.plants[i].friction
        if f is not None:
            fric[0, row] = f.viscous
            fric[1, row] = 0.5 * (f.coulomb_positive - f.coulomb_negative)
            fric[2, row] = 0.5 * (f.coulomb_positive + f.coulomb_negative)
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
        dist,
        prep.hold,
        meas,
        prep.qb,
        prep.vb,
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
    plants: Plant | Sequence[Plant],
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
    log: str = "full",
    log_every: int = 10,
    log_signals: bool = True,
    chunk_size: int = 256,
    max_log_bytes: int = 4 * 2**30,
) -> BatchResult:
    """Run B closed loops in one compiled call (in chunks of members) and return them all.

    Parameters
    ----------
    plants : Plant or sequence of B Plants
        True plants; they must share one kinematic chain (they may differ in masses,
        inertias, payload, rotor inertia and friction — e.g. ``nominal.perturbed(...)``).
    controller : compiled controller or sequence of B of them
        One configuration for all, or B gain sets of one controller type on one nominal
        model (same rule base, same state layout).
    reference : Reference
        Shared by all members.
    duration, sample_time, disturbance, sensor_noise, q0, dq0, position_bound, velocity_bound
        As in :func:`~armcontrol.simulation.simulate`; ``disturbance`` may be one per member.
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
    max_log_bytes : int
        Refuse, before any work, a run whose logs would exceed this (default 4 GiB).

    Returns
    -------
    BatchResult
        Nothing raises for a member that fails: it is marked (time, joint, reason) and its
        logs end there.
    """
    if log not in LOG_MODES:
        raise InvalidParameterError(f"log must be one of {list(LOG_MODES)}, got {log!r}")
    every = {"full": 1, "decimated": as_int("log_every", log_every), "metrics": 0}[log]
    chunk = as_int("chunk_size", chunk_size)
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
    )
    b, n = len(prep.plants), prep.q0.shape[0]
    ctrl0 = prep.controllers[0]
    n_sig = ctrl0.signal_layout.size if log_signals else 0
    need = log_bytes(b, prep.n_steps, n, n_sig, every)
    if need > max_log_bytes:
        raise InvalidParameterError(
            f"the logs of this batch would take {need / 2**30:.2f} GiB (> max_log_bytes = "
            f"{max_log_bytes / 2**30:.2f} GiB): use log='decimated' with a larger log_every, "
            f"log='metrics', log_signals=False or fewer members"
        )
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
        },
    )
