"""Bounded before work, numbers are numbers, and a run stops where a joint leaves its limits.

Every input that drives the size or the time of a run is checked against a stated limit before
anything is allocated, with the estimate in the message; a wrong type is a TypeError and a wrong
value a ValueError, both ArmControlError; and both loops stop at the first sample where a joint
leaves its model's stated range or speed widened by ``limit_margin``.
"""

from __future__ import annotations

import ast
import builtins
import re
import time
import tracemalloc
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import armcontrol as ac
from armcontrol import cli, errors
from armcontrol.controllers import make_controller
from armcontrol.controllers.base import StaticController
from armcontrol.disturbances import (
    MAX_DISTURBANCE_LEVEL,
    BandLimitedNoise,
    ConstantDisturbance,
    SensorNoise,
)
from armcontrol.errors import (
    ArmControlError,
    ExperimentFileError,
    ExperimentFileTypeError,
    InvalidParameterError,
    InvalidTypeError,
    SimulationError,
)
from armcontrol.experiments import load_experiment, paper_experiment_path
from armcontrol.experiments.definition import MAX_TUNING_EVALUATIONS
from armcontrol.experiments.piltan2011.definition import MAX_DPI
from armcontrol.models import from_urdf, load_robot, puma560_3dof, two_link_arm
from armcontrol.references import Quintic, Ramp, Step, make_reference
from armcontrol.simulation import Plant, make_plant, simulate, simulate_batch
from armcontrol.simulation.batch import (
    LIMIT_MARGIN,
    MAX_RUN_BYTES,
    MAX_RUN_STEPS,
    RunSize,
    joint_bounds,
    run_bytes,
)
from armcontrol.simulation.plant import MAX_PAYLOAD_RATIO

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "armcontrol"


@pytest.fixture(scope="module")
def puma() -> ac.models.Manipulator:
    return puma560_3dof()


@pytest.fixture(scope="module")
def ramp() -> Ramp:
    return Ramp(np.zeros(3), np.deg2rad([45.0, 60.0, -60.0]), duration=2.0)


# --------------------------------------------------------------------------------------------
# the error types
# --------------------------------------------------------------------------------------------


def test_the_hierarchy_is_what_python_users_expect() -> None:
    assert issubclass(InvalidTypeError, ArmControlError) and issubclass(InvalidTypeError, TypeError)
    assert not issubclass(InvalidTypeError, ValueError)
    assert issubclass(InvalidParameterError, ValueError)
    assert not issubclass(InvalidParameterError, TypeError)
    # a file error is always an ExperimentFileError; of a wrong type, also a TypeError
    assert issubclass(ExperimentFileTypeError, ExperimentFileError)
    assert issubclass(ExperimentFileTypeError, TypeError)


def test_every_error_class_is_documented() -> None:
    doc = (ROOT / "docs" / "errors.md").read_text()
    classes = [
        name
        for name, obj in vars(errors).items()
        if isinstance(obj, type) and issubclass(obj, ArmControlError)
    ]
    assert len(classes) >= 8
    for name in classes:
        assert f"`{name}`" in doc, name
    for name in ("MAX_RUN_BYTES", "MAX_RUN_STEPS", "LIMIT_MARGIN", "MAX_DPI"):
        assert name in doc, name


M3 = puma560_3dof()
R3 = Ramp(np.zeros(3), [0.3, 0.3, -0.3], duration=0.5)

