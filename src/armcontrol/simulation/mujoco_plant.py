"""A MuJoCo plant: the same manipulator integrated by a physics engine (optional dependency).

:class:`MujocoPlant` satisfies :class:`~armcontrol.simulation.plant.PlantLike`, so
:func:`~armcontrol.simulation.simulate` runs it like the built-in RK4 :class:`Plant`: one
``mujoco.mj_step`` per integration step with the joint torque held (``qfrc_applied``).

The MJCF is generated from the project's model by :func:`to_mjcf` so that the dynamics are
identical: bodies nested along the chain at Pinocchio's ``jointPlacements``, joint axes from
Pinocchio's joint models, each body's ``<inertial>`` from ``model.inertias`` (mass, centre of
mass, ``fullinertia`` about it). MuJoCo refuses inertials that no rigid body has (mass 0, a
principal moment ≤ 0, or principal moments breaking the triangle inequality A + B ≥ C); the
PUMA 560 data set has two such links. :func:`check_physical_inertials` names each failing link
and condition; :func:`make_inertials_physical` is an exact repair (M, C, G unchanged) that
:func:`to_mjcf` applies only when asked (``repair_inertials=True``). MuJoCo's
``balanceinertia`` (which changes the dynamics), ``boundmass`` / ``boundinertia`` and
``mj_setConst`` are never used. See docs/mujoco.md.

``mujoco`` is imported only when a :class:`MujocoPlant` is built; everything else here (and in
the rest of the package) works without it.
"""

from __future__ import annotations

import copy
import pathlib
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from .._validation import as_positive, one_of
from ..errors import DependencyNotInstalled, InvalidParameterError, ModelError
from ..models import JointFriction, Manipulator
from ..models.urdf import check_serial, joint_axis

Array = NDArray[np.float64]

__all__ = [
    "MUJOCO_INTEGRATORS",
    "MujocoIntegrator",
    "MujocoPlant",
    "check_physical_inertials",
    "make_inertials_physical",
    "to_mjcf",
]

#: MuJoCo's mjMINVAL: moving bodies need mass and principal moments above it.
MJ_MINVAL = 1e-15
#: Relative tolerance of the triangle-inequality check (MuJoCo checks A + B >= C exactly, on
#: principal moments from its own eigendecomposition, so a body on the boundary may fail).
_TRIANGLE_RTOL = 1e-12
#: Integrator names accepted by :class:`MujocoPlant` (MuJoCo's own MJCF spellings).
MUJOCO_INTEGRATORS = ("RK4", "Euler", "implicitfast", "implicit")
_INSTALL_HINT = (
    "MujocoPlant needs the optional dependency 'mujoco'; install it with "
    "pip install armcontrol[mujoco]"
)


def _import_mujoco() -> Any:
    try:
        import mujoco
    except ImportError as exc:
        raise DependencyNotInstalled(_INSTALL_HINT) from exc
    return mujoco


# -- inertial checks and the exact repair ----------------------------------------------------
def _where(model: pin.Model, i: int) -> str:
    return f"link {i} (moved by joint {model.names[i]!r})"


def _sigma(tensor: Array) -> Array:
    """Second-moment matrix Σ = ½ tr(I) 1 − I of a rotational inertia I (about the COM).

    A rigid body has Σ = ∫ r rᵀ dm ⪰ 0; Σ's eigenvalues are (B + C − A)/2 for the principal
    moments A, B, C, so Σ ⪰ 0 is exactly the triangle inequality (and implies I ⪰ 0).
    """
    return 0.5 * np.trace(tensor) * np.eye(3) - tensor


def _from_sigma(sigma: Array) -> Array:
    """Inverse of :func:`_sigma`: I = tr(Σ) 1 − Σ."""
    out = np.trace(sigma) * np.eye(3) - sigma
    return 0.5 * (out + out.T)


