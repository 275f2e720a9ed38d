"""The manipulator model type: an immutable rigid-body description with Pinocchio inside.

All quantities are SI: rad, rad/s, rad/s², N·m, kg, m. Joint vectors have shape ``(n,)``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .._types import Array
from .._validation import as_float_array, as_positive, as_vector
from ..errors import InvalidParameterError, JointLockError, JointLockTypeError, ModelError
from .inertia import body_link_name, refuse_unphysical
from .joints import joint_axis

#: M(0) counts as singular when its smallest eigenvalue is below this fraction of its largest
#: (forward dynamics would then lose every digit; real arms are above 1e-7).
SINGULAR_RTOL = 1e-12

#: What a model made by locking joints remembers: the full model, the locked joints' ids in
#: it, and the full configuration they are locked at.
LockedFrom = tuple[pin.Model, list[int], Array]


@dataclass(frozen=True)
class JointFriction:
    """Plant-only joint friction F(q̇) = B q̇ + T_c⁺ [q̇ > 0] + T_c⁻ [q̇ < 0] (link side).

    Friction belongs to the plant, never to the controller's nominal model (method.md).

    Parameters
    ----------
    viscous : (n,) array, N·m·s/rad, >= 0
    coulomb_positive : (n,) array, N·m, >= 0 -- friction torque while q̇ > 0.
    coulomb_negative : (n,) array, N·m, <= 0 -- friction torque while q̇ < 0.
    """

    viscous: Array
    coulomb_positive: Array
    coulomb_negative: Array

    def __post_init__(self) -> None:
        v = as_vector("viscous", self.viscous)
        n = v.shape[0]
        cp = as_vector("coulomb_positive", self.coulomb_positive, n)
        cn = as_vector("coulomb_negative", self.coulomb_negative, n)
        if np.any(v < 0):
            raise InvalidParameterError(f"viscous friction must be >= 0, got {v}")
        if np.any(cp < 0):
            raise InvalidParameterError(f"coulomb_positive must be >= 0, got {cp}")
        if np.any(cn > 0):
            raise InvalidParameterError(f"coulomb_negative must be <= 0, got {cn}")
        object.__setattr__(self, "viscous", v)
        object.__setattr__(self, "coulomb_positive", cp)
        object.__setattr__(self, "coulomb_negative", cn)

    @property
    def n_joints(self) -> int:
        return int(self.viscous.shape[0])

    def torque(self, dq: Array) -> Array:
        """Friction torque F(q̇) at joint velocities ``dq``, shape (n,), N·m (opposes motion when
        subtracted from τ)."""
        s = np.sign(dq)
        half_sum = 0.5 * (self.coulomb_positive + self.coulomb_negative)
        half_diff = 0.5 * (self.coulomb_positive - self.coulomb_negative)
        return self.viscous * dq + half_diff * s + half_sum * (s * s)

    def scaled(self, factor: float) -> JointFriction:
        """All coefficients times ``factor``."""
        return JointFriction(
            self.viscous * factor, self.coulomb_positive * factor, self.coulomb_negative * factor
        )


def _crba_fills_lower() -> bool:
    model = pin.buildSampleModelManipulator()
    M = pin.crba(model, model.createData(), pin.neutral(model))
    return bool(np.allclose(M, M.T))


_CRBA_FILLS_LOWER = _crba_fills_lower()


def crba_symmetric(model: pin.Model, data: pin.Data, q: Array) -> Array:
    """M(q) by CRBA, symmetric (Pinocchio before 4 fills only the upper triangle)."""
    M: Array = pin.crba(model, data, q)
    if _CRBA_FILLS_LOWER:
        return M
    return np.triu(M) + np.triu(M, 1).T


class Manipulator:
    """A serial manipulator: M(q), C(q, q̇), G(q), forward and inverse dynamics.

    The description (a :class:`pinocchio.Model`) is never modified after construction; the
    scratch data that Pinocchio needs is kept separately. Build one with
    :func:`armcontrol.models.from_dh`, :func:`armcontrol.models.from_urdf` or a shipped robot
    (:func:`armcontrol.models.puma560`, ...).

    Parameters
    ----------
    model : pinocchio.Model
        Revolute/prismatic serial chain with ``nq == nv``.
    name : str
        Human-readable name.
    joint_limits : (n, 2) array, optional
        Working range of each joint [rad]; used for fuzzy rule ranges and sampling.
    velocity_limits : (n,) array, optional
        Typical maximum speed of each joint [rad/s]; used for fuzzy rule ranges and sampling.
    poses : dict of name -> (n,) array, optional
        Named configurations (rad).
    tool_placement : pinocchio.SE3, optional
        Tool (flange) frame relative to the last joint's frame; default identity.
    locked_from : (pinocchio.Model, list of joint ids[, (nq,) array]), optional
        For a model made by locking joints of a larger one (``buildReducedModel``): the full
        model, the locked joints and the full configuration they are locked at (default 0).
        :meth:`perturbed` then scales every physical link of the full model and reduces
        again, so "every link's mass" stays exact for the links merged into one body.

    Raises
    ------
    ModelError
        If a moving link is not a physical rigid body (zero mass, a negative principal moment
        of inertia, the triangle inequality broken; see
        :func:`~armcontrol.models.inertia.rigid_body_problems`), naming every such link, or if
        M(q) at q = 0 is singular (a joint that moves no inertia), naming the joint. Every
        loader, shipped robot and perturbed copy is built through here, so none of these
        reaches a simulation.
    """

    def __init__(
        self,
        model: pin.Model,
        name: str = "manipulator",
        *,
        joint_limits: ArrayLike | None = None,
        velocity_limits: ArrayLike | None = None,
        poses: dict[str, ArrayLike] | None = None,
        tool_placement: pin.SE3 | None = None,
        locked_from: tuple[pin.Model, list[int]] | LockedFrom | None = None,
    ) -> None:
        if model.nq != model.nv:
            raise ModelError(
                f"{name}: only joints with nq == nv (revolute, prismatic) are supported; "
                f"got nq={model.nq}, nv={model.nv}"
            )
        if model.nv == 0:
            raise ModelError(f"{name}: the model has no joint")
        refuse_unphysical(model, name)
        self._model = model
        self._data = model.createData()
        _refuse_singular_mass_matrix(model, self._data, name)
        self.name = name
        n = model.nv
        if joint_limits is None:
            lim = np.column_stack([np.full(n, -np.pi), np.full(n, np.pi)])
        else:
            lim = as_float_array("joint_limits", joint_limits, copy=True)
            if lim.shape != (n, 2) or not np.all(lim[:, 0] < lim[:, 1]):
                raise InvalidParameterError(
                    f"joint_limits must have shape ({n}, 2) with lower < upper, got {lim}"
                )
        self.joint_limits: Array = lim
        self.velocity_limits: Array = (
            np.full(n, np.pi)
            if velocity_limits is None
            else as_vector("velocity_limits", velocity_limits, n)
        )
        self.poses: dict[str, Array] = {
            k: as_vector(f"poses[{k!r}]", v, n) for k, v in (poses or {}).items()
        }
        #: Tool (flange) frame relative to the last joint's frame; where a payload sits.
        self.tool_placement: pin.SE3 = (
            pin.SE3.Identity() if tool_placement is None else pin.SE3(tool_placement)
        )
        self._locked_from: LockedFrom | None = None
        if locked_from is not None:
            full, ids = locked_from[0], list(locked_from[1])
            q_lock = locked_from[2] if len(locked_from) == 3 else np.zeros(full.nq)  # type: ignore[misc]
            self._locked_from = (full, ids, np.array(q_lock, dtype=float))

    # -- description -------------------------------------------------------------------------
    @property
    def pinocchio_model(self) -> pin.Model:
        """The underlying Pinocchio model (do not modify it; use :meth:`perturbed`)."""
        return self._model

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return int(self._model.nv)

    @property
    def joint_names(self) -> list[str]:
        return [str(s) for s in list(self._model.names)[1:]]

    @property
    def gravity(self) -> Array:
        """Gravity acceleration vector in the base frame, m/s²."""
        return np.array(self._model.gravity.linear, dtype=float)

    def link_masses(self) -> Array:
        """Mass carried by each joint's body, kg, shape (n,)."""
        return np.array([self._model.inertias[i].mass for i in range(1, self._model.njoints)])

    def __repr__(self) -> str:
        return f"Manipulator({self.name!r}, n_joints={self.n_joints})"

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        del state["_data"]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._data = self._model.createData()

    def copy(self) -> Manipulator:
        """An independent copy (own Pinocchio data, so copies can run in separate threads)."""
        return Manipulator(self._model.copy(), self.name, **self._extras())

    def _extras(self) -> dict[str, Any]:
        return {
            "joint_limits": self.joint_limits,
            "velocity_limits": self.velocity_limits,
            "poses": self.poses,
            "tool_placement": self.tool_placement,
            "locked_from": self._locked_from,
        }

    # -- dynamics ----------------------------------------------------------------------------
    def _q(self, q: ArrayLike) -> Array:
        return as_vector("q", q, self.n_joints)

    def mass_matrix(self, q: ArrayLike) -> Array:
        """Joint-space inertia matrix M(q), (n, n), symmetric positive definite (eq 6–7)."""
        return crba_symmetric(self._model, self._data, self._q(q))

    def coriolis_matrix(self, q: ArrayLike, dq: ArrayLike) -> Array:
        """Coriolis matrix C(q, q̇) at ``q``, ``dq``, (n, n), with Ṁ − 2C skew-symmetric (eq 25, 58)."""
        q = self._q(q)
        dq = as_vector("dq", dq, self.n_joints)
        return np.array(pin.computeCoriolisMatrix(self._model, self._data, q, dq))

    def gravity_torque(self, q: ArrayLike) -> Array:
        """Gravity vector G(q), (n,), N·m (eq 10)."""
        return np.array(pin.computeGeneralizedGravity(self._model, self._data, self._q(q)))

    def nonlinear_effects(self, q: ArrayLike, dq: ArrayLike) -> Array:
        """N(q, q̇) = C(q, q̇) q̇ + G(q) at ``q``, ``dq``, (n,), N·m (eq 2)."""
        q = self._q(q)
        dq = as_vector("dq", dq, self.n_joints)
        return np.array(pin.nonLinearEffects(self._model, self._data, q, dq))

    def inverse_dynamics(self, q: ArrayLike, dq: ArrayLike, ddq: ArrayLike) -> Array:
        """τ = M(q) q̈ + N(q, q̇) at ``q``, ``dq``, ``ddq`` (eq 1, 4), by the recursive Newton–Euler
        algorithm."""
        q = self._q(q)
        dq = as_vector("dq", dq, self.n_joints)
        ddq = as_vector("ddq", ddq, self.n_joints)
        return np.array(pin.rnea(self._model, self._data, q, dq, ddq))

    def forward_dynamics(self, q: ArrayLike, dq: ArrayLike, tau: ArrayLike) -> Array:
        """q̈ = M(q)⁻¹ (τ − N(q, q̇)) at ``q``, ``dq`` under joint torque ``tau`` (eq 5), by the
        articulated-body algorithm."""
        q = self._q(q)
        dq = as_vector("dq", dq, self.n_joints)
        tau = as_vector("tau", tau, self.n_joints)
        return np.array(pin.aba(self._model, self._data, q, dq, tau))

    def christoffel(self, q: ArrayLike) -> Array:
        """Christoffel symbols Γ_ijk(q) of the first kind, shape (n, n, n), symmetric in j, k.

        (C(q, q̇) q̇)_i = Σ_jk Γ_ijk q̇_j q̇_k. Computed exactly from the quadratic form
        q̇ ↦ N(q, q̇) − G(q) with n(n + 1)/2 Newton–Euler evaluations.
        """
        q = self._q(q)
        n = self.n_joints
        g = self.gravity_torque(q)
        eye = np.eye(n)
        quad = {}
        for j in range(n):
            quad[j] = self.nonlinear_effects(q, eye[j]) - g
        gamma = np.zeros((n, n, n))
        for j in range(n):
            gamma[:, j, j] = quad[j]
            for k in range(j + 1, n):
                both = self.nonlinear_effects(q, eye[j] + eye[k]) - g
                gamma[:, j, k] = gamma[:, k, j] = 0.5 * (both - quad[j] - quad[k])
        return gamma

    def coriolis_centrifugal_paper(self, q: ArrayLike) -> tuple[Array, Array]:
        """The paper's B(q) and C_f(q) (eq 3–4, 8–9).

        Returns
        -------
        B : (n, n(n−1)/2) array
            Coriolis matrix: column for the pair (j, k), j < k, in the order (1,2), (1,3), …,
            (1,n), (2,3), …; entry b_i,jk = 2 Γ_ijk, multiplying q̇_j q̇_k.
        C_f : (n, n) array
            Centrifugal matrix: c_ij = Γ_ijj, multiplying q̇_j².

        So that N(q, q̇) = B(q)[q̇q̇] + C_f(q)[q̇²] + G(q).
        """
        gamma = self.christoffel(q)
        n = self.n_joints
        pairs = [(j, k) for j in range(n) for k in range(j + 1, n)]
        B = np.zeros((n, len(pairs)))
        for col, (j, k) in enumerate(pairs):
            B[:, col] = 2.0 * gamma[:, j, k]
        Cf = np.stack([gamma[:, j, j] for j in range(n)], axis=1)
        return B, Cf

    def kinetic_energy(self, q: ArrayLike, dq: ArrayLike) -> float:
        """T = ½ q̇ᵀ M(q) q̇ at ``q``, ``dq``, J."""
        dq = as_vector("dq", dq, self.n_joints)
        return float(0.5 * dq @ self.mass_matrix(q) @ dq)

    def potential_energy(self, q: ArrayLike) -> float:
        """Gravitational potential energy at ``q``, J (zero at the base origin)."""
        return float(pin.computePotentialEnergy(self._model, self._data, self._q(q)))

    # -- variations --------------------------------------------------------------------------
    def perturbed(
        self,
        *,
        mass_scale: float | ArrayLike = 1.0,
        inertia_scale: float | ArrayLike = 1.0,
        payload_mass: float = 0.0,
        payload_com: ArrayLike | None = None,
        name: str | None = None,
    ) -> Manipulator:
        """A copy with perturbed inertial parameters (the "true plant" of an uncertain run).

        Parameters
        ----------
        mass_scale : float or (n,) array, > 0
            Factor on every link mass (per link if an array). The centre of mass stays put.
        inertia_scale : float or (n,) array, > 0
            Factor on every link's rotational inertia about its centre of mass.
        payload_mass : float, kg, >= 0
            A point mass added to the last link.
        payload_com : (3,) array, m, optional
            Where the payload sits, in the last joint's frame; default the tool frame's origin
            (:attr:`tool_placement`).
        name : str, optional
            Name of the copy; default "<name> (perturbed)".
        """
        n = self.n_joints
        ms = as_vector("mass_scale", mass_scale, n)
        js = as_vector("inertia_scale", inertia_scale, n)
        if np.any(ms <= 0):
            raise InvalidParameterError(f"mass_scale must be > 0, got {ms}")
        if np.any(js <= 0):
            raise InvalidParameterError(f"inertia_scale must be > 0, got {js}")
        pm = as_positive("payload_mass", payload_mass, allow_zero=True)
        pc = (
            np.array(self.tool_placement.translation)
            if payload_com is None
            else as_vector("payload_com", payload_com, 3)
        )
        extras = self._extras()
        if self._locked_from is None:
            model = _scaled_inertias(self._model, ms, js, list(range(self.n_joints)))
        else:
            full, locked, q_lock = self._locked_from
            # Each joint of the full model belongs to the nearest unlocked joint at or above it
            # (None: a locked joint on the base, whose links never move).
            names = self.joint_names
            owner: list[int | None] = []
            for i in range(1, full.njoints):
                j = i
                while j in locked:
                    j = full.parents[j]
                owner.append(names.index(full.names[j]) if j > 0 else None)
            full_scaled = _scaled_inertias(full, ms, js, owner)
            model = pin.buildReducedModel(full_scaled, locked, q_lock)
            model.armature = np.array(self._model.armature)
            extras["locked_from"] = (full_scaled, locked, q_lock)
        if pm > 0:
            model.inertias[model.njoints - 1] = model.inertias[model.njoints - 1] + pin.Inertia(
                pm, pc, np.zeros((3, 3))
            )
        return Manipulator(model, name or f"{self.name} (perturbed)", **extras)

    def with_rotor_inertia(self, rotor_inertia: Sequence[float] | Array) -> Manipulator:
        """A copy whose M(q) includes the reflected rotor inertia ``rotor_inertia`` (J_m G², one per
        joint, kg·m²) on its diagonal."""
        arm = as_vector("rotor_inertia", rotor_inertia, self.n_joints)
        if np.any(arm < 0):
            raise InvalidParameterError(f"rotor_inertia must be >= 0, got {arm}")
        model = self._model.copy()
        model.armature = arm.copy()
        return Manipulator(model, self.name, **self._extras())

    def with_locked_joints(self, lock_joints: Mapping[str, float]) -> Manipulator:
        """A copy with the joints of ``lock_joints`` locked at their values.

        Pinocchio's ``buildReducedModel`` merges the links a locked joint carries into the
        body of the nearest movable joint above it, exactly (a rigid load), so M, N and G
        are those of this model restricted to the other joints with q̇ = 0 on the locked ones.
        Joint ranges, speeds, poses and rotor inertias of the other joints are kept; the tool
        frame stays where it was on the arm. :meth:`perturbed` keeps scaling every physical
        link of the original model.

        Parameters
        ----------
        lock_joints : mapping of joint name -> float
            Value of each locked joint (rad or m); within its joint range.

        Returns
        -------
        Manipulator

        Raises
        ------
        JointLockError
            Naming the entry: an unknown joint (the message lists the joint names), a value
            outside the range, or every joint locked.
        """
        names = self.joint_names
        if not isinstance(lock_joints, Mapping):
            raise JointLockTypeError(
                f"lock_joints must be a mapping of joint name -> value, got "
                f"{type(lock_joints).__name__}",
                argument="lock_joints",
            )
        values: dict[str, float] = {}
        for joint, value in lock_joints.items():
            if joint not in names:
                raise JointLockError(
                    f"lock_joints[{joint!r}]: {self.name} has no joint {joint!r}; its joints are "
                    f"{', '.join(map(repr, names))}",
                    argument="lock_joints",
                    joint=str(joint),
                )
            i = names.index(joint)
            unit = "m" if joint_axis(self._model, i + 1)[0] == "prismatic" else "rad"
            values[joint] = check_lock_value(joint, value, self.joint_limits[i], unit)
        if not values:
            return self.copy()
        keep = [i for i, nm in enumerate(names) if nm not in values]
        if not keep:
            raise JointLockError(
                f"lock_joints: locks every joint of {self.name}; at least one must stay movable",
                argument="lock_joints",
            )
        locked: list[int]
        if self._locked_from is None:
            full, locked, q_lock = self._model, [], np.zeros(self._model.nq)
        else:
            full, locked, q_lock = self._locked_from
            locked, q_lock = list(locked), np.array(q_lock, dtype=float)
        for joint, value in values.items():
            jid = full.getJointId(joint)
            locked.append(jid)
            q_lock[full.idx_qs[jid]] = value
        locked.sort()
        reduced = pin.buildReducedModel(full, locked, q_lock)
        reduced.armature = np.array(self._model.armature)[keep]
        # The tool moves with the last joint: carry it to the last joint that stays movable.
        q = np.zeros(self.n_joints)
        for joint, value in values.items():
            q[names.index(joint)] = value
        pin.forwardKinematics(self._model, self._data, q)
        last_old, last_new = self.n_joints, keep[-1] + 1
        tool = self._data.oMi[last_new].actInv(self._data.oMi[last_old]) * self.tool_placement
        return Manipulator(
            reduced,
            self.name,
            joint_limits=self.joint_limits[keep],
            velocity_limits=self.velocity_limits[keep],
            poses={k: v[keep] for k, v in self.poses.items()},
            tool_placement=tool,
            locked_from=(full.copy(), locked, q_lock),
        )


