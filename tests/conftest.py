"""Shared fixtures: the shipped robots and a sampler of random states within their ranges."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from armcontrol.models import ROBOTS, Manipulator, puma560, two_link_arm

#: Every registered robot (so that a newly registered one is tested too), by its registry
#: name, and the PUMA 560 with its rotor inertias.
ROBOT_FACTORIES: dict[str, Callable[[], Manipulator]] = {
    **ROBOTS,
    "puma560+rotor": lambda: puma560(rotor_inertia=True),
}


@pytest.fixture(scope="session", params=sorted(ROBOT_FACTORIES))
def any_robot(request: pytest.FixtureRequest) -> Manipulator:
    """Each shipped robot in turn (built once per session; Manipulator is immutable)."""
    return ROBOT_FACTORIES[request.param]()


@pytest.fixture(scope="session")
def two_link() -> Manipulator:
    return two_link_arm()


def _sample_states(
    robot: Manipulator, rng: np.random.Generator, count: int
) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = robot.joint_limits[:, 0], robot.joint_limits[:, 1]
    q = rng.uniform(lo, hi, size=(count, robot.n_joints))
    v = robot.velocity_limits
    dq = rng.uniform(-v, v, size=(count, robot.n_joints))
    return q, dq


@pytest.fixture(scope="session")
def sample_states() -> Callable[..., tuple[np.ndarray, np.ndarray]]:
    """``sample_states(robot, rng, count)`` -> (q, dq), each (count, n), uniform in
    ``joint_limits`` and ``±velocity_limits``."""
    return _sample_states
