"""Shared fixtures: the shipped robots and a sampler of random states within their ranges.

armcontrol is imported inside the fixtures and hooks, not here (see tests/helpers.py)."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import pytest

if TYPE_CHECKING:
    from armcontrol.models import Manipulator


def pytest_generate_tests(metafunc: pytest.Metafunc) -> None:
    """``any_robot``: each shipped robot in turn, by its name."""
    if "any_robot" in metafunc.fixturenames:
        from helpers import ROBOT_FACTORIES

        metafunc.parametrize("any_robot", sorted(ROBOT_FACTORIES), indirect=True, scope="session")


@pytest.fixture(scope="session")
def any_robot(request: pytest.FixtureRequest) -> Manipulator:
    """Each shipped robot in turn (built once per session; Manipulator is immutable)."""
    from helpers import ROBOT_FACTORIES

    return ROBOT_FACTORIES[request.param]()


@pytest.fixture(scope="session")
def two_link() -> Manipulator:
    from armcontrol.models import two_link_arm

    return two_link_arm()


@pytest.fixture(scope="session")
def sample_states() -> Callable[..., Any]:
    """``sample_states(robot, rng, count)`` -> (q, dq), each (count, n), uniform in
    ``joint_limits`` and ``±velocity_limits``."""
    from helpers import sample_states

    return sample_states
