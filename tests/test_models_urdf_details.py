"""URDF loader and writer in detail: full error messages, defaults of absent attributes, the
warning about what is ignored, the inertia repair with locked joints, names kept by to_urdf.

Expected dynamics come from Pinocchio's own URDF parser (``pin.buildModelFromXML``) and its
``buildReducedModel``; expected defaults from the URDF specification and the docstrings of
:func:`from_urdf` and :func:`to_urdf`.
"""

from __future__ import annotations

import os
import pathlib
import re
import subprocess
import sys
import types
import warnings

import numpy as np
import pinocchio as pin
import pytest

from armcontrol.errors import (
    InvalidParameterError,
    InvalidTypeError,
    JointLockError,
    ModelError,
    ModelWarning,
)
from armcontrol.models import (
    Manipulator,
    check_physical_inertials,
    make_inertials_physical,
    puma560,
)
from armcontrol.models.inertia import rigid_body_problems
from armcontrol.models.urdf import from_urdf, shipped_urdf, to_urdf
from helpers import assert_same_dynamics, pinocchio_locked

LIMIT = '<limit lower="-1" upper="1" effort="1" velocity="2"/>'


# -- building blocks -------------------------------------------------------------------------
def _inertial(
    mass: float = 1.0,
    com: str = "0 0 0",
    diag: tuple[float, float, float] = (0.01, 0.02, 0.03),
) -> str:
    ixx, iyy, izz = diag
    return (
        f'<inertial><origin xyz="{com}" rpy="0 0 0"/><mass value="{mass}"/>'
        f'<inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial>'
    )


def _link(name: str, inertial: str | None = None) -> str:
    return f'<link name="{name}">{_inertial() if inertial is None else inertial}</link>'


def _joint(
    name: str,
    parent: str,
    child: str,
    jtype: str = "revolute",
    extra: str = LIMIT,
    xyz: str = "0 0 0.1",
) -> str:
    return (
        f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}" rpy="0 0 0"/><axis xyz="0 0 1"/>{extra}</joint>'
    )


def _robot(*parts: str, name: str = "test") -> str:
    return f'<robot name="{name}">' + "".join(parts) + "</robot>"


def _arm() -> str:
    """base -j1-> l1 -j2-> l2; every first occurrence of a piece of text belongs to l1 / j1."""
    return _robot(
        '<link name="base"/>',
        _link("l1"),
        _link("l2"),
        _joint("j1", "base", "l1", xyz="0 0 0.1"),
        _joint("j2", "l1", "l2", xyz="0.3 0 0"),
    )


def _chain(extras: list[str], links: list[str] | None = None) -> str:
    """A serial chain of revolute z joints j1..jn, joint k carrying ``extras[k - 1]``."""
    n = len(extras)
    names = links or [f"l{k}" for k in range(1, n + 1)]
    parts = ['<link name="base"/>'] + [_link(s) for s in names]
    parents = ["base", *names[:-1]]
    for k, extra in enumerate(extras, start=1):
        parts.append(_joint(f"j{k}", parents[k - 1], names[k - 1], extra=extra, xyz="0.3 0 0.1"))
    return _robot(*parts)


def _raises(exc: type[Exception], expected: str) -> pytest.RaisesContext[Exception]:
    return pytest.raises(exc, match=f"^{re.escape(expected)}$")


def _same_as_pinocchio(robot: Manipulator, ref: pin.Model) -> None:
    assert_same_dynamics(robot, ref, seed=11, samples=10, atol=1e-13)


# -- the source: string, bytes, path, anything else -----------------------------------------
def test_bytes_and_a_string_with_leading_white_space_are_urdf_text() -> None:
    """A string is recognised by its first non-blank character '<'; bytes are decoded."""
    text = _arm()
    assert from_urdf(text.encode()).joint_names == ["j1", "j2"]
    assert from_urdf("\n  \t" + text).joint_names == ["j1", "j2"]
    # the source named in messages is the string, not a file
    with _raises(ModelError, "URDF string: no <link> elements"):
        from_urdf(b"  <robot name='x'/>")


