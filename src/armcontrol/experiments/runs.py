"""One run of an experiment in a worker process: a :class:`~.records.RunTask` (plain data)
becomes a plant, a controller, a reference and a noise, is simulated, and returns its metrics
and the facts its controller declares; a run over many noise seeds is one batch; a
:class:`~.records.TuneTask` is one controller's tuning (:func:`execute` is the workers' entry
point; it also draws figures)."""

from __future__ import annotations

import time
from collections.abc import Mapping
from functools import lru_cache
from typing import Any

import numpy as np

from ..controllers import CONTROLLERS
from ..controllers.compiled import CompiledController
from ..errors import InvalidParameterError, InvalidTypeError, SimulationError
from ..models import Manipulator, load_robot
from .definition import PlantSpec
from .records import BatchOutput, FigureTask, RunOutput, RunTask, TuneTask
from .tuning import Budget, TuningResult

__all__ = ["build_plant", "execute", "param_arrays"]


@lru_cache(maxsize=4)
def _robot(
    name: str, lock: tuple[tuple[str, float], ...] = (), tip_link: str | None = None
) -> Manipulator:
    return load_robot(name, lock_joints=dict(lock) or None, tip_link=tip_link)


def build_plant(
    robot: str,
    spec: PlantSpec,
    *,
    lock: tuple[tuple[str, float], ...] = (),
    tip_link: str | None = None,
) -> Any:
    """The true plant of a spec (see :func:`armcontrol.simulation.make_plant`) for the robot
    ``robot`` with the joints of ``lock`` locked and the chain ending at ``tip_link``."""
    from ..simulation import make_plant

    nominal = _robot(robot, lock, tip_link)
    return make_plant(
        nominal,
        mass_scale=spec.mass_scale,
        inertia_scale=spec.inertia_scale,
        payload_mass=spec.payload_mass,
        friction_scale=spec.friction_scale,
        name=f"{nominal.name} ({spec.name})",
        change=spec.change,
    )


def param_arrays(params: Mapping[str, Any]) -> dict[str, Any]:
    """A controller's parameters as a file gives them, for its constructor: lists of lists
    (rule ranges) as float arrays, nested tables (``estimator_options``) likewise, everything
    else as given.

    Parameters
    ----------
    params : mapping
        The parameters, as plain data.
    """
    out: dict[str, Any] = {}
    for k, v in params.items():
        if isinstance(v, dict):
            out[k] = param_arrays(v)
        elif isinstance(v, list) and v and isinstance(v[0], list):
            out[k] = np.array(v, dtype=float)
        else:
            out[k] = v
    return out


def _noise(std: tuple[float, ...] | None, correlation_time: float) -> Any:
    from ..disturbances import BandLimitedNoise

    return None if std is None else BandLimitedNoise(np.array(std), correlation_time)


def _seeds(task: RunTask) -> BatchOutput:
    """The run repeated over ``task.seeds`` as one batch (the same plant and gains)."""
    from ..simulation import simulate_batch

    t0 = time.perf_counter()
    nominal = _robot(task.robot, task.robot_lock, task.robot_tip_link)
    n = len(task.seeds)
    try:
        controller = CONTROLLERS[task.controller_type](nominal, **param_arrays(task.params))
        controller.check_sample_time(task.sample_time)
    except InvalidParameterError as exc:
        return BatchOutput(
            task.key,
            task.label,
            list(task.seeds),
            [False] * n,
            [f"rejected by the controller: {exc}"] * n,
            {},
            time.perf_counter() - t0,
        )
    if not isinstance(controller, CompiledController):
        raise InvalidTypeError(
            f"a run over many seeds needs a compiled controller, got {task.controller_type!r}"
        )
    batch = simulate_batch(
        build_plant(task.robot, task.plant, lock=task.robot_lock, tip_link=task.robot_tip_link),
        controller,
        task.reference.build(),
        duration=task.duration,
        sample_time=task.sample_time,
        substeps=task.substeps,
        disturbance=_noise(task.noise_std, task.correlation_time),
        seeds=list(task.seeds),
        log="metrics",
    )
    done = [bool(x) for x in batch.completed]
    return BatchOutput(
        task.key,
        task.label,
        list(task.seeds),
        done,
        [None if ok else r for ok, r in zip(done, batch.failure_reason, strict=True)],
        {k: [float(x) for x in v] for k, v in batch.metrics.totals.items()},
        time.perf_counter() - t0,
    )


def _tune(task: TuneTask) -> TuningResult:
    """One controller's tuning on its scenario (see :func:`.tuning.tune`)."""
    from .tuning import tune

    budget = (
        None
        if task.budget is None
        else Budget(task.budget.peak_torque, task.budget.torque_variation)
    )
    return tune(
        task.controller_type,
        _robot(task.robot, task.robot_lock, task.robot_tip_link),
        task.space,
        budget,
        build_plant(task.robot, task.plant, lock=task.robot_lock, tip_link=task.robot_tip_link),
        task.reference.build(),
        duration=task.duration,
        evaluations=task.evaluations,
        seed=task.seed,
        fixed=param_arrays(task.fixed),
        disturbance=_noise(task.noise_std, task.correlation_time),
        noise_seed=task.noise_seed,
        sample_time=task.sample_time,
        substeps=task.substeps,
        objective=task.objective,
        inertia=np.array(task.inertia),
        refine_evaluations=task.refine_evaluations,
        refine_width=task.refine_width,
        sampler=task.sampler,
        name=task.key,
        designs=task.designs,
    )


