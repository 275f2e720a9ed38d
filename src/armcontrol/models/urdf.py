"""URDF import and export of fixed-base serial manipulators, through Pinocchio's URDF parser.

:func:`from_urdf` checks the robot description with :mod:`xml.etree` *before* Pinocchio sees
it, so that every problem is reported with the link or joint it concerns (Pinocchio's parser
would either fail with a generic message or, worse, silently accept a description that is not
what its author meant: a movable link without ``<inertial>`` gets zero inertia). It then builds
the same :class:`~armcontrol.models.Manipulator` type as :func:`~armcontrol.models.from_dh`.
A tree (an arm with a two-finger hand) becomes one serial chain with ``tip_link`` or
``lock_joints``: locked joints are made rigid by Pinocchio's ``buildReducedModel`` and the
links they carry stay on the chain as a rigid load. Geometry is never loaded; what is ignored
is said once per file (:class:`~armcontrol.errors.ModelWarning`).

:func:`to_urdf` writes a :class:`~armcontrol.models.Manipulator` as URDF exactly: the URDF link
carried by joint i *is* Pinocchio's joint-i frame, so joint origins are Pinocchio's
``jointPlacements`` and each ``<inertial>`` is ``model.inertias[i]`` (full tensor about the
centre of mass, ``rpy = 0``, expressed in the joint frame). The shipped files
(:func:`shipped_urdf`) were written by it.

Gravity: URDF has no gravity. :func:`from_urdf` takes it as an argument, default
(0, 0, −9.81) m/s² (−z of the base). The shipped two-link arm moves in a vertical plane with
gravity along −y of its base: load it with ``from_urdf(shipped_urdf("two_link"),
gravity=(0, -9.81, 0))``. :func:`to_urdf` records the model's gravity in a comment.
"""

from __future__ import annotations

import math
import pathlib
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from importlib import resources

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .._io import xml_attribute
from .._types import Array
from .._validation import as_vector
from ..errors import (
    InvalidParameterError,
    InvalidTypeError,
    JointLockError,
    ModelError,
    ModelWarning,
)
from .inertia import make_inertials_physical, repair_hint, rigid_body_problems
from .joints import check_serial, joint_axis
from .manipulator import Manipulator, check_lock_value

__all__ = ["SHIPPED_URDF", "from_urdf", "joint_axis", "shipped_urdf", "to_urdf"]

#: Names accepted by :func:`shipped_urdf`.
SHIPPED_URDF = ("puma560", "puma560_3dof", "two_link")

_MOVABLE = ("revolute", "continuous", "prismatic")
_SUPPORTED = (*_MOVABLE, "fixed")
_WHY_UNSUPPORTED = {
    "floating": "a floating (6-DOF) base joint",
    "planar": "a planar (3-DOF) joint",
}
#: Pinocchio's "no limit" value; given to its parser for continuous joints.
_NO_LIMIT = 1.7976931348623157e308
_INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


# -- reading -------------------------------------------------------------------------------------
def _read_source(path_or_string: str | pathlib.Path) -> tuple[str, str]:
    """Return (text, where) for a file path or an XML string; ``where`` names the source."""
    if isinstance(path_or_string, bytes):
        path_or_string = path_or_string.decode()
    if isinstance(path_or_string, str) and path_or_string.lstrip().startswith("<"):
        return path_or_string, "URDF string"
    if not isinstance(path_or_string, (str, pathlib.Path)):
        raise InvalidTypeError(
            f"path_or_string must be a path or a URDF XML string, got {type(path_or_string)}"
        )
    path = pathlib.Path(path_or_string)
    if not path.is_file():
        raise ModelError(f"URDF file not found: {str(path)!r}")
    return path.read_text(encoding="utf-8"), f"URDF file {str(path)!r}"


def _floats(elem: ET.Element, attr: str, n: int, default: Sequence[float], what: str) -> Array:
    """``n`` finite floats from a whitespace-separated attribute (or ``default`` if absent)."""
    raw = elem.get(attr)
    if raw is None:
        return np.array(default, dtype=float)
    try:
        vals = np.array([float(s) for s in raw.split()], dtype=float)
    except ValueError:
        vals = np.array([])
    if vals.shape != (n,) or not np.all(np.isfinite(vals)):
        raise ModelError(f"{what}: {attr}={raw!r} must be {n} finite numbers")
    return vals


def _number(elem: ET.Element | None, attr: str, what: str, default: float | None = None) -> float:
    raw = None if elem is None else elem.get(attr)
    if raw is None:
        if default is None:
            raise ModelError(f"{what}: missing attribute {attr!r}")
        return default
    try:
        val = float(raw)
    except ValueError:
        val = math.nan
    if not math.isfinite(val):
        raise ModelError(f"{what}: {attr}={raw!r} must be a finite number")
    return val


