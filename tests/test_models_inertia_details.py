"""Details of armcontrol.models.inertia: the exact messages and boundaries of the two checks,
and the exact repair checked against hand calculations and Pinocchio.

Expected repaired tensors come from the documented rules: a transfer c across revolute joint k
adds c (1 − a aᵀ) to link k and removes it from link k − 1 (c the least value that makes the
second-moment matrix Σ = ½ tr(I) 1 − I ⪰ δ 1, δ = margin × ½ tr(I)); a link that only turns
about w keeps wᵀ I w and is otherwise reshaped; a link that never turns has its Σ's eigenvalues
raised to δ. Exactness (same M, C, G) is checked with Pinocchio's crba, rnea and gravity.
"""

from __future__ import annotations

import re
from fractions import Fraction

import numpy as np
import pinocchio as pin
import pytest

from armcontrol.errors import InvalidParameterError, ModelError
from armcontrol.models import Manipulator, two_link_arm
from armcontrol.models.inertia import (
    MJ_MINVAL,
    check_physical_inertials,
    make_inertials_physical,
    rigid_body_problems,
)

W1 = "link 1 (moved by joint 'j1')"
W2 = "link 2 (moved by joint 'j2')"
W3 = "link 3 (moved by joint 'j3')"
BOUNDARY = (
    "are on the boundary of the triangle inequality A + B >= C (a flat body), where MuJoCo's "
    "check fails by rounding"
)
NO_REPAIR = (
    "No exact repair of link {k}: moving axis-symmetric inertia across its joint (or, on a "
    "link that only turns about one axis, reshaping the inertia about that axis) cannot make "
    "it physical"
)
HINT = (
    ". The joint-space dynamics are those of a physical arm: an exactly equivalent physical "
    "set of inertials exists (same M, C, G); load with repair_inertials=True (from_dh, "
    "from_urdf) or use make_inertials_physical on the Pinocchio model to get it"
)
RY = pin.utils.rotate("y", np.pi / 2)  # turns z onto x: the next joint is perpendicular
RX = pin.utils.rotate("x", np.pi / 2)  # turns z onto -y


def body(mass: float, tensor: object, lever: object = (0.1, 0.0, 0.0)) -> pin.Inertia:
    return pin.Inertia(float(mass), np.array(lever, dtype=float), np.array(tensor, dtype=float))


def chain(*links: tuple[object, np.ndarray, pin.Inertia], name: str = "chain") -> pin.Model:
    """A serial chain: (joint model or kind such as "RZ"/"PX", placement rotation, inertia)."""
    model = pin.Model()
    parent = 0
    for k, (joint, rot, inertia) in enumerate(links):
        jmodel = getattr(pin, f"JointModel{joint}")() if isinstance(joint, str) else joint
        placement = pin.SE3(rot, np.array([0.3, 0.0, 0.0]) if k else np.zeros(3))
        parent = model.addJoint(parent, jmodel, placement, f"j{k + 1}")
        model.appendBodyToJoint(parent, inertia, pin.SE3.Identity())
        model.inertias[parent] = inertia  # exactly these numbers (appending rounds them)
    model.name = name
    return model


def exact_message(text: str) -> str:
    return f"^{re.escape(text)}$"


def assert_same_dynamics(a: pin.Model, b: pin.Model, seed: int = 0) -> None:
    """Pinocchio's M, τ = M q̈ + C q̇ + G and G agree at random states."""
    da, db = a.createData(), b.createData()
    rng = np.random.default_rng(seed)
    for _ in range(20):
        q, dq, ddq = (rng.uniform(-2.0, 2.0, a.nv) for _ in range(3))
        ma, mb = pin.crba(a, da, q), pin.crba(b, db, q)
        np.testing.assert_allclose(np.triu(ma), np.triu(mb), rtol=0, atol=1e-12)
        np.testing.assert_allclose(
            pin.rnea(a, da, q, dq, ddq), pin.rnea(b, db, q, dq, ddq), rtol=0, atol=1e-11
        )
        np.testing.assert_allclose(
            pin.computeGeneralizedGravity(a, da, q),
            pin.computeGeneralizedGravity(b, db, q),
            rtol=0,
            atol=1e-11,
        )


def sigma_min(tensor: np.ndarray) -> float:
    """Smallest eigenvalue of Σ = ½ tr(I) 1 − I (half the triangle slack A + B − C)."""
    t = np.asarray(tensor)
    return float(np.linalg.eigvalsh(0.5 * np.trace(t) * np.eye(3) - t)[0])


def tensor_of(model: pin.Model, k: int) -> np.ndarray:
    return np.array(model.inertias[k].inertia)


# --------------------------------------------------------------------------------------------
# strict check (MuJoCo's conditions)
# --------------------------------------------------------------------------------------------
def test_strict_check_is_the_default_and_flags_a_mass_of_mj_minval() -> None:
    model = chain(("RZ", np.eye(3), body(MJ_MINVAL, np.eye(3))))
    want = [f"{W1}: mass 1e-15 kg is not > 0 (MuJoCo needs a positive mass on every moving body)"]
    assert check_physical_inertials(model) == want
    assert check_physical_inertials(model, strict=True) == want


