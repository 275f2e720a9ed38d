"""Allocation-free, Numba-compiled rigid-body dynamics of serial revolute/prismatic chains.

The kernels here compute what Pinocchio's ``crba``, ``rnea`` and ``aba`` compute, for a
serial chain of one-coordinate joints, from small packed float64 arrays, without allocating
and without the Python-call overhead of Pinocchio's bindings. They are meant to be called
inside other ``numba.njit`` code (a closed loop over many plants and many steps); the class
:class:`ChainDynamics` wraps them for batched use from Python (one call for B plants that
share kinematics but differ in inertial parameters, ``numba.prange`` over the plants).

Packed format
-------------
For a :class:`pinocchio.Model` ``pm`` that is a serial chain (joint i's parent is i − 1,
joints 1..n, ``nq == nv == n``):

``kin`` : float64 (n, 13), :func:`pack_kinematics`
    Row j (joint j + 1): ``[type, R00, R01, R02, R10, R11, R12, R20, R21, R22, px, py, pz]``.
    ``type`` is 0.0 for revolute, 1.0 for prismatic. Every joint frame is re-expressed so
    that the joint turns about or slides along its z axis: frame i is Pinocchio's joint
    frame i turned by Q_i = :func:`joint_frame` (axis_i) (Q_i e_z = axis_i; Q_0 = 1, the
    base frame, in which gravity is given). ``R`` (row-major) and ``p`` are then
    ``Q_{i−1}ᵀ R_i Q_i`` and ``Q_{i−1}ᵀ p_i`` for ``pm.jointPlacements[i]`` = (R_i, p_i),
    the joint frame in its parent joint's frame at q = 0, ``x_parent = R x_child + p``.
    Joint coordinates, velocities and torques are unchanged by the re-expression (Q_i
    commutes with the joint's motion).
``inert`` : float64 (n, 11) for one plant, (B, n, 11) for B plants, :func:`pack_inertials`
    Row j: ``[m, hx, hy, hz, Ixx, Ixy, Ixz, Iyy, Iyz, Izz, armature]``: the body's mass, its
    first moment h = m c and its rotational inertia about the joint frame's origin, in the
    re-expressed frame (from ``pm.inertias[i]``: mass, centre of mass ``lever``, inertia
    about the centre of mass), and ``pm.armature[j]`` (reflected rotor inertia, added to the
    diagonal of M). These are the parameters the algorithms use, and the dynamics are linear
    in them.
``gravity`` : float64 (3,)
    ``pm.gravity.linear`` (base frame).
``work`` : float64 :func:`WORK_SHAPE` ``(n)`` = (n, :data:`WORK_COLS`)
    Scratch space that every kernel takes, so that none allocates. Its content on entry is
    irrelevant and on exit unspecified. One ``work`` per thread.

Conventions
-----------
Featherstone's spatial algebra in Pinocchio's conventions: motion vectors (linear, angular),
force vectors (force, moment), everything in the local (re-expressed) joint frames. The
motion of joint i is a rotation ``rot(e_z, q_i)`` (revolute) or a translation ``e_z q_i``
(prismatic), so its motion subspace S is (0, e_z) or (e_z, 0) and every projection on it is
one component; the placement of joint frame i in frame i − 1 is ``liMi`` = packed placement
∘ joint motion. Every one-coordinate revolute or prismatic joint can be re-expressed so, so
this one form serves every chain that packs.
Gravity enters the Newton–Euler and articulated-body recursions as the base acceleration
(−g, 0), as in Pinocchio. Armature is added as ``armature_j q̈_j`` in :func:`rnea`, to
``D_j = Sᵀ U_j`` in :func:`aba` and to ``M_jj`` in :func:`crba`, as Pinocchio does; it is not
part of C or G.

The Coriolis matrix (:func:`coriolis`) is the Christoffel-consistent one (the same as
Pinocchio's ``computeCoriolisMatrix``, Ṁ − 2C skew-symmetric): with
Q(v) = rnea(q, v, 0, no gravity) = Γ(q)[v, v], its column j is
C e_j = Γ[q̇, e_j] = Q((q̇ + e_j)/2) − Q((q̇ − e_j)/2) (polarisation). :func:`slotine_li`
uses the same identity to compute M q̈_r + C(q, q̇) q̇_r + G in two Newton–Euler passes.

All kernels are ``@njit(fastmath=False)`` (:func:`armcontrol._jit.njit`, cached): they follow
IEEE arithmetic (no reassociation, no FMA contraction) and agree with Pinocchio to rounding (≈ 1e-15 relative).
Arrays passed to them must be C-contiguous float64 (a row ``a[b]`` of a C-contiguous 2-D array
is); each thread needs its own ``work``. A zero pivot D_j in :func:`aba` (a massless distal
body without armature) raises ``ZeroDivisionError``, where Pinocchio would return inf/NaN.

Cost inside an njit loop (thread CPU time, AMD EPYC VM, December 2026): ``aba`` ≈ 0.53 µs for
the 3-joint PUMA 560 and ≈ 1.0 µs for the 6-joint one, ``slotine_li`` (two Newton–Euler
passes) ≈ 0.61 and 0.99 µs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numba
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .._borrowed import borrow
from .._jit import njit
from .._types import Array
from ..errors import InvalidParameterError, InvalidTypeError, ModelError
from .joints import check_serial, joint_axis

__all__ = [
    "INERT_COLS",
    "KIN_COLS",
    "WORK_COLS",
    "WORK_SHAPE",
    "ChainDynamics",
    "aba",
    "coriolis",
    "crba",
    "joint_frame",
    "pack_inertials",
    "pack_kinematics",
    "rnea",
    "slotine_li",
]

#: Columns of the packed kinematics ``kin``.
KIN_COLS = 13
#: Columns of the packed inertial parameters ``inert``.
INERT_COLS = 11
#: Columns of the scratch array ``work`` (its shape is ``(n, WORK_COLS)``).
WORK_COLS = 36

# Layout of a row of ``work`` (joint j).
_R = 0  # 0..8   rotation of liMi (row-major)
_P = 9  # 9..11  translation of liMi
_QD = 12  # joint velocity fed to a Newton-Euler pass
_QDD = 13  # joint acceleration fed to a Newton-Euler pass
_TAU = 14  # joint torque out of a Newton-Euler pass
_F = 15  # 15..20 body force (rnea) / bias force pA (aba)
_C = 21  # 21..24 bias acceleration c = v x S qd, its nonzero (l0, l1, a0, a1) (aba)
_U = 27  # 27..32 U = Ia S (aba)
_V = 21  # 21..26 body velocity (rnea)
_A = 27  # 27..32 body acceleration (rnea)
_DINV = 33  # 1 / (S^T U + armature) (aba)
_UU = 34  # u = tau - S^T pA (aba)


def WORK_SHAPE(n: int) -> tuple[int, int]:
    """Shape ``(n, WORK_COLS)`` of the float64 scratch array every kernel takes."""
    return (int(n), WORK_COLS)


_JIT: dict[str, Any] = {"fastmath": False}
_PJIT: dict[str, Any] = {"fastmath": False, "parallel": True}
#: Inlined into the caller at Numba-IR level: no call, no reference counting of the arrays.
_IJIT: dict[str, Any] = {"fastmath": False, "inline": "always"}


# -- 3-vector / 3x3 helpers (tuples of floats, inlined by LLVM) ---------------------------
@njit(**_JIT)
def _cross(a, b):  # type: ignore[no-untyped-def]
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(**_JIT)
def _dot(a, b):  # type: ignore[no-untyped-def]
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(**_JIT)
def _add(a, b):  # type: ignore[no-untyped-def]
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@njit(**_JIT)
def _sub(a, b):  # type: ignore[no-untyped-def]
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit(**_JIT)
def _mv(m, x):  # type: ignore[no-untyped-def]
    """M x for a row-major 3x3 ``m`` (9-tuple)."""
    return (
        m[0] * x[0] + m[1] * x[1] + m[2] * x[2],
        m[3] * x[0] + m[4] * x[1] + m[5] * x[2],
        m[6] * x[0] + m[7] * x[1] + m[8] * x[2],
    )


@njit(**_JIT)
def _mtv(m, x):  # type: ignore[no-untyped-def]
    """Mᵀ x."""
    return (
        m[0] * x[0] + m[3] * x[1] + m[6] * x[2],
        m[1] * x[0] + m[4] * x[1] + m[7] * x[2],
        m[2] * x[0] + m[5] * x[1] + m[8] * x[2],
    )


@njit(**_JIT)
def _symv(s, x):  # type: ignore[no-untyped-def]
    """S x for a symmetric 3x3 stored as (s00, s01, s02, s11, s12, s22)."""
    return (
        s[0] * x[0] + s[1] * x[1] + s[2] * x[2],
        s[1] * x[0] + s[3] * x[1] + s[4] * x[2],
        s[2] * x[0] + s[4] * x[1] + s[5] * x[2],
    )


@njit(**_JIT)
def _mm(a, b):  # type: ignore[no-untyped-def]
    """A B for row-major 3x3 matrices."""
    return (
        a[0] * b[0] + a[1] * b[3] + a[2] * b[6],
        a[0] * b[1] + a[1] * b[4] + a[2] * b[7],
        a[0] * b[2] + a[1] * b[5] + a[2] * b[8],
        a[3] * b[0] + a[4] * b[3] + a[5] * b[6],
        a[3] * b[1] + a[4] * b[4] + a[5] * b[7],
        a[3] * b[2] + a[4] * b[5] + a[5] * b[8],
        a[6] * b[0] + a[7] * b[3] + a[8] * b[6],
        a[6] * b[1] + a[7] * b[4] + a[8] * b[7],
        a[6] * b[2] + a[7] * b[5] + a[8] * b[8],
    )


@njit(**_JIT)
def _rsr(r, s):  # type: ignore[no-untyped-def]
    """R S Rᵀ for symmetric S (6-tuple in, 6-tuple out)."""
    # T = S Rᵀ (row i of T = S_i · rows of R)
    t00 = s[0] * r[0] + s[1] * r[1] + s[2] * r[2]
    t01 = s[0] * r[3] + s[1] * r[4] + s[2] * r[5]
    t02 = s[0] * r[6] + s[1] * r[7] + s[2] * r[8]
    t10 = s[1] * r[0] + s[3] * r[1] + s[4] * r[2]
    t11 = s[1] * r[3] + s[3] * r[4] + s[4] * r[5]
    t12 = s[1] * r[6] + s[3] * r[7] + s[4] * r[8]
    t20 = s[2] * r[0] + s[4] * r[1] + s[5] * r[2]
    t21 = s[2] * r[3] + s[4] * r[4] + s[5] * r[5]
    t22 = s[2] * r[6] + s[4] * r[7] + s[5] * r[8]
    return (
        r[0] * t00 + r[1] * t10 + r[2] * t20,
        r[0] * t01 + r[1] * t11 + r[2] * t21,
        r[0] * t02 + r[1] * t12 + r[2] * t22,
        r[3] * t01 + r[4] * t11 + r[5] * t21,
        r[3] * t02 + r[4] * t12 + r[5] * t22,
        r[6] * t02 + r[7] * t12 + r[8] * t22,
    )


@njit(**_JIT)
def _rmr(r, m):  # type: ignore[no-untyped-def]
    """R M Rᵀ for a general row-major 3x3 M."""
    t = _mm(r, m)
    return (
        t[0] * r[0] + t[1] * r[1] + t[2] * r[2],
        t[0] * r[3] + t[1] * r[4] + t[2] * r[5],
        t[0] * r[6] + t[1] * r[7] + t[2] * r[8],
        t[3] * r[0] + t[4] * r[1] + t[5] * r[2],
        t[3] * r[3] + t[4] * r[4] + t[5] * r[5],
        t[3] * r[6] + t[4] * r[7] + t[5] * r[8],
        t[6] * r[0] + t[7] * r[1] + t[8] * r[2],
        t[6] * r[3] + t[7] * r[4] + t[8] * r[5],
        t[6] * r[6] + t[7] * r[7] + t[8] * r[8],
    )


@njit(**_JIT)
def _mskew(m, p):  # type: ignore[no-untyped-def]
    """M [p]× for a general row-major 3x3 M."""
    return (
        m[1] * p[2] - m[2] * p[1],
        m[2] * p[0] - m[0] * p[2],
        m[0] * p[1] - m[1] * p[0],
        m[4] * p[2] - m[5] * p[1],
        m[5] * p[0] - m[3] * p[2],
        m[3] * p[1] - m[4] * p[0],
        m[7] * p[2] - m[8] * p[1],
        m[8] * p[0] - m[6] * p[2],
        m[6] * p[1] - m[7] * p[0],
    )


@njit(**_JIT)
def _sym_full(s):  # type: ignore[no-untyped-def]
    return (s[0], s[1], s[2], s[1], s[3], s[4], s[2], s[4], s[5])


@njit(**_JIT)
def _transpose(m):  # type: ignore[no-untyped-def]
    return (m[0], m[3], m[6], m[1], m[4], m[7], m[2], m[5], m[8])


# -- spatial helpers ---------------------------------------------------------------------------
@njit(**_JIT)
def _get3(w, j, c):  # type: ignore[no-untyped-def]
    return (w[j, c], w[j, c + 1], w[j, c + 2])


@njit(**_JIT)
def _set3(w, j, c, x):  # type: ignore[no-untyped-def]
    w[j, c] = x[0]
    w[j, c + 1] = x[1]
    w[j, c + 2] = x[2]


@njit(**_JIT)
def _get_rot(w, j):  # type: ignore[no-untyped-def]
    return (
        w[j, 0],
        w[j, 1],
        w[j, 2],
        w[j, 3],
        w[j, 4],
        w[j, 5],
        w[j, 6],
        w[j, 7],
        w[j, 8],
    )


@njit(**_JIT)
def _motion_to_child(r, p, vl, va):  # type: ignore[no-untyped-def]
    """liMi.actInv: a motion in the parent frame expressed in the child frame."""
    return _mtv(r, _sub(vl, _cross(p, va))), _mtv(r, va)


@njit(**_JIT)
def _force_to_parent(r, p, fl, fa):  # type: ignore[no-untyped-def]
    """liMi.act: a force in the child frame expressed in the parent frame."""
    gl = _mv(r, fl)
    return gl, _add(_mv(r, fa), _cross(p, gl))


@njit(**_JIT)
def _inertial(inert, j):  # type: ignore[no-untyped-def]
    """Mass, first moment h = m c and rotational inertia about the origin (sym 6-tuple) of
    body j."""
    return (
        inert[j, 0],
        (inert[j, 1], inert[j, 2], inert[j, 3]),
        (inert[j, 4], inert[j, 5], inert[j, 6], inert[j, 7], inert[j, 8], inert[j, 9]),
    )


@njit(**_JIT)
def _rigid_apply(m, h, io, vl, va):  # type: ignore[no-untyped-def]
    """Spatial rigid-body inertia times motion: momentum (m v − h × ω, I_O ω + h × v)."""
    fl = _sub((m * vl[0], m * vl[1], m * vl[2]), _cross(h, va))
    return fl, _add(_symv(io, va), _cross(h, vl))


@njit(**_JIT)
def _cross_force(vl, va, fl, fa):  # type: ignore[no-untyped-def]
    """v ×* f."""
    return _cross(va, fl), _add(_cross(va, fa), _cross(vl, fl))


@njit(**_IJIT)
def _placement(kin, q, j):  # type: ignore[no-untyped-def]
    """liMi of joint j: (R, p) = jointPlacement ∘ joint motion(q_j), a turn about or a shift
    along the joint frame's z axis: R_pl rot(e_z, q) turns columns 0 and 1 only."""
    r00 = kin[j, 1]
    r01 = kin[j, 2]
    r02 = kin[j, 3]
    r10 = kin[j, 4]
    r11 = kin[j, 5]
    r12 = kin[j, 6]
    r20 = kin[j, 7]
    r21 = kin[j, 8]
    r22 = kin[j, 9]
    p = (kin[j, 10], kin[j, 11], kin[j, 12])
    if kin[j, 0] != 0.0:
        d = q[j]
        p = (p[0] + r02 * d, p[1] + r12 * d, p[2] + r22 * d)
        return (r00, r01, r02, r10, r11, r12, r20, r21, r22), p
    s = math.sin(q[j])
    c = math.cos(q[j])
    return (
        r00 * c + r01 * s,
        r01 * c - r00 * s,
        r02,
        r10 * c + r11 * s,
        r11 * c - r10 * s,
        r12,
        r20 * c + r21 * s,
        r21 * c - r20 * s,
        r22,
    ), p