class _Joint:
    """The parts of a URDF ``<joint>`` that the checks need."""

    def __init__(self, elem: ET.Element, index: int) -> None:
        self.elem = elem
        name = elem.get("name")
        if not name:
            raise ModelError(f"joint #{index + 1} has no name attribute")
        self.name = name
        jtype = elem.get("type")
        if jtype is None:
            raise ModelError(f"joint {name!r} has no type attribute")
        self.type = jtype
        parent, child = elem.find("parent"), elem.find("child")
        if parent is None or not parent.get("link"):
            raise ModelError(f"joint {name!r} has no <parent link=...>")
        if child is None or not child.get("link"):
            raise ModelError(f"joint {name!r} has no <child link=...>")
        self.parent = str(parent.get("link"))
        self.child = str(child.get("link"))

    @property
    def movable(self) -> bool:
        return self.type in _MOVABLE

    @property
    def unit(self) -> str:
        return "m" if self.type == "prismatic" else "rad"

    def range(self) -> Array | None:
        """(lower, upper) from ``<limit>``; None for a continuous joint or no range given."""
        limit = self.elem.find("limit")
        if self.type == "continuous" or limit is None:
            return None
        what = f"joint {self.name!r} <limit>"
        lo = _number(limit, "lower", what, 0.0)
        hi = _number(limit, "upper", what, 0.0)
        if lo < hi:
            return np.array([lo, hi])
        if lo == 0.0 and hi == 0.0:
            return None
        raise ModelError(f"{what}: lower ({lo}) must be < upper ({hi})")


def _inertial_values(link: ET.Element, name: str) -> tuple[float, Array] | None:
    """(mass, tensor) of a link's ``<inertial>`` (checked to be finite numbers), or None."""
    inertial = link.find("inertial")
    if inertial is None:
        return None
    what = f"link {name!r}: <inertial>"
    mass = inertial.find("mass")
    if mass is None:
        raise ModelError(f"{what} has no <mass value=...>")
    m = _number(mass, "value", f"{what} <mass>")
    if m < 0:
        raise ModelError(f"{what} <mass>: value must be >= 0, got {m}")
    inertia = inertial.find("inertia")
    if inertia is None:
        raise ModelError(f"{what} has no <inertia ixx=... iyy=... izz=.../>")
    v = {k: _number(inertia, k, f"{what} <inertia>") for k in _INERTIA_KEYS}
    origin = inertial.find("origin")
    if origin is not None:
        _floats(origin, "xyz", 3, (0, 0, 0), f"{what} <origin>")
        _floats(origin, "rpy", 3, (0, 0, 0), f"{what} <origin>")
    tensor = np.array(
        [
            [v["ixx"], v["ixy"], v["ixz"]],
            [v["ixy"], v["iyy"], v["iyz"]],
            [v["ixz"], v["iyz"], v["izz"]],
        ]
    )
    return m, tensor


def _find_loop(start: str, parent_joint: dict[str, _Joint]) -> list[str]:
    """Follow parent links from ``start`` (which is not reachable from the root) to a loop."""
    seen: list[str] = []
    link = start
    while link not in seen:
        seen.append(link)
        link = parent_joint[link].parent
    return seen[seen.index(link) :]


