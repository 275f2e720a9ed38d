"""The paper's plan: its experiment definition becomes a graph of independent runs.

Every run is a pure function of (plant, controller, reference, disturbance, seed): the main
process resolves the definition into :class:`~..records.RunTask` objects — plain data: the
robot's name, the plant's numbers, the trajectory, the controller's type and parameters, the
noise std and the seed (or the list of noise seeds of a noisy scenario, run as one batch) —
and a worker process builds the models from them and simulates
(:func:`armcontrol.experiments.runs.execute`). Each controller's tuning is one
:class:`~..records.TuneTask` (:func:`armcontrol.experiments.tuning.tune`: every point of its
design as one batch). Runs that need the result of others (a controller's test runs need its
tuning; the figures need their runs) wait in the task graph of
:mod:`armcontrol.experiments.tasks`, which runs them on worker processes, longest critical
path first.
The same seed gives the same numbers whatever the number of workers or the order of
completion.
"""

from __future__ import annotations

import inspect
import time
from collections.abc import Callable, Iterable, Mapping
from contextlib import nullcontext
from dataclasses import replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from ..._io import finish_folder, prepare_folder
from ..._types import Array
from ...controllers import CONTROLLERS, suggest_gains
from ...errors import InvalidParameterError
from ...models import Manipulator
from ..definition import PlantSpec, ReferenceSpec, ScenarioSpec
from ..records import BatchOutput, Design, FigureTask, RunOutput, RunTask, TuneTask
from ..runs import execute
from ..tasks import Task, Workers, run_tasks, start_workers, worker_count
from ..tuning import (
    EquivalentPID,
    TuningResult,
    auto_ranges,
    basis_energy,
    equivalent_pid,
    inertia_coupling,
    match_sliding_gains,
    representative_inertia,
    stage_designs,
)
from .definition import ExperimentDefinition
from .reproduction import Reproduction

__all__ = ["make_design", "run_experiment"]

#: Rough cost of drawing one figure, s; only orders the queue.
_FIGURE_COST = 0.7


# ------------------------------------------------------------------------------------------
# the design: shared and matched gains
# ------------------------------------------------------------------------------------------


def make_design(defn: ExperimentDefinition, nominal: Manipulator) -> Design:
    """The nominal inertias along the trajectory, and the shared gains of the definition with
    λ, A matched to them if it has any (from the unscaled horizon).

    Parameters
    ----------
    defn : ExperimentDefinition
        The validated experiment (its main reference and horizon, and its [gains]).
    nominal : Manipulator
        The controllers' model (:func:`~.definition.validate_experiment` returns it).

    Returns
    -------
    Design

    Raises
    ------
    ExperimentFileError
        When the shared gains cannot be matched (kv² < 4 kp), naming the key ``gains``.
    """
    n = nominal.n_joints
    inertia = representative_inertia(nominal, defn.reference, defn.duration)
    kp = kv = lam = a = np.zeros(0)
    if defn.kp:
        kp = np.broadcast_to(np.array(defn.kp, dtype=float), (n,)).copy()
        kv = np.broadcast_to(np.array(defn.kv, dtype=float), (n,)).copy()
        try:
            lam, a = match_sliding_gains(kp, kv, inertia)
        except ValueError as exc:
            from ...errors import ExperimentFileError

            raise ExperimentFileError(f"{defn.source}: key 'gains': {exc}") from None
    coupling = inertia_coupling(nominal, defn.reference, defn.duration)
    return Design(inertia=inertia, kp=kp, kv=kv, lam=lam, a=a, coupling=coupling)


def _default(cls: type, name: str) -> Any:
    return inspect.signature(cls.__init__).parameters[name].default  # type: ignore[misc]


def _fidlc_key(defn: ExperimentDefinition) -> str | None:
    return next((k for k, c in defn.controllers.items() if c.type == "fidlc"), None)


# ------------------------------------------------------------------------------------------
# the plan: a graph of tasks
# ------------------------------------------------------------------------------------------