@njit(**_JIT)
def _store_placement(work, j, r, p):  # type: ignore[no-untyped-def]
    work[j, 0] = r[0]
    work[j, 1] = r[1]
    work[j, 2] = r[2]
    work[j, 3] = r[3]
    work[j, 4] = r[4]
    work[j, 5] = r[5]
    work[j, 6] = r[6]
    work[j, 7] = r[7]
    work[j, 8] = r[8]
    work[j, 9] = p[0]
    work[j, 10] = p[1]
    work[j, 11] = p[2]


@njit(**_JIT)
def _kinematics(kin, q, work):  # type: ignore[no-untyped-def]
    """liMi = jointPlacement ∘ joint motion (q) for every joint, into work[:, 0:12]."""
    for j in range(kin.shape[0]):
        r, p = _placement(kin, q, j)
        _store_placement(work, j, r, p)


@njit(**_JIT)
def _ne_pass(kin, inert, gx, gy, gz, work):  # type: ignore[no-untyped-def]
    """Newton–Euler: work[:, TAU] = M q̈ + C q̇ + (g-term) for q̇ = work[:, QD], q̈ = work[:, QDD].

    Needs :func:`_kinematics` first; the base acceleration is (−g, 0). The recursive part
    (velocities, accelerations) is kept apart from the per-body forces, which are independent
    of each other and so overlap well. S is (0, e_z) (revolute) or (e_z, 0) (prismatic), so
    S q̇, v × S q̇ and Sᵀ f are single components.
    """
    n = kin.shape[0]
    vl = (0.0, 0.0, 0.0)
    va = (0.0, 0.0, 0.0)
    al = (-gx, -gy, -gz)
    aa = (0.0, 0.0, 0.0)
    for j in range(n):
        r = _get_rot(work, j)
        p = _get3(work, j, _P)
        qd = work[j, _QD]
        qdd = work[j, _QDD]
        vl, va = _motion_to_child(r, p, vl, va)
        al, aa = _motion_to_child(r, p, al, aa)
        if kin[j, 0] == 0.0:
            va = (va[0], va[1], va[2] + qd)
            # a += S q̈ + v × S q̇,  v × (0, e_z) = (v_l × e_z, ω × e_z)
            al = (al[0] + vl[1] * qd, al[1] - vl[0] * qd, al[2])
            aa = (aa[0] + va[1] * qd, aa[1] - va[0] * qd, aa[2] + qdd)
        else:
            vl = (vl[0], vl[1], vl[2] + qd)
            # v × (e_z, 0) = (ω × e_z, 0)
            al = (al[0] + va[1] * qd, al[1] - va[0] * qd, al[2] + qdd)
        _set3(work, j, _V, vl)
        _set3(work, j, _V + 3, va)
        _set3(work, j, _A, al)
        _set3(work, j, _A + 3, aa)
    # body forces f = I a + v ×* I v
    for j in range(n):
        vl = _get3(work, j, _V)
        va = _get3(work, j, _V + 3)
        m, h, io = _inertial(inert, j)
        hl, ha = _rigid_apply(m, h, io, vl, va)
        bl, ba = _cross_force(vl, va, hl, ha)
        fl, fa = _rigid_apply(m, h, io, _get3(work, j, _A), _get3(work, j, _A + 3))
        _set3(work, j, _F, _add(fl, bl))
        _set3(work, j, _F + 3, _add(fa, ba))
    fl = (0.0, 0.0, 0.0)
    fa = (0.0, 0.0, 0.0)
    for j in range(n - 1, -1, -1):
        fl = _add(fl, _get3(work, j, _F))
        fa = _add(fa, _get3(work, j, _F + 3))
        s = fa[2] if kin[j, 0] == 0.0 else fl[2]
        work[j, _TAU] = s + inert[j, 10] * work[j, _QDD]
        if j > 0:
            fl, fa = _force_to_parent(_get_rot(work, j), _get3(work, j, _P), fl, fa)


