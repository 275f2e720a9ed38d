"""Details of the pure-Python side of armcontrol.models.kernels: argument checks and their
exact messages, and the comparison of the plants' kinematics in ChainDynamics.from_models at
its tolerances (1e-12 on axes and rotations, 1e-12 × (1 + |p|) on translations and gravity).

Only ChainDynamics.from_models and the constructor are exercised here (no kernel runs), so
plants may be plain objects with a ``pinocchio_model``, as the method documents.
"""

from __future__ import annotations

import re
from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest

from armcontrol.errors import InvalidParameterError, InvalidTypeError, ModelError
from armcontrol.models import Manipulator
from armcontrol.models import kernels as K
from test_kernels import ARGUMENTS

RY = pin.utils.rotate("y", np.pi / 2)


def exact_message(text: str) -> str:
    return f"^{re.escape(text)}$"


def chain(
    joints: tuple[str, ...] = ("RZ", "RX"),
    *,
    first: pin.SE3 | None = None,
    name: str = "arm",
    scale: float = 1.0,
) -> pin.Model:
    """A serial chain of the given joints, each carrying the same body (mass and rotational
    inertia times ``scale``)."""
    model = pin.Model()
    parent = 0
    for k, kind in enumerate(joints):
        if k == 0:
            placement = pin.SE3.Identity() if first is None else first
        else:
            placement = pin.SE3(np.eye(3), np.array([0.3, 0.0, 0.0]))
        jmodel = getattr(pin, f"JointModel{kind}")() if isinstance(kind, str) else kind
        parent = model.addJoint(parent, jmodel, placement, f"j{k + 1}")
        model.appendBodyToJoint(
            parent,
            pin.Inertia(scale, np.array([0.1, 0.0, 0.0]), scale * np.diag([0.3, 0.7, 0.9])),
            pin.SE3.Identity(),
        )
    model.name = name
    return model


def plant(model: pin.Model, name: str | None = None) -> SimpleNamespace:
    return SimpleNamespace(pinocchio_model=model, name=name or str(model.name))


def differs(other: SimpleNamespace, joint: int, what: str) -> str:
    return (
        f"{other.name} (models[1]): joint 'j{joint}' (joint {joint}) differs from ref's "
        f"({what}): plants must share kinematics"
    )


# --------------------------------------------------------------------------------------------
# packing
# --------------------------------------------------------------------------------------------
def test_packing_refuses_what_is_not_a_model() -> None:
    for pack in (K.pack_inertials, K.pack_kinematics):
        with pytest.raises(
            InvalidTypeError,
            match=exact_message("model: expected a pinocchio.Model, got <class 'str'>"),
        ):
            pack("arm")  # type: ignore[arg-type]


@pytest.mark.parametrize("pack", [K.pack_inertials, K.pack_kinematics])
def test_packing_names_the_model_it_refuses(pack: object) -> None:
    free = pin.Model()
    free.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
    free.name = "floating"
    with pytest.raises(
        ModelError,
        match=exact_message("floating: expected 1 one-coordinate joints, got nq=7, nv=6"),
    ):
        pack(free)  # type: ignore[operator]


def _tree() -> pin.Model:
    tree = chain()
    tree.addJoint(1, pin.JointModelRZ(), pin.SE3.Identity(), "j3")
    tree.name = "tree"
    return tree


def _wheel() -> pin.Model:
    wheel = pin.Model()
    wheel.addJoint(0, pin.JointModelRUBZ(), pin.SE3.Identity(), "spin")
    wheel.name = "wheel"
    return wheel


def _empty() -> pin.Model:
    empty = pin.Model()
    empty.name = "empty"
    return empty


