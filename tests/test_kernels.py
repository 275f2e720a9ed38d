"""Tests of armcontrol.models.kernels (Numba rigid-body dynamics) against Pinocchio.

Pinocchio is the independent truth: every kernel (crba, rnea, aba, gravity, nonlinear effects,
Coriolis matrix, Slotine–Li product) is compared with it at many random states on every
shipped robot, on robots from example-robot-data (UR5, Panda with locked fingers) and on a
random chain exercising prismatic joints, unaligned/negative axes, armature and an oblique
gravity. Tolerance: ‖ours − pin‖ ≤ 1e-10 (1 + ‖pin‖).
"""

from __future__ import annotations

import importlib.metadata
import pathlib
import re
from collections.abc import Callable

import numpy as np
import pinocchio as pin
import pytest

from armcontrol.errors import InvalidParameterError, InvalidTypeError, ModelError
from armcontrol.models import ROBOTS, Manipulator
from armcontrol.models import kernels as K
from armcontrol.models.joints import joint_axis

N_STATES = 1000
N_DIRECT = 50
RTOL = 1e-10


def rel_err(ours: np.ndarray, ref: np.ndarray) -> float:
    return float(np.linalg.norm(ours - ref) / (1.0 + np.linalg.norm(ref)))


def sym(m: np.ndarray) -> np.ndarray:
    """Pinocchio's crba may fill only the upper triangle."""
    return np.triu(m) + np.triu(m, 1).T


# --------------------------------------------------------------------------------------------
# robots
# --------------------------------------------------------------------------------------------
_ERD_URDF = {
    "ur5": "ur_description/urdf/ur5_robot.urdf",
    "panda": "panda_description/urdf/panda.urdf",
}


def _erd_model(name: str) -> pin.Model:
    """A model from example-robot-data: its Python loader if installed, else its URDF.

    (example-robot-data >= 6 ships the loaders separately, as example-robot-data-loaders.)
    """
    try:
        import example_robot_data  # type: ignore[import-not-found]
    except ImportError:
        pass
    else:
        return example_robot_data.load(name).model
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed")
    path = pathlib.Path(
        str(dist.locate_file(f"cmeel.prefix/share/example-robot-data/robots/{_ERD_URDF[name]}"))
    )
    if not path.is_file():
        pytest.skip(f"example-robot-data has no {_ERD_URDF[name]}")
    return pin.buildModelFromUrdf(str(path))


def _ur5() -> Manipulator:
    return Manipulator(_erd_model("ur5"), "ur5")


def _panda() -> Manipulator:
    full = _erd_model("panda")
    fingers = [i for i in range(1, full.njoints) if "finger" in full.names[i]]
    model = pin.buildReducedModel(full, fingers, pin.neutral(full))
    try:
        K.pack_kinematics(model)
    except ModelError as exc:
        pytest.skip(f"panda with locked fingers is not a serial chain: {exc}")
    limits = np.column_stack([model.lowerPositionLimit, model.upperPositionLimit])
    return Manipulator(model, "panda", joint_limits=limits)


def random_inertia(rng: np.random.Generator) -> pin.Inertia:
    """A random rigid body (every Manipulator refuses one that is not): second moments
    s_k = ∫ x_k² dm ≥ 0 about random principal axes give moments that satisfy A + B ≥ C."""
    s = rng.uniform(0.01, 0.5, 3)
    tensor = np.diag([s[1] + s[2], s[0] + s[2], s[0] + s[1]])
    rot = pin.exp3(rng.normal(size=3))
    return pin.Inertia(rng.uniform(0.5, 5.0), rng.normal(size=3) * 0.2, rot @ tensor @ rot.T)


def random_chain(seed: int = 7) -> Manipulator:
    """Revolute and prismatic joints about aligned, negative and oblique axes; random
    placements and inertias; armature; oblique gravity."""
    rng = np.random.default_rng(seed)
    oblique = rng.normal(size=3)
    oblique /= np.linalg.norm(oblique)
    joints = [
        pin.JointModelRZ(),
        pin.JointModelRevoluteUnaligned(np.array([0.0, 0.0, -1.0])),
        pin.JointModelRX(),
        pin.JointModelPrismaticUnaligned(oblique),
        pin.JointModelRevoluteUnaligned(np.array([-1.0, 0.0, 0.0])),
        pin.JointModelRY(),
        pin.JointModelPZ(),
        pin.JointModelRevoluteUnaligned(oblique),
        pin.JointModelRevoluteUnaligned(np.array([0.0, -1.0, 0.0])),
    ]
    model = pin.Model()
    parent = 0
    for k, joint in enumerate(joints):
        placement = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3) * 0.3)
        parent = model.addJoint(parent, joint, placement, f"j{k + 1}")
        model.appendBodyToJoint(parent, random_inertia(rng), pin.SE3.Identity())
    model.armature = rng.uniform(0.0, 0.3, len(joints))
    model.gravity = pin.Motion(np.array([1.0, -2.0, -9.0]), np.zeros(3))
    model.name = "random-chain"
    return Manipulator(model, "random-chain")