def test_strict_check_flags_a_principal_moment_of_mj_minval() -> None:
    # (1e-15, 1, 1): the smallest moment is not > 0, and A + B = C up to 1e-15 (flat body)
    model = chain(("RZ", np.eye(3), body(1.0, np.diag([MJ_MINVAL, 1.0, 1.0]))))
    assert check_physical_inertials(model) == [
        f"{W1}: principal moments of inertia (1e-15, 1, 1) kg·m² about the centre of mass are "
        "not all > 0",
        f"{W1}: principal moments (1e-15, 1, 1) kg·m² {BOUNDARY}; the largest is about axis "
        "(0, 0, 1) of the joint frame",
    ]
    # the load-time check accepts this slender rod
    assert check_physical_inertials(model, strict=False) == []


def test_strict_check_flat_body_exactly_on_the_boundary() -> None:
    # A + B = C exactly (deficit 0): the boundary message, not a broken inequality
    model = chain(("RZ", np.eye(3), body(1.0, np.diag([0.5, 0.5, 1.0]))))
    assert check_physical_inertials(model) == [
        f"{W1}: principal moments (0.5, 0.5, 1) kg·m² {BOUNDARY}; the largest is about axis "
        "(0, 0, 1) of the joint frame"
    ]


def test_strict_check_broken_triangle_inequality_names_the_deficit() -> None:
    model = chain(("RZ", np.eye(3), body(1.0, np.diag([1.0, 2.0, 3.5]))))
    assert check_physical_inertials(model) == [
        f"{W1}: principal moments (1, 2, 3.5) kg·m² break the triangle inequality "
        "1 + 2 >= 3.5 (short by 0.5 kg·m²); the largest is about axis (0, 0, 1) of the joint "
        "frame"
    ]


def test_strict_triangle_tolerance_is_relative_to_the_largest_moment() -> None:
    # Slack 1e-12 below C = 10: within 1e-12 × C, so flagged as on the boundary.
    model = chain(("RZ", np.eye(3), body(1.0, np.diag([5.0, 5.0 + 1e-12, 10.0]))))
    (msg,) = check_physical_inertials(model)
    assert msg.startswith(f"{W1}: principal moments (5, 5, 10) kg·m² {BOUNDARY}")
    # Slack exactly 1e-12 × C (all values exact in binary): the boundary itself passes.
    tol = 2.0**-40
    c = 0.9094947017729282  # 1e-12 * c rounds to exactly 2**-40
    assert 1e-12 * c == tol and c - c / 2 - (c / 2 + tol) == -tol
    exact = chain(("RZ", np.eye(3), body(1.0, np.diag([c / 2, c / 2 + tol, c]))))
    assert check_physical_inertials(exact) == []


def test_strict_check_no_triangle_message_when_no_moment_is_positive() -> None:
    # (pin.Inertia refuses such a tensor; its dynamic parameters do not)
    params = np.array([1.0, 0.0, 0.0, 0.0, -1.0, 0.0, -1.0, 0.0, 0.0, 0.0])
    model = chain(("RZ", np.eye(3), pin.Inertia.FromDynamicParameters(params)))
    assert check_physical_inertials(model) == [
        f"{W1}: principal moments of inertia (-1, -1, 0) kg·m² about the centre of mass are "
        "not all > 0"
    ]


def test_strict_check_of_a_physical_chain_is_empty_and_skips_the_universe() -> None:
    fat = body(1.0, np.diag([0.3, 0.7, 0.9]))
    assert check_physical_inertials(chain(("RZ", np.eye(3), fat), ("RZ", RY, fat))) == []


@pytest.mark.parametrize("strict", [True, False])
def test_check_of_a_model_without_joints_is_empty(strict: bool) -> None:
    """No moving link, nothing to report: an empty list, whichever check."""
    assert check_physical_inertials(pin.Model(), strict=strict) == []


def test_strict_check_covers_every_link() -> None:
    fat, flat = body(1.0, np.diag([0.3, 0.7, 0.9])), body(1.0, np.diag([1.0, 2.0, 3.5]))
    problems = check_physical_inertials(chain(("RZ", np.eye(3), flat), ("RZ", RY, fat)))
    assert [p.split(":")[0] for p in problems] == [W1]
    problems = check_physical_inertials(chain(("RZ", np.eye(3), fat), ("RZ", RY, flat)))
    assert [p.split(":")[0] for p in problems] == [W2]


# --------------------------------------------------------------------------------------------
# load-time check
# --------------------------------------------------------------------------------------------
def test_rigid_body_massless_message_mentions_inertia_only_if_there_is_some() -> None:
    base = (
        "w: mass 0 kg is not > 0 (every moving link must have a mass: a massless link makes "
        "M(q) singular or is not a body"
    )
    assert rigid_body_problems(0.0, np.zeros((3, 3)), "w") == [base + ")"]
    assert rigid_body_problems(0.0, np.eye(3), "w") == [
        base + "; a body without mass has no inertia either)"
    ]


def test_rigid_body_mass_of_mj_minval_is_not_a_mass() -> None:
    (msg,) = rigid_body_problems(MJ_MINVAL, np.eye(3), "w")
    assert msg.startswith("w: mass 1e-15 kg is not > 0")
    assert rigid_body_problems(2 * MJ_MINVAL, np.eye(3), "w") == []