# -- public kernels ----------------------------------------------------------------------------
@njit(**_JIT)
def rnea(kin, inert, gravity, q, dq, ddq, with_gravity, work, out):  # type: ignore[no-untyped-def]
    """Inverse dynamics τ = M(q) q̈ + C(q, q̇) q̇ (+ G(q)), armature included, into ``out``.

    Parameters
    ----------
    kin : (n, 16) array
        Packed kinematics (:func:`pack_kinematics`).
    inert : (n, 11) array
        Packed inertial parameters of one plant (:func:`pack_inertials`).
    gravity : (3,) array
        Gravity in the base frame, m/s².
    q, dq, ddq : (n,) arrays
        Joint positions, velocities, accelerations.
    with_gravity : bool
        Include G(q) (base acceleration −g, as Pinocchio does).
    work : WORK_SHAPE(n) array
        Scratch.
    out : (n,) array
        Receives τ.
    """
    n = kin.shape[0]
    _kinematics(kin, q, work)
    for j in range(n):
        work[j, _QD] = dq[j]
        work[j, _QDD] = ddq[j]
    if with_gravity:
        _ne_pass(kin, inert, gravity[0], gravity[1], gravity[2], work)
    else:
        _ne_pass(kin, inert, 0.0, 0.0, 0.0, work)
    for j in range(n):
        out[j] = work[j, _TAU]


