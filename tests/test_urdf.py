"""URDF import/export: exact round trips of the shipped robots and named validation errors.

Dynamics are compared at 200 random states (uniform in the joint ranges and ±speed); the
tolerance 1e-9 is loose against the ~1e-14 that is actually reached (the rpy → quaternion →
matrix conversion in the URDF parser rounds at 1e-16).
"""

from __future__ import annotations

import pathlib
import re
import warnings
from collections.abc import Callable

import numpy as np
import pinocchio as pin
import pytest

from armcontrol.errors import InvalidParameterError, JointLockError, ModelError, ModelWarning
from armcontrol.models import (
    Manipulator,
    check_physical_inertials,
    puma560,
    puma560_3dof,
    two_link_arm,
)
from armcontrol.models.urdf import SHIPPED_URDF, from_urdf, shipped_urdf, to_urdf
from helpers import assert_same_dynamics, pinocchio_locked

TOL = 1e-9
GRAVITY = {
    "puma560": (0.0, 0.0, -9.81),
    "puma560_3dof": (0.0, 0.0, -9.81),
    "two_link": (0, -9.81, 0),
}
FACTORIES: dict[str, Callable[[], Manipulator]] = {
    "puma560": puma560,
    "puma560_3dof": puma560_3dof,
    "two_link": two_link_arm,
}
_NUMBER = re.compile(r"-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?")


def _assert_same_dynamics(
    a: Manipulator, b: Manipulator, sample_states: Callable[..., tuple[np.ndarray, np.ndarray]]
) -> None:
    qs, dqs = sample_states(b, np.random.default_rng(7), 200)
    for q, dq in zip(qs, dqs, strict=True):
        np.testing.assert_allclose(a.mass_matrix(q), b.mass_matrix(q), rtol=0, atol=TOL)
        np.testing.assert_allclose(
            a.coriolis_matrix(q, dq), b.coriolis_matrix(q, dq), rtol=0, atol=TOL
        )
        np.testing.assert_allclose(a.gravity_torque(q), b.gravity_torque(q), rtol=0, atol=TOL)


def _same_text_up_to_rounding(a: str, b: str) -> bool:
    """Equal text, or equal apart from numbers that differ in the last bits (platform libm)."""
    if a == b:
        return True
    if _NUMBER.sub("#", a) != _NUMBER.sub("#", b):
        return False
    x = np.array([float(s) for s in _NUMBER.findall(a)])
    y = np.array([float(s) for s in _NUMBER.findall(b)])
    return x.shape == y.shape and bool(np.allclose(x, y, rtol=1e-14, atol=1e-15))


# -- shipped files ---------------------------------------------------------------------------
@pytest.mark.parametrize("stem", SHIPPED_URDF)
def test_shipped_file_is_what_to_urdf_writes(stem: str) -> None:
    shipped = shipped_urdf(stem).read_text(encoding="utf-8")
    assert _same_text_up_to_rounding(to_urdf(FACTORIES[stem]()), shipped), (
        f"{stem}.urdf is stale: regenerate it with to_urdf"
    )


@pytest.mark.parametrize("stem", SHIPPED_URDF)
def test_shipped_urdf_has_the_dh_dynamics(
    stem: str, sample_states: Callable[..., tuple[np.ndarray, np.ndarray]]
) -> None:
    dh = FACTORIES[stem]()
    robot = from_urdf(shipped_urdf(stem), gravity=GRAVITY[stem])
    assert robot.n_joints == dh.n_joints
    assert robot.joint_names == dh.joint_names
    _assert_same_dynamics(robot, dh, sample_states)
    np.testing.assert_allclose(robot.joint_limits, dh.joint_limits, rtol=0, atol=1e-15)
    np.testing.assert_allclose(robot.velocity_limits, dh.velocity_limits, rtol=0, atol=1e-15)
    np.testing.assert_allclose(
        robot.tool_placement.homogeneous, dh.tool_placement.homogeneous, rtol=0, atol=1e-14
    )
    np.testing.assert_array_equal(robot.gravity, dh.gravity)