def test_rigid_body_tensor_of_exact_fractions_is_checked_as_floats() -> None:
    tensor = [[Fraction(1, 2) if i == j else Fraction(0) for j in range(3)] for i in range(3)]
    assert rigid_body_problems(1.0, tensor, "w") == []
    tensor[2][2] = Fraction(3, 2)  # 0.5 + 0.5 < 1.5
    (msg,) = rigid_body_problems(1.0, tensor, "w")
    assert "break the triangle inequality 0.5 + 0.5 >= 1.5 (short by 0.5 kg·m²)" in msg


@pytest.mark.parametrize("tensor", [np.eye(2), np.full((3, 3), np.nan)], ids=["2x2", "nan"])
def test_rigid_body_tensor_must_be_finite_3x3(tensor: np.ndarray) -> None:
    assert rigid_body_problems(1.0, tensor, "w") == [
        "w: inertia tensor must be a finite (3, 3) array"
    ]


def test_rigid_body_negative_diagonal_within_the_tolerance_is_still_refused() -> None:
    # smallest eigenvalue -1e-9 is within 1e-6 × (A + B + C), but I_xx < 0 is no body
    assert rigid_body_problems(1.0, np.diag([-1e-9, 1.0, 1.0]), "w") == [
        "w: principal moments of inertia (-1e-09, 1, 1) kg·m² about the centre of mass include "
        "a negative one: no body has a negative moment of inertia (is a sign or an off-diagonal "
        "term wrong?)"
    ]


def test_rigid_body_broken_triangle_message() -> None:
    assert rigid_body_problems(1.0, np.diag([1.0, 2.0, 3.5]), "w") == [
        "w: principal moments of inertia (1, 2, 3.5) kg·m² about the centre of mass break the "
        "triangle inequality 1 + 2 >= 3.5 (short by 0.5 kg·m²): no body has them (for a flat "
        "plate, A + B = C)"
    ]


def _rotated_xy(moments: tuple[float, float, float]) -> np.ndarray:
    """diag(moments) turned 45° about z: the x-y diagonal is the mean of the first two."""
    r = pin.utils.rotate("z", np.pi / 4)
    return r @ np.diag(moments) @ r.T


@pytest.mark.parametrize(
    ("mass", "tensor"),
    [
        (MJ_MINVAL, np.eye(3)),  # a mass of exactly MJ_MINVAL
        # a small body whose deficit 1e-6 exceeds 1e-6 × (A + B + C) = 2e-7
        (1.0, np.diag([0.05, 0.05, 0.1 + 1e-6])),
        # indefinite, with a positive diagonal: principal moments (-0.1, 0.1, 0.3)
        (1.0, np.array([[0.1, 0.2, 0.0], [0.2, 0.1, 0.0], [0.0, 0.0, 0.1]])),
        # smallest moment -1e-6 (within the tolerance) and a positive diagonal, but the
        # triangle deficit 3e-6 is above the tolerance 2e-6
        (1.0, _rotated_xy((-1e-6, 1.0, 1.0 + 2e-6))),
    ],
    ids=["minval-mass", "small-deficit", "indefinite", "near-zero-moment"],
)
def test_load_check_of_a_chain_finds_what_the_link_check_finds(
    mass: float, tensor: np.ndarray
) -> None:
    """The model check (strict=False) is rigid_body_problems on every link, even next to a
    much larger link (tolerances are per link)."""
    want = rigid_body_problems(mass, tensor, W2)
    assert len(want) == 1
    big = body(1.0, 10.0 * np.eye(3))
    model = chain(("RZ", np.eye(3), big), ("RZ", RY, body(mass, tensor)))
    assert check_physical_inertials(model, strict=False) == want


# --------------------------------------------------------------------------------------------
# refusal at load
# --------------------------------------------------------------------------------------------
def test_refusal_lists_every_link_and_suggests_the_repair() -> None:
    flat = np.diag([0.1, 0.3, 1.0])  # 0.1 + 0.3 < 1: no body, but a planar arm feels only zz
    model = chain(("RZ", np.eye(3), body(1.0, flat)), ("RZ", np.eye(3), body(1.0, flat)))
    problems = [rigid_body_problems(1.0, flat, w)[0] for w in (W1, W2)]
    want = f"mine: not a physical rigid body: {problems[0]}; {problems[1]}{HINT}"
    with pytest.raises(ModelError, match=exact_message(want)):
        Manipulator(model, "mine")


def test_refusal_of_a_negative_first_link_mass_has_no_hint() -> None:
    """-1.5 kg on link 1, centre of mass on the joint axis: make_inertials_physical with its
    defaults (root_mass 1 kg) leaves -0.5 kg and raises, so the refusal cannot say that
    repair_inertials=True helps (repair_hint: empty when no exact repair makes every link a
    rigid body)."""
    tensor = np.diag([0.3, 0.7, 0.9])
    model = chain(("RZ", np.eye(3), body(-1.5, tensor, lever=(0.0, 0.0, 0.2))))
    (problem,) = rigid_body_problems(-1.5, tensor, W1)
    with pytest.raises(
        ModelError, match=exact_message(f"neg: not a physical rigid body: {problem}")
    ):
        Manipulator(model, "neg")
    with pytest.raises(ModelError, match=re.escape(NO_REPAIR.format(k=1))):
        make_inertials_physical(model)