class _Tree:
    """A checked URDF: one tree of links and supported joints, rooted at the base link."""

    def __init__(self, root: ET.Element, where: str) -> None:
        if root.tag != "robot":
            raise ModelError(f"{where}: the root element must be <robot>, got <{root.tag}>")
        self.where = where
        self.robot_name = root.get("name") or "urdf-arm"
        links: dict[str, ET.Element] = {}
        for k, elem in enumerate(root.findall("link")):
            name = elem.get("name")
            if not name:
                raise ModelError(f"{where}: link #{k + 1} has no name attribute")
            if name in links:
                raise ModelError(f"{where}: link {name!r} is defined twice")
            links[name] = elem
        if not links:
            raise ModelError(f"{where}: no <link> elements")
        joints: dict[str, _Joint] = {}
        for k, elem in enumerate(root.findall("joint")):
            joint = _Joint(elem, k)
            if joint.name in joints:
                raise ModelError(f"{where}: joint {joint.name!r} is defined twice")
            if joint.type not in _SUPPORTED:
                why = _WHY_UNSUPPORTED.get(joint.type, f"unknown type {joint.type!r}")
                raise ModelError(
                    f"joint {joint.name!r} has type {joint.type!r} ({why}): armcontrol models "
                    f"fixed-base serial arms; supported joint types are "
                    f"{', '.join(_SUPPORTED)}"
                )
            for role, link in (("parent", joint.parent), ("child", joint.child)):
                if link not in links:
                    raise ModelError(f"joint {joint.name!r}: {role} link {link!r} is not defined")
            if joint.parent == joint.child:
                raise ModelError(f"joint {joint.name!r} connects link {joint.parent!r} to itself")
            joints[joint.name] = joint

        parent_joint: dict[str, _Joint] = {}
        for joint in joints.values():
            other = parent_joint.get(joint.child)
            if other is not None:
                raise ModelError(
                    f"link {joint.child!r} is the child of two joints ({other.name!r} and "
                    f"{joint.name!r}): closed kinematic chains are not supported"
                )
            parent_joint[joint.child] = joint
        roots = [name for name in links if name not in parent_joint]
        if not roots:
            loop = _find_loop(next(iter(links)), parent_joint)
            raise ModelError(
                f"{where}: every link is the child of a joint, so the links "
                f"{', '.join(map(repr, loop))} form a closed kinematic chain (loop); "
                f"closed chains are not supported"
            )
        if len(roots) > 1:
            raise ModelError(
                f"{where}: the links {', '.join(map(repr, roots))} are all roots (children of no "
                f"joint); a URDF must form one tree rooted at the base link"
            )
        self.base = roots[0]
        children: dict[str, list[_Joint]] = {name: [] for name in links}
        for joint in joints.values():
            children[joint.parent].append(joint)
        # Links in depth-first order from the base (iterative: deep chains are fine).
        order: list[str] = []
        stack = [self.base]
        while stack:
            link = stack.pop()
            order.append(link)
            stack.extend(joint.child for joint in reversed(children[link]))
        missing = [name for name in links if name not in set(order)]
        if missing:
            loop = _find_loop(missing[0], parent_joint)
            raise ModelError(
                f"{where}: the links {', '.join(map(repr, loop))} form a closed kinematic chain "
                f"(loop) not connected to the base link {self.base!r}; closed chains are not "
                f"supported"
            )
        self.links = links
        self.joints = joints
        self.parent_joint = parent_joint
        self.children = children
        self.order = order
        for joint in joints.values():
            what = f"joint {joint.name!r}"
            origin = joint.elem.find("origin")
            if origin is not None:
                _floats(origin, "xyz", 3, (0, 0, 0), f"{what} <origin>")
                _floats(origin, "rpy", 3, (0, 0, 0), f"{what} <origin>")
            if joint.movable:
                axis_elem = joint.elem.find("axis")
                if axis_elem is not None:
                    axis = _floats(axis_elem, "xyz", 3, (1, 0, 0), f"{what} <axis>")
                    if np.linalg.norm(axis) < 1e-12:
                        raise ModelError(f"{what} <axis>: xyz must not be the zero vector")

    @property
    def movable(self) -> list[_Joint]:
        """Movable joints, parents before children."""
        return [self.parent_joint[s] for s in self.order[1:] if self.parent_joint[s].movable]

    def path(self, link: str) -> list[_Joint]:
        """The joints from the base to ``link``, base first."""
        out = []
        while link in self.parent_joint:
            joint = self.parent_joint[link]
            out.append(joint)
            link = joint.parent
        return out[::-1]

    def attached(self, link: str, through: set[str]) -> list[str]:
        """Links below ``link`` reached through fixed joints and the joints in ``through``."""
        out: list[str] = []
        stack = [link]
        while stack:
            for joint in self.children[stack.pop()]:
                if joint.type == "fixed" or joint.name in through:
                    out.append(joint.child)
                    stack.append(joint.child)
        return out


def _default_lock(joint: _Joint) -> float:
    """Where a joint off the kept chain is locked: 0, or the end of its range nearest to 0."""
    rng = joint.range()
    return 0.0 if rng is None else float(np.clip(0.0, rng[0], rng[1]))


def _mimic(joint: _Joint, tree: _Tree) -> tuple[str, float, float] | None:
    """(leader, multiplier, offset) of a joint's ``<mimic>``, or None."""
    elem = joint.elem.find("mimic")
    if elem is None:
        return None
    what = f"joint {joint.name!r} <mimic>"
    leader = elem.get("joint")
    if not leader or leader not in tree.joints or not tree.joints[leader].movable:
        raise ModelError(f"{what}: joint={leader!r} is not a movable joint of {tree.where}")
    return leader, _number(elem, "multiplier", what, 1.0), _number(elem, "offset", what, 0.0)