class _Planner:
    """Turns the definition into nodes; resolves each run's parameters from finished nodes."""

    def __init__(
        self,
        defn: ExperimentDefinition,
        design: Design,
        nominal: Manipulator,
        duration_scale: float,
        out: Path,
    ) -> None:
        self.defn = defn
        self.design = design
        self.nominal = nominal
        self.scale = duration_scale
        self.out = out
        self.nodes: dict[str, Task] = {}
        self._noise: dict[tuple[Any, ...], tuple[float, ...]] = {}

    # -- helpers ---------------------------------------------------------------------------
    def add(self, node: Task) -> None:
        if node.key in self.nodes:
            raise RuntimeError(f"duplicate task {node.key}")
        self.nodes[node.key] = node

    def noise_std(
        self, reference: ReferenceSpec, duration: float, level: float
    ) -> tuple[float, ...]:
        """Per-joint std: level × RMS of the nominal torque along ``reference`` (10 ms grid)."""
        from ...disturbances import BandLimitedNoise

        key = (reference, duration, level)
        if key not in self._noise:
            noise = BandLimitedNoise.relative_to_nominal(
                self.nominal,
                reference.build(),
                duration,
                level=level,
                correlation_time=self.defn.disturbance.correlation_time,
                sample_time=0.01,
            )
            self._noise[key] = tuple(float(x) for x in noise.std)
        return self._noise[key]

    def controller_deps(
        self, key: str, overrides: Mapping[str, Any] | None = None
    ) -> tuple[str, ...]:
        spec = self.defn.controllers[key]
        deps: list[str] = []
        if spec.tune:
            deps.append(f"tuned/{key}")
        if spec.equivalent_of is not None:
            deps.append(f"equivalent/{spec.equivalent_of}")
        base = (overrides or {}).get("base", spec.params.get("base"))
        fk = _fidlc_key(self.defn)
        if spec.type == "aidlc" and base == "fuzzy" and fk and self.defn.controllers[fk].tune:
            deps.append(f"tuned/{fk}")
        return tuple(deps)

    def controller_params(
        self,
        key: str,
        values: Mapping[str, Any],
        reference: ReferenceSpec,
        duration: float,
        overrides: Mapping[str, Any] | None = None,
        tuned: Mapping[str, Any] | None = None,
    ) -> dict[str, Any]:
        """The constructor parameters of controller ``key`` for a run on ``reference``."""
        spec = self.defn.controllers[key]
        d = self.design
        p: dict[str, Any] = dict(spec.params)
        if spec.shared == "pd":
            p.update(kp=d.kp.tolist(), kv=d.kv.tolist())
        elif spec.shared == "sliding":
            p.update(lam=d.lam.tolist(), a=d.a.tolist())
        if tuned is not None:
            p.update(tuned)
        elif spec.tune:
            p.update(values[f"tuned/{key}"].best_params)
        if spec.equivalent_of is not None:
            eq: EquivalentPID = values[f"equivalent/{spec.equivalent_of}"]
            p.update(kp=eq.kp.tolist(), kv=eq.kv.tolist(), ki=eq.ki.tolist())
        p.update(overrides or {})
        if spec.type == "aidlc" and p.get("base") == "fuzzy" and "estimator_options" not in p:
            p["estimator_options"] = self.fidlc_estimator_options(values)
        q_rng, dq_rng = auto_ranges(self.defn.fuzzy_ranges, reference, duration)
        for k, rng in (("q_range", q_rng), ("dq_range", dq_rng)):
            if p.get(k) == "auto":
                p[k] = rng
            est = p.get("estimator_options")
            if isinstance(est, dict) and est.get(k) == "auto":
                p["estimator_options"] = {**est, k: rng}
        return p

    def fidlc_estimator_options(self, values: Mapping[str, Any]) -> dict[str, Any]:
        """The FIDLC estimator's settings (fixed and tuned), for AIDLC with base = "fuzzy"."""
        from ...controllers import FuzzyNonlinearEstimator
        from ..schema import constructor_parameters

        fk = _fidlc_key(self.defn)
        if fk is None:
            return {}
        spec = self.defn.controllers[fk]
        allowed = set(constructor_parameters(FuzzyNonlinearEstimator))
        p = {k: v for k, v in spec.params.items() if k in allowed}
        if spec.tune:
            p.update({k: v for k, v in values[f"tuned/{fk}"].best_params.items() if k in allowed})
        return p

    def task(
        self,
        key: str,
        ctrl: str,
        values: Mapping[str, Any],
        scenario: ScenarioSpec,
        *,
        plant: PlantSpec | None = None,
        reference: ReferenceSpec | None = None,
        duration: float | None = None,
        level: float | None = None,
        keep: str = "none",
        overrides: Mapping[str, Any] | None = None,
        tuned: Mapping[str, Any] | None = None,
        seed: int | None = None,
        seeds: tuple[int, ...] = (),
    ) -> RunTask:
        defn = self.defn
        ref = reference or scenario.reference or defn.reference
        horizon = duration or scenario.duration or defn.duration
        lvl = defn.disturbance.level if level is None else level
        std = self.noise_std(ref, horizon, lvl) if scenario.disturbance else None
        spec = defn.controllers[ctrl]
        return RunTask(
            key=key,
            controller_type=spec.type,
            label=spec.label,
            params=self.controller_params(ctrl, values, ref, horizon, overrides, tuned),
            robot=defn.robot,
            plant=plant or defn.plants[scenario.plant],
            reference=ref,
            # A whole number of samples (at least one), whatever the scale.
            duration=max(1, round(horizon * self.scale / defn.sample_time)) * defn.sample_time,
            sample_time=defn.sample_time,
            substeps=defn.substeps,
            noise_std=std,
            correlation_time=defn.disturbance.correlation_time,
            seed=(
                seed
                if seed is not None
                else scenario.seed
                if scenario.seed is not None
                else defn.seed
            ),
            keep=keep,
            trace_step=defn.drift.trace_step if defn.drift else 0.05,
            robot_lock=defn.robot_lock,
            robot_tip_link=defn.robot_tip_link,
            seeds=seeds,
        )

    def cost(self, ctrl: str, duration: float, overrides: Mapping[str, Any] | None = None) -> float:
        spec = self.defn.controllers[ctrl]
        c = CONTROLLERS[spec.type].estimated_step_seconds({**spec.params, **(overrides or {})})
        return duration * self.scale / self.defn.sample_time * c

    def figure(
        self,
        key: str,
        kind: str,
        title: str,
        runs: Mapping[str, str],
        data: Callable[[Mapping[str, Any]], Mapping[str, Any]] | None = None,
        deps: Iterable[str] = (),
    ) -> None:
        path = str(self.out / f"{key}.png")
        dpi = self.defn.report.dpi

        def build(values: Mapping[str, Any]) -> FigureTask:
            return FigureTask(
                key=key,
                path=path,
                kind=kind,
                title=title,
                dpi=dpi,
                runs={label: values[k].result for label, k in runs.items()},
                data={} if data is None else data(values),
            )

        self.add(Task(f"figure/{key}", tuple(runs.values()) + tuple(deps), build, _FIGURE_COST))

    # -- the plan ----------------------------------------------------------------------------
    def add_run(
        self,
        key: str,
        ctrl: str,
        scenario: ScenarioSpec,
        *,
        duration: float | None = None,
        overrides: Mapping[str, Any] | None = None,
        tuned: Mapping[str, Any] | None = None,
        **task_options: Any,
    ) -> None:
        """Add the run ``key`` of controller ``ctrl`` on ``scenario`` (after its dependencies)."""
        horizon = duration or scenario.duration or self.defn.duration

        def build(values: Mapping[str, Any]) -> RunTask:
            return self.task(
                key,
                ctrl,
                values,
                scenario,
                duration=duration,
                overrides=overrides,
                tuned=tuned,
                **task_options,
            )

        deps = self.controller_deps(ctrl, overrides)
        cost = self.cost(ctrl, horizon, overrides) * max(1, len(task_options.get("seeds", ())))
        self.add(Task(key, deps, build, cost))

    def add_tuning(self, key: str) -> None:
        """Add the tuning of controller ``key``: one task, every point of its design."""
        defn = self.defn
        tun = defn.tuning
        scen = tun.scenario
        spec = defn.controllers[key]
        horizon = scen.duration or defn.duration

        def build(values: Mapping[str, Any]) -> TuneTask:
            run = self.task(f"tuned/{key}", key, values, scen, tuned={})
            return TuneTask(
                key=key,
                controller_type=spec.type,
                label=spec.label,
                fixed=run.params,
                space=spec.tune,
                inertia=tuple(float(x) for x in self.design.inertia),
                budget=tun.effort,
                robot=run.robot,
                plant=run.plant,
                reference=run.reference,
                duration=run.duration,
                sample_time=run.sample_time,
                substeps=run.substeps,
                noise_std=run.noise_std,
                correlation_time=run.correlation_time,
                noise_seed=run.seed,
                evaluations=tun.evaluations,
                refine_evaluations=tun.refine_evaluations,
                refine_width=tun.refine_width,
                seed=tun.seed,
                sampler=tun.sampler,
                objective=tun.objective,
                designs=stage_designs(
                    len(spec.tune), tun.evaluations, tun.refine_evaluations, tun.seed, tun.sampler
                ),
                robot_lock=run.robot_lock,
                robot_tip_link=run.robot_tip_link,
            )

        deps = tuple(d for d in self.controller_deps(key) if d != f"tuned/{key}")
        count = tun.evaluations + tun.refine_evaluations
        self.add(Task(f"tuned/{key}", deps, build, count * self.cost(key, horizon) / 2))

    def plan(self) -> None:
        """Add every node: tuning, test scenarios, base study, sweeps, drift, figures."""
        defn = self.defn
        # 1. tuning: one procedure, one number of evaluations and one effort budget for every
        #    controller with a search space
        for key, spec in defn.controllers.items():
            if spec.tune:
                self.add_tuning(key)

        # the adaptive law's equivalent PID
        for key, spec in defn.controllers.items():
            if spec.type == "aidlc":
                self.add(
                    Task(
                        f"equivalent/{key}",
                        self.controller_deps(key),
                        partial(self.equivalent, key),
                        local=True,
                    )
                )

        # an untuned controller (the adaptive law's PID equivalent) on the tuning scenario:
        # whether it stays within the budget the tuned ones had to meet
        for key, spec in defn.controllers.items():
            if not spec.tune:
                self.add_run(f"check/{key}", key, defn.tuning.scenario)

        # 2. the test scenarios: one run each (the figures' logs), and a noisy scenario over
        #    its noise seeds as one batch per controller (the claims' spread)
        fp = defn.report.figures_plant
        for s in defn.scenarios:
            for key in defn.controllers:
                self.add_run(
                    f"main/{s.name}/{key}", key, s, keep="full" if s.plant == fp else "none"
                )
                if s.disturbance:
                    self.add_run(f"seeds/{s.name}/{key}", key, s, seeds=self.noise_seeds(s))

        # 3. AIDLC's N̂_base
        if defn.base_study is not None:
            bs = defn.base_study
            default = defn.controllers[bs.controller].params.get(
                "base", _default(CONTROLLERS["aidlc"], "base")
            )
            for sname in bs.scenarios:
                for base in bs.bases:
                    if base != default:  # the default's run is the main run
                        self.add_run(
                            f"base/{sname}/{base}",
                            bs.controller,
                            defn.scenario(sname),
                            overrides={"base": base},
                        )

        # 4. sensitivity sweeps
        if defn.sensitivity is not None:
            sens = defn.sensitivity
            for sw in sens.sweeps:
                for i, value in enumerate(sw.values):
                    plant = defn.plants[sw.plant]
                    ref = defn.reference
                    level = None
                    if sw.parameter == "mass_inertia_scale":
                        plant = replace(plant, mass_scale=value, inertia_scale=value)
                    elif sw.parameter == "amplitude":
                        ref = ref.scaled(value)
                    elif sw.parameter == "disturbance_level":
                        level = value
                    else:
                        plant = replace(plant, **{sw.parameter: value})  # type: ignore[arg-type]
                    plant = replace(plant, name=f"{sw.plant}, {sw.parameter}={value:g}")
                    scen = ScenarioSpec(
                        name=f"{sw.name}={value:g}", plant=sw.plant, disturbance=sw.disturbance
                    )
                    for key in sens.controllers:
                        self.add_run(
                            f"sweep/{sw.name}/{i}/{key}",
                            key,
                            scen,
                            duration=sens.duration,
                            plant=plant,
                            reference=ref,
                            level=level,
                        )

        # 5. parameter drift under persistent noise
        if defn.drift is not None:
            dr = defn.drift
            scen = ScenarioSpec(name="drift", plant=dr.plant, disturbance=dr.disturbance)
            for vname, over in dr.variants.items():
                self.add_run(
                    f"drift/{vname}",
                    dr.controller,
                    scen,
                    duration=dr.duration,
                    overrides=over,
                    keep="theta",
                )

        self.plan_figures()

    def noise_seeds(self, scenario: ScenarioSpec) -> tuple[int, ...]:
        """The noise seeds of a noisy test scenario: its seed and the ones after it."""
        first = scenario.seed if scenario.seed is not None else self.defn.seed
        return tuple(first + i for i in range(self.defn.claims.noise_seeds))

    def equivalent(self, key: str, values: Mapping[str, Any]) -> EquivalentPID:
        """Equivalent PID of AIDLC ``key`` at its (tuned) γ, with the matched λ and A."""
        cls = CONTROLLERS["aidlc"]
        p = self.controller_params(key, values, self.defn.reference, self.defn.duration)
        n = self.nominal.n_joints
        n_sets = int(p.get("n_sets", _default(cls, "n_sets")))
        overlap = float(p.get("overlap", _default(cls, "overlap")))
        s_range = np.broadcast_to(
            np.asarray(p.get("s_range", _default(cls, "s_range")), dtype=float), (n,)
        )
        # a gain left out takes the constructor's default, the suggestion at the neutral pose
        fill = suggest_gains("aidlc", self.nominal, n_sets=n_sets, overlap=overlap, s_range=s_range)

        def gain(name: str) -> Array:
            value = p.get(name, fill.get(name, _default(cls, name)))
            return np.broadcast_to(np.asarray(value, dtype=float), (n,))

        gamma, lam, a = gain("adaptation_rate"), gain("lam"), gain("a")
        c, d = basis_energy(n_sets, overlap, s_range)
        return equivalent_pid(lam, a, gamma, self.design.inertia, c, d)

    # -- the figures' words -----------------------------------------------------------------
    def plant_text(self, name: str) -> str:
        """The plant ``name`` and how it differs from the model, e.g. "uncertain plant (masses
        and inertias ×1.2, 1 kg payload, friction ×0.5)"."""
        p = self.defn.plants[name]
        parts = []
        if p.mass_scale == p.inertia_scale != 1:
            parts.append(f"masses and inertias ×{p.mass_scale:g}")
        else:
            if p.mass_scale != 1:
                parts.append(f"masses ×{p.mass_scale:g}")
            if p.inertia_scale != 1:
                parts.append(f"inertias ×{p.inertia_scale:g}")
        if p.payload_mass:
            parts.append(f"{p.payload_mass:g} kg payload")
        if p.friction_scale:
            parts.append(f"friction ×{p.friction_scale:g}")
        return f"{name} plant ({', '.join(parts) or 'the exact model'})"

    def scenario_text(
        self, s: ScenarioSpec, *, plant: bool = True, trajectory: bool = False
    ) -> str:
        """Plant (with how it differs from the model if ``plant``), noise and, if
        ``trajectory``, the trajectory of a scenario in words, for a figure's title."""
        defn = self.defn
        seed = s.seed if s.seed is not None else defn.seed
        level = f"{defn.disturbance.level * 100:g} %"
        noise = f"{level} torque noise (seed {seed})" if s.disturbance else "no noise"
        text = f"{self.plant_text(s.plant) if plant else s.plant + ' plant'}, {noise}"
        if trajectory:
            text += f", {_reference_text(s.reference or defn.reference)}"
        return text

    def plant_is_model(self, name: str) -> bool:
        p = self.defn.plants[name]
        return (p.mass_scale, p.inertia_scale, p.payload_mass, p.friction_scale) == (1, 1, 0, 0)

    def plan_figures(self) -> None:
        defn = self.defn
        fp = defn.report.figures_plant
        clean = next(s for s in defn.scenarios if s.plant == fp and not s.disturbance)
        noisy = next(s for s in defn.scenarios if s.plant == fp and s.disturbance)
        label = {k: c.label for k, c in defn.controllers.items()}
        # one look per controller in every figure: the figures' controllers first (the most
        # distinct styles), then the others in the file's order
        order = list(dict.fromkeys([*defn.report.figure_controllers, *defn.controllers]))
        styles = {label[k]: i for i, k in enumerate(order)}
        robot = defn.robot

        def runs(s: ScenarioSpec, keys: Iterable[str]) -> dict[str, str]:
            return {label[k]: f"main/{s.name}/{k}" for k in keys}

        def who(keys: Iterable[str]) -> str:
            return f"{', '.join(label[k] for k in keys)} on {robot}"

        style_data = _constant({"styles": styles})

        figs = defn.report.figure_controllers
        for key, kind, what, s in (
            ("fig6_tracking", "tracking", "Fig. 6, tracking without disturbance", clean),
            ("fig7_tracking_disturbance", "tracking", "Fig. 7, tracking with disturbance", noisy),
            ("fig8_error_disturbance", "error", "Fig. 8, tracking error with disturbance", noisy),
            ("torque_disturbance", "torque", "Joint torque with disturbance", noisy),
        ):
            self.figure(
                key,
                kind,
                f"{what}: {who(figs)}\n{self.scenario_text(s)}",
                runs(s, figs),
                style_data,
            )
        pid_keys = [k for k, c in defn.controllers.items() if c.type == "idc" or c.type == "aidlc"]
        self.figure(
            "error_pid_comparison",
            "error",
            f"AIDLC against IDC, IDC-PID and its PID equivalent on {robot}\n"
            f"{self.scenario_text(noisy)}",
            runs(noisy, pid_keys),
            style_data,
        )
        tuned = [k for k, c in defn.controllers.items() if c.tune]
        if tuned:

            def tradeoff_data(values: Mapping[str, Any]) -> dict[str, Any]:
                out = []
                for k in tuned:
                    tr: TuningResult = values[f"tuned/{k}"]
                    front = tr.pareto()
                    out.append(
                        {
                            "label": label[k],
                            "peak_torque": [e.peak_torque for e in tr.evaluations],
                            "objective": [e.objective for e in tr.evaluations],
                            "feasible": [e.feasible for e in tr.evaluations],
                            "front": front,
                            "best": tr.best,
                        }
                    )
                eff = defn.tuning.effort
                return {
                    "controllers": out,
                    "peak_limit": None if eff is None else eff.peak_torque,
                    "objective": defn.tuning.objective.upper(),
                    "styles": styles,
                }

            self.figure(
                "tuning_tradeoff",
                "tradeoff",
                f"Tuning of {who(tuned)}: IAE against peak torque\n"
                "tuning scenario: "
                + self.scenario_text(defn.tuning.scenario, plant=False, trajectory=True),
                {},
                tradeoff_data,
                [f"tuned/{k}" for k in tuned],
            )
        for k, c in defn.controllers.items():
            if c.type == "aidlc":
                seed = noisy.seed if noisy.seed is not None else defn.seed
                plant_is_model = self.plant_is_model(fp)
                self.figure(
                    f"{k}_theta_lyapunov",
                    "signals",
                    f"{c.label} on {robot}: adapted θ(t) and Lyapunov function V(t)\n"
                    f"{self.plant_text(fp)}, with and without noise",
                    {
                        f"{c.label}, {defn.disturbance.level * 100:g} % noise (seed {seed})": (
                            f"main/{noisy.name}/{k}"
                        ),
                        f"{c.label}, no noise": f"main/{clean.name}/{k}",
                    },
                    _constant({"plant_is_model": plant_is_model}),
                )
        if defn.sensitivity is not None:
            sens = defn.sensitivity
            keys = [
                f"sweep/{sw.name}/{i}/{k}"
                for sw in sens.sweeps
                for i in range(len(sw.values))
                for k in sens.controllers
            ]

            def sweep_data(values: Mapping[str, Any]) -> dict[str, Any]:
                return {
                    "styles": styles,
                    "sweeps": [
                        {
                            "name": sw.name,
                            "parameter": sw.parameter,
                            "plant": sw.plant,
                            "disturbance": sw.disturbance,
                            "values": list(sw.values),
                            "iae": {
                                label[k]: [
                                    _total(values[f"sweep/{sw.name}/{i}/{k}"], "iae")
                                    for i in range(len(sw.values))
                                ]
                                for k in sens.controllers
                            },
                        }
                        for sw in sens.sweeps
                    ],
                }

            self.figure(
                "sensitivity",
                "sweeps",
                f"Sensitivity of total IAE: {who(sens.controllers)}\n"
                f"{sens.duration * self.scale:g} s runs of the {_reference_text(defn.reference)}",
                {},
                sweep_data,
                keys,
            )
        if defn.drift is not None:
            dr = defn.drift
            dkeys = [f"drift/{v}" for v in dr.variants]
            names = {
                v: f"{v.replace('_', ' ')} ("
                + (", ".join(f"{p} = {x:g}" for p, x in over.items()) or "no safeguard")
                + ")"
                for v, over in dr.variants.items()
            }

            def drift_data(values: Mapping[str, Any]) -> dict[str, Any]:
                return {
                    "traces": {k.split("/", 1)[1]: values[k].trace for k in dkeys},
                    "labels": names,
                }

            level = f"{defn.disturbance.level * 100:g} %"
            noise = f"{level} torque noise" if dr.disturbance else "no noise"
            self.figure(
                "drift_theta",
                "drift",
                f"Parameter drift of {label[dr.controller]} on {robot}: max |θ|(t) with each "
                f"safeguard\n{self.plant_text(dr.plant)}, {noise}, "
                f"{dr.duration * self.scale:g} s",
                {},
                drift_data,
                dkeys,
            )