def test_a_source_of_another_type_is_a_type_error() -> None:
    with _raises(
        InvalidTypeError, "path_or_string must be a path or a URDF XML string, got <class 'int'>"
    ):
        from_urdf(42)  # type: ignore[arg-type]


def test_a_file_is_read_as_utf_8_whatever_the_locale(tmp_path: pathlib.Path) -> None:
    """Under an ASCII locale (the C locale, without Python's UTF-8 mode) too."""
    path = tmp_path / "arm.urdf"
    path.write_text(_arm().replace('name="test"', 'name="bras-\u00e9"'), encoding="utf-8")
    code = (
        "import sys\n"
        "from armcontrol.models.urdf import from_urdf\n"
        "assert from_urdf(sys.argv[1]).name == 'bras-\\u00e9'\n"
    )
    env = {**os.environ, "LC_ALL": "C", "LANG": "C", "PYTHONUTF8": "0", "PYTHONCOERCECLOCALE": "0"}
    done = subprocess.run(
        [sys.executable, "-c", code, str(path)], env=env, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr


# -- each malformed piece, with its message in full ------------------------------------------
MALFORMED = [
    # (text to replace in _arm(), replacement, message)
    (
        '<axis xyz="0 0 1"/>',
        '<axis xyz="0 0 x"/>',
        "joint 'j1' <axis>: xyz='0 0 x' must be 3 finite numbers",
    ),
    (
        '<axis xyz="0 0 1"/>',
        '<axis xyz="0 0 0"/>',
        "joint 'j1' <axis>: xyz must not be the zero vector",
    ),
    ('xyz="0 0 0.1"', 'xyz="0 0"', "joint 'j1' <origin>: xyz='0 0' must be 3 finite numbers"),
    (
        'xyz="0 0 0.1" rpy="0 0 0"',
        'xyz="0 0 0.1" rpy="0 0 nan"',
        "joint 'j1' <origin>: rpy='0 0 nan' must be 3 finite numbers",
    ),
    (
        '<origin xyz="0 0 0" rpy',
        '<origin xyz="0 0" rpy',
        "link 'l1': <inertial> <origin>: xyz='0 0' must be 3 finite numbers",
    ),
    (
        '<origin xyz="0 0 0" rpy="0 0 0"/>',
        '<origin xyz="0 0 0" rpy="0 inf 0"/>',
        "link 'l1': <inertial> <origin>: rpy='0 inf 0' must be 3 finite numbers",
    ),
    ('<mass value="1.0"/>', "<mass/>", "link 'l1': <inertial> <mass>: missing attribute 'value'"),
    (
        '<mass value="1.0"/>',
        '<mass value="heavy"/>',
        "link 'l1': <inertial> <mass>: value='heavy' must be a finite number",
    ),
    ('<mass value="1.0"/>', "", "link 'l1': <inertial> has no <mass value=...>"),
    (
        'iyy="0.02"',
        'iyy="abc"',
        "link 'l1': <inertial> <inertia>: iyy='abc' must be a finite number",
    ),
    ('lower="-1"', 'lower="low"', "joint 'j1' <limit>: lower='low' must be a finite number"),
    ('upper="1"', 'upper="high"', "joint 'j1' <limit>: upper='high' must be a finite number"),
    (
        'lower="-1" upper="1"',
        'lower="0.5" upper="0.5"',
        "joint 'j1' <limit>: lower (0.5) must be < upper (0.5)",
    ),
    (
        'lower="-1" upper="1"',
        'lower="0.5" upper="0"',
        "joint 'j1' <limit>: lower (0.5) must be < upper (0.0)",
    ),
    (
        'lower="-1" upper="1"',
        'lower="0" upper="-0.5"',
        "joint 'j1' <limit>: lower (0.0) must be < upper (-0.5)",
    ),
    (
        'velocity="2"',
        'velocity="fast"',
        "joint 'j1' <limit>: velocity='fast' must be a finite number",
    ),
    (
        LIMIT,
        LIMIT + '<dynamics damping="much"/>',
        "joint 'j1' <dynamics>: damping='much' must be a finite number",
    ),
    ('<joint name="j2"', "<joint", "joint #2 has no name attribute"),
    ('name="j1" type="revolute"', 'name="j1"', "joint 'j1' has no type attribute"),
    ('<child link="l1"/>', "", "joint 'j1' has no <child link=...>"),
    (
        '<parent link="base"/>',
        '<parent link="ghost"/>',
        "joint 'j1': parent link 'ghost' is not defined",
    ),
    (
        '<parent link="base"/><child link="l1"/>',
        '<parent link="l1"/><child link="l1"/>',
        "joint 'j1' connects link 'l1' to itself",
    ),
    ('<link name="l2">', "<link>", "URDF string: link #3 has no name attribute"),
    ('<link name="l2">', '<link name="l1">', "URDF string: link 'l1' is defined twice"),
    ('<joint name="j2"', '<joint name="j1"', "URDF string: joint 'j1' is defined twice"),
    (
        'name="j2" type="revolute"',
        'name="j2" type="floating"',
        "joint 'j2' has type 'floating' (a floating (6-DOF) base joint): armcontrol models "
        "fixed-base serial arms; supported joint types are revolute, continuous, prismatic, fixed",
    ),
]


@pytest.mark.parametrize(("old", "new", "message"), MALFORMED, ids=[m[2][:40] for m in MALFORMED])
def test_malformed_piece_is_named_in_full(old: str, new: str, message: str) -> None:
    text = _arm()
    assert old in text
    with _raises(ModelError, message):
        from_urdf(text.replace(old, new, 1))


def test_a_tiny_axis_is_a_direction_not_the_zero_vector() -> None:
    """Only the zero vector is refused; a short axis is normalised (here: the x axis)."""
    robot = from_urdf(_arm().replace('<axis xyz="0 0 1"/>', '<axis xyz="1e-12 0 0"/>', 1))
    ref = from_urdf(_arm().replace('<axis xyz="0 0 1"/>', '<axis xyz="1 0 0"/>', 1))
    q = np.array([0.4, -0.7])
    np.testing.assert_allclose(robot.mass_matrix(q), ref.mass_matrix(q), atol=1e-15)


def test_non_ascii_names_reach_pinocchio_unchanged() -> None:
    text = _arm().replace('"j2"', '"Gelenk-\u00e4"').replace('"l2"', '"Glied-\u00f6"')
    robot = from_urdf(text)
    assert robot.joint_names == ["j1", "Gelenk-\u00e4"]
    assert robot.pinocchio_model.getFrameId("Glied-\u00f6") < len(robot.pinocchio_model.frames)


def test_a_vendor_element_with_a_non_ascii_name_is_passed_over() -> None:
    """An element the loader does not know (here <données>, a legal XML name) is skipped as
    by urdfdom: the arm is the one without it."""
    plain = _arm()
    text = plain.replace("</robot>", '<données valeur="1"/></robot>')
    robot = from_urdf(text)
    assert robot.joint_names == ["j1", "j2"]
    _same_as_pinocchio(robot, pin.buildModelFromXML(plain))


@pytest.mark.parametrize("attr", ["multiplier", "offset"])
def test_bad_mimic_number_is_named_in_full(attr: str) -> None:
    head, tail = _arm().rsplit(LIMIT, 1)  # the last <limit> is j2's
    text = head + LIMIT + f'<mimic joint="j1" {attr}="x"/>' + tail
    with _raises(ModelError, f"joint 'j2' <mimic>: {attr}='x' must be a finite number"):
        from_urdf(text)


def test_no_links_and_a_detached_loop_in_full() -> None:
    with _raises(ModelError, "URDF string: no <link> elements"):
        from_urdf(_robot())
    text = _robot(
        '<link name="base"/>',
        _link("l1"),
        _link("a"),
        _link("b"),
        _joint("j1", "base", "l1"),
        _joint("ab", "a", "b"),
        _joint("ba", "b", "a"),
    )
    # the loop is listed from its first link in the file
    with _raises(
        ModelError,
        "URDF string: the links 'a', 'b' form a closed kinematic chain (loop) not connected to "
        "the base link 'base'; closed chains are not supported",
    ):
        from_urdf(text)


def test_what_pinocchio_refuses_is_reported_with_the_source() -> None:
    text = _arm().replace('effort="1"', 'effort="strong"', 1)
    with pytest.raises(ModelError, match=r"^URDF string: Pinocchio could not build the model: .+"):
        from_urdf(text)


def test_gravity_must_be_a_3_vector() -> None:
    with _raises(InvalidParameterError, "gravity must have shape (3,), got shape (2,)"):
        from_urdf(_arm(), gravity=(0.0, -9.81))


# -- defaults of absent attributes ------------------------------------------------------------
def test_limit_attributes_default_as_the_urdf_specification_says() -> None:
    """lower and upper default to 0 (URDF); lower = upper = 0 and continuous joints get ±π;
    a velocity that is absent or 0 gives π, any other is used."""
    text = _chain(
        [
            '<limit upper="1" effort="1" velocity="0.5"/>',
            '<limit lower="-1" effort="1"/>',
            '<limit lower="0" upper="0" effort="1" velocity="0"/>',
            '<limit lower="-2" upper="2" effort="1" velocity="3"/>',
        ]
    )
    robot = from_urdf(text)
    np.testing.assert_array_equal(robot.joint_limits, [[0, 1], [-1, 0], [-np.pi, np.pi], [-2, 2]])
    np.testing.assert_array_equal(robot.velocity_limits, [0.5, np.pi, np.pi, 3.0])


def test_given_effort_and_velocity_reach_the_pinocchio_model() -> None:
    text = _chain(
        [
            '<limit lower="-1" upper="1" effort="7" velocity="2.5"/>',
            '<limit lower="-1" upper="1" effort="0.25" velocity="4"/>',
        ]
    )
    ref = pin.buildModelFromXML(text)
    model = from_urdf(text).pinocchio_model
    np.testing.assert_array_equal(model.effortLimit, ref.effortLimit)
    np.testing.assert_array_equal(model.velocityLimit, ref.velocityLimit)
    np.testing.assert_array_equal(model.effortLimit, [7.0, 0.25])


def test_continuous_joint_has_no_position_limit_in_pinocchio() -> None:
    """Pinocchio's own 'no limit' is what a joint added without limits gets."""
    free = pin.Model()
    free.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "free")
    text = _chain([LIMIT, ""]).replace('name="j2" type="revolute"', 'name="j2" type="continuous"')
    model = from_urdf(text).pinocchio_model
    assert model.lowerPositionLimit[1] == free.lowerPositionLimit[0] < -1e300
    assert model.upperPositionLimit[1] == free.upperPositionLimit[0] > 1e300
    np.testing.assert_array_equal(model.lowerPositionLimit[:1], [-1.0])


