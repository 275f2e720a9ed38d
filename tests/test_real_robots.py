"""Arms that someone else described: URDF files of example-robot-data, loaded with from_urdf.

For the UR5, the Panda (its two-finger hand cut off at ``panda_hand`` or locked), the xArm 7 and
the Kinova Jaco 2 (continuous joints): the model loads; M(q) is symmetric positive definite; M,
C, G, inverse and forward dynamics agree with Pinocchio's own ``buildModelFromUrdf`` of the
same file, after the same locking, to 1e-10 relative at random states (measured: identical,
bit for bit, the Kinova's continuous joints included);
IDC tracks a move in closed loop. Then the same through the command line and an experiment
file. The files are found through the installed distribution (example-robot-data ≥ 6 ships
the data without its Python loaders); the tests skip if it is not installed.
"""

from __future__ import annotations

import dataclasses
import importlib.metadata
import json
import pathlib
import re
import warnings
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from armcontrol import cli
from armcontrol.controllers.idc import InverseDynamicControl
from armcontrol.errors import ExperimentFileError, JointLockError, ModelWarning
from armcontrol.experiments import load_experiment, paper_experiment_path, validate_experiment
from armcontrol.experiments.piltan2011.plan import _Planner, make_design
from armcontrol.experiments.records import RunOutput
from armcontrol.experiments.runs import execute
from armcontrol.experiments.tuning import stage_designs
from armcontrol.models import Manipulator, from_urdf
from armcontrol.references import Quintic
from armcontrol.simulation import Plant, simulate

RTOL = 1e-10
N_STATES = 40
FINGERS = ("panda_finger_joint1", "panda_finger_joint2")
WRIST = ("wrist_1_joint", "wrist_2_joint", "wrist_3_joint")


def _robots_dir() -> pathlib.Path:
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed")
    return pathlib.Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))


def _urdf(rel: str) -> pathlib.Path:
    path = _robots_dir() / rel
    if not path.is_file():
        pytest.skip(f"example-robot-data has no {rel}")
    return path


#: name -> (file, from_urdf keywords, the joints that keywords lock and their values).
ARMS: dict[str, tuple[str, dict[str, Any], dict[str, float]]] = {
    "ur5": ("ur_description/urdf/ur5_robot.urdf", {}, {}),
    # tip_link locks both fingers at 0 (closed: the end of their range [0, 0.04] nearest 0)
    "panda": (
        "panda_description/urdf/panda.urdf",
        {"tip_link": "panda_hand"},
        dict.fromkeys(FINGERS, 0.0),
    ),
    "panda-open": (
        "panda_description/urdf/panda.urdf",
        {"lock_joints": dict.fromkeys(FINGERS, 0.03)},
        dict.fromkeys(FINGERS, 0.03),
    ),
    "ur5-forearm": (
        "ur_description/urdf/ur5_robot.urdf",
        {"tip_link": "forearm_link"},
        dict.fromkeys(WRIST, 0.0),
    ),
    "xarm7": ("xarm_description/urdf/xarm7.urdf", {}, {}),
    "kinova": ("kinova_description/robots/kinova.urdf", {}, {}),
}


def _load(name: str) -> Manipulator:
    rel, kwargs, _ = ARMS[name]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ModelWarning)
        return from_urdf(_urdf(rel), **kwargs)


def _reference(name: str) -> pin.Model:
    """Pinocchio's own model of the file, with the same joints locked at the same values."""
    rel, _, locked = ARMS[name]
    full = pin.buildModelFromUrdf(str(_urdf(rel)))
    q = pin.neutral(full)
    ids = []
    for joint, value in locked.items():
        jid = full.getJointId(joint)
        q[full.idx_qs[jid]] = value
        ids.append(jid)
    return pin.buildReducedModel(full, ids, q) if ids else full


def _config(ref: pin.Model, q: np.ndarray) -> np.ndarray:
    """Our one angle per joint as Pinocchio's configuration: (cos, sin) for its unbounded
    (continuous) joints."""
    out = []
    for i in range(1, ref.njoints):
        x = q[ref.idx_vs[i]]
        out += [np.cos(x), np.sin(x)] if ref.nqs[i] == 2 else [x]
    return np.array(out)