def test_three_joint_puma_from_the_six_joint_urdf(
    sample_states: Callable[..., tuple[np.ndarray, np.ndarray]],
) -> None:
    """Locking joints 4-6 of the URDF PUMA at 0 (Pinocchio merges links 4-6 into link 3)."""
    full = from_urdf(shipped_urdf("puma560")).pinocchio_model
    locked = [full.getJointId(f"joint{i}") for i in (4, 5, 6)]
    reduced = pin.buildReducedModel(full, locked, np.zeros(full.nq))
    robot = Manipulator(reduced, "puma-3 from urdf")
    _assert_same_dynamics(robot, puma560_3dof(), sample_states)
    wrist = {f"joint{i}": 0.0 for i in (4, 5, 6)}
    by_lock = from_urdf(shipped_urdf("puma560"), lock_joints=wrist)
    _assert_same_dynamics(by_lock, puma560_3dof(), sample_states)
    by_tip = from_urdf(shipped_urdf("puma560"), tip_link="joint3_body")
    _assert_same_dynamics(by_tip, puma560_3dof(), sample_states)


def test_gravity_argument_and_two_link_default(
    sample_states: Callable[..., tuple[np.ndarray, np.ndarray]],
) -> None:
    """URDF has no gravity: the two-link arm loaded with the default −z gravity differs."""
    default = from_urdf(shipped_urdf("two_link"))
    np.testing.assert_array_equal(default.gravity, [0.0, 0.0, -9.81])
    # Joint axes are along base z, so −z gravity has no torque about them.
    np.testing.assert_allclose(default.gravity_torque([0.3, -0.2]), 0.0, atol=1e-12)
    right = from_urdf(shipped_urdf("two_link"), gravity=(0, -9.81, 0))
    _assert_same_dynamics(right, two_link_arm(), sample_states)
    assert "gravity is (0.0 -9.81 0.0)" in shipped_urdf("two_link").read_text()


def test_round_trip_keeps_names_limits_and_tool() -> None:
    robot = puma560()
    back = from_urdf(to_urdf(robot), name="again")
    assert back.name == "again"
    assert from_urdf(to_urdf(robot)).name == "puma560"
    # A model read from URDF keeps its link names when written again.
    again = to_urdf(back)
    assert '<link name="joint3_body">' in again
    assert _same_text_up_to_rounding(
        again.replace('name="again"', 'name="puma560"'), to_urdf(robot)
    )


def test_overrides_and_poses() -> None:
    robot = from_urdf(
        shipped_urdf("puma560.urdf"),
        joint_limits=np.tile([-1.0, 1.0], (6, 1)),
        velocity_limits=np.full(6, 0.5),
        poses={"home": np.zeros(6)},
    )
    np.testing.assert_array_equal(robot.joint_limits, np.tile([-1.0, 1.0], (6, 1)))
    np.testing.assert_array_equal(robot.velocity_limits, np.full(6, 0.5))
    assert set(robot.poses) == {"home"}


def test_shipped_urdf_unknown_name() -> None:
    with pytest.raises(InvalidParameterError, match="puma560"):
        shipped_urdf("kuka")
    assert isinstance(shipped_urdf("two_link"), pathlib.Path)


def test_to_urdf_refuses_rotor_inertia() -> None:
    with pytest.raises(ModelError, match="armature"):
        to_urdf(puma560(rotor_inertia=True))


# -- hand-written URDFs ----------------------------------------------------------------------
def _inertial(mass: float = 1.0, com: str = "0 0 0", diag: str = "0.01 0.02 0.03") -> str:
    ixx, iyy, izz = diag.split()
    return (
        f'<inertial><origin xyz="{com}" rpy="0 0 0"/><mass value="{mass}"/>'
        f'<inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial>'
    )


def _link(name: str, inertial: bool = True) -> str:
    return f'<link name="{name}">{_inertial() if inertial else ""}</link>'


def _joint(
    name: str,
    parent: str,
    child: str,
    jtype: str = "revolute",
    extra: str = '<limit lower="-1" upper="1" effort="1" velocity="2"/>',
    xyz: str = "0 0 0.1",
) -> str:
    return (
        f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}" rpy="0 0 0"/><axis xyz="0 0 1"/>{extra}</joint>'
    )


def _robot(*parts: str) -> str:
    return '<robot name="test">' + "".join(parts) + "</robot>"


def _two_joint(**kinds: str) -> str:
    return _robot(
        '<link name="base"/>',
        _link("l1"),
        _link("l2"),
        _joint("j1", "base", "l1", kinds.get("j1", "revolute")),
        _joint("j2", "l1", "l2", kinds.get("j2", "revolute")),
    )


