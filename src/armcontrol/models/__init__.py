"""Manipulator models: the model type, DH (and URDF) builders, shipped robots, friction."""

from .dh import DHLink, LinkInertial, dh_transform, from_dh
from .manipulator import JointFriction, Manipulator
from .robots import puma560, puma560_3dof, puma560_friction, two_link_arm

__all__ = [
    "DHLink",
    "JointFriction",
    "LinkInertial",
    "Manipulator",
    "dh_transform",
    "from_dh",
    "puma560",
    "puma560_3dof",
    "puma560_friction",
    "two_link_arm",
]