# -- trees: where joints off the chain are locked, and the lock arguments ---------------------
def _three_fingers(thumb: str = "continuous") -> str:
    """l1 branches into three fingers: ranges above 0, below 0, and none (continuous)."""
    thumb_limit = (
        "" if thumb == "continuous" else '<limit lower="-3" upper="3" effort="1" velocity="2"/>'
    )
    return _robot(
        '<link name="base"/>',
        _link("l1"),
        _link("left", _inertial(com="0.1 0 0")),
        _link("right", _inertial(com="0.1 0 0")),
        _link("thumb", _inertial(com="0.1 0 0")),
        _joint("j1", "base", "l1"),
        _joint(
            "jl", "l1", "left", extra='<limit lower="0.2" upper="0.8" effort="1" velocity="2"/>'
        ),
        _joint(
            "jr",
            "l1",
            "right",
            extra='<limit lower="-0.8" upper="-0.2" effort="1" velocity="2"/>',
            xyz="0 0.2 0",
        ),
        _joint("jc", "l1", "thumb", thumb, extra=thumb_limit, xyz="0 -0.2 0"),
    )


def test_branch_message_suggests_the_lock_at_0_or_the_range_end_nearest_0() -> None:
    with pytest.raises(ModelError) as info:
        from_urdf(_three_fingers())
    assert str(info.value).endswith("e.g. lock_joints={'jl': 0.2, 'jr': -0.2, 'jc': 0}")