def _rel(ours: np.ndarray, ref: np.ndarray) -> float:
    return float(np.linalg.norm(ours - ref) / np.linalg.norm(ref))


@pytest.fixture(scope="module", params=sorted(ARMS))
def arm(request: pytest.FixtureRequest) -> tuple[str, Manipulator]:
    return request.param, _load(request.param)


def _states(robot: Manipulator, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    lo, hi = robot.joint_limits.T
    q = rng.uniform(lo, hi, (N_STATES, robot.n_joints))
    v = robot.velocity_limits
    dq = rng.uniform(-v, v, (N_STATES, robot.n_joints))
    tau = rng.normal(size=(N_STATES, robot.n_joints)) * 5.0
    return q, dq, tau


def test_loads_with_the_expected_joints(arm: tuple[str, Manipulator]) -> None:
    name, robot = arm
    ref = _reference(name)
    assert robot.joint_names == [str(s) for s in list(ref.names)[1:]]
    assert robot.n_joints == ref.nv == {"ur5-forearm": 3, "ur5": 6, "kinova": 6}.get(name, 7)


def test_mass_matrix_is_symmetric_positive_definite(arm: tuple[str, Manipulator]) -> None:
    _, robot = arm
    for q in _states(robot, 1)[0]:
        m = robot.mass_matrix(q)
        np.testing.assert_array_equal(m, m.T)
        np.linalg.cholesky(m)  # raises unless positive definite
        assert np.linalg.eigvalsh(m)[0] > 0


def test_dynamics_agree_with_pinocchio_of_the_same_file(arm: tuple[str, Manipulator]) -> None:
    name, robot = arm
    ref = _reference(name)
    data = ref.createData()
    worst = 0.0
    for q, dq, tau in zip(*_states(robot, 2), strict=True):
        qp = _config(ref, q)
        m_ref = pin.crba(ref, data, qp)
        m_ref = np.triu(m_ref) + np.triu(m_ref, 1).T
        ddq = pin.aba(ref, data, qp, dq, tau).copy()
        pairs = [
            (robot.mass_matrix(q), m_ref),
            (robot.gravity_torque(q), pin.computeGeneralizedGravity(ref, data, qp)),
            (robot.coriolis_matrix(q, dq), pin.computeCoriolisMatrix(ref, data, qp, dq)),
            (robot.inverse_dynamics(q, dq, ddq), pin.rnea(ref, data, qp, dq, ddq)),
            (robot.forward_dynamics(q, dq, tau), ddq),
        ]
        worst = max(worst, *(_rel(a, np.array(b)) for a, b in pairs))
    assert worst <= RTOL, f"{name}: largest relative difference {worst:.3g}"


def test_idc_tracks_a_move_in_closed_loop(arm: tuple[str, Manipulator]) -> None:
    name, robot = arm
    lo, hi = robot.joint_limits.T
    mid = 0.5 * (lo + hi)
    reference = Quintic(mid, mid + 0.2 * (hi - mid), duration=0.6, t_start=0.1)
    # The move is faster than some stated joint speeds (the Kinova's joint 1: 0.63 rad/s); this
    # test checks tracking on the exact model, the limits are tested in test_bounds.py.
    result = simulate(
        Plant(robot),
        InverseDynamicControl(robot),
        reference,
        duration=1.5,
        log_signals=False,
        limit_margin=None,
    )
    assert np.all(np.isfinite(result.q))
    # A perfect model: the error is the sampling's (torque held 1 ms while q̈_d moves), measured
    # at most 0.9 % of the move during it and 2.2e-5 rad 0.8 s after it, with kp = 100, kv = 20.
    move = np.abs(reference.goal - reference.start)
    worst = float((np.abs(result.error).max(axis=0) / move).max())
    assert worst < 0.02, f"{name}: max |e| = {worst:.3g} of the move"
    np.testing.assert_allclose(result.q[-1], reference.goal, rtol=0, atol=1e-4)


# -- locking and tips on the Panda and the UR5 -----------------------------------------------
def test_locking_the_fingers_is_the_tip_at_the_hand_with_another_tool() -> None:
    path = _urdf("panda_description/urdf/panda.urdf")
    tip = _load("panda")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ModelWarning)
        locked = from_urdf(path, lock_joints=dict.fromkeys(FINGERS, 0.0))
    for q, dq, _ in zip(*_states(tip, 3), strict=True):
        np.testing.assert_allclose(locked.mass_matrix(q), tip.mass_matrix(q), rtol=0, atol=1e-14)
        np.testing.assert_allclose(
            locked.nonlinear_effects(q, dq), tip.nonlinear_effects(q, dq), rtol=1e-13, atol=1e-13
        )
    # The tool: the tip link, or (without a tip) the only fixed leaf after joint 7, the TCP.
    ref = pin.buildModelFromUrdf(str(path))
    for robot, frame in ((tip, "panda_hand"), (locked, "panda_hand_tcp")):
        want = ref.frames[ref.getFrameId(frame)].placement
        assert ref.frames[ref.getFrameId(frame)].parentJoint == ref.getJointId("panda_joint7")
        np.testing.assert_allclose(robot.tool_placement.homogeneous, want.homogeneous, atol=1e-15)
    # Open fingers are another rigid load: M changes (the fingers move apart along ±y).
    q = _states(tip, 4)[0][0]
    assert np.abs(_load("panda-open").mass_matrix(q) - tip.mass_matrix(q)).max() > 1e-6


