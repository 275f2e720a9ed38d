"""Checks of armcontrol.fuzzy that close gaps found by mutation testing (docs/testing.md).

Each error is compared message by message (the argument it names, what was expected, what was
given; a wrong type an :class:`InvalidTypeError`, a wrong value an
:class:`InvalidParameterError`), and each behaviour against an independent truth: a closed
form, a hand-worked example of the documented rule, an invariant (the importance of a pair is
a share, so it does not change when ``f`` is scaled), or the same computation done another way
(a chunked fit against an unchunked one).
"""

from __future__ import annotations

import itertools
import math
import warnings
from collections.abc import Callable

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
    anova_fit_size,
    evenly_spaced_gaussians,
    fit_anova,
    fit_grid,
    gaussian,
    grid_fit_size,
    log_gaussian,
    normalized_gaussian_basis,
    trapezoidal,
    triangular,
)
from armcontrol.fuzzy.kernels import (
    grid_scratch_size,
    pack_grid,
    pack_sum,
    sum_eval,
    sum_scratch_size,
)


def _check_message(call: Callable[[], object], message: str) -> None:
    """``call()`` raises exactly ``message``: an :class:`InvalidTypeError` if the message says
    "of type" or is marked "TYPE: " here, else an :class:`InvalidParameterError`."""
    with pytest.raises((InvalidParameterError, InvalidTypeError)) as info:
        call()
    assert str(info.value) == message.removeprefix("TYPE: ")
    wrong_type = "of type" in message or message.startswith("TYPE: ")
    assert isinstance(info.value, InvalidTypeError) == wrong_type


def _zeros(x: np.ndarray) -> np.ndarray:
    return np.zeros((x.shape[0], 1))


def _tri(centers: list[list[float]], theta: object) -> GridRuleBase:
    return GridRuleBase([np.asarray(c) for c in centers], None, theta, membership="triangular")


# --------------------------------------------------------------------------------------------
# fit sizes: hand-worked from the documented size model
# --------------------------------------------------------------------------------------------


def test_grid_fit_size_is_the_hand_worked_size() -> None:
    """12 rules in chunks of 5 states: the working memory is 5 states of (3p + 3 n_out + 2)
    floats (indices and inputs, a copy, the function's arrays, bookkeeping)."""
    size = grid_fit_size([3, 4], 2, 3, chunk=5)
    assert (size.n_rules, size.n_outputs, size.evaluations) == (12, 3, 12)
    assert size.work_bytes == 5 * (3 * 2 + 3 * 3 + 2) * 8
    assert size.table_bytes == 12 * 3 * 8
    assert size.total_bytes == 12 * 3 * 8 + 5 * 17 * 8
    # a chunk larger than the grid is the grid; an int m is the same for every input
    small = grid_fit_size(2, 3, 1)
    assert (small.n_rules, small.work_bytes) == (8, 8 * (9 + 3 + 2) * 8)
    assert grid_fit_size(1, 3, 1).n_rules == 1  # one set per input is allowed
    for value in (*vars(size).values(), *vars(small).values()):
        assert type(value) is int


def test_grid_fit_size_counts_rules_beyond_int64_exactly() -> None:
    size = grid_fit_size(10, 20, 1)
    assert size.n_rules == size.evaluations == 10**20
    assert size.work_bytes == (1 << 15) * (60 + 3 + 2) * 8  # the default chunk


def test_anova_fit_size_is_the_hand_worked_size() -> None:
    """m = 3 nodes, p = 4 inputs (6 pairs), 2 outputs, S = 64 completions (the default):
    1 + 4·3 + 6·9 = 67 node sets of 64 states; all of them fit in one default chunk."""
    size = anova_fit_size(3, 4, 2)
    assert size.n_rules == 4 * 3 + 6 * 9
    assert (size.n_outputs, size.evaluations) == (2, 67 * 64)
    tables = 67 * 2 * 8 + 64 * 4 * 8  # the g_u of every subset, and the completions
    assert size.work_bytes == 67 * 64 * (3 * 4 + 3 * 2 + 2) * 8 + tables
    # a chunk smaller than S is S; one pair kept of 3
    small = anova_fit_size(2, 3, 1, max_pairs=1, completions=10, chunk=4)
    assert small.n_rules == 3 * 2 + 1 * 4
    assert small.evaluations == 10 * (1 + 6 + 3 * 4)
    assert small.work_bytes == 10 * (9 + 3 + 2) * 8 + (19 * 8 + 10 * 3 * 8)
    # a chunk between S and all the states
    mid = anova_fit_size(2, 2, 1, completions=4, chunk=10)
    assert mid.work_bytes == 10 * (6 + 3 + 2) * 8 + (9 * 8 + 4 * 2 * 8)
    # more pairs asked for than there are: all of them; none: first order only
    assert anova_fit_size(2, 4, 1, max_pairs=100).n_rules == 4 * 2 + 6 * 4
    assert anova_fit_size(2, 4, 1, max_pairs=0).n_rules == 4 * 2
    assert anova_fit_size(2, 5, 1).n_rules == 5 * 2 + 10 * 4
    for value in (*vars(size).values(), *vars(small).values(), *vars(mid).values()):
        assert type(value) is int


# --------------------------------------------------------------------------------------------
# fit errors
# --------------------------------------------------------------------------------------------

