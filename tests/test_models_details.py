"""Details of armcontrol.models: full error messages, defaults, exact boundaries, and the
variations of a model (copy, rotor inertia, locked joints, perturbations) against Pinocchio
built by hand."""

from __future__ import annotations

import re

import numpy as np
import pinocchio as pin
import pytest

from armcontrol.errors import (
    InvalidParameterError,
    InvalidTypeError,
    JointLockError,
    JointLockTypeError,
    ModelError,
)
from armcontrol.models import (
    DHLink,
    JointFriction,
    LinkInertial,
    Manipulator,
    dh_transform,
    from_dh,
    load_robot,
    make_inertials_physical,
    puma560,
    puma560_3dof,
    puma560_friction,
    rigid_body_problems,
    to_mjcf,
    to_urdf,
    two_link_arm,
)
from armcontrol.models.joints import joint_axis
from armcontrol.models.kernels import ChainDynamics
from armcontrol.models.manipulator import _crba_fills_lower
from armcontrol.models.robots import (
    PUMA560_COULOMB_MOTOR,
    PUMA560_GEAR_RATIO,
    PUMA560_POSES_DEG,
    PUMA560_VISCOUS_MOTOR,
    TWO_LINK_LENGTHS,
    TWO_LINK_MASSES,
)


def exact(message: str) -> str:
    """A ``match`` pattern for exactly ``message``."""
    return f"^{re.escape(message)}$"


def random_states(robot: Manipulator, count: int, seed: int = 7) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lo, hi = robot.joint_limits[:, 0], robot.joint_limits[:, 1]
    return rng.uniform(lo, hi, size=(count, robot.n_joints))


def same_dynamics(a: Manipulator, b: pin.Model, count: int = 5) -> None:
    """``a`` has the M(q) and G(q) of the Pinocchio model ``b`` (M with b's armature)."""
    data = b.createData()
    for q in random_states(a, count):
        M = pin.crba(b, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        np.testing.assert_allclose(a.mass_matrix(q), M, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(
            a.gravity_torque(q), pin.computeGeneralizedGravity(b, data, q), atol=1e-10
        )


def body(mass: float, inertia: np.ndarray) -> pin.Inertia:
    return pin.Inertia(mass, np.zeros(3), inertia)


def orthogonal_axes_model(i1: float, i2: float, third: bool) -> pin.Model:
    """Joints about x, y (and z) at one point, no body frames: M(0) = diag(i1 + i2, i2[, 0])
    by hand (a sphere of moment i_k on joint k; the third body is a point mass on all axes)."""
    m = pin.Model()
    j1 = m.addJoint(0, pin.JointModelRX(), pin.SE3.Identity(), "jx")
    m.appendBodyToJoint(j1, body(1.0, np.eye(3) * i1), pin.SE3.Identity())
    j2 = m.addJoint(j1, pin.JointModelRY(), pin.SE3.Identity(), "jy")
    m.appendBodyToJoint(j2, body(1.0, np.eye(3) * i2), pin.SE3.Identity())
    if third:
        j3 = m.addJoint(j2, pin.JointModelRZ(), pin.SE3.Identity(), "jz")
        m.appendBodyToJoint(j3, body(1.0, np.zeros((3, 3))), pin.SE3.Identity())
    return m


# --------------------------------------------------------------------------------------------
# JointFriction
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (
            {"viscous": [[1.0], [2.0]], "coulomb_positive": 0.0, "coulomb_negative": 0.0},
            "viscous must have shape (n,), got shape (2, 1)",
        ),
        (
            {"viscous": [1.0, 2.0], "coulomb_positive": [1.0] * 3, "coulomb_negative": 0.0},
            "coulomb_positive must have shape (2,), got shape (3,)",
        ),
        (
            {"viscous": [1.0, 2.0], "coulomb_positive": 0.0, "coulomb_negative": [-1.0] * 3},
            "coulomb_negative must have shape (2,), got shape (3,)",
        ),
    ],
)
def test_joint_friction_shape_errors_name_the_coefficient(
    kwargs: dict[str, object], message: str
) -> None:
    with pytest.raises(InvalidParameterError, match=exact(message)):
        JointFriction(**kwargs)  # type: ignore[arg-type]


def test_joint_friction_accepts_zero_coulomb_and_broadcasts_scalars() -> None:
    # coulomb_negative <= 0: zero is allowed; a scalar is one value per joint
    f = JointFriction(viscous=[0.5, 1.0], coulomb_positive=0.0, coulomb_negative=0.0)
    np.testing.assert_array_equal(f.coulomb_negative, [0.0, 0.0])
    g = JointFriction(viscous=[0.5, 1.0], coulomb_positive=0.2, coulomb_negative=-0.3)
    np.testing.assert_array_equal(g.coulomb_negative, [-0.3, -0.3])