#: (what, call) pairs whose only fault is the type of one argument.
WRONG_TYPES: list[tuple[str, Callable[[], Any]]] = [
    ("kp", lambda: make_controller("idc", M3, kp=True)),
    ("kp", lambda: make_controller("idc", M3, kp="100")),
    ("kp", lambda: make_controller("idc", M3, kp=None)),
    ("kp", lambda: make_controller("idc", M3, kp=[100.0, True, 100.0])),
    ("kp", lambda: make_controller("idc", M3, kp=["1", "2", "3"])),
    ("kv", lambda: make_controller("fidlc", M3, kv=1j)),
    ("switching", lambda: make_controller("smc", M3, switching=1)),
    ("n_sets", lambda: make_controller("aidlc", M3, n_sets=7.0)),
    ("overlap", lambda: make_controller("aidlc", M3, overlap="0.5")),
    ("theta0", lambda: make_controller("aidlc", M3, theta0="0")),
    ("estimator_options", lambda: make_controller("aidlc", M3, base="fuzzy", estimator_options=3)),
    ("estimator", lambda: make_controller("fidlc", M3, estimator=3)),
    ("q_range", lambda: make_controller("fidlc", M3, sets_per_input=2, q_range=[["a", "b"]] * 3)),
    ("nope", lambda: make_controller("idc", M3, nope=1.0)),
    ("controller", lambda: make_controller(None, M3)),  # type: ignore[arg-type]
    ("model", lambda: make_controller("idc", None)),  # type: ignore[arg-type]
    ("joint_limits", lambda: ac.models.Manipulator(M3.pinocchio_model, joint_limits=[["-1", "1"]] * 3)),
    ("robot", lambda: load_robot(None)),  # type: ignore[arg-type]
    ("robot", lambda: load_robot(3)),  # type: ignore[arg-type]
    ("model", lambda: Plant(None)),  # type: ignore[arg-type]
    ("nominal", lambda: make_plant(None)),  # type: ignore[arg-type]
    ("payload_mass", lambda: make_plant(M3, payload_mass="1")),  # type: ignore[arg-type]
    ("mass_scale", lambda: make_plant(M3, mass_scale=True)),
    ("engine", lambda: make_plant(M3, engine=1)),  # type: ignore[arg-type]
    ("kind", lambda: make_reference(1, [0.0] * 3, [1.0] * 3)),  # type: ignore[arg-type]
    ("move_time", lambda: make_reference("ramp", [0.0] * 3, [1.0] * 3, move_time=True)),
    ("goal", lambda: make_reference("ramp", [0.0] * 3, "up")),
    ("duration", lambda: Ramp([0.0], [1.0], duration="1")),  # type: ignore[arg-type]
    ("t", lambda: R3.evaluate("0.1")),
    ("std", lambda: BandLimitedNoise(std="a")),  # type: ignore[arg-type]
    ("q_std", lambda: SensorNoise(q_std=None)),  # type: ignore[arg-type]
    ("model", lambda: BandLimitedNoise.relative_to_nominal(None, R3, 1.0)),  # type: ignore[arg-type]
    ("level", lambda: BandLimitedNoise.relative_to_nominal(M3, R3, 1.0, level=True)),
    ("plant", lambda: simulate(None, make_controller("idc", M3), R3, duration=0.5)),  # type: ignore[arg-type]
    ("controller", lambda: simulate(Plant(M3), None, R3, duration=0.5)),  # type: ignore[arg-type]
    ("reference", lambda: simulate(Plant(M3), make_controller("idc", M3), None, duration=0.5)),  # type: ignore[arg-type]
    ("duration", lambda: simulate(Plant(M3), make_controller("idc", M3), R3, duration="5")),  # type: ignore[arg-type]
    ("seed", lambda: simulate(Plant(M3), make_controller("idc", M3), R3, duration=0.5, seed=1.5)),  # type: ignore[arg-type]
    ("log_signals", lambda: simulate(Plant(M3), make_controller("idc", M3), R3, duration=0.5, log_signals=1)),  # type: ignore[arg-type]
    ("limit_margin", lambda: simulate(Plant(M3), make_controller("idc", M3), R3, duration=0.5, limit_margin="1")),  # type: ignore[arg-type]
    ("q0", lambda: simulate(Plant(M3), make_controller("idc", M3), R3, duration=0.5, q0=[0, None, 0])),
    ("plants", lambda: simulate_batch([M3], make_controller("idc", M3), R3, duration=0.5)),  # type: ignore[list-item]
    ("log", lambda: simulate_batch(Plant(M3), make_controller("idc", M3), R3, duration=0.5, log=1)),  # type: ignore[arg-type]
    ("result", lambda: ac.metrics.compute_metrics(None)),  # type: ignore[arg-type]
]  # fmt: skip


@pytest.mark.parametrize(("what", "call"), WRONG_TYPES, ids=[f"{i}-{w}" for i, (w, _) in enumerate(WRONG_TYPES)])  # fmt: skip
def test_a_wrong_type_is_a_type_error_naming_the_argument(
    what: str, call: Callable[[], Any]
) -> None:
    # the message starts with the argument's name (an unknown keyword: is quoted in it)
    pattern = rf"'{what}'" if what == "nope" else rf"^{re.escape(what)}\b"
    with pytest.raises(InvalidTypeError, match=pattern) as info:
        call()
    assert isinstance(info.value, TypeError) and not isinstance(info.value, ValueError)


RAGGED = [[0.1, 0.2], [0.3]]

#: (what, call) pairs whose only fault is a ragged nesting of numbers.
RAGGED_ARRAYS: list[tuple[str, Callable[[], Any]]] = [
    ("kp", lambda: make_controller("idc", M3, kp=RAGGED)),
    ("theta0", lambda: make_controller("aidlc", M3, theta0=RAGGED)),
    ("theta_star", lambda: make_controller("aidlc", M3, base="model", theta_star=RAGGED)),
    ("q_range", lambda: make_controller("fidlc", M3, sets_per_input=2, q_range=RAGGED)),
    ("t", lambda: R3.evaluate(RAGGED)),
    ("x", lambda: ac.fuzzy.triangular(RAGGED, 0.0, 0.5, 1.0)),
    ("centers", lambda: ac.fuzzy.gaussian(0.0, RAGGED, 1.0)),
    ("x", lambda: ac.fuzzy.GridRuleBase([[-1.0, 1.0], [-1.0, 1.0]], [0.5, 0.5], np.zeros((2, 2)))(RAGGED)),
]  # fmt: skip


@pytest.mark.parametrize(("what", "call"), RAGGED_ARRAYS, ids=[f"{i}-{w}" for i, (w, _) in enumerate(RAGGED_ARRAYS)])  # fmt: skip
def test_a_ragged_array_is_a_value_error_naming_the_argument(
    what: str, call: Callable[[], Any]
) -> None:
    message = f"{what} must be a regular array of numbers, got {RAGGED!r}"
    with pytest.raises(InvalidParameterError, match=f"^{re.escape(message)}$"):
        call()


def test_the_object_api_refuses_a_string_time(puma: ac.models.Manipulator) -> None:
    for name in ("idc", "aidlc"):
        ctrl = make_controller(name, puma)
        ctrl.reset(1e-3)
        z = np.zeros(3)
        with pytest.raises(InvalidTypeError, match="t must be a number"):
            ctrl("0.0", z, z, z, z, z)  # type: ignore[arg-type]
        assert ctrl(0.0, z, z, z, z, z).shape == (3,)