#: Every robot the kernels are checked on: the shipped registry (iterated, not hand-listed)
#: plus external and synthetic chains.
ROBOT_CASES: dict[str, Callable[[], Manipulator]] = {
    **ROBOTS,
    "ur5": _ur5,
    "panda": _panda,
    "random-chain": random_chain,
}


@pytest.fixture(scope="module", params=list(ROBOT_CASES))
def robot(request: pytest.FixtureRequest) -> Manipulator:
    return ROBOT_CASES[request.param]()


def states(robot: Manipulator, rng: np.random.Generator, count: int) -> tuple[np.ndarray, ...]:
    """q in the joint limits, q̇ within ±velocity_limits, q̈ and τ of realistic size."""
    n = robot.n_joints
    lo, hi = robot.joint_limits[:, 0], robot.joint_limits[:, 1]
    q = rng.uniform(lo, hi, size=(count, n))
    dq = rng.uniform(-1.0, 1.0, size=(count, n)) * robot.velocity_limits
    ddq = rng.uniform(-5.0, 5.0, size=(count, n))
    tau = rng.normal(size=(count, n)) * (1.0 + np.abs(robot.gravity_torque(q[0])))
    return q, dq, ddq, tau


# --------------------------------------------------------------------------------------------
# packed format
# --------------------------------------------------------------------------------------------
def test_packed_format(robot):
    """Each joint re-expressed about its frame's z axis: kin holds Q_{i−1}ᵀ R_i Q_i and
    Q_{i−1}ᵀ p_i, inert the lumped parameters in the turned frame (Q_i = joint_frame)."""
    pm = robot.pinocchio_model
    n = robot.n_joints
    kin = K.pack_kinematics(pm)
    inert = K.pack_inertials(pm)
    assert kin.shape == (n, K.KIN_COLS) == (n, 13)
    assert inert.shape == (n, K.INERT_COLS) == (n, 11)
    assert K.WORK_SHAPE(n) == (n, K.WORK_COLS)
    parent = np.eye(3)
    for i in range(1, n + 1):
        row, body = kin[i - 1], pm.inertias[i]
        kind, axis = joint_axis(pm, i)
        frame = K.joint_frame(axis)
        np.testing.assert_allclose(frame.T @ frame, np.eye(3), atol=1e-15)
        assert np.linalg.det(frame) > 0.0
        np.testing.assert_allclose(frame[:, 2], axis, atol=1e-15)
        if np.count_nonzero(axis) == 1:  # along ±x, ±y, ±z: exact, entries 0 and ±1
            assert set(np.abs(frame).ravel()) <= {0.0, 1.0}
        assert row[0] == (0.0 if kind == "revolute" else 1.0)
        placement = pm.jointPlacements[i]
        np.testing.assert_allclose(
            row[1:10].reshape(3, 3), parent.T @ placement.rotation @ frame, atol=1e-15
        )
        np.testing.assert_allclose(row[10:13], parent.T @ placement.translation, atol=1e-15)
        c = frame.T @ body.lever
        i_o = frame.T @ body.inertia @ frame + body.mass * (c @ c * np.eye(3) - np.outer(c, c))
        expect = [body.mass, *(body.mass * c), *i_o[0], *i_o[1, 1:], i_o[2, 2]]
        np.testing.assert_allclose(inert[i - 1, :10], expect, rtol=1e-14, atol=1e-15)
        assert inert[i - 1, 10] == pm.armature[i - 1]
        parent = frame


def test_joint_frame_turns_z_onto_the_axis():
    rng = np.random.default_rng(2)
    axes = [*np.eye(3), *(-np.eye(3)), *rng.normal(size=(20, 3)), [0.0, 1e-9, -1.0]]
    for axis in axes:
        axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
        frame = K.joint_frame(axis)
        np.testing.assert_allclose(frame @ [0.0, 0.0, 1.0], axis, atol=1e-15)
        np.testing.assert_allclose(frame.T @ frame, np.eye(3), atol=1e-15)
        assert np.linalg.det(frame) > 0.0
    np.testing.assert_array_equal(K.joint_frame([0.0, 0.0, 1.0]), np.eye(3))