@njit(**_JIT)
def slotine_li(kin, inert, gravity, q, dq, dq_r, ddq_r, work, out):  # type: ignore[no-untyped-def]
    """``out`` = M(q) q̈_r + C(q, q̇) q̇_r + G(q) (the Slotine–Li regressor product Y θ).

    Computed as rnea(q, (q̇ + q̇_r)/2, q̈_r, gravity) − rnea(q, (q̇ − q̇_r)/2, 0, no gravity):
    two Newton–Euler passes sharing one kinematics pass. C is the Christoffel-consistent
    Coriolis matrix (Pinocchio's ``computeCoriolisMatrix``). Arguments as for :func:`rnea`.
    """
    n = kin.shape[0]
    _kinematics(kin, q, work)
    for j in range(n):
        work[j, _QD] = 0.5 * (dq[j] + dq_r[j])
        work[j, _QDD] = ddq_r[j]
    _ne_pass(kin, inert, gravity[0], gravity[1], gravity[2], work)
    for j in range(n):
        out[j] = work[j, _TAU]
        work[j, _QD] = 0.5 * (dq[j] - dq_r[j])
        work[j, _QDD] = 0.0
    _ne_pass(kin, inert, 0.0, 0.0, 0.0, work)
    for j in range(n):
        out[j] -= work[j, _TAU]


@njit(**_JIT)
def coriolis(kin, inert, q, dq, work, out_nn):  # type: ignore[no-untyped-def]
    """Coriolis matrix C(q, q̇), (n, n), into ``out_nn``; equals Pinocchio's
    ``computeCoriolisMatrix``.

    Column j is Γ[q̇, e_j] = (Q((q̇ + s e_j)/2) − Q((q̇ − s e_j)/2)) / s with
    Q(v) = rnea(q, v, 0, no gravity) and s the power of two nearest max|q̇| (exact scaling,
    balances the two arguments); 2n Newton–Euler passes.
    """
    n = kin.shape[0]
    big = 0.0
    for j in range(n):
        a = abs(dq[j])
        if not a <= big:  # NaN propagates
            big = a
    if big == 0.0:
        for i in range(n):
            for j in range(n):
                out_nn[i, j] = 0.0
        return
    _kinematics(kin, q, work)
    mant, expo = math.frexp(big)
    scale = math.ldexp(1.0, expo) if mant >= 0.7071067811865476 else math.ldexp(1.0, expo - 1)
    half = 0.5 * scale
    for k in range(n):
        work[k, _QDD] = 0.0
    for j in range(n):
        for k in range(n):
            work[k, _QD] = 0.5 * dq[k]
        work[j, _QD] += half
        _ne_pass(kin, inert, 0.0, 0.0, 0.0, work)
        for k in range(n):
            out_nn[k, j] = work[k, _TAU]
            work[k, _QD] = 0.5 * dq[k]
        work[j, _QD] -= half
        _ne_pass(kin, inert, 0.0, 0.0, 0.0, work)
        for k in range(n):
            out_nn[k, j] = (out_nn[k, j] - work[k, _TAU]) / scale


@njit(**_JIT)
def crba(kin, inert, q, work, out_nn):  # type: ignore[no-untyped-def]
    """Joint-space inertia matrix M(q), full symmetric (n, n), armature on the diagonal.

    Composite-rigid-body algorithm; ``out_nn`` is a C-contiguous (n, n) array.
    """
    n = kin.shape[0]
    _kinematics(kin, q, work)
    # composite inertia of the bodies beyond joint j + 1, in frame j: mass, m c, I about origin
    cm = 0.0
    ch = (0.0, 0.0, 0.0)
    ci = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for j in range(n - 1, -1, -1):
        m, h, io = _inertial(inert, j)
        mt = cm + m
        ht = _add(ch, h)
        it = (
            ci[0] + io[0],
            ci[1] + io[1],
            ci[2] + io[2],
            ci[3] + io[3],
            ci[4] + io[4],
            ci[5] + io[5],
        )
        # F = I_composite S: (e_z × h, I e_z) for S = (0, e_z), (m e_z, h × e_z) for (e_z, 0)
        if kin[j, 0] == 0.0:
            fl = (-ht[1], ht[0], 0.0)
            fa = (it[2], it[4], it[5])
            out_nn[j, j] = it[5] + inert[j, 10]
        else:
            fl = (0.0, 0.0, mt)
            fa = (ht[1], -ht[0], 0.0)
            out_nn[j, j] = mt + inert[j, 10]
        for k in range(j - 1, -1, -1):
            fl, fa = _force_to_parent(_get_rot(work, k + 1), _get3(work, k + 1, _P), fl, fa)
            val = fa[2] if kin[k, 0] == 0.0 else fl[2]
            out_nn[k, j] = val
            out_nn[j, k] = val
        if j > 0:
            r = _get_rot(work, j)
            p = _get3(work, j, _P)
            hr = _mv(r, ht)
            cm = mt
            ch = (hr[0] + mt * p[0], hr[1] + mt * p[1], hr[2] + mt * p[2])
            ir = _rsr(r, it)
            d = 2.0 * _dot(hr, p) + mt * _dot(p, p)
            ci = (
                ir[0] + d - (2.0 * hr[0] * p[0] + mt * p[0] * p[0]),
                ir[1] - (hr[0] * p[1] + p[0] * hr[1] + mt * p[0] * p[1]),
                ir[2] - (hr[0] * p[2] + p[0] * hr[2] + mt * p[0] * p[2]),
                ir[3] + d - (2.0 * hr[1] * p[1] + mt * p[1] * p[1]),
                ir[4] - (hr[1] * p[2] + p[1] * hr[2] + mt * p[1] * p[2]),
                ir[5] + d - (2.0 * hr[2] * p[2] + mt * p[2] * p[2]),
            )