# --------------------------------------------------------------------------------------------
# Manipulator construction
# --------------------------------------------------------------------------------------------


def test_crba_lower_triangle_detection_follows_the_pinocchio_version() -> None:
    # Pinocchio fills the lower triangle of M from version 4 on, not before
    major = int(pin.__version__.split(".")[0])
    assert _crba_fills_lower() is (major >= 4)


def test_defaults_of_a_bare_model(two_link: Manipulator) -> None:
    # ±π and π rad/s where nothing is given (docs/robots.md), the default name
    robot = Manipulator(two_link.pinocchio_model.copy())
    assert robot.name == "manipulator"
    np.testing.assert_array_equal(robot.joint_limits, [[-np.pi, np.pi], [-np.pi, np.pi]])
    np.testing.assert_array_equal(robot.velocity_limits, [np.pi, np.pi])
    assert robot.poses == {}


def test_integer_joint_limits_are_stored_as_radians(two_link: Manipulator) -> None:
    robot = Manipulator(two_link.pinocchio_model.copy(), joint_limits=[[-2, 2], [-1, 3]])
    assert robot.joint_limits.dtype == np.float64
    np.testing.assert_array_equal(robot.joint_limits, [[-2.0, 2.0], [-1.0, 3.0]])


def test_joint_limits_are_copied_not_shared(two_link: Manipulator) -> None:
    """The description is never modified after construction (the class docstring): a later
    change to the caller's float64 limits array, or to a copy's, reaches no robot."""
    limits = np.array([[-2.0, 2.0], [-1.0, 3.0]])
    robot = Manipulator(two_link.pinocchio_model.copy(), joint_limits=limits)
    twin = robot.copy()
    limits[0, 0] = -0.5
    twin.joint_limits[1, 1] = 0.5
    np.testing.assert_array_equal(robot.joint_limits, [[-2.0, 2.0], [-1.0, 3.0]])


def test_model_with_two_coordinates_per_joint_is_refused() -> None:
    m = pin.Model()
    j = m.addJoint(0, pin.JointModelRUBZ(), pin.SE3.Identity(), "wheel")
    m.appendBodyToJoint(j, body(1.0, np.eye(3)), pin.SE3.Identity())
    msg = "ub: only joints with nq == nv (revolute, prismatic) are supported; got nq=2, nv=1"
    with pytest.raises(ModelError, match=exact(msg)):
        Manipulator(m, "ub")


def test_model_without_joints_is_refused() -> None:
    with pytest.raises(ModelError, match=exact("empty: the model has no joint")):
        Manipulator(pin.Model(), "empty")


@pytest.mark.parametrize(
    "limits",
    [
        [[-1.0, 1.0], [-1.0, 1.0], [-1.0, 1.0]],  # ordered, but one row too many
        [[-1.0, 1.0], [0.5, 0.5]],  # lower == upper
    ],
)
def test_joint_limits_shape_and_order(two_link: Manipulator, limits: list[list[float]]) -> None:
    msg = f"joint_limits must have shape (2, 2) with lower < upper, got {np.array(limits)}"
    with pytest.raises(InvalidParameterError, match=exact(msg)):
        Manipulator(two_link.pinocchio_model.copy(), joint_limits=limits)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (
            {"velocity_limits": [1.0, 2.0, 3.0]},
            "velocity_limits must have shape (2,), got shape (3,)",
        ),
        ({"poses": {"p": [0.0, 0.0, 0.0]}}, "poses['p'] must have shape (2,), got shape (3,)"),
    ],
)
def test_speed_and_pose_shapes(
    two_link: Manipulator, kwargs: dict[str, object], message: str
) -> None:
    with pytest.raises(InvalidParameterError, match=exact(message)):
        Manipulator(two_link.pinocchio_model.copy(), **kwargs)  # type: ignore[arg-type]


def test_singular_mass_matrix_message_in_full() -> None:
    # M(0) = diag(5, 3, 0) by hand; the joints have no link names, so none is quoted
    msg = (
        "tri: the mass matrix M(q) at q = 0 is singular (smallest eigenvalue 0, largest 5): "
        "joint 'jz' turns or slides without moving any inertia -- e.g. a last link that is a "
        "point mass on its joint axis -- so no torque would determine its acceleration. Give "
        "that link its rotational inertia, or lock the joint"
    )
    with pytest.raises(ModelError, match=exact(msg)):
        Manipulator(orthogonal_axes_model(2.0, 3.0, third=True), "tri")


def test_singular_mass_matrix_names_the_link_it_moves() -> None:
    m = orthogonal_axes_model(2.0, 3.0, third=True)
    m.addFrame(pin.Frame("tip", 3, 0, pin.SE3.Identity(), pin.FrameType.BODY))
    with pytest.raises(ModelError, match=re.escape("joint 'jz' (it moves link 'tip' and what")):
        Manipulator(m, "tri")