class _Selection:
    """Which joints stay movable (a serial chain) and where the others are locked."""

    def __init__(
        self, tree: _Tree, lock_joints: Mapping[str, float] | None, tip_link: str | None
    ) -> None:
        where = tree.where
        movable = tree.movable
        names = [j.name for j in movable]
        locked: dict[str, float] = {}
        if lock_joints is not None and not isinstance(lock_joints, Mapping):
            raise JointLockError(
                f"lock_joints must be a mapping of joint name -> value, got "
                f"{type(lock_joints).__name__}",
                argument="lock_joints",
            )
        for name, value in (lock_joints or {}).items():
            joint = tree.joints.get(name)
            if joint is None or not joint.movable:
                why = "a fixed joint of" if joint is not None else "not a joint of"
                raise JointLockError(
                    f"lock_joints[{name!r}]: {name!r} is {why} {where}; its movable joints are "
                    f"{', '.join(map(repr, names))}",
                    argument="lock_joints",
                    joint=str(name),
                )
            locked[name] = check_lock_value(name, value, joint.range(), joint.unit)
        given = set(locked)
        if tip_link is not None:
            if tip_link not in tree.links:
                raise JointLockError(
                    f"tip_link: {tip_link!r} is not a link of {where}; its links are "
                    f"{', '.join(map(repr, tree.order))}",
                    argument="tip_link",
                )
            on_path = {j.name for j in tree.path(tip_link)}
            for joint in movable:
                if joint.name not in on_path and joint.name not in locked:
                    locked[joint.name] = _default_lock(joint)
        kept = [j for j in movable if j.name not in locked]
        if not movable:
            raise ModelError(f"{where}: the robot has no movable (revolute/prismatic) joint")
        if not kept:
            if tip_link is not None and not any(j.movable for j in tree.path(tip_link)):
                raise JointLockError(
                    f"tip_link: no movable joint between the base link {tree.base!r} and "
                    f"{tip_link!r} ({where})",
                    argument="tip_link",
                )
            raise JointLockError(
                f"lock_joints: every movable joint of {where} is locked; at least one must stay "
                f"movable",
                argument="lock_joints",
            )
        self._check_serial(tree, {j.name for j in kept}, locked)
        self._check_mimic(tree, kept, locked, given)
        chain = [j for j in movable if j.name not in locked]
        self.chain = chain
        self.locked = {j.name: locked[j.name] for j in movable if j.name in locked}
        self.moving_links = set(tree.order) - {tree.base, *tree.attached(tree.base, set(locked))}

    @staticmethod
    def _check_serial(tree: _Tree, kept: set[str], locked: dict[str, float]) -> None:
        below: dict[str, bool] = {}  # link -> a kept joint is at or below it
        for link in reversed(tree.order):
            below[link] = any(j.name in kept or below[j.child] for j in tree.children[link])
        for link in tree.order:
            branches = [j for j in tree.children[link] if j.name in kept or below[j.child]]
            if len(branches) < 2:
                continue
            example: dict[str, float] = {}
            for j in branches:
                inside = [j] if j.name in kept else []
                inside += [
                    tree.parent_joint[s]
                    for s in tree.attached(j.child, set(tree.joints))
                    if tree.parent_joint[s].name in kept
                ]
                example.update({k.name: _default_lock(k) for k in inside})
            lock_example = ", ".join(f"{k!r}: {v:g}" for k, v in example.items())
            raise ModelError(
                f"link {link!r} branches into {len(branches)} chains with movable joints "
                f"(via joints {', '.join(repr(j.name) for j in branches)}): armcontrol models "
                f"serial chains (fixed side branches are fine). Keep one chain: "
                f"tip_link={link!r} keeps the arm up to that link and "
                f"carries the branches below it as a rigid load (their joints locked at 0, or at "
                f"the end of their range nearest to 0), tip_link='<a link of one branch>' keeps "
                f"that branch; or lock joints yourself, e.g. lock_joints={{{lock_example}}}"
            )

    @staticmethod
    def _check_mimic(
        tree: _Tree, kept: list[_Joint], locked: dict[str, float], given: set[str]
    ) -> None:
        for joint in kept:
            mimic = _mimic(joint, tree)
            if mimic is not None:
                leader, mult, off = mimic
                raise ModelError(
                    f"joint {joint.name!r} mimics joint {leader!r} (q = {mult:g} q_{leader} + "
                    f"{off:g}): coupled (mimic) joints are not supported -- the dynamics would "
                    f"need the coupling as a constraint; lock both with lock_joints, e.g. "
                    f"lock_joints={{{leader!r}: ..., {joint.name!r}: ...}}, or pick a tip_link "
                    f"that leaves them off the chain"
                )
        for name in list(locked):
            mimic = _mimic(tree.joints[name], tree)
            if mimic is None:
                continue
            leader, mult, off = mimic
            if leader not in locked:
                raise ModelError(
                    f"joint {name!r} mimics joint {leader!r}, which stays movable: locking "
                    f"{name!r} alone would break the coupling; lock {leader!r} too (or neither)"
                )
            want = mult * locked[leader] + off
            if name not in given:
                locked[name] = want
            elif abs(locked[name] - want) > 1e-9 * max(1.0, abs(want)):
                raise JointLockError(
                    f"lock_joints[{name!r}]: {locked[name]:g} contradicts its <mimic> of "
                    f"{leader!r}: q = {mult:g} × {locked[leader]:g} + {off:g} = {want:g}",
                    argument="lock_joints",
                    joint=name,
                )