@njit(**_JIT)
def aba(kin, inert, gravity, q, dq, tau, work, out):  # type: ignore[no-untyped-def]
    """Forward dynamics q̈ = M(q)⁻¹ (τ − C(q, q̇) q̇ − G(q)) by the articulated-body algorithm.

    Armature enters as D_j = Sᵀ U_j + armature_j (Pinocchio's convention). With S = (0, e_z)
    or (e_z, 0), U = Ia S is a column of Ia, D and u single components, and the bias
    acceleration c = v × S q̇ has two nonzero components in each half. For a revolute joint
    without armature the articulated inertia handed to the parent has a zero ω_z row and
    column (Ia' S = 0), and only the rest of it is transformed.

    Parameters
    ----------
    kin, inert, gravity, work
        As for :func:`rnea`.
    q, dq, tau : (n,) arrays
        Joint positions, velocities and torques.
    out : (n,) array
        Receives q̈.
    """
    n = kin.shape[0]
    # pass 1 (with the kinematics): velocities, bias accelerations c = v × S q̇, bias forces
    # v ×* I v
    vl = (0.0, 0.0, 0.0)
    va = (0.0, 0.0, 0.0)
    for j in range(n):
        r, p = _placement(kin, q, j)
        _store_placement(work, j, r, p)
        qd = dq[j]
        if j > 0:
            vl, va = _motion_to_child(r, p, vl, va)
        if kin[j, 0] == 0.0:
            va = (va[0], va[1], va[2] + qd)
            # c = (v_l × e_z, ω × e_z) q̇
            work[j, _C] = vl[1] * qd
            work[j, _C + 1] = -vl[0] * qd
            work[j, _C + 2] = va[1] * qd
            work[j, _C + 3] = -va[0] * qd
        else:
            vl = (vl[0], vl[1], vl[2] + qd)
            # c = (ω × e_z q̇, 0)
            work[j, _C] = va[1] * qd
            work[j, _C + 1] = -va[0] * qd
            work[j, _C + 2] = 0.0
            work[j, _C + 3] = 0.0
        m, h, io = _inertial(inert, j)
        hl, ha = _rigid_apply(m, h, io, vl, va)
        bl, ba = _cross_force(vl, va, hl, ha)
        _set3(work, j, _F, bl)
        _set3(work, j, _F + 3, ba)
    # pass 2: articulated inertias [[A, B], [Bᵀ, D]] (A, D symmetric) from the tip; the
    # child's contribution (already in this joint's frame) is carried along in acc_*
    acc_a = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    acc_b = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    acc_d = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    acc_fl = (0.0, 0.0, 0.0)
    acc_fa = (0.0, 0.0, 0.0)
    for j in range(n - 1, -1, -1):
        m, h, io = _inertial(inert, j)
        # rigid body: A = m 1, B = −[h]×, D = inertia about the origin
        ia = (acc_a[0] + m, acc_a[1], acc_a[2], acc_a[3] + m, acc_a[4], acc_a[5] + m)
        ib = (
            acc_b[0],
            acc_b[1] + h[2],
            acc_b[2] - h[1],
            acc_b[3] - h[2],
            acc_b[4],
            acc_b[5] + h[0],
            acc_b[6] + h[1],
            acc_b[7] - h[0],
            acc_b[8],
        )
        idd = (
            acc_d[0] + io[0],
            acc_d[1] + io[1],
            acc_d[2] + io[2],
            acc_d[3] + io[3],
            acc_d[4] + io[4],
            acc_d[5] + io[5],
        )
        pl = _add(acc_fl, _get3(work, j, _F))
        pa = _add(acc_fa, _get3(work, j, _F + 3))
        # U = Ia S: the column of Ia for ω_z (revolute) or v_z (prismatic)
        if kin[j, 0] == 0.0:
            ul = (ib[2], ib[5], ib[8])
            ua = (idd[2], idd[4], idd[5])
            dj = idd[5]
            uj = tau[j] - pa[2]
        else:
            ul = (ia[2], ia[4], ia[5])
            ua = (ib[6], ib[7], ib[8])
            dj = ia[5]
            uj = tau[j] - pl[2]
        dinv = 1.0 / (dj + inert[j, 10])
        _set3(work, j, _U, ul)
        _set3(work, j, _U + 3, ua)
        work[j, _DINV] = dinv
        work[j, _UU] = uj
        if j == 0:
            break
        wl = (ul[0] * dinv, ul[1] * dinv, ul[2] * dinv)
        wa = (ua[0] * dinv, ua[1] * dinv, ua[2] * dinv)
        ia = (
            ia[0] - wl[0] * ul[0],
            ia[1] - wl[0] * ul[1],
            ia[2] - wl[0] * ul[2],
            ia[3] - wl[1] * ul[1],
            ia[4] - wl[1] * ul[2],
            ia[5] - wl[2] * ul[2],
        )
        cl0 = work[j, _C]
        cl1 = work[j, _C + 1]
        ca0 = work[j, _C + 2]
        ca1 = work[j, _C + 3]
        r = _get_rot(work, j)
        p = _get3(work, j, _P)
        # Ia' = Ia − U D⁻¹ Uᵀ, pa' = pA + Ia' c + U D⁻¹ u with c = (cl0, cl1, 0, ca0, ca1, 0);
        # then Xᵀ Ia' X: rotate the blocks by R (here), shift the origin by p (below)
        if kin[j, 0] == 0.0 and inert[j, 10] == 0.0:
            # revolute, no armature: Ia' S = U − U D⁻¹ D = 0, the ω_z row and column of Ia'
            # vanish: B' = [bc0 bc1 0], D' = [[d00, d01, 0], [d01, d11, 0], [0, 0, 0]]
            bc0 = (ib[0] - wl[0] * ua[0], ib[3] - wl[1] * ua[0], ib[6] - wl[2] * ua[0])
            bc1 = (ib[1] - wl[0] * ua[1], ib[4] - wl[1] * ua[1], ib[7] - wl[2] * ua[1])
            d00 = idd[0] - wa[0] * ua[0]
            d01 = idd[1] - wa[0] * ua[1]
            d11 = idd[3] - wa[1] * ua[1]
            pl = (
                pl[0] + (ia[0] * cl0 + ia[1] * cl1 + bc0[0] * ca0 + bc1[0] * ca1) + uj * wl[0],
                pl[1] + (ia[1] * cl0 + ia[3] * cl1 + bc0[1] * ca0 + bc1[1] * ca1) + uj * wl[1],
                pl[2] + (ia[2] * cl0 + ia[4] * cl1 + bc0[2] * ca0 + bc1[2] * ca1) + uj * wl[2],
            )
            pa = (
                pa[0] + (bc0[0] * cl0 + bc0[1] * cl1 + d00 * ca0 + d01 * ca1) + uj * wa[0],
                pa[1] + (bc1[0] * cl0 + bc1[1] * cl1 + d01 * ca0 + d11 * ca1) + uj * wa[1],
                pa[2] + uj * wa[2],
            )
            # R B' Rᵀ = (R bc0) r0ᵀ + (R bc1) r1ᵀ and R D' Rᵀ = w0 r0ᵀ + w1 r1ᵀ, r_k = R e_k
            r0 = (r[0], r[3], r[6])
            r1 = (r[1], r[4], r[7])
            u0 = _mv(r, bc0)
            u1 = _mv(r, bc1)
            w0 = (d00 * r0[0] + d01 * r1[0], d00 * r0[1] + d01 * r1[1], d00 * r0[2] + d01 * r1[2])
            w1 = (d01 * r0[0] + d11 * r1[0], d01 * r0[1] + d11 * r1[1], d01 * r0[2] + d11 * r1[2])
            a1 = _rsr(r, ia)
            b1 = (
                u0[0] * r0[0] + u1[0] * r1[0],
                u0[0] * r0[1] + u1[0] * r1[1],
                u0[0] * r0[2] + u1[0] * r1[2],
                u0[1] * r0[0] + u1[1] * r1[0],
                u0[1] * r0[1] + u1[1] * r1[1],
                u0[1] * r0[2] + u1[1] * r1[2],
                u0[2] * r0[0] + u1[2] * r1[0],
                u0[2] * r0[1] + u1[2] * r1[1],
                u0[2] * r0[2] + u1[2] * r1[2],
            )
            d1 = (
                w0[0] * r0[0] + w1[0] * r1[0],
                w0[0] * r0[1] + w1[0] * r1[1],
                w0[0] * r0[2] + w1[0] * r1[2],
                w0[1] * r0[1] + w1[1] * r1[1],
                w0[1] * r0[2] + w1[1] * r1[2],
                w0[2] * r0[2] + w1[2] * r1[2],
            )
        else:
            ib = (
                ib[0] - wl[0] * ua[0],
                ib[1] - wl[0] * ua[1],
                ib[2] - wl[0] * ua[2],
                ib[3] - wl[1] * ua[0],
                ib[4] - wl[1] * ua[1],
                ib[5] - wl[1] * ua[2],
                ib[6] - wl[2] * ua[0],
                ib[7] - wl[2] * ua[1],
                ib[8] - wl[2] * ua[2],
            )
            idd = (
                idd[0] - wa[0] * ua[0],
                idd[1] - wa[0] * ua[1],
                idd[2] - wa[0] * ua[2],
                idd[3] - wa[1] * ua[1],
                idd[4] - wa[1] * ua[2],
                idd[5] - wa[2] * ua[2],
            )
            pl = (
                pl[0] + (ia[0] * cl0 + ia[1] * cl1 + ib[0] * ca0 + ib[1] * ca1) + uj * wl[0],
                pl[1] + (ia[1] * cl0 + ia[3] * cl1 + ib[3] * ca0 + ib[4] * ca1) + uj * wl[1],
                pl[2] + (ia[2] * cl0 + ia[4] * cl1 + ib[6] * ca0 + ib[7] * ca1) + uj * wl[2],
            )
            pa = (
                pa[0] + (ib[0] * cl0 + ib[3] * cl1 + idd[0] * ca0 + idd[1] * ca1) + uj * wa[0],
                pa[1] + (ib[1] * cl0 + ib[4] * cl1 + idd[1] * ca0 + idd[3] * ca1) + uj * wa[1],
                pa[2] + (ib[2] * cl0 + ib[5] * cl1 + idd[2] * ca0 + idd[4] * ca1) + uj * wa[2],
            )
            a1 = _rsr(r, ia)
            b1 = _rmr(r, ib)
            d1 = _rsr(r, idd)
        # the shift: A' = A1, B' = B1 − A1 P, D' = D1 − B1ᵀ P − (B1ᵀ P)ᵀ − P A1 P (P = [p]×)
        e = _mskew(_sym_full(a1), p)
        g = _mskew(_transpose(b1), p)
        h0 = p[1] * e[6] - p[2] * e[3]
        h1 = p[1] * e[7] - p[2] * e[4]
        h2 = p[1] * e[8] - p[2] * e[5]
        h4 = p[2] * e[1] - p[0] * e[7]
        h5 = p[2] * e[2] - p[0] * e[8]
        h8 = p[0] * e[5] - p[1] * e[2]
        acc_a = a1
        acc_b = (
            b1[0] - e[0],
            b1[1] - e[1],
            b1[2] - e[2],
            b1[3] - e[3],
            b1[4] - e[4],
            b1[5] - e[5],
            b1[6] - e[6],
            b1[7] - e[7],
            b1[8] - e[8],
        )
        acc_d = (
            d1[0] - 2.0 * g[0] - h0,
            d1[1] - g[1] - g[3] - h1,
            d1[2] - g[2] - g[6] - h2,
            d1[3] - 2.0 * g[4] - h4,
            d1[4] - g[5] - g[7] - h5,
            d1[5] - 2.0 * g[8] - h8,
        )
        acc_fl, acc_fa = _force_to_parent(r, p, pl, pa)
    # pass 3: accelerations from the base, a_0 = (−g, 0)
    al = (-gravity[0], -gravity[1], -gravity[2])
    aa = (0.0, 0.0, 0.0)
    for j in range(n):
        r = _get_rot(work, j)
        p = _get3(work, j, _P)
        al, aa = _motion_to_child(r, p, al, aa)
        al = (al[0] + work[j, _C], al[1] + work[j, _C + 1], al[2])
        aa = (aa[0] + work[j, _C + 2], aa[1] + work[j, _C + 3], aa[2])
        qdd = work[j, _DINV] * (
            work[j, _UU] - _dot(_get3(work, j, _U), al) - _dot(_get3(work, j, _U + 3), aa)
        )
        out[j] = qdd
        if kin[j, 0] == 0.0:
            aa = (aa[0], aa[1], aa[2] + qdd)
        else:
            al = (al[0], al[1], al[2] + qdd)


