"""Physical inertials: which links no rigid body can have, and the exact repair.

A rigid body has a mass above zero and a rotational inertia about its centre of mass whose
principal moments are non-negative and satisfy the triangle inequality (A + B ≥ C). Published
data sets do not always: two links of the PUMA 560 set break it. Such a model may still have a
valid joint-space M(q), C, G (only some combinations of the inertials reach the joint space),
but it is not a description of a body, and nothing guarantees that it stays valid under a
perturbation or a payload; a physics engine such as MuJoCo refuses the file.

Two checks, one per use:

* :func:`rigid_body_problems` -- what every :class:`~armcontrol.models.Manipulator` must pass
  when it is built (mass > 0 on every moving body, no negative principal moment, the triangle
  inequality up to the rounding of the written numbers). Slender rods, flat discs and point
  masses, on the boundary, pass.
* :func:`check_physical_inertials` (``strict=True``) -- what MuJoCo's compiler asks, strictly:
  also principal moments > 0 and the boundary of the triangle inequality excluded.

:func:`make_inertials_physical` moves inertia between a link and its parent along the joint
axis, the one direction that leaves M, C and G unchanged (exact, not a "balance"), so that
every link becomes physical. See docs/mujoco.md for the derivation.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, overload

import numpy as np
import pinocchio as pin

from .._types import Array
from .._validation import as_positive
from ..errors import ModelError
from .joints import check_serial, joint_axis

if TYPE_CHECKING:
    from .manipulator import Manipulator

__all__ = [
    "LOAD_RTOL",
    "MJ_MINVAL",
    "body_link_name",
    "check_physical_inertials",
    "make_inertials_physical",
    "refuse_unphysical",
    "repair_hint",
    "rigid_body_problems",
]

#: Smallest mass and principal moment of a moving body (MuJoCo's mjMINVAL).
MJ_MINVAL = 1e-15
#: Relative tolerance of the triangle-inequality check (MuJoCo checks A + B >= C exactly, on
#: principal moments from its own eigendecomposition, so a body on the boundary may fail).
_TRIANGLE_RTOL = 1e-12
#: Relative tolerance (of A + B + C) of the load-time check: a tensor on the boundary (a rod,
#: a disc) written with six significant digits may break A + B >= C or A >= 0 by ~1e-6.
LOAD_RTOL = 1e-6


def body_link_name(model: pin.Model, i: int) -> str | None:
    """Name of the link (body frame) that joint ``i`` of ``model`` moves, if it has one.

    The first body frame attached to the joint: the joint's own child link in a model read
    from URDF or a DH table (links merged into the body later come after it).
    """
    for frame in model.frames:
        if frame.type == pin.FrameType.BODY and frame.parentJoint == i:
            return str(frame.name)
    return None


def _where(model: pin.Model, i: int) -> str:
    link = body_link_name(model, i)
    what = f"link {link!r}" if link is not None else f"link {i}"
    return f"{what} (moved by joint {model.names[i]!r})"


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


def rigid_body_problems(mass: float, tensor: Array, where: str) -> list[str]:
    """Why ``mass`` and ``tensor`` are not those of a rigid body; empty if they are.

    A rigid body has mass > 0 (above :data:`MJ_MINVAL`) and a rotational inertia about its
    centre of mass whose principal moments A ≤ B ≤ C satisfy A ≥ 0 and A + B ≥ C (its
    second-moment matrix ∫ r rᵀ dm is positive semi-definite), both up to :data:`LOAD_RTOL`
    × (A + B + C). Rods, discs and point masses (on the boundary) pass.

    Parameters
    ----------
    mass : float, kg
    tensor : (3, 3) array, kg·m²
        Rotational inertia about the centre of mass (symmetrised before the check).
    where : str
        What the messages start with (the link and its joint).

    Returns
    -------
    list of str
        One message per broken condition.
    """
    out = []
    if not (math.isfinite(mass) and mass > MJ_MINVAL):
        extra = (
            "; a body without mass has no inertia either" if np.any(np.asarray(tensor) != 0) else ""
        )
        out.append(
            f"{where}: mass {mass:g} kg is not > 0 (every moving link must have a mass: a "
            f"massless link makes M(q) singular or is not a body{extra})"
        )
    tensor = np.asarray(tensor, dtype=float)
    if tensor.shape != (3, 3) or not np.all(np.isfinite(tensor)):
        return [*out, f"{where}: inertia tensor must be a finite (3, 3) array"]
    lam = np.linalg.eigvalsh(0.5 * (tensor + tensor.T))
    tol = LOAD_RTOL * float(np.abs(lam).sum())
    moments = ", ".join(f"{x:.6g}" for x in lam)
    if lam[0] < -tol or np.any(np.diag(tensor) < 0):
        out.append(
            f"{where}: principal moments of inertia ({moments}) kg·m² about the centre of mass "
            f"include a negative one: no body has a negative moment of inertia (is a sign or an "
            f"off-diagonal term wrong?)"
        )
    elif lam[2] - lam[0] - lam[1] > tol:
        out.append(
            f"{where}: principal moments of inertia ({moments}) kg·m² about the centre of mass "
            f"break the triangle inequality {lam[0]:.6g} + {lam[1]:.6g} >= {lam[2]:.6g} (short by "
            f"{lam[2] - lam[0] - lam[1]:.3g} kg·m²): no body has them (for a flat plate, "
            f"A + B = C)"
        )
    return out


def _model_of(model: Manipulator | pin.Model) -> pin.Model:
    return model if isinstance(model, pin.Model) else model.pinocchio_model


def check_physical_inertials(model: Manipulator | pin.Model, *, strict: bool = True) -> list[str]:
    """Why the inertials of ``model`` are not physical, one message per link and condition.

    With ``strict=True`` (the default), checks what MuJoCo's compiler checks for every moving
    body: mass > 0, principal moments about the centre of mass > 0, and the triangle
    inequality A + B ≥ C between them (bodies exactly on its boundary are flagged too, as
    MuJoCo's exact check then fails by rounding). With ``strict=False``, checks what every
    :class:`~armcontrol.models.Manipulator` passes when it is built
    (:func:`rigid_body_problems`: boundary bodies such as slender rods are physical).

    Parameters
    ----------
    model : Manipulator or pinocchio.Model
        A model (a Pinocchio model to inspect published data that no Manipulator accepts).
    strict : bool
        MuJoCo's conditions (True) or the load-time ones (False).

    Returns
    -------
    list of str
        Empty if every link is physical. Each message names the link and its joint.
    """
    pm = _model_of(model)
    check = _problems if strict else rigid_body_problems
    bodies = [pm.inertias[i] for i in range(1, pm.njoints)]
    masses = np.array([b.mass for b in bodies], dtype=float)
    tensors = np.array([b.inertia for b in bodies], dtype=float).reshape(-1, 3, 3)
    suspects: Sequence[int] = range(1, pm.njoints)
    if not strict and np.isfinite(masses.sum() + tensors.sum()):
        # One batched test (every Manipulator runs this); messages only for the failures.
        lam = np.linalg.eigvalsh(0.5 * (tensors + tensors.transpose(0, 2, 1)))
        tol = LOAD_RTOL * np.abs(lam).sum(axis=1)
        diagonal = np.diagonal(tensors, axis1=1, axis2=2).min(axis=1)
        ok = (masses > MJ_MINVAL) & (lam[:, 0] >= -tol) & (diagonal >= 0)
        ok &= lam[:, 2] - lam[:, 0] - lam[:, 1] <= tol
        suspects = (np.flatnonzero(~ok) + 1).tolist()
    out: list[str] = []
    for i in suspects:
        out += check(float(masses[i - 1]), tensors[i - 1], _where(pm, i))
    return out


def refuse_unphysical(model: pin.Model, name: str) -> None:
    """Raise :class:`ModelError` naming every link of ``model`` that is not a rigid body.

    The load-time check (:func:`rigid_body_problems` on every moving body), run by every
    :class:`~armcontrol.models.Manipulator` when it is built. When an exactly equivalent
    physical set of inertials exists (:func:`make_inertials_physical`), the message says so.

    Parameters
    ----------
    model : pinocchio.Model
    name : str
        The robot's name, for the message.
    """
    problems = check_physical_inertials(model, strict=False)
    if not problems:
        return
    raise ModelError(
        f"{name}: not a physical rigid body: " + "; ".join(problems) + repair_hint(model)
    )


def repair_hint(model: pin.Model) -> str:
    """The end of a refusal: says that ``repair_inertials=True`` helps, if it does.

    Parameters
    ----------
    model : pinocchio.Model
        The refused model.

    Returns
    -------
    str
        Empty when no exact repair (:func:`make_inertials_physical`) makes every link a rigid
        body.
    """
    try:
        fixed = _repaired(model, str(model.name), 1e-3, 1.0)
    except (ValueError, np.linalg.LinAlgError):  # ModelError is a ValueError
        return ""
    if check_physical_inertials(fixed, strict=False):
        return ""
    return (
        ". The joint-space dynamics are those of a physical arm: an exactly equivalent physical "
        "set of inertials exists (same M, C, G); load with repair_inertials=True (from_dh, "
        "from_urdf) or use make_inertials_physical on the Pinocchio model to get it"
    )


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


@overload
def make_inertials_physical(
    model: Manipulator, *, margin: float = ..., root_mass: float = ...
) -> Manipulator: ...
@overload
def make_inertials_physical(
    model: pin.Model, *, margin: float = ..., root_mass: float = ...
) -> pin.Model: ...
def make_inertials_physical(
    model: Manipulator | pin.Model, *, margin: float = 1e-3, root_mass: float = 1.0
) -> Manipulator | pin.Model:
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
    model : Manipulator or pinocchio.Model
        A serial chain of revolute/prismatic joints (a Pinocchio model for published data
        that no Manipulator accepts, e.g. the PUMA 560 table as printed).
    margin : float, > 0
        Repaired links get a smallest Σ eigenvalue (half the triangle-inequality slack
        A + B − C) of ``margin`` × ½ tr(I), so that MuJoCo's exact checks pass robustly.
    root_mass : float, kg, > 0
        Mass put on the joint-1 axis of a massless first link.

    Returns
    -------
    Manipulator or pinocchio.Model
        A copy (of the same kind as ``model``) with repaired ``inertias`` (name, limits,
        poses, tool kept).

    Raises
    ------
    ModelError
        Naming the link, if no exact repair of these kinds exists (e.g. a massless link other
        than the first, or a point-mass link whose joint axes are not all parallel).
    """
    as_positive("margin", margin)
    as_positive("root_mass", root_mass)
    if isinstance(model, pin.Model):
        return _repaired(model, str(model.name), margin, root_mass)
    out = _repaired(model.pinocchio_model, model.name, margin, root_mass)
    return type(model)(out, model.name, **model._extras())


def _repaired(pm: pin.Model, name: str, margin: float, root_mass: float) -> pin.Model:
    """The exact repair of :func:`make_inertials_physical` on a Pinocchio model (a copy)."""
    check_serial(pm, name)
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
    return out
