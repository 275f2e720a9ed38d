"""MJCF writer in detail: argument checks and refusals with their messages in full, how close
Coulomb friction must be to symmetric, the options written (read back by MuJoCo)."""

from __future__ import annotations

import re
from types import ModuleType

import numpy as np
import pinocchio as pin
import pytest

from armcontrol.errors import InvalidParameterError, InvalidTypeError, ModelError
from armcontrol.models import (
    JointFriction,
    Manipulator,
    check_physical_inertials,
    friction_to_mujoco,
    from_urdf,
    puma560_3dof,
    to_mjcf,
    to_urdf,
    two_link_arm,
)


@pytest.fixture(scope="module")
def mujoco() -> ModuleType:
    return pytest.importorskip("mujoco")


def _raises(exc: type[Exception], expected: str) -> pytest.RaisesContext[Exception]:
    return pytest.raises(exc, match=f"^{re.escape(expected)}$")


def _friction(pos: list[float], neg: list[float]) -> JointFriction:
    return JointFriction(np.zeros(len(pos)), np.array(pos), np.array(neg))


def test_coulomb_friction_must_be_symmetric_to_1e_12_relative() -> None:
    """Only rounding is forgiven: a relative asymmetry of 1e-8, or of tiny values, is not."""
    friction_to_mujoco(_friction([1.0], [-(1.0 + 1e-13)]))
    with pytest.raises(InvalidParameterError, match="symmetric_coulomb=True"):
        friction_to_mujoco(_friction([1.0], [-(1.0 + 1e-8)]))
    with pytest.raises(InvalidParameterError, match="symmetric_coulomb=True"):
        friction_to_mujoco(_friction([1e-10], [-2e-10]))


def test_asymmetric_coulomb_message_names_each_joint() -> None:
    with _raises(
        InvalidParameterError,
        "friction: MuJoCo's frictionloss is symmetric, but the Coulomb friction is not "
        "(joint 2: T_c+ = 0.5, T_c- = -0.25, joint 3: T_c+ = 1, T_c- = -2); pass "
        "symmetric_coulomb=True to use the mean magnitude (T_c+ + |T_c-|)/2 and drop the "
        "asymmetric part (T_c+ + T_c-)/2",
    ):
        friction_to_mujoco(_friction([0.3, 0.5, 1.0], [-0.3, -0.25, -2.0]))


def test_to_mjcf_refuses_asymmetric_coulomb_friction_by_default() -> None:
    robot = puma560_3dof()
    asymmetric = _friction([0.3, 0.5, 1.0], [-0.3, -0.25, -2.0])
    with pytest.raises(InvalidParameterError, match="symmetric_coulomb=True"):
        to_mjcf(robot, asymmetric, repair_inertials=True)
    assert 'frictionloss="0.375"' in to_mjcf(
        robot, asymmetric, repair_inertials=True, symmetric_coulomb=True
    )


def test_argument_errors_in_full() -> None:
    with _raises(InvalidTypeError, "model must be a Manipulator, got str"):
        to_mjcf("puma560")  # type: ignore[arg-type]
    robot = puma560_3dof()
    with pytest.raises(
        InvalidParameterError,
        match=r"^integrator must be one of \['RK4', 'Euler', 'implicitfast', 'implicit'\], "
        r"got 'RK45'",
    ):
        to_mjcf(robot, integrator="RK45", repair_inertials=True)
    with pytest.raises(InvalidParameterError, match=r"^timestep must be .*got 0\.0"):
        to_mjcf(robot, timestep=0.0, repair_inertials=True)
    with _raises(InvalidParameterError, "friction has 2 joints, model has 3"):
        to_mjcf(robot, _friction([0.1, 0.2], [-0.1, -0.2]), repair_inertials=True)


def test_refusal_of_unphysical_inertials_in_full() -> None:
    robot = two_link_arm()
    problems = check_physical_inertials(robot)
    assert len(problems) > 1
    with _raises(
        ModelError,
        f"{robot.name}: MuJoCo would refuse these inertials: {'; '.join(problems)}. Pass "
        "repair_inertials=True to use make_inertials_physical(model), an exact repair that "
        "leaves M, C and G unchanged (MuJoCo's balanceinertia would change the dynamics)",
    ):
        to_mjcf(robot)