# --------------------------------------------------------------------------------------------
# against Pinocchio at many states
# --------------------------------------------------------------------------------------------
def test_batch_against_pinocchio(robot):
    """N_STATES states at once: one plant replicated N_STATES times in a ChainDynamics."""
    pm = robot.pinocchio_model
    data = pm.createData()
    rng = np.random.default_rng(11)
    q, dq, ddq, tau = states(robot, rng, N_STATES)
    dq_r = rng.uniform(-1.0, 1.0, size=q.shape) * robot.velocity_limits
    inert = np.broadcast_to(K.pack_inertials(pm), (N_STATES, robot.n_joints, K.INERT_COLS))
    dyn = K.ChainDynamics(K.pack_kinematics(pm), inert, robot.gravity)
    assert (dyn.n_plants, dyn.n_joints) == (N_STATES, robot.n_joints)
    ours = {
        "M": dyn.mass_matrix(q),
        "rnea": dyn.inverse_dynamics(q, dq, ddq),
        "aba": dyn.forward_dynamics(q, dq, tau),
        "G": dyn.gravity_torque(q),
        "N": dyn.nonlinear_effects(q, dq),
        "C": dyn.coriolis_matrix(q, dq),
        "slotine_li": dyn.slotine_li(q, dq, dq_r, ddq),
    }
    worst = dict.fromkeys(ours, 0.0)
    for k in range(N_STATES):
        M = sym(pin.crba(pm, data, q[k]))
        C = pin.computeCoriolisMatrix(pm, data, q[k], dq[k]).copy()
        G = pin.computeGeneralizedGravity(pm, data, q[k]).copy()
        ref = {
            "M": M,
            "rnea": pin.rnea(pm, data, q[k], dq[k], ddq[k]).copy(),
            "aba": pin.aba(pm, data, q[k], dq[k], tau[k]).copy(),
            "G": G,
            "N": pin.nonLinearEffects(pm, data, q[k], dq[k]).copy(),
            "C": C,
            "slotine_li": M @ ddq[k] + C @ dq_r[k] + G,
        }
        for key, value in ref.items():
            worst[key] = max(worst[key], rel_err(ours[key][k], value))
    bad = {key: err for key, err in worst.items() if not err <= RTOL}
    assert not bad, f"{robot.name}: relative errors above {RTOL}: {bad} (all: {worst})"


def test_direct_kernels_against_pinocchio(robot):
    """The njit kernels called directly, one state at a time (with_gravity bool and 0/1)."""
    pm = robot.pinocchio_model
    data = pm.createData()
    n = robot.n_joints
    kin, inert, g = K.pack_kinematics(pm), K.pack_inertials(pm), robot.gravity
    work = np.full(K.WORK_SHAPE(n), np.nan)  # content on entry must not matter
    out, mat = np.empty(n), np.empty((n, n))
    rng = np.random.default_rng(5)
    q, dq, ddq, tau = states(robot, rng, N_DIRECT)
    for k in range(N_DIRECT):
        K.rnea(kin, inert, g, q[k], dq[k], ddq[k], True, work, out)
        assert rel_err(out, pin.rnea(pm, data, q[k], dq[k], ddq[k])) <= RTOL
        K.rnea(kin, inert, g, q[k], dq[k], ddq[k], 0.0, work, out)
        M = sym(pin.crba(pm, data, q[k]))
        C = pin.computeCoriolisMatrix(pm, data, q[k], dq[k]).copy()
        assert rel_err(out, M @ ddq[k] + C @ dq[k]) <= RTOL
        K.rnea(kin, inert, g, q[k], dq[k], ddq[k], 1.0, work, out)
        assert rel_err(out, pin.rnea(pm, data, q[k], dq[k], ddq[k])) <= RTOL
        K.aba(kin, inert, g, q[k], dq[k], tau[k], work, out)
        assert rel_err(out, pin.aba(pm, data, q[k], dq[k], tau[k])) <= RTOL
        K.crba(kin, inert, q[k], work, mat)
        assert rel_err(mat, M) <= RTOL
        K.coriolis(kin, inert, q[k], dq[k], work, mat)
        assert rel_err(mat, C) <= RTOL
        G = pin.computeGeneralizedGravity(pm, data, q[k])
        K.slotine_li(kin, inert, g, q[k], dq[k], tau[k], ddq[k], work, out)
        assert rel_err(out, M @ ddq[k] + C @ tau[k] + G) <= RTOL
    K.coriolis(kin, inert, q[0], np.zeros(n), work, mat)
    np.testing.assert_array_equal(mat, 0.0)