def test_tip_link_keeps_the_chain_and_locks_what_is_below() -> None:
    forearm = _load("ur5-forearm")
    assert forearm.joint_names == ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"]
    # The same as locking the wrist of the whole arm (a second path through the Manipulator).
    wrist_locked = _load("ur5").with_locked_joints(dict.fromkeys(WRIST, 0.0))
    for q, dq, _ in zip(*_states(forearm, 5), strict=True):
        np.testing.assert_allclose(
            wrist_locked.mass_matrix(q), forearm.mass_matrix(q), rtol=0, atol=1e-13
        )
        np.testing.assert_allclose(
            wrist_locked.nonlinear_effects(q, dq), forearm.nonlinear_effects(q, dq), atol=1e-12
        )


def test_perturbing_a_locked_arm_scales_every_link_of_the_file() -> None:
    """Mass ×1.3 on the Panda with open fingers = Pinocchio's model of the file with every
    body ×1.3, then locked at the same finger opening."""
    robot = _load("panda-open").perturbed(mass_scale=1.3)
    full = pin.buildModelFromUrdf(str(_urdf("panda_description/urdf/panda.urdf")))
    for i in range(1, full.njoints):
        old = full.inertias[i]
        full.inertias[i] = pin.Inertia(1.3 * old.mass, old.lever, old.inertia)
    q_lock = pin.neutral(full)
    ids = [full.getJointId(j) for j in FINGERS]
    for jid in ids:
        q_lock[full.idx_qs[jid]] = 0.03
    ref = pin.buildReducedModel(full, ids, q_lock)
    data = ref.createData()
    for q in _states(robot, 6)[0]:
        g = pin.computeGeneralizedGravity(ref, data, q)
        assert _rel(robot.gravity_torque(q), g) <= RTOL


def test_one_warning_per_file_names_what_is_ignored() -> None:
    path = _urdf("panda_description/urdf/panda.urdf")
    text = path.read_text(encoding="utf-8")
    meshes, packages = len(re.findall(r"<mesh\b", text)), text.count('"package://')
    assert meshes > 10
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        from_urdf(path, tip_link="panda_hand")
    ours = [w for w in caught if issubclass(w.category, ModelWarning)]
    assert len(ours) == 1
    message = str(ours[0].message)
    assert f"ignored {meshes} <mesh> and {packages} package:// reference(s)" in message
    assert str(path) in message