def test_a_tree_is_refused_naming_the_model() -> None:
    inertial = (
        '<inertial><mass value="1"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" '
        'izz="0.03"/></inertial>'
    )
    links = "".join(f'<link name="{s}">{inertial}</link>' for s in ("l1", "a", "b"))
    joints = "".join(
        f'<joint name="{j}" type="revolute"><parent link="{p}"/><child link="{c}"/>'
        f'<origin xyz="{xyz}"/><axis xyz="0 0 1"/>'
        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        for j, p, c, xyz in (
            ("j1", "base", "l1", "0 0 0.1"),
            ("ja", "l1", "a", "0.3 0 0"),
            ("jb", "l1", "b", "0 0.3 0"),
        )
    )
    text = f'<robot name="hand"><link name="base"/>{links}{joints}</robot>'
    tree = Manipulator(pin.buildModelFromXML(text), "hand")
    with pytest.raises(ModelError, match=r"^hand: joint 'j\w' hangs off joint 'j1'"):
        to_mjcf(tree)


def test_options_are_read_back_by_mujoco(mujoco: ModuleType) -> None:
    robot = puma560_3dof()
    mj = mujoco.MjModel.from_xml_string(
        to_mjcf(robot, repair_inertials=True, timestep=2e-3, integrator="Euler")
    )
    assert mj.opt.timestep == 2e-3
    assert mj.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    default = mujoco.MjModel.from_xml_string(to_mjcf(robot, repair_inertials=True))
    assert default.opt.timestep == 1e-3
    assert default.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4


def test_a_prismatic_joint_is_written_as_a_slide(mujoco: ModuleType) -> None:
    """A turn about z, then a slide along x (docs/mujoco.md: a hinge or slide joint with the
    axis of Pinocchio's joint model): MuJoCo reads a hinge and a slide along x, and its M(q)
    is the Manipulator's."""
    m = pin.Model()
    j1 = m.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "turn")
    m.appendBodyToJoint(j1, pin.Inertia(1.0, np.zeros(3), np.eye(3)), pin.SE3.Identity())
    at = pin.SE3(np.eye(3), np.array([0.2, 0.0, 0.0]))
    j2 = m.addJoint(j1, pin.JointModelPX(), at, "slide")
    body = pin.Inertia(2.0, np.array([0.1, 0.0, 0.0]), np.diag([0.3, 0.7, 0.9]))
    m.appendBodyToJoint(j2, body, pin.SE3.Identity())
    robot = Manipulator(m, "slider")
    mj = mujoco.MjModel.from_xml_string(to_mjcf(robot))
    hinge, slide = mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE
    assert list(mj.jnt_type) == [hinge, slide]
    np.testing.assert_array_equal(mj.jnt_axis[1], [1.0, 0.0, 0.0])
    data = mujoco.MjData(mj)
    q = np.array([0.4, 0.15])
    data.qpos[:] = q
    mujoco.mj_forward(mj, data)
    full = np.zeros((2, 2))
    mujoco.mj_fullM(mj, data, full)
    np.testing.assert_allclose(full, robot.mass_matrix(q), rtol=1e-12, atol=1e-12)


#: a one-joint arm whose robot, joint and link names hold every character XML escapes
ESCAPED_NAMES_URDF = """<robot name="arm &quot;A&quot; &amp; &lt;B&gt;">
  <link name="base"/>
  <joint name="j&amp;1" type="revolute">
    <parent link="base"/><child link="l&lt;1&gt;"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="0" velocity="1"/>
  </joint>
  <link name="l&lt;1&gt;">
    <inertial>
      <origin xyz="0.1 0 0"/><mass value="1"/>
      <inertia ixx="0.01" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
</robot>"""


def test_names_that_xml_must_escape_are_written_escaped(mujoco: ModuleType) -> None:
    """A name with " & < > (legal in a URDF, written there escaped) gives well-formed MJCF
    and URDF: MuJoCo and the URDF loader read back the very names."""
    arm = from_urdf(ESCAPED_NAMES_URDF)
    assert arm.name == 'arm "A" & <B>' and arm.joint_names == ["j&1"]
    mj = mujoco.MjModel.from_xml_string(to_mjcf(arm))
    assert mj.names.split(b"\0")[0].decode() == 'arm "A" & <B>'
    assert mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_JOINT, 0) == "j&1"
    assert mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_BODY, 1) == "j&1_body"
    again = from_urdf(to_urdf(arm))
    assert again.name == arm.name and again.joint_names == arm.joint_names
    q = np.array([0.3])
    np.testing.assert_allclose(again.mass_matrix(q), arm.mass_matrix(q), rtol=1e-12)