# -- batch loop (prange over plants) ----------------------------------------------------------
_OP_RNEA = 0
_OP_ABA = 1
_OP_CRBA = 2
_OP_CORIOLIS = 3
_OP_SLOTINE_LI = 4


@njit(**_PJIT)
def _batch_kernel(op, kin, inert, gravity, x1, x2, x3, x4, with_gravity, vec, mat, chunks):  # type: ignore[no-untyped-def]
    """One kernel (``op``) for every row b of the inputs, in parallel: x1..x4 are (B, n),
    ``inert`` (B, n, 11) or (1, n, 11) (one plant for every row), ``vec`` (B, n) or ``mat``
    (B, n, n) the output; one compiled parallel loop serves all kernels.

    The rows are split into ``chunks`` chunks (a few per thread), each with its own scratch. The arrays are
    borrowed (see :mod:`armcontrol._borrowed`): the rows the threads take count no references
    on the shared arrays.
    """
    kin, inert, gravity, vec, mat = (
        borrow(kin),
        borrow(inert),
        borrow(gravity),
        borrow(vec),
        borrow(mat),
    )
    x1, x2, x3, x4 = borrow(x1), borrow(x2), borrow(x3), borrow(x4)
    n = kin.shape[0]
    rows = x1.shape[0]
    shared = inert.shape[0] == 1
    chunks = max(1, min(rows, chunks))
    for c in numba.prange(chunks):
        work = np.empty((n, WORK_COLS))
        for b in range(c * rows // chunks, (c + 1) * rows // chunks):
            ib = 0 if shared else b
            if op == _OP_RNEA:
                rnea(kin, inert[ib], gravity, x1[b], x2[b], x3[b], with_gravity, work, vec[b])
            elif op == _OP_ABA:
                aba(kin, inert[ib], gravity, x1[b], x2[b], x3[b], work, vec[b])
            elif op == _OP_CRBA:
                crba(kin, inert[ib], x1[b], work, mat[b])
            elif op == _OP_CORIOLIS:
                coriolis(kin, inert[ib], x1[b], x2[b], work, mat[b])
            else:
                slotine_li(kin, inert[ib], gravity, x1[b], x2[b], x3[b], x4[b], work, vec[b])


# -- packing -----------------------------------------------------------------------------------
def _check_chain(pm: pin.Model, what: str) -> int:
    if not isinstance(pm, pin.Model):
        raise InvalidTypeError(f"{what}: expected a pinocchio.Model, got {type(pm)}")
    check_serial(pm, what)
    n = pm.njoints - 1
    if pm.nq != n or pm.nv != n:
        raise ModelError(f"{what}: expected {n} one-coordinate joints, got nq={pm.nq}, nv={pm.nv}")
    if n < 1:
        raise ModelError(f"{what}: the model has no joint")
    return n


def _raw_kinematics(pm: pin.Model) -> Array:
    """Rows ``[type, axis (3), R (9), p (3)]`` of ``pm``'s joints as Pinocchio gives them."""
    n = _check_chain(pm, str(pm.name) if isinstance(pm, pin.Model) else "model")
    raw = np.empty((n, 16))
    for i in range(1, n + 1):
        kind, axis = joint_axis(pm, i)
        placement = pm.jointPlacements[i]
        raw[i - 1, 0] = 0.0 if kind == "revolute" else 1.0
        raw[i - 1, 1:4] = axis
        raw[i - 1, 4:13] = np.asarray(placement.rotation, dtype=float).reshape(9)
        raw[i - 1, 13:16] = np.asarray(placement.translation, dtype=float)
    return raw


def joint_frame(axis: ArrayLike) -> Array:
    """The rotation Q (3 × 3) with Q e_z = ``axis`` (a unit vector): the axes of the
    re-expressed joint frame in Pinocchio's joint frame.

    The identity for +z, and exact (entries 0 and ±1) for the other axes along ±x, ±y, ±z;
    otherwise the smallest rotation taking e_z to the axis (after a half turn about x for
    an axis with a negative z component, which keeps the formula well conditioned).
    """
    a = np.asarray(axis, dtype=float)
    if a[2] < 0.0:
        return joint_frame(-a) @ np.diag([1.0, -1.0, -1.0])
    k = np.array([[0.0, 0.0, a[0]], [0.0, 0.0, a[1]], [-a[0], -a[1], 0.0]])  # [e_z × a]×
    return np.eye(3) + k + (k @ k) / (1.0 + a[2])


def pack_kinematics(pm: pin.Model) -> Array:
    """The packed kinematics ``kin`` (n, 13) of ``pm``, a serial revolute/prismatic chain,
    every joint re-expressed to move about or along its frame's z axis.

    Raises
    ------
    ModelError
        If the model is not a serial chain of one-coordinate revolute/prismatic joints.
    """
    raw = _raw_kinematics(pm)
    kin = np.empty((raw.shape[0], KIN_COLS))
    parent = np.eye(3)  # the base frame is not re-expressed: gravity keeps its coordinates
    for j, row in enumerate(raw):
        frame = joint_frame(row[1:4])
        kin[j, 0] = row[0]
        kin[j, 1:10] = (parent.T @ row[4:13].reshape(3, 3) @ frame).reshape(9)
        kin[j, 10:13] = parent.T @ row[13:16]
        parent = frame
    return kin


#: Indices of the upper triangle of a 3 × 3 matrix, row by row (xx, xy, xz, yy, yz, zz).
_UPPER_3 = np.triu_indices(3)


def pack_inertials(pm: pin.Model) -> Array:
    """The packed inertial parameters ``inert`` (n, 11) of one plant, the Pinocchio model
    ``pm``: per body mass, first moment m c and rotational inertia about the joint frame's
    origin, in the re-expressed joint frame of :func:`pack_kinematics`, and the armature."""
    n = _check_chain(pm, str(pm.name) if isinstance(pm, pin.Model) else "model")
    inert = np.empty((n, INERT_COLS))
    arm = np.asarray(pm.armature, dtype=float).reshape(-1)
    for i in range(1, n + 1):
        body = pm.inertias[i]
        frame = joint_frame(joint_axis(pm, i)[1])
        m = float(body.mass)
        cx, cy, cz = frame.T @ np.asarray(body.lever, dtype=float)
        ic = (frame.T @ np.asarray(body.inertia, dtype=float) @ frame)[_UPPER_3]
        # I_O = I_c + m (|c|² 1 − c cᵀ)
        cc = cx * cx + cy * cy + cz * cz
        inert[i - 1] = (
            m,
            m * cx,
            m * cy,
            m * cz,
            ic[0] + m * (cc - cx * cx),
            ic[1] - m * cx * cy,
            ic[2] - m * cx * cz,
            ic[3] + m * (cc - cy * cy),
            ic[4] - m * cy * cz,
            ic[5] + m * (cc - cz * cz),
            arm[i - 1],
        )
    return inert


_KIN_TOL = 1e-12


def _kinematics_difference(raw: Array, ref: Array) -> tuple[int, str] | None:
    """(first differing joint index, what differs), or None if the joints ``raw`` match
    ``ref`` (both :func:`_raw_kinematics`)."""
    for j in range(ref.shape[0]):
        a, b = raw[j], ref[j]
        if a[0] != b[0]:
            kinds = ("revolute", "prismatic")
            return j, f"joint type {kinds[int(a[0])]} vs {kinds[int(b[0])]}"
        if np.max(np.abs(a[1:4] - b[1:4])) > _KIN_TOL:
            return j, f"axis {a[1:4]} vs {b[1:4]}"
        if np.max(np.abs(a[4:13] - b[4:13])) > _KIN_TOL:
            return j, "placement rotation"
        scale = 1.0 + float(np.max(np.abs(b[13:16])))
        if np.max(np.abs(a[13:16] - b[13:16])) > _KIN_TOL * scale:
            return j, f"placement translation {a[13:16]} vs {b[13:16]}"
    return None


class ChainDynamics:
    """Batched dynamics of B plants sharing one serial chain's kinematics.

    Each method accepts joint vectors of shape (n,) (the same for every plant) or (B, n) (one
    per plant) and returns arrays with a leading batch axis B; a single plant (B = 1) also takes
    (S, n), S states of that plant, and returns a leading axis S. The work is done by the
    :mod:`numba` kernels of this module, in parallel over plants (``numba.prange``; the number
    of threads is Numba's, ``NUMBA_NUM_THREADS`` / ``numba.set_num_threads``).

    Parameters
    ----------
    kin : (n, 16) array
        Packed kinematics (:func:`pack_kinematics`).
    inert : (B, n, 11) or (n, 11) array
        Packed inertial parameters of each plant (:func:`pack_inertials`).
    gravity : (3,) array
        Gravity in the base frame, m/s².

    Attributes
    ----------
    kin, inert, gravity : arrays
        The packed data (C-contiguous float64; ``inert`` has shape (B, n, 11)).
    n_joints, n_plants : int
    """

    def __init__(self, kin: ArrayLike, inert: ArrayLike, gravity: ArrayLike) -> None:
        k = _as_array("kin", kin)
        if k.ndim != 2 or k.shape[1] != KIN_COLS or k.shape[0] < 1:
            raise InvalidParameterError(f"kin must have shape (n, {KIN_COLS}), got {k.shape}")
        n = k.shape[0]
        if not np.all((k[:, 0] == 0.0) | (k[:, 0] == 1.0)):
            raise InvalidParameterError("kin[:, 0] (joint type) must be 0.0 or 1.0")
        m = _as_array("inert", inert)
        if m.ndim == 2:
            m = m[None]
        if m.ndim != 3 or m.shape[1:] != (n, INERT_COLS) or m.shape[0] < 1:
            raise InvalidParameterError(
                f"inert must have shape (B, {n}, {INERT_COLS}) or ({n}, {INERT_COLS}), "
                f"got {np.shape(inert)}"
            )
        g = _as_array("gravity", gravity)
        if g.shape != (3,):
            raise InvalidParameterError(f"gravity must have shape (3,), got {g.shape}")
        for name, arr in (("kin", k), ("inert", m), ("gravity", g)):
            if not np.all(np.isfinite(arr)):
                raise InvalidParameterError(f"{name} must be finite")
        self.kin: Array = np.ascontiguousarray(k)
        self.inert: Array = np.ascontiguousarray(m)
        self.gravity: Array = np.ascontiguousarray(g)
        self.n_joints: int = int(n)
        self.n_plants: int = int(m.shape[0])

    # -- construction ------------------------------------------------------------------------
    @classmethod
    def from_models(cls, models: Sequence[Any]) -> ChainDynamics:
        """B plants (:class:`~armcontrol.models.Manipulator`) that share kinematics.

        Parameters
        ----------
        models : sequence of Manipulator
            Serial chains with the same joint types, axes, placements and gravity (compared
            to 1e-12); inertial parameters and armature may differ.

        Raises
        ------
        ModelError
            If a model is not a serial revolute/prismatic chain, or its kinematics or
            gravity differ from the first model's (the message names the first differing
            joint).
        InvalidParameterError
            If ``models`` is empty or holds something without a ``pinocchio_model``.
        """
        models = list(models) if not isinstance(models, (list, tuple)) else models
        if len(models) == 0:
            raise InvalidParameterError("models must hold at least one Manipulator")
        pms = []
        for k, model in enumerate(models):
            pm = getattr(model, "pinocchio_model", None)
            if not isinstance(pm, pin.Model):
                raise InvalidTypeError(
                    f"models[{k}] must be an armcontrol.models.Manipulator, got {type(model)}"
                )
            pms.append(pm)
        names = [str(getattr(m, "name", f"models[{k}]")) for k, m in enumerate(models)]
        for pm, name in zip(pms, names, strict=True):
            check_serial(pm, name)
        ref = _raw_kinematics(pms[0])
        g_ref = np.array(pms[0].gravity.linear, dtype=float)
        inert = np.empty((len(pms), ref.shape[0], INERT_COLS))
        for k, (pm, name) in enumerate(zip(pms, names, strict=True)):
            raw = ref if k == 0 else _raw_kinematics(pm)
            if raw.shape != ref.shape:
                raise ModelError(
                    f"{name} (models[{k}]) has {raw.shape[0]} joints, {names[0]} has "
                    f"{ref.shape[0]}: plants must share kinematics"
                )
            diff = _kinematics_difference(raw, ref)
            if diff is not None:
                j, what = diff
                raise ModelError(
                    f"{name} (models[{k}]): joint {pm.names[j + 1]!r} (joint {j + 1}) differs "
                    f"from {names[0]}'s ({what}): plants must share kinematics"
                )
            g = np.array(pm.gravity.linear, dtype=float)
            if np.max(np.abs(g - g_ref)) > _KIN_TOL * (1.0 + float(np.max(np.abs(g_ref)))):
                raise ModelError(
                    f"{name} (models[{k}]): gravity {g} differs from {names[0]}'s {g_ref}: "
                    f"plants must share kinematics and gravity"
                )
            inert[k] = pack_inertials(pm)
        return cls(pack_kinematics(pms[0]), inert, g_ref)

    @classmethod
    def from_model(cls, model: Any) -> ChainDynamics:
        """One plant (B = 1) from a :class:`~armcontrol.models.Manipulator`."""
        return cls.from_models([model])

    def __repr__(self) -> str:
        return f"ChainDynamics(n_joints={self.n_joints}, n_plants={self.n_plants})"

    # -- helpers -----------------------------------------------------------------------------
    def _states(self, name: str, value: ArrayLike) -> Array:
        """``value`` as a fresh (B, n) float array; (n,) is broadcast to every plant. A single
        plant (B = 1) also takes (S, n): S states of that plant."""
        arr = _as_array(name, value)
        n, b = self.n_joints, self.n_plants
        ok = arr.shape in ((n,), (b, n)) or (b == 1 and arr.ndim == 2 and arr.shape[1] == n)
        if not ok:
            more = f" or (S, {n}) for one plant" if b == 1 else ""
            raise InvalidParameterError(
                f"{name} must have shape ({n},) or ({b}, {n}){more}, got shape {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            raise InvalidParameterError(f"{name} must be finite")
        # a fresh writeable C array (a read-only one would compile another specialisation)
        out = np.empty((arr.shape[0] if arr.ndim == 2 else b, n))
        out[...] = arr
        return out

    def _run(self, op: int, x: list[Array], *, matrix: bool = False) -> Array:
        """Run kernel ``op`` on every plant (in parallel); a (B, n) or (B, n, n) result."""
        n = self.n_joints
        b = max(v.shape[0] for v in x)
        rows = [v.shape[0] for v in x]
        if any(r not in (1, b) for r in rows):
            raise InvalidParameterError(
                f"the joint-vector arguments of one plant must all have shape ({n},) or the "
                f"same shape (S, {n}); got {rows} rows, in argument order"
            )
        x = [v if v.shape[0] == b else np.repeat(v, b, axis=0) for v in x]
        vec = np.empty((b, 0 if matrix else n))
        mat = np.empty((b, n, n) if matrix else (b, 0, 0))
        x = x + [x[0]] * (4 - len(x))
        # B plants (one row each), or one plant for every row
        _batch_kernel(
            op, self.kin, self.inert, self.gravity, *x, True, vec, mat, 4 * numba.get_num_threads()
        )
        return mat if matrix else vec

    # -- dynamics ----------------------------------------------------------------------------
    def mass_matrix(self, q: ArrayLike) -> Array:
        """M(q), shape (B, n, n), symmetric positive definite, armature included."""
        return self._run(_OP_CRBA, [self._states("q", q)], matrix=True)

    def inverse_dynamics(self, q: ArrayLike, dq: ArrayLike, ddq: ArrayLike) -> Array:
        """τ = M(q) q̈ + C(q, q̇) q̇ + G(q) at ``q``, ``dq``, ``ddq``, shape (B, n) (Newton–Euler)."""
        x = [self._states("q", q), self._states("dq", dq), self._states("ddq", ddq)]
        return self._run(_OP_RNEA, x)

    def nonlinear_effects(self, q: ArrayLike, dq: ArrayLike) -> Array:
        """N(q, q̇) = C(q, q̇) q̇ + G(q) at ``q``, ``dq``, shape (B, n)."""
        qb, vb = self._states("q", q), self._states("dq", dq)
        return self._run(_OP_RNEA, [qb, vb, np.zeros_like(qb)])

    def gravity_torque(self, q: ArrayLike) -> Array:
        """G(q), shape (B, n)."""
        qb = self._states("q", q)
        zero = np.zeros_like(qb)
        return self._run(_OP_RNEA, [qb, zero, zero])

    def forward_dynamics(self, q: ArrayLike, dq: ArrayLike, tau: ArrayLike) -> Array:
        """q̈ = M(q)⁻¹ (τ − N(q, q̇)) at ``q``, ``dq`` under ``tau``, shape (B, n) (articulated-body
        algorithm)."""
        x = [self._states("q", q), self._states("dq", dq), self._states("tau", tau)]
        return self._run(_OP_ABA, x)

    def coriolis_matrix(self, q: ArrayLike, dq: ArrayLike) -> Array:
        """C(q, q̇) at ``q``, ``dq``, shape (B, n, n): Pinocchio's ``computeCoriolisMatrix``
        (Ṁ − 2C skew)."""
        x = [self._states("q", q), self._states("dq", dq)]
        return self._run(_OP_CORIOLIS, x, matrix=True)

    def slotine_li(self, q: ArrayLike, dq: ArrayLike, dq_r: ArrayLike, ddq_r: ArrayLike) -> Array:
        """M(q) q̈_r + C(q, q̇) q̇_r + G(q) at ``q``, ``dq`` with ``dq_r`` = q̇_r, ``ddq_r`` = q̈_r,
        shape (B, n) (two Newton–Euler passes)."""
        x = [
            self._states("q", q),
            self._states("dq", dq),
            self._states("dq_r", dq_r),
            self._states("ddq_r", ddq_r),
        ]
        return self._run(_OP_SLOTINE_LI, x)


def _as_array(name: str, value: ArrayLike) -> Array:
    try:
        return np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidParameterError(f"{name} must be a numeric array, got {value!r}") from exc