def test_branch_through_a_fixed_joint_suggests_locking_only_movable_joints() -> None:
    text = _robot(
        '<link name="base"/>',
        _link("l1"),
        '<link name="plate"/>',
        _link("left"),
        _link("right"),
        _joint("j1", "base", "l1"),
        _joint("fix", "l1", "plate", "fixed", extra=""),
        _joint("jl", "plate", "left"),
        _joint("jr", "l1", "right"),
    )
    with pytest.raises(ModelError) as info:
        from_urdf(text)
    assert str(info.value).endswith("e.g. lock_joints={'jl': 0, 'jr': 0}")


def test_tip_link_locks_the_other_fingers_at_the_range_end_nearest_0() -> None:
    """The fingers' centres of mass are off their axes, so the lock angle changes M(q)."""
    text = _three_fingers()
    robot = from_urdf(text, tip_link="left")
    assert robot.joint_names == ["j1", "jl"]
    _same_as_pinocchio(robot, pinocchio_locked(_three_fingers("revolute"), {"jr": -0.2, "jc": 0.0}))


def test_lock_errors_say_which_argument_and_joint() -> None:
    text = _three_fingers()
    with _raises(
        JointLockError, "lock_joints must be a mapping of joint name -> value, got list"
    ) as info:
        from_urdf(text, lock_joints=["jl"])  # type: ignore[arg-type]
    assert (info.value.argument, info.value.joint) == ("lock_joints", None)
    with pytest.raises(JointLockError) as info:
        from_urdf(text, lock_joints={"j9": 0.0})
    assert (info.value.argument, info.value.joint) == ("lock_joints", "j9")
    with pytest.raises(JointLockError) as info:
        from_urdf(text, tip_link="base")
    assert (info.value.argument, info.value.joint) == ("tip_link", None)
    everything = {"j1": 0.0, "jl": 0.2, "jr": -0.2, "jc": 0.0}
    with pytest.raises(JointLockError) as info:
        from_urdf(text, lock_joints=everything)
    assert (info.value.argument, info.value.joint) == ("lock_joints", None)
    # the tip has movable joints above it, but they are all locked: the lock is to blame
    with _raises(
        JointLockError,
        "lock_joints: every movable joint of URDF string is locked; at least one must stay movable",
    ) as info:
        from_urdf(text, tip_link="left", lock_joints={"j1": 0.0, "jl": 0.5})
    assert info.value.argument == "lock_joints"


