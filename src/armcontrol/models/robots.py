"""The shipped robots: PUMA 560 (6 and 3 joints) and a two-link planar arm.

PUMA 560 data: Armstrong, Khatib & Burdick (1986) as tabulated by Corke (see docs/robots.md).
Link-only dynamics (no rotor inertia) unless ``rotor_inertia=True``. Two links of that table
are not rigid bodies (link 1 has no mass but 0.35 kg·m² about y; link 3 breaks the triangle
inequality), so the shipped model carries the exactly equivalent physical inertials of
:func:`~armcontrol.models.make_inertials_physical`: the same M, C and G as the table.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .dh import DHLink, LinkInertial, dh_transform, from_dh
from .manipulator import JointFriction, Manipulator

_DEG = np.pi / 180.0

PUMA560_DH = (
    DHLink(d=0.6718, a=0.0, alpha=np.pi / 2),
    DHLink(d=0.0, a=0.4318, alpha=0.0),
    DHLink(d=0.15005, a=0.0203, alpha=-np.pi / 2),
    DHLink(d=0.4318, a=0.0, alpha=np.pi / 2),
    DHLink(d=0.0, a=0.0, alpha=-np.pi / 2),
    DHLink(d=0.0, a=0.0, alpha=0.0),
)
PUMA560_INERTIALS = (
    LinkInertial(0.0, (0.0, 0.0, 0.0), (0.0, 0.35, 0.0)),
    LinkInertial(17.4, (-0.3638, 0.006, 0.2275), (0.13, 0.524, 0.539)),
    LinkInertial(4.8, (-0.0203, -0.0141, 0.070), (0.066, 0.086, 0.0125)),
    LinkInertial(0.82, (0.0, 0.019, 0.0), (0.0018, 0.0013, 0.0018)),
    LinkInertial(0.34, (0.0, 0.0, 0.0), (0.0003, 0.0004, 0.0003)),
    LinkInertial(0.09, (0.0, 0.0, 0.032), (0.00015, 0.00015, 0.00004)),
)
PUMA560_LIMITS_DEG = np.array(
    [[-160, 160], [-45, 225], [-225, 45], [-110, 170], [-100, 100], [-266, 266]], dtype=float
)
#: Speeds used to size fuzzy rule ranges and random test states (rad/s); not hardware limits.
PUMA560_SPEED = np.array([2.0, 2.0, 2.0, 4.0, 4.0, 4.0])
PUMA560_POSES_DEG = {
    "zero": (0, 0, 0, 0, 0, 0),
    "ready": (0, 90, -90, 0, 0, 0),
    "nominal": (0, 45, -180, 0, 45, 0),
    "stretch": (0, 0, -90, 0, 0, 0),
}
#: Drive data: motor inertia Jm, gear ratio G, viscous B and Coulomb (Tc+, Tc−), motor side.
PUMA560_MOTOR_INERTIA = np.array([2.0e-4, 2.0e-4, 2.0e-4, 3.3e-5, 3.3e-5, 3.3e-5])
PUMA560_GEAR_RATIO = np.array([-62.6111, 107.815, -53.7063, 76.0364, 71.923, 76.686])
PUMA560_VISCOUS_MOTOR = np.array([1.48e-3, 8.17e-4, 1.38e-3, 7.12e-5, 8.26e-5, 3.67e-5])
PUMA560_COULOMB_MOTOR = np.array(
    [
        [0.395, -0.435],
        [0.126, -0.071],
        [0.132, -0.105],
        [0.0112, -0.0169],
        [0.00926, -0.0145],
        [0.00396, -0.0105],
    ]
)


def puma560(*, rotor_inertia: bool = False) -> Manipulator:
    """The 6-joint PUMA 560 (standard DH, link-only dynamics by default).

    The published inertials (:data:`PUMA560_INERTIALS`) are not all rigid bodies; the model
    carries their exact physical equivalent (``from_dh(..., repair_inertials=True)``): the
    same M, C, G, with link 1 a disc with a 1 kg point mass on the joint-1 axis and some
    axis-symmetric inertia moved from link 2 to link 3 across the joint-3 axis.

    Parameters
    ----------
    rotor_inertia : bool
        If True, M(q) includes the reflected rotor inertia J_m G² on its diagonal.
    """
    robot = from_dh(
        PUMA560_DH,
        PUMA560_INERTIALS,
        repair_inertials=True,
        name="puma560",
        joint_limits=PUMA560_LIMITS_DEG * _DEG,
        velocity_limits=PUMA560_SPEED,
        poses={k: np.array(v, dtype=float) * _DEG for k, v in PUMA560_POSES_DEG.items()},
    )
    if rotor_inertia:
        robot = robot.with_rotor_inertia(PUMA560_MOTOR_INERTIA * PUMA560_GEAR_RATIO**2)
    return robot


def puma560_3dof(*, rotor_inertia: bool = False) -> Manipulator:
    """The 3-joint PUMA 560 of the paper's Section 4 (``rotor_inertia``: include the reflected
    rotor inertias, as :func:`puma560`).

    Joints 4–6 are locked at 0, so links 4–6 ride on link 3: Pinocchio's
    ``buildReducedModel`` merges their inertials into link 3's body exactly. Its M, N and G are
    the 6-joint ones restricted to joints 1–3 with q̇₄…₆ = 0.
    """
    full = puma560(rotor_inertia=rotor_inertia)
    model = full.pinocchio_model
    locked = [model.getJointId(f"joint{i}") for i in (4, 5, 6)]
    reduced = pin.buildReducedModel(model, locked, np.zeros(model.nq))
    if rotor_inertia:
        reduced.armature = np.array(model.armature[:3])
    tool = pin.SE3.Identity()
    for link in PUMA560_DH[2:]:
        # Frames 3..6 are rigidly attached to joint 3 when q4..q6 = 0.
        tool = tool * dh_transform(link, 0.0)
    return Manipulator(
        reduced,
        "puma560-3dof",
        joint_limits=full.joint_limits[:3],
        velocity_limits=full.velocity_limits[:3],
        poses={k: v[:3] for k, v in full.poses.items()},
        tool_placement=tool,
        locked_from=(model.copy(), locked),
    )


def puma560_friction(n_joints: int = 6) -> JointFriction:
    """PUMA 560 joint friction reflected to the link side: viscous B G², Coulomb T_c ``|G|``, for
    the first ``n_joints`` (3 or 6) joints."""
    g = np.abs(PUMA560_GEAR_RATIO[:n_joints])
    return JointFriction(
        viscous=PUMA560_VISCOUS_MOTOR[:n_joints] * g**2,
        coulomb_positive=PUMA560_COULOMB_MOTOR[:n_joints, 0] * g,
        coulomb_negative=PUMA560_COULOMB_MOTOR[:n_joints, 1] * g,
    )


#: Two-link planar arm: lengths (m), masses (kg), uniform slender links.
TWO_LINK_LENGTHS = (0.6, 0.5)
TWO_LINK_MASSES = (3.0, 2.0)


def two_link_arm(
    lengths: tuple[float, float] = TWO_LINK_LENGTHS,
    masses: tuple[float, float] = TWO_LINK_MASSES,
    *,
    gravity: float = 9.81,
) -> Manipulator:
    """A two-link planar arm moving in a vertical plane.

    Joint axes are horizontal (base z); gravity acts along −y of the base frame; q = 0 is the
    arm stretched horizontally along +x. Each link is a uniform slender bar: centre of mass at
    half its length, inertia m l²/12 about the centre of mass for rotation in the plane.
    ``lengths`` l = (0.6, 0.5) m and ``masses`` m = (3.0, 2.0) kg by default; ``gravity`` in
    m/s².
    """
    links = tuple(DHLink(d=0.0, a=float(length), alpha=0.0) for length in lengths)
    inertials = tuple(
        LinkInertial(
            float(m),
            (-0.5 * float(length), 0.0, 0.0),
            (0.0, m * length**2 / 12.0, m * length**2 / 12.0),
        )
        for m, length in zip(masses, lengths, strict=True)
    )
    return from_dh(
        links,
        inertials,
        name="two-link",
        gravity=(0.0, -gravity, 0.0),
        joint_limits=[[-np.pi, np.pi], [-np.pi, np.pi]],
        velocity_limits=[3.0, 3.0],
        poses={"zero": (0.0, 0.0), "down": (-np.pi / 2, 0.0)},
    )