def test_refusal_without_an_exact_repair_has_no_hint() -> None:
    fat = body(1.0, np.diag([0.3, 0.7, 0.9]))
    model = chain(("RZ", np.eye(3), fat), ("RZ", RY, body(0.0, np.zeros((3, 3)))))
    (problem,) = rigid_body_problems(0.0, np.zeros((3, 3)), W2)
    with pytest.raises(
        ModelError, match=exact_message(f"mine: not a physical rigid body: {problem}")
    ):
        Manipulator(model, "mine")


# --------------------------------------------------------------------------------------------
# the exact repair: arguments and the Manipulator path
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["margin", "root_mass"])
@pytest.mark.parametrize("value", [0.0, -1.0])
def test_repair_arguments_must_be_positive(name: str, value: float) -> None:
    model = chain(("RZ", np.eye(3), body(1.0, np.eye(3))))
    with pytest.raises(
        InvalidParameterError, match=exact_message(f"{name} must be finite and > 0, got {value!r}")
    ):
        make_inertials_physical(model, **{name: value})


def test_repair_refuses_a_branched_model_by_name() -> None:
    model = chain(("RZ", np.eye(3), body(1.0, np.eye(3))), ("RZ", RY, body(1.0, np.eye(3))))
    model.addJoint(1, pin.JointModelRZ(), pin.SE3.Identity(), "j3")
    model.name = "tree"
    with pytest.raises(
        ModelError,
        match=exact_message(
            "tree: joint 'j3' hangs off joint 'j1', not the previous joint: not a serial chain"
        ),
    ):
        make_inertials_physical(model)


def test_repair_of_a_branched_manipulator_names_the_robot() -> None:
    """A Manipulator holds a tree (it checks nq == nv only); the repair refuses it under the
    robot's name, not the Pinocchio model's."""
    model = chain(("RZ", np.eye(3), body(1.0, np.eye(3))), ("RZ", RY, body(1.0, np.eye(3))))
    j3 = model.addJoint(1, pin.JointModelRZ(), pin.SE3.Identity(), "j3")
    model.appendBodyToJoint(j3, body(1.0, np.eye(3)), pin.SE3.Identity())
    robot = Manipulator(model, "tree")
    with pytest.raises(
        ModelError,
        match=exact_message(
            "tree: joint 'j3' hangs off joint 'j1', not the previous joint: not a serial chain"
        ),
    ):
        make_inertials_physical(robot)


def test_repair_of_a_manipulator_keeps_its_kind_name_and_extras() -> None:
    """The two-link arm's links are slender rods along x (A = 0, B = C): each becomes
    (2 δ, B, C) with δ = margin × B, keeping the moment about its joint axis z."""
    arm = two_link_arm()
    fixed = make_inertials_physical(arm, margin=0.1, root_mass=3.0)
    assert type(fixed) is type(arm) and fixed.name == arm.name
    assert fixed.tool_placement == arm.tool_placement
    np.testing.assert_array_equal(fixed.joint_limits, arm.joint_limits)
    np.testing.assert_array_equal(fixed.velocity_limits, arm.velocity_limits)
    for k in (1, 2):
        old, new = tensor_of(arm.pinocchio_model, k), tensor_of(fixed.pinocchio_model, k)
        b = old[2, 2]
        assert old[0, 0] == 0.0 and old[1, 1] == b
        np.testing.assert_allclose(new, np.diag([0.2 * b, b, b]), rtol=1e-12, atol=1e-15)
    assert_same_dynamics(fixed.pinocchio_model, arm.pinocchio_model)


# --------------------------------------------------------------------------------------------
# the exact repair: links that only turn about one axis
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("joint", "along"),
    [("RX", 1), ("RY", 2), ("RZ", 0)],  # rods along y, z, x: ⊥ the joint axis
)
@pytest.mark.parametrize("margin", [1e-3, 0.1])
def test_first_link_rod_is_reshaped_about_its_axis(joint: str, along: int, margin: float) -> None:
    """Σ of the rod is 1 along its length; the ⊥ block is redistributed to (1 − δ, δ) and the
    axial part lifted to δ = margin × tr Σ = margin, so I' has 2 δ where the rod had 0."""
    rod = np.ones(3)
    rod[along] = 0.0
    raw = chain((joint, np.eye(3), body(1.0, np.diag(rod))))
    fixed = make_inertials_physical(raw, margin=margin)
    want = rod.copy()
    want[along] = 2.0 * margin
    np.testing.assert_allclose(tensor_of(fixed, 1), np.diag(want), rtol=0, atol=1e-15)
    assert check_physical_inertials(fixed) == []
    assert_same_dynamics(fixed, raw)