def _raise_sites() -> list[tuple[str, int, str]]:
    """Every ``raise`` guarded only by isinstance tests, and every ``raise`` inside an
    ``except`` that catches TypeError, in the package: (file, line, exception class name)."""

    def guard(test: ast.expr) -> bool:
        if isinstance(test, ast.UnaryOp) and isinstance(test.op, ast.Not):
            return guard(test.operand)
        if isinstance(test, ast.BoolOp):
            return all(guard(v) for v in test.values)
        return isinstance(test, ast.Call) and getattr(test.func, "id", None) == "isinstance"

    def raised(stmt: ast.Raise) -> str:
        exc = stmt.exc
        if isinstance(exc, ast.Call):
            if any(k.arg == "wrong_type" for k in exc.keywords):
                return "ExperimentFileTypeError"  # Table.error(..., wrong_type=...)
            exc = exc.func
        return ast.unparse(exc) if exc is not None else ""

    sites = []
    for path in sorted(SRC.rglob("*.py")):
        rel = str(path.relative_to(SRC))
        for node in ast.walk(ast.parse(path.read_text())):
            body: list[ast.stmt] = []
            if isinstance(node, ast.If) and guard(node.test):
                body = node.body
            elif isinstance(node, ast.ExceptHandler) and node.type is not None:
                caught = node.type.elts if isinstance(node.type, ast.Tuple) else [node.type]
                if "TypeError" in [ast.unparse(c) for c in caught] and len(caught) == 1:
                    body = node.body
            for stmt in body:
                if isinstance(stmt, ast.Raise):
                    sites.append((rel, stmt.lineno, raised(stmt)))
    return sites


#: Modules whose ``isinstance`` guards raise something other than a TypeError on purpose.
NOT_YET = {
    "cli.py",  # not an API: it turns every error into one line and exit code 2
    # not an argument's type: which exception an OSError became (_io), and what a loaded
    # file holds (result: a .npy where an .npz of a result is expected)
    "_io.py",
    "simulation/result.py",
}


def test_every_raise_site_for_a_wrong_type_raises_a_type_error() -> None:
    sites = _raise_sites()
    assert len(sites) >= 15  # the scan finds the sites (it is not vacuous)
    bad = []
    for rel, line, name in sites:
        cls = getattr(errors, name, getattr(builtins, name, None))
        if name == "type_error":  # armcontrol.experiments.schema.type_error
            cls = ExperimentFileTypeError
        if not (isinstance(cls, type) and issubclass(cls, TypeError)) and rel not in NOT_YET:
            bad.append(f"{rel}:{line} raises {name}")
    assert not bad, bad


# --------------------------------------------------------------------------------------------
# bounded before work: the API
# --------------------------------------------------------------------------------------------


def _fast(call: Callable[[], Any], exc: type[BaseException], match: str) -> str:
    """Run ``call``, which must raise ``exc`` within 1 s and 50 MB of traced memory."""
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        with pytest.raises(exc, match=match) as info:
            call()
    finally:
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
    assert time.perf_counter() - t0 < 1.0
    assert peak < 50e6
    return str(info.value)


def test_a_horizon_of_a_billion_seconds_is_refused_with_a_time_estimate(
    puma: ac.models.Manipulator, ramp: Ramp
) -> None:
    for ctrl in (make_controller("aidlc", puma), _Constant(puma, [0.0, 0.0, 0.0])):
        msg = _fast(
            lambda c=ctrl: simulate(Plant(puma), c, ramp, duration=1e9),
            InvalidParameterError,
            "MAX_RUN_STEPS",
        )
        assert "1e+12 RK4 steps" in msg and "days" in msg


def test_a_log_too_large_for_memory_is_refused_with_its_size(
    puma: ac.models.Manipulator, ramp: Ramp
) -> None:
    """2e7 samples (fewer RK4 steps than MAX_RUN_STEPS) of AIDLC's logs: 7.6 GiB > 4 GiB."""
    ctrl = make_controller("aidlc", puma)
    steps = 20_000_000
    assert steps < MAX_RUN_STEPS
    msg = _fast(
        lambda: simulate(Plant(puma), ctrl, ramp, duration=steps * 1e-3),
        InvalidParameterError,
        "MAX_RUN_BYTES",
    )
    want = run_bytes(steps, 3, RunSize(n_signals=ctrl.signal_layout.size))
    assert want > MAX_RUN_BYTES
    assert f"{want / 2**30:.3g} GiB" in msg