def test_all_zero_mass_matrix_is_singular() -> None:
    # M(0) = 0 exactly: the smallest eigenvalue is not above any fraction of the largest
    m = pin.Model()
    j = m.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "j")
    m.appendBodyToJoint(j, body(2.0, np.zeros((3, 3))), pin.SE3.Identity())
    with pytest.raises(ModelError, match=re.escape("singular (smallest eigenvalue 0, largest 0)")):
        Manipulator(m, "one")


def test_singularity_threshold_is_relative_to_the_largest_eigenvalue() -> None:
    # M(0) = diag(1000 + i2, i2): ratio 1e-13 is below 1e-12 of the largest, 1e-11 is not
    with pytest.raises(ModelError, match=re.escape("(smallest eigenvalue 1e-10, largest 1e+03)")):
        Manipulator(orthogonal_axes_model(1000.0, 1e-10, third=False), "near")
    assert Manipulator(orthogonal_axes_model(1000.0, 1e-8, third=False)).n_joints == 2


def test_non_finite_mass_matrix_message() -> None:
    m = pin.Model()
    j1 = m.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "j1")
    m.appendBodyToJoint(j1, body(1.0, np.eye(3)), pin.SE3.Identity())
    far = pin.SE3(np.eye(3), np.array([np.inf, 0.0, 0.0]))
    j2 = m.addJoint(j1, pin.JointModelRZ(), far, "j2")
    m.appendBodyToJoint(j2, body(1.0, np.eye(3)), pin.SE3.Identity())
    with pytest.raises(ModelError, match=exact("inf: the mass matrix M(q) at q = 0 is not finite")):
        Manipulator(m, "inf")


# --------------------------------------------------------------------------------------------
# dynamics: argument shapes
# --------------------------------------------------------------------------------------------

_Z2, _Z3 = [0.0, 0.0], [0.0, 0.0, 0.0]


@pytest.mark.parametrize(
    ("method", "args", "message"),
    [
        ("coriolis_matrix", (_Z2, _Z3), "dq must have shape (2,), got shape (3,)"),
        ("nonlinear_effects", (_Z2, _Z3), "dq must have shape (2,), got shape (3,)"),
        ("inverse_dynamics", (_Z2, _Z3, _Z2), "dq must have shape (2,), got shape (3,)"),
        ("inverse_dynamics", (_Z2, _Z2, _Z3), "ddq must have shape (2,), got shape (3,)"),
        ("forward_dynamics", (_Z2, _Z3, _Z2), "dq must have shape (2,), got shape (3,)"),
        ("forward_dynamics", (_Z2, _Z2, _Z3), "tau must have shape (2,), got shape (3,)"),
        ("kinetic_energy", (_Z2, _Z3), "dq must have shape (2,), got shape (3,)"),
        ("mass_matrix", (_Z3,), "q must have shape (2,), got shape (3,)"),
        ("gravity_torque", (_Z3,), "q must have shape (2,), got shape (3,)"),
        ("nonlinear_effects", (_Z3, _Z2), "q must have shape (2,), got shape (3,)"),
        ("inverse_dynamics", (_Z3, _Z2, _Z2), "q must have shape (2,), got shape (3,)"),
        ("forward_dynamics", (_Z3, _Z2, _Z2), "q must have shape (2,), got shape (3,)"),
        ("christoffel", (_Z3,), "q must have shape (2,), got shape (3,)"),
    ],
)
def test_dynamics_name_the_misshaped_argument(
    two_link: Manipulator, method: str, args: tuple[list[float], ...], message: str
) -> None:
    with pytest.raises(InvalidParameterError, match=exact(message)):
        getattr(two_link, method)(*args)