def check_lock_value(joint: str, value: Any, limits: Array | None, unit: str) -> float:
    """``value`` as a finite float within ``limits`` (lower, upper), or :class:`JointLockError`."""
    what = f"lock_joints[{joint!r}]"
    try:
        x = float(value)
    except (TypeError, ValueError):
        x = float("nan")
    if not np.isfinite(x) or isinstance(value, (str, bytes, bool)):
        # a string (even "0.5") or a bool is a wrong type; nan or inf a wrong value
        wrong_type = isinstance(value, (str, bytes, bool)) or not isinstance(
            value, (int, float, np.number)
        )
        raise (JointLockTypeError if wrong_type else JointLockError)(
            f"{what}: the value must be a finite number ({unit}), got {value!r}",
            argument="lock_joints",
            joint=joint,
        )
    if limits is not None and not (limits[0] <= x <= limits[1]):
        raise JointLockError(
            f"{what}: {x:g} {unit} is outside the joint's range [{limits[0]:g}, {limits[1]:g}]",
            argument="lock_joints",
            joint=joint,
        )
    return x


def _scaled_inertias(
    model: pin.Model, ms: Array, js: Array, owner: Sequence[int | None]
) -> pin.Model:
    """A copy of ``model`` whose body i has mass × ms[owner[i−1]], rotational inertia about its
    centre of mass × js[owner[i−1]] (centre of mass kept); bodies owned by None are kept."""
    out = model.copy()
    for i in range(1, out.njoints):
        old = out.inertias[i]
        k = owner[i - 1]
        if k is None:
            continue
        out.inertias[i] = pin.Inertia(old.mass * ms[k], old.lever.copy(), old.inertia * js[k])
    return out


def _refuse_singular_mass_matrix(model: pin.Model, data: pin.Data, name: str) -> None:
    """Raise :class:`ModelError` if M(0) of ``model`` is singular, naming the joint."""
    M = crba_symmetric(model, data, np.zeros(model.nq))
    if not np.isfinite(M.sum()):
        raise ModelError(f"{name}: the mass matrix M(q) at q = 0 is not finite")
    lam = np.linalg.eigvalsh(M)
    if lam[0] > SINGULAR_RTOL * lam[-1]:
        return
    lam, vec = np.linalg.eigh(M)
    i = int(np.argmax(np.abs(vec[:, 0]))) + 1
    link = body_link_name(model, i)
    moved = f" (it moves link {link!r} and what follows it)" if link else ""
    raise ModelError(
        f"{name}: the mass matrix M(q) at q = 0 is singular (smallest eigenvalue {lam[0]:.3g}, "
        f"largest {lam[-1]:.3g}): joint {str(model.names[i])!r}{moved} turns or slides without "
        f"moving any inertia -- e.g. a last link that is a point mass on its joint axis -- so "
        f"no torque would determine its acceleration. Give that link its rotational inertia, "
        f"or lock the joint"
    )