_BOX = ([0.0, 0.0], [1.0, 1.0])


def _bad_output(x: np.ndarray) -> np.ndarray:
    return np.zeros((x.shape[0], 3))


def _nan_output(x: np.ndarray) -> np.ndarray:
    return np.full((x.shape[0], 1), np.nan)


FIT_ERRORS = [
    (lambda: grid_fit_size(True, 2, 1), "TYPE: m must be an int or 2 ints, got True"),
    (lambda: grid_fit_size(2.0, 2, 1), "TYPE: m must be an int or 2 ints, got 2.0"),
    (lambda: grid_fit_size([3], 2, 1), "m must be an int or 2 ints (one per input), got [3]"),
    (lambda: grid_fit_size(0, 2, 1), "m must be an integer >= 1, got 0"),
    (lambda: grid_fit_size([3, 0], 2, 1), "m[1] must be an integer >= 1, got 0"),
    (lambda: grid_fit_size(3, 0, 1), "p must be an integer >= 1, got 0"),
    (lambda: grid_fit_size(3, 2, 0), "n_out must be an integer >= 1, got 0"),
    (lambda: grid_fit_size(3, 2, 1, chunk=0), "chunk must be an integer >= 1, got 0"),
    (
        lambda: fit_grid(_zeros, ["a", 0], [1, 1], 2, 1),
        "low must be a number or an array of numbers, got 'a' of type str (in ['a', 0])",
    ),
    (
        lambda: fit_grid(_zeros, [0, 0], [1, None], 2, 1),
        "high must be a number or an array of numbers, got None of type NoneType (in [1, None])",
    ),
    (
        lambda: fit_grid(_zeros, [0, 0], [1, 1, 1], 2, 1),
        "high must have shape (2,), got shape (3,)",
    ),
    (
        lambda: fit_grid(_zeros, [0, 0], [1, 0], 2, 1),
        "high must be > low for every input, got low=[0. 0.], high=[1. 0.]",
    ),
    (lambda: fit_grid(_zeros, *_BOX, 0, 1), "m must be an integer >= 1, got 0"),
    (lambda: fit_grid(_zeros, *_BOX, [2, 0], 1), "m[1] must be an integer >= 1, got 0"),
    (lambda: fit_grid(_zeros, *_BOX, 2, 0), "n_out must be an integer >= 1, got 0"),
    (lambda: fit_grid(_zeros, *_BOX, 2, 1, chunk=0), "chunk must be an integer >= 1, got 0"),
    (
        lambda: fit_grid(_bad_output, *_BOX, 2, 2),
        "func must return shape (4, 2) for 4 states, got (4, 3)",
    ),
    (lambda: fit_grid(_nan_output, *_BOX, 2, 1), "func must return finite values (no NaN or inf)"),
    (lambda: fit_anova(_zeros, *_BOX, 1, 1), "m must be an integer >= 2, got 1"),
    (lambda: fit_anova(_zeros, *_BOX, 2, 0), "n_out must be an integer >= 1, got 0"),
    (
        lambda: fit_anova(_zeros, *_BOX, 2, 1, completions=0),
        "completions must be an integer >= 1, got 0",
    ),
    (lambda: fit_anova(_zeros, *_BOX, 2, 1, chunk=0), "chunk must be an integer >= 1, got 0"),
    (lambda: fit_anova(_zeros, *_BOX, 2, 1, seed=-1), "seed must be an integer >= 0, got -1"),
    (
        lambda: fit_anova(_zeros, *_BOX, 2, 1, max_pairs=-1),
        "max_pairs must be an integer >= 0, got -1",
    ),
    (
        lambda: fit_anova(_zeros, [0, 0], [0, 1], 2, 1),
        "high must be > low for every input, got low=[0. 0.], high=[0. 1.]",
    ),
    (lambda: anova_fit_size(1, 2, 1), "m must be an integer >= 2, got 1"),
    (lambda: anova_fit_size(2, 0, 1), "p must be an integer >= 1, got 0"),
    (lambda: anova_fit_size(2, 2, 0), "n_out must be an integer >= 1, got 0"),
    (lambda: anova_fit_size(2, 2, 1, completions=0), "completions must be an integer >= 1, got 0"),
    (lambda: anova_fit_size(2, 2, 1, chunk=0), "chunk must be an integer >= 1, got 0"),
    (
        lambda: anova_fit_size(2, 2, 1, max_pairs=-1),
        "max_pairs must be an integer >= 0, got -1",
    ),
]


@pytest.mark.parametrize(("call", "message"), FIT_ERRORS)
def test_fit_errors_say_exactly_what_was_expected(call: Callable[[], object], message: str) -> None:
    _check_message(call, message)


def test_the_smallest_fits_are_allowed() -> None:
    """One set per input for a grid (centred on the box), two nodes for an ANOVA fit."""
    grid = fit_grid(lambda x: x[:, :1] + 2 * x[:, 1:], [0.0, 2.0], [1.0, 4.0], 1, 1)
    np.testing.assert_array_equal(grid.rule_centers(), [[0.5, 3.0]])
    np.testing.assert_array_equal(grid.theta, [[6.5]])
    fit = fit_anova(lambda x: x[:, :1] + 2 * x[:, 1:], [0.0, 2.0], [1.0, 4.0], 2, 1)
    assert fit.rule_base.n_rules == 2 * 2 + 4
    nodes = np.array(list(itertools.product([0.0, 1.0], [2.0, 4.0])))
    np.testing.assert_allclose(fit.rule_base(nodes)[:, 0], nodes[:, 0] + 2 * nodes[:, 1])


