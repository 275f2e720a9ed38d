"""The checks of a grid rule base's sets and consequents, message by message, and its copy of
the caller's table (gaps found by mutation testing, docs/testing.md)."""

from __future__ import annotations

import numpy as np
import pytest

from armcontrol.errors import InvalidParameterError, InvalidTypeError
from armcontrol.fuzzy import GridRuleBase, gaussian

_C = [np.array([0.0, 1.0]), np.array([0.0, 1.0, 2.0])]
_W = [np.ones(2), np.ones(3)]
_T = np.zeros((2, 3))
_SHAPES = "consequents must have shape (2, 3) or (2, 3, n_out) (or flattened (6,) / (6, n_out)), "


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (
            lambda: GridRuleBase(_C, _W, _T, membership="bell"),
            "membership must be one of ['gaussian', 'triangular'], got 'bell'",
        ),
        (
            lambda: GridRuleBase(np.array([0.0, 1.0]), [np.ones(2)], np.zeros(2)),
            "centers must be a sequence of per-input arrays (e.g. [c_1, c_2]), got a 1-D array; "
            "wrap it in a list for a single input",
        ),
        (
            lambda: GridRuleBase(5, _W, _T),  # type: ignore[arg-type]
            "TYPE: centers must be a sequence of per-input arrays, got 5",
        ),
        (lambda: GridRuleBase([], [], _T), "centers must contain at least one input, got 0"),
        (
            lambda: GridRuleBase(_C, _W, _T, membership="triangular"),
            "widths must be None for triangular sets (their feet are the neighbouring centres), "
            "got [array([1., 1.]), array([1., 1., 1.])]",
        ),
        (
            lambda: GridRuleBase(_C, None, _T),
            "widths must be a sequence of per-input arrays for Gaussian sets, got None",
        ),
        (
            lambda: GridRuleBase(_C, 5, _T),  # type: ignore[arg-type]
            "TYPE: widths must be a sequence of per-input arrays, got 5",
        ),
        (
            lambda: GridRuleBase([[[0.0, 1.0]]], [[1.0, 1.0]], np.zeros(2)),
            "centers[0] must be a non-empty 1-D array (m_i,), got shape (1, 2)",
        ),
        (
            lambda: GridRuleBase([[]], [[]], np.zeros(0)),
            "centers[0] must be a non-empty 1-D array (m_i,), got shape (0,)",
        ),
        (
            lambda: GridRuleBase([[0.0, 1.0, 1.0]], None, np.zeros(3), membership="triangular"),
            "centers[0] of triangular sets must be at least two strictly increasing values, got "
            "[0. 1. 1.]",
        ),
        (
            lambda: GridRuleBase(_C, _W, "a"),
            "consequents must be a number or an array of numbers, got 'a' of type str",
        ),
        (lambda: GridRuleBase(_C, _W, np.zeros((3, 2))), _SHAPES + "got shape (3, 2)"),
        (lambda: GridRuleBase(_C, _W, np.zeros((3, 2, 1))), _SHAPES + "got shape (3, 2, 1)"),
        (
            lambda: GridRuleBase(_C, _W, np.zeros((2, 3, 0))),
            "consequents must have n_out >= 1, got shape (2, 3, 0)",
        ),
        (
            lambda: gaussian(0.0, [[0, 1], [2]], 1.0),
            "centers must be a regular array of numbers, got [[0, 1], [2]]",
        ),
    ],
)
def test_grid_errors_say_exactly_what_was_expected(call: object, message: str) -> None:
    with pytest.raises((InvalidParameterError, InvalidTypeError)) as info:
        call()  # type: ignore[operator]
    assert str(info.value) == message.removeprefix("TYPE: ")
    wrong_type = "of type" in message or message.startswith("TYPE: ")
    assert isinstance(info.value, InvalidTypeError) == wrong_type


def test_a_2d_array_of_centres_is_one_row_per_input() -> None:
    grid = GridRuleBase(np.array([[0.0, 1.0], [2.0, 3.0]]), np.ones((2, 2)), np.arange(4.0))
    assert grid.grid_shape == (2, 2)
    np.testing.assert_array_equal(grid.rule_centers(), [[0, 2], [0, 3], [1, 2], [1, 3]])


def test_the_callers_arrays_are_copied_and_stay_writeable() -> None:
    centers = [np.array([0.0, 1.0])]
    widths = [np.array([1.0, 1.0])]
    theta = np.array([1.0, 3.0])
    grid = GridRuleBase(centers, widths, theta)
    assert centers[0].flags.writeable and widths[0].flags.writeable and theta.flags.writeable
    theta[:] = 0.0
    centers[0][:] = 5.0
    widths[0][:] = 9.0
    np.testing.assert_array_equal(grid.theta, [1.0, 3.0])
    np.testing.assert_array_equal(grid.centers[0], [0.0, 1.0])
    np.testing.assert_array_equal(grid.widths[0], [1.0, 1.0])
    assert not grid.theta.flags.writeable and not grid.centers[0].flags.writeable
