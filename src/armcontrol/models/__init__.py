"""Manipulator models: the model type, DH and URDF builders, shipped robots, friction, physical
inertials, and the URDF and MJCF writers."""

from collections.abc import Callable

from .dh import DHLink, LinkInertial, dh_transform, from_dh
from .inertia import check_physical_inertials, make_inertials_physical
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


def load_robot(name: str) -> Manipulator:
    """A shipped robot by name (see :data:`ROBOTS`) or a URDF file by path (``*.urdf``)."""
    from ..errors import InvalidParameterError, InvalidTypeError

    if not isinstance(name, str):
        raise InvalidTypeError(
            f"robot must be a name {sorted(ROBOTS)} or a path to a .urdf file, "
            f"got {type(name).__name__}"
        )
    if name in ROBOTS:
        return ROBOTS[name]()
    if name.lower().endswith(".urdf"):
        from .urdf import from_urdf

        return from_urdf(name)
    raise InvalidParameterError(
        f"robot must be one of {sorted(ROBOTS)} or a path to a .urdf file, got {name!r}"
    )
