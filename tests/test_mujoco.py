"""MuJoCo plant: exact inertia repair, MJCF generation and cross-checks against the RK4 plant.

Agreement measured when these tests were written (docs/mujoco.md): MuJoCo's RK4 and the
project's RK4 plant agree to ~1e-15 rad over 5 s (asserted: 1e-6); M(q) and qfrc_bias agree
with Pinocchio to ~1e-14 (asserted: 1e-10); MuJoCo's semi-implicit Euler converges to the RK4
run at first order (error ratio 2.00 for halved h; asserted 2 ± 0.5).

Tests that need MuJoCo request the ``mujoco`` fixture (``pytest.importorskip``); the checks of
the inertia repair and of the missing-dependency error run without it.
"""

from __future__ import annotations

import itertools
import os
import pathlib
import subprocess
import sys
from collections.abc import Callable
from types import ModuleType
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from armcontrol.controllers import make_controller
from armcontrol.controllers.idc import InverseDynamicControl
from armcontrol.errors import (
    DependencyNotInstalled,
    InvalidParameterError,
    InvalidTypeError,
    ModelError,
)
from armcontrol.models import (
    JointFriction,
    Manipulator,
    check_physical_inertials,
    dh_transform,
    friction_to_mujoco,
    make_inertials_physical,
    puma560,
    puma560_3dof,
    puma560_friction,
    to_mjcf,
    two_link_arm,
)
from armcontrol.models.robots import PUMA560_DH, PUMA560_INERTIALS
from armcontrol.references import Quintic
from armcontrol.simulation import Plant, PlantLike, SimulationResult, simulate
from armcontrol.simulation.mujoco_plant import MujocoPlant
from helpers import ROBOT_FACTORIES

States = Callable[..., tuple[np.ndarray, np.ndarray]]


@pytest.fixture(scope="module")
def mujoco() -> ModuleType:
    return pytest.importorskip("mujoco")


@pytest.fixture(scope="module", params=sorted(ROBOT_FACTORIES))
def robot(request: pytest.FixtureRequest) -> Manipulator:
    return ROBOT_FACTORIES[request.param]()


def _scenario(robot: Manipulator) -> Quintic:
    """A 4 s quintic move across 40 % of every joint range, starting at rest at t = 0.5 s."""
    lo, hi = robot.joint_limits.T
    mid, span = 0.5 * (lo + hi), hi - lo
    return Quintic(mid - 0.2 * span, mid + 0.2 * span, duration=4.0, t_start=0.5)


def _run(plant: PlantLike, robot: Manipulator, substeps: int = 1) -> SimulationResult:
    return simulate(
        plant,
        InverseDynamicControl(robot),
        _scenario(robot),
        duration=5.0,
        sample_time=1e-3,
        substeps=substeps,
        log_signals=False,
    )


# -- inertial checks and the exact repair (no MuJoCo needed) ---------------------------------
def _published_puma() -> pin.Model:
    """The PUMA 560 with its inertials as printed (which no Manipulator accepts)."""
    model = puma560().pinocchio_model.copy()
    for i, (row, link) in enumerate(zip(PUMA560_DH, PUMA560_INERTIALS, strict=True), start=1):
        body = pin.Inertia(link.mass, np.array(link.com, dtype=float), link.tensor())
        model.inertias[i] = dh_transform(row).act(body)
    return model


def test_check_names_the_puma_links_and_conditions() -> None:
    problems = check_physical_inertials(_published_puma())
    assert len(problems) == 4
    assert all(
        p.startswith(("link 'link1' (moved by joint 'joint1')", "link 'link3' ")) for p in problems
    )
    assert "link 'link1' (moved by joint 'joint1'): mass 0 kg is not > 0" in problems[0]
    assert "are not all > 0" in problems[1]
    assert "break the triangle inequality 0.0125 + 0.066 >= 0.086" in problems[3]
    assert check_physical_inertials(make_inertials_physical(_published_puma())) == []
    assert check_physical_inertials(puma560()) == []  # the shipped model is the repaired one