def test_christoffel_makes_the_documented_number_of_newton_euler_evaluations() -> None:
    """n(n + 1)/2 evaluations of N(q, q̇) (the docstring): one per joint and one per pair
    j < k, 6 for the 3-joint PUMA; the symbols still give C(q, q̇) q̇."""
    robot = puma560_3dof()
    calls = []
    inner = robot.nonlinear_effects

    def counted(q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        calls.append(np.array(dq))
        return inner(q, dq)

    robot.nonlinear_effects = counted  # type: ignore[method-assign]
    q, dq = np.array([0.3, -0.5, 0.8]), np.array([0.7, -1.1, 0.4])
    gamma = robot.christoffel(q)
    assert len(calls) == 6
    np.testing.assert_allclose(
        np.einsum("ijk,j,k->i", gamma, dq, dq),
        inner(q, dq) - robot.gravity_torque(q),
        rtol=1e-12,
        atol=1e-12,
    )


# --------------------------------------------------------------------------------------------
# copy and with_rotor_inertia
# --------------------------------------------------------------------------------------------


def _same_description(a: Manipulator, b: Manipulator) -> None:
    assert a.name == b.name
    np.testing.assert_array_equal(a.joint_limits, b.joint_limits)
    np.testing.assert_array_equal(a.velocity_limits, b.velocity_limits)
    assert a.poses.keys() == b.poses.keys()
    for k in a.poses:
        np.testing.assert_array_equal(a.poses[k], b.poses[k])
    assert a.tool_placement.isApprox(b.tool_placement, 1e-15)


def _puma3_truth(mass: float, inertia: float, armature: np.ndarray | None = None) -> pin.Model:
    """The 3-joint PUMA by hand: every link of the 6-joint model scaled, joints 4-6 locked."""
    full = puma560().pinocchio_model.copy()
    for i in range(1, full.njoints):
        old = full.inertias[i]
        full.inertias[i] = pin.Inertia(old.mass * mass, old.lever, old.inertia * inertia)
    reduced = pin.buildReducedModel(full, [4, 5, 6], np.zeros(6))
    if armature is not None:
        reduced.armature = armature
    return reduced


def test_copy_is_independent_and_keeps_everything() -> None:
    robot = puma560_3dof()
    twin = robot.copy()
    _same_description(twin, robot)
    assert twin.pinocchio_model is not robot.pinocchio_model
    # the copy still knows the links merged into link 3: scaling their inertia is per link
    same_dynamics(twin.perturbed(inertia_scale=2.0), _puma3_truth(1.0, 2.0))


def test_rotor_inertia_adds_exactly_to_the_diagonal_and_keeps_everything() -> None:
    robot = puma560_3dof()
    arm = np.array([1.5, 0.25, 0.75])
    geared = robot.with_rotor_inertia(arm)
    _same_description(geared, robot)
    for q in random_states(robot, 5):
        np.testing.assert_allclose(
            geared.mass_matrix(q), robot.mass_matrix(q) + np.diag(arm), rtol=0, atol=1e-12
        )
    # still the locked arm: a perturbation scales every link of the 6-joint model
    same_dynamics(geared.perturbed(inertia_scale=2.0), _puma3_truth(1.0, 2.0, arm))


def test_zero_rotor_inertia_is_allowed(two_link: Manipulator) -> None:
    same = two_link.with_rotor_inertia([0.0, 0.0])
    q = [0.3, -0.7]
    np.testing.assert_array_equal(same.mass_matrix(q), two_link.mass_matrix(q))


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ([0.1, 0.2, 0.3], "rotor_inertia must have shape (2,), got shape (3,)"),
        ([-0.1, 0.0], f"rotor_inertia must be >= 0, got {np.array([-0.1, 0.0])}"),
    ],
)
def test_rotor_inertia_errors(two_link: Manipulator, value: list[float], message: str) -> None:
    with pytest.raises(InvalidParameterError, match=exact(message)):
        two_link.with_rotor_inertia(value)


# --------------------------------------------------------------------------------------------
# perturbed
# --------------------------------------------------------------------------------------------


def test_perturbed_names(two_link: Manipulator) -> None:
    assert two_link.perturbed(mass_scale=1.1).name == "two-link (perturbed)"
    assert two_link.perturbed(mass_scale=1.1, name="plant").name == "plant"


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"mass_scale": [1.0] * 3}, "mass_scale must have shape (2,), got shape (3,)"),
        ({"inertia_scale": [1.0] * 3}, "inertia_scale must have shape (2,), got shape (3,)"),
        ({"payload_mass": -1.0}, "payload_mass must be finite and >= 0, got -1.0"),
        ({"payload_com": [0.0, 0.0]}, "payload_com must have shape (3,), got shape (2,)"),
    ],
)
def test_perturbed_errors_name_the_argument(
    two_link: Manipulator, kwargs: dict[str, object], message: str
) -> None:
    with pytest.raises(InvalidParameterError, match=exact(message)):
        two_link.perturbed(**kwargs)  # type: ignore[arg-type]


def _offset_arm() -> Manipulator:
    """Two joints whose links have their centres of mass off every axis, 1.3 kg each."""
    m = pin.Model()
    parent = 0
    for k, joint in enumerate((pin.JointModelRZ(), pin.JointModelRY())):
        placement = pin.SE3(np.eye(3), np.array([0.4 * k, 0.0, 0.0]))
        parent = m.addJoint(parent, joint, placement, f"j{k + 1}")
        inertia = pin.Inertia(1.3, np.array([0.1, 0.2, 0.3]), np.diag([0.3, 0.7, 0.9]))
        m.appendBodyToJoint(parent, inertia, pin.SE3.Identity())
        m.inertias[parent] = inertia
    return Manipulator(m, "offset")