# --------------------------------------------------------------------------------------------
# fit_grid: defaults and chunks
# --------------------------------------------------------------------------------------------


def test_fit_grid_default_overlap_is_one_half() -> None:
    """Three sets on [0, 1]: spacing 0.5, width 0.5 / (2 sqrt(ln 2)) (crossing at 1/2)."""
    grid = fit_grid(_zeros, [0.0], [1.0], 3, 1)
    np.testing.assert_allclose(grid.widths[0], np.full(3, 0.5 / (2 * math.sqrt(math.log(2)))))
    assert grid.membership == "gaussian"


class _Recorder:
    """A function of the states that records the states of every call."""

    def __init__(self, func: Callable[[np.ndarray], np.ndarray]) -> None:
        self.func = func
        self.calls: list[np.ndarray] = []

    def __call__(self, x: np.ndarray) -> np.ndarray:
        self.calls.append(np.array(x))
        return self.func(x)


def _sum_and_pairs(x: np.ndarray) -> np.ndarray:
    return np.column_stack(
        [np.sin(x[:, 0]) + x[:, 1] * x[:, 2], np.exp(0.3 * x[:, 2]) * x[:, 0] - x[:, 1] ** 2]
    )


def test_fit_grid_calls_the_function_on_chunks_of_states() -> None:
    func = _Recorder(_sum_and_pairs)
    grid = fit_grid(func, [0.0, -1.0, 0.5], [1.0, 1.0, 2.0], [3, 2, 4], 2, chunk=7)
    assert [c.shape[0] for c in func.calls] == [7, 7, 7, 3]  # 24 rules
    np.testing.assert_array_equal(np.concatenate(func.calls), grid.rule_centers())


# --------------------------------------------------------------------------------------------
# fit_anova: completions, chunks, importance
# --------------------------------------------------------------------------------------------

_LOW, _HIGH = [2.0, -1.0, 0.5], [3.0, 0.0, 4.0]


def test_fit_anova_chunks_give_the_same_fit_in_calls_of_at_most_chunk_states() -> None:
    """S = 4 completions and chunk = 10: every call after the first (the completions) holds
    10 // 4 = 2 node states of 4 completions each, so the 3·3 + 3·9 = 36 node states take 18
    calls of 8 states; the fit is the one made in a single call."""
    whole = fit_anova(_sum_and_pairs, _LOW, _HIGH, 3, 2, completions=4, seed=5)
    func = _Recorder(_sum_and_pairs)
    chunked = fit_anova(func, _LOW, _HIGH, 3, 2, completions=4, seed=5, chunk=10)
    assert [c.shape[0] for c in func.calls] == [4] + [8] * 18
    assert chunked.evaluations == whole.evaluations == 4 * (1 + 9 + 27)
    assert chunked.pairs == whole.pairs
    assert chunked.importance == whole.importance
    for (u1, g1), (u2, g2) in zip(chunked.rule_base.terms, whole.rule_base.terms, strict=True):
        assert u1 == u2
        np.testing.assert_array_equal(g1.theta, g2.theta)
    # a chunk smaller than S: one node state (S states) per call
    func = _Recorder(_sum_and_pairs)
    single = fit_anova(func, _LOW, _HIGH, 3, 2, completions=4, seed=5, chunk=1)
    assert [c.shape[0] for c in func.calls] == [4] * 37
    for (_, g1), (_, g2) in zip(single.rule_base.terms, whole.rule_base.terms, strict=True):
        np.testing.assert_array_equal(g1.theta, g2.theta)
    # 3 node states per call: subsets split across calls and calls of one subset
    func = _Recorder(_sum_and_pairs)
    three = fit_anova(func, _LOW, _HIGH, 3, 2, completions=4, seed=5, chunk=13)
    assert [c.shape[0] for c in func.calls] == [4] + [12] * 12
    for (_, g1), (_, g2) in zip(three.rule_base.terms, whole.rule_base.terms, strict=True):
        np.testing.assert_array_equal(g1.theta, g2.theta)


def test_fit_anova_completions_are_in_the_box_and_set_by_the_seed() -> None:
    """The completions are uniform in the box (every state the function sees is in it); the
    default is S = 64 completions drawn with seed 0."""
    func = _Recorder(_sum_and_pairs)
    fit = fit_anova(func, _LOW, _HIGH, 3, 2)
    states = np.concatenate(func.calls)
    assert np.all(states >= _LOW) and np.all(states <= _HIGH)
    completions = func.calls[0]
    assert completions.shape == (64, 3)
    for i in range(3):  # spread over the box, not a corner of it
        assert np.ptp(completions[:, i]) > 0.5 * (_HIGH[i] - _LOW[i])
    assert fit.evaluations == 64 * (1 + 9 + 27)
    zero = fit_anova(_sum_and_pairs, _LOW, _HIGH, 3, 2, seed=0, completions=64)
    one = fit_anova(_sum_and_pairs, _LOW, _HIGH, 3, 2, seed=1, completions=64)
    for (_, g), (_, g0) in zip(fit.rule_base.terms, zero.rule_base.terms, strict=True):
        np.testing.assert_array_equal(g.theta, g0.theta)
    assert not all(
        np.array_equal(g0.theta, g1.theta)
        for (_, g0), (_, g1) in zip(zero.rule_base.terms, one.rule_base.terms, strict=True)
    )


