"""Build a manipulator from a standard (distal) Denavit–Hartenberg table and link inertials."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .._types import Array
from .._validation import as_vector
from ..errors import ModelError
from .inertia import make_inertials_physical, rigid_body_problems
from .manipulator import Manipulator


@dataclass(frozen=True)
class DHLink:
    """One row of a standard (distal) DH table: T_i = Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i).

    Parameters
    ----------
    d, a : float, m
    alpha : float, rad
    offset : float, rad
        Constant added to the joint angle: θ_i = q_i + offset.

    Notes
    -----
    Every DH joint is revolute (a prismatic joint can come from a URDF file).
    """

    d: float
    a: float
    alpha: float
    offset: float = 0.0


@dataclass(frozen=True)
class LinkInertial:
    """Inertial parameters of one link, expressed in that link's DH frame.

    Parameters
    ----------
    mass : float, kg, >= 0
    com : (3,) array, m -- centre of mass in the link frame.
    inertia : (3,) or (3, 3) array, kg·m² -- tensor about the centre of mass in the link frame;
        a (3,) array is the diagonal (Ixx, Iyy, Izz).
    """

    mass: float
    com: ArrayLike = (0.0, 0.0, 0.0)
    inertia: ArrayLike = field(default=(0.0, 0.0, 0.0))

    def tensor(self) -> Array:
        """The (3, 3) inertia tensor about the centre of mass."""
        arr = np.array(self.inertia, dtype=float)
        return np.diag(arr) if arr.shape == (3,) else arr


def _check_inertial(i: int, link: LinkInertial) -> tuple[float, Array, Array]:
    where = f"link {i + 1}"
    if not np.isfinite(link.mass) or link.mass < 0:
        raise ModelError(f"{where}: mass must be finite and >= 0, got {link.mass}")
    com = np.array(link.com, dtype=float)
    if com.shape != (3,) or not np.all(np.isfinite(com)):
        raise ModelError(f"{where}: com must be a finite (3,) vector, got {link.com!r}")
    tensor = link.tensor()
    if tensor.shape != (3, 3) or not np.all(np.isfinite(tensor)):
        raise ModelError(
            f"{where}: inertia must be (3,) or (3, 3) and finite, got {link.inertia!r}"
        )
    if not np.allclose(tensor, tensor.T, atol=1e-12):
        raise ModelError(f"{where}: inertia tensor must be symmetric, got {tensor.tolist()}")
    # Whether it is a rigid body (mass > 0, no negative moment, the triangle inequality) is
    # checked by the Manipulator, on every path, naming the link.
    return float(link.mass), com, tensor


def dh_transform(link: DHLink, q: float = 0.0) -> pin.SE3:
    """The DH transform of one row ``link`` at joint value ``q``: Rz(θ) Tz(d) Tx(a) Rx(α)."""
    rz = pin.SE3(pin.utils.rotate("z", link.offset + q), np.zeros(3))
    tz = pin.SE3(np.eye(3), np.array([0.0, 0.0, link.d]))
    tx = pin.SE3(np.eye(3), np.array([link.a, 0.0, 0.0]))
    rx = pin.SE3(pin.utils.rotate("x", link.alpha), np.zeros(3))
    return rz * tz * tx * rx


def from_dh(
    links: Sequence[DHLink],
    inertials: Sequence[LinkInertial],
    *,
    name: str = "dh-arm",
    gravity: ArrayLike = (0.0, 0.0, -9.81),
    joint_limits: ArrayLike | None = None,
    velocity_limits: ArrayLike | None = None,
    poses: dict[str, ArrayLike] | None = None,
    repair_inertials: bool = False,
) -> Manipulator:
    """Build a :class:`Manipulator` from a DH table and link inertials.

    Joint i turns about z_{i−1}; link i's frame is the DH frame i, so its
    inertial is attached to joint i at the constant placement Rz(offset_i) Tz(d_i) Tx(a_i) Rx(α_i).
    The tool frame is the last link's DH frame.

    Parameters
    ----------
    links : sequence of DHLink
    inertials : sequence of LinkInertial, same length
    name : str
        Name of the robot.
    gravity : (3,) array, m/s², in the base frame
    joint_limits, velocity_limits, poses
        As in :class:`Manipulator`.
    repair_inertials : bool
        If False (default), a link that is not a physical rigid body (mass 0, a negative
        principal moment, the triangle inequality broken) raises :class:`ModelError` naming
        it. If True, the inertials are replaced by the exactly equivalent physical ones of
        :func:`~armcontrol.models.make_inertials_physical` (same M, C, G) -- for published
        tables such as the PUMA 560's, whose joint-space dynamics are right but whose links
        are not bodies -- and an error is raised only when no such repair exists.

    Raises
    ------
    ModelError
        Naming the DH row or link: a bad table or inertial, a non-physical link, or M(q) at
        q = 0 singular.
    """
    if len(links) == 0:
        raise ModelError("links: a DH table needs at least one row")
    if len(inertials) != len(links):
        raise ModelError(f"inertials: expected one per DH row ({len(links)}), got {len(inertials)}")
    model = pin.Model()
    model.name = name
    model.gravity = pin.Motion(as_vector("gravity", gravity, 3), np.zeros(3))
    parent, placement, parent_frame = 0, pin.SE3.Identity(), 0
    for i, (link, inertial) in enumerate(zip(links, inertials, strict=True)):
        for key in ("d", "a", "alpha", "offset"):
            if not np.isfinite(getattr(link, key)):
                raise ModelError(f"link {i + 1}: DH parameter {key} must be finite")
        jid = model.addJoint(parent, pin.JointModelRZ(), placement, f"joint{i + 1}")
        mass, com, tensor = _check_inertial(i, inertial)
        fixed = dh_transform(link, 0.0)
        try:
            body = pin.Inertia(mass, com, tensor)
        except RuntimeError as exc:  # Pinocchio refuses a negative moment on the diagonal
            where = f"link 'link{i + 1}' (moved by joint 'joint{i + 1}')"
            why = rigid_body_problems(mass, tensor, where) or [f"{where}: {exc}"]
            raise ModelError(f"{name}: not a physical rigid body: " + "; ".join(why)) from exc
        model.appendBodyToJoint(jid, body, fixed)
        joint_frame = model.addJointFrame(jid, parent_frame)
        parent_frame = model.addBodyFrame(f"link{i + 1}", jid, fixed, joint_frame)
        parent, placement = jid, fixed
    if repair_inertials:
        model = make_inertials_physical(model)
    return Manipulator(
        model,
        name,
        joint_limits=joint_limits,
        velocity_limits=velocity_limits,
        poses=poses,
        tool_placement=placement,
    )