@pytest.mark.parametrize("factory", [two_link_arm, _offset_arm], ids=["two-link", "offset"])
def test_perturbed_with_every_default_is_the_same_model_bit_for_bit(factory: object) -> None:
    """Scales of 1 and no payload change nothing: every mass, lever and tensor is the same
    float (a factor 1.0 is exact, and a payload of 0 kg is no payload)."""
    robot = factory()  # type: ignore[operator]
    same = robot.perturbed()
    for a, b in zip(robot.pinocchio_model.inertias, same.pinocchio_model.inertias, strict=True):
        assert a.mass == b.mass
        np.testing.assert_array_equal(a.lever, b.lever)
        np.testing.assert_array_equal(a.inertia, b.inertia)


def test_perturbing_twice_still_scales_every_original_link() -> None:
    # the merged link 3 is not one body: its inertia scales link by link, about each centre
    twice = puma560_3dof().perturbed(mass_scale=1.5).perturbed(inertia_scale=2.0)
    same_dynamics(twice, _puma3_truth(1.5, 2.0))


def test_perturbing_an_arm_locked_at_its_base_joint() -> None:
    # joint 1 locked: its link never moves; links 2..6 belong to the five movable joints
    robot = puma560()
    locked = robot.with_locked_joints({"joint1": 0.3})
    ms = np.array([1.1, 1.2, 1.3, 1.4, 1.5])
    js = np.array([0.9, 0.8, 0.7, 0.6, 0.5])
    plant = locked.perturbed(mass_scale=ms, inertia_scale=js)
    full = robot.pinocchio_model.copy()
    for i in range(2, full.njoints):
        old = full.inertias[i]
        full.inertias[i] = pin.Inertia(old.mass * ms[i - 2], old.lever, old.inertia * js[i - 2])
    q_lock = np.zeros(6)
    q_lock[0] = 0.3
    same_dynamics(plant, pin.buildReducedModel(full, [1], q_lock))


# --------------------------------------------------------------------------------------------
# with_locked_joints
# --------------------------------------------------------------------------------------------


def test_locking_keeps_the_name_speeds_and_poses_of_the_other_joints() -> None:
    robot = puma560()
    locked = robot.with_locked_joints({"joint5": 0.2})
    keep = [0, 1, 2, 3, 5]
    assert locked.name == "puma560"
    np.testing.assert_array_equal(locked.velocity_limits, robot.velocity_limits[keep])
    assert locked.poses.keys() == robot.poses.keys()
    for k, v in robot.poses.items():
        np.testing.assert_array_equal(locked.poses[k], v[keep])


def test_lock_at_exactly_the_upper_limit_is_within_range() -> None:
    robot = puma560()
    upper = float(robot.joint_limits[4, 1])
    locked = robot.with_locked_joints({"joint5": upper})
    q_lock = np.zeros(6)
    q_lock[4] = upper
    same_dynamics(locked, pin.buildReducedModel(robot.pinocchio_model, [5], q_lock))


def test_lock_errors_carry_argument_and_joint(two_link: Manipulator) -> None:
    msg = "lock_joints must be a mapping of joint name -> value, got list"
    with pytest.raises(JointLockTypeError, match=exact(msg)) as info:
        two_link.with_locked_joints([("joint1", 0.0)])  # type: ignore[arg-type]
    assert (info.value.argument, info.value.joint) == ("lock_joints", None)
    with pytest.raises(JointLockError) as unknown:
        two_link.with_locked_joints({"elbow": 0.0})
    assert (unknown.value.argument, unknown.value.joint) == ("lock_joints", "elbow")
    with pytest.raises(JointLockError, match="locks every joint") as every:
        two_link.with_locked_joints({"joint1": 0.0, "joint2": 0.0})
    assert (every.value.argument, every.value.joint) == ("lock_joints", None)
    with pytest.raises(JointLockError, match="outside") as outside:
        two_link.with_locked_joints({"joint2": 4.0})
    assert (outside.value.argument, outside.value.joint) == ("lock_joints", "joint2")


@pytest.mark.parametrize(
    ("value", "kind"),
    [
        ("0.5", JointLockTypeError),
        (True, JointLockTypeError),
        (None, JointLockTypeError),
        (float("nan"), JointLockError),
        (float("inf"), JointLockError),
    ],
)
def test_lock_value_wrong_type_or_wrong_value(
    two_link: Manipulator, value: object, kind: type[JointLockError]
) -> None:
    # a string, a bool or None is a wrong type; nan or inf a wrong value of the right type
    msg = f"lock_joints['joint1']: the value must be a finite number (rad), got {value!r}"
    with pytest.raises(kind, match=exact(msg)) as info:
        two_link.with_locked_joints({"joint1": value})  # type: ignore[dict-item]
    assert isinstance(info.value, TypeError) is (kind is JointLockTypeError)
    assert (info.value.argument, info.value.joint) == ("lock_joints", "joint1")