def _importance(func: Callable[[np.ndarray], np.ndarray], n_out: int) -> dict:
    return fit_anova(func, _LOW, _HIGH, 3, n_out, completions=16, seed=3).importance


def test_a_pairs_importance_is_its_largest_share_over_the_outputs() -> None:
    """The share is a ratio to each output's own variance: scaling f does not change it, and
    the importance of a two-output f is the larger of the two outputs' own importances."""
    both = _importance(_sum_and_pairs, 2)
    first = _importance(lambda x: _sum_and_pairs(x)[:, :1], 1)
    second = _importance(lambda x: _sum_and_pairs(x)[:, 1:], 1)
    assert set(both) == {(0, 1), (0, 2), (1, 2)}
    assert any(first[k] > 10 * second[k] for k in both)  # the outputs' shares differ
    assert any(second[k] > 10 * first[k] for k in both)
    for k in both:
        assert both[k] == pytest.approx(max(first[k], second[k]), rel=1e-9)
    for scale in (1e-20, 1e3):
        scaled = _importance(lambda x, s=scale: s * _sum_and_pairs(x), 2)
        for k in both:
            assert scaled[k] == pytest.approx(both[k], rel=1e-9)


def test_every_pair_is_kept_by_default_most_important_first() -> None:
    fit = fit_anova(_sum_and_pairs, _LOW, _HIGH, 3, 2, completions=16, seed=3)
    assert sorted(fit.pairs) == [(0, 1), (0, 2), (1, 2)]
    shares = [fit.importance[k] for k in fit.pairs]
    assert shares == sorted(shares, reverse=True)
    assert fit.rule_base.n_rules == 3 * 3 + 3 * 9


def test_a_constant_function_has_pairs_of_importance_zero() -> None:
    fit = fit_anova(lambda x: np.full((x.shape[0], 2), 4.0), _LOW, _HIGH, 3, 2, completions=8)
    assert fit.importance == {(0, 1): 0.0, (0, 2): 0.0, (1, 2): 0.0}
    nodes = np.array(
        list(itertools.product(*(np.linspace(a, b, 3) for a, b in zip(_LOW, _HIGH, strict=True))))
    )
    np.testing.assert_allclose(fit.rule_base(nodes), 4.0, rtol=1e-15)


def test_the_first_term_carries_the_constant_and_unread_inputs_get_zero_terms() -> None:
    """f = x_0 + 3: f_0 + f_0(x_0) = g_0 = x_0 + 3 is the first term's table, and the components
    of x_1, x_2 and of every pair are zero."""
    fit = fit_anova(lambda x: x[:, :1] + 3.0, _LOW, _HIGH, 3, 1, completions=8, seed=1)
    terms = dict(fit.rule_base.terms)
    np.testing.assert_allclose(terms[(0,)].theta[:, 0], np.linspace(2.0, 3.0, 3) + 3.0, rtol=1e-15)
    for u, grid in terms.items():
        if u != (0,):
            np.testing.assert_allclose(grid.theta, 0.0, atol=1e-14)


# --------------------------------------------------------------------------------------------
# additive rule bases
# --------------------------------------------------------------------------------------------

_G1 = _tri([[0.0, 1.0]], [0.0, 1.0])
_G2 = _tri([[0.0, 1.0], [0.0, 2.0]], np.zeros((2, 2, 2)))

ADDITIVE_ERRORS = [
    (lambda: AdditiveRuleBase(0, [((0,), _G1)]), "n_inputs must be an integer >= 1, got 0"),
    (
        lambda: AdditiveRuleBase(2, None),
        "TYPE: terms must be a sequence of (inputs, GridRuleBase) pairs, got None",
    ),
    (
        lambda: AdditiveRuleBase(2, [5]),
        "TYPE: terms must be a sequence of (inputs, GridRuleBase) pairs, got [5]",
    ),
    (
        lambda: AdditiveRuleBase(2, [((0,), _G1, 3)]),
        f"terms must be a sequence of (inputs, GridRuleBase) pairs, got [((0,), {_G1!r}, 3)]",
    ),
    (lambda: AdditiveRuleBase(2, []), "terms must contain at least one term, got 0"),
    (
        lambda: AdditiveRuleBase(2, [((0.5,), _G1)]),
        "TYPE: terms[0] inputs must be 1 distinct indices in [0, 2) (one per input of its rule "
        "base), got (0.5,)",
    ),
    (
        lambda: AdditiveRuleBase(2, [((True,), _G1)]),
        "TYPE: terms[0] inputs must be 1 distinct indices in [0, 2) (one per input of its rule "
        "base), got (True,)",
    ),
    (
        lambda: AdditiveRuleBase(2, [((0,), _G1), (("1",), _G1)]),
        "TYPE: terms[1] inputs must be 1 distinct indices in [0, 2) (one per input of its rule "
        "base), got ('1',)",
    ),
    (
        lambda: AdditiveRuleBase(2, [((-1,), _G1)]),
        "terms[0] inputs must be 1 distinct indices in [0, 2) (one per input of its rule base), "
        "got (-1,)",
    ),
    (
        lambda: AdditiveRuleBase(3, [((0,), _G1), ((1, 2), _G2)]),
        "terms[1] must have output shape () like terms[0], got (2,)",
    ),
]