def _peak(run: Callable[[], Any]) -> int:
    """The most memory NumPy (and Python) held while ``run`` ran, bytes, by tracemalloc."""
    tracemalloc.start()
    try:
        run()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_the_memory_estimate_is_what_a_run_allocates(puma: ac.models.Manipulator) -> None:
    """The estimate against tracemalloc's count of what a run allocates: a compiled AIDLC run
    with noise and sensor noise, a decimated batch and the Python loop (measured ratios 0.89,
    0.96 and 0.9)."""
    ref = Quintic(np.zeros(3), [0.3, 0.3, -0.3], duration=1.0)
    noise = BandLimitedNoise(std=np.ones(3), correlation_time=1e-3)
    sensor = SensorNoise(1e-4, 1e-3)
    ctrl = make_controller("aidlc", puma)
    simulate(Plant(puma), ctrl, ref, duration=0.01)  # warm up: nothing compiles below
    steps = 10_000
    peak = _peak(
        lambda: simulate(
            Plant(puma), ctrl, ref, duration=steps * 1e-3, disturbance=noise, sensor_noise=sensor
        )
    )
    size = RunSize(n_signals=ctrl.signal_layout.size)
    estimate = run_bytes(steps, 3, size, noise_rows=steps + 1, sensor_noise=True)
    assert 0.8 < estimate / peak < 1.25, (estimate, peak)
    steps = 5_000
    peak = _peak(
        lambda: simulate_batch(
            [Plant(puma)] * 4, ctrl, ref, duration=steps * 1e-3, disturbance=noise,
            seeds=[1, 2, 3, 4], log="decimated", log_every=4,
        )
    )  # fmt: skip
    size = replace(size, members=4, log_every=4, chunk=4)
    estimate = run_bytes(steps, 3, size, noise_rows=steps + 1)
    assert 0.8 < estimate / peak < 1.25, (estimate, peak)
    # the Python loop (warmed up: its first run imports and compiles)
    steps = 1000
    runs = [
        lambda k=k: simulate(
            Plant(puma), _Constant(puma, [0.0] * 3), ref, duration=k * 1e-3, disturbance=noise,
            sensor_noise=sensor, limit_margin=None,
        )
        for k in (10, steps)
    ]  # fmt: skip
    runs[0]()
    peak = _peak(runs[1])
    estimate = run_bytes(steps, 3, RunSize(copies=2), noise_rows=steps + 1, sensor_noise=True)
    assert 0.8 < estimate / peak < 1.25, (estimate, peak)


def _grid_bytes(ref: Any, steps: int, ts: float) -> int:
    """The reference sampled on the run's grid of steps + 1 instants: t, q_d, q̇_d, q̈_d."""
    t = np.arange(steps + 1) * ts
    return t.nbytes + sum(a.nbytes for a in ref.evaluate(t))


def _batch_arrays(batch: Any) -> tuple[int, int]:
    """The bytes of a batch's logged arrays (reference copy, states, interval logs, signals)
    and what the estimate adds to them: per member, one float per logged instant (the
    controller time a batch does not keep) and, where the interval logs end a row before the
    states, that row of τ, disturbance and signals."""
    arrays = [batch.t, batch.q_ref, batch.dq_ref, batch.ddq_ref, batch.q, batch.dq, batch.tau,
              batch.disturbance, *batch.signals.values()]  # fmt: skip
    members, rows, n = batch.q.shape
    per_interval = 2 * n + sum(v[0, 0].size for v in batch.signals.values())
    extra = members * (rows + (rows - batch.tau.shape[1]) * per_interval)
    return sum(a.nbytes for a in arrays), 8 * extra


def test_the_memory_estimate_is_the_arrays_of_the_batch_to_the_byte(
    puma: ac.models.Manipulator, ramp: Ramp
) -> None:
    """The estimate a batch is checked against, measured from what it holds: the reference on
    the grid, the result's logs (full, decimated with a last interval logged or not, none;
    with signals or not) and the noise tables of its largest chunk (a disturbance's held
    values, as many as it draws, and sensor noise at every sample, each drawn and then
    gathered). A batch runs at max_log_bytes equal to that count and is refused one byte
    below it, and run_bytes of its settings is that count."""
    ctrl = make_controller("aidlc", puma)
    steps, ts, n = 30, 1e-3, 3
    noise = BandLimitedNoise(std=np.full(3, 0.1), correlation_time=4e-3)
    cases: list[dict[str, Any]] = [
        {"log": "full", "disturbance": noise, "sensor_noise": SensorNoise(1e-4, 1e-3),
         "chunk_size": 2},
        {"log": "decimated", "log_every": 4, "disturbance": ConstantDisturbance([1.0, 0.0, 0.0])},
        {"log": "decimated", "log_every": 5, "log_signals": False, "disturbance": noise,
         "chunk_size": 2},
        {"log": "full", "log_signals": False},
        {"log": "metrics", "sensor_noise": SensorNoise(1e-4)},
    ]  # fmt: skip
    for case in cases:
        run = {"duration": steps * ts, "seeds": [1, 2, 3], **case}
        batch = simulate_batch(Plant(puma), ctrl, ramp, **run)
        logged, extra = _batch_arrays(batch)
        dist = case.get("disturbance")
        held = 0 if dist is None else dist.samples(steps * ts, np.random.default_rng(0)).shape[0]
        sensor = 2 * steps * n if "sensor_noise" in case else 0
        chunk = min(3, case.get("chunk_size", 3))
        tables = 2 * chunk * 8 * (held * n + sensor)
        need = _grid_bytes(ramp, steps, ts) + logged + extra + tables
        assert simulate_batch(Plant(puma), ctrl, ramp, max_log_bytes=need, **run).completed.all()
        with pytest.raises(InvalidParameterError, match="MAX_RUN_BYTES, or max_log_bytes"):
            simulate_batch(Plant(puma), ctrl, ramp, max_log_bytes=need - 1, **run)
        every = {"full": 1, "decimated": case.get("log_every"), "metrics": 0}[case["log"]]
        signals = ctrl.signal_layout.size if case.get("log_signals", True) else 0
        size = RunSize(members=3, log_every=every, n_signals=signals, chunk=chunk)
        assert run_bytes(steps, n, size, noise_rows=held, sensor_noise=sensor > 0) == need, case