def _check_inertials(tree: _Tree, sel: _Selection, physical: bool) -> list[str]:
    """Every link's ``<inertial>`` is well formed; why those that move are not rigid bodies.

    A link moved by a kept joint must have an ``<inertial>`` (Pinocchio would silently give
    it none). Links that never move (the base and what is fixed to it) are not checked for
    physics: their inertia has no effect on a fixed-base arm.
    """
    for joint in sel.chain:
        if tree.links[joint.child].find("inertial") is None:
            raise ModelError(
                f"link {joint.child!r} (moved by joint {joint.name!r}) has no <inertial>: "
                f"Pinocchio would silently give it zero mass and inertia; add <inertial> with "
                f"<mass> and <inertia>"
            )
    problems: list[str] = []
    for name in tree.order:
        values = _inertial_values(tree.links[name], name)
        if values is None or not physical or name not in sel.moving_links:
            continue
        mass, tensor = values
        where = f"link {name!r}"
        if mass == 0.0 and not np.any(tensor):
            continue  # a massless frame; the body it belongs to is checked as a whole
        problems += rigid_body_problems(mass, tensor, where)
    return problems


def _notice_ignored(root: ET.Element, tree: _Tree, sel: _Selection) -> None:
    """One warning per file listing what the dynamics do not use (meshes, damping, ...)."""
    meshes = root.findall(".//mesh")
    packages = sum(1 for e in root.iter() for v in e.attrib.values() if v.startswith("package://"))
    damped = []
    for joint in sel.chain:
        dyn = joint.elem.find("dynamics")
        if dyn is not None and any(
            _number(dyn, k, f"joint {joint.name!r} <dynamics>", 0.0) != 0.0
            for k in ("damping", "friction")
        ):
            damped.append(joint.name)
    mimic_fixed = [
        j.name
        for j in tree.joints.values()
        if j.type == "fixed" and j.elem.find("mimic") is not None
    ]

    def listed(names: list[str]) -> str:
        shown = ", ".join(map(repr, names[:3]))
        return shown + (f" and {len(names) - 3} more" if len(names) > 3 else "")

    parts = []
    if meshes or packages:
        parts.append(
            f"{len(meshes)} <mesh> and {packages} package:// reference(s) (geometry is not "
            f"loaded: only joints and <inertial> enter the dynamics)"
        )
    if damped:
        parts.append(
            f"the <dynamics> damping/friction of joints {listed(damped)} (friction belongs to "
            f"the plant: JointFriction)"
        )
    if mimic_fixed:
        parts.append(
            f"<mimic> on the fixed joints {listed(mimic_fixed)} (a fixed joint has no "
            f"coordinate to couple)"
        )
    if parts:
        warnings.warn(f"{tree.where}: ignored {'; '.join(parts)}", ModelWarning, stacklevel=3)


def _complete_limits(tree: _Tree, sel: _Selection) -> tuple[Array, Array]:
    """Joint ranges and speeds of the chain (±π and π rad/s where absent); fix the tree.

    Pinocchio's parser (urdfdom) refuses a revolute or prismatic joint without ``<limit>`` or
    without its effort/velocity attributes, and turns a continuous joint into a 2-coordinate
    (cos, sin) joint; none of that matters to the dynamics, so the tree handed to it is
    completed here, for every movable joint: continuous joints become revolute without
    position limits.
    """
    n = len(sel.chain)
    lim = np.column_stack([np.full(n, -np.pi), np.full(n, np.pi)])
    vel = np.full(n, np.pi)
    index = {j.name: i for i, j in enumerate(sel.chain)}
    for joint in tree.movable:
        rng = joint.range()
        limit = joint.elem.find("limit")
        if limit is None:
            limit = ET.SubElement(joint.elem, "limit")
        elif joint.name in index:
            v = _number(limit, "velocity", f"joint {joint.name!r} <limit>", 0.0)
            if v > 0:
                vel[index[joint.name]] = v
        if rng is not None and joint.name in index:
            lim[index[joint.name]] = rng
        limit.set("effort", limit.get("effort", "0"))
        limit.set("velocity", limit.get("velocity", "0"))
        if joint.type == "continuous":
            joint.elem.set("type", "revolute")
            limit.set("lower", repr(-_NO_LIMIT))
            limit.set("upper", repr(_NO_LIMIT))
    return lim, vel