def _mimic_chain() -> str:
    wide = '<limit lower="-20" upper="20" effort="1" velocity="2"/>'
    return _chain([wide, wide + '<mimic joint="j1" multiplier="2"/>', LIMIT])


def test_a_lock_that_contradicts_a_mimic_names_the_joint() -> None:
    with pytest.raises(JointLockError) as info:
        from_urdf(_mimic_chain(), lock_joints={"j1": 0.5, "j2": 0.0})
    assert (info.value.argument, info.value.joint) == ("lock_joints", "j2")


def test_a_lock_agrees_with_its_mimic_to_1e_9_relative_or_absolute_below_1() -> None:
    text = _mimic_chain()
    # q2 = 2 q1: 0 for q1 = 0 (absolute tolerance 1e-9), 10 for q1 = 5 (relative 1e-9)
    assert from_urdf(text, lock_joints={"j1": 0.0, "j2": 1e-9}).joint_names == ["j3"]
    with pytest.raises(JointLockError, match="contradicts"):
        from_urdf(text, lock_joints={"j1": 0.0, "j2": 1.5e-9})
    assert from_urdf(text, lock_joints={"j1": 5.0, "j2": 10.0 + 5e-9}).joint_names == ["j3"]
    with pytest.raises(JointLockError, match="contradicts"):
        from_urdf(text, lock_joints={"j1": 5.0, "j2": 10.0 + 2e-8})