def test_a_batch_of_the_default_chunk_size_holds_the_noise_of_256_members(
    puma: ac.models.Manipulator, ramp: Ramp
) -> None:
    """258 members with a disturbance draw their noise 256 members at a time (chunk_size's
    default): the estimate counts the tables of 256 of them, to the byte."""
    steps, ts, n = 2, 1e-3, 3
    run: dict[str, Any] = {"duration": steps * ts, "seeds": list(range(258)), "log": "metrics",
                           "disturbance": ConstantDisturbance([1.0, 0.0, 0.0])}  # fmt: skip
    ctrl = make_controller("idc", puma)
    batch = simulate_batch(Plant(puma), ctrl, ramp, **run)
    assert batch.n_members == 258 and _batch_arrays(batch) == (0, 0)
    need = _grid_bytes(ramp, steps, ts) + 2 * 256 * 8 * n  # one held row each, drawn, gathered
    assert simulate_batch(Plant(puma), ctrl, ramp, max_log_bytes=need, **run).completed.all()
    with pytest.raises(InvalidParameterError, match="MAX_RUN_BYTES, or max_log_bytes"):
        simulate_batch(Plant(puma), ctrl, ramp, max_log_bytes=need - 1, **run)


def _run_arrays(res: Any) -> int:
    """The bytes of one run's result and what the estimate adds to them: the logs of the N
    intervals (τ, disturbance, controller time, signals) counted on the N + 1 instants."""
    arrays = [res.t, res.q, res.dq, res.q_ref, res.dq_ref, res.ddq_ref, res.tau,
              res.disturbance, res.controller_time, *res.signals.values()]  # fmt: skip
    n = res.q.shape[1]
    last_row = 2 * n + 1 + sum(v[0].size for v in res.signals.values())
    return sum(a.nbytes for a in arrays) + 8 * last_row


def test_the_estimate_of_one_run_without_noise_is_its_arrays(
    puma: ac.models.Manipulator, ramp: Ramp
) -> None:
    """run_bytes of a plain RunSize() and no noise rows (the horizon check of an experiment
    file) is what one run without disturbance or signals holds: the grid and the compiled
    simulate's result, its controller time included."""
    steps, ts = 30, 1e-3
    res = simulate(Plant(puma), make_controller("idc", puma), ramp, duration=steps * ts,
                   log_signals=False)  # fmt: skip
    assert res.signals == {}
    assert run_bytes(steps, 3, RunSize()) == _grid_bytes(ramp, steps, ts) + _run_arrays(res)


def test_a_compiled_run_refuses_a_log_too_large_with_the_estimate_of_what_it_logs(
    puma: ac.models.Manipulator, ramp: Ramp
) -> None:
    """A compiled run refused for its memory states the estimate of the logs it would keep,
    with signals or not: the estimate grows by the same bytes every sample, measured from the
    arrays of two short runs (as in the test above) and extrapolated to 2e7 samples."""
    ctrl = make_controller("aidlc", puma)
    steps = 20_000_000
    assert steps < MAX_RUN_STEPS
    for log_signals in (True, False):
        held = []
        for short in (10, 20):
            res = simulate(Plant(puma), ctrl, ramp, duration=short * 1e-3, log_signals=log_signals)
            assert bool(res.signals) == log_signals
            held.append(_grid_bytes(ramp, short, 1e-3) + _run_arrays(res))
        want = held[0] + (held[1] - held[0]) // 10 * (steps - 10)
        msg = _fast(
            lambda s=log_signals: simulate(
                Plant(puma), ctrl, ramp, duration=steps * 1e-3, log_signals=s
            ),
            InvalidParameterError,
            "MAX_RUN_BYTES",
        )
        assert f"would take {want / 2**30:.3g} GiB of arrays" in msg


def test_a_batch_of_too_many_members_is_refused_before_work(
    puma: ac.models.Manipulator, ramp: Ramp
) -> None:
    msg = _fast(
        lambda: simulate_batch(
            Plant(puma), make_controller("idc", puma), ramp, duration=5000.0,
            seeds=list(range(300)), log="metrics",
        ),
        InvalidParameterError,
        "MAX_RUN_STEPS",
    )  # fmt: skip
    assert "300 member(s)" in msg and "1.5e+09 RK4 steps" in msg


def test_a_horizon_is_whole_samples_and_a_short_one_is_stated(
    puma: ac.models.Manipulator, ramp: Ramp
) -> None:
    with pytest.raises(InvalidParameterError, match=r"whole number.*nearest: 5 s"):
        simulate(Plant(puma), make_controller("idc", puma), ramp, duration=5.00025)
    short = simulate(Plant(puma), make_controller("idc", puma), ramp, duration=0.5)
    assert short.info["move_end_time"] == 2.0 and short.info["move_finished"] is False
    full = simulate(Plant(puma), make_controller("idc", puma), ramp, duration=2.0)
    assert full.info["move_finished"] is True
    batch = simulate_batch(Plant(puma), make_controller("idc", puma), ramp, duration=0.5)
    assert batch.info["move_finished"] is False


def test_make_reference_names_move_time() -> None:
    with pytest.raises(InvalidParameterError, match=r"^move_time must be"):
        make_reference("ramp", [0.0], [1.0], move_time=0.0)
    with pytest.raises(InvalidParameterError, match=r"^blend must be <= move_time"):
        make_reference("ramp", [0.0], [1.0], move_time=1.0, blend=0.6)
    assert Step([0.0], [1.0], t_step=0.3).end_time == 0.3
    assert make_reference("sinusoid", [0.0], [1.0]).end_time is None