def test_the_panda_as_published_is_refused_with_the_way_out() -> None:
    path = _urdf("panda_description/urdf/panda.urdf")
    with pytest.raises(Exception, match=r"link 'panda_hand' branches.*") as info:
        from_urdf(path)
    message = str(info.value)
    for hint in (*FINGERS, "tip_link='panda_hand'", "lock_joints={"):
        assert hint in message
    # Locking only the mimicking finger would silently break its coupling to the other.
    with pytest.raises(
        Exception, match=r"'panda_finger_joint2' mimics joint 'panda_finger_joint1'"
    ):
        from_urdf(path, lock_joints={"panda_finger_joint2": 0.0})
    with pytest.raises(JointLockError, match=r"lock_joints\['wrist'\].*'panda_joint1'") as bad:
        from_urdf(path, lock_joints={"wrist": 0.0})
    assert bad.value.joint == "wrist"


# -- the command line and experiment files ---------------------------------------------------
def test_cli_simulates_the_panda_cut_at_its_hand(tmp_path: pathlib.Path) -> None:
    path = _urdf("panda_description/urdf/panda.urdf")
    robot = _load("panda")
    mid = 0.5 * robot.joint_limits.sum(axis=1)
    out = tmp_path / "panda"
    args = ["simulate", "--robot", str(path), "--controller", "idc", "--reference", "quintic"]
    args += ["--start", ",".join(map(str, mid)), "--goal", ",".join(map(str, mid + 0.1))]
    args += ["--move-time", "0.2", "--duration", "0.3", "--out", str(out), "--no-progress"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ModelWarning)
        assert cli.main([*args, "--tip", "panda_hand"]) == 0
        settings = json.loads((out / "settings.json").read_text())
        assert settings["tip"] == "panda_hand"
        assert json.loads((out / "metrics.json").read_text())["n_joints"] == 7
        lock = [x for j in FINGERS for x in ("--lock", f"{j}=0.02")]
        assert cli.main([*args, *lock, "--replace"]) == 0
        assert json.loads((out / "settings.json").read_text())["lock"] == [
            f"{j}=0.02" for j in FINGERS
        ]


