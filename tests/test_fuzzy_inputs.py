"""Inputs of armcontrol.fuzzy of unusual shape or type, checks that close gaps found by
mutation testing (docs/testing.md): each parameter of a fuzzy set takes part in the broadcast
that ``x`` must join, whichever of them carries the shape; every real number is a number
(a fraction, an integer beyond int64); the fields of a fuzzy set are Python floats."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

from armcontrol.errors import InvalidParameterError, InvalidTypeError
from armcontrol.fuzzy import (
    AdditiveRuleBase,
    GaussianMF,
    GridRuleBase,
    TrapezoidalMF,
    TriangularMF,
    gaussian,
    triangular,
)

_SHAPED = np.array([0.0, 0.25])


@pytest.mark.parametrize(
    ("params", "want"),
    [
        # (x - a) / (b - a) left of the peak, (c - x) / (c - b) right of it
        ((_SHAPED, 0.5, 1.0), [[1.0, 1.0], [0.5, 0.5]]),
        ((0.0, _SHAPED + 0.5, 1.0), [[1.0, 2 / 3], [0.5, 1.0]]),
        ((0.0, 0.5, _SHAPED + 1.0), [[1.0, 1.0], [0.5, 2 / 3]]),
    ],
    ids=["a", "b", "c"],
)
def test_x_must_broadcast_against_the_one_shaped_triangle_parameter(
    params: tuple, want: list
) -> None:
    with pytest.raises(InvalidParameterError) as info:
        triangular(np.zeros(3), *params)
    assert str(info.value) == (
        "x must broadcast against the membership parameters, got x(3,) and parameters of shape (2,)"
    )
    # a broadcastable x: one row per point (0.5, 0.75), one column per set
    np.testing.assert_allclose(triangular(np.array([[0.5], [0.75]]), *params), want, rtol=1e-15)


def test_any_real_number_is_an_input() -> None:
    """A Fraction and an integer beyond int64 are real numbers: they are evaluated as floats."""
    assert float(gaussian(Fraction(1, 2), 0.0, 1.0)) == pytest.approx(math.exp(-0.25), rel=1e-15)
    big = 2**70
    want = math.exp(-((big / 1e21) ** 2))
    np.testing.assert_allclose(gaussian([big], 0.0, 1e21), [want], rtol=1e-15)
    np.testing.assert_allclose(triangular([Fraction(1, 2)], 0, 1, 2), [0.5], rtol=1e-15)
    assert float(GaussianMF(0, 1).log_membership(Fraction(1, 2))) == -0.25
    assert float(TriangularMF(0, 1, 2)(Fraction(3, 2))) == 0.5
    assert float(TrapezoidalMF(0, 1, 2, 4)(Fraction(3))) == 0.5


def test_the_fields_of_a_fuzzy_set_are_floats() -> None:
    gauss = GaussianMF(np.int64(1), np.float32(2))
    assert (gauss.center, gauss.width) == (1.0, 2.0)
    assert type(gauss.center) is float and type(gauss.width) is float
    trap = TrapezoidalMF(np.int64(0), 1, np.float32(2), Fraction(3))
    assert [type(v) for v in trap.as_trapezoid()] == [float] * 4


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (
            lambda: gaussian([[0, 1], [2]], 0, 1),
            "x must be a regular array of numbers, got [[0, 1], [2]]",
        ),
        (lambda: TrapezoidalMF("a", 0, 1, 2), "a must be a number, got 'a' of type str"),
        (lambda: TrapezoidalMF(0, 0, 1, None), "d must be a number, got None of type NoneType"),
        (
            lambda: AdditiveRuleBase(
                2,
                [((None,), GridRuleBase([[0.0, 1.0]], None, [0.0, 1.0], membership="triangular"))],
            ),
            "terms[0] inputs must be 1 distinct indices in [0, 2) (one per input of its rule "
            "base), got (None,)",
        ),
    ],
)
def test_input_errors_say_exactly_what_was_expected(call: object, message: str) -> None:
    with pytest.raises((InvalidParameterError, InvalidTypeError)) as info:
        call()  # type: ignore[operator]
    assert str(info.value) == message
    wrong_type = "of type" in message or "(None,)" in message
    assert isinstance(info.value, InvalidTypeError) == wrong_type
