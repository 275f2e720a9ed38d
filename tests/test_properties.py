"""Property-based tests (Hypothesis): random valid inputs work, random invalid ones raise only
the project's named errors.

The experiment loader (random valid definitions load with the values written; a wrong type,
a non-finite or negative number, an unknown key raise :class:`ExperimentFileError`, the wrong
types an :class:`ExperimentFileTypeError`), the URDF loader (random serial chains load with a
symmetric positive definite M(q) equal to Pinocchio's own reading of the same text; random
corruptions load or raise an :class:`ArmControlError`) and the public API (controllers,
``make_reference``, ``make_plant``, ``simulate``). Runs are short and derandomised, so the
suite stays fast and gives the same examples every time.
"""

from __future__ import annotations

import copy
import inspect
import math
import tomllib
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from armcontrol.controllers import CONTROLLERS, make_controller
from armcontrol.errors import (
    ArmControlError,
    ExperimentFileError,
    ExperimentFileTypeError,
    InvalidTypeError,
)
from armcontrol.experiments import paper_experiment_path, parse_experiment, validate_experiment
from armcontrol.models import Manipulator, from_urdf, two_link_arm
from armcontrol.references import REFERENCES, make_reference
from armcontrol.simulation import Plant, make_plant, simulate

#: Short, reproducible runs: the same examples every time, nothing written to disk.
FAST = settings(
    max_examples=40,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
FEW = settings(FAST, max_examples=20)
FILES = settings(FAST, max_examples=30)

ARM = two_link_arm()

# --------------------------------------------------------------------------------------------
# the experiment loader
# --------------------------------------------------------------------------------------------


def _base() -> dict[str, Any]:
    """The paper's file as data, with FIDLC's rule counts cut to 2-3 sets (fast to build)."""
    data = tomllib.loads(paper_experiment_path().read_text())
    data["controllers"]["fidlc"]["tune"]["sets_per_input"] = {"choices": [2, 3]}
    return data


BASE = _base()


def _load(data: dict[str, Any]) -> Any:
    defn = parse_experiment(data, source="random.toml")
    validate_experiment(defn)
    return defn


def _numeric_leaves(node: Any, path: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Paths of every number (not bool) in the data."""
    if isinstance(node, dict):
        return [p for k, v in node.items() for p in _numeric_leaves(v, (*path, k))]
    if isinstance(node, list):
        return [p for i, v in enumerate(node) for p in _numeric_leaves(v, (*path, i))]
    if isinstance(node, (int, float)) and not isinstance(node, bool):
        return [path]
    return []


LEAVES = _numeric_leaves(BASE)


def _set(data: dict[str, Any], path: tuple[Any, ...], value: Any) -> None:
    node = data
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value


def test_the_base_file_loads_and_has_numbers_everywhere() -> None:
    _load(copy.deepcopy(BASE))
    assert len(LEAVES) > 60


@st.composite
def valid_files(draw: st.DrawFn) -> tuple[dict[str, Any], dict[str, Any]]:
    """A valid definition and the values drawn for it."""
    data = copy.deepcopy(BASE)
    ts = draw(st.sampled_from([1e-3, 5e-4, 2e-3]))
    move = draw(st.integers(100, int(round(3.0 / ts)))) * ts  # the sensitivity horizon holds it
    v = {
        "sample_time": ts,
        "move_time": move,
        "duration": draw(st.integers(int(round(move / ts)), int(round(6.0 / ts)))) * ts,
        "seed": draw(st.integers(0, 2**31)),
        "level": draw(st.floats(0.0, 10.0)),
        "hold": draw(st.integers(1, 20)),
        "payload": draw(st.floats(0.0, 200.0)),
        "mass_scale": draw(st.floats(0.5, 2.0)),
        "kp_high": draw(st.floats(20.0, 1e6)),
        "evaluations": draw(st.integers(1, 100)),
        "dpi": draw(st.integers(30, 600)),
        # within the joint limits at every amplitude of the sweep (up to 2×)
        "goal": [
            draw(st.floats(-80.0, 80.0)),
            draw(st.floats(-22.0, 112.0)),
            draw(st.floats(-112.0, 22.0)),
        ],
    }
    exp = data["experiment"]
    exp.update(sample_time=ts, duration=v["duration"], seed=v["seed"])
    data["reference"].update(move_time=move, goal_deg=v["goal"])
    data["disturbance"].update(level=v["level"], correlation_time=v["hold"] * ts)
    data["plants"]["uncertain"].update(payload_mass=v["payload"], mass_scale=v["mass_scale"])
    data["controllers"]["idc"]["tune"]["kp"]["high"] = v["kp_high"]
    data["tuning"]["evaluations"] = v["evaluations"]
    data["report"]["dpi"] = v["dpi"]
    return data, v


@FEW
@given(valid_files())
def test_random_valid_files_load_with_the_values_written(
    drawn: tuple[dict[str, Any], dict[str, Any]],
) -> None:
    data, v = drawn
    defn = _load(data)
    assert defn.sample_time == v["sample_time"] and defn.duration == v["duration"]
    assert defn.seed == v["seed"] and defn.reference.move_time == v["move_time"]
    assert defn.reference.goal_deg == tuple(v["goal"])
    assert defn.disturbance.level == v["level"]
    assert defn.plants["uncertain"].payload_mass == v["payload"]
    kp = next(d for d in defn.controllers["idc"].tune if d.name == "kp")
    assert kp.high == v["kp_high"] and defn.tuning.evaluations == v["evaluations"]
    assert defn.report.dpi == v["dpi"]


#: Keys whose value must be > 0 or >= 0: a negative number is refused.
NON_NEGATIVE = {
    ("experiment", "seed"),
    ("experiment", "sample_time"),
    ("experiment", "duration"),
    ("experiment", "substeps"),
    ("reference", "move_time"),
    ("reference", "t_start"),
    ("reference", "blend"),
    ("disturbance", "level"),
    ("disturbance", "correlation_time"),
    ("plants", "uncertain", "payload_mass"),
    ("plants", "uncertain", "mass_scale"),
    ("plants", "nominal", "inertia_scale"),
    ("plants", "uncertain", "friction_scale"),
    ("controllers", "idc", "tune", "kp", "low"),
    ("controllers", "smc", "tune", "boundary_layer", "high"),
    ("tuning", "evaluations"),
    ("tuning", "seed"),
    ("tuning", "scenario", "duration"),
    ("tuning", "effort", "peak_torque"),
    ("tuning", "effort", "torque_variation"),
    ("sensitivity", "duration"),
    ("drift", "duration"),
    ("drift", "trace_step"),
    ("claims", "ratio_factor"),
    ("claims", "margin"),
    ("claims", "noise_seeds"),
    ("report", "dpi"),
    ("fuzzy_ranges", "q_margin"),
    ("base_study", "tie"),
}

#: Tables whose keys are fixed (an unknown key there is refused).
FIXED_TABLES = [
    ("experiment",),
    ("reference",),
    ("disturbance",),
    ("plants", "nominal"),
    ("controllers", "idc", "tune", "kp"),
    ("controllers", "idc"),
    ("fuzzy_ranges",),
    ("tuning",),
    ("tuning", "scenario"),
    ("tuning", "effort"),
    ("base_study",),
    ("sensitivity",),
    ("drift",),
    ("claims",),
    ("report",),
]


def _get(data: dict[str, Any], path: tuple[Any, ...]) -> Any:
    for k in path:
        data = data[k]
    return data


@st.composite
def broken_files(draw: st.DrawFn) -> tuple[dict[str, Any], str, str]:
    """The base definition with one fault: (data, kind of fault, where)."""
    data = copy.deepcopy(BASE)
    kind = draw(st.sampled_from(["type", "non-finite", "negative", "unknown", "table"]))
    if kind == "type":
        path = draw(st.sampled_from(LEAVES))
        _set(data, path, draw(st.sampled_from(["1", True, False, {"a": 1}, "auto", ""])))
    elif kind == "non-finite":
        path = draw(st.sampled_from(LEAVES))
        _set(data, path, draw(st.sampled_from([math.nan, math.inf, -math.inf])))
    elif kind == "negative":
        path = draw(st.sampled_from(sorted(NON_NEGATIVE)))
        value = _get(data, path)
        _set(data, path, -abs(value) - draw(st.integers(1, 10**6)) * 0.5)
    elif kind == "unknown":
        path = draw(st.sampled_from(FIXED_TABLES))
        name = "zz_" + draw(st.from_regex(r"[a-z][a-z_]{0,10}", fullmatch=True))
        _get(data, path)[name] = draw(st.sampled_from([1.0, "x", True]))
    else:
        path = draw(st.sampled_from(FIXED_TABLES))
        _set(data, path, draw(st.sampled_from([3.0, "table", [1.0]])))
    return data, kind, ".".join(str(p) for p in path)


@FILES
@given(broken_files())
def test_random_faults_in_a_file_raise_only_named_errors(
    broken: tuple[dict[str, Any], str, str],
) -> None:
    data, kind, where = broken
    with pytest.raises(ExperimentFileError) as info:
        _load(data)
    if kind in ("type", "table"):
        assert isinstance(info.value, ExperimentFileTypeError), (where, str(info.value))
    if kind == "unknown":
        assert "unknown" in str(info.value), where


# --------------------------------------------------------------------------------------------
# the URDF loader
# --------------------------------------------------------------------------------------------


def _f(x: float) -> str:
    return repr(float(x))


@st.composite
def chains(draw: st.DrawFn) -> tuple[str, int]:
    """A URDF serial chain of 1-4 revolute/prismatic joints (with fixed links between) and
    physical inertials; returns (text, number of moving joints)."""
    coord = st.floats(-0.5, 0.5)
    angle = st.floats(-math.pi, math.pi)
    n = draw(st.integers(1, 4))
    parts = ['<robot name="random">', '  <link name="l0"/>']
    parent, count = "l0", 0
    for i in range(n):
        for _ in range(draw(st.integers(0, 1))):  # a rigidly attached link
            count += 1
            name = f"f{count}"
            parts.append(f'  <link name="{name}"><inertial><mass value="0.5"/>'
                         '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>'
                         "</inertial></link>")  # fmt: skip
            xyz = " ".join(_f(draw(coord)) for _ in range(3))
            parts.append(f'  <joint name="fixed{count}" type="fixed"><parent link="{parent}"/>'
                         f'<child link="{name}"/><origin xyz="{xyz}"/></joint>')  # fmt: skip
            parent = name
        kind = draw(st.sampled_from(["revolute", "prismatic"]))
        axis = draw(st.sampled_from([(1, 0, 0), (0, 1, 0), (0, 0, 1), None]))
        if axis is None:
            raw = np.array([draw(st.floats(-1, 1)) for _ in range(3)])
            axis = tuple(raw / np.linalg.norm(raw)) if np.linalg.norm(raw) > 0.1 else (0, 0, 1)
        a = draw(st.floats(0.01, 1.0))
        b = draw(st.floats(0.01, 1.0))
        c = draw(st.floats(abs(a - b) + 0.005, a + b))  # triangle inequality: physical
        mass = draw(st.floats(0.1, 10.0))
        com = " ".join(_f(draw(st.floats(-0.3, 0.3))) for _ in range(3))
        rpy = " ".join(_f(draw(angle)) for _ in range(3))
        parts.append(f'  <link name="l{i + 1}"><inertial><origin xyz="{com}" rpy="{rpy}"/>'
                     f'<mass value="{_f(mass)}"/><inertia ixx="{_f(a)}" iyy="{_f(b)}" '
                     f'izz="{_f(c)}" ixy="0" ixz="0" iyz="0"/></inertial></link>')  # fmt: skip
        xyz = " ".join(_f(draw(coord)) for _ in range(3))
        rpy = " ".join(_f(draw(angle)) for _ in range(3))
        lo = draw(st.floats(-3.0, -0.1))
        parts.append(f'  <joint name="j{i + 1}" type="{kind}"><parent link="{parent}"/>'
                     f'<child link="l{i + 1}"/><origin xyz="{xyz}" rpy="{rpy}"/>'
                     f'<axis xyz="{" ".join(_f(x) for x in axis)}"/>'
                     f'<limit lower="{_f(lo)}" upper="{_f(-lo)}" effort="10" velocity="2"/>'
                     "</joint>")  # fmt: skip
        parent = f"l{i + 1}"
    parts.append("</robot>")
    return "\n".join(parts), n


@FEW
@given(chains(), st.integers(0, 2**32 - 1))
def test_random_serial_chains_load_with_a_positive_definite_mass_matrix(
    chain: tuple[str, int], seed: int
) -> None:
    text, n = chain
    robot = from_urdf(text)
    assert robot.n_joints == n
    own = pin.buildModelFromXML(text)  # Pinocchio's reading of the same text
    data = own.createData()
    rng = np.random.default_rng(seed)
    for _ in range(3):
        q = rng.uniform(robot.joint_limits[:, 0], robot.joint_limits[:, 1])
        m = robot.mass_matrix(q)
        np.testing.assert_allclose(m, m.T, rtol=0, atol=1e-12 * np.abs(m).max())
        assert np.linalg.eigvalsh(m).min() > 0
        theirs = pin.crba(own, data, q)
        theirs = np.triu(theirs) + np.triu(theirs, 1).T
        np.testing.assert_allclose(m, theirs, rtol=1e-12, atol=1e-12 * np.abs(m).max())


@st.composite
def corrupted(draw: st.DrawFn) -> str:
    """A valid chain with one corruption of its text."""
    text, _ = draw(chains())
    how = draw(st.sampled_from(["cut", "delete", "number", "type", "link", "dup", "noise"]))
    if how == "cut":
        return text[: draw(st.integers(0, len(text) - 1))]
    if how == "delete":
        i = draw(st.integers(0, len(text) - 1))
        return text[:i] + text[i + draw(st.integers(1, 40)) :]
    if how == "number":
        numbers = [m for m in _number_spans(text)]
        i, j = draw(st.sampled_from(numbers))
        bad = draw(st.sampled_from(["abc", "nan", "inf", "-1", "", "1e999", "0", "-0.0", "1 2"]))
        return text[:i] + bad + text[j:]
    if how == "type":
        new = draw(st.sampled_from(["floating", "planar", "bogus", "continuous", "spherical"]))
        return text.replace('type="revolute"', f'type="{new}"', 1).replace(
            'type="prismatic"', f'type="{new}"', 1
        )
    if how == "link":
        # a child that is its parent's parent (a loop), or a link that does not exist
        target = draw(st.sampled_from(["l0", "nowhere", "l1"]))
        return text.replace('child link="l1"', f'child link="{target}"', 1)
    if how == "dup":
        start = text.find("  <joint")
        end = text.find("</joint>", start) + len("</joint>")
        return text[:end] + "\n" + text[start:end] + text[end:]
    i = draw(st.integers(0, len(text)))
    return text[:i] + draw(st.sampled_from(["<<>>", "<link/>", "&", '"', "<robot>"])) + text[i:]


def _number_spans(text: str) -> list[tuple[int, int]]:
    import re

    return [m.span() for m in re.finditer(r"-?\d+\.?\d*(e-?\d+)?", text)]


@FAST
@given(corrupted())
def test_random_corruptions_of_a_urdf_raise_only_named_errors(text: str) -> None:
    try:
        robot = from_urdf(text)
    except ArmControlError:
        return
    assert isinstance(robot, Manipulator)


# --------------------------------------------------------------------------------------------
# the public API
# --------------------------------------------------------------------------------------------

#: Values that are never a number.
NOT_NUMBERS = st.sampled_from([True, False, None, "1", "", b"1", 1j, {"a": 1}, object()])
#: Numbers that are never a gain.
BAD_GAINS = st.sampled_from([math.nan, math.inf, -math.inf, -1.0, -1e-9, [1.0, 2.0, 3.0], [[1.0]]])

GAINS = {
    "idc": ("kp", "kv"),
    "smc": ("lam", "a", "k", "boundary_layer"),
    "fidlc": ("kp", "kv"),
    "aidlc": ("lam", "a", "adaptation_rate", "s_range"),
}
EXTRA: dict[str, dict[str, Any]] = {"fidlc": {"sets_per_input": 2}}


def _default(name: str, parameter: str) -> Any:
    return inspect.signature(CONTROLLERS[name]).parameters[parameter].default


def gain_values(n: int = 2) -> st.SearchStrategy[Any]:
    positive = st.floats(0.01, 1000.0)
    return st.one_of(positive, st.lists(positive, min_size=n, max_size=n), positive.map(np.float64))


@FAST
@given(st.sampled_from(sorted(GAINS)), st.data())
def test_controllers_build_from_random_valid_gains_and_rebuild_from_their_parameters(
    name: str, data: st.DataObject
) -> None:
    params = {g: data.draw(gain_values()) for g in GAINS[name]}
    ctrl = make_controller(name, ARM, **params, **EXTRA.get(name, {}))
    for g, v in params.items():
        np.testing.assert_array_equal(getattr(ctrl, g), np.broadcast_to(v, (2,)))
    again = CONTROLLERS[name](ARM, **ctrl.parameters())
    np.testing.assert_array_equal(again.parameter_vector(), ctrl.parameter_vector())
    # one sample of the law (its sampled-loop checks belong to reset(), not to the gains)
    q, z = np.array([0.1, 0.2]), np.zeros(2)
    tau, _, _ = ctrl.step(np.zeros(ctrl.state_layout.size), 0.0, q, z, q[::-1], z, z,
                          sample_time=1e-3)  # fmt: skip
    assert tau.shape == (2,) and np.all(np.isfinite(tau))


@FAST
@given(st.sampled_from(sorted(GAINS)), st.data())
def test_controllers_refuse_random_invalid_gains_with_named_errors(
    name: str, data: st.DataObject
) -> None:
    gain = data.draw(st.sampled_from(GAINS[name]))
    wrong_type = data.draw(st.booleans())
    value = data.draw(NOT_NUMBERS if wrong_type else BAD_GAINS)
    # None is the default of the gains that scale with the model (they are then suggested)
    assume(not (value is None and _default(name, gain) is None))
    with pytest.raises(ArmControlError) as info:
        make_controller(name, ARM, **{gain: value}, **EXTRA.get(name, {}))
    assert gain in str(info.value)
    if wrong_type:
        assert isinstance(info.value, InvalidTypeError)


@st.composite
def references(draw: st.DrawFn) -> dict[str, Any]:
    n = draw(st.integers(1, 6))
    vec = st.lists(st.floats(-2.0, 2.0), min_size=n, max_size=n)
    move = draw(st.floats(0.01, 5.0))
    return {
        "kind": draw(st.sampled_from(sorted(REFERENCES))),
        "start": draw(vec),
        "goal": draw(vec),
        "move_time": move,
        "t_start": draw(st.floats(0.0, 2.0)),
        "blend": draw(st.floats(0.0, move / 2)),
        "frequency": draw(st.floats(0.01, 5.0)),
    }


@FAST
@given(references(), st.lists(st.floats(0.0, 10.0), min_size=1, max_size=20))
def test_make_reference_builds_every_kind_from_random_valid_numbers(
    args: dict[str, Any], times: list[float]
) -> None:
    kw = dict(args)
    ref = make_reference(kw.pop("kind"), kw.pop("start"), kw.pop("goal"), **kw)
    q, dq, ddq = ref.evaluate(np.array(times))
    n = len(args["start"])
    assert q.shape == dq.shape == ddq.shape == (len(times), n)
    assert np.all(np.isfinite(q)) and np.all(np.isfinite(dq)) and np.all(np.isfinite(ddq))
    if args["kind"] != "step" or args["t_start"] > 0:
        np.testing.assert_allclose(ref.evaluate(0.0)[0], ref.start, atol=1e-9)
    if args["kind"] != "sinusoid":
        # held at the goal from the end of the move on
        np.testing.assert_allclose(ref.evaluate(ref.end_time + 1.0)[0], args["goal"], atol=1e-12)


@FAST
@given(references(), st.sampled_from(["move_time", "t_start", "blend", "frequency", "start"]),
       st.one_of(NOT_NUMBERS, st.sampled_from([-1.0, math.nan, math.inf, 0.0])))  # fmt: skip
def test_make_reference_refuses_random_invalid_numbers_with_named_errors(
    args: dict[str, Any], key: str, value: Any
) -> None:
    if value == 0.0 and key in ("t_start", "blend"):
        value = -1.0  # zero is a valid start and blend
    kw = {**args, key: value}
    with pytest.raises(ArmControlError, match=key):
        make_reference(kw.pop("kind"), kw.pop("start"), kw.pop("goal"), **kw)


@FAST
@given(
    st.one_of(st.floats(0.2, 3.0), st.lists(st.floats(0.2, 3.0), min_size=2, max_size=2)),
    st.floats(0.2, 3.0),
    st.floats(0.0, 50.0),
)
def test_make_plant_builds_from_random_valid_numbers(
    mass_scale: Any, inertia_scale: float, payload: float
) -> None:
    plant = make_plant(
        ARM, mass_scale=mass_scale, inertia_scale=inertia_scale, payload_mass=payload
    )
    assert isinstance(plant, Plant)
    want = np.broadcast_to(mass_scale, (2,)) * ARM.link_masses()
    want[-1] += payload
    np.testing.assert_allclose(plant.model.link_masses(), want)


@FAST
@given(
    st.sampled_from(["mass_scale", "inertia_scale", "payload_mass", "friction_scale", "engine"]),
    st.one_of(NOT_NUMBERS, st.sampled_from([-1.0, math.nan, math.inf, 1e9, 0.0, [1.0] * 3])),
)
def test_make_plant_refuses_random_invalid_numbers_with_named_errors(key: str, value: Any) -> None:
    if value == 0.0 and key in ("payload_mass", "friction_scale"):
        value = -1.0  # zero payload and friction are valid
    assume(not (value == 1e9 and key in ("mass_scale", "inertia_scale")))  # valid, if odd
    with pytest.raises(ArmControlError, match=key):
        make_plant(ARM, **{key: value})


@FEW
@given(
    st.floats(10.0, 400.0),
    st.lists(st.floats(-0.5, 0.5), min_size=2, max_size=2),
    st.integers(10, 300),
    st.sampled_from([1e-3, 5e-4]),
    st.integers(0, 2**32),
    st.sampled_from(["idc", "aidlc"]),
)
def test_simulate_runs_random_valid_settings(
    kp: float, goal: list[float], steps: int, ts: float, seed: int, name: str
) -> None:
    gains = {"kp": kp, "kv": 2 * math.sqrt(kp)} if name == "idc" else {}
    ctrl = make_controller(name, ARM, **gains)
    ref = make_reference("quintic", [0.0, 0.0], goal, move_time=0.2)
    res = simulate(Plant(ARM), ctrl, ref, duration=steps * ts, sample_time=ts, seed=seed)
    assert res.completed and res.q.shape == (steps + 1, 2)
    assert np.all(np.isfinite(res.q)) and np.all(np.isfinite(res.tau))


#: Settings of simulate() that are never valid, with the argument the error must name.
BAD_RUNS = [
    ({"duration": 0.0105}, "duration"),
    ({"duration": -1.0}, "duration"),
    ({"duration": "1"}, "duration"),
    ({"duration": math.nan}, "duration"),
    ({"sample_time": 0.0}, "sample_time"),
    ({"sample_time": None}, "sample_time"),
    ({"seed": -1}, "seed"),
    ({"seed": 1.5}, "seed"),
    ({"seed": True}, "seed"),
    ({"q0": [0.0, 0.0, 0.0]}, "q0"),
    ({"q0": [math.nan, 0.0]}, "q0"),
    ({"dq0": "fast"}, "dq0"),
    ({"substeps": 0}, "substeps"),
    ({"substeps": 2.0}, "substeps"),
    ({"limit_margin": -1.0}, "limit_margin"),
    ({"limit_margin": (0.1,)}, "limit_margin"),
    ({"position_bound": 0.0}, "position_bound"),
    ({"log_signals": "yes"}, "log_signals"),
    ({"disturbance": 0.4}, "disturbance"),
    ({"sensor_noise": [0.1]}, "sensor_noise"),
]


@FAST
@given(st.sampled_from(BAD_RUNS), st.sampled_from(["idc", "aidlc", "python"]))
def test_simulate_refuses_random_invalid_settings_with_named_errors(
    bad: tuple[dict[str, Any], str], name: str
) -> None:
    kwargs, key = bad
    if name == "python":
        from armcontrol.controllers.base import StaticController

        class Zero(StaticController):
            def torque(self, t, q, dq, q_d, dq_d, ddq_d):  # type: ignore[no-untyped-def]
                return np.zeros(2)

        ctrl: Any = Zero(ARM)
    else:
        ctrl = make_controller(name, ARM)
    args = {"duration": 0.01, **kwargs}
    ref = make_reference("step", [0.0, 0.0], [0.1, 0.1])
    with pytest.raises(ArmControlError, match=key):
        simulate(Plant(ARM), ctrl, ref, **args)