def _reference_text(r: ReferenceSpec) -> str:
    """A trajectory in words, e.g. "ramp to (45°, 60°, −60°) in 2 s"."""

    def angles(x: Iterable[float]) -> str:
        return "(" + ", ".join(f"{v:g}°".replace("-", "−") for v in x) + ")"

    if r.type == "sinusoid":
        amp = [g - s for g, s in zip(r.goal_deg, r.start_deg, strict=True)]
        return f"sinusoid of amplitude {angles(amp)} at {r.frequency:g} Hz"
    start = f" from {angles(r.start_deg)}" if any(r.start_deg) else ""
    return f"{r.type}{start} to {angles(r.goal_deg)} in {r.move_time:g} s"


def _constant(data: Mapping[str, Any]) -> Callable[[Mapping[str, Any]], Mapping[str, Any]]:
    """A figure's data that does not depend on the finished tasks."""
    return lambda _: data


def _total(o: RunOutput, name: str) -> float:
    v = o.metrics.get("total", {}).get(name) if o.completed else None
    return float("nan") if v is None else float(v)


# ------------------------------------------------------------------------------------------
# executing the graph
# ------------------------------------------------------------------------------------------


# ------------------------------------------------------------------------------------------
# the whole reproduction
# ------------------------------------------------------------------------------------------