@pytest.mark.parametrize("pack", [K.pack_inertials, K.pack_kinematics])
@pytest.mark.parametrize(
    ("model", "message"),
    [
        (
            _tree,
            "tree: joint 'j3' hangs off joint 'j1', not the previous joint: not a serial chain",
        ),
        # Pinocchio's continuous joint: one velocity, two coordinates (cos, sin)
        (_wheel, "wheel: expected 1 one-coordinate joints, got nq=2, nv=1"),
        (_empty, "empty: the model has no joint"),
    ],
    ids=["branched", "continuous", "empty"],
)
def test_packing_refuses_what_is_not_a_serial_chain_of_one_coordinate_joints(
    pack: object, model: object, message: str
) -> None:
    """pack_kinematics and pack_inertials raise ModelError naming the model (their
    docstrings; docs/errors.md: the message names the description)."""
    with pytest.raises(ModelError, match=exact_message(message)):
        pack(model())  # type: ignore[operator]


def test_from_model_of_a_manipulator_with_a_ball_joint_names_it() -> None:
    """A Manipulator accepts a spherical joint (nq = nv = 3); the kernels refuse it."""
    ball = pin.Model()
    j = ball.addJoint(0, pin.JointModelSphericalZYX(), pin.SE3.Identity(), "ball")
    ball.appendBodyToJoint(j, pin.Inertia(1.0, np.zeros(3), np.eye(3)), pin.SE3.Identity())
    ball.name = "shoulder"
    robot = Manipulator(ball, "shoulder")
    with pytest.raises(
        ModelError,
        match=exact_message("shoulder: expected 1 one-coordinate joints, got nq=3, nv=3"),
    ):
        K.ChainDynamics.from_model(robot)


# --------------------------------------------------------------------------------------------
# ChainDynamics: constructor
# --------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def packed() -> tuple[np.ndarray, np.ndarray]:
    pm = chain()
    return K.pack_kinematics(pm), K.pack_inertials(pm)


@pytest.mark.parametrize("arg", ["kin", "inert", "gravity"])
def test_constructor_non_numeric_argument_is_named(
    packed: tuple[np.ndarray, np.ndarray], arg: str
) -> None:
    kin, inert = packed
    args = {"kin": kin, "inert": inert, "gravity": np.zeros(3)}
    args[arg] = "abc"
    with pytest.raises(
        InvalidParameterError, match=exact_message(f"{arg} must be a numeric array, got 'abc'")
    ):
        K.ChainDynamics(**args)


@pytest.mark.parametrize("arg", ["kin", "inert", "gravity"])
def test_constructor_non_finite_argument_is_named(
    packed: tuple[np.ndarray, np.ndarray], arg: str
) -> None:
    kin, inert = packed
    args = {"kin": kin.copy(), "inert": inert.copy(), "gravity": np.zeros(3)}
    args[arg].flat[-1] = np.inf
    with pytest.raises(InvalidParameterError, match=exact_message(f"{arg} must be finite")):
        K.ChainDynamics(**args)


def test_constructor_refuses_a_chain_without_joints() -> None:
    with pytest.raises(
        InvalidParameterError, match=exact_message("kin must have shape (n, 13), got (0, 13)")
    ):
        K.ChainDynamics(np.zeros((0, 13)), np.zeros((0, 11)), np.zeros(3))


def test_constructor_refuses_zero_plants(packed: tuple[np.ndarray, np.ndarray]) -> None:
    kin, _ = packed
    with pytest.raises(
        InvalidParameterError,
        match=exact_message("inert must have shape (B, 2, 11) or (2, 11), got (0, 2, 11)"),
    ):
        K.ChainDynamics(kin, np.zeros((0, 2, 11)), np.zeros(3))


def test_constructor_joint_type_message(packed: tuple[np.ndarray, np.ndarray]) -> None:
    kin, inert = packed
    bad = kin.copy()
    bad[1, 0] = 0.5
    with pytest.raises(
        InvalidParameterError, match=exact_message("kin[:, 0] (joint type) must be 0.0 or 1.0")
    ):
        K.ChainDynamics(bad, inert, np.zeros(3))