def test_first_link_whose_axial_moment_is_below_twice_the_margin_is_refused() -> None:
    """Link 1 turns about z only, with moments (3, 1, 1): only its moment C = 1 about z is
    kept, the trace of Σ's block ⊥ z, which two eigenvalues ⪰ δ = margin × ½ tr I = margin
    × 2.5 need at least 2 δ of. Margin 0.19: δ = 0.475 and the repair keeps the margin;
    margin 0.2 (1 + 5e-10): 2 δ = 1 + 5e-10 > C, no repair keeps it, so none is made."""
    raw = chain(("RZ", np.eye(3), body(1.0, np.diag([3.0, 1.0, 1.0]))))
    fixed = make_inertials_physical(raw, margin=0.19)
    assert sigma_min(tensor_of(fixed, 1)) >= 0.475 * (1 - 1e-12)
    assert tensor_of(fixed, 1)[2, 2] == pytest.approx(1.0, rel=1e-14)
    with pytest.raises(ModelError, match=re.escape(NO_REPAIR.format(k=1))):
        make_inertials_physical(raw, margin=0.2 * (1 + 5e-10))


def test_first_link_short_only_along_its_axis_gets_the_least_axial_lift() -> None:
    """(0.5, 0.5, 1) about z: Σ = (0.5, 0.5, 0); margin 0.4 asks Σ ⪰ δ = 0.4 (tr Σ = 1), so
    Σ_zz becomes 0.4 and I' = 1.4 · 1 − Σ' = (0.9, 0.9, 1)."""
    raw = chain(("RZ", np.eye(3), body(1.0, np.diag([0.5, 0.5, 1.0]))))
    fixed = make_inertials_physical(raw, margin=0.4)
    np.testing.assert_allclose(tensor_of(fixed, 1), np.diag([0.9, 0.9, 1.0]), atol=1e-15)
    assert_same_dynamics(fixed, raw)


def test_first_link_with_a_cross_term_gets_the_schur_complement_lift() -> None:
    """Σ = [[a, 0, e], [0, a, 0], [e, 0, s]] with Σ_zz = s too small: the least Σ'_zz with
    Σ' ⪰ δ is δ + e² / (a − δ) (Schur complement), the rest of Σ kept."""
    a, e, s, margin = 0.5, 0.1, 0.0, 0.01
    sig = np.array([[a, 0.0, e], [0.0, a, 0.0], [e, 0.0, s]])
    raw = chain(("RZ", np.eye(3), body(1.0, np.trace(sig) * np.eye(3) - sig)))
    fixed = make_inertials_physical(raw, margin=margin)
    delta = margin * np.trace(sig)
    want = sig.copy()
    want[2, 2] = delta + e**2 / (a - delta)
    np.testing.assert_allclose(tensor_of(fixed, 1), np.trace(want) * np.eye(3) - want, atol=1e-14)
    assert sigma_min(tensor_of(fixed, 1)) == pytest.approx(delta, rel=1e-9)
    assert_same_dynamics(fixed, raw)


def test_first_link_with_a_perpendicular_moment_exactly_at_the_margin() -> None:
    """Σ's ⊥ block (a, b) with b = δ exactly: redistributed as (t − δ, δ), the cross term
    dropped, Σ_zz lifted to δ: I' = (2 δ, a + δ, a + δ) about z, x, y in that order."""
    a, e, margin = 0.5, 0.1, 0.1
    b = 0.05 / 0.9  # = margin × (a + b): tr Σ = a + b, Σ_zz = 0
    sig = np.array([[a, 0.0, e], [0.0, b, 0.0], [e, 0.0, 0.0]])
    raw = chain(("RZ", np.eye(3), body(1.0, np.trace(sig) * np.eye(3) - sig)))
    fixed = make_inertials_physical(raw, margin=margin)
    delta = margin * (a + b)
    want = np.diag([a, delta, delta])
    np.testing.assert_allclose(tensor_of(fixed, 1), np.trace(want) * np.eye(3) - want, atol=1e-12)
    assert_same_dynamics(fixed, raw)


def test_oblique_axis_rod_keeps_its_moment_about_the_axis() -> None:
    axis = np.ones(3) / np.sqrt(3.0)
    joint = pin.JointModelRevoluteUnaligned(axis)
    raw = chain((joint, np.eye(3), body(1.0, np.diag([0.0, 1.0, 1.0]))))
    fixed = make_inertials_physical(raw)
    new = tensor_of(fixed, 1)
    assert axis @ new @ axis == pytest.approx(2.0 / 3.0, rel=1e-12)
    assert sigma_min(new) == pytest.approx(1e-3, rel=1e-9)  # δ = margin × tr Σ = margin
    assert check_physical_inertials(fixed) == []
    assert_same_dynamics(fixed, raw)


def test_planar_second_link_is_reshaped_about_its_axis() -> None:
    rod = body(1.0, np.diag([0.0, 1.0, 1.0]))
    raw = chain(("RZ", np.eye(3), rod), ("RZ", np.eye(3), rod))
    fixed = make_inertials_physical(raw)
    for k in (1, 2):
        np.testing.assert_allclose(tensor_of(fixed, k), np.diag([2e-3, 1.0, 1.0]), atol=1e-15)
    assert_same_dynamics(fixed, raw)


def test_a_later_joint_does_not_decide_how_the_first_link_turns() -> None:
    """Joint 2 (about x) is perpendicular to joint 1 (about z); link 1 still only turns
    about z and is reshaped about it."""
    raw = chain(
        ("RZ", np.eye(3), body(1.0, np.diag([0.0, 1.0, 1.0]))),
        ("RX", np.eye(3), body(1.0, np.diag([0.3, 0.7, 0.9]))),
    )
    fixed = make_inertials_physical(raw)
    np.testing.assert_allclose(tensor_of(fixed, 1), np.diag([2e-3, 1.0, 1.0]), atol=1e-15)
    np.testing.assert_array_equal(tensor_of(fixed, 2), tensor_of(raw, 2))
    assert_same_dynamics(fixed, raw)


