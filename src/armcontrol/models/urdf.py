"""URDF import and export of fixed-base serial manipulators, through Pinocchio's URDF parser.

:func:`from_urdf` checks the robot description with :mod:`xml.etree` *before* Pinocchio sees
it, so that every problem is reported with the link or joint it concerns (Pinocchio's parser
would either fail with a generic message or, worse, silently accept a description that is not
what its author meant: a movable link without ``<inertial>`` gets zero inertia). It then builds
the same :class:`~armcontrol.models.Manipulator` type as :func:`~armcontrol.models.from_dh`.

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
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from importlib import resources

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .._types import Array
from .._validation import as_vector
from ..errors import InvalidParameterError, ModelError
from .manipulator import Manipulator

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


# -- reading -------------------------------------------------------------------------------------
def _read_source(path_or_string: str | pathlib.Path) -> tuple[str, str]:
    """Return (text, where) for a file path or an XML string; ``where`` names the source."""
    if isinstance(path_or_string, bytes):
        path_or_string = path_or_string.decode()
    if isinstance(path_or_string, str) and path_or_string.lstrip().startswith("<"):
        return path_or_string, "URDF string"
    if not isinstance(path_or_string, (str, pathlib.Path)):
        raise InvalidParameterError(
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


def _check_inertial(link: ET.Element, name: str, joint: str) -> None:
    inertial = link.find("inertial")
    if inertial is None:
        raise ModelError(
            f"link {name!r} (moved by joint {joint!r}) has no <inertial>: Pinocchio would "
            f"silently give it zero mass and inertia; add <inertial> with <mass> and <inertia> "
            f"(zero values are allowed if that is what is meant)"
        )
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
    for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
        _number(inertia, key, f"{what} <inertia>")
    origin = inertial.find("origin")
    if origin is not None:
        _floats(origin, "xyz", 3, (0, 0, 0), f"{what} <origin>")
        _floats(origin, "rpy", 3, (0, 0, 0), f"{what} <origin>")


def _find_loop(start: str, parent_joint: dict[str, _Joint]) -> list[str]:
    """Follow parent links from ``start`` (which is not reachable from the root) to a loop."""
    seen: list[str] = []
    link = start
    while link not in seen:
        seen.append(link)
        link = parent_joint[link].parent
    return seen[seen.index(link) :]


class _Structure:
    """A checked URDF: the serial chain of movable joints and the links around it."""

    def __init__(self, root: ET.Element, where: str) -> None:
        if root.tag != "robot":
            raise ModelError(f"{where}: the root element must be <robot>, got <{root.tag}>")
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
        joints: list[_Joint] = []
        names: set[str] = set()
        for k, elem in enumerate(root.findall("joint")):
            joint = _Joint(elem, k)
            if joint.name in names:
                raise ModelError(f"{where}: joint {joint.name!r} is defined twice")
            names.add(joint.name)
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
            joints.append(joint)

        parent_joint: dict[str, _Joint] = {}
        for joint in joints:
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
        for joint in joints:
            children[joint.parent].append(joint)
        reached = {self.base}
        stack = [self.base]
        while stack:
            for joint in children[stack.pop()]:
                reached.add(joint.child)
                stack.append(joint.child)
        missing = [name for name in links if name not in reached]
        if missing:
            loop = _find_loop(missing[0], parent_joint)
            raise ModelError(
                f"{where}: the links {', '.join(map(repr, loop))} form a closed kinematic chain "
                f"(loop) not connected to the base link {self.base!r}; closed chains are not "
                f"supported"
            )

        movable_below: dict[str, bool] = {}

        def has_movable(link: str) -> bool:
            if link not in movable_below:
                movable_below[link] = any(j.movable or has_movable(j.child) for j in children[link])
            return movable_below[link]

        # Depth-first (iterative) so that deep chains do not hit the recursion limit.
        for link in sorted(reached, key=lambda s: -_depth(s, parent_joint)):
            has_movable(link)
        for link in links:
            branches = [j for j in children[link] if j.movable or movable_below[j.child]]
            if len(branches) > 1:
                raise ModelError(
                    f"link {link!r} branches into {len(branches)} chains with movable joints "
                    f"(via joints {', '.join(repr(j.name) for j in branches)}): only serial "
                    f"chains are supported (fixed side branches are fine)"
                )
        chain: list[_Joint] = []
        link = self.base
        while movable_below[link]:
            (joint,) = [j for j in children[link] if j.movable or movable_below[j.child]]
            if joint.movable:
                chain.append(joint)
            link = joint.child
        if not chain:
            raise ModelError(f"{where}: the robot has no movable (revolute/prismatic) joint")
        self.chain = chain
        self.links = links
        self.children = children
        self.last_link = chain[-1].child
        for joint in chain:
            _check_inertial(links[joint.child], joint.child, joint.name)
        for joint in joints:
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

    def rigid_descendants(self, link: str) -> list[str]:
        """Links rigidly attached (through fixed joints) below ``link``, depth first."""
        out: list[str] = []
        stack = [link]
        while stack:
            for joint in self.children[stack.pop()]:
                if joint.type == "fixed":
                    out.append(joint.child)
                    stack.append(joint.child)
        return out


def _depth(link: str, parent_joint: dict[str, _Joint]) -> int:
    d = 0
    while link in parent_joint:
        link = parent_joint[link].parent
        d += 1
    return d


def _limits(struct: _Structure) -> tuple[Array, Array]:
    """Joint ranges and speeds from ``<limit>`` (±π and π rad/s where absent); fix the tree.

    Pinocchio's parser (urdfdom) refuses a revolute or prismatic joint without ``<limit>`` or
    without its effort/velocity attributes, and turns a continuous joint into a 2-coordinate
    (cos, sin) joint; none of that matters to the dynamics, so the tree handed to it is
    completed here: continuous joints become revolute without position limits.
    """
    n = len(struct.chain)
    lim = np.column_stack([np.full(n, -np.pi), np.full(n, np.pi)])
    vel = np.full(n, np.pi)
    for i, joint in enumerate(struct.chain):
        what = f"joint {joint.name!r} <limit>"
        limit = joint.elem.find("limit")
        if limit is not None:
            v = _number(limit, "velocity", what, 0.0)
            if v > 0:
                vel[i] = v
            if joint.type != "continuous":
                lo = _number(limit, "lower", what, 0.0)
                hi = _number(limit, "upper", what, 0.0)
                if lo < hi:
                    lim[i] = (lo, hi)
                elif not (lo == 0.0 and hi == 0.0):
                    raise ModelError(f"{what}: lower ({lo}) must be < upper ({hi})")
        else:
            limit = ET.SubElement(joint.elem, "limit")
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
) -> Manipulator:
    """Build a :class:`Manipulator` from a URDF file or string (through Pinocchio).

    The description is checked first; each problem raises :class:`ModelError` naming the
    link or joint: malformed XML (with the parser's message), a joint type other than
    revolute, continuous, prismatic or fixed (e.g. a floating or planar base), a link that is
    the child of two joints or a loop (closed chain), a link from which more than one branch
    with movable joints leaves (not a serial chain; fixed side branches are fine), a link
    moved by a joint without ``<inertial>``, a missing file. Fixed joints are merged by
    Pinocchio: the inertials of rigidly attached links are added to their parent body.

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
        Named configurations.
    tool_link : str, optional
        A link rigidly attached to the last moving link whose frame becomes the
        :attr:`~Manipulator.tool_placement`. Default: the link named ``tool`` if there is one,
        else the only leaf rigidly attached to the last moving link, else its own frame.

    Returns
    -------
    Manipulator
    """
    text, where = _read_source(path_or_string)
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelError(f"{where}: malformed URDF XML: {exc}") from exc
    struct = _Structure(root, where)
    limits, speeds = _limits(struct)
    g = as_vector("gravity", gravity, 3)

    try:
        model = pin.buildModelFromXML(ET.tostring(root, encoding="unicode"))
    except Exception as exc:  # urdfdom's errors are plain RuntimeError / ValueError
        raise ModelError(f"{where}: Pinocchio could not build the model: {exc}") from exc
    got = [str(s) for s in list(model.names)[1:]]
    want = [j.name for j in struct.chain]
    if got != want or model.nq != model.nv:
        raise ModelError(
            f"{where}: Pinocchio built joints {got} (nq={model.nq}, nv={model.nv}); expected "
            f"the serial chain {want} with one coordinate each"
        )
    model.gravity = pin.Motion(g, np.zeros(3))
    model.name = name or struct.robot_name

    rigid = struct.rigid_descendants(struct.last_link)
    if tool_link is None:
        leaves = [s for s in rigid if not struct.children[s]]
        if "tool" in rigid:
            tool_link = "tool"
        elif len(leaves) == 1:
            tool_link = leaves[0]
    tool = pin.SE3.Identity()
    if tool_link is not None and tool_link != struct.last_link:
        if tool_link not in rigid:
            raise ModelError(
                f"tool_link {tool_link!r} is not a link rigidly attached to the last moving "
                f"link {struct.last_link!r} (candidates: {rigid})"
            )
        frame = model.frames[model.getFrameId(tool_link)]
        tool = pin.SE3(frame.placement)

    return Manipulator(
        model,
        model.name,
        joint_limits=limits if joint_limits is None else joint_limits,
        velocity_limits=speeds if velocity_limits is None else velocity_limits,
        poses=poses,
        tool_placement=tool,
    )


# -- writing -------------------------------------------------------------------------------------
def joint_axis(model: pin.Model, joint_id: int) -> tuple[str, Array]:
    """Kind (``"revolute"`` or ``"prismatic"``) and unit axis of joint ``joint_id`` of
    ``model`` (a Pinocchio model), in the joint's frame.

    Raises
    ------
    ModelError
        If the joint is not a one-coordinate revolute or prismatic joint.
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
    if np.linalg.norm(lin) < 1e-15 and np.linalg.norm(ang) > 0:
        return "revolute", ang / np.linalg.norm(ang)
    if np.linalg.norm(ang) < 1e-15 and np.linalg.norm(lin) > 0:
        return "prismatic", lin / np.linalg.norm(lin)
    raise ModelError(f"joint {name!r} ({jmodel.shortname()}) is neither revolute nor prismatic")


def check_serial(model: pin.Model, what: str) -> None:
    """Raise :class:`ModelError` unless joint i's parent is joint i − 1 for every joint."""
    for i in range(1, model.njoints):
        if model.parents[i] != i - 1:
            raise ModelError(
                f"{what}: joint {model.names[i]!r} hangs off joint "
                f"{model.names[model.parents[i]]!r}, not the previous joint: not a serial chain"
            )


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
    g = np.array(model.gravity.linear, dtype=float)
    lines = [
        '<?xml version="1.0"?>',
        "<!-- Generated by armcontrol.models.to_urdf. Link i is Pinocchio's joint-i frame;",
        "     inertials are about the centre of mass, in that frame. URDF has no gravity:",
        f"     this model's gravity is ({_vec(g)}) m/s^2 in the base frame; pass it as",
        "     from_urdf(..., gravity=...). effort=0 in <limit>: not modelled. -->",
        f'<robot name="{robot}">',
        f'  <link name="{base}"/>',
    ]
    for i in range(1, model.njoints):
        kind, axis = joint_axis(model, i)
        inertia = model.inertias[i]
        tensor = np.array(inertia.inertia, dtype=float)
        lo, hi = manipulator.joint_limits[i - 1]
        speed = manipulator.velocity_limits[i - 1]
        lines += [
            f'  <joint name="{model.names[i]}" type="{kind}">',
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
