"""MJCF, MuJoCo's model format, written from a :class:`Manipulator` (the twin of ``to_urdf``).

The file has dynamics identical to the Pinocchio model: bodies nested along the chain at
Pinocchio's ``jointPlacements``, joint axes from Pinocchio's joint models, each body's
``<inertial>`` from ``model.inertias`` (mass, centre of mass, ``fullinertia`` about it), the
compiler told not to touch the inertials. Links that no rigid body can have are refused (see
:mod:`armcontrol.models.inertia`) unless the exact repair is asked for.

The text is written directly rather than through ``mujoco.MjSpec`` so that it needs no MuJoCo
(an optional dependency) and stays a readable file a user can edit and load elsewhere; the
MuJoCo tests load every file written here and compare its dynamics with Pinocchio's.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from .._io import xml_attribute
from .._types import Array
from .._validation import as_positive, one_of
from ..errors import InvalidParameterError, InvalidTypeError, ModelError
from .inertia import check_physical_inertials, make_inertials_physical
from .joints import check_serial, joint_axis
from .manipulator import JointFriction, Manipulator

__all__ = ["MUJOCO_INTEGRATORS", "friction_to_mujoco", "to_mjcf"]

#: Integrator names MuJoCo accepts (its own MJCF spellings).
MUJOCO_INTEGRATORS = ("RK4", "Euler", "implicitfast", "implicit")


def _fmt(x: float) -> str:
    return repr(float(x) + 0.0)


def _vec(v: Any) -> str:
    return " ".join(_fmt(x) for x in np.asarray(v, dtype=float).reshape(-1))


def _pose(placement: pin.SE3) -> str:
    quat = pin.Quaternion(np.array(placement.rotation))
    wxyz = (quat.w, quat.x, quat.y, quat.z)
    return f'pos="{_vec(placement.translation)}" quat="{_vec(wxyz)}"'


def friction_to_mujoco(
    friction: JointFriction, *, symmetric_coulomb: bool = False
) -> tuple[Array, Array]:
    """MuJoCo joint ``damping`` and ``frictionloss`` for a :class:`JointFriction`.

    Viscous B maps to ``damping`` exactly. MuJoCo's ``frictionloss`` is symmetric (a
    dry-friction constraint of magnitude f that also holds the joint at rest), so Coulomb
    friction with T_c⁺ ≠ ``|T_c⁻|`` is refused unless ``symmetric_coulomb=True``: then f is the
    mean magnitude ``(T_c⁺ + |T_c⁻|)/2`` and the asymmetric part (T_c⁺ + T_c⁻)/2 is dropped.

    Returns
    -------
    damping, frictionloss : (n,) arrays
    """
    pos, neg = friction.coulomb_positive, friction.coulomb_negative
    bad = np.flatnonzero(~np.isclose(pos, -neg, rtol=1e-12, atol=0.0))
    if bad.size and not symmetric_coulomb:
        joints = ", ".join(f"joint {j + 1}: T_c+ = {pos[j]:g}, T_c- = {neg[j]:g}" for j in bad)
        raise InvalidParameterError(
            f"friction: MuJoCo's frictionloss is symmetric, but the Coulomb friction is not "
            f"({joints}); pass symmetric_coulomb=True to use the mean magnitude "
            f"(T_c+ + |T_c-|)/2 and drop the asymmetric part (T_c+ + T_c-)/2"
        )
    return friction.viscous.copy(), 0.5 * (pos - neg)


def to_mjcf(
    model: Manipulator,
    friction: JointFriction | None = None,
    *,
    repair_inertials: bool = False,
    symmetric_coulomb: bool = False,
    integrator: str = "RK4",
    timestep: float = 1e-3,
) -> str:
    """MJCF text of ``model`` with dynamics identical to its Pinocchio model.

    Bodies are nested along the chain; body k's frame is Pinocchio's joint-k frame, placed at
    ``jointPlacements[k]`` (``pos``, ``quat``) in its parent's; the joint sits at the body
    origin with Pinocchio's axis; ``<inertial>`` carries ``model.inertias[k]`` (``mass``,
    centre of mass ``pos``, ``fullinertia`` about it). Gravity is the model's; contacts and
    joint limits are disabled; rotor inertia (``model.armature``) becomes the joint
    ``armature``; friction maps to ``damping`` and ``frictionloss``
    (:func:`friction_to_mujoco`). The compiler is told not to touch the inertials
    (``inertiafromgeom="false"``, ``balanceinertia="false"``, ``boundmass = boundinertia = 0``).

    Parameters
    ----------
    model : Manipulator
    friction : JointFriction, optional
    repair_inertials : bool
        If the inertials are not physical (:func:`check_physical_inertials`), use
        :func:`make_inertials_physical` (exact) instead of raising.
    symmetric_coulomb : bool
        See :func:`friction_to_mujoco`.
    integrator : {"RK4", "Euler", "implicitfast", "implicit"}
    timestep : float, s
        Written to ``<option>``; :class:`MujocoPlant` sets it to each step's h anyway.

    Raises
    ------
    ModelError
        If an inertial is not physical and ``repair_inertials`` is False (the message names
        every failing link and condition), or if no exact repair exists.
    """
    if not isinstance(model, Manipulator):
        raise InvalidTypeError(f"model must be a Manipulator, got {type(model).__name__}")
    one_of("integrator", integrator, MUJOCO_INTEGRATORS)
    ts = as_positive("timestep", timestep)
    problems = check_physical_inertials(model)
    if problems:
        if not repair_inertials:
            raise ModelError(
                f"{model.name}: MuJoCo would refuse these inertials: "
                + "; ".join(problems)
                + ". Pass repair_inertials=True to use make_inertials_physical(model), an exact "
                "repair that leaves M, C and G unchanged (MuJoCo's balanceinertia would change "
                "the dynamics)"
            )
        model = make_inertials_physical(model)
    pm = model.pinocchio_model
    check_serial(pm, model.name)
    n = pm.nv
    if friction is not None:
        if friction.n_joints != n:
            raise InvalidParameterError(f"friction has {friction.n_joints} joints, model has {n}")
        damping, frictionloss = friction_to_mujoco(friction, symmetric_coulomb=symmetric_coulomb)
    else:
        damping, frictionloss = np.zeros(n), np.zeros(n)
    armature = np.array(pm.armature, dtype=float)
    g = np.array(pm.gravity.linear, dtype=float)
    lines = [
        f'<mujoco model="{xml_attribute(model.name)}">',
        "  <!-- Generated by armcontrol.models.to_mjcf: body k is Pinocchio's",
        "       joint-k frame; inertials are model.inertias (about the centre of mass). -->",
        '  <compiler angle="radian" autolimits="true" inertiafromgeom="false" '
        'balanceinertia="false" boundmass="0" boundinertia="0"/>',
        f'  <option timestep="{_fmt(ts)}" integrator="{integrator}" gravity="{_vec(g)}">',
        '    <flag contact="disable" limit="disable"/>',
        "  </option>",
        "  <worldbody>",
    ]
    indent = "    "
    for k in range(1, n + 1):
        kind, axis = joint_axis(pm, k)
        name = xml_attribute(pm.names[k])
        inertia = pm.inertias[k]
        t = np.array(inertia.inertia, dtype=float)
        full = (t[0, 0], t[1, 1], t[2, 2], t[0, 1], t[0, 2], t[1, 2])
        jtype = "hinge" if kind == "revolute" else "slide"
        lines += [
            f'{indent}<body name="{name}_body" {_pose(pm.jointPlacements[k])}>',
            f'{indent}  <joint name="{name}" type="{jtype}" pos="0 0 0" '
            f'axis="{_vec(axis)}" limited="false" damping="{_fmt(damping[k - 1])}" '
            f'frictionloss="{_fmt(frictionloss[k - 1])}" armature="{_fmt(armature[k - 1])}"/>',
            f'{indent}  <inertial pos="{_vec(inertia.lever)}" mass="{_fmt(inertia.mass)}" '
            f'fullinertia="{_vec(full)}"/>',
        ]
        indent += "  "
    lines.append(f'{indent}<site name="tool" {_pose(model.tool_placement)}/>')
    for _ in range(n):
        indent = indent[:-2]
        lines.append(f"{indent}</body>")
    lines += ["  </worldbody>", "</mujoco>", ""]
    return "\n".join(lines)
