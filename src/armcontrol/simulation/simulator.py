"""The sampled closed loop: a digital controller with zero-order hold on a continuous plant.

At each sample instant t_k = k T_s the controller reads the (optionally noisy) measured state
and the reference and returns τ_k; τ_k is held over [t_k, t_{k+1}) while the plant is
integrated by fixed-step RK4 with ``substeps`` steps of h = T_s / substeps. The disturbance
is piecewise constant on its own grid (a whole number of steps h), so the input is constant
within every RK4 step and the integrator keeps its fourth order (for a smooth plant:
the Coulomb friction term is discontinuous at q̇ = 0).

A run is a pure function of (plant, controller, reference, disturbance, seed): the loop
starts from the controller's :meth:`~armcontrol.controllers.Controller.initial_state` and
never touches the controller object's own state, and every random number comes from
``seed``. With the built-in :class:`~armcontrol.simulation.Plant` and a compiled controller
(the paper's four) the run is one call of the compiled loop of
:mod:`armcontrol.simulation.engine` (a batch of one, so :func:`simulate_batch` members equal
``simulate`` runs bit for bit); any other plant or controller runs the same sampled loop in
Python.
"""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import ArrayLike

from .._types import Array
from .._validation import as_flag, check_numbers, check_type
from ..controllers.base import Controller
from ..controllers.compiled import CompiledController
from ..disturbances import Disturbance, SensorNoise
from ..errors import InvalidParameterError, SimulationError
from ..references import Reference
from . import engine
from .batch import (
    LIMIT_MARGIN,
    Margin,
    RunSize,
    assemble,
    check_run,
    describe_fault,
    move_info,
    prepare,
    run_prepared,
)
from .plant import Plant, PlantLike, VaryingPlant
from .result import SimulationResult, run_info