def test_constructor_stores_float64_from_integer_input() -> None:
    # documented: the packed data are C-contiguous float64 whatever the input's dtype
    kin = np.zeros((1, 13), dtype=int)
    kin[0, 1:10] = np.eye(3, dtype=int).reshape(9)
    inert = np.ones((1, 11), dtype=int)
    dyn = K.ChainDynamics(kin, inert, [0, 0, -9])
    for arr in (dyn.kin, dyn.inert, dyn.gravity):
        assert arr.dtype == np.float64 and arr.flags.c_contiguous
    assert (dyn.n_joints, dyn.n_plants) == (1, 1)


# --------------------------------------------------------------------------------------------
# ChainDynamics.from_models: arguments
# --------------------------------------------------------------------------------------------
def test_from_models_takes_any_iterable() -> None:
    models = [plant(chain(), "a"), plant(chain(), "b")]
    dyn = K.ChainDynamics.from_models(m for m in models)
    assert (dyn.n_joints, dyn.n_plants) == (2, 2)


def test_from_models_empty_message() -> None:
    with pytest.raises(
        InvalidParameterError, match=exact_message("models must hold at least one Manipulator")
    ):
        K.ChainDynamics.from_models([])


def test_from_models_non_model_message() -> None:
    with pytest.raises(
        InvalidTypeError,
        match=exact_message(
            "models[1] must be an armcontrol.models.Manipulator, got <class 'int'>"
        ),
    ):
        K.ChainDynamics.from_models([plant(chain()), 1])


def test_from_models_branched_model_is_named() -> None:
    tree = chain()
    tree.addJoint(1, pin.JointModelRZ(), pin.SE3.Identity(), "j3")
    with pytest.raises(
        ModelError,
        match=exact_message(
            "tree: joint 'j3' hangs off joint 'j1', not the previous joint: not a serial chain"
        ),
    ):
        K.ChainDynamics.from_models([plant(chain()), plant(tree, "tree")])


def test_from_models_plant_without_a_name_is_named_by_its_index() -> None:
    other = SimpleNamespace(pinocchio_model=chain(("RZ", "RY")))
    with pytest.raises(
        ModelError,
        match=exact_message(
            "models[1] (models[1]): joint 'j2' (joint 2) differs from ref's (axis [0. 1. 0.] vs "
            "[1. 0. 0.]): plants must share kinematics"
        ),
    ):
        K.ChainDynamics.from_models([plant(chain(), "ref"), other])


def test_from_models_joint_count_message() -> None:
    with pytest.raises(
        ModelError,
        match=exact_message(
            "short (models[1]) has 1 joints, ref has 2: plants must share kinematics"
        ),
    ):
        K.ChainDynamics.from_models([plant(chain(), "ref"), plant(chain(("RZ",)), "short")])


# --------------------------------------------------------------------------------------------
# ChainDynamics.from_models: comparing kinematics
# --------------------------------------------------------------------------------------------
def test_identical_plants_with_a_joint_about_x_are_accepted() -> None:
    ref = plant(chain(("RX", "RX")), "ref")
    dyn = K.ChainDynamics.from_models([ref, plant(chain(("RX", "RX")), "same")])
    assert dyn.n_plants == 2


def test_joint_type_message_names_both_types() -> None:
    ref, other = plant(chain(("RZ", "RX")), "ref"), plant(chain(("RZ", "PZ")), "slider")
    with pytest.raises(
        ModelError, match=exact_message(differs(other, 2, "joint type prismatic vs revolute"))
    ):
        K.ChainDynamics.from_models([ref, other])


def test_axis_message_shows_both_axes() -> None:
    ref, other = plant(chain(("RZ", "RX")), "ref"), plant(chain(("RZ", "RY")), "other")
    with pytest.raises(
        ModelError, match=exact_message(differs(other, 2, "axis [0. 1. 0.] vs [1. 0. 0.]"))
    ):
        K.ChainDynamics.from_models([ref, other])


def test_axis_difference_of_exactly_the_tolerance_is_accepted() -> None:
    tilted = pin.JointModelRevoluteUnaligned(np.array([1e-12, 0.0, 1.0]))
    from armcontrol.models.joints import joint_axis

    model = chain((tilted, "RX"))
    assert np.max(np.abs(joint_axis(model, 1)[1] - [0.0, 0.0, 1.0])) == 1e-12
    assert K.ChainDynamics.from_models([plant(chain(), "ref"), plant(model)]).n_plants == 2


