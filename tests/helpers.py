"""Helpers the tests share: the shipped robots by name, a compiled law run by the Python loop,
and Pinocchio's reduced models as the reference for locked joints.

They live here rather than in conftest.py so that conftest.py imports nothing of armcontrol:
mutmut checks its set-up by making every mutated function raise, and a conftest.py that cannot
be imported stops the whole run, where a test module that cannot be imported fails only itself.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin

from armcontrol.controllers.base import Controller, Layout
from armcontrol.controllers.compiled import CompiledController
from armcontrol.models import ROBOTS, Manipulator, puma560

#: Every registered robot (so that a newly registered one is tested too), by its registry
#: name, and the PUMA 560 with its rotor inertias.
ROBOT_FACTORIES: dict[str, Callable[[], Manipulator]] = {
    **ROBOTS,
    "puma560+rotor": lambda: puma560(rotor_inertia=True),
}


def sample_states(
    robot: Manipulator, rng: np.random.Generator, count: int
) -> tuple[np.ndarray, np.ndarray]:
    """(q, dq), each (count, n), uniform in ``joint_limits`` and ``±velocity_limits``."""
    lo, hi = robot.joint_limits[:, 0], robot.joint_limits[:, 1]
    q = rng.uniform(lo, hi, size=(count, robot.n_joints))
    v = robot.velocity_limits
    dq = rng.uniform(-v, v, size=(count, robot.n_joints))
    return q, dq


class InPython(Controller):
    """A compiled law run by the Python loop of ``simulate`` (it is not a CompiledController)."""

    name = "in-python"

    def __init__(self, inner: CompiledController) -> None:
        super().__init__(inner.model)
        self.inner = inner

    @property
    def state_layout(self) -> Layout:
        return self.inner.state_layout

    def initial_state(self, sample_time: float) -> np.ndarray:
        return self.inner.initial_state(sample_time)

    def step(self, state, t, q, dq, q_d, dq_d, ddq_d, *, sample_time, log=False):  # type: ignore[no-untyped-def]
        return self.inner.step(state, t, q, dq, q_d, dq_d, ddq_d, sample_time=sample_time)


def pinocchio_locked(
    text: str, locks: dict[str, float], model: pin.Model | None = None
) -> pin.Model:
    """Pinocchio's own reduced model of a URDF (or of ``model``) with ``locks`` (joint name
    -> value), the reference for a loader's locked joints."""
    full = pin.buildModelFromXML(text) if model is None else model
    q = pin.neutral(full)
    ids = [full.getJointId(j) for j in locks]
    for jid, value in zip(ids, locks.values(), strict=True):
        q[full.idx_qs[jid]] = value
    return pin.buildReducedModel(full, sorted(ids), q)


def assert_same_dynamics(
    robot: Manipulator, ref: pin.Model, *, seed: int, samples: int, atol: float
) -> None:
    """``robot``'s joints, M and h equal Pinocchio's on ``ref`` at ``samples`` random states
    (M to ``atol``, h to 10 ``atol``)."""
    data = ref.createData()
    assert robot.joint_names == [str(s) for s in list(ref.names)[1:]]
    rng = np.random.default_rng(seed)
    for _ in range(samples):
        q, dq = rng.uniform(-1, 1, robot.n_joints), rng.uniform(-2, 2, robot.n_joints)
        m = pin.crba(ref, data, q)
        np.testing.assert_allclose(robot.mass_matrix(q), np.triu(m) + np.triu(m, 1).T, atol=atol)
        np.testing.assert_allclose(
            robot.nonlinear_effects(q, dq), pin.nonLinearEffects(ref, data, q, dq), atol=10 * atol
        )