@pytest.mark.parametrize(
    ("extra", "shown"),
    [
        (["--lock", "elbow=0"], r"--lock elbow=0\.0: 'elbow' is not a joint of .*'panda_joint1'"),
        (["--lock", "panda_joint4=0"], r"--lock panda_joint4=0\.0: 0 rad is outside"),
        (["--lock", "panda_joint4"], r"--lock: expected JOINT=VALUE"),
        (["--tip", "hand"], r"--tip: 'hand' is not a link of .*'panda_hand'"),
        (["--tip", "panda_hand", "--friction", "puma"], r"--friction puma: only for the PUMA"),
        ([], r"branches into 2 chains"),
    ],
)
@pytest.mark.filterwarnings("ignore::armcontrol.errors.ModelWarning")
def test_cli_names_the_option(
    extra: list[str], shown: str, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _urdf("panda_description/urdf/panda.urdf")
    assert cli.main(["simulate", "--robot", str(path), *extra, "--no-progress"]) == 2
    assert re.search(shown, capsys.readouterr().err)


def _paper_with(extra: str, robot: str = "puma560") -> str:
    text = paper_experiment_path().read_text(encoding="utf-8")
    start = text.index("# AIDLC's inverse-dynamic-like part")
    end = text.index("# How the paper's claims are judged")
    text = (text[:start] + text[end:]).replace("evaluations = 12", "evaluations = 2")
    text = text.replace("friction_scale = 0.5", "friction_scale = 0.0")
    text = text.replace('robot = "puma560-3dof"', f'robot = "{robot}"')
    return text.replace("\n[reference]", f"{extra}\n[reference]", 1)


_WRIST_LOCK = "\n[experiment.lock]\njoint4 = 0.0\njoint5 = 0.0\njoint6 = 0.0\n"


def test_experiment_file_locks_the_robot_in_every_run(tmp_path: pathlib.Path) -> None:
    """The 6-joint PUMA with joints 4-6 locked in [experiment.lock]: the plan's runs carry the
    lock to the worker, whose run has the numbers of the shipped 3-joint PUMA."""
    path = tmp_path / "locked.toml"
    path.write_text(_paper_with(_WRIST_LOCK))
    defn = load_experiment(path)
    assert defn.robot_lock == (("joint4", 0.0), ("joint5", 0.0), ("joint6", 0.0))
    nominal = validate_experiment(defn)
    assert nominal.n_joints == 3
    planner = _Planner(defn, make_design(defn, nominal), nominal, 0.1, tmp_path)
    task = planner.task("run", "idc", {}, defn.scenarios[0], tuned={"kp": 400.0, "kv": 40.0})
    assert (task.robot, task.robot_lock) == ("puma560", defn.robot_lock)
    locked = execute(task)
    shipped = execute(dataclasses.replace(task, robot="puma560-3dof", robot_lock=()))
    assert isinstance(locked, RunOutput) and isinstance(shipped, RunOutput)
    assert locked.completed and locked.metrics["n_joints"] == 3
    assert locked.metrics["total"] == pytest.approx(shipped.metrics["total"], rel=1e-12)


def test_the_lock_reaches_the_tuning_and_the_seed_batches(tmp_path: pathlib.Path) -> None:
    """The other two kinds of work a plan sends to a worker, a tuning and a run over many noise
    seeds, carry the lock too: on the locked 6-joint PUMA they give the 3-joint PUMA's numbers."""
    path = tmp_path / "locked.toml"
    path.write_text(_paper_with(_WRIST_LOCK))
    defn = load_experiment(path)
    nominal = validate_experiment(defn)
    planner = _Planner(defn, make_design(defn, nominal), nominal, 0.05, tmp_path)
    planner.add_tuning("idc")
    tune = planner.nodes["tuned/idc"].build({})
    assert tune.robot_lock == defn.robot_lock
    # a shorter tuning, with the designs of its settings (the main process draws them)
    designs = stage_designs(len(tune.space), 3, 0, tune.seed, tune.sampler)
    tune = dataclasses.replace(tune, evaluations=3, refine_evaluations=0, designs=designs)
    noisy = next(s for s in defn.scenarios if s.disturbance)
    seeds = planner.task("seeds", "idc", {}, noisy, tuned={"kp": 400.0, "kv": 40.0}, seeds=(1, 2))
    for task in (tune, seeds):
        locked = execute(task)
        shipped = execute(dataclasses.replace(task, robot="puma560-3dof", robot_lock=()))
        if task is tune:
            assert locked.best_params == shipped.best_params
            assert locked.best_objective == pytest.approx(shipped.best_objective, rel=1e-12)
        else:
            assert locked.completed == shipped.completed == [True, True]
            np.testing.assert_allclose(locked.totals["iae"], shipped.totals["iae"], rtol=1e-12)


@pytest.mark.parametrize(
    ("extra", "key", "why"),
    [
        ("\n[experiment.lock]\njoint9 = 0.0\n", "experiment.lock.joint9", "'joint1', 'joint2'"),
        ('\n[experiment.lock]\njoint4 = "up"\n', "experiment.lock.joint4", "must be a number"),
        ("\n[experiment.lock]\njoint2 = 9.0\n", "experiment.lock.joint2", "outside the joint's"),
        ('\ntip_link = "link3"\n', "experiment.tip_link", "serial chain"),
        (_WRIST_LOCK + "#friction", "plants.nominal.friction_scale", "unlocked arm"),
        ('\ntip = "link3"\n', "experiment.tip", "unknown key; allowed here: .*tip_link"),
    ],
)
def test_experiment_file_lock_errors_name_the_dotted_key(
    tmp_path: pathlib.Path, extra: str, key: str, why: str
) -> None:
    path = tmp_path / "bad.toml"
    # tip_link/tip are keys of [experiment]: put them right after its first line
    text = _paper_with("" if "[experiment.lock]" not in extra else extra.split("#")[0])
    if extra.endswith("#friction"):
        text = text.replace("friction_scale = 0.0", "friction_scale = 0.5", 1)
    if "[experiment.lock]" not in extra:
        text = text.replace("[experiment]\n", "[experiment]" + extra, 1)
    path.write_text(text)
    with pytest.raises(ExperimentFileError, match=rf"bad\.toml: key '{re.escape(key)}': .*{why}"):
        load_experiment(path)