# -- what is ignored, said once --------------------------------------------------------------
def _warning_of(text: str) -> str | None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        line = sys._getframe().f_lineno + 1
        from_urdf(text)
    messages = [w for w in caught if w.category is ModelWarning]
    assert len(messages) <= 1
    if not messages:
        return None
    # the warning points at the line that called from_urdf (not when a mutation-testing run
    # wraps every function of the package in one more frame, which moves the stack level)
    if "MUTANT_UNDER_TEST" not in os.environ:
        assert pathlib.Path(messages[0].filename) == pathlib.Path(__file__)
        assert messages[0].lineno == line
    return str(messages[0].message)


def test_only_nonzero_damping_or_friction_is_reported() -> None:
    text = _chain(
        [
            LIMIT + '<dynamics damping="0.5"/>',
            LIMIT + '<dynamics friction="0.1"/>',
            LIMIT + '<dynamics friction="0"/>',
            LIMIT + '<dynamics damping="0" friction="0"/>',
        ]
    )
    assert _warning_of(text) == (
        "URDF string: ignored the <dynamics> damping/friction of joints 'j1', 'j2' (friction "
        "belongs to the plant: JointFriction)"
    )
    assert _warning_of(_chain([LIMIT + '<dynamics damping="0" friction="0"/>'])) is None


@pytest.mark.parametrize(
    ("n", "listed"),
    [
        (3, "'j1', 'j2', 'j3'"),
        (4, "'j1', 'j2', 'j3' and 1 more"),
        (6, "'j1', 'j2', 'j3' and 3 more"),
    ],
)
def test_long_lists_of_joints_are_cut_after_three(n: int, listed: str) -> None:
    text = _chain([LIMIT + '<dynamics damping="0.5"/>'] * n)
    assert _warning_of(text) == (
        f"URDF string: ignored the <dynamics> damping/friction of joints {listed} (friction "
        f"belongs to the plant: JointFriction)"
    )


def test_meshes_without_packages_and_the_parts_of_the_warning() -> None:
    visual = '<visual><geometry><mesh filename="meshes/a.stl"/></geometry></visual>'
    text = _robot(
        '<link name="base"/>',
        '<link name="l1">' + _inertial() + visual + "</link>",
        '<link name="flange"/>',
        _joint("j1", "base", "l1"),
        _joint("f", "l1", "flange", "fixed", extra=""),  # fixed, without <mimic>: not listed
    )
    assert _warning_of(text) == (
        "URDF string: ignored 1 <mesh> and 0 package:// reference(s) (geometry is not loaded: "
        "only joints and <inertial> enter the dynamics)"
    )
    damped = text.replace(LIMIT, LIMIT + '<dynamics damping="1"/>', 1)
    assert _warning_of(damped) == (
        "URDF string: ignored 1 <mesh> and 0 package:// reference(s) (geometry is not loaded: "
        "only joints and <inertial> enter the dynamics); the <dynamics> damping/friction of "
        "joints 'j1' (friction belongs to the plant: JointFriction)"
    )


# -- inertials: every link checked, the repair with locked joints ----------------------------
BROKEN = _inertial(com="0.2 0 0", diag=(0.01, 0.01, 0.05))  # A + B < C: no rigid body