def _problems(mass: float, tensor: Array, where: str) -> list[str]:
    out = []
    if not mass > MJ_MINVAL:
        out.append(
            f"{where}: mass {mass:g} kg is not > 0 (MuJoCo needs a positive mass on every "
            f"moving body)"
        )
    lam, vec = np.linalg.eigh(0.5 * (tensor + tensor.T))
    moments = ", ".join(f"{x:.6g}" for x in lam)
    if not lam[0] > MJ_MINVAL:
        out.append(
            f"{where}: principal moments of inertia ({moments}) kg·m² about the centre of mass "
            f"are not all > 0"
        )
    deficit = lam[2] - lam[0] - lam[1]
    if lam[2] > 0 and deficit > -_TRIANGLE_RTOL * lam[2]:
        axis = ", ".join(f"{x:.3g}" for x in vec[:, 2] + 0.0)
        how = (
            f"break the triangle inequality {lam[0]:.6g} + {lam[1]:.6g} >= {lam[2]:.6g} "
            f"(short by {deficit:.3g} kg·m²)"
            if deficit > 0
            else "are on the boundary of the triangle inequality A + B >= C (a flat body), "
            "where MuJoCo's check fails by rounding"
        )
        out.append(
            f"{where}: principal moments ({moments}) kg·m² {how}; the largest is about axis "
            f"({axis}) of the joint frame"
        )
    return out


def check_physical_inertials(model: Manipulator) -> list[str]:
    """Why MuJoCo would refuse the inertials of ``model``, one message per link and condition.

    Checks what MuJoCo's compiler checks for every moving body: mass > 0, principal moments
    about the centre of mass > 0, and the triangle inequality A + B ≥ C between them (bodies
    exactly on its boundary are flagged too, as MuJoCo's exact check then fails by rounding).

    Parameters
    ----------
    model : Manipulator

    Returns
    -------
    list of str
        Empty if every link is physical. Each message names the link and its joint.
    """
    pm = model.pinocchio_model
    out: list[str] = []
    for i in range(1, pm.njoints):
        inertia = pm.inertias[i]
        out += _problems(float(inertia.mass), np.array(inertia.inertia), _where(pm, i))
    return out


def _basis(axis: Array) -> Array:
    """A (3, 2) orthonormal basis of the plane perpendicular to the unit vector ``axis``."""
    helper = np.eye(3)[int(np.argmin(np.abs(axis)))]
    u = np.cross(axis, helper)
    u /= np.linalg.norm(u)
    return np.column_stack([u, np.cross(axis, u)])


def _min_transfer(sigma: Array, axis: Array, delta: float) -> float | None:
    """Least c with Σ + c a aᵀ ⪰ δ 1, or None if no c works (Σ's ⊥ block is below δ)."""
    m = sigma - delta * np.eye(3)
    b = _basis(axis)
    m_perp = b.T @ m @ b
    lam = np.linalg.eigvalsh(m_perp)
    if lam[0] <= 1e-12 * max(np.trace(sigma), MJ_MINVAL):
        return None
    cross = b.T @ m @ axis
    return float(cross @ np.linalg.solve(m_perp, cross) - axis @ m @ axis)


def _fix_single_axis(sigma: Array, w: Array, delta: float) -> Array | None:
    """An invisible change of Σ for a body that only ever turns about its axis ``w``.

    Its kinetic energy depends on I only through wᵀ I w = tr of Σ's block ⊥ w; everything
    else of Σ may be chosen freely. Returns Σ' ⪰ δ 1 with that trace kept, or None.
    """
    b = _basis(w)
    s_perp = b.T @ sigma @ b
    s_cross = b.T @ sigma @ w
    s_axis = float(w @ sigma @ w)
    t = float(np.trace(s_perp))
    if t < 2.0 * delta * (1.0 + 1e-9) or delta <= 0:
        return None
    lam, vec = np.linalg.eigh(s_perp)
    if lam[0] > delta * (1.0 + 1e-9):
        # Only the moment along w is short: add c w wᵀ (the least that makes Σ ⪰ δ).
        need = delta + s_cross @ np.linalg.solve(s_perp - delta * np.eye(2), s_cross)
        s_axis = max(s_axis, float(need))
    else:
        # Redistribute the ⊥ block (same trace), drop the cross terms, lift the axial part.
        s_perp = vec @ np.diag([delta, t - delta]) @ vec.T
        s_cross = np.zeros(2)
        s_axis = max(s_axis, delta)
    out = (
        b @ s_perp @ b.T
        + np.outer(b @ s_cross, w)
        + np.outer(w, b @ s_cross)
        + s_axis * np.outer(w, w)
    )
    return 0.5 * (out + out.T)