def simulate(
    plant: PlantLike,
    controller: Controller,
    reference: Reference,
    *,
    duration: float,
    sample_time: float = 1e-3,
    substeps: int | None = None,
    disturbance: Disturbance | None = None,
    sensor_noise: SensorNoise | None = None,
    seed: int = 0,
    q0: ArrayLike | None = None,
    dq0: ArrayLike | None = None,
    position_bound: float = 100.0,
    velocity_bound: float = 1000.0,
    limit_margin: Margin = LIMIT_MARGIN,
    log_signals: bool = True,
    progress: bool = False,
) -> SimulationResult:
    """Run the closed loop and return its log.

    Parameters
    ----------
    plant : Plant, VaryingPlant or PlantLike
        True dynamics and friction (the built-in RK4 plant, one whose parameters change during
        the run, or e.g. a MuJoCo plant).
    controller : Controller
        The law; the run starts from its ``initial_state(sample_time)`` and the caller's object
        is left untouched.
    reference : Reference
        q_d, q̇_d, q̈_d; sampled at the control instants.
    duration : float, s
        A whole number N of samples (never rounded). The arrays of the run must fit in
        :data:`~armcontrol.simulation.batch.MAX_RUN_BYTES` and its RK4 steps in
        :data:`~armcontrol.simulation.batch.MAX_RUN_STEPS` (checked before any work). A
        horizon that ends before the reference's move is run, and stated in the result's
        ``info`` (``move_end_time``, ``move_finished``).
    sample_time : float, s
        Control period T_s (default 1 ms).
    substeps : int, optional
        Integration steps per control period (RK4 for :class:`Plant`). Default: the fewest
        that keep RK4 stable on the plant's viscous friction
        (:func:`~armcontrol.simulation.batch.stable_substeps`; 1 for a plant without it and for
        other plants); too few for the plant raises before the run.
    disturbance : BandLimitedNoise or ConstantDisturbance, optional
        External torque added to τ at the plant input; a band-limited noise's correlation
        time must be a whole number of integration steps h = T_s / substeps.
    sensor_noise : SensorNoise, optional
        Noise on the q and q̇ that the controller reads (the log keeps the true state).
    seed : int
        Seeds every random number of the run (disturbance and sensor noise use independent
        streams spawned from it).
    q0, dq0 : (n,) arrays, optional
        Initial state; default ``reference.start`` and q̇_d(0).
    position_bound, velocity_bound : float
        The run stops with :class:`SimulationError` when a joint's ``|q|`` (rad) or ``|q̇|`` (rad/s)
        exceeds these, or the state becomes NaN/Inf.
    limit_margin : float, (float, float) or None
        The run also stops, at the first sample, where a joint leaves the plant model's
        stated limits (:attr:`~armcontrol.models.Manipulator.joint_limits`,
        :attr:`~armcontrol.models.Manipulator.velocity_limits`, a URDF's ``<limit>``) widened
        by the (position, velocity) margins (m_q, m_v): its range to (1 + m_q) times its width
        about its middle, its speed to (1 + m_v) times the limit; one number sets both.
        Default :data:`~armcontrol.simulation.batch.LIMIT_MARGIN` = (0.25, 1.0). None checks
        only the bounds above (e.g. for free motion through the range); a plant without a
        ``model`` is checked only against them.
    log_signals : bool
        Ask the controller to log its internal signals (θ, S, V, ...).
    progress : bool
        Show a progress bar (Python loop only: the compiled loop needs none).

    Returns
    -------
    SimulationResult
    """
    check_type("plant", plant, PlantLike, "a Plant (or provide n_joints and make_integrator())")
    check_type("controller", controller, Controller, "a Controller")
    check_type("reference", reference, Reference, "a Reference")
    log_signals = as_flag("log_signals", log_signals)
    progress = as_flag("progress", progress)
    if isinstance(plant, (Plant, VaryingPlant)) and isinstance(controller, CompiledController):
        return _simulate_compiled(
            plant,
            controller,
            reference,
            duration=duration,
            sample_time=sample_time,
            substeps=substeps,
            disturbance=disturbance,
            sensor_noise=sensor_noise,
            seed=seed,
            q0=q0,
            dq0=dq0,
            position_bound=position_bound,
            velocity_bound=velocity_bound,
            limit_margin=limit_margin,
            log_signals=log_signals,
        )
    n = plant.n_joints
    run = check_run(
        n,
        reference,
        controller_joints=controller.n_joints,
        duration=duration,
        sample_time=sample_time,
        substeps=substeps,
        plants=[plant],
        disturbances=[disturbance],
        sensor_noise=sensor_noise,
        seeds=[seed],
        q0=q0,
        dq0=dq0,
        position_bound=position_bound,
        velocity_bound=velocity_bound,
        limit_margin=limit_margin,
        # the logs are copied into the result; the signals are not known before the first
        # call, so n floats per sample stand for them
        size=RunSize(
            n_signals=n if log_signals else 0,
            copies=2,
            step_seconds=type(controller).estimated_step_seconds(controller.parameters()),
        ),
    )
    ts, n_steps, m, t_grid = run.ts, run.n_steps, run.substeps, run.t_grid
    q_ref, dq_ref, ddq_ref = run.q_ref, run.dq_ref, run.ddq_ref
    q, dq = run.q0, run.dq0
    qb, vb = run.position_bound, run.velocity_bound
    limits = np.ascontiguousarray(run.bounds[0])
    # the compiled loop's own test of the state (non-finite, bounds, limits): one call per
    # sample, cheaper from Python than two NumPy reductions
    fault = engine._state_fault
    noise_rng, sensor_rng = (
        np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2)
    )
    h = ts / m
    if disturbance is not None:
        hold_steps = disturbance.hold_steps(h)
        held = disturbance.samples(n_steps * ts, noise_rng)
    else:
        hold_steps = n_steps * m + 1
        held = np.zeros((1, n))
    if sensor_noise is not None:
        q_std, dq_std = sensor_noise.arrays(n)
        meas_noise = sensor_rng.standard_normal((n_steps, 2, n)) * np.stack([q_std, dq_std])
    else:
        meas_noise = None
    state = controller.initial_state(ts)
    q_log = np.empty((n_steps + 1, n))
    dq_log = np.empty((n_steps + 1, n))
    tau_log = np.empty((n_steps, n))
    dist_log = np.empty((n_steps, n))
    ctime = np.empty(n_steps)
    signals: dict[str, Array] = {}
    q_log[0], dq_log[0] = q, dq
    integrator = plant.make_integrator()
    rk4 = integrator.step
    # a plant whose parameters change takes each sample's instant (StepIntegrator)
    set_time = getattr(integrator, "set_time", None)
    step = controller.step
    perf = time.perf_counter
    bar = _progress(n_steps, progress)
    sub = 0  # integration step counter, for the disturbance grid

    def finish(steps: int, *, completed: bool) -> SimulationResult:
        """The result made of the first ``steps`` logged intervals."""
        return SimulationResult(
            t=t_grid[: steps + 1].copy(),
            q=q_log[: steps + 1].copy(),
            dq=dq_log[: steps + 1].copy(),
            q_ref=q_ref[: steps + 1].copy(),
            dq_ref=dq_ref[: steps + 1].copy(),
            ddq_ref=ddq_ref[: steps + 1].copy(),
            tau=tau_log[:steps].copy(),
            disturbance=dist_log[:steps].copy(),
            controller_time=ctime[:steps].copy(),
            signals={key: v[:steps].copy() for key, v in signals.items()},
            sample_time=ts,
            completed=completed,
            info={
                **run_info(controller, reference, plant, disturbance),
                "substeps": m,
                "seed": seed,
                "limit_margin": None if run.limit_margin is None else list(run.limit_margin),
                **move_info(reference.end_time, float(t_grid[-1])),
            },
            controller_state=controller.unpack_state(state),
        )

    filled = 0  # intervals whose torque and end state are both logged
    shape = (n,)
    try:
        for k in range(n_steps):
            t = t_grid[k]
            if meas_noise is None:
                # Copies: the integrator advances q, q̇ in place, and a controller may keep them.
                qm, dqm = q.copy(), dq.copy()
            else:
                qm, dqm = q + meas_noise[k, 0], dq + meas_noise[k, 1]
            c0 = perf()
            try:
                tau, state, sig = step(
                    state,
                    t,
                    qm,
                    dqm,
                    q_ref[k],
                    dq_ref[k],
                    ddq_ref[k],
                    sample_time=ts,
                    log=log_signals,
                )
            except Exception as exc:
                raise SimulationError(
                    f"simulation failed at t = {t:.6g} s: the controller raised "
                    f"{type(exc).__name__}: {exc}",
                    time=float(t),
                    joint=None,
                    result=None,
                ) from exc
            ctime[k] = perf() - c0
            if getattr(tau, "shape", None) != shape or tau.dtype.kind not in "iuf":
                tau = _check_torque(tau, n, float(t))
            if k == 0 and log_signals:
                signals = {key: np.empty((n_steps, *np.shape(val))) for key, val in sig.items()}
            tau_log[k] = tau
            for key, arr in signals.items():
                arr[k] = sig[key]
            d = held[sub // hold_steps]
            dist_log[k] = d
            if set_time is not None:
                set_time(t)
            for _ in range(m):
                rk4(q, dq, tau + held[sub // hold_steps], h)
                sub += 1
            q_log[k + 1] = q
            dq_log[k + 1] = dq
            filled = k + 1
            reason, joint = fault(q, dq, qb, vb, limits)
            if reason != engine.OK:
                words = describe_fault(reason, joint, q, dq, (qb, vb), limits, run.limit_margin)
                t1 = float(t_grid[k + 1])
                raise SimulationError(
                    f"simulation failed at t = {t1:.6g} s: {words}",
                    time=t1,
                    joint=joint,
                    result=None,
                )
            if bar is not None and k % 100 == 0:
                bar.update(min(100, n_steps - k))
    except SimulationError as exc:
        exc.result = finish(filled, completed=False)
        raise
    finally:
        if bar is not None:
            bar.close()
    return finish(n_steps, completed=True)


def _simulate_compiled(
    plant: Plant | VaryingPlant,
    controller: CompiledController,
    reference: Reference,
    *,
    duration: float,
    sample_time: float,
    substeps: int | None,
    disturbance: Disturbance | None,
    sensor_noise: SensorNoise | None,
    seed: int,
    q0: ArrayLike | None,
    dq0: ArrayLike | None,
    position_bound: float,
    velocity_bound: float,
    limit_margin: Margin,
    log_signals: bool,
) -> SimulationResult:
    """simulate() as a batch of one in the compiled loop."""
    prep = prepare(
        plant,
        controller,
        reference,
        duration=duration,
        sample_time=sample_time,
        substeps=substeps,
        disturbance=disturbance,
        sensor_noise=sensor_noise,
        seeds=seed,
        q0=q0,
        dq0=dq0,
        position_bound=position_bound,
        velocity_bound=velocity_bound,
        limit_margin=limit_margin,
        log_every=1,
        log_signals=log_signals,
        chunk=1,
    )
    part = run_prepared(prep, range(1), log_every=1, log_signals=log_signals)
    batch = assemble(prep, [part], 1, log_signals)
    steps = int(batch.steps_completed[0])
    per_call = law_seconds_per_call(controller, prep.ts, prep.q0, prep.dq0, reference)
    result = SimulationResult(
        t=batch.t[: steps + 1],
        q=batch.q[0, : steps + 1],
        dq=batch.dq[0, : steps + 1],
        q_ref=batch.q_ref[: steps + 1],
        dq_ref=batch.dq_ref[: steps + 1],
        ddq_ref=batch.ddq_ref[: steps + 1],
        tau=batch.tau[0, :steps],
        disturbance=batch.disturbance[0, :steps],
        controller_time=np.full(steps, per_call),
        signals={k: v[0, :steps] for k, v in batch.signals.items()},
        sample_time=prep.ts,
        completed=batch.failure_reason[0] == "",
        info={
            **batch.info,
            **run_info(controller, reference, plant, disturbance),
            "seeds": None,
            "seed": seed,
        },
        controller_state={k: v[0] for k, v in batch.controller_state.items()},
    )
    if not result.completed:
        t_fail = float(batch.failure_time[0])
        joint = int(batch.failure_joint[0])
        words = describe_fault(
            int(part["status"][0, 1]),
            joint,
            batch.q_final[0],
            batch.dq_final[0],
            (prep.qb, prep.vb),
            prep.bounds[0],
            prep.margin,
        )
        raise SimulationError(
            f"simulation failed at t = {t_fail:.6g} s: {words}",
            time=t_fail,
            joint=joint,
            result=result,
        )
    return result


def law_seconds_per_call(
    controller: CompiledController,
    sample_time: float,
    q: Array,
    dq: Array,
    reference: Reference,
    budget: float = 2e-3,
) -> float:
    """Measured cost of one call of the compiled law (s), at the run's first state.

    Per-call timing inside the compiled loop is not possible, so the compiled runs report
    this calibration as their ``controller_time``: the law is called on the same inputs for
    about ``budget`` seconds (at least 20 calls) and the mean is returned.
    """
    q_d, dq_d, ddq_d = (np.asarray(x, dtype=float) for x in reference.evaluate(0.0))
    kin, inert, gravity = controller.nominal_arrays()
    args = (
        controller.kind,
        sample_time,
        0.0,
        q,
        dq,
        q_d,
        dq_d,
        ddq_d,
        controller.parameter_vector(),
        controller.aux_data(),
        controller.initial_state(sample_time),
        kin,
        inert,
        gravity,
        controller.cwork_size,
    )
    t0 = time.perf_counter()
    engine.time_law(*args, 20)
    first = (time.perf_counter() - t0) / 20
    calls = max(20, min(100_000, int(budget / max(first, 1e-9))))
    t0 = time.perf_counter()
    engine.time_law(*args, calls)
    return (time.perf_counter() - t0) / calls


def _check_torque(tau: object, n: int, t: float) -> Array:
    if not isinstance(tau, np.ndarray) or tau.dtype.kind not in "iuf":  # a list, or not numbers
        check_numbers(f"the controller's torque at t = {t:.6g} s", tau)
    arr = np.asarray(tau, dtype=float)
    if arr.shape != (n,):
        raise InvalidParameterError(
            f"controller returned torque of shape {arr.shape} at t = {t:.6g} s, expected ({n},)"
        )
    return arr


def _progress(total: int, enabled: bool):  # type: ignore[no-untyped-def]
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="sample", leave=False)