def _turn_and_slide() -> Manipulator:
    """A revolute joint, then a prismatic one along x (metres) on it."""
    m = pin.Model()
    j1 = m.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "turn")
    m.appendBodyToJoint(j1, body(1.0, np.eye(3)), pin.SE3.Identity())
    j2 = m.addJoint(j1, pin.JointModelPX(), pin.SE3.Identity(), "slide")
    m.appendBodyToJoint(j2, body(1.0, np.eye(3)), pin.SE3.Identity())
    return Manipulator(m, "slider", joint_limits=[[-1.0, 1.0], [0.0, 0.5]])


@pytest.mark.parametrize(
    ("joint", "value", "message"),
    [
        ("slide", 0.75, "lock_joints['slide']: 0.75 m is outside the joint's range [0, 0.5]"),
        ("turn", 1.5, "lock_joints['turn']: 1.5 rad is outside the joint's range [-1, 1]"),
        ("slide", np.nan, "lock_joints['slide']: the value must be a finite number (m), got nan"),
    ],
)
def test_lock_messages_give_the_joint_unit(joint: str, value: float, message: str) -> None:
    with pytest.raises(JointLockError, match=exact(message)):
        _turn_and_slide().with_locked_joints({joint: value})


# --------------------------------------------------------------------------------------------
# joints: what the writers, the compiled kernels and the inertia repair accept
# --------------------------------------------------------------------------------------------


def _one_joint(jmodel: object, name: str) -> pin.Model:
    """One joint ``jmodel`` carrying a 1 kg body with moments 1 about its joint origin."""
    m = pin.Model()
    j = m.addJoint(0, jmodel, pin.SE3.Identity(), name)
    m.appendBodyToJoint(j, body(1.0, np.eye(3)), pin.SE3.Identity())
    m.name = name
    return m


_NOT_ONE = "is not a one-coordinate revolute or prismatic joint"
_NEITHER = "is neither revolute nor prismatic"


@pytest.mark.parametrize(
    ("jmodel", "message"),
    [
        (pin.JointModelHZ(0.01), f"joint 'j' (JointModelHZ) {_NEITHER}"),
        (pin.JointModelSphericalZYX(), f"joint 'j' (JointModelSphericalZYX) {_NOT_ONE}"),
        (pin.JointModelRUBZ(), f"joint 'j' (JointModelRUBZ) {_NOT_ONE}"),
        (
            pin.JointModelRevoluteUnaligned(np.zeros(3)),
            f"joint 'j' (JointModelRevoluteUnaligned) {_NEITHER}",
        ),
    ],
    ids=["helical", "spherical", "continuous", "zero-axis"],
)
def test_inertia_repair_refuses_a_joint_that_is_not_revolute_or_prismatic(
    jmodel: object, message: str
) -> None:
    """A screw (it turns and slides), a three-coordinate ball, Pinocchio's two-coordinate
    continuous joint and a joint about a zero axis are refused by name, as joint_axis and
    make_inertials_physical document (a Pinocchio model, which no Manipulator check ran on)."""
    with pytest.raises(ModelError, match=exact(message)):
        make_inertials_physical(_one_joint(jmodel, "j"))


_WRITERS = {
    "to_urdf": to_urdf,
    "to_mjcf": to_mjcf,
    "from_model": ChainDynamics.from_model,
}


@pytest.mark.parametrize("use", list(_WRITERS))
def test_a_screw_joint_is_refused_by_the_writers_and_the_kernels(use: str) -> None:
    """A Manipulator holds a helical joint (nq = nv = 1), whose motion is a turn and a
    slide: neither a URDF/MJCF joint nor a kernel joint, so it is refused, not written as
    one of them."""
    robot = Manipulator(_one_joint(pin.JointModelHZ(0.01), "screw"), "screw")
    with pytest.raises(ModelError, match=exact(f"joint 'screw' (JointModelHZ) {_NEITHER}")):
        _WRITERS[use](robot)


@pytest.mark.parametrize("use", ["to_urdf", "to_mjcf"])
def test_a_ball_joint_is_refused_by_the_writers(use: str) -> None:
    """A Manipulator holds a spherical joint (nq = nv = 3); URDF and MJCF writers refuse it."""
    robot = Manipulator(_one_joint(pin.JointModelSphericalZYX(), "ball"), "ball")
    msg = f"joint 'ball' (JointModelSphericalZYX) {_NOT_ONE}"
    with pytest.raises(ModelError, match=exact(msg)):
        _WRITERS[use](robot)