def test_payload_and_noise_level_have_stated_limits(
    puma: ac.models.Manipulator, ramp: Ramp
) -> None:
    arm = float(np.sum(puma.link_masses()))
    # the PUMA data, all links, and the exact repair's 1 kg point on link 1's axis
    assert arm == pytest.approx(1.0 + 17.4 + 4.8 + 0.82 + 0.34 + 0.09)
    make_plant(puma, payload_mass=MAX_PAYLOAD_RATIO * arm)
    with pytest.raises(InvalidParameterError, match=r"payload_mass = 1e\+09 kg exceeds"):
        make_plant(puma, payload_mass=1e9)
    BandLimitedNoise.relative_to_nominal(puma, ramp, 2.0, level=MAX_DISTURBANCE_LEVEL)
    with pytest.raises(InvalidParameterError, match="MAX_DISTURBANCE_LEVEL"):
        BandLimitedNoise.relative_to_nominal(puma, ramp, 2.0, level=1e6)
    _fast(
        lambda: BandLimitedNoise.relative_to_nominal(puma, ramp, 1e9),
        InvalidParameterError,
        "MAX_NOMINAL_BYTES",
    )


# --------------------------------------------------------------------------------------------
# bounded before work: experiment files and the CLI
# --------------------------------------------------------------------------------------------


def _file(tmp_path: Path, section: str, key: str, value: str) -> Path:
    """paper.toml with ``key`` of ``[section]`` set to ``value``."""
    out, current, done = [], None, False
    for line in paper_experiment_path().read_text().splitlines():
        m = re.match(r"^\[(.*)\]\s*$", line.strip())
        if m:
            current = m.group(1)
        if current == section and re.match(rf"^{re.escape(key)}\s*=", line) and not done:
            line, done = f"{key} = {value}", True
        out.append(line)
    assert done, (section, key)
    path = tmp_path / "exp.toml"
    path.write_text("\n".join(out) + "\n")
    return path


@pytest.mark.parametrize(
    ("section", "key", "value", "where", "needle"),
    [
        ("experiment", "duration", "1e9", "experiment.duration", "MAX_RUN_STEPS"),
        ("experiment", "duration", "5.00025", "experiment.duration", "nearest: 5 s"),
        ("experiment", "duration", "1.5", "experiment.duration", "unfinished move"),
        ("reference", "move_time", "50.0", "experiment.duration", "= 50 s"),
        ("tuning.scenario", "duration", "4.0005", "tuning.scenario.duration", "whole number"),
        ("drift", "duration", "30000.0", "drift.duration", "MAX_RUN_BYTES"),
        ("drift", "trace_step", "0.0505", "drift.trace_step", "whole number"),
        ("disturbance", "correlation_time", "0.0105", "disturbance.correlation_time", "RK4"),
        ("tuning", "evaluations", "100000000", "tuning.evaluations", "days of compute"),
        ("report", "dpi", "100000", "report.dpi", "TiB of RGBA"),
        ("disturbance", "level", "1e6", "disturbance.level", "MAX_DISTURBANCE_LEVEL"),
        ("plants.uncertain", "payload_mass", "1e9", "plants.uncertain.payload_mass", "244.5 kg"),
    ],
)
def test_an_experiment_file_is_bounded_before_work(
    tmp_path: Path, section: str, key: str, value: str, where: str, needle: str
) -> None:
    path = _file(tmp_path, section, key, value)
    t0 = time.perf_counter()
    with pytest.raises(ExperimentFileError, match=re.escape(f"key '{where}'")) as info:
        load_experiment(path)
    assert needle in str(info.value)
    assert time.perf_counter() - t0 < 2.0


@pytest.mark.parametrize(
    ("parameter", "value", "needle"),
    [("disturbance_level", "1e6", "MAX_DISTURBANCE_LEVEL"), ("payload_mass", "1e9", "244.5 kg")],
)
def test_a_swept_value_is_bounded_like_the_key_it_sweeps(
    tmp_path: Path, parameter: str, value: str, needle: str
) -> None:
    text = paper_experiment_path().read_text()
    old = 'parameter = "friction_scale"\nvalues = [0.0, 0.5, 1.0]'
    assert old in text
    new = f'parameter = "{parameter}"\nvalues = [0.0, {value}]\ndisturbance = true'
    path = tmp_path / "swept.toml"
    path.write_text(text.replace(old, new))
    with pytest.raises(ExperimentFileError, match=re.escape("key 'sensitivity.sweeps[2].values'")):
        load_experiment(path)
    with pytest.raises(ExperimentFileError, match=needle):
        load_experiment(path)


def test_the_limits_of_a_file_are_inclusive(tmp_path: Path) -> None:
    load_experiment(_file(tmp_path, "report", "dpi", str(MAX_DPI)))
    load_experiment(_file(tmp_path, "tuning", "evaluations", str(MAX_TUNING_EVALUATIONS)))
    with pytest.raises(ExperimentFileError, match="MAX_DPI"):
        load_experiment(_file(tmp_path, "report", "dpi", str(MAX_DPI + 1)))