@pytest.mark.parametrize(("call", "message"), ADDITIVE_ERRORS)
def test_additive_errors_say_exactly_what_was_expected(
    call: Callable[[], object], message: str
) -> None:
    _check_message(call, message)


# --------------------------------------------------------------------------------------------
# compiled layouts and their scratch
# --------------------------------------------------------------------------------------------


def test_packed_layouts_of_scalar_grids_are_the_documented_vectors() -> None:
    """[p, n_out, m_1 … m_p, centres, widths, consequents]: a scalar system has n_out = 1."""
    theta = np.arange(6.0).reshape(2, 3)
    gauss = GridRuleBase([[0.0, 1.0], [-1.0, 0.0, 2.0]], [[0.5, 0.7], [1.0, 1.5, 2.0]], theta)
    want = [2, 1, 2, 3, 0, 1, -1, 0, 2, 0.5, 0.7, 1, 1.5, 2, *range(6)]
    np.testing.assert_array_equal(pack_grid(gauss), want)
    tri = _tri([[0.0, 1.0], [-1.0, 0.0, 2.0]], theta)
    # the sum layout: [T, n_out, p, then kind (1 triangular), p_t, L_t, inputs, grid]
    grid_part = [2, 1, 2, 3, 0, 1, -1, 0, 2, *range(6)]
    want_sum = [1, 1, 2, 1, 2, len(grid_part), 0, 1, *grid_part]
    np.testing.assert_array_equal(pack_sum(tri), want_sum)
    assert pack_sum(gauss)[:6].tolist() == [1, 1, 2, 0, 2, len(want)]