def test_small_chain_builds_with_limits() -> None:
    robot = from_urdf(_two_joint())
    assert robot.n_joints == 2
    assert robot.name == "test"
    np.testing.assert_array_equal(robot.joint_limits, [[-1, 1], [-1, 1]])
    np.testing.assert_array_equal(robot.velocity_limits, [2.0, 2.0])


def test_continuous_joint_is_one_coordinate_and_same_as_revolute() -> None:
    cont = from_urdf(_two_joint(j2="continuous"))
    rev = from_urdf(_two_joint())
    assert cont.pinocchio_model.nq == 2
    np.testing.assert_array_equal(cont.joint_limits[1], [-np.pi, np.pi])
    q, dq = np.array([0.3, -1.2]), np.array([0.5, 2.0])
    np.testing.assert_allclose(cont.mass_matrix(q), rev.mass_matrix(q), atol=1e-15)
    np.testing.assert_allclose(
        cont.nonlinear_effects(q, dq), rev.nonlinear_effects(q, dq), atol=1e-15
    )


def test_prismatic_joint_and_missing_limit_element() -> None:
    text = _robot(
        '<link name="base"/>',
        '<link name="slider">' + _inertial(mass=2.0) + "</link>",
        _joint("lift", "base", "slider", "prismatic", extra=""),
    )
    robot = from_urdf(text)
    np.testing.assert_allclose(robot.mass_matrix([0.1]), [[2.0]])
    np.testing.assert_allclose(robot.gravity_torque([0.1]), [2.0 * 9.81])
    np.testing.assert_array_equal(robot.joint_limits, [[-np.pi, np.pi]])


def test_fixed_side_branch_and_fixed_inertia_are_merged() -> None:
    text = _robot(
        '<link name="base"/>',
        _link("l1"),
        '<link name="sensor">' + _inertial(mass=0.5, com="0.1 0 0") + "</link>",
        _link("l2"),
        _joint("j1", "base", "l1"),
        _joint("mount", "l1", "sensor", "fixed", extra=""),
        _joint("j2", "l1", "l2"),
    )
    robot = from_urdf(text)
    assert robot.n_joints == 2
    np.testing.assert_allclose(robot.link_masses(), [1.5, 1.0])


def test_tool_link() -> None:
    text = _robot(
        '<link name="base"/>',
        _link("l1"),
        '<link name="flange"/>',
        _joint("j1", "base", "l1"),
        _joint("f", "l1", "flange", "fixed", extra="", xyz="0.2 0 0"),
    )
    np.testing.assert_allclose(from_urdf(text).tool_placement.translation, [0.2, 0, 0])
    with pytest.raises(ModelError, match="tool_link 'base'"):
        from_urdf(text, tool_link="base")


