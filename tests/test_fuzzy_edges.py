"""Edge cases of armcontrol.fuzzy, checks that close gaps found by mutation testing
(docs/testing.md): each parameter of a fuzzy set takes part in the broadcast that ``x`` must
join, whichever of them carries the shape; every real number is a number (a fraction, an
integer beyond int64); the fields of a fuzzy set are Python floats; a scalar system returns a
NumPy scalar; a batch longer than one contraction chunk; the scratch of a compiled sum whose
largest term is a small Gaussian grid late in the layout; the timing helper's arithmetic with
a clock that does not start at 0."""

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
    RuleBase,
    TrapezoidalMF,
    TriangularMF,
    fit_anova,
    fit_grid,
    gaussian,
    triangular,
)
from armcontrol.fuzzy.kernels import pack_sum, sum_scratch_size, sum_seconds_per_call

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


_GRID = GridRuleBase([[0.0, 1.0], [0.0, 2.0]], [[1.0, 1.0], [1.0, 1.5]], [[1.0, 2.0], [3.0, 4.0]])


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: _GRID("a"), "x must be a number or an array of numbers, got 'a' of type str"),
        (
            lambda: _GRID([[0.0, 1.0], [2.0]]),
            "x must be a regular array of numbers, got [[0.0, 1.0], [2.0]]",
        ),
        (
            lambda: RuleBase([[GaussianMF(0, 1)]], [1.0])([None]),
            "x must be a number or an array of numbers, got None of type NoneType (in [None])",
        ),
    ],
)
def test_rule_base_inputs_are_named_exactly(call: object, message: str) -> None:
    with pytest.raises((InvalidParameterError, InvalidTypeError)) as info:
        call()  # type: ignore[operator]
    assert str(info.value) == message
    assert isinstance(info.value, InvalidTypeError) == ("of type" in message)


def test_rule_bases_take_any_real_numbers_and_return_numpy_scalars() -> None:
    """A point of a scalar system gives a numpy.float64 (not a 0-d array); a Fraction is a
    number."""
    at = _GRID([0.5, 1.0])
    assert isinstance(at, np.float64)
    assert _GRID([Fraction(1, 2), 1]) == at
    rules = RuleBase([[GaussianMF(0, 1)], [GaussianMF(1, 1)]], [1.0, 3.0])
    assert isinstance(rules([0.5]), np.float64) and float(rules([0.5])) == 2.0
    added = AdditiveRuleBase(2, [((0, 1), _GRID)])
    assert isinstance(added([0.5, 1.0]), np.float64) and added([0.5, 1.0]) == at
    assert _GRID([[0.5, 1.0]]).shape == (1,)


def test_a_batch_of_two_contraction_chunks_equals_point_by_point() -> None:
    """5^8 rules and 2 outputs: a point takes 5^7 · 2 floats in the first contraction, so
    100 points are two chunks of at most 2^23 floats."""
    rng = np.random.default_rng(8)
    grid = GridRuleBase.evenly_spaced(
        [-1.0] * 8, [1.0] * 8, 5, consequents=rng.normal(size=(5,) * 8 + (2,))
    )
    x = rng.uniform(-1.0, 1.0, size=(100, 8))
    batch = grid(x)
    assert batch.shape == (100, 2)
    for i in (0, 52, 53, 54, 99):
        np.testing.assert_allclose(batch[i], grid(x[i]), rtol=1e-12, atol=1e-12)


def test_sum_scratch_of_small_late_gaussian_terms() -> None:
    """The largest term's scratch counts wherever it lies in the layout: a one-input Gaussian
    grid of 3 sets and 4 outputs (3 + 3 · 4 / 3 = 7) after a long triangular term (2), and a
    Gaussian grid of one set per input (2 + 1 = 3)."""
    tri = GridRuleBase(
        [np.linspace(0.0, 1.0, 10)], None, np.zeros((10, 4)), membership="triangular"
    )
    gauss = GridRuleBase([[0.0, 1.0, 2.0]], [[1.0, 1.0, 1.0]], np.zeros((3, 4)))
    added = AdditiveRuleBase(2, [((0,), tri), ((1,), gauss)])
    assert sum_scratch_size(pack_sum(added)) == 2 + 4 + 7
    single = GridRuleBase([[0.0], [1.0]], [[1.0], [1.0]], [[3.0]])
    assert sum_scratch_size(pack_sum(single)) == 2 + 1 + 3


@pytest.mark.parametrize(
    ("ticks", "per_call"),
    [
        # one call of the first 10 costs 2^-20 s: 2097 calls in the burst, which takes 4 ms
        ([5.0, 5.0 + 10 * 2.0**-20, 7.0, 7.004], 0.004 / 2097),
        # a clock that did not move: the calls are capped at 10^6
        ([3.0, 3.0, 4.0, 5.0], 1.0 / 1_000_000),
    ],
)
def test_sum_seconds_per_call_is_the_clock_difference_over_the_calls(
    ticks: list[float], per_call: float
) -> None:
    packed = pack_sum(_GRID)
    got = sum_seconds_per_call(packed, np.zeros(2), clock=iter(ticks).__next__)
    assert got == pytest.approx(per_call, rel=1e-9, abs=0.0)


def test_an_anova_fit_of_one_input_interpolates_the_function_at_its_nodes() -> None:
    """With one input there are no completions to average over and no pairs: the fit is the
    triangular interpolant of f through its m nodes, exact at the nodes."""
    fit = fit_anova(lambda x: np.cos(3 * x), [0.0], [2.0], 5, 1, completions=4)
    nodes = np.linspace(0.0, 2.0, 5)
    assert fit.pairs == ()
    np.testing.assert_allclose(
        [fit.rule_base([x])[0] for x in nodes], np.cos(3 * nodes), rtol=0, atol=1e-14
    )


def _output_of_another_type(kind: str):  # type: ignore[no-untyped-def]
    """f(x) = (x₀·0.1 + x₁², x₀x₁) returned as float32, or as Python Fractions of its float64
    values; and the same numbers as a float64 array."""

    def values(x: np.ndarray) -> np.ndarray:
        out = np.stack([x[:, 0] * 0.1 + x[:, 1] ** 2, x[:, 0] * x[:, 1]], axis=1)
        return out.astype(np.float32) if kind == "float32" else out

    def other(x: np.ndarray) -> np.ndarray:
        if kind == "float32":
            return values(x)
        return np.array([[Fraction(v) for v in row] for row in values(x)], dtype=object)

    def as_float64(x: np.ndarray) -> np.ndarray:
        return values(x).astype(np.float64)

    return other, as_float64


@pytest.mark.parametrize("kind", ["float32", "fraction"])
def test_a_function_may_return_its_values_in_any_real_type(kind: str) -> None:
    """func's outputs are taken as float64 numbers: a function returning float32 or Python
    Fractions fits exactly as one returning the same numbers as float64 (no float32
    averaging, no object arrays), by the grid and by the ANOVA."""
    other, as_float64 = _output_of_another_type(kind)
    low, high = [0.0, -1.0], [1.0, 1.0]
    x = np.array([[0.3, 0.2], [0.9, -0.7]])
    for fit in (
        lambda f: fit_grid(f, low, high, 4, 2),
        lambda f: fit_anova(f, low, high, 4, 2, completions=8, seed=1).rule_base,
    ):
        np.testing.assert_array_equal(fit(other)(x), fit(as_float64)(x))
    a = fit_anova(other, low, high, 4, 2, completions=8, seed=1)
    b = fit_anova(as_float64, low, high, 4, 2, completions=8, seed=1)
    assert a.importance == b.importance