def test_polarisation_identity_in_pinocchio(robot):
    """Pinocchio's own C(q, a) b equals Q((a+b)/2) − Q((a−b)/2), Q(v) = rnea(q, v, 0) − G(q):
    the identity the Coriolis and Slotine–Li kernels rely on (independent of them)."""
    pm = robot.pinocchio_model
    data = pm.createData()
    rng = np.random.default_rng(3)
    q, a, _, b = states(robot, rng, 20)
    zero = np.zeros(robot.n_joints)
    for k in range(20):
        G = pin.computeGeneralizedGravity(pm, data, q[k]).copy()

        def quad(v: np.ndarray, k: int = k, G: np.ndarray = G) -> np.ndarray:
            return pin.rnea(pm, data, q[k], v, zero) - G

        C = pin.computeCoriolisMatrix(pm, data, q[k], a[k]).copy()
        polar = quad(0.5 * (a[k] + b[k])) - quad(0.5 * (a[k] - b[k]))
        assert rel_err(polar, C @ b[k]) <= RTOL


# --------------------------------------------------------------------------------------------
# structural properties
# --------------------------------------------------------------------------------------------
def test_round_trip_and_mass_matrix_spd(robot):
    rng = np.random.default_rng(17)
    q, dq, ddq, _ = states(robot, rng, 200)
    inert = np.broadcast_to(K.pack_inertials(robot.pinocchio_model), (200, robot.n_joints, 11))
    dyn = K.ChainDynamics(K.pack_kinematics(robot.pinocchio_model), inert, robot.gravity)
    tau = dyn.inverse_dynamics(q, dq, ddq)
    back = dyn.forward_dynamics(q, dq, tau)
    err = np.linalg.norm(back - ddq, axis=1) / (1.0 + np.linalg.norm(ddq, axis=1))
    assert np.max(err) <= 1e-9
    M = dyn.mass_matrix(q)
    np.testing.assert_array_equal(M, np.swapaxes(M, 1, 2))
    assert np.all(np.linalg.eigvalsh(M)[:, 0] > 0.0)


# --------------------------------------------------------------------------------------------
# a batch of different plants
# --------------------------------------------------------------------------------------------
def _plants(robot: Manipulator) -> list[Manipulator]:
    n = robot.n_joints
    rng = np.random.default_rng(23)
    return [
        robot,
        robot.perturbed(mass_scale=1.3, inertia_scale=0.7),
        robot.perturbed(mass_scale=rng.uniform(0.6, 1.4, n), inertia_scale=rng.uniform(0.5, 2, n)),
        robot.perturbed(payload_mass=2.5),
        robot.perturbed(mass_scale=0.8, payload_mass=0.7, payload_com=(0.05, -0.02, 0.1)),
        robot.with_rotor_inertia(rng.uniform(0.1, 1.5, n)),
    ]


@pytest.mark.parametrize("name", list(ROBOTS))
def test_batch_of_perturbed_plants(name):
    plants = _plants(ROBOTS[name]())
    dyn = K.ChainDynamics.from_models(plants)
    B, n = len(plants), plants[0].n_joints
    assert (dyn.n_plants, dyn.n_joints) == (B, n)
    assert dyn.inert.shape == (B, n, 11) and dyn.kin.shape == (n, 13)
    rng = np.random.default_rng(29)
    for _ in range(5):
        q, dq, ddq, tau = states(plants[0], rng, B)
        dq_r = rng.normal(size=(B, n))
        got = {
            "M": dyn.mass_matrix(q),
            "rnea": dyn.inverse_dynamics(q, dq, ddq),
            "aba": dyn.forward_dynamics(q, dq, tau),
            "G": dyn.gravity_torque(q),
            "N": dyn.nonlinear_effects(q, dq),
            "C": dyn.coriolis_matrix(q, dq),
            "slotine_li": dyn.slotine_li(q, dq, dq_r, ddq),
            # one (n,) state broadcast to every plant
            "M0": dyn.mass_matrix(q[0]),
            "aba0": dyn.forward_dynamics(q[0], dq[0], tau[0]),
        }
        for b, plant in enumerate(plants):
            pm = plant.pinocchio_model
            data = pm.createData()
            M = sym(pin.crba(pm, data, q[b]))
            C = pin.computeCoriolisMatrix(pm, data, q[b], dq[b]).copy()
            G = pin.computeGeneralizedGravity(pm, data, q[b]).copy()
            ref = {
                "M": M,
                "rnea": pin.rnea(pm, data, q[b], dq[b], ddq[b]).copy(),
                "aba": pin.aba(pm, data, q[b], dq[b], tau[b]).copy(),
                "G": G,
                "N": pin.nonLinearEffects(pm, data, q[b], dq[b]).copy(),
                "C": C,
                "slotine_li": M @ ddq[b] + C @ dq_r[b] + G,
                "M0": sym(pin.crba(pm, data, q[0])),
                "aba0": pin.aba(pm, data, q[0], dq[0], tau[0]).copy(),
            }
            for key, value in ref.items():
                assert rel_err(got[key][b], value) <= RTOL, (name, b, key)
    # the plants really differ
    M = dyn.mass_matrix(plants[0].poses.get("ready", np.zeros(n)))
    assert all(not np.allclose(M[0], M[b]) for b in range(1, B))