def test_every_unphysical_moving_link_is_named_past_a_massless_frame() -> None:
    text = _robot(
        '<link name="base"/>',
        _link("l1", BROKEN),
        _link("marker", _inertial(mass=0.0, diag=(0.0, 0.0, 0.0))),
        _link("l2", BROKEN),
        _joint("j1", "base", "l1"),
        _joint("mount", "l1", "marker", "fixed", extra=""),
        _joint("j2", "l1", "l2", xyz="0.3 0 0"),
    )
    tensor = np.diag([0.01, 0.01, 0.05])
    both = rigid_body_problems(1.0, tensor, "link 'l1'") + rigid_body_problems(
        1.0, tensor, "link 'l2'"
    )
    assert both
    with pytest.raises(ModelError) as info:
        from_urdf(text)
    assert str(info.value).startswith("URDF string: not a physical rigid body: " + "; ".join(both))
    # l1 alone broken: l2, after the massless marker, is still checked
    only_l2 = text.replace(BROKEN, _inertial(), 1)
    with pytest.raises(ModelError) as info:
        from_urdf(only_l2)
    assert str(info.value).startswith(
        "URDF string: not a physical rigid body: "
        + "; ".join(rigid_body_problems(1.0, tensor, "link 'l2'"))
    )


def _scaled(model: pin.Model, joint: str, mass: float = 1.0, inertia: float = 1.0) -> None:
    jid = model.getJointId(joint)
    body = model.inertias[jid]
    model.inertias[jid] = pin.Inertia(mass * body.mass, body.lever, inertia * body.inertia)


def test_repair_on_a_serial_chain_with_a_lock_is_made_on_the_full_model() -> None:
    """The locked link then stays its own link for perturbed(): scaled at its own centre of
    mass, not merged into its parent's body first."""
    text = _robot(
        '<link name="base"/>',
        _link("l1"),
        _link("l2", BROKEN),
        _link("l3", _inertial(com="0.15 0 0")),
        _joint("j1", "base", "l1"),
        _joint("j2", "l1", "l2", xyz="0.3 0 0"),
        _joint("j3", "l2", "l3", xyz="0.3 0 0"),
    )
    robot = from_urdf(text, lock_joints={"j3": 0.3}, repair_inertials=True)
    assert check_physical_inertials(robot) == []
    _same_as_pinocchio(robot, pinocchio_locked(text, {"j3": 0.3}))
    full = make_inertials_physical(pin.buildModelFromXML(text))
    for joint in ("j2", "j3"):  # l3 rides on j2
        _scaled(full, joint, mass=2.0, inertia=3.0)
    _same_as_pinocchio(
        robot.perturbed(mass_scale=[1.0, 2.0], inertia_scale=[1.0, 3.0]),
        pinocchio_locked(text, {"j3": 0.3}, full),
    )


def test_repair_of_a_tree_is_made_on_the_reduced_chain() -> None:
    """Off a serial chain the merged bodies are repaired, and perturbed() scales each as one."""
    text = _robot(
        '<link name="base"/>',
        _link("l1"),
        _link("left", BROKEN),
        _link("right", _inertial(com="0.1 0 0")),
        _joint("j1", "base", "l1"),
        _joint("jl", "l1", "left", xyz="0.3 0 0"),
        _joint("jr", "l1", "right", xyz="0 0.2 0"),
    )
    robot = from_urdf(text, tip_link="left", repair_inertials=True)
    assert check_physical_inertials(robot) == []
    reduced = pinocchio_locked(text, {"jr": 0.0})
    _same_as_pinocchio(robot, reduced)
    merged = make_inertials_physical(reduced)
    _scaled(merged, "j1", mass=2.0, inertia=3.0)
    _same_as_pinocchio(robot.perturbed(mass_scale=[2.0, 1.0], inertia_scale=[3.0, 1.0]), merged)


def test_a_link_named_tool_is_the_default_tool_among_several_leaves() -> None:
    text = _robot(
        '<link name="base"/>',
        _link("l1"),
        '<link name="camera"/>',
        '<link name="tool"/>',
        _joint("j1", "base", "l1"),
        _joint("cam", "l1", "camera", "fixed", extra="", xyz="0 0.3 0"),
        _joint("flange", "l1", "tool", "fixed", extra="", xyz="0.2 0 0"),
    )
    np.testing.assert_array_equal(from_urdf(text).tool_placement.translation, [0.2, 0.0, 0.0])