def test_the_dpi_estimate_is_the_size_of_the_drawn_figure() -> None:
    """The largest figure of the 3-joint report (the torque figure, a column per compared
    controller) drawn at 100 dpi: its size is the one the dpi check assumes and its RGBA
    buffer is 4 × width × height bytes, what the message's formula says."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from armcontrol import plotting
    from armcontrol.experiments.figures import report_figure_sizes

    d = load_experiment()
    k = len(d.report.figure_controllers)
    runs = {
        f"IDC {i}": simulate(Plant(M3), make_controller("idc", M3, kp=100.0 + i), R3, duration=0.5)
        for i in range(k)
    }
    sizes = report_figure_sizes(3, k, len(d.sensitivity.sweeps) if d.sensitivity else 0)
    w, h = max(sizes.values(), key=lambda wh: wh[0] * wh[1])
    fig = plotting.plot_torque(runs)
    assert tuple(fig.get_size_inches()) == pytest.approx((w, h))
    fig.set_dpi(100)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    assert np.asarray(canvas.buffer_rgba()).nbytes == 4 * round(w * 100) * round(h * 100)


@pytest.mark.parametrize(
    ("value", "wrong_type"),
    [("true", True), ('"400"', True), ("[400.0, true, 400.0]", True), ("-1.0", False)],
)
def test_a_gain_in_a_file_is_a_number(tmp_path: Path, value: str, wrong_type: bool) -> None:
    """A bound of a tuned gain's search range: a wrong type is a TypeError, a value that no log
    scale can hold (-1) a ValueError; both name the dotted key."""
    bound = f'{{ low = {value}, high = 100000.0, scale = "log" }}'
    path = _file(tmp_path, "controllers.idc.tune", "kp", bound)
    with pytest.raises(ExperimentFileError, match=r"controllers\.idc\.tune\.kp") as info:
        load_experiment(path)
    assert isinstance(info.value, TypeError) is wrong_type


def test_a_controller_parameter_in_a_file_is_a_number(tmp_path: Path) -> None:
    path = _file(tmp_path, "controllers.aidlc", "params", '{ base = "gravity", n_sets = true }')
    with pytest.raises(ExperimentFileTypeError, match="n_sets") as info:
        load_experiment(path)
    assert "controllers.aidlc.params" in str(info.value)


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["-p", "kp=true"], "kp must be a number"),
        (["-p", "kp=abc"], "kp must be a number"),
        (["--payload", "1e9"], "payload_mass"),
        (["--move-time", "0"], "move_time"),
        # the output folder's size check (it states the 208 TB the logs would need) comes first
        (["--duration", "1e9"], "the results need about"),
        (["--duration", "1e9", "--disturbance", "0.4"], "MAX_NOMINAL_BYTES"),
        (["--duration", "5.00025"], "whole number"),
        (["--disturbance", "1e6"], "MAX_DISTURBANCE_LEVEL"),
    ],
)
def test_cli_values_are_checked_before_work(
    argv: list[str], needle: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = cli.main(["simulate", "--out", str(tmp_path), "--no-progress", *argv])
    err = capsys.readouterr().err
    assert code == 2, err
    assert needle in err


def test_cli_states_an_unfinished_move(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["--duration", "0.05", "--move-time", "50"]
    assert cli.main(["simulate", "--out", str(tmp_path), "--no-progress", *argv]) == 0
    assert "the move ends at 50 s, after the 0.05 s horizon" in capsys.readouterr().err


# --------------------------------------------------------------------------------------------
# a run stops where a joint leaves its limits
# --------------------------------------------------------------------------------------------


class _Constant(StaticController):
    """A constant torque (N·m): the Python loop."""

    def __init__(self, model: ac.models.Manipulator, torque: list[float]) -> None:
        super().__init__(model)
        self.torque_value = np.array(torque, dtype=float)

    def torque(self, t, q, dq, q_d, dq_d, ddq_d):  # type: ignore[no-untyped-def]
        return self.torque_value


def _first_exit(res: Any, model: ac.models.Manipulator, m_q: float, m_v: float) -> tuple[int, int]:
    """(sample, joint) where the logged state first leaves the model's stated limits widened
    by (m_q, m_v), computed here from the joint limits (positions before velocities)."""
    lo, hi = model.joint_limits[:, 0], model.joint_limits[:, 1]
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    out_q = np.abs(res.q - mid) > (1 + m_q) * half
    out_v = np.abs(res.dq) > (1 + m_v) * model.velocity_limits
    k = int(np.argmax(out_q.any(axis=1) | out_v.any(axis=1)))
    assert out_q[k].any() or out_v[k].any()
    j = int(np.argmax(out_q[k])) if out_q[k].any() else int(np.argmax(out_v[k]))
    return k, j


def _log(plant: Plant, ctrl: Any, ref: Any, **kwargs: Any) -> Any:
    """The run's log, also when it fails (up to the failure)."""
    try:
        return simulate(plant, ctrl, ref, **kwargs)
    except SimulationError as exc:
        return exc.result


LIGHT = Plant(M3.perturbed(mass_scale=0.02, inertia_scale=0.02))
FREE_FALL = Plant(two_link_arm())