# --------------------------------------------------------------------------------------------
# the exact repair: prismatic joints
# --------------------------------------------------------------------------------------------
def test_link_on_a_first_prismatic_joint_never_turns() -> None:
    """Link 1 (on a slider) never turns: Σ = (0.5, 0.5, −0.5) gets its eigenvalues raised to
    δ = 1e-3 × 0.5, I' = (0.5 + δ, 0.5 + δ, 1). Link 2 then turns only about x: the rod
    along y is reshaped about x to (1, 2 δ₂, 1), δ₂ = 1e-3."""
    raw = chain(
        ("PZ", np.eye(3), body(1.0, np.diag([0.0, 0.0, 1.0]))),
        ("RX", np.eye(3), body(1.0, np.diag([1.0, 0.0, 1.0]))),
    )
    fixed = make_inertials_physical(raw)
    np.testing.assert_allclose(tensor_of(fixed, 1), np.diag([0.5005, 0.5005, 1.0]), atol=1e-15)
    np.testing.assert_allclose(tensor_of(fixed, 2), np.diag([1.0, 2e-3, 1.0]), atol=1e-15)
    assert check_physical_inertials(fixed) == []
    assert_same_dynamics(fixed, raw)


def test_link_after_a_slider_turns_like_the_link_before() -> None:
    """Joint 2 slides along x: link 2 turns only about z (joint 1's axis) and its rod along x
    is reshaped about z. Link 3 (about y, so turning about two axes) breaks the triangle
    inequality along y and takes c = δ₃ + 0.05 across joint 3 from link 2."""
    raw = chain(
        ("RZ", np.eye(3), body(1.0, np.diag([0.3, 0.7, 0.9]))),
        ("PX", np.eye(3), body(1.0, np.diag([0.0, 1.0, 1.0]))),
        ("RY", np.eye(3), body(1.0, np.diag([1.0, 2.1, 1.0]))),
    )
    fixed = make_inertials_physical(raw)
    c = 1e-3 * 2.05 + 0.05  # Σ₃ = (1.05, −0.05, 1.05)
    np.testing.assert_allclose(tensor_of(fixed, 3), np.diag([1 + c, 2.1, 1 + c]), atol=1e-14)
    # link 2 lost c (1 − y yᵀ), then was reshaped about z: I' = (2 δ₂, 1 − c, 1 − c)
    np.testing.assert_allclose(tensor_of(fixed, 2), np.diag([2e-3, 1 - c, 1 - c]), atol=1e-14)
    np.testing.assert_array_equal(tensor_of(fixed, 1), tensor_of(raw, 1))
    assert check_physical_inertials(fixed) == []
    assert_same_dynamics(fixed, raw)


def test_no_transfer_across_a_prismatic_joint() -> None:
    flat = np.diag([1.0, 2.0, 3.5])
    raw = chain(
        ("RZ", np.eye(3), body(1.0, np.diag([0.3, 0.7, 0.9]))),
        ("RX", np.eye(3), body(1.0, np.diag([0.3, 0.7, 0.9]))),
        ("PZ", np.eye(3), body(1.0, flat)),
    )
    prefix = (
        f"{W3}: principal moments (1, 2, 3.5) kg·m² break the triangle inequality 1 + 2 >= 3.5 "
        "(short by 0.5 kg·m²); the largest is about axis ("
    )
    suffix = ") of the joint frame. " + NO_REPAIR.format(k=3)
    with pytest.raises(ModelError, match=f"^{re.escape(prefix)}[-0-9e., ]+{re.escape(suffix)}$"):
        make_inertials_physical(raw)


def test_massless_link_on_a_first_prismatic_joint_cannot_be_repaired() -> None:
    raw = chain(
        ("PZ", np.eye(3), body(0.0, np.zeros((3, 3)))),
        ("RZ", np.eye(3), body(1.0, np.eye(3))),
    )
    with pytest.raises(
        ModelError,
        match=exact_message(
            f"{W1}: mass 0 kg; MuJoCo needs a positive mass and a link on a prismatic joint "
            "cannot take one without changing the dynamics"
        ),
    ):
        make_inertials_physical(raw)


# --------------------------------------------------------------------------------------------
# the exact repair: masses
# --------------------------------------------------------------------------------------------
def test_first_link_of_mass_mj_minval_gets_the_root_mass_on_its_axis() -> None:
    raw = chain(
        ("RZ", np.eye(3), body(MJ_MINVAL, np.eye(3), lever=(0.1, 0.2, 0.3))),
        ("RX", np.eye(3), body(1.0, np.diag([0.3, 0.7, 0.9]))),
    )
    fixed = make_inertials_physical(raw, root_mass=2.0)
    assert fixed.inertias[1].mass == pytest.approx(2.0 + MJ_MINVAL, rel=1e-15)
    # the point mass sits at (0, 0, 0.3), the lever's projection on the joint axis
    np.testing.assert_allclose(fixed.inertias[1].lever, [0.0, 0.0, 0.3], atol=1e-15)
    assert_same_dynamics(fixed, raw)