def run_experiment(
    definition: ExperimentDefinition,
    *,
    out: str | Path,
    jobs: int = 0,
    duration_scale: float = 1.0,
    progress: bool = True,
    pool: Workers | None = None,
    replace: bool = False,
) -> Reproduction:
    """Run a validated experiment and write its report, figures, tables into ``out``.

    Parameters
    ----------
    definition : ExperimentDefinition
        From :func:`~armcontrol.experiments.load_experiment`.
    out : path
        Output folder (created; checked before any run, see :func:`armcontrol._io.prepare_folder`:
        marked ``INCOMPLETE`` until ``manifest.json`` is written at the end).
    jobs : int
        Worker processes; 0 = every core, 1 = run in this process.
    duration_scale : float, > 0
        Multiplies every simulated horizon (test, tuning, sensitivity, drift) for a quick
        check; the trajectory, gains and noise std are those of the full horizons. The report
        flags a scaled run: its numbers are not the reproduction's.
    progress : bool
        A progress bar over the runs.
    pool : optional
        Workers already started with :func:`start_workers` (their start then overlaps with
        whatever the caller does first). They are released once the runs are done
        (:meth:`~armcontrol.experiments.tasks.WorkerPool.release`: they end while the report
        is written) and the caller's ``with`` block waits for them. Default: ``jobs``
        workers started and shut down here.
    replace : bool
        Replace an earlier result in ``out`` (else a folder that holds one is refused).

    Returns
    -------
    Reproduction
    """
    from .definition import validate_experiment
    from .report import estimated_size, write_report

    t0 = time.perf_counter()
    workers = worker_count(jobs)
    if not (
        isinstance(duration_scale, (int, float))
        and np.isfinite(duration_scale)
        and duration_scale > 0
    ):
        raise InvalidParameterError(f"duration_scale must be a number > 0, got {duration_scale!r}")
    # the workers start (and load the compiled code) while this process validates; they are
    # stopped at once if anything fails
    with start_workers(workers) if pool is None else nullcontext(pool) as workers_pool:
        nominal = validate_experiment(definition)
        out_path = Path(out)
        design = make_design(definition, nominal)
        planner = _Planner(definition, design, nominal, float(duration_scale), out_path)
        planner.plan()
        prepare_folder(
            out_path,
            command="reproduce",
            replace=replace,
            needed_bytes=estimated_size(
                sum(k.startswith("figure/") for k in planner.nodes), definition.report.dpi
            ),
        )
        done = run_tasks(
            planner.nodes, execute, workers_pool, workers, progress=progress, label="reproduce"
        )
        # no work is left: the workers end while the report is written
        workers_pool.release()
        # in the plan's order, not the order the workers finished in: the files do not depend on
        # the scheduling
        values = {k: done[k] for k in planner.nodes if k in done}
        runs = {k: v for k, v in values.items() if isinstance(v, RunOutput)}
        seeds = {
            k.split("/", 1)[1]: v
            for k, v in values.items()
            if isinstance(v, BatchOutput) and k.startswith("seeds/")
        }
        params = {}
        for k in runs:
            if k.startswith("main/"):
                _, sname, ckey = k.split("/")
                if sname == definition.scenarios[0].name:
                    s = definition.scenario(sname)
                    params[ckey] = planner.controller_params(
                        ckey,
                        values,
                        s.reference or definition.reference,
                        s.duration or definition.duration,
                    )
        noise = {
            s.name: list(
                planner.noise_std(
                    s.reference or definition.reference,
                    s.duration or definition.duration,
                    definition.disturbance.level,
                )
            )
            for s in definition.scenarios
            if s.disturbance
        }
        repro = Reproduction(
            definition=definition,
            design=design,
            tuning={k.split("/", 1)[1]: v for k, v in values.items() if k.startswith("tuned/")},
            equivalents={
                k.split("/", 1)[1]: v for k, v in values.items() if k.startswith("equivalent/")
            },
            runs=runs,
            seeds=seeds,
            figures={
                k.split("/", 1)[1]: Path(v) for k, v in values.items() if k.startswith("figure/")
            },
            noise_std=noise,
            out=out_path,
            jobs=workers,
            duration_scale=float(duration_scale),
            runtime=0.0,
            params=params,
        )
        repro.runtime = time.perf_counter() - t0
        write_report(repro)
        finish_folder(out_path, command="reproduce")
        return repro