def test_from_model_is_one_plant():
    robot = ROBOTS["two-link"]()
    dyn = K.ChainDynamics.from_model(robot)
    assert (dyn.n_plants, dyn.n_joints) == (1, 2)
    q = np.array([0.3, -0.4])
    np.testing.assert_allclose(dyn.mass_matrix(q)[0], robot.mass_matrix(q), rtol=1e-12)
    assert "n_plants=1" in repr(dyn)


def test_one_plant_takes_many_states():
    robot = ROBOTS["puma560-3dof"]()
    pm = robot.pinocchio_model
    data = pm.createData()
    dyn = K.ChainDynamics.from_model(robot)
    q, dq, _, tau = states(robot, np.random.default_rng(31), 7)
    got = dyn.forward_dynamics(q, dq[0], tau)  # (S, n) mixed with (n,)
    assert got.shape == (7, 3)
    for k in range(7):
        assert rel_err(got[k], pin.aba(pm, data, q[k], dq[0], tau[k])) <= RTOL
    assert dyn.mass_matrix(q).shape == (7, 3, 3)
    with pytest.raises(InvalidParameterError, match="same shape"):
        dyn.inverse_dynamics(q, dq[:5], tau)


# --------------------------------------------------------------------------------------------
# refusals
# --------------------------------------------------------------------------------------------
def _with_model(robot: Manipulator, edit: Callable[[pin.Model], None], name: str) -> Manipulator:
    model = robot.pinocchio_model.copy()
    edit(model)
    return Manipulator(model, name)


def test_from_models_refuses_different_kinematics_naming_the_joint():
    puma = ROBOTS["puma560"]()
    pm = puma.pinocchio_model
    third = str(pm.names[3])

    def move(model: pin.Model) -> None:
        placement = model.jointPlacements[3].copy()
        placement.translation = placement.translation + np.array([0.0, 0.0, 1e-6])
        model.jointPlacements[3] = placement

    with pytest.raises(ModelError, match=rf"bent.*{re.escape(repr(third))}"):
        K.ChainDynamics.from_models([puma, _with_model(puma, move, "bent")])

    def turn(model: pin.Model) -> None:
        placement = model.jointPlacements[5].copy()
        placement.rotation = placement.rotation @ pin.exp3(np.array([1e-6, 0.0, 0.0]))
        model.jointPlacements[5] = placement

    with pytest.raises(ModelError, match=rf"{re.escape(repr(str(pm.names[5])))}.*rotation"):
        K.ChainDynamics.from_models(
            [puma, puma.perturbed(mass_scale=2.0), _with_model(puma, turn, "t")]
        )

    def heavier_world(model: pin.Model) -> None:
        model.gravity = pin.Motion(np.array([0.0, 0.0, -9.80]), np.zeros(3))

    with pytest.raises(ModelError, match="gravity"):
        K.ChainDynamics.from_models([puma, _with_model(puma, heavier_world, "moon")])
    with pytest.raises(ModelError, match="joints"):
        K.ChainDynamics.from_models([puma, ROBOTS["puma560-3dof"]()])