def test_rotation_difference_of_exactly_the_tolerance_is_accepted() -> None:
    turn = pin.utils.rotate("z", 1e-12)  # sin(1e-12) == 1e-12, cos(1e-12) == 1
    assert np.max(np.abs(turn - np.eye(3))) == 1e-12
    model = chain(first=pin.SE3(turn, np.zeros(3)))
    assert K.ChainDynamics.from_models([plant(chain(), "ref"), plant(model)]).n_plants == 2
    bent = plant(chain(first=pin.SE3(pin.utils.rotate("z", 2e-12), np.zeros(3))), "bent")
    with pytest.raises(ModelError, match=exact_message(differs(bent, 1, "placement rotation"))):
        K.ChainDynamics.from_models([plant(chain(), "ref"), bent])


def test_translation_tolerance_is_relative_to_the_reference() -> None:
    def at(x: float, name: str) -> SimpleNamespace:
        return plant(chain(first=pin.SE3(np.eye(3), np.array([x, 0.0, 0.0]))), name)

    # at the origin the tolerance is 1e-12 itself
    assert K.ChainDynamics.from_models([at(0.0, "ref"), at(1e-12, "b")]).n_plants == 2
    # at x = 3 it is 4e-12: identical plants pass, 2e-12 passes, 4.5e-12 does not
    assert K.ChainDynamics.from_models([at(3.0, "ref"), at(3.0, "b")]).n_plants == 2
    assert K.ChainDynamics.from_models([at(3.0, "ref"), at(3.0 + 2e-12, "b")]).n_plants == 2
    far = at(3.0 + 4.5e-12, "far")
    p = far.pinocchio_model.jointPlacements[1].translation
    with pytest.raises(
        ModelError,
        match=exact_message(
            differs(far, 1, f"placement translation {p} vs {np.array([3.0, 0, 0])}")
        ),
    ):
        K.ChainDynamics.from_models([at(3.0, "ref"), far])


def test_gravity_tolerance_is_relative_to_the_reference_gravity() -> None:
    def weighing(dz: float, name: str) -> SimpleNamespace:
        model = chain()
        model.gravity = pin.Motion(np.array([0.0, 0.0, -9.81 - dz]), np.zeros(3))
        return plant(model, name)

    ref = weighing(0.0, "ref")
    # tolerance 1e-12 × (1 + 9.81) = 1.081e-11
    assert K.ChainDynamics.from_models([ref, weighing(5e-12, "near")]).n_plants == 2
    far = weighing(1.13e-11, "far")
    g = np.array(far.pinocchio_model.gravity.linear)
    with pytest.raises(
        ModelError,
        match=exact_message(
            f"far (models[1]): gravity {g} differs from ref's {np.array([0.0, 0.0, -9.81])}: "
            "plants must share kinematics and gravity"
        ),
    ):
        K.ChainDynamics.from_models([ref, far])


def test_gravity_difference_of_exactly_the_tolerance_is_accepted() -> None:
    """Without gravity the tolerance is 1e-12 itself (1e-12 × (1 + 0)): a plant with gravity
    (1e-12, 0, 0) differs by exactly that and shares the reference's gravity."""

    def weighing(gx: float, name: str) -> SimpleNamespace:
        model = chain()
        model.gravity = pin.Motion(np.array([gx, 0.0, 0.0]), np.zeros(3))
        return plant(model, name)

    assert K.ChainDynamics.from_models([weighing(0.0, "ref"), weighing(1e-12, "b")]).n_plants == 2


# --------------------------------------------------------------------------------------------
# ChainDynamics: joint-vector arguments
# --------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def one_plant() -> K.ChainDynamics:
    return K.ChainDynamics.from_models([plant(chain())])


@pytest.fixture(scope="module")
def two_plants() -> K.ChainDynamics:
    return K.ChainDynamics.from_models([plant(chain()), plant(chain())])