@pytest.mark.parametrize(
    "jmodel", [pin.JointModelRevoluteUnaligned, pin.JointModelPrismaticUnaligned]
)
@pytest.mark.parametrize("use", list(_WRITERS))
def test_a_joint_with_an_axis_of_length_two_is_refused_not_normalised(
    jmodel: type, use: str
) -> None:
    """Pinocchio keeps an unaligned axis as given: with (0, 0, 2) the joint turns (slides) 2
    rad (m) per unit of q, M(0) = 4 by hand. The unit axis a URDF, an MJCF or the kernels
    would use gives M(0) = 1, other dynamics, so the joint is refused."""
    robot = Manipulator(_one_joint(jmodel(np.array([0.0, 0.0, 2.0])), "long"), "long")
    np.testing.assert_allclose(robot.mass_matrix([0.0]), [[4.0]], rtol=1e-15)
    msg = (
        f"joint 'long' ({jmodel.__name__}) has an axis of length 2, not 1: its coordinate "
        "would not be the joint's displacement (rad or m)"
    )
    with pytest.raises(ModelError, match=exact(msg)):
        _WRITERS[use](robot)


@pytest.mark.parametrize(
    ("jmodel", "kind"),
    [
        (pin.JointModelRevoluteUnaligned, "revolute"),
        (pin.JointModelPrismaticUnaligned, "prismatic"),
    ],
)
def test_joint_axis_is_returned_of_unit_length(jmodel: type, kind: str) -> None:
    """An axis within rounding of unit length (0.6, 0, 0.8 written to 13 digits) is
    accepted, and joint_axis returns it divided by its length, as documented."""
    given = np.array([0.6, 0.0, 0.8]) * (1.0 + 4e-13)
    got_kind, axis = joint_axis(_one_joint(jmodel(given), "j"), 1)
    assert got_kind == kind
    np.testing.assert_allclose(axis, [0.6, 0.0, 0.8], rtol=0, atol=2e-16)


# --------------------------------------------------------------------------------------------
# shipped robots
# --------------------------------------------------------------------------------------------


def test_puma_friction_is_the_drive_table_reflected_to_the_links() -> None:
    # docs/robots.md: viscous B G², Coulomb T_c |G|; joint 1 5.80 N·m·s/rad, +24.7 / −27.2 N·m
    f = puma560_friction()
    assert f.n_joints == 6
    np.testing.assert_allclose(
        [f.viscous[0], f.coulomb_positive[0], f.coulomb_negative[0]],
        [5.80, 24.7, -27.2],
        rtol=2e-3,  # the figures of docs/robots.md, to their last digit
    )
    g = np.abs(PUMA560_GEAR_RATIO)
    np.testing.assert_allclose(f.viscous, PUMA560_VISCOUS_MOTOR * g * g, rtol=1e-14)
    np.testing.assert_allclose(f.coulomb_positive, PUMA560_COULOMB_MOTOR[:, 0] * g, rtol=1e-14)
    np.testing.assert_allclose(f.coulomb_negative, PUMA560_COULOMB_MOTOR[:, 1] * g, rtol=1e-14)
    three = puma560_friction(3)
    np.testing.assert_array_equal(three.viscous, f.viscous[:3])
    np.testing.assert_array_equal(three.coulomb_negative, f.coulomb_negative[:3])


def test_puma_3dof_poses_and_rotor_inertia_per_joint() -> None:
    robot = puma560_3dof(rotor_inertia=True)
    assert robot.poses.keys() == PUMA560_POSES_DEG.keys()
    for k, deg in PUMA560_POSES_DEG.items():
        np.testing.assert_allclose(robot.poses[k], np.radians(deg[:3]), rtol=1e-15)
    # Pinocchio's armature has one entry per velocity coordinate
    assert robot.pinocchio_model.armature.shape == (3,)


def test_two_link_needs_one_mass_per_length() -> None:
    with pytest.raises(ValueError, match="zip"):
        two_link_arm(masses=(3.0, 2.0, 1.0))  # type: ignore[arg-type]


def test_two_link_named_poses(two_link: Manipulator) -> None:
    # "zero": stretched along +x (the docstring); "down": hanging along gravity, no torque,
    # the lowest potential energy -(m1 l1/2 + m2 (l1 + l2/2)) g
    assert two_link.poses.keys() == {"zero", "down"}
    np.testing.assert_array_equal(two_link.poses["zero"], [0.0, 0.0])
    down = two_link.poses["down"]
    np.testing.assert_allclose(two_link.gravity_torque(down), [0.0, 0.0], atol=1e-12)
    (l1, l2), (m1, m2) = TWO_LINK_LENGTHS, TWO_LINK_MASSES
    lowest = -(m1 * l1 / 2 + m2 * (l1 + l2 / 2)) * 9.81
    assert two_link.potential_energy(down) == pytest.approx(lowest, rel=1e-12)


# --------------------------------------------------------------------------------------------
# the DH builder
# --------------------------------------------------------------------------------------------