def from_urdf(
    path_or_string: str | pathlib.Path,
    *,
    name: str | None = None,
    joint_limits: ArrayLike | None = None,
    velocity_limits: ArrayLike | None = None,
    gravity: ArrayLike = (0.0, 0.0, -9.81),
    poses: dict[str, ArrayLike] | None = None,
    tool_link: str | None = None,
    lock_joints: Mapping[str, float] | None = None,
    tip_link: str | None = None,
    repair_inertials: bool = False,
) -> Manipulator:
    """Build a :class:`Manipulator` from a URDF file or string (through Pinocchio).

    The description is checked first; each problem raises :class:`ModelError` naming the
    link or joint: malformed XML (with the parser's message), a joint type other than
    revolute, continuous, prismatic or fixed (e.g. a floating or planar base), a link that is
    the child of two joints or a loop (closed chain), a link from which more than one branch
    with movable joints leaves (not a serial chain: the message names the branches and
    suggests ``tip_link`` or ``lock_joints``; fixed side branches are fine), a ``<mimic>``
    joint that stays movable, a link moved by a joint without ``<inertial>``, a moving link
    that is not a physical rigid body (mass 0 with inertia, a negative principal moment, the
    triangle inequality broken), a missing file. Fixed and locked joints are merged by
    Pinocchio: the inertials of rigidly attached links are added to their parent body.
    Geometry (``<mesh>``, ``package://`` files) and joint ``<dynamics>`` are not used; a
    :class:`~armcontrol.errors.ModelWarning` says so, once per file.

    Parameters
    ----------
    path_or_string : str or pathlib.Path
        A file path, or the URDF text itself (a string starting with ``<``).
    name : str, optional
        Model name; default the ``<robot name>``.
    joint_limits : (n, 2) array, optional
        Joint ranges [rad or m]; default from each joint's ``<limit lower upper>``, or ±π
        where there is none (continuous joints, or ``lower = upper = 0``).
    velocity_limits : (n,) array, optional
        Typical speeds [rad/s or m/s]; default each ``<limit velocity>`` if > 0, else π.
    gravity : (3,) array, m/s²
        Gravity in the base frame (URDF does not record it). Default (0, 0, −9.81). The
        shipped two-link arm needs ``(0, -9.81, 0)``.
    poses : dict of name -> (n,) array, optional
        Named configurations (of the joints that stay movable).
    tool_link : str, optional
        A link rigidly attached to the last moving link whose frame becomes the
        :attr:`~Manipulator.tool_placement`. Default: ``tip_link`` if given, else the link
        named ``tool`` if there is one, else the only leaf attached to the last moving link by
        fixed joints, else its own frame.
    lock_joints : mapping of joint name -> float, optional
        Joints to lock and their values (rad or m, within the joint's ``<limit>``), e.g.
        ``{"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}``. A locked joint becomes
        rigid at that value (Pinocchio's ``buildReducedModel``): the links it carries ride on
        its parent body as a rigid load, so their mass stays in M, C and G.
    tip_link : str, optional
        For a tree (e.g. an arm with a two-finger hand): keep the chain of movable joints from
        the base to this link and lock every other movable joint -- side branches and
        everything below the tip -- at 0, or at the end of its range nearest to 0 (a value in
        ``lock_joints`` wins). Their mass is kept as a rigid load, not dropped: a control
        engineer's model of an arm carrying a closed hand includes the hand's fingers.
    repair_inertials : bool
        If True, moving links that are not rigid bodies are replaced by the exactly
        equivalent physical set of :func:`~armcontrol.models.make_inertials_physical`
        (same M, C, G) instead of refused; an error is raised only when none exists. With
        locked joints off a serial chain, the repair is made on the reduced model, whose
        merged bodies :meth:`~Manipulator.perturbed` then scales as one body each.

    Returns
    -------
    Manipulator

    Raises
    ------
    ModelError
        For a description that is not a usable serial arm (see above).
    JointLockError
        For an unknown or fixed joint in ``lock_joints`` (the message lists the movable
        joints), a value outside its range, or an unknown ``tip_link`` (listing the links).
    """
    text, where = _read_source(path_or_string)
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelError(f"{where}: malformed URDF XML: {exc}") from exc
    tree = _Tree(root, where)
    sel = _Selection(tree, lock_joints, tip_link)
    unphysical = _check_inertials(tree, sel, physical=not repair_inertials)
    _notice_ignored(root, tree, sel)
    limits, speeds = _complete_limits(tree, sel)
    g = as_vector("gravity", gravity, 3)

    try:
        full = pin.buildModelFromXML(ET.tostring(root, encoding="unicode"))
    except Exception as exc:  # urdfdom's errors are plain RuntimeError / ValueError
        raise ModelError(f"{where}: Pinocchio could not build the model: {exc}") from exc
    if full.nq != full.nv or sorted(map(str, list(full.names)[1:])) != sorted(
        j.name for j in tree.movable
    ):
        raise ModelError(
            f"{where}: Pinocchio built joints {list(map(str, full.names))[1:]} (nq={full.nq}, "
            f"nv={full.nv}); expected {[j.name for j in tree.movable]} with one coordinate each"
        )
    full.gravity = pin.Motion(g, np.zeros(3))
    full.name = name or tree.robot_name
    locked_ids = sorted(full.getJointId(s) for s in sel.locked)
    q_lock = np.zeros(full.nq)
    for s, value in sel.locked.items():
        q_lock[full.idx_qs[full.getJointId(s)]] = value
    if repair_inertials and (not locked_ids or _is_serial(full)):
        full = make_inertials_physical(full)
    model = pin.buildReducedModel(full, locked_ids, q_lock) if locked_ids else full
    locked_from = (full, locked_ids, q_lock) if locked_ids else None
    if repair_inertials and locked_from is not None and not _is_serial(full):
        model = make_inertials_physical(model)
        locked_from = None
    got = [str(s) for s in list(model.names)[1:]]
    want = [j.name for j in sel.chain]
    if got != want:
        raise ModelError(f"{where}: Pinocchio built the chain {got}; expected {want}")
    model.name = full.name
    if unphysical:
        # Refused here, once the model exists, so that the message can say whether the exact
        # repair would do.
        raise ModelError(
            f"{where}: not a physical rigid body: {'; '.join(unphysical)}{repair_hint(model)}"
        )

    last = sel.chain[-1].child
    fixed_below = tree.attached(last, set())
    if tool_link is None:
        leaves = [s for s in fixed_below if not tree.children[s]]
        if tip_link is not None:
            tool_link = tip_link
        elif "tool" in fixed_below:
            tool_link = "tool"
        elif len(leaves) == 1:
            tool_link = leaves[0]
    tool = pin.SE3.Identity()
    if tool_link is not None and tool_link != last:
        rigid = tree.attached(last, set(sel.locked))
        if tool_link not in rigid:
            raise ModelError(
                f"tool_link {tool_link!r} is not a link rigidly attached to the last moving "
                f"link {last!r} (candidates: {rigid})"
            )
        frame = model.frames[model.getFrameId(tool_link, pin.FrameType.BODY)]
        tool = pin.SE3(frame.placement)

    return Manipulator(
        model,
        model.name,
        joint_limits=limits if joint_limits is None else joint_limits,
        velocity_limits=speeds if velocity_limits is None else velocity_limits,
        poses=poses,
        tool_placement=tool,
        locked_from=locked_from,
    )