def _sigma_ok(mass: float, sigma: Array) -> bool:
    return not _problems(mass, _from_sigma(sigma), "")


def make_inertials_physical(
    model: Manipulator, *, margin: float = 1e-3, root_mass: float = 1.0
) -> Manipulator:
    """An exactly equivalent model (same M, C, G) whose every link is a physical rigid body.

    Links that already pass :func:`check_physical_inertials` are kept as they are (except for
    what a child link takes from them). The repair uses only changes that leave the
    Lagrangian, hence M(q), C(q, q̇) and G(q), unchanged:

    * **Transfer across a joint.** A massless inertia c (1 − a aᵀ), symmetric about the axis a
      of revolute joint k, has the same kinetic energy on either body the joint connects
      (ω_k = ω_{k−1} + q̇_k a and (1 − a aᵀ) a = 0; it is invariant under the relative turn
      about a), and no weight. Moving it from body k − 1 to body k adds c a aᵀ to body k's
      second-moment matrix Σ = ½ tr(I) 1 − I and removes it from body k − 1's. Σ ⪰ 0 is the
      triangle inequality, so this is how link 3 of the PUMA 560 is repaired (from link 2,
      across the joint-3 axis). Links are processed from the tip to the base, each taking the
      least c that makes it physical, so a solution is found whenever one of this kind exists.
    * **Links that only turn about one axis** w (the first link, and following links while the
      joint axes stay parallel to it, as in a planar arm): only the moment wᵀ I w matters, so
      the rest of the tensor is set freely (PUMA link 1: (0, 0.35, 0) becomes a disc with the
      same 0.35 about its axis).
    * **A point mass on the joint-1 axis** of the first link never moves and its weight has no
      moment about that axis: a massless first link (PUMA link 1) gets ``root_mass`` there.

    Parameters
    ----------
    model : Manipulator
        A serial chain of revolute/prismatic joints.
    margin : float, > 0
        Repaired links get a smallest Σ eigenvalue (half the triangle-inequality slack
        A + B − C) of ``margin`` × ½ tr(I), so that MuJoCo's exact checks pass robustly.
    root_mass : float, kg, > 0
        Mass put on the joint-1 axis of a massless first link.

    Returns
    -------
    Manipulator
        A copy with repaired ``model.inertias`` (name, limits, poses, tool kept).

    Raises
    ------
    ModelError
        Naming the link, if no exact repair of these kinds exists (e.g. a massless link other
        than the first, or a point-mass link whose joint axes are not all parallel).
    """
    as_positive("margin", margin)
    as_positive("root_mass", root_mass)
    pm = model.pinocchio_model
    check_serial(pm, model.name)
    n = pm.nv
    kinds, axes = zip(*(joint_axis(pm, i) for i in range(1, n + 1)), strict=True)
    rot = [np.eye(3)] + [np.array(pm.jointPlacements[i].rotation) for i in range(1, n + 1)]
    inertias = [pin.Inertia(pm.inertias[i]) for i in range(n + 1)]

    # Bodies whose angular velocity always lies along one body-fixed axis (or is zero).
    turn: list[Array | str | None] = [None] * (n + 1)  # axis, "still" or None (general)
    prev: Array | str | None = "still"
    for k in range(1, n + 1):
        a = np.asarray(axes[k - 1])
        if prev is None:
            cur: Array | str | None = None
        elif isinstance(prev, str):
            cur = a if kinds[k - 1] == "revolute" else "still"
        else:
            w = rot[k].T @ prev
            if kinds[k - 1] == "prismatic":
                cur = w
            else:
                cur = a if np.linalg.norm(np.cross(w, a)) < 1e-12 else None
        turn[k] = cur
        prev = cur

    # A point mass on the joint-1 axis for a massless first link.
    if not inertias[1].mass > MJ_MINVAL:
        if kinds[0] != "revolute":
            raise ModelError(
                f"{_where(pm, 1)}: mass {inertias[1].mass:g} kg; MuJoCo needs a positive mass "
                f"and a link on a prismatic joint cannot take one without changing the dynamics"
            )
        a = np.asarray(axes[0])
        point = float(np.asarray(inertias[1].lever) @ a) * a
        inertias[1] = inertias[1] + pin.Inertia(root_mass, point, np.zeros((3, 3)))
    for k in range(2, n + 1):
        if not inertias[k].mass > MJ_MINVAL:
            raise ModelError(
                f"{_where(pm, k)}: mass {inertias[k].mass:g} kg; MuJoCo needs a positive mass, "
                f"and only the first link (whose points on the joint-1 axis never move) can take "
                f"one without changing the dynamics: no exact repair"
            )

    sigmas = [_sigma(np.array(inertias[k].inertia)) for k in range(n + 1)]
    error = ""
    for allow_negative in (False, True):
        new: list[Array | None] = [None] * (n + 1)  # None: keep the link's inertia as it is
        c_next = 0.0
        error = ""
        for k in range(n, 0, -1):
            a = np.asarray(axes[k - 1])
            sig = sigmas[k].copy()
            if c_next != 0.0:
                a_child = rot[k + 1] @ np.asarray(axes[k])
                sig -= c_next * np.outer(a_child, a_child)
            delta = margin * float(np.trace(sigmas[k]))
            mass = float(inertias[k].mass)
            c = 0.0
            kind = turn[k]
            if _sigma_ok(mass, sig) and not (allow_negative and kind is None and k > 1):
                fixed: Array | None = sig
            elif isinstance(kind, str):  # never turns: any inertia is invisible
                lam, vec = np.linalg.eigh(sig)
                fixed = vec @ np.diag(np.maximum(lam, delta)) @ vec.T if delta > 0 else None
            elif kind is not None:
                fixed = _fix_single_axis(sig, kind, delta)
            elif kinds[k - 1] == "revolute":
                c_min = _min_transfer(sig, a, delta)
                if c_min is None:
                    fixed = None
                else:
                    c = c_min if allow_negative else max(c_min, 0.0)
                    fixed = sig + c * np.outer(a, a)
            else:
                fixed = None
            if fixed is None or not _sigma_ok(mass, fixed):
                where = _where(pm, k)
                if c_next != 0.0:
                    where += f" (after moving {c_next:.3g} kg·m² across joint {k + 1})"
                why = _problems(mass, _from_sigma(sig), where) or [
                    f"{where}: cannot be given the margin {margin:g}"
                ]
                error = (
                    "; ".join(why) + f". No exact repair of link {k}: moving axis-symmetric "
                    "inertia across its joint (or, on a link that only turns about one axis, "
                    "reshaping the inertia about that axis) cannot make it physical"
                )
                break
            new[k] = None if (fixed is sig and c_next == 0.0) else fixed
            c_next = c
        if not error:
            break
    if error:
        raise ModelError(error)

    out = pm.copy()
    for k in range(1, n + 1):
        sig_k = new[k]
        tensor = np.array(inertias[k].inertia) if sig_k is None else _from_sigma(sig_k)
        out.inertias[k] = pin.Inertia(float(inertias[k].mass), np.array(inertias[k].lever), tensor)
    return Manipulator(out, model.name, **model._extras())