def test_check_flags_slender_rods_of_the_two_link_arm() -> None:
    problems = check_physical_inertials(two_link_arm())
    assert {p.split(":")[0] for p in problems} == {
        "link 'link1' (moved by joint 'joint1')",
        "link 'link2' (moved by joint 'joint2')",
    }
    assert any("boundary of the triangle inequality" in p for p in problems)


def test_three_joint_puma_link3_carries_links_4_to_6() -> None:
    raw = _published_puma()
    locked = [raw.getJointId(f"joint{i}") for i in (4, 5, 6)]
    problems = check_physical_inertials(pin.buildReducedModel(raw, locked, np.zeros(raw.nq)))
    (link3,) = [p for p in problems if p.startswith("link 'link3'")]
    assert "break the triangle inequality" in link3


def test_repair_is_exact(robot: Manipulator, sample_states: States) -> None:
    fixed = make_inertials_physical(robot)
    assert check_physical_inertials(fixed) == []
    np.testing.assert_array_equal(fixed.pinocchio_model.armature, robot.pinocchio_model.armature)
    qs, dqs = sample_states(robot, np.random.default_rng(3), 200)
    for q, dq in zip(qs, dqs, strict=True):
        np.testing.assert_allclose(fixed.mass_matrix(q), robot.mass_matrix(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(
            fixed.coriolis_matrix(q, dq), robot.coriolis_matrix(q, dq), rtol=0, atol=1e-12
        )
        np.testing.assert_allclose(
            fixed.gravity_torque(q), robot.gravity_torque(q), rtol=0, atol=1e-12
        )


def test_puma_repair_moves_axis_symmetric_inertia_from_link2_to_link3() -> None:
    raw = _published_puma()
    fixed = make_inertials_physical(raw)
    old, new = raw.inertias, fixed.inertias
    shipped = puma560().pinocchio_model.inertias  # the shipped PUMA carries this repair
    for k in range(2, 7):
        np.testing.assert_allclose(shipped[k].toDynamicParameters(), new[k].toDynamicParameters())
    # (link 1's point mass may sit anywhere on the joint-1 axis)
    assert shipped[1].mass == new[1].mass
    np.testing.assert_allclose(shipped[1].inertia, new[1].inertia, atol=1e-15)
    # Joint 3's axis is z of both the joint-3 frame and (jointPlacements[3] has R = 1) link 2's.
    d2 = np.array(new[2].inertia) - np.array(old[2].inertia)
    d3 = np.array(new[3].inertia) - np.array(old[3].inertia)
    c = d3[0, 0]
    p = np.eye(3) - np.outer([0, 0, 1], [0, 0, 1])
    np.testing.assert_allclose(d3, c * p, atol=1e-15)
    np.testing.assert_allclose(d2, -c * p, atol=1e-15)
    assert 0.00375 < c < 0.0039  # the triangle deficit (0.0075) / 2, plus the margin
    for k in (2, 3):
        assert new[k].mass == old[k].mass
        np.testing.assert_array_equal(new[k].lever, old[k].lever)
    for k in (4, 5, 6):  # physical links are left alone
        np.testing.assert_array_equal(new[k].inertia, old[k].inertia)
    # Link 1 keeps its moment about its axis and gets a point mass on that axis.
    np.testing.assert_allclose(new[1].inertia[2, 2], 0.35, atol=1e-15)
    assert new[1].mass == 1.0
    np.testing.assert_allclose(np.cross(new[1].lever, [0, 0, 1]), 0.0, atol=1e-15)


def _chain(inertias: list[pin.Inertia], rotations: list[np.ndarray]) -> pin.Model:
    model = pin.Model()
    parent = 0
    for k, (inertia, rot) in enumerate(zip(inertias, rotations, strict=True)):
        placement = pin.SE3(rot, np.array([0.3, 0.0, 0.0]) if k else np.zeros(3))
        parent = model.addJoint(parent, pin.JointModelRZ(), placement, f"j{k + 1}")
        model.appendBodyToJoint(parent, inertia, pin.SE3.Identity())
    model.name = "chain"
    return model


def test_repair_refuses_what_cannot_be_exact() -> None:
    rod = pin.Inertia(1.0, np.array([0.1, 0, 0]), np.diag([0.0, 0.01, 0.01]))
    massless = pin.Inertia(0.0, np.zeros(3), np.diag([0.01, 0.01, 0.01]))
    perpendicular = pin.utils.rotate("x", np.pi / 2)
    with pytest.raises(ModelError, match=r"link 2 \(moved by joint 'j2'\): mass 0 kg"):
        make_inertials_physical(_chain([rod, massless], [np.eye(3)] * 2))
    # A point mass on a link whose rotation axes are not parallel: nothing can be moved to it.
    point = pin.Inertia(1.0, np.array([0.2, 0, 0]), np.zeros((3, 3)))
    with pytest.raises(ModelError, match=r"No exact repair of link 2"):
        make_inertials_physical(_chain([rod, point], [np.eye(3), perpendicular]))
    # On a planar chain (parallel axes) a slender rod is reshaped about its axis instead.
    fixed = make_inertials_physical(_chain([rod, rod], [np.eye(3)] * 2))
    assert check_physical_inertials(fixed) == []


def test_to_mjcf_refuses_unphysical_inertials_and_suggests_the_repair() -> None:
    # The two-link arm's slender rods are physical but on the boundary MuJoCo fails by rounding.
    with pytest.raises(ModelError, match=r"link 'link1' .*link 'link2' .*repair_inertials=True"):
        to_mjcf(two_link_arm())
    text = to_mjcf(two_link_arm(), repair_inertials=True)
    assert 'balanceinertia="false"' in text and 'boundmass="0"' in text
    assert "fullinertia" in text and 'contact="disable"' in text


def test_friction_mapping() -> None:
    fr = puma560_friction(3)
    with pytest.raises(InvalidParameterError, match="symmetric_coulomb=True"):
        friction_to_mujoco(fr)
    damping, loss = friction_to_mujoco(fr, symmetric_coulomb=True)
    np.testing.assert_array_equal(damping, fr.viscous)
    np.testing.assert_allclose(loss, 0.5 * (fr.coulomb_positive - fr.coulomb_negative))
    sym = JointFriction(np.array([1.0, 2.0]), np.array([0.5, 0.25]), np.array([-0.5, -0.25]))
    np.testing.assert_array_equal(friction_to_mujoco(sym)[1], [0.5, 0.25])


def test_missing_mujoco_raises_with_install_hint(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "mujoco", None)
    with pytest.raises(DependencyNotInstalled, match=r"pip install armcontrol\[mujoco\]"):
        MujocoPlant(two_link_arm(), repair_inertials=True)
    assert "<mujoco" in to_mjcf(two_link_arm(), repair_inertials=True)  # needs no mujoco


def test_package_imports_without_mujoco() -> None:
    code = (
        "import sys; sys.modules['mujoco'] = None\n"
        "import armcontrol, armcontrol.models, armcontrol.simulation\n"
        "import armcontrol.models.urdf, armcontrol.simulation.mujoco_plant\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


# -- MuJoCo ----------------------------------------------------------------------------------
def test_mujoco_accepts_the_repaired_models(mujoco: ModuleType, robot: Manipulator) -> None:
    fixed = make_inertials_physical(robot)
    mj = mujoco.MjModel.from_xml_string(to_mjcf(fixed))
    np.testing.assert_allclose(mj.body_mass[1:], fixed.link_masses(), rtol=1e-15)
    np.testing.assert_array_equal(mj.dof_armature, robot.pinocchio_model.armature)
    assert mj.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    assert mj.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_LIMIT
    np.testing.assert_array_equal(mj.opt.gravity, robot.gravity)


def test_mass_matrix_and_bias_match_pinocchio(
    mujoco: ModuleType, robot: Manipulator, sample_states: States
) -> None:
    plant = MujocoPlant(robot, repair_inertials=True)
    mj = plant.mujoco_model
    data = mujoco.MjData(mj)
    full = np.zeros((mj.nv, mj.nv))
    qs, dqs = sample_states(robot, np.random.default_rng(5), 100)
    for q, dq in zip(qs, dqs, strict=True):
        data.qpos[:], data.qvel[:] = q, dq
        mujoco.mj_forward(mj, data)
        mujoco.mj_fullM(mj, data, full)
        np.testing.assert_allclose(full, robot.mass_matrix(q), rtol=0, atol=1e-10)
        np.testing.assert_allclose(
            data.qfrc_bias, robot.nonlinear_effects(q, dq), rtol=0, atol=1e-10
        )


@pytest.mark.parametrize("factory", [two_link_arm, puma560_3dof], ids=["two_link", "puma3"])
def test_rk4_agrees_with_the_rk4_plant(
    mujoco: ModuleType, factory: Callable[[], Manipulator]
) -> None:
    robot = factory()
    ref = _run(Plant(robot), robot)
    got = _run(MujocoPlant(robot, integrator="RK4", repair_inertials=True), robot)
    assert got.completed
    assert np.abs(got.q - ref.q).max() < 1e-6
    assert np.abs(got.dq - ref.dq).max() < 1e-6


def test_a_compiled_adaptive_law_runs_on_mujoco_as_on_the_rk4_plant(mujoco: ModuleType) -> None:
    """A compiled controller on a plant that is not the built-in one runs in simulate's Python
    loop: AIDLC (whose step cost depends on its options) tracks on MuJoCo's RK4 as on the
    built-in plant."""
    robot = two_link_arm()
    opts: dict[str, Any] = dict(duration=1.0, sample_time=1e-3, log_signals=False)
    ctrl = make_controller("aidlc", robot)
    ref = simulate(Plant(robot), ctrl, _scenario(robot), **opts)
    got = simulate(MujocoPlant(robot, integrator="RK4", repair_inertials=True), ctrl,
                   _scenario(robot), **opts)  # fmt: skip
    assert got.completed and ref.completed
    assert np.abs(got.q - ref.q).max() < 1e-6


def test_the_step_limit_on_mujoco_states_the_controllers_own_cost(mujoco: ModuleType) -> None:
    """A run on MuJoCo too long for MAX_RUN_STEPS is refused before it starts, at the
    controller's stated cost per step (IDC's, not the 10 µs of a controller that states none)."""
    from armcontrol.controllers.base import Controller
    from armcontrol.simulation.batch import MAX_RUN_STEPS

    robot = two_link_arm()
    ctrl = InverseDynamicControl(robot)
    per_step = type(ctrl).estimated_step_seconds(ctrl.parameters())
    assert per_step != Controller.step_seconds
    with pytest.raises(InvalidParameterError) as info:
        simulate(MujocoPlant(robot, repair_inertials=True), ctrl, _scenario(robot),
                 duration=(MAX_RUN_STEPS + 1) * 1e-3, sample_time=1e-3)  # fmt: skip
    assert f"at {per_step * 1e6:.3g} µs per step" in str(info.value)


@pytest.mark.parametrize("factory", [two_link_arm, puma560_3dof], ids=["two_link", "puma3"])
def test_euler_converges_at_first_order(
    mujoco: ModuleType, factory: Callable[[], Manipulator]
) -> None:
    robot = factory()
    ref = _run(Plant(robot), robot)
    plant = MujocoPlant(robot, integrator="Euler", repair_inertials=True)
    errors = [np.abs(_run(plant, robot, m).q - ref.q).max() for m in (1, 2, 4)]
    assert errors[0] > 1e-6  # far above the RK4 reference's own error
    for coarse, fine in itertools.pairwise(errors):
        assert coarse / fine == pytest.approx(2.0, abs=0.5)


def test_viscous_friction_matches_the_rk4_plant(mujoco: ModuleType) -> None:
    robot = puma560_3dof()
    fr = puma560_friction(3)
    viscous = JointFriction(fr.viscous, np.zeros(3), np.zeros(3))
    ref = _run(Plant(robot, viscous), robot)
    got = _run(MujocoPlant(robot, viscous, repair_inertials=True), robot)
    assert np.abs(got.q - ref.q).max() < 1e-6


def test_coulomb_friction_is_close_to_the_rk4_plant(mujoco: ModuleType) -> None:
    """frictionloss is a soft constraint, not sign(q̇): close, not equal (≈ 6e-3 rad)."""
    robot = puma560_3dof()
    fr = puma560_friction(3)
    half = 0.5 * (fr.coulomb_positive - fr.coulomb_negative)
    symmetric = JointFriction(fr.viscous, half, -half)
    plant = MujocoPlant(robot, symmetric, repair_inertials=True)
    np.testing.assert_allclose(plant.mujoco_model.dof_frictionloss, half)
    ref = _run(Plant(robot, symmetric), robot)
    got = _run(plant, robot)
    assert np.abs(got.q - ref.q).max() < 0.05
    with pytest.raises(InvalidParameterError, match="symmetric_coulomb"):
        MujocoPlant(robot, fr, repair_inertials=True)
    MujocoPlant(robot, fr, repair_inertials=True, symmetric_coulomb=True)


def test_user_mjcf_string_and_file(mujoco: ModuleType, tmp_path: pathlib.Path) -> None:
    robot = two_link_arm()
    text = to_mjcf(robot, repair_inertials=True)
    path = tmp_path / "arm.xml"
    path.write_text(text)
    ref = _run(MujocoPlant(robot, repair_inertials=True), robot)
    for source in (text, path, str(path)):
        plant = MujocoPlant(robot, mjcf=source)
        assert isinstance(plant, PlantLike)
        np.testing.assert_array_equal(_run(plant, robot).q, ref.q)
    # Friction passed with a user file overrides the file's joint parameters.
    fr = JointFriction(np.array([0.5, 0.25]), np.zeros(2), np.zeros(2))
    plant = MujocoPlant(robot, fr, mjcf=text)
    assert plant.friction is fr
    np.testing.assert_array_equal(plant.mujoco_model.dof_damping, [0.5, 0.25])
    # ... the Coulomb part too, as frictionloss; an asymmetric one only by its mean magnitude
    coulomb = JointFriction(np.zeros(2), np.array([1.0, 3.0]), np.array([-1.0, -3.0]))
    np.testing.assert_array_equal(
        MujocoPlant(robot, coulomb, mjcf=text).mujoco_model.dof_frictionloss, [1.0, 3.0]
    )
    uneven = JointFriction(np.zeros(2), np.array([1.0, 3.0]), np.array([-2.0, -1.0]))
    with pytest.raises(InvalidParameterError, match="symmetric_coulomb=True"):
        MujocoPlant(robot, uneven, mjcf=text)
    np.testing.assert_array_equal(
        MujocoPlant(robot, uneven, mjcf=text, symmetric_coulomb=True).mujoco_model.dof_frictionloss,
        [1.5, 2.0],
    )


def test_user_mjcf_is_validated(mujoco: ModuleType) -> None:
    robot = two_link_arm()
    with pytest.raises(ModelError, match="has 6 joints"):
        MujocoPlant(robot, mjcf=to_mjcf(puma560(), repair_inertials=True))
    ball = (
        '<mujoco><worldbody><body><joint name="b" type="ball"/><geom size="0.1"/></body>'
        "</worldbody></mujoco>"
    )
    with pytest.raises(ModelError, match=r"\['b'\] are not hinge or slide"):
        MujocoPlant(robot, mjcf=ball)
    with pytest.raises(ModelError, match="MJCF file not found"):
        MujocoPlant(robot, mjcf="/nonexistent/arm.xml")
    with pytest.raises(ModelError, match="could not load"):
        MujocoPlant(robot, mjcf="<mujoco><worldbody><body></mujoco>")


def test_a_generated_mjcf_that_mujoco_refuses_is_a_model_error_naming_the_model(
    mujoco: ModuleType,
) -> None:
    """A name with a NUL character ends the text MuJoCo reads (a C string) inside the XML:
    MuJoCo's refusal becomes a ModelError that names the model and says what MuJoCo said."""
    base = two_link_arm()
    robot = Manipulator(base.pinocchio_model.copy(), "arm\x00b")
    with pytest.raises(ModelError) as info:
        MujocoPlant(robot, repair_inertials=True)
    assert str(info.value).startswith(
        "arm\x00b: MuJoCo refused the generated MJCF: XML parse error"
    )


def test_plant_arguments(mujoco: ModuleType) -> None:
    robot = two_link_arm()
    with pytest.raises(InvalidParameterError, match=r"^integrator must be one of \['RK4', "):
        MujocoPlant(robot, integrator="RK45", repair_inertials=True)
    with pytest.raises(ModelError, match="repair_inertials=True"):
        MujocoPlant(robot)
    with pytest.raises(InvalidParameterError, match="friction has 3 joints"):
        MujocoPlant(robot, puma560_friction(3), repair_inertials=True)
    plant = MujocoPlant(robot, integrator="implicitfast", repair_inertials=True)
    assert plant.mujoco_model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert plant.n_joints == 2 and plant.integrator == "implicitfast"


def test_integrators_are_independent(mujoco: ModuleType) -> None:
    robot = two_link_arm()
    plant = MujocoPlant(robot, repair_inertials=True)
    a, b = plant.make_integrator(), plant.make_integrator()
    q, dq = np.array([0.1, 0.2]), np.zeros(2)
    qa, dqa = q.copy(), dq.copy()
    a.step(qa, dqa, np.zeros(2), 1e-4)
    assert a.mj_model.opt.timestep == 1e-4
    assert b.mj_model.opt.timestep == plant.mujoco_model.opt.timestep == 1e-3
    qb, dqb = q.copy(), dq.copy()
    b.step(qb, dqb, np.zeros(2), 1e-4)
    np.testing.assert_array_equal(qa, qb)
    assert not np.array_equal(dqa, dq)  # gravity moved it


def test_user_mjcf_errors_name_the_source_and_the_text_is_kept(
    mujoco: ModuleType, tmp_path: pathlib.Path
) -> None:
    """A string is recognised by its leading '<' (after white space), a path is read as
    UTF-8 and kept; errors say which source, with the counts."""
    robot = two_link_arm()
    six = to_mjcf(puma560(), repair_inertials=True)
    with pytest.raises(ModelError) as info:
        MujocoPlant(robot, mjcf="\n  " + six)
    assert str(info.value) == "mjcf string has 6 joints (nq=6, nv=6); the model has 2"
    path = tmp_path / "puma é.xml"
    path.write_text(six, encoding="utf-8")
    with pytest.raises(ModelError) as info:
        MujocoPlant(robot, mjcf=path)
    assert str(info.value) == f"MJCF file {str(path)!r} has 6 joints (nq=6, nv=6); the model has 2"
    missing = tmp_path / "none.xml"
    with pytest.raises(ModelError) as info:
        MujocoPlant(robot, mjcf=missing)
    assert str(info.value) == f"MJCF file not found: {str(missing)!r}"
    text = "<!-- é -->\n" + to_mjcf(robot, repair_inertials=True)
    arm = tmp_path / "arm.xml"
    arm.write_text(text, encoding="utf-8")
    assert MujocoPlant(robot, mjcf=arm).mjcf == text
    assert MujocoPlant(robot, mjcf="  " + text).mjcf == "  " + text
    with pytest.raises(InvalidTypeError) as info:
        MujocoPlant(None)  # type: ignore[arg-type]
    assert str(info.value) == "model must be a Manipulator, got NoneType"


def test_a_user_mjcf_file_is_read_as_utf8_whatever_the_locale(
    mujoco: ModuleType, tmp_path: pathlib.Path
) -> None:
    """Under an ASCII locale (LC_ALL=C without Python's UTF-8 mode) a UTF-8 file with
    non-ASCII text loads and is kept as written."""
    text = "<!-- é, ü -->\n" + to_mjcf(two_link_arm(), repair_inertials=True)
    path = tmp_path / "arm.xml"
    path.write_bytes(text.encode("utf-8"))
    code = (
        "import locale, pathlib, sys\n"
        "from armcontrol.models import two_link_arm\n"
        "from armcontrol.simulation.mujoco_plant import MujocoPlant\n"
        "assert locale.getpreferredencoding(False) != 'UTF-8' and not sys.flags.utf8_mode\n"
        "plant = MujocoPlant(two_link_arm(), mjcf=pathlib.Path(sys.argv[1]))\n"
        "assert plant.mjcf == pathlib.Path(sys.argv[1]).read_bytes().decode('utf-8')\n"
    )
    env = {**os.environ, "LC_ALL": "C", "PYTHONUTF8": "0"}
    done = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True,
                          text=True, encoding="utf-8", env=env)  # fmt: skip
    assert done.returncode == 0, done.stderr