def test_scratch_sizes_are_the_hand_worked_floats() -> None:
    """A Gaussian grid needs its memberships (Σ m) and its first contraction (R n_out / m_1); a
    triangular term 2 p_t; a sum p + n_out more for the gathered inputs and a term's output."""
    assert grid_scratch_size(np.empty(0)) == 0
    assert sum_scratch_size(np.empty(0)) == 0
    theta = np.zeros((2, 3, 4))
    gauss = GridRuleBase([[0.0, 1.0], [0.0, 1.0, 2.0]], [[1.0, 1.0], [1.0, 1.0, 1.0]], theta)
    assert grid_scratch_size(pack_grid(gauss)) == 5 + 6 * 4 // 2
    one = GridRuleBase([[0.0, 1.0, 2.0]], [[1.0, 1.0, 1.0]], np.zeros((3, 2)))
    assert grid_scratch_size(pack_grid(one)) == 3 + 3 * 2 // 3
    added = AdditiveRuleBase(
        3,
        [
            ((1,), _tri([[0.0, 1.0, 2.0, 3.0]], np.zeros((4, 4)))),
            ((0, 2), gauss),
        ],
    )
    assert sum_scratch_size(pack_sum(added)) == 3 + 4 + (5 + 6 * 4 // 2)
    tri = _tri([[0.0, 1.0, 2.0]] * 3, np.zeros((3, 3, 3)))
    assert sum_scratch_size(pack_sum(tri)) == 3 + 1 + 2 * 3
    mixed = AdditiveRuleBase(
        4,
        [
            ((3,), _tri([[0.0, 1.0]], np.zeros(2))),
            ((0, 1, 2), tri),
            ((2, 3), _tri([[0.0, 1.0], [0.0, 1.0]], np.zeros((2, 2)))),
        ],
    )
    assert sum_scratch_size(pack_sum(mixed)) == 4 + 1 + 2 * 3
    packed = pack_sum(mixed)
    out = np.empty(1)
    for x in np.random.default_rng(1).uniform(-0.5, 2.5, size=(5, 4)):
        sum_eval(packed, x, out, np.empty(sum_scratch_size(packed)))
        assert out[0] == pytest.approx(float(mixed(x)), abs=1e-12)


def test_compiled_layout_errors_say_exactly_what_was_expected() -> None:
    tri = _tri([[0.0, 1.0]], [0.0, 1.0])
    _check_message(
        lambda: pack_grid(tri),
        "rule_base must have Gaussian sets for pack_grid, got triangular ones; use pack_sum",
    )
    with pytest.raises(InvalidTypeError) as info:
        pack_sum("grid")  # type: ignore[arg-type]
    assert str(info.value) == "rule_base must be a GridRuleBase or an AdditiveRuleBase, got str"


# --------------------------------------------------------------------------------------------
# rule bases: errors
# --------------------------------------------------------------------------------------------

_GRID = GridRuleBase([[0.0, 1.0], [0.0, 1.0, 2.0]], [[1.0, 1.0], [1.0, 1.0, 1.0]], np.zeros((2, 3)))
_HAT = TriangularMF(0.0, 1.0, 2.0)
_ONE_RULE = RuleBase([[_HAT]], [0.0])
_NO_FIRE = (
    "x must activate at least one rule (all firing strengths are exactly 0 outside the "
    "supports of the sets), got x = "
)

RULE_BASE_ERRORS = [
    (
        lambda: normalized_gaussian_basis([np.nan, 1.0], np.zeros((2, 3)), np.ones((2, 3))),
        "x must be finite (no NaN or inf), got [nan  1.]",
    ),
    (
        lambda: normalized_gaussian_basis(["a", 1.0], np.zeros((2, 3)), np.ones((2, 3))),
        "x must be a number or an array of numbers, got 'a' of type str (in ['a', 1.0])",
    ),
    (
        lambda: normalized_gaussian_basis([0.0, 1.0], [[0.0, np.inf]], np.ones((2, 2))),
        "centers must be finite (no NaN or inf), got [[ 0. inf]]",
    ),
    (
        lambda: normalized_gaussian_basis([0.0, 1.0], "c", np.ones((2, 2))),
        "centers must be a number or an array of numbers, got 'c' of type str",
    ),
    (
        lambda: normalized_gaussian_basis([0.0, 1.0], np.zeros((2, 2)), [[1.0, 0.0]]),
        "widths must be > 0 everywhere, got [[1. 0.]]",
    ),
    (
        lambda: normalized_gaussian_basis([0.0, 1.0], np.zeros((2, 2)), "w"),
        "widths must be a number or an array of numbers, got 'w' of type str",
    ),
    (
        lambda: normalized_gaussian_basis([0.0, 1.0], np.zeros((3, 2)), np.ones((2, 2))),
        "centers and widths must have shape (n, M) matching x of shape (n,), got x(2,), "
        "centers(3, 2), widths(2, 2)",
    ),
    (
        lambda: normalized_gaussian_basis([0.0, 1.0], np.zeros((2, 2)), np.ones((3, 2))),
        "centers and widths must have shape (n, M) matching x of shape (n,), got x(2,), "
        "centers(2, 2), widths(3, 2)",
    ),
    (
        lambda: normalized_gaussian_basis([0.0, 1.0], np.zeros((2, 0)), np.ones((2, 0))),
        "centers must have a non-empty last (set) axis, got shape (2, 0)",
    ),
    (
        lambda: normalized_gaussian_basis(np.zeros((2, 2)), np.zeros((2, 0)), np.ones((2, 0))),
        "centers must have a non-empty last (set) axis, got shape (2, 0)",
    ),
    (
        lambda: GridRuleBase.evenly_spaced([0], [1], 2, membership="bell"),
        "membership must be one of ['gaussian', 'triangular'], got 'bell'",
    ),
    (
        lambda: GridRuleBase.evenly_spaced(["a"], [1], 2),
        "low must be a number or an array of numbers, got 'a' of type str (in ['a'])",
    ),
    (
        lambda: GridRuleBase.evenly_spaced([0], ["b"], 2),
        "high must be a number or an array of numbers, got 'b' of type str (in ['b'])",
    ),
    (
        lambda: GridRuleBase.evenly_spaced([0], [1, 2], 2),
        "high must have shape (1,), got shape (2,)",
    ),
    (
        lambda: GridRuleBase.evenly_spaced([0, 0], [1, 1], [2]),
        "m must be an int or have one entry per input (2), got [2]",
    ),
    (
        lambda: GridRuleBase.evenly_spaced([0, 0], [1, 1], 2.5),
        "TYPE: m must be an int or have one entry per input (2), got 2.5",
    ),
    (
        lambda: GridRuleBase.evenly_spaced([0], [1], 1, membership="triangular"),
        "m must be an integer >= 2, got 1",
    ),
    (
        lambda: GridRuleBase.evenly_spaced([0, 0], [1, 1], [3, 1], membership="triangular"),
        "m[1] must be an integer >= 2, got 1",
    ),
    (
        lambda: GridRuleBase.evenly_spaced([0, 0], [1, 0], 3, membership="triangular"),
        "high must be > low for every input, got [0. 0.], [1. 0.]",
    ),
    (
        lambda: _GRID.with_consequents("a"),
        "theta must be a number or an array of numbers, got 'a' of type str",
    ),
    (
        lambda: _GRID.with_consequents(np.zeros(5)),
        "theta must have shape (2, 3) or (2, 3, n_out) (or flattened (6,) / (6, n_out)), got "
        "shape (5,)",
    ),
    (
        lambda: _ONE_RULE.with_consequents("a"),
        "theta must be a number or an array of numbers, got 'a' of type str",
    ),
    (
        lambda: _ONE_RULE.with_consequents(np.zeros((1, 1, 1))),
        "theta must have shape (1,) or (1, n_out), got shape (1, 1, 1)",
    ),
    (
        lambda: _ONE_RULE.with_consequents(np.zeros(2)),
        "theta must have shape (1,) or (1, n_out), got shape (2,)",
    ),
    (
        lambda: _ONE_RULE.with_consequents(np.zeros((1, 0))),
        "theta must have shape (1,) or (1, n_out), got shape (1, 0)",
    ),
    (
        lambda: RuleBase([[_HAT]], [0.0], no_fire="nan"),
        "no_fire must be one of ['raise', 'zero'], got 'nan'",
    ),
    (
        lambda: RuleBase(5, [0.0]),  # type: ignore[arg-type]
        "TYPE: antecedents must be a sequence of rules, each a sequence of membership "
        "functions or None, got 5",
    ),
    (lambda: RuleBase([], [0.0]), "antecedents must contain at least one rule, got 0"),
    (lambda: RuleBase([[]], [0.0]), "antecedents[0] must have at least one input, got 0"),
    (
        lambda: RuleBase([[_HAT]], [np.inf]),
        "consequents must be finite (no NaN or inf), got [inf]",
    ),
    (
        lambda: RuleBase([[_HAT]], ["a"]),
        "consequents must be a number or an array of numbers, got 'a' of type str (in ['a'])",
    ),
    (
        lambda: _ONE_RULE([[5.0], [6.0]]),
        _NO_FIRE + "[[5.0], [6.0]]; use no_fire='zero' to return 0 instead",
    ),
    (
        lambda: _ONE_RULE([[5.0], [6.0], [7.0]]),
        _NO_FIRE + "[[5.0], [6.0], [7.0]]; use no_fire='zero' to return 0 instead",
    ),
    (
        lambda: _ONE_RULE([[5.0], [1.0], [6.0], [7.0], [8.0]]),
        _NO_FIRE + "[[5.0], [6.0], [7.0]] ...; use no_fire='zero' to return 0 instead",
    ),
]


@pytest.mark.parametrize(("call", "message"), RULE_BASE_ERRORS)
def test_rule_base_errors_say_exactly_what_was_expected(
    call: Callable[[], object], message: str
) -> None:
    _check_message(call, message)


_OWNED = "consequents must be a C-contiguous float64 array of shape (2,) + (n_out,), got "


@pytest.mark.parametrize(
    ("consequents", "message"),
    [
        ([[0.0], [1.0]], _OWNED + "[[0.0], [1.0]]"),
        (np.zeros((2, 1), dtype=np.float32), _OWNED + "(2, 1)"),
        (np.zeros(2), _OWNED + "(2,)"),
        (np.zeros((3, 1)), _OWNED + "(3, 1)"),
        (np.zeros((2, 0)), _OWNED + "(2, 0)"),
        (np.zeros((2, 3), order="F"), _OWNED + "(2, 3)"),
        (np.array([[0.0], [np.nan]]), "consequents must be finite (no NaN or inf)"),
    ],
)
def test_an_owned_table_is_checked(consequents: object, message: str) -> None:
    """The table a fit hands over must already be what the constructor would make of it."""
    _check_message(
        lambda: GridRuleBase._from_owned([[0.0, 1.0]], None, consequents, "triangular"), message
    )


def test_an_owned_table_is_used_in_place_and_made_read_only() -> None:
    table = np.arange(12.0).reshape(2, 3, 2)
    grid = GridRuleBase._from_owned(
        [[0.0, 1.0], [0.0, 1.0, 2.0]], [[1.0, 1.0], [1.0, 1.0, 1.0]], table, "gaussian"
    )
    assert grid.consequents is table
    assert not table.flags.writeable
    assert grid.output_shape == (2,)
    _check_message(
        lambda: GridRuleBase._from_owned(
            [[0.0, 1.0], [0.0, 1.0, 2.0]], None, np.zeros((2, 3, 0)), "triangular"
        ),
        "consequents must be a C-contiguous float64 array of shape (2, 3) + (n_out,), got "
        "(2, 3, 0)",
    )


# --------------------------------------------------------------------------------------------
# rule bases: behaviour
# --------------------------------------------------------------------------------------------


def _gauss(x: np.ndarray, c: np.ndarray, w: np.ndarray) -> np.ndarray:
    return np.exp(-(((x - c) / w) ** 2))


def test_normalized_basis_of_any_shape_is_the_closed_form() -> None:
    """eq 54 written out, for a batch of rows (x of shape (B, n)), a scalar x against one row
    of sets, and a single set (the basis is 1)."""
    rng = np.random.default_rng(4)
    x = rng.uniform(-2, 2, size=(4, 3))
    c = np.sort(rng.uniform(-2, 2, size=(3, 5)), axis=1)
    w = rng.uniform(0.4, 1.5, size=(3, 5))
    mu = _gauss(x[..., None], c, w)
    np.testing.assert_allclose(
        normalized_gaussian_basis(x, c, w), mu / mu.sum(axis=-1, keepdims=True), rtol=1e-12
    )
    mu = _gauss(0.3, np.array([0.0, 1.0]), np.array([1.0, 0.5]))
    np.testing.assert_allclose(
        normalized_gaussian_basis(0.3, [0.0, 1.0], [1.0, 0.5]), mu / mu.sum(), rtol=1e-12
    )
    np.testing.assert_array_equal(normalized_gaussian_basis([0.3, 9.0], [[0.0]], [[1.0]]), 1.0)


def test_far_inputs_give_no_overflow_warning() -> None:
    """Far outside every set the memberships underflow and their squares overflow; the
    validated functions say nothing and stay finite."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        basis = normalized_gaussian_basis([1e200, -1e300], np.zeros((2, 3)), np.ones((2, 3)))
        assert np.all(np.isfinite(basis))
        assert np.all(np.isfinite(_GRID.with_consequents(np.ones(6))([1e200, -1e300])))


def test_evenly_spaced_grids_take_the_given_consequents() -> None:
    theta = np.arange(6.0).reshape(2, 3)
    tri = GridRuleBase.evenly_spaced(
        [0.0, 1.0], [1.0, 2.0], [2, 3], consequents=theta, membership="triangular"
    )
    np.testing.assert_array_equal(tri.consequents, theta)
    np.testing.assert_array_equal(tri(tri.rule_centers()), theta.ravel())  # exact at centres
    gauss = GridRuleBase.evenly_spaced([0.0, 1.0], [1.0, 2.0], [2, 3], consequents=theta)
    np.testing.assert_array_equal(gauss.consequents, theta)
    assert GridRuleBase.evenly_spaced([0.0], [1.0], 2, membership="triangular").n_rules == 2


def test_rule_base_with_consequents_of_one_output() -> None:
    base = RuleBase([[_HAT], [TriangularMF(1.0, 2.0, 3.0)]], [0.0, 1.0])
    new = base.with_consequents([[2.0], [4.0]])
    assert new.output_shape == (1,)
    np.testing.assert_allclose(new([1.5]), [3.0])
    np.testing.assert_allclose(new([[1.5], [1.0]]), [[3.0], [2.0]])
    three = base.with_consequents(np.arange(6.0).reshape(2, 3))
    assert three.output_shape == (3,)
    np.testing.assert_allclose(three([1.5]), [1.5, 2.5, 3.5])


def _brute_force(rules: list, theta: np.ndarray, x: np.ndarray) -> np.ndarray:
    w = np.array(
        [
            np.prod([1.0 if s is None else float(s(v)) for s, v in zip(r, x, strict=True)])
            for r in rules
        ]
    )
    return w / w.sum()


def test_inputs_that_every_rule_ignores_or_that_one_set_covers() -> None:
    """Input 0 is "don't care" in every rule (the inputs after it still count); input 2 has
    a single set, used by one rule only."""
    a, b = GaussianMF(0.0, 1.0), GaussianMF(1.0, 0.5)
    only = TrapezoidalMF(-1.0, 0.0, 0.5, 2.0)
    rules = [[None, a, only], [None, b, None], [None, a, None]]
    theta = np.array([1.0, -2.0, 5.0])
    base = RuleBase(rules, theta)
    for x in ([0.0, 0.2, 1.2], [3.0, 0.9, 0.1], [0.0, -0.4, 5.0]):
        zeta = _brute_force(rules, theta, np.array(x))
        np.testing.assert_allclose(base.firing_strengths(x), zeta, rtol=1e-12)
        assert float(base(x)) == pytest.approx(float(zeta @ theta), rel=1e-12)


# --------------------------------------------------------------------------------------------
# membership functions
# --------------------------------------------------------------------------------------------


def test_memberships_far_out_and_log_memberships_outside_the_support_warn_nothing() -> None:
    """+-1e200 is far outside a Gaussian (its square overflows), 1.7e308 outside a ramp (the
    ramp overflows); the log-membership outside a compact support is -inf. All silently."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        np.testing.assert_array_equal(gaussian([1e200, -1e200], 0.0, 1.0), [0.0, 0.0])
        np.testing.assert_array_equal(log_gaussian([1e200], 0.0, 1.0), [-1e300])
        np.testing.assert_array_equal(GaussianMF(0.0, 1.0).log_membership(1e200), -1e300)
        big = [1.7e308, -1.7e308]
        np.testing.assert_array_equal(triangular(big, -1e308, 0.0, 1e308), [0.0, 0.0])
        np.testing.assert_array_equal(trapezoidal(big, -1e308, 0.0, 1.0, 1e308), [0.0, 0.0])
        np.testing.assert_array_equal(TriangularMF(0.0, 1.0, 2.0).log_membership(3.0), -np.inf)
        np.testing.assert_array_equal(
            TrapezoidalMF(0.0, 1.0, 2.0, 3.0).log_membership([-1.0, 1.5]), [-np.inf, 0.0]
        )


def test_a_single_gaussian_set_crosses_overlap_at_both_bounds() -> None:
    """m = 1 on [1, 3]: centred at 2 with h = high - low = 2, so exp(-(1 / delta)^2) = overlap
    at 1 and 3."""
    centers, widths = evenly_spaced_gaussians(1.0, 3.0, 1, overlap=0.3)
    np.testing.assert_array_equal(centers, [2.0])
    np.testing.assert_allclose(widths, [2.0 / (2.0 * math.sqrt(math.log(1 / 0.3)))], rtol=1e-15)
    np.testing.assert_allclose(gaussian([1.0, 3.0], centers, widths), [0.3, 0.3], rtol=1e-12)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (
            lambda: evenly_spaced_gaussians(1.0, 1.0, 3),
            "high must be > low, got low=1.0, high=1.0",
        ),
        (
            lambda: evenly_spaced_gaussians(0.0, 1.0, 3, overlap=0.0),
            "overlap must be in the open interval (0, 1), got 0.0",
        ),
        (lambda: evenly_spaced_gaussians(0.0, 1.0, 0), "m must be an integer >= 1, got 0"),
    ],
)
def test_evenly_spaced_gaussians_refuse_the_closed_ends(
    call: Callable[[], object], message: str
) -> None:
    _check_message(call, message)