@pytest.mark.parametrize("mass", [0.0, MJ_MINVAL])
@pytest.mark.parametrize("n", [2, 3])
def test_massless_later_link_cannot_be_repaired(mass: float, n: int) -> None:
    fat = body(1.0, np.diag([0.3, 0.7, 0.9]))
    links = [("RZ", np.eye(3), fat), ("RZ", RY, body(mass, np.eye(3))), ("RZ", RY, fat)][:n]
    with pytest.raises(
        ModelError,
        match=exact_message(
            f"{W2}: mass {mass:g} kg; MuJoCo needs a positive mass, and only the first link "
            "(whose points on the joint-1 axis never move) can take one without changing the "
            "dynamics: no exact repair"
        ),
    ):
        make_inertials_physical(chain(*links))


# --------------------------------------------------------------------------------------------
# the exact repair: transfers across joints
# --------------------------------------------------------------------------------------------
def test_last_link_takes_the_least_axis_symmetric_inertia_from_its_parent() -> None:
    """Link 2 (joint 2 perpendicular to joint 1) is (1, 1, 2.1) about its axis z: Σ₂_zz =
    −0.05, so c = δ + 0.05 with δ = 1e-3 × tr Σ₂ = 2.05e-3 moves across joint 2: link 2 gets
    c (1 − z zᵀ), link 1 loses c (1 − a aᵀ), a = joint 2's axis in link 1's frame = x."""
    raw = chain(
        ("RZ", np.eye(3), body(1.0, np.eye(3))),
        ("RZ", RY, body(1.0, np.diag([1.0, 1.0, 2.1]))),
    )
    fixed = make_inertials_physical(raw)
    c = 2.05e-3 + 0.05
    np.testing.assert_allclose(tensor_of(fixed, 2), np.diag([1 + c, 1 + c, 2.1]), atol=1e-14)
    np.testing.assert_allclose(tensor_of(fixed, 1), np.diag([1.0, 1 - c, 1 - c]), atol=1e-14)
    for k in (1, 2):
        assert fixed.inertias[k].mass == raw.inertias[k].mass
        np.testing.assert_array_equal(fixed.inertias[k].lever, raw.inertias[k].lever)
    assert check_physical_inertials(fixed) == []
    assert_same_dynamics(fixed, raw)


def test_a_small_link_just_above_the_margin_across_its_axis_takes_the_least_transfer() -> None:
    """Link 2 (joint 2 perpendicular to joint 1, tr Σ₂ = 0.01, so δ = 1e-5) has Σ₂ with
    eigenvalues δ + 1e-12 and 0.0105 across its axis z and σ_z < 0 along it: Σ₂ + c z zᵀ ⪰ δ
    holds from c = δ − σ_z on, so the least transfer exists (the block ⊥ z is above δ) and is
    made: link 2 gets c (1 − z zᵀ), M, C and G stay the same."""
    delta = 1e-5
    s_x, s_y = delta + 1e-12, 0.0105
    s_z = 0.01 - s_x - s_y
    turn = pin.utils.rotate("z", np.pi / 4)  # keeps every diagonal moment of I positive
    sigma = turn @ np.diag([s_x, s_y, s_z]) @ turn.T
    tensor = np.trace(sigma) * np.eye(3) - sigma
    raw = chain(
        ("RZ", np.eye(3), body(1.0, np.diag([0.3, 0.7, 0.9]))), ("RZ", RY, body(1.0, tensor))
    )
    fixed = make_inertials_physical(raw)
    c = delta - s_z
    np.testing.assert_allclose(
        tensor_of(fixed, 2), tensor + c * np.diag([1.0, 1.0, 0.0]), rtol=0, atol=1e-15
    )
    assert check_physical_inertials(fixed) == []
    assert_same_dynamics(fixed, raw)


def test_a_child_with_slack_gives_inertia_to_its_parent() -> None:
    """Link 1 is a rod along its own axis (no moment about it: nothing to reshape); link 2
    (fat, joint 2 perpendicular) gives it c (1 − a aᵀ) across joint 2: c = δ − ½ (negative:
    link 2 keeps Σ ⪰ δ = 1e-3 × 1.5)."""
    raw = chain(
        ("RZ", np.eye(3), body(1.0, np.diag([0.01, 0.01, 0.0]), lever=(0.0, 0.0, 0.1))),
        ("RZ", RY, body(1.0, np.eye(3))),
    )
    fixed = make_inertials_physical(raw)
    c = 1.5e-3 - 0.5
    np.testing.assert_allclose(tensor_of(fixed, 2), np.diag([1 + c, 1 + c, 1.0]), atol=1e-14)
    # link 1 now has the moment −c about its axis z (joint 2's axis x is ⊥ z)
    assert tensor_of(fixed, 1)[2, 2] == pytest.approx(-c, rel=1e-12)
    assert check_physical_inertials(fixed) == []
    assert_same_dynamics(fixed, raw)


