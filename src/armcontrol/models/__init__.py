"""Manipulator models: the model type, DH and URDF builders, shipped robots, friction, physical
inertials, and the URDF and MJCF writers."""

from collections.abc import Callable, Mapping

from .dh import DHLink, LinkInertial, dh_transform, from_dh
from .inertia import check_physical_inertials, make_inertials_physical, rigid_body_problems
from .manipulator import JointFriction, Manipulator
from .mjcf import friction_to_mujoco, to_mjcf
from .robots import puma560, puma560_3dof, puma560_friction, two_link_arm
from .urdf import from_urdf, shipped_urdf, to_urdf

__all__ = [
    "ROBOTS",
    "DHLink",
    "JointFriction",
    "LinkInertial",
    "Manipulator",
    "check_physical_inertials",
    "dh_transform",
    "friction_to_mujoco",
    "from_dh",
    "from_urdf",
    "load_robot",
    "make_inertials_physical",
    "puma560",
    "puma560_3dof",
    "puma560_friction",
    "rigid_body_problems",
    "shipped_urdf",
    "to_mjcf",
    "to_urdf",
    "two_link_arm",
]

#: Shipped robots by name.
ROBOTS: dict[str, Callable[[], Manipulator]] = {
    "puma560": puma560,
    "puma560-3dof": puma560_3dof,
    "two-link": two_link_arm,
}


def load_robot(
    name: str,
    *,
    lock_joints: Mapping[str, float] | None = None,
    tip_link: str | None = None,
) -> Manipulator:
    """A shipped robot by name (see :data:`ROBOTS`) or a URDF file by path (``*.urdf``).

    Parameters
    ----------
    name : str
        A name in :data:`ROBOTS` or the path of a ``.urdf`` file.
    lock_joints : mapping of joint name -> float, optional
        Joints to lock at these values (rad or m): :func:`from_urdf`'s ``lock_joints`` for a
        file, :meth:`Manipulator.with_locked_joints` for a shipped robot.
    tip_link : str, optional
        For a URDF file: keep the chain from the base to this link (see :func:`from_urdf`).
        Shipped robots are serial chains and take none.
    """
    from .._names import did_you_mean
    from ..errors import InvalidParameterError, InvalidTypeError, JointLockError

    if not isinstance(name, str):
        raise InvalidTypeError(
            f"robot must be a name {sorted(ROBOTS)} or a path to a .urdf file, "
            f"got {type(name).__name__}"
        )
    if name.lower().endswith(".urdf"):
        from .urdf import from_urdf

        return from_urdf(name, lock_joints=lock_joints, tip_link=tip_link)
    if name not in ROBOTS:
        raise InvalidParameterError(
            f"robot must be one of {sorted(ROBOTS)} or a path to a .urdf file, got {name!r}"
            f"{did_you_mean(name, ROBOTS)}"
        )
    if tip_link is not None:
        raise JointLockError(
            f"tip_link: {name} is a serial chain, tip_link is for URDF trees; lock the joints "
            f"past a link with lock_joints instead",
            argument="tip_link",
        )
    robot = ROBOTS[name]()
    return robot.with_locked_joints(lock_joints) if lock_joints else robot