#: Repeated measurements of a compiled law's time per call in a run, each the mean over about
#: :data:`TIMING_BURST` s of calls: short bursts, so that few of them are interrupted by other
#: processes on a busy machine, and several, so that a table can show their median and spread.
TIMING_REPEATS = 7
TIMING_BURST = 0.5e-3


def _law_time_repeats(controller: CompiledController, task: RunTask, result: Any) -> list[float]:
    """The law's time per call (s), :data:`TIMING_REPEATS` measurements at the run's first
    state (see :func:`armcontrol.simulation.simulator.law_seconds_per_call`)."""
    from ..simulation.simulator import law_seconds_per_call

    reference = task.reference.build()
    q0, dq0 = np.array(result.q[0]), np.array(result.dq[0])
    return [
        law_seconds_per_call(controller, task.sample_time, q0, dq0, reference, budget=TIMING_BURST)
        for _ in range(TIMING_REPEATS)
    ]


def _run(task: RunTask) -> RunOutput:
    from ..metrics import compute_metrics
    from ..simulation import simulate

    t0 = time.perf_counter()
    nominal = _robot(task.robot, task.robot_lock, task.robot_tip_link)
    plant = build_plant(task.robot, task.plant, lock=task.robot_lock, tip_link=task.robot_tip_link)
    try:
        controller = CONTROLLERS[task.controller_type](nominal, **param_arrays(task.params))
        # reset() runs the controller's own checks against the sample time
        controller.reset(task.sample_time)
    except InvalidParameterError as exc:
        # a point of a search space that the controller rejects: a failed run, not a crash
        return RunOutput(
            task.key,
            task.label,
            False,
            f"rejected by the controller: {exc}",
            {},
            {},
            time.perf_counter() - t0,
        )
    disturbance = _noise(task.noise_std, task.correlation_time)
    info: dict[str, Any] = {}
    facts = controller.facts()
    if facts.n_rules is not None:
        info["n_rules"] = facts.n_rules
    if facts.estimator is not None and task.keep != "none":
        approx = facts.estimator.approximation_error(n_samples=500)
        info["estimator_error"] = {k: v for k, v in approx.items() if k != "seconds_per_call"}
    log = task.keep != "none"
    try:
        result = simulate(
            plant,
            controller,
            task.reference.build(),
            duration=task.duration,
            sample_time=task.sample_time,
            substeps=task.substeps,
            disturbance=disturbance,
            seed=task.seed,
            log_signals=log,
        )
        completed, message = True, None
    except SimulationError as exc:
        result, completed, message = exc.result, False, str(exc)
    metrics = compute_metrics(result).as_dict() if result is not None and len(result.t) > 2 else {}
    if metrics and isinstance(controller, CompiledController):
        metrics["controller_time"]["repeats"] = _law_time_repeats(controller, task, result)
    theta = result.controller_state.get("theta") if result is not None else None
    if theta is not None:
        info["theta_final_max_abs"] = float(np.max(np.abs(theta)))
    trace = None
    if task.keep == "theta" and result is not None and "theta" in result.signals:
        th = np.abs(result.signals["theta"]).reshape(len(result.t_control), -1).max(axis=1)
        every = max(1, int(round(task.trace_step / task.sample_time)))
        info["theta_max_abs"] = float(np.max(th))
        trace = {"t": result.t_control[::every].tolist(), "theta_max_abs": th[::every].tolist()}
        tail = result.t >= 0.8 * result.t[-1]
        info["rms_error_last_fifth"] = float(np.sqrt(np.mean(result.error[tail] ** 2)))
    if result is not None and "sliding_surface" in result.signals:
        S = result.signals["sliding_surface"]
        info["integral_S2"] = (np.sum(S**2, axis=0) * task.sample_time).tolist()
    keep_result = result if task.keep == "full" else None
    return RunOutput(
        task.key,
        task.label,
        completed,
        message,
        metrics,
        info,
        time.perf_counter() - t0,
        keep_result,
        trace,
    )


def execute(
    task: RunTask | TuneTask | FigureTask,
) -> RunOutput | BatchOutput | TuningResult | str:
    """Worker entry point: run a simulation (one seed, or a batch over ``task.seeds``), tune a
    controller, or draw and save a figure (returns its path)."""
    if isinstance(task, FigureTask):
        from .figures import render_figure

        render_figure(task)
        return task.path
    if isinstance(task, TuneTask):
        return _tune(task)
    if task.seeds:
        return _seeds(task)
    return _run(task)
