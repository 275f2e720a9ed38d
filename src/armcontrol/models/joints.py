"""The joints of a Pinocchio model of a serial arm: each joint's kind and axis, and the check
that the joints form one chain. Every reader and writer of a model (URDF, MJCF, the compiled
kernels, the inertia repair) asks these two questions the same way."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .._types import Array
from ..errors import ModelError

__all__ = ["check_serial", "joint_axis"]


def joint_axis(model: pin.Model, joint_id: int) -> tuple[str, Array]:
    """Kind (``"revolute"`` or ``"prismatic"``) and unit axis of joint ``joint_id`` of
    ``model`` (a Pinocchio model), in the joint's frame.

    Parameters
    ----------
    model : pinocchio.Model
        The model.
    joint_id : int
        Pinocchio's joint index (1 … njoints − 1; 0 is the universe).

    Raises
    ------
    ModelError
        If the joint is not a one-coordinate revolute or prismatic joint, or its axis is not
        of unit length (to 1e-12): Pinocchio keeps an unaligned joint's axis as given, and
        with an axis of length 2 the joint turns 2 rad per unit of q, which a URDF or MJCF
        joint (or the compiled kernels) cannot express.
    """
    jmodel = model.joints[joint_id]
    name = model.names[joint_id]
    if jmodel.nq != 1 or jmodel.nv != 1:
        raise ModelError(
            f"joint {name!r} ({jmodel.shortname()}) is not a one-coordinate revolute or "
            f"prismatic joint"
        )
    jdata = jmodel.createData()
    jmodel.calc(jdata, np.zeros(1))
    s = np.array(jdata.S, dtype=float).reshape(6)
    lin, ang = s[:3], s[3:]
    what = f"joint {name!r} ({jmodel.shortname()})"
    if np.linalg.norm(lin) < 1e-15 and np.linalg.norm(ang) > 0:
        return "revolute", _unit(ang, what)
    if np.linalg.norm(ang) < 1e-15 and np.linalg.norm(lin) > 0:
        return "prismatic", _unit(lin, what)
    raise ModelError(f"{what} is neither revolute nor prismatic")


def _unit(axis: Array, what: str) -> Array:
    length = float(np.linalg.norm(axis))
    if abs(length - 1.0) > 1e-12:
        raise ModelError(
            f"{what} has an axis of length {length:g}, not 1: its coordinate would not be the "
            f"joint's displacement (rad or m)"
        )
    return axis / length


def check_serial(model: pin.Model, what: str) -> None:
    """Raise :class:`ModelError` unless joint i's parent is joint i − 1 for every joint.

    Parameters
    ----------
    model : pinocchio.Model
        The model.
    what : str
        The model's name, for the message.
    """
    for i in range(1, model.njoints):
        if model.parents[i] != i - 1:
            raise ModelError(
                f"{what}: joint {model.names[i]!r} hangs off joint "
                f"{model.names[model.parents[i]]!r}, not the previous joint: not a serial chain"
            )