@pytest.mark.parametrize(
    ("method", "bad"), [(m, i) for m, names in ARGUMENTS.items() for i in range(len(names))]
)
def test_wrong_shape_message_names_the_argument(
    one_plant: K.ChainDynamics, two_plants: K.ChainDynamics, method: str, bad: int
) -> None:
    name = ARGUMENTS[method][bad]
    for dyn, more in ((one_plant, " or (S, 2) for one plant"), (two_plants, "")):
        args = [np.zeros(2)] * len(ARGUMENTS[method])
        args[bad] = np.zeros(3)
        b = dyn.n_plants
        with pytest.raises(
            InvalidParameterError,
            match=exact_message(f"{name} must have shape (2,) or ({b}, 2){more}, got shape (3,)"),
        ):
            getattr(dyn, method)(*args)


# --------------------------------------------------------------------------------------------
# ChainDynamics: results against Pinocchio, batch shapes
# --------------------------------------------------------------------------------------------
def test_two_different_plants_against_pinocchio() -> None:
    """Plant 1 as built, plant 2 heavier (×1.7) with armature; every method per plant, for
    one state broadcast to both plants and for one state per plant."""
    joints = ("RZ", "RX", "PY")
    light, heavy = chain(joints), chain(joints, scale=1.7)
    heavy.armature = np.array([0.05, 0.02, 0.01])
    heavy.gravity = light.gravity = pin.Motion(np.array([0.0, -1.0, -9.81]), np.zeros(3))
    dyn = K.ChainDynamics.from_models([plant(light), plant(heavy)])
    rng = np.random.default_rng(3)
    shared = rng.uniform(-1.0, 1.0, (4, 3))
    per_plant = rng.uniform(-1.0, 1.0, (4, 2, 3))
    for q, dq, a, b in (tuple(shared), tuple(per_plant)):
        m = dyn.mass_matrix(q)
        c = dyn.coriolis_matrix(q, dq)
        results = {
            "M": m,
            "C": c,
            "G": dyn.gravity_torque(q),
            "N": dyn.nonlinear_effects(q, dq),
            "ID": dyn.inverse_dynamics(q, dq, a),
            "FD": dyn.forward_dynamics(q, dq, a),
            "SL": dyn.slotine_li(q, dq, a, b),
        }
        assert m.shape == c.shape == (2, 3, 3)
        assert all(results[k].shape == (2, 3) for k in ("G", "N", "ID", "FD", "SL"))
        for i, pm in enumerate((light, heavy)):
            data = pm.createData()
            qi, dqi, ai, bi = (np.broadcast_to(x, (2, 3))[i] for x in (q, dq, a, b))
            mi = pin.crba(pm, data, qi)
            mi = np.triu(mi) + np.triu(mi, 1).T
            ci = pin.computeCoriolisMatrix(pm, data, qi, dqi)
            gi = pin.computeGeneralizedGravity(pm, data, qi)
            want = {
                "M": mi,
                "C": ci,
                "G": gi,
                "N": pin.nonLinearEffects(pm, data, qi, dqi),
                "ID": pin.rnea(pm, data, qi, dqi, ai),
                "FD": pin.aba(pm, data, qi, dqi, ai),
                "SL": mi @ bi + ci @ ai + gi,
            }
            for key, value in want.items():
                np.testing.assert_allclose(results[key][i], value, rtol=1e-10, atol=1e-10)


def test_one_plant_takes_a_batch_of_states() -> None:
    pm = chain()
    dyn = K.ChainDynamics.from_models([plant(pm)])
    q = np.random.default_rng(4).uniform(-1.0, 1.0, (5, 2))
    assert dyn.mass_matrix(q).shape == (5, 2, 2)
    g = dyn.gravity_torque(q)
    assert g.shape == (5, 2)
    data = pm.createData()
    for qs, gs in zip(q, g, strict=True):
        np.testing.assert_allclose(gs, pin.computeGeneralizedGravity(pm, data, qs), atol=1e-12)