def _is_serial(model: pin.Model) -> bool:
    return all(model.parents[i] == i - 1 for i in range(1, model.njoints))


# -- writing -------------------------------------------------------------------------------------
def _fmt(x: float) -> str:
    """Shortest round-trip text of a float (``repr``), with −0 written as 0."""
    return repr(float(x) + 0.0)


def _vec(v: ArrayLike) -> str:
    return " ".join(_fmt(x) for x in np.asarray(v, dtype=float).reshape(-1))


def _origin(placement: pin.SE3) -> str:
    rpy = pin.rpy.matrixToRpy(np.array(placement.rotation))
    return f'<origin xyz="{_vec(placement.translation)}" rpy="{_vec(rpy)}"/>'


def to_urdf(manipulator: Manipulator, *, name: str | None = None) -> str:
    """Write a :class:`Manipulator` as a URDF string, exactly.

    The URDF link moved by joint i is Pinocchio's joint-i frame (for a DH arm that is frame
    i − 1 turned by q_i, not the DH frame i): its joint ``<origin>`` is
    ``model.jointPlacements[i]`` (``rpy`` from the rotation), its ``<inertial>`` is
    ``model.inertias[i]`` -- mass, centre of mass and the full tensor about the centre of
    mass, with ``rpy = 0``, i.e. expressed in the joint frame. Each ``<limit>`` carries the
    model's joint range and typical speed (``effort = 0``: not modelled). The tool frame is a
    link ``tool`` on a fixed joint. Numbers are written with 17 significant digits, so
    :func:`from_urdf` gives back the same dynamics to rounding (~1e-16).

    Parameters
    ----------
    manipulator : Manipulator
        A serial chain of revolute/prismatic joints without rotor inertia (URDF cannot
        express armature).
    name : str, optional
        The ``<robot name>``; default the manipulator's name.

    Returns
    -------
    str
        The URDF text (the model's gravity is recorded in a comment only).
    """
    model = manipulator.pinocchio_model
    robot = name or manipulator.name
    check_serial(model, robot)
    if np.any(np.asarray(model.armature) != 0):
        raise ModelError(
            f"{robot}: the model has rotor inertia (armature {np.asarray(model.armature)}), "
            f"which URDF cannot express; write the link-only model instead"
        )
    identity_body: dict[int, str] = {}
    for frame in model.frames:
        if (
            frame.type == pin.FrameType.BODY
            and frame.name not in ("universe", "tool")
            and frame.parentJoint not in identity_body
            and frame.placement.isIdentity()
        ):
            identity_body[frame.parentJoint] = frame.name
    # Keep the link names of a model read from URDF (its links are identity-placed body
    # frames); otherwise name every moving link after its joint, never a mix of the two.
    base = identity_body.get(0, "base_link")
    moving = range(1, model.njoints)
    if all(i in identity_body for i in moving):
        link_names = [base] + [identity_body[i] for i in moving]
    else:
        link_names = [base] + [f"{model.names[i]}_body" for i in moving]
    # every name as it goes into an XML attribute
    link_names = [xml_attribute(x) for x in link_names]
    joint_names = [xml_attribute(x) for x in model.names]
    g = np.array(model.gravity.linear, dtype=float)
    lines = [
        '<?xml version="1.0"?>',
        "<!-- Generated by armcontrol.models.to_urdf. Link i is Pinocchio's joint-i frame;",
        "     inertials are about the centre of mass, in that frame. URDF has no gravity:",
        f"     this model's gravity is ({_vec(g)}) m/s^2 in the base frame; pass it as",
        "     from_urdf(..., gravity=...). effort=0 in <limit>: not modelled. -->",
        f'<robot name="{xml_attribute(robot)}">',
        f'  <link name="{link_names[0]}"/>',
    ]
    for i in range(1, model.njoints):
        kind, axis = joint_axis(model, i)
        inertia = model.inertias[i]
        tensor = np.array(inertia.inertia, dtype=float)
        lo, hi = manipulator.joint_limits[i - 1]
        speed = manipulator.velocity_limits[i - 1]
        lines += [
            f'  <joint name="{joint_names[i]}" type="{kind}">',
            f'    <parent link="{link_names[i - 1]}"/>',
            f'    <child link="{link_names[i]}"/>',
            f"    {_origin(model.jointPlacements[i])}",
            f'    <axis xyz="{_vec(axis)}"/>',
            f'    <limit lower="{_fmt(lo)}" upper="{_fmt(hi)}" effort="0" '
            f'velocity="{_fmt(speed)}"/>',
            "  </joint>",
            f'  <link name="{link_names[i]}">',
            "    <inertial>",
            f'      <origin xyz="{_vec(inertia.lever)}" rpy="0 0 0"/>',
            f'      <mass value="{_fmt(inertia.mass)}"/>',
            f'      <inertia ixx="{_fmt(tensor[0, 0])}" ixy="{_fmt(tensor[0, 1])}" '
            f'ixz="{_fmt(tensor[0, 2])}" iyy="{_fmt(tensor[1, 1])}" '
            f'iyz="{_fmt(tensor[1, 2])}" izz="{_fmt(tensor[2, 2])}"/>',
            "    </inertial>",
            "  </link>",
        ]
    lines += [
        '  <joint name="tool_joint" type="fixed">',
        f'    <parent link="{link_names[-1]}"/>',
        '    <child link="tool"/>',
        f"    {_origin(manipulator.tool_placement)}",
        "  </joint>",
        '  <link name="tool"/>',
        "</robot>",
        "",
    ]
    return "\n".join(lines)


def shipped_urdf(name: str) -> pathlib.Path:
    """Path of a URDF file shipped with armcontrol (written by :func:`to_urdf`).

    Parameters
    ----------
    name : {"puma560", "puma560_3dof", "two_link"}
        With or without the ``.urdf`` suffix. ``two_link`` needs
        ``from_urdf(..., gravity=(0, -9.81, 0))``.

    Notes
    -----
    The files are ``to_urdf(puma560())``, ``to_urdf(puma560_3dof())`` and
    ``to_urdf(two_link_arm())`` (tests/test_urdf.py checks that they are current); after a
    change to the robots, rewrite them with ``shipped_urdf(stem).write_text(to_urdf(robot))``.
    """
    stem = name[:-5] if name.endswith(".urdf") else name
    if stem not in SHIPPED_URDF:
        raise InvalidParameterError(f"name must be one of {list(SHIPPED_URDF)}, got {name!r}")
    res = resources.files("armcontrol.models").joinpath("data", f"{stem}.urdf")
    path = pathlib.Path(str(res))
    if not path.is_file():
        raise ModelError(f"shipped URDF {stem!r} is missing from the installation ({path})")
    return path