def test_from_models_refuses_other_joint_axis_and_type():
    def chain(joint: pin.JointModel) -> Manipulator:
        rng = np.random.default_rng(5)
        model = pin.Model()
        j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "first")
        model.appendBodyToJoint(j1, random_inertia(rng), pin.SE3.Identity())
        j2 = model.addJoint(j1, joint, pin.SE3(np.eye(3), np.array([0.3, 0, 0])), "second")
        model.appendBodyToJoint(j2, random_inertia(rng), pin.SE3.Identity())
        return Manipulator(model, f"arm-{joint.shortname()}")

    with pytest.raises(ModelError, match=r"'second'.*axis"):
        K.ChainDynamics.from_models([chain(pin.JointModelRZ()), chain(pin.JointModelRY())])
    with pytest.raises(ModelError, match=r"'second'.*type"):
        K.ChainDynamics.from_models([chain(pin.JointModelRZ()), chain(pin.JointModelPZ())])


def test_from_models_refuses_branched_model():
    model = pin.Model()
    rng = np.random.default_rng(6)
    for name in ("left", "right"):
        j = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), name)
        model.appendBodyToJoint(j, random_inertia(rng), pin.SE3.Identity())
    with pytest.raises(ModelError, match="serial"):
        K.ChainDynamics.from_model(Manipulator(model, "tree"))
    with pytest.raises(ModelError, match="serial"):
        K.pack_kinematics(model)


def test_from_models_refuses_non_models():
    with pytest.raises(InvalidParameterError, match="models"):
        K.ChainDynamics.from_models([])
    with pytest.raises(InvalidTypeError, match=r"models\[1\]"):
        K.ChainDynamics.from_models([ROBOTS["two-link"](), "two-link"])


@pytest.fixture(scope="module")
def three_plants() -> K.ChainDynamics:
    robot = ROBOTS["puma560-3dof"]()
    return K.ChainDynamics.from_models([robot, robot.perturbed(payload_mass=1.0), robot])


#: The arguments of each batched ChainDynamics method, in order.
ARGUMENTS = {
    "mass_matrix": ["q"],
    "gravity_torque": ["q"],
    "inverse_dynamics": ["q", "dq", "ddq"],
    "nonlinear_effects": ["q", "dq"],
    "forward_dynamics": ["q", "dq", "tau"],
    "coriolis_matrix": ["q", "dq"],
    "slotine_li": ["q", "dq", "dq_r", "ddq_r"],
}


@pytest.mark.parametrize(
    ("method", "args", "bad"),
    [
        ("mass_matrix", 1, 0),
        ("inverse_dynamics", 3, 1),
        ("inverse_dynamics", 3, 2),
        ("nonlinear_effects", 2, 1),
        ("gravity_torque", 1, 0),
        ("forward_dynamics", 3, 2),
        ("coriolis_matrix", 2, 1),
        ("slotine_li", 4, 3),
    ],
)
def test_bad_shapes_and_values_raise_naming_the_argument(three_plants, method, args, bad):
    names = ARGUMENTS[method]
    fn = getattr(three_plants, method)
    good = [np.zeros(3)] * args
    assert fn(*good).shape[0] == 3
    for value in (np.zeros(4), np.zeros((2, 3)), np.zeros((3, 3, 1)), [0.0, np.nan, 0.0], "x"):
        argv = list(good)
        argv[bad] = value
        with pytest.raises(InvalidParameterError, match=rf"\b{names[bad]}\b"):
            fn(*argv)


def test_constructor_validation():
    pm = ROBOTS["two-link"]().pinocchio_model
    kin, inert = K.pack_kinematics(pm), K.pack_inertials(pm)
    with pytest.raises(InvalidParameterError, match="kin"):
        K.ChainDynamics(kin[:, :12], inert, np.zeros(3))
    with pytest.raises(InvalidParameterError, match="inert"):
        K.ChainDynamics(kin, inert[:1], np.zeros(3))
    with pytest.raises(InvalidParameterError, match="gravity"):
        K.ChainDynamics(kin, inert, np.zeros(2))
    assert K.ChainDynamics(kin, inert, np.zeros(3)).inert.shape == (1, 2, 11)


def test_robot_cases_exercise_the_reexpression():
    """The kernels' checks above cover joints that Pinocchio does not turn about z: the UR5's
    URDF axes (y) and the random chain's (±x, ±y, −z, oblique, prismatic)."""
    for name in ("ur5", "random-chain"):
        pm = ROBOT_CASES[name]().pinocchio_model
        axes = [joint_axis(pm, i)[1] for i in range(1, pm.njoints)]
        assert any(not np.array_equal(a, [0.0, 0.0, 1.0]) for a in axes), name
        kinds = {joint_axis(pm, i)[0] for i in range(1, pm.njoints)}
        assert name != "random-chain" or kinds == {"revolute", "prismatic"}
