"""A MuJoCo plant: the same manipulator integrated by a physics engine (optional dependency).

:class:`MujocoPlant` satisfies :class:`~armcontrol.simulation.plant.PlantLike`, so
:func:`~armcontrol.simulation.simulate` runs it like the built-in RK4 :class:`Plant`: one
``mujoco.mj_step`` per integration step with the joint torque held (``qfrc_applied``).

The MJCF comes from :func:`armcontrol.models.to_mjcf` (dynamics identical to the Pinocchio
model; links that no rigid body can have are refused, or repaired exactly when asked, see
:mod:`armcontrol.models.inertia`). MuJoCo's ``balanceinertia`` (which changes the dynamics),
``boundmass`` / ``boundinertia`` and ``mj_setConst`` are never used. See docs/mujoco.md.

``mujoco`` is imported only when a :class:`MujocoPlant` is built; everything else here (and in
the rest of the package) works without it.
"""

from __future__ import annotations

import copy
import pathlib
from typing import Any

from .._types import Array
from .._validation import check_type, one_of
from ..errors import DependencyNotInstalled, InvalidParameterError, ModelError
from ..models import JointFriction, Manipulator
from ..models.mjcf import MUJOCO_INTEGRATORS, friction_to_mujoco, to_mjcf

__all__ = ["MujocoIntegrator", "MujocoPlant"]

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
        """Advance ``q``, ``dq`` in place by ``h`` with joint torque ``u`` as ``qfrc_applied``."""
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
        check_type("model", model, Manipulator, "a Manipulator")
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
        is_text = isinstance(mjcf, str) and mjcf.lstrip().startswith("<")
        path = None if is_text else pathlib.Path(mjcf)
        if path is not None and not path.is_file():
            raise ModelError(f"MJCF file not found: {str(path)!r}")
        try:
            if path is None:
                self._mjcf = str(mjcf)
                mj = mujoco.MjModel.from_xml_string(self._mjcf)
                where = "mjcf string"
            else:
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