@pytest.mark.parametrize(
    ("plant", "make", "margin"),
    [
        # compiled loop: a plant 50 times lighter than IDC's model (diverges in ms)
        (LIGHT, lambda: make_controller("idc", M3, kp=2500.0, kv=100.0), LIMIT_MARGIN),
        (LIGHT, lambda: make_controller("idc", M3, kp=2500.0, kv=100.0), 0.0),
        # Python loop: the two-link arm falling from rest, no torque (a slow exit)
        (FREE_FALL, lambda: _Constant(FREE_FALL.model, [0.0, 0.0]), LIMIT_MARGIN),
        (FREE_FALL, lambda: _Constant(FREE_FALL.model, [0.0, 0.0]), (0.0, 3.0)),
    ],
)
def test_a_run_stops_at_the_first_sample_out_of_the_widened_limits(
    plant: Plant, make: Callable[[], Any], margin: Any
) -> None:
    model = plant.model
    n = model.n_joints
    ref = Step(np.full(n, 0.3), np.full(n, 0.3))
    kwargs: dict[str, Any] = {"duration": 3.0, "position_bound": 1e6, "velocity_bound": 1e6}
    free = _log(plant, make(), ref, limit_margin=None, **kwargs)
    m_q, m_v = (margin, margin) if np.isscalar(margin) else margin
    k, j = _first_exit(free, model, m_q, m_v)
    with pytest.raises(SimulationError) as info:
        simulate(plant, make(), ref, limit_margin=margin, **kwargs)
    exc = info.value
    assert exc.time == pytest.approx(free.t[k]) and exc.joint == j
    assert f"joint {j + 1}" in str(exc) and f"t = {free.t[k]:.6g} s" in str(exc)
    assert "limit_margin" in str(exc)
    np.testing.assert_array_equal(exc.result.q, free.q[: k + 1])


def test_the_default_margin_catches_a_divergence_long_before_the_absolute_bounds(
    puma: ac.models.Manipulator,
) -> None:
    """A 200 kg payload that IDC's model does not know: the arm is thrown through its stops
    (from 0.29 s) at up to 80 rad/s, and used to complete; it now stops at 0.21 s, when joint 2
    passes twice its stated speed."""
    heavy = make_plant(puma, payload_mass=200.0)
    ref = Ramp(np.zeros(3), np.deg2rad([45.0, 60.0, -60.0]), duration=2.0)
    done = simulate(heavy, make_controller("idc", puma), ref, duration=5.0, limit_margin=None)
    assert done.completed and np.abs(done.dq).max() > 20 * puma.velocity_limits.max()
    with pytest.raises(SimulationError, match="velocity limit") as info:
        simulate(heavy, make_controller("idc", puma), ref, duration=5.0)
    assert info.value.time == pytest.approx(0.21) and info.value.joint == 1


ROD_URDF = """<robot name="rod">
  <link name="base"/>
  <link name="rod"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>
    <inertia ixx="0.001" iyy="0.08" izz="0.08" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="rod"/>
    <axis xyz="0 0 1"/><limit lower="-0.5" upper="0.5" velocity="2" effort="0"/></joint>
</robot>"""


def test_urdf_limits_are_the_ones_checked() -> None:
    """A one-joint pendulum whose URDF states ±0.5 rad and 2 rad/s, released at rest from
    0.4 rad: it swings out of ±0.5 rad and the run stops at that sample, naming the URDF's
    range (the speed margin is set wide: the rod reaches ~5 rad/s before -0.5 rad)."""
    rod = from_urdf(ROD_URDF, gravity=(0.0, -9.81, 0.0))
    assert rod.joint_limits.tolist() == [[-0.5, 0.5]] and rod.velocity_limits.tolist() == [2.0]
    hold = Step([0.4], [0.4])
    with pytest.raises(SimulationError, match=r"range \[-0.5, 0.5\] rad") as info:
        simulate(Plant(rod), _Constant(rod, [0.0]), hold, duration=2.0, limit_margin=(0.0, 10.0))
    q = info.value.result.q[:, 0]
    assert q[-1] < -0.5 and np.all(q[:-1] >= -0.5)


def test_a_batch_member_out_of_its_range_is_marked_and_frozen() -> None:
    """Member 1 is the rod three times heavier than IDC's model; with these low gains gravity
    pulls it out of its URDF range; members 0 and 2 (the model itself) hold still."""
    rod = from_urdf(ROD_URDF, gravity=(0.0, -9.81, 0.0))
    ctrl = make_controller("idc", rod, kp=1.0, kv=2.0)
    plants = [Plant(rod), make_plant(rod, mass_scale=3.0, inertia_scale=3.0), Plant(rod)]
    batch = simulate_batch(
        plants, ctrl, Step([0.0], [0.0]), duration=3.0, limit_margin=(0.0, 10.0), seeds=[1, 2, 3]
    )
    assert batch.completed.tolist() == [True, False, True]
    (fail,) = batch.failures()
    assert fail["member"] == 1 and fail["joint"] == 1 and "position range" in fail["reason"]
    steps = int(batch.steps_completed[1])
    assert batch.failure_time[1] == pytest.approx(steps * 1e-3)
    assert batch.q[1, steps, 0] < -0.5 and np.all(batch.q[1, :steps, 0] >= -0.5)
    assert np.all(np.isnan(batch.q[1, steps + 1 :]))  # frozen: nothing after
    assert np.abs(batch.q[[0, 2]]).max() < 1e-12


def test_joint_bounds_follow_the_stated_limits() -> None:
    arm = two_link_arm()
    b = joint_bounds([Plant(arm), object()], 2, (0.5, 1.0))
    np.testing.assert_allclose(b[0, 0], -np.pi - 0.5 * np.pi)
    np.testing.assert_allclose(b[0, 1], np.pi + 0.5 * np.pi)
    np.testing.assert_allclose(b[0, 2], 2.0 * arm.velocity_limits)
    assert np.all(np.isinf(b[1]))  # a plant without a model: nothing to check
    with pytest.raises(InvalidParameterError, match="limit_margin"):
        simulate(Plant(arm), _Constant(arm, [0.0, 0.0]), Step([0, 0], [0, 0]), duration=0.01,
                 limit_margin=(0.1, 0.2, 0.3))  # type: ignore[arg-type]  # fmt: skip