# -- MJCF --------------------------------------------------------------------------------------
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
    friction with T_c⁺ ≠ |T_c⁻| is refused unless ``symmetric_coulomb=True``: then f is the
    mean magnitude (T_c⁺ + |T_c⁻|)/2 and the asymmetric part (T_c⁺ + T_c⁻)/2 is dropped.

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
        raise InvalidParameterError(f"model must be a Manipulator, got {type(model).__name__}")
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
        f'<mujoco model="{model.name}">',
        "  <!-- Generated by armcontrol.simulation.mujoco_plant.to_mjcf: body k is Pinocchio's",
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
        inertia = pm.inertias[k]
        t = np.array(inertia.inertia, dtype=float)
        full = (t[0, 0], t[1, 1], t[2, 2], t[0, 1], t[0, 2], t[1, 2])
        jtype = "hinge" if kind == "revolute" else "slide"
        lines += [
            f'{indent}<body name="{pm.names[k]}_body" {_pose(pm.jointPlacements[k])}>',
            f'{indent}  <joint name="{pm.names[k]}" type="{jtype}" pos="0 0 0" '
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


# -- the plant ---------------------------------------------------------------------------------
class MujocoIntegrator:
    """One MuJoCo model/data pair; :meth:`step` is one ``mj_step`` with the torque held.

    Parameters
    ----------
    mj_model : mujoco.MjModel
        Owned by this integrator (its ``opt.timestep`` is set to each step's h).
    """

    def __init__(self, mj_model: Any) -> None:
        mujoco = _import_mujoco()
        self._mj_step = mujoco.mj_step
        self.mj_model = mj_model
        self.mj_data = mujoco.MjData(mj_model)

    def step(self, q: Array, dq: Array, u: Array, h: float) -> None:
        """Advance (q, q̇) in place by ``h`` with joint torque ``u`` applied as ``qfrc_applied``."""
        m, d = self.mj_model, self.mj_data
        if m.opt.timestep != h:
            m.opt.timestep = h
        d.qpos[:] = q
        d.qvel[:] = dq
        d.qfrc_applied[:] = u
        self._mj_step(m, d)
        q[:] = d.qpos
        dq[:] = d.qvel


class MujocoPlant:
    """The manipulator simulated by MuJoCo; a :class:`~armcontrol.simulation.PlantLike`.

    Parameters
    ----------
    model : Manipulator
        True rigid-body dynamics; the MJCF is generated from it by :func:`to_mjcf` (unless
        ``mjcf`` is given, when it only fixes the joint count).
    friction : JointFriction, optional
        Viscous part as joint ``damping``, Coulomb part as ``frictionloss`` (symmetric; see
        ``symmetric_coulomb``). With a user ``mjcf`` it overrides the file's values.
    integrator : {"RK4", "Euler", "implicitfast", "implicit"}
        MuJoCo's integrator; "RK4" is the classical 4th-order method (as :class:`Plant`),
        "Euler" MuJoCo's default semi-implicit Euler (1st order), "implicitfast" / "implicit"
        MuJoCo's implicit-in-velocity schemes (1st order).
    mjcf : str or pathlib.Path, optional
        A user's MJCF (XML text starting with ``<``, or a file path) to use as the plant.
        Its joints must be ``n_joints`` hinge/slide joints, in the order of q.
    repair_inertials : bool
        Passed to :func:`to_mjcf`: repair unphysical inertials exactly instead of raising.
    symmetric_coulomb : bool
        Accept asymmetric Coulomb friction by its mean magnitude (see
        :func:`friction_to_mujoco`).

    Raises
    ------
    DependencyNotInstalled
        If ``mujoco`` is not installed (``pip install armcontrol[mujoco]``).
    """

    def __init__(
        self,
        model: Manipulator,
        friction: JointFriction | None = None,
        *,
        integrator: str = "RK4",
        mjcf: str | pathlib.Path | None = None,
        repair_inertials: bool = False,
        symmetric_coulomb: bool = False,
    ) -> None:
        mujoco = _import_mujoco()
        if not isinstance(model, Manipulator):
            raise InvalidParameterError(f"model must be a Manipulator, got {type(model).__name__}")
        n = model.n_joints
        if friction is not None and friction.n_joints != n:
            raise InvalidParameterError(f"friction has {friction.n_joints} joints, model has {n}")
        self._integrator = one_of("integrator", integrator, MUJOCO_INTEGRATORS)
        self._model = model
        self._friction = friction
        if mjcf is None:
            self._mjcf: str | None = to_mjcf(
                model,
                friction,
                repair_inertials=repair_inertials,
                symmetric_coulomb=symmetric_coulomb,
                integrator=integrator,
            )
            try:
                mj = mujoco.MjModel.from_xml_string(self._mjcf)
            except ValueError as exc:
                raise ModelError(f"{model.name}: MuJoCo refused the generated MJCF: {exc}") from exc
        else:
            mj = self._load_user(mujoco, mjcf, n)
            mj.opt.integrator = getattr(mujoco.mjtIntegrator, _ENUM[integrator])
            if friction is not None:
                damping, loss = friction_to_mujoco(friction, symmetric_coulomb=symmetric_coulomb)
                mj.dof_damping[:] = damping
                mj.dof_frictionloss[:] = loss
        self._mj_model = mj

    def _load_user(self, mujoco: Any, mjcf: str | pathlib.Path, n: int) -> Any:
        try:
            if isinstance(mjcf, str) and mjcf.lstrip().startswith("<"):
                self._mjcf = mjcf
                mj = mujoco.MjModel.from_xml_string(mjcf)
                where = "mjcf string"
            else:
                path = pathlib.Path(mjcf)
                if not path.is_file():
                    raise ModelError(f"MJCF file not found: {str(path)!r}")
                self._mjcf = path.read_text(encoding="utf-8")
                mj = mujoco.MjModel.from_xml_path(str(path))
                where = f"MJCF file {str(path)!r}"
        except ValueError as exc:
            raise ModelError(f"MuJoCo could not load the MJCF: {exc}") from exc
        allowed = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
        bad = [
            mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_JOINT, j) or f"#{j}"
            for j in range(mj.njnt)
            if int(mj.jnt_type[j]) not in allowed
        ]
        if bad:
            raise ModelError(
                f"{where}: joints {bad} are not hinge or slide joints; the plant state is "
                f"(q, q̇) with one coordinate per joint"
            )
        if mj.njnt != n or mj.nq != n or mj.nv != n:
            raise ModelError(
                f"{where} has {mj.njnt} joints (nq={mj.nq}, nv={mj.nv}); the model has {n}"
            )
        return mj

    @property
    def model(self) -> Manipulator:
        """The manipulator this plant was built for."""
        return self._model

    @property
    def friction(self) -> JointFriction | None:
        return self._friction

    @property
    def integrator(self) -> str:
        return self._integrator

    @property
    def mjcf(self) -> str | None:
        """The MJCF text of the plant (generated, or the user's)."""
        return self._mjcf

    @property
    def mujoco_model(self) -> Any:
        """The compiled ``mujoco.MjModel`` (a template: each integrator steps its own copy)."""
        return self._mj_model

    @property
    def n_joints(self) -> int:
        return self._model.n_joints

    def make_integrator(self) -> MujocoIntegrator:
        """A fresh integrator with its own copy of the MuJoCo model and data."""
        return MujocoIntegrator(copy.copy(self._mj_model))

    def __repr__(self) -> str:
        return (
            f"MujocoPlant({self._model.name!r}, n_joints={self.n_joints}, "
            f"integrator={self._integrator!r})"
        )


_ENUM = {
    "RK4": "mjINT_RK4",
    "Euler": "mjINT_EULER",
    "implicitfast": "mjINT_IMPLICITFAST",
    "implicit": "mjINT_IMPLICIT",
}