def test_a_fixed_joint_named_like_the_tool_link_leaves_the_tool_link_found() -> None:
    """Joint and link names are separate in URDF: a fixed joint 'tool' to the link 'tool'
    gives the tool frame at that joint's origin (the link named tool is the default)."""
    text = _robot(
        '<link name="base"/>',
        _link("l1"),
        '<link name="tool"/>',
        _joint("j1", "base", "l1"),
        _joint("tool", "l1", "tool", "fixed", extra="", xyz="0.2 0 0.05"),
    )
    robot = from_urdf(text)
    np.testing.assert_array_equal(robot.tool_placement.translation, [0.2, 0.0, 0.05])
    assert robot.tool_placement.rotation.tolist() == np.eye(3).tolist()


def test_without_locks_the_model_is_pinocchio_s_own_parse_number_for_number() -> None:
    """Nothing locked, nothing merged: every body and joint placement of the loaded PUMA is
    exactly what Pinocchio's parser gives for the file, and perturbed() with every default
    (factors 1, no payload) keeps them so."""
    text = shipped_urdf("puma560").read_text()
    ref = pin.buildModelFromXML(text)
    robot = from_urdf(text)
    for model in (robot.pinocchio_model, robot.perturbed().pinocchio_model):
        for i in range(1, ref.njoints):
            a, b = model.inertias[i], ref.inertias[i]
            assert a.mass == b.mass
            np.testing.assert_array_equal(a.lever, b.lever)
            np.testing.assert_array_equal(a.inertia, b.inertia)
            assert model.jointPlacements[i] == ref.jointPlacements[i]


# -- writing ---------------------------------------------------------------------------------
def test_to_urdf_keeps_the_link_names_of_a_model_read_from_urdf() -> None:
    text = _robot(
        '<link name="pedestal"/>',
        _link("upper"),
        _link("fore"),
        _joint("shoulder", "pedestal", "upper"),
        _joint("elbow", "upper", "fore", xyz="0.3 0 0"),
    )
    out = to_urdf(from_urdf(text))
    for name in ("pedestal", "upper", "fore"):
        assert f'<link name="{name}"' in out
    assert '<parent link="pedestal"/>' in out and '<child link="fore"/>' in out
    assert "_body" not in out and "base_link" not in out


def test_to_urdf_of_an_arm_whose_last_link_is_named_tool() -> None:
    """The written tool link is 'tool', so the moving links get other names."""
    text = _chain([LIMIT, LIMIT], links=["l1", "tool"])
    robot = from_urdf(text)
    back = from_urdf(to_urdf(robot))
    _same_as_pinocchio(back, pin.buildModelFromXML(text))


def test_to_urdf_writes_negative_zero_as_zero() -> None:
    robot = from_urdf(_arm(), joint_limits=[[-0.0, 1.0], [-1.0, 1.0]])
    out = to_urdf(robot)
    assert 'lower="0.0"' in out
    assert "-0.0" not in out


def test_to_urdf_refusals_in_full() -> None:
    rotor = puma560(rotor_inertia=True)
    armature = np.asarray(rotor.pinocchio_model.armature)
    with _raises(
        ModelError,
        f"puma560: the model has rotor inertia (armature {armature}), which URDF cannot "
        f"express; write the link-only model instead",
    ):
        to_urdf(rotor)
    tree = Manipulator(pin.buildModelFromXML(_three_fingers("revolute")), "hand")
    with pytest.raises(
        ModelError,
        match=r"^hand: joint 'j\w' hangs off joint 'j1', not the previous joint: not a serial chain$",
    ):
        to_urdf(tree)


def test_a_missing_shipped_file_is_named(
    monkeypatch: pytest.MonkeyPatch, tmp_path: pathlib.Path
) -> None:
    """A broken installation: the file is named, with where it was looked for."""
    monkeypatch.setattr(
        "armcontrol.models.urdf.resources", types.SimpleNamespace(files=lambda _: tmp_path)
    )
    path = tmp_path / "data" / "two_link.urdf"
    with _raises(ModelError, f"shipped URDF 'two_link' is missing from the installation ({path})"):
        shipped_urdf("two_link.urdf")