def test_physical_links_are_kept_bit_for_bit() -> None:
    """Links 1 and 2 are physical with little slack along their axes (Σ_zz = 5e-4 < δ);
    link 3 is physical with values that a round trip through Σ would change in the last bit."""
    slim = body(1.0, np.diag([1.0, 1.0, 1.999]))
    raw = chain(
        ("RZ", np.eye(3), slim), ("RZ", RY, slim), ("RZ", RX, body(1.0, np.diag([0.3, 0.7, 0.9])))
    )
    assert check_physical_inertials(raw) == []
    fixed = make_inertials_physical(raw)
    for k in (1, 2, 3):
        np.testing.assert_array_equal(tensor_of(fixed, k), tensor_of(raw, k))
        np.testing.assert_array_equal(fixed.inertias[k].lever, raw.inertias[k].lever)
        assert fixed.inertias[k].mass == raw.inertias[k].mass


def test_failure_after_a_transfer_names_the_amount_and_the_joint() -> None:
    """Link 3 (1, 1, 2.2) needs c = 2.1e-3 + 0.1 from link 2 across joint 3 (axis ±y in link
    2's frame); link 2 (Σ = (1, 0.01, 1)) is then short along y, ⊥ its own axis z: no
    transfer across joint 2 can fix that."""
    raw = chain(
        ("RZ", np.eye(3), body(1.0, np.eye(3))),
        ("RZ", RY, body(1.0, np.diag([1.01, 2.0, 1.01]))),
        ("RZ", RX, body(1.0, np.diag([1.0, 1.0, 2.2]))),
    )
    prefix = (
        f"{W2} (after moving 0.102 kg·m² across joint 3): principal moments (0.9079, 0.9079, "
        "2) kg·m² break the triangle inequality 0.9079 + 0.9079 >= 2 (short by 0.184 kg·m²); "
        "the largest is about axis ("
    )
    suffix = ") of the joint frame. " + NO_REPAIR.format(k=2)
    with pytest.raises(ModelError, match=f"^{re.escape(prefix)}[-0-9e., ]+{re.escape(suffix)}$"):
        make_inertials_physical(raw)


def test_margin_a_link_cannot_have_is_refused() -> None:
    """A rod along x turning about z keeps tr of Σ's ⊥ block (its moment 1 about z), so
    Σ' ⪰ δ needs 1 ≥ 2 δ: margin 0.6 (δ = 0.6) cannot be given, margin 0.4 can."""
    raw = chain(("RZ", np.eye(3), body(1.0, np.diag([0.0, 1.0, 1.0]))))
    assert sigma_min(tensor_of(make_inertials_physical(raw, margin=0.4), 1)) == pytest.approx(0.4)
    prefix = (
        f"{W1}: principal moments of inertia (0, 1, 1) kg·m² about the centre of mass are not "
        f"all > 0; {W1}: principal moments (0, 1, 1) kg·m² {BOUNDARY}; the largest is about "
        "axis ("
    )
    suffix = ") of the joint frame. " + NO_REPAIR.format(k=1)
    with pytest.raises(ModelError, match=f"^{re.escape(prefix)}[-0-9e., ]+{re.escape(suffix)}$"):
        make_inertials_physical(raw, margin=0.6)


def test_transfer_cannot_fix_a_short_perpendicular_moment() -> None:
    """Link 2 turns about two axes; Σ₂ = (1, 5e-4, −4e-4) is short along its axis z (fixable by
    a transfer) but also has 5e-4 < δ = 1e-3 × tr Σ₂ along y, ⊥ the axis, which no transfer
    across joint 2 changes: refused rather than repaired with a smaller margin."""
    sig = np.diag([1.0, 5e-4, -4e-4])
    raw = chain(
        ("RZ", np.eye(3), body(1.0, np.eye(3))),
        ("RZ", RY, body(1.0, np.trace(sig) * np.eye(3) - sig)),
    )
    prefix = (
        f"{W2}: principal moments (0.0001, 0.9996, 1.0005) kg·m² break the triangle inequality "
        "0.0001 + 0.9996 >= 1.0005 (short by 0.0008 kg·m²); the largest is about axis ("
    )
    suffix = ") of the joint frame. " + NO_REPAIR.format(k=2)
    with pytest.raises(ModelError, match=f"^{re.escape(prefix)}[-0-9e., ]+{re.escape(suffix)}$"):
        make_inertials_physical(raw)


def test_zero_component_of_the_largest_axis_is_written_without_a_sign() -> None:
    """The largest principal axis of this tensor lies in the y-z plane: eigenvector of
    [[0.6, 0.25], [0.25, 0.5]] for 0.55 + √(0.05² + 0.25²), ∝ (0.25, 0.204951); its x
    component is 0 (LAPACK returns it as −0.0 here), and written as 0."""
    tensor = np.array([[0.1, 0.0, 0.0], [0.0, 0.6, 0.25], [0.0, 0.25, 0.5]])
    (msg,) = check_physical_inertials(chain(("RZ", np.eye(3), body(1.0, tensor))))
    head = (
        f"{W1}: principal moments (0.1, 0.295049, 0.804951) kg·m² break the triangle "
        "inequality 0.1 + 0.295049 >= 0.804951 (short by 0.41 kg·m²); the largest is about axis "
    )
    # either sign of the axis, the same for both components
    tail = r"\(0, (?P<sign>-?)0\.773, (?P=sign)0\.634\) of the joint frame"
    assert re.fullmatch(re.escape(head) + tail, msg), msg