def test_from_path_string(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "arm.urdf"
    path.write_text(_two_joint())
    assert from_urdf(str(path)).n_joints == 2
    assert from_urdf(path).n_joints == 2


# -- malformed input -------------------------------------------------------------------------
def test_missing_file() -> None:
    with pytest.raises(ModelError, match=r"URDF file not found: '.*nowhere\.urdf'"):
        from_urdf("/nonexistent/nowhere.urdf")


def test_malformed_xml_carries_the_parser_message() -> None:
    with pytest.raises(ModelError, match=r"malformed URDF XML: .*line 1"):
        from_urdf('<robot name="x"><link name="a"></robot>')


def test_root_must_be_robot() -> None:
    with pytest.raises(ModelError, match="<robot>"):
        from_urdf('<sdf><link name="a"/></sdf>')


@pytest.mark.parametrize(
    ("jtype", "why"),
    [("floating", "a floating"), ("planar", "a planar"), ("spherical", "unknown type")],
)
def test_unsupported_joint_types_name_the_joint(jtype: str, why: str) -> None:
    with pytest.raises(ModelError, match=rf"joint 'j2' has type '{jtype}' \({why}"):
        from_urdf(_two_joint(j2=jtype))


def test_floating_base_joint() -> None:
    text = _robot(
        '<link name="world"/>',
        _link("l1"),
        _link("l2"),
        _joint("free", "world", "l1", "floating", extra=""),
        _joint("j2", "l1", "l2"),
    )
    with pytest.raises(ModelError, match=r"joint 'free'.*floating"):
        from_urdf(text)


def test_closed_chain_names_the_link_and_both_joints() -> None:
    text = _robot(
        '<link name="base"/>',
        _link("l1"),
        _link("l2"),
        _link("l3"),
        _joint("j1", "base", "l1"),
        _joint("j2", "l1", "l2"),
        _joint("j3", "l2", "l3"),
        _joint("close", "base", "l3"),
    )
    with pytest.raises(
        ModelError, match=r"link 'l3' is the child of two joints \('j3' and 'close'\)"
    ):
        from_urdf(text)


def test_loop_without_root_is_a_closed_chain() -> None:
    text = _robot(
        _link("a"),
        _link("b"),
        _joint("ab", "a", "b"),
        _joint("ba", "b", "a"),
    )
    with pytest.raises(ModelError, match=r"'a', 'b'.*closed kinematic chain"):
        from_urdf(text)


def test_detached_loop_is_a_closed_chain() -> None:
    text = _robot(
        '<link name="base"/>',
        _link("l1"),
        _link("a"),
        _link("b"),
        _joint("j1", "base", "l1"),
        _joint("ab", "a", "b"),
        _joint("ba", "b", "a"),
    )
    with pytest.raises(ModelError, match=r"links '(a|b)', '(a|b)' form a closed kinematic chain"):
        from_urdf(text)


def test_branching_tree_names_the_link_and_joints() -> None:
    text = _robot(
        '<link name="base"/>',
        _link("l1"),
        _link("left"),
        _link("right"),
        _joint("j1", "base", "l1"),
        _joint("jl", "l1", "left"),
        _joint("jr", "l1", "right"),
    )
    with pytest.raises(ModelError, match=r"link 'l1' branches into 2 chains.*'jl', 'jr'") as info:
        from_urdf(text)
    assert "tip_link='l1'" in str(info.value)
    assert "lock_joints={'jl': 0, 'jr': 0}" in str(info.value)


def test_branch_through_a_fixed_joint_is_still_a_branch() -> None:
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
    with pytest.raises(ModelError, match=r"link 'l1' branches.*'fix', 'jr'"):
        from_urdf(text)


def test_movable_link_without_inertial_is_named() -> None:
    text = _robot(
        '<link name="base"/>',
        _link("l1"),
        _link("hollow", inertial=False),
        _joint("j1", "base", "l1"),
        _joint("j2", "l1", "hollow"),
    )
    with pytest.raises(
        ModelError, match=r"link 'hollow' \(moved by joint 'j2'\) has no <inertial>"
    ):
        from_urdf(text)


def test_incomplete_inertial_is_named() -> None:
    text = _robot(
        '<link name="base"/>',
        '<link name="l1"><inertial><mass value="1"/></inertial></link>',
        _joint("j1", "base", "l1"),
    )
    with pytest.raises(ModelError, match=r"link 'l1': <inertial> has no <inertia"):
        from_urdf(text)
    bad_mass = text.replace('<mass value="1"/>', '<mass value="-1"/><inertia ixx="1"/>')
    with pytest.raises(ModelError, match=r"link 'l1'.*<mass>: value must be >= 0"):
        from_urdf(bad_mass)


def test_undefined_link_and_missing_parent() -> None:
    text = _robot('<link name="base"/>', _link("l1"), _joint("j1", "base", "ghost"))
    with pytest.raises(ModelError, match=r"joint 'j1': child link 'ghost' is not defined"):
        from_urdf(text)
    text = _robot(
        '<link name="base"/>',
        _link("l1"),
        '<joint name="j1" type="revolute"><child link="l1"/></joint>',
    )
    with pytest.raises(ModelError, match=r"joint 'j1' has no <parent"):
        from_urdf(text)


def test_no_movable_joint_and_two_roots() -> None:
    text = _robot('<link name="base"/>', _link("l1"), _joint("f", "base", "l1", "fixed", ""))
    with pytest.raises(ModelError, match="no movable"):
        from_urdf(text)
    with pytest.raises(ModelError, match=r"'base', 'other' are all roots"):
        from_urdf(_robot('<link name="base"/>', '<link name="other"/>'))


def test_bad_numbers_are_named() -> None:
    bad_axis = _two_joint().replace('<axis xyz="0 0 1"/>', '<axis xyz="0 0"/>', 1)
    with pytest.raises(ModelError, match=r"joint 'j1' <axis>: xyz='0 0'"):
        from_urdf(bad_axis)
    bad_limit = _two_joint().replace('lower="-1" upper="1"', 'lower="1" upper="-1"', 1)
    with pytest.raises(ModelError, match=r"joint 'j1' <limit>: lower"):
        from_urdf(bad_limit)


# -- trees: tip_link and lock_joints ---------------------------------------------------------
def _hand(right_limit: str = '<limit lower="-1" upper="1" effort="1" velocity="2"/>') -> str:
    """An arm (j1) with a two-finger hand: l1 branches into jl -> left and jr -> right."""
    return _robot(
        '<link name="base"/>',
        _link("l1"),
        _link("left"),
        _link("right"),
        _joint("j1", "base", "l1"),
        _joint("jl", "l1", "left", xyz="0.1 0 0"),
        _joint("jr", "l1", "right", extra=right_limit, xyz="0 0.2 0"),
    )


def _same_as_pinocchio(robot: Manipulator, ref: pin.Model) -> None:
    assert_same_dynamics(robot, ref, seed=3, samples=20, atol=1e-14)


def test_tip_link_keeps_one_branch_and_carries_the_other_as_a_rigid_load() -> None:
    text = _hand()
    left = from_urdf(text, tip_link="left")
    assert left.joint_names == ["j1", "jl"]
    np.testing.assert_allclose(left.link_masses(), [2.0, 1.0])  # 'right' rides on l1
    _same_as_pinocchio(left, pinocchio_locked(text, {"jr": 0.0}))
    hand = from_urdf(text, tip_link="l1")
    np.testing.assert_allclose(hand.link_masses(), [3.0])
    _same_as_pinocchio(hand, pinocchio_locked(text, {"jl": 0.0, "jr": 0.0}))
    # a value in lock_joints wins over the default 0
    bent = from_urdf(text, tip_link="left", lock_joints={"jr": 0.5})
    _same_as_pinocchio(bent, pinocchio_locked(text, {"jr": 0.5}))
    # the default is the end of the range nearest to 0
    shifted = _hand('<limit lower="0.2" upper="0.8" effort="1" velocity="2"/>')
    _same_as_pinocchio(from_urdf(shifted, tip_link="left"), pinocchio_locked(shifted, {"jr": 0.2}))
    # perturbed() scales the locked finger as its own link, at its own centre of mass
    heavy = bent.perturbed(mass_scale=[1.0, 2.0], inertia_scale=[3.0, 1.0])
    ref = pin.buildModelFromXML(text)
    ref.inertias[ref.getJointId("jr")] = ref.inertias[ref.getJointId("jr")]  # owned by j1
    body = ref.inertias[ref.getJointId("jr")]
    ref.inertias[ref.getJointId("jr")] = pin.Inertia(body.mass, body.lever, 3.0 * body.inertia)
    body = ref.inertias[ref.getJointId("j1")]
    ref.inertias[ref.getJointId("j1")] = pin.Inertia(body.mass, body.lever, 3.0 * body.inertia)
    body = ref.inertias[ref.getJointId("jl")]
    ref.inertias[ref.getJointId("jl")] = pin.Inertia(2.0 * body.mass, body.lever, body.inertia)
    q = pin.neutral(ref)
    q[ref.idx_qs[ref.getJointId("jr")]] = 0.5
    _same_as_pinocchio(heavy, pin.buildReducedModel(ref, [ref.getJointId("jr")], q))


def test_lock_joints_alone_can_make_a_tree_serial() -> None:
    text = _hand()
    arm = from_urdf(text, lock_joints={"jl": -0.3})
    assert arm.joint_names == ["j1", "jr"]
    _same_as_pinocchio(arm, pinocchio_locked(text, {"jl": -0.3}))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (
            {"tip_link": "palm"},
            r"tip_link: 'palm' is not a link of URDF string; its links are 'base', 'l1'",
        ),
        (
            {"tip_link": "base"},
            r"tip_link: no movable joint between the base link 'base' and 'base'",
        ),
        (
            {"lock_joints": {"j9": 0.0}},
            r"lock_joints\['j9'\]: 'j9' is not a joint of .*'j1', 'jl', 'jr'",
        ),
        (
            {"lock_joints": {"jl": 1.5}},
            r"lock_joints\['jl'\]: 1\.5 rad is outside the joint's range \[-1, 1\]",
        ),
        (
            {"lock_joints": {"jl": "open"}},
            r"lock_joints\['jl'\]: the value must be a finite number",
        ),
        ({"lock_joints": ["jl"]}, r"lock_joints must be a mapping"),
        ({"lock_joints": {"j1": 0, "jl": 0, "jr": 0}}, r"every movable joint .* is locked"),
    ],
)
def test_bad_tip_or_lock_is_named(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(JointLockError, match=match):
        from_urdf(_hand(), **kwargs)  # type: ignore[arg-type]


def test_locking_a_fixed_joint_is_refused() -> None:
    text = _robot(
        '<link name="base"/>',
        _link("l1"),
        '<link name="flange"/>',
        _joint("j1", "base", "l1"),
        _joint("f", "l1", "flange", "fixed", extra=""),
    )
    with pytest.raises(JointLockError, match=r"lock_joints\['f'\]: 'f' is a fixed joint"):
        from_urdf(text, lock_joints={"f": 0.0})


# -- mimic joints ----------------------------------------------------------------------------
def _mimic_chain(mimic: str = '<mimic joint="j1" multiplier="-2" offset="0.1"/>') -> str:
    return _robot(
        '<link name="base"/>',
        _link("l1"),
        _link("l2"),
        _link("l3"),
        _joint("j1", "base", "l1"),
        _joint(
            "j2", "l1", "l2", extra='<limit lower="-3" upper="3" effort="1" velocity="2"/>' + mimic
        ),
        _joint("j3", "l2", "l3"),
    )


def test_a_movable_mimic_joint_is_refused_naming_it() -> None:
    with pytest.raises(ModelError, match=r"joint 'j2' mimics joint 'j1' \(q = -2 q_j1 \+ 0\.1\)"):
        from_urdf(_mimic_chain())
    with pytest.raises(ModelError, match=r"'j2' mimics joint 'j1', which stays movable"):
        from_urdf(_mimic_chain(), lock_joints={"j2": 0.1})
    with pytest.raises(JointLockError, match=r"lock_joints\['j2'\]: 0 contradicts its <mimic>"):
        from_urdf(_mimic_chain(), lock_joints={"j1": 0.2, "j2": 0.0})
    # both locked as the coupling says: only j3 moves
    arm = from_urdf(_mimic_chain(), lock_joints={"j1": 0.2, "j2": -0.3})
    assert arm.joint_names == ["j3"]
    with pytest.raises(ModelError, match=r"joint 'j2' <mimic>: joint='j7' is not a movable joint"):
        from_urdf(_mimic_chain('<mimic joint="j7"/>'))


def test_tip_link_derives_a_mimic_joint_from_its_locked_leader() -> None:
    text = _hand().replace(
        '<joint name="jr" type="revolute">',
        '<joint name="jr" type="revolute"><mimic joint="jl" multiplier="-1"/>',
    )
    hand = from_urdf(text, tip_link="l1", lock_joints={"jl": 0.4})
    _same_as_pinocchio(hand, pinocchio_locked(text, {"jl": 0.4, "jr": -0.4}))


# -- what is ignored, said once --------------------------------------------------------------
def test_meshes_damping_and_fixed_mimics_are_ignored_in_one_warning_per_file() -> None:
    visual = '<visual><geometry><mesh filename="package://arm/meshes/a.stl"/></geometry></visual>'
    collision = '<collision><geometry><mesh filename="meshes/b.stl"/></geometry></collision>'
    text = _robot(
        '<link name="base">' + visual + "</link>",
        '<link name="l1">' + _inertial() + visual + collision + "</link>",
        '<link name="flange"/>',
        _joint(
            "j1",
            "base",
            "l1",
            extra='<limit lower="-1" upper="1" effort="1" velocity="2"/>'
            '<dynamics damping="0.5" friction="0.1"/>',
        ),
        _joint("f", "l1", "flange", "fixed", extra='<mimic joint="j1"/>'),
    )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        from_urdf(text)
    assert len(caught) == 1 and caught[0].category is ModelWarning
    message = str(caught[0].message)
    assert message.startswith("URDF string: ignored 3 <mesh> and 2 package:// reference(s)")
    assert "damping/friction of joints 'j1'" in message
    assert "<mimic> on the fixed joints 'f'" in message
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        from_urdf(_two_joint())  # nothing ignored: no warning


# -- non-physical inertials, refused at load naming the link ---------------------------------
def _one_link(inertial: str, extra_links: str = "", extra_joints: str = "") -> str:
    return _robot(
        '<link name="base"/>',
        f'<link name="arm">{inertial}</link>',
        extra_links,
        _joint("spin", "base", "arm"),
        extra_joints,
    )


def _inertial_full(
    mass: float, com: str, ixx: float, iyy: float, izz: float, ixy: float = 0.0
) -> str:
    return (
        f'<inertial><origin xyz="{com}" rpy="0 0 0"/><mass value="{mass}"/>'
        f'<inertia ixx="{ixx}" ixy="{ixy}" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial>'
    )


def test_negative_principal_moment_is_refused() -> None:
    """izz = -0.05 about the joint axis, centre of mass on it: M = -0.05 (formerly simulated)."""
    text = _one_link(_inertial_full(1.0, "0 0 0", 0.1, 0.1, -0.05))
    with pytest.raises(ModelError, match=r"link 'arm': principal moments .*-0\.05.*negative"):
        from_urdf(text)
    indefinite = _one_link(_inertial_full(1.0, "0.2 0 0", 0.1, 0.1, 0.1, ixy=0.2))
    with pytest.raises(
        ModelError, match=r"link 'arm': principal moments of inertia \(-0\.1, 0\.1, 0\.3\)"
    ):
        from_urdf(indefinite)


def test_broken_triangle_inequality_is_refused_or_repaired_exactly() -> None:
    text = _one_link(_inertial_full(1.0, "0.2 0 0", 0.01, 0.01, 0.05))
    with pytest.raises(
        ModelError,
        match=r"link 'arm': .*triangle inequality 0\.01 \+ 0\.01 >= 0\.05.*repair_inertials=True",
    ):
        from_urdf(text)
    fixed = from_urdf(text, repair_inertials=True)
    assert check_physical_inertials(fixed, strict=False) == []
    _same_as_pinocchio(fixed, pin.buildModelFromXML(text))  # Pinocchio takes it as written


def test_massless_moving_link_is_refused_at_load() -> None:
    """Formerly it loaded and the first step failed as 'q = nan'."""
    with pytest.raises(
        ModelError, match=r"link 'arm' \(moved by joint 'spin'\): mass 0 kg is not > 0"
    ):
        from_urdf(_one_link(_inertial_full(0.0, "0 0 0", 0.0, 0.0, 0.0)))
    with pytest.raises(ModelError, match=r"link 'arm': mass 0 kg .*no inertia either"):
        from_urdf(_one_link(_inertial_full(0.0, "0 0 0", 0.1, 0.1, 0.1)))
    # a massless frame on a moving link is fine: the body is the two together
    carrier = _one_link(
        _inertial_full(0.0, "0 0 0", 0.0, 0.0, 0.0),
        '<link name="weight">' + _inertial_full(2.0, "0.3 0 0", 0.01, 0.01, 0.01) + "</link>",
        _joint("w", "arm", "weight", "fixed", extra=""),
    )
    np.testing.assert_allclose(from_urdf(carrier).link_masses(), [2.0])


def test_an_unphysical_link_on_a_fixed_joint_is_named_itself() -> None:
    text = _one_link(
        _inertial_full(1.0, "0.2 0 0", 0.1, 0.1, 0.1),
        '<link name="sensor">' + _inertial_full(0.1, "0 0 0", 0.001, 0.001, 0.01) + "</link>",
        _joint("mount", "arm", "sensor", "fixed", extra=""),
    )
    with pytest.raises(ModelError, match=r"link 'sensor': principal moments.*triangle"):
        from_urdf(text)


def test_links_that_never_move_are_not_checked() -> None:
    """The base (and what is fixed to it) has no effect on a fixed-base arm's dynamics."""
    text = _robot(
        '<link name="base">' + _inertial_full(0.0, "0 0 0", 1.0, 0.0, 0.0) + "</link>",
        _link("l1"),
        _joint("j1", "base", "l1"),
    )
    assert from_urdf(text).n_joints == 1


def test_singular_mass_matrix_names_the_joint() -> None:
    """A point mass on the axis of the last joint: that joint moves nothing."""
    text = _robot(
        '<link name="base"/>',
        _link("l1"),
        '<link name="bead">' + _inertial_full(1.0, "0 0 0.3", 0.0, 0.0, 0.0) + "</link>",
        _joint("j1", "base", "l1", xyz="0 0 0.1"),
        _joint("j2", "l1", "bead", xyz="0.3 0 0"),
    )
    with pytest.raises(
        ModelError, match=r"M\(q\) at q = 0 is singular.*joint 'j2' \(it moves link 'bead'"
    ):
        from_urdf(text)