_ROW = DHLink(d=0.0, a=0.5, alpha=0.0)
_BAR = LinkInertial(1.0, (-0.25, 0.0, 0.0), (0.01, 0.02, 0.02))


def test_link_inertial_tensor_is_float() -> None:
    t = LinkInertial(2, inertia=(1, 2, 3)).tensor()
    assert t.dtype == np.float64
    np.testing.assert_array_equal(t, np.diag([1.0, 2.0, 3.0]))


def test_dh_inertia_of_wrong_shape_is_refused() -> None:
    msg = "link 1: inertia must be (3,) or (3, 3) and finite, got (1.0, 2.0)"
    with pytest.raises(ModelError, match=exact(msg)):
        from_dh([_ROW], [LinkInertial(1.0, (0.0, 0.0, 0.0), (1.0, 2.0))])


@pytest.mark.parametrize("com", [(0.1, 0.0, None), (0.1, 0.0), (0.1, 0.0, np.inf)])
def test_dh_com_that_is_not_three_finite_numbers_is_refused(com: tuple[object, ...]) -> None:
    """A ModelError naming the link (docs/errors.md), also for a com holding None."""
    msg = f"link 1: com must be a finite (3,) vector, got {com!r}"
    with pytest.raises(ModelError, match=exact(msg)):
        from_dh([_ROW], [LinkInertial(1.0, com, (0.01, 0.02, 0.02))])  # type: ignore[arg-type]


def test_dh_slightly_asymmetric_inertia_is_refused() -> None:
    # off by 1e-10 where the other side is 0: not symmetric
    tensor = np.diag([0.01, 0.02, 0.02])
    tensor[0, 1] = 1e-10
    with pytest.raises(ModelError, match=re.escape("link 1: inertia tensor must be symmetric")):
        from_dh([_ROW], [LinkInertial(1.0, (0.0, 0.0, 0.0), tensor)])


def test_dh_transform_adds_the_offset_to_the_joint_angle() -> None:
    link = DHLink(d=0.2, a=0.5, alpha=0.0, offset=0.3)
    T = dh_transform(link, 0.2)
    c, s = np.cos(0.5), np.sin(0.5)
    np.testing.assert_allclose(T.rotation, [[c, -s, 0], [s, c, 0], [0, 0, 1]], atol=1e-15)
    np.testing.assert_allclose(T.translation, [0.5 * c, 0.5 * s, 0.2], atol=1e-15)


def test_dh_defaults_and_argument_errors() -> None:
    assert from_dh([_ROW], [_BAR]).name == "dh-arm"
    with pytest.raises(ModelError, match=exact("links: a DH table needs at least one row")):
        from_dh([], [])
    msg = "gravity must have shape (3,), got shape (2,)"
    with pytest.raises(InvalidParameterError, match=exact(msg)):
        from_dh([_ROW], [_BAR], gravity=(0.0, -9.81))


def test_dh_frames_form_the_chain_of_a_urdf_arm() -> None:
    # universe -> joint1 -> link1 -> joint2 -> link2 -> joint3 -> link3: each frame hangs off
    # the frame before it, a joint off its parent link
    model = from_dh([_ROW] * 3, [_BAR] * 3).pinocchio_model
    names = [str(f.name) for f in model.frames]
    assert names == ["universe", "joint1", "link1", "joint2", "link2", "joint3", "link3"]
    assert [int(f.parentFrame) for f in model.frames][1:] == [0, 1, 2, 3, 4, 5]


def test_dh_pinocchio_refusal_names_the_link_and_every_problem() -> None:
    # mass 0 and a negative moment on link 2: Pinocchio refuses the body; both are named
    tensor = np.diag([-1.0, 0.5, 0.5])
    where = "link 'link2' (moved by joint 'joint2')"
    why = rigid_body_problems(0.0, tensor, where)
    assert len(why) == 2
    msg = "neg: not a physical rigid body: " + "; ".join(why)
    with pytest.raises(ModelError, match=exact(msg)):
        from_dh([_ROW, _ROW], [_BAR, LinkInertial(0.0, (0.0, 0.0, 0.0), tensor)], name="neg")


# --------------------------------------------------------------------------------------------
# load_robot
# --------------------------------------------------------------------------------------------


def test_load_robot_messages() -> None:
    names = "['puma560', 'puma560-3dof', 'two-link']"
    msg = f"robot must be a name {names} or a path to a .urdf file, got int"
    with pytest.raises(InvalidTypeError, match=exact(msg)):
        load_robot(5)  # type: ignore[arg-type]
    msg = (
        f"robot must be one of {names} or a path to a .urdf file, got 'puma56'; "
        "did you mean 'puma560' or 'puma560-3dof'?"
    )
    with pytest.raises(InvalidParameterError, match=exact(msg)):
        load_robot("puma56")
