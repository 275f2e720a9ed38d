"""Tests of armcontrol.fuzzy (membership functions and zero-order TSK rule bases).

The rule bases are cross-checked against the independent library simpful (Sugeno inference
with the product t-norm), against explicit slow loops over rules written here, and against
each other (GridRuleBase vs RuleBase).
"""

from __future__ import annotations

import contextlib
import io
import itertools

import numpy as np
import pytest
from scipy.interpolate import RegularGridInterpolator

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
    grid_eval,
    grid_scratch_size,
    pack_grid,
    pack_sum,
    sum_eval,
    sum_scratch_size,
    sum_seconds_per_call,
)

EPS = np.finfo(float).eps


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------


def random_grid(
    rng: np.random.Generator, p: int, ms: list[int], n_out: int | None = None
) -> GridRuleBase:
    centers = [np.sort(rng.uniform(-2.0, 2.0, m)) for m in ms]
    widths = [rng.uniform(0.3, 1.5, m) for m in ms]
    shape = tuple(ms) if n_out is None else (*ms, n_out)
    return GridRuleBase(centers, widths, rng.normal(size=shape))


def brute_force_zeta(grid: GridRuleBase, x: np.ndarray) -> np.ndarray:
    """Explicit product-and-normalise over all rules (eq 45), C order of the grid."""
    strengths = []
    for idx in itertools.product(*(range(m) for m in grid.grid_shape)):
        w = 1.0
        for i, j in enumerate(idx):
            c, d = grid.centers[i][j], grid.widths[i][j]
            w *= np.exp(-(((x[i] - c) / d) ** 2))
        strengths.append(w)
    s = np.array(strengths)
    return s / s.sum()


def brute_force_rulebase(antecedents, theta, x):
    """Explicit loop over rules for a general rule base (None = don't care)."""
    w = np.array(
        [
            np.prod([1.0 if s is None else float(s(xi)) for s, xi in zip(rule, x, strict=True)])
            for rule in antecedents
        ]
    )
    return w / w.sum(), (w / w.sum()) @ np.asarray(theta)


GRID_CASES = [(2, [2, 3]), (2, [4, 4]), (3, [2, 3, 4]), (3, [3, 2, 2]), (3, [4, 4, 3])]


# --------------------------------------------------------------------------------------------
# cross-check with simpful
# --------------------------------------------------------------------------------------------

simpful = pytest.importorskip("simpful")


def _quiet():
    # simpful prints (" * Detected Sugeno model type", banner, warnings) on stdout.
    return contextlib.redirect_stdout(io.StringIO())


def _and_chain(clauses: list[str]) -> str:
    # fully parenthesised binary AND chain, which simpful's recursive parser always accepts
    expr = clauses[0]
    for c in clauses[1:]:
        expr = f"({expr} AND {c})"
    return expr


def simpful_from_grid(grid: GridRuleBase):
    """Same system in simpful: Gaussian sets with sigma = delta / sqrt(2), product AND."""
    with _quiet():
        fs = simpful.FuzzySystem(operators=["AND_PRODUCT"], show_banner=False, verbose=False)
        for i, (cs, ws) in enumerate(zip(grid.centers, grid.widths, strict=True)):
            sets = [
                # simpful: exp(-(x - mu)^2 / (2 sigma^2)); paper eq 40: exp(-((x - c) / d)^2)
                simpful.GaussianFuzzySet(mu=float(c), sigma=float(d) / np.sqrt(2.0), term=f"s{j}")
                for j, (c, d) in enumerate(zip(cs, ws, strict=True))
            ]
            fs.add_linguistic_variable(f"x{i}", simpful.LinguisticVariable(sets, concept=f"x{i}"))
        theta = grid.theta.reshape(grid.n_rules, -1)
        rules = []
        for l_idx, idx in enumerate(itertools.product(*(range(m) for m in grid.grid_shape))):
            ant = _and_chain([f"(x{i} IS s{j})" for i, j in enumerate(idx)])
            for k in range(theta.shape[1]):
                rules.append(f"IF {ant} THEN (y{k} IS r{l_idx}_{k})")
                # repr() round-trips a float exactly through simpful's eval()
                fs.set_output_function(f"r{l_idx}_{k}", repr(float(theta[l_idx, k])))
        fs.add_rules(rules)
    return fs, theta.shape[1]


def simpful_eval(fs, n_out: int, x: np.ndarray) -> np.ndarray:
    with _quiet():
        for i, xi in enumerate(x):
            fs.set_variable(f"x{i}", float(xi))
        res = fs.Sugeno_inference([f"y{k}" for k in range(n_out)])
    return np.array([float(res[f"y{k}"]) for k in range(n_out)])


def test_simpful_uses_product_and_and_eq40_gaussian_conversion():
    """Guard the assumptions of the cross-check on simpful's own definitions."""
    from simpful import rule_parsing

    assert rule_parsing.AND_p(0.3, 0.7) == 0.3 * 0.7
    f = rule_parsing.Functional("AND", "a", "b", operators=["AND_PRODUCT"])
    assert f._fun == "AND_p"
    delta = 0.7
    s = simpful.GaussianFuzzySet(mu=0.2, sigma=delta / np.sqrt(2.0), term="t")
    for x in (-1.0, 0.2, 0.55, 2.0):
        assert s.get_value(x) == pytest.approx(np.exp(-(((x - 0.2) / delta) ** 2)), rel=1e-14)


@pytest.mark.parametrize("n_out", [None, 2])
@pytest.mark.parametrize("case", range(len(GRID_CASES)))
def test_grid_matches_simpful_sugeno(case, n_out):
    """Agreement with simpful to 1e-12 relative to max|theta|.

    Both compute the same float64 formula; the differences are rounding only: simpful uses
    (x - mu)^2 / (2 sigma^2) with sigma = delta / sqrt(2) (a few ulp off ((x - c) / d)^2), sums
    num/den rule by rule, while GridRuleBase normalises per input after subtracting the maximal
    log-membership and contracts tensors.  A relative error of k ulp in a log-membership of
    magnitude L changes the firing strength by ~k * eps * L; with |x| <= 3, centres in [-2, 2]
    and widths >= 0.3 the dominant rules have L of order 10-300 and there are <= 64 rules, so
    the expected discrepancy is ~1e-13 at worst (observed ~1e-15).  1e-12 is therefore far
    tighter than the 1e-9 asked for, yet not at the mercy of summation order.
    """
    p, ms = GRID_CASES[case]
    rng = np.random.default_rng(100 + case)
    grid = random_grid(rng, p, ms, n_out)
    fs, k = simpful_from_grid(grid)
    scale = np.abs(grid.consequents).max()
    xs = rng.uniform(-3.0, 3.0, size=(15, p))
    ours = grid(xs).reshape(len(xs), k)
    for x, y in zip(xs, ours, strict=True):
        ref = simpful_eval(fs, k, x)
        np.testing.assert_allclose(y, ref, rtol=0, atol=1e-12 * scale)


def test_sparse_rulebase_with_triangles_matches_simpful():
    """A sparse RuleBase (mixed set types, don't-care inputs) against simpful."""
    rng = np.random.default_rng(7)
    sets_x0 = {
        "a": TriangularMF(-2.0, -1.0, 0.5),
        "b": TrapezoidalMF(-1.0, 0.0, 0.5, 2.0),
        "c": GaussianMF(1.0, 0.8),
    }
    sets_x1 = {"a": TriangularMF(-1.5, 0.0, 1.5), "b": GaussianMF(-0.5, 1.2)}
    rules = [("a", "a"), ("a", "b"), ("b", None), ("c", "a"), (None, "b"), ("c", "b")]
    theta = rng.normal(size=len(rules))
    antecedents = [
        [None if r0 is None else sets_x0[r0], None if r1 is None else sets_x1[r1]]
        for r0, r1 in rules
    ]
    rb = RuleBase(antecedents, theta)

    def simpful_set(name, s):
        if isinstance(s, GaussianMF):
            return simpful.GaussianFuzzySet(mu=s.center, sigma=s.width / np.sqrt(2.0), term=name)
        if isinstance(s, TriangularMF):
            return simpful.TriangleFuzzySet(s.a, s.b, s.c, term=name)
        return simpful.TrapezoidFuzzySet(s.a, s.b, s.c, s.d, term=name)

    with _quiet():
        fs = simpful.FuzzySystem(operators=["AND_PRODUCT"], show_banner=False, verbose=False)
        for var, sets in (("x0", sets_x0), ("x1", sets_x1)):
            lv = simpful.LinguisticVariable([simpful_set(n, s) for n, s in sets.items()])
            fs.add_linguistic_variable(var, lv)
        text = []
        for l_idx, (r0, r1) in enumerate(rules):
            clauses = [f"(x{i} IS {t})" for i, t in enumerate((r0, r1)) if t is not None]
            text.append(f"IF {_and_chain(clauses)} THEN (y IS r{l_idx})")
            fs.set_output_function(f"r{l_idx}", repr(float(theta[l_idx])))
        fs.add_rules(text)
    for x in rng.uniform(-2.0, 2.0, size=(25, 2)):
        with _quiet():
            fs.set_variable("x0", float(x[0]))
            fs.set_variable("x1", float(x[1]))
            ref = fs.Sugeno_inference(["y"])["y"]
        # triangles/trapezoids: simpful computes (x - a) * (1 / (b - a)), we (x - a) / (b - a)
        assert float(rb(x)) == pytest.approx(ref, rel=0, abs=1e-12 * np.abs(theta).max())


# --------------------------------------------------------------------------------------------
# grid rule base
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("p, ms", GRID_CASES)
def test_grid_zeta_is_partition_of_unity_and_matches_brute_force(p, ms):
    rng = np.random.default_rng(sum(ms))
    grid = random_grid(rng, p, ms)
    assert grid.n_rules == int(np.prod(ms)) and grid.n_inputs == p
    xs = rng.uniform(-3.0, 3.0, size=(10, p))
    z = grid.firing_strengths(xs)
    assert z.shape == (10, grid.n_rules)
    assert np.all(z >= 0)
    np.testing.assert_allclose(z.sum(axis=1), 1.0, rtol=0, atol=1e-14)
    for x, zx in zip(xs, z, strict=True):
        np.testing.assert_allclose(zx, brute_force_zeta(grid, x), rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(grid.firing_strengths(x), zx, rtol=0, atol=0)
    # f = theta^T zeta (eq 44)
    np.testing.assert_allclose(grid(xs), z @ grid.theta, rtol=1e-12, atol=1e-13)


def test_rule_centers_follow_firing_strength_order():
    grid = GridRuleBase([[-1.0, 0.0, 1.0], [-2.0, 2.0]], [0.3, 0.3], np.zeros((3, 2)))
    rc = grid.rule_centers()
    assert rc.shape == (6, 2)
    np.testing.assert_array_equal(rc[1], [-1.0, 2.0])  # last input varies fastest
    # at a rule centre with narrow sets that rule dominates
    for l_idx, c in enumerate(rc):
        assert np.argmax(grid.firing_strengths(c)) == l_idx


@pytest.mark.parametrize("n_out", [None, 3])
def test_rulebase_with_grid_rules_equals_grid(n_out):
    rng = np.random.default_rng(3)
    grid = random_grid(rng, 3, [3, 2, 4], n_out)
    sets = [
        [GaussianMF(c, w) for c, w in zip(cs, ws, strict=True)]
        for cs, ws in zip(grid.centers, grid.widths, strict=True)
    ]
    antecedents = [list(rule) for rule in itertools.product(*sets)]
    rb = RuleBase(antecedents, grid.theta)
    assert rb.n_rules == grid.n_rules and rb.output_shape == grid.output_shape
    xs = rng.uniform(-3.0, 3.0, size=(20, 3))
    np.testing.assert_allclose(rb(xs), grid(xs), rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(rb.firing_strengths(xs), grid.firing_strengths(xs), atol=1e-14)
    np.testing.assert_allclose(grid.to_rule_base()(xs), grid(xs), rtol=1e-12, atol=1e-13)


@pytest.mark.parametrize("n_out", [None, 2])
def test_batch_equals_row_by_row(n_out):
    rng = np.random.default_rng(11)
    grid = random_grid(rng, 2, [3, 4], n_out)
    rb = grid.to_rule_base()
    xs = rng.uniform(-2.5, 2.5, size=(9, 2))
    for sysm in (grid, rb):
        batch = sysm(xs)
        out = () if n_out is None else (n_out,)
        assert batch.shape == (9, *out)
        rows = np.array([sysm(x) for x in xs])
        np.testing.assert_allclose(batch, rows, rtol=1e-13, atol=1e-14)
        single = sysm(xs[0])
        assert np.shape(single) == out
        # arbitrary leading shape
        assert sysm(xs[:6].reshape(2, 3, 2)).shape == (2, 3, *out)
        np.testing.assert_allclose(sysm(xs[:6].reshape(2, 3, 2)).reshape(6, *out), batch[:6])


def test_single_input_grid_accepts_scalar_and_matches_eq54():
    c, w = evenly_spaced_gaussians(-1.0, 1.0, 5)
    theta = np.arange(5.0)
    grid = GridRuleBase([c], [w], theta)
    zeta = normalized_gaussian_basis(np.array([0.3]), c[None, :], w[None, :])[0]
    assert float(grid(0.3)) == pytest.approx(zeta @ theta, rel=1e-14)
    np.testing.assert_allclose(grid.firing_strengths([0.3]), zeta, rtol=1e-14)


def test_with_consequents_returns_new_system():
    rng = np.random.default_rng(5)
    grid = random_grid(rng, 2, [3, 3])
    old = grid.consequents.copy()
    theta = rng.normal(size=(9, 2))
    g2 = grid.with_consequents(theta)
    assert g2 is not grid and g2.output_shape == (2,)
    assert g2.consequents.shape == (3, 3, 2)
    np.testing.assert_array_equal(grid.consequents, old)
    x = np.array([0.1, -0.4])
    np.testing.assert_allclose(g2(x), grid.firing_strengths(x) @ theta, rtol=1e-13)
    assert grid.with_consequents(np.ones((3, 3)))(x) == pytest.approx(1.0, abs=1e-14)
    with pytest.raises(ValueError):
        grid.consequents[0, 0] = 1.0  # read-only


def test_far_out_inputs_give_nearest_set_consequent():
    # equal widths per input: far out, the nearest centre dominates
    centers = [np.array([-1.0, 0.0, 1.0]), np.array([-2.0, 0.0, 2.0, 4.0])]
    widths = [np.full(3, 0.1), np.full(4, 0.5)]
    theta = np.arange(12.0).reshape(3, 4) - 5.0
    grid = GridRuleBase(centers, widths, theta)
    x_far = np.array([[60.0, -80.0], [-1e6, 1e6], [1e3, -1e5], [0.01, 300.0]])
    # naive evaluation really underflows to 0/0 at these points
    assert np.all(gaussian(x_far[:3, :1], centers[0], widths[0]) == 0.0)
    expected = np.array([theta[2, 0], theta[0, 3], theta[2, 0], theta[1, 3]])
    for sysm in (grid, grid.to_rule_base()):
        y = sysm(x_far)
        assert np.all(np.isfinite(y))
        np.testing.assert_allclose(y, expected, rtol=0, atol=1e-12)
        z = sysm.firing_strengths(x_far)
        assert np.all(np.isfinite(z))
        np.testing.assert_allclose(z.sum(axis=1), 1.0, atol=1e-14)
        # beyond float resolution (x - c rounds alike, or z^2 would overflow): still finite
        huge = sysm(np.array([[1e200, -1e300], [1e150, 1e308]]))
        assert np.all(np.isfinite(huge))
        assert np.all((huge >= theta.min()) & (huge <= theta.max()))


def test_evenly_spaced_constructor_and_partition():
    grid = GridRuleBase.evenly_spaced([-1.0, 0.0], [1.0, 2.0], [3, 5], overlap=0.5)
    assert grid.grid_shape == (3, 5) and grid.output_shape == ()
    np.testing.assert_allclose(grid.centers[1], np.linspace(0.0, 2.0, 5))
    assert float(grid([0.2, 0.3])) == 0.0


# --------------------------------------------------------------------------------------------
# general rule base specifics
# --------------------------------------------------------------------------------------------


def test_sparse_rulebase_matches_explicit_loop_and_dont_care():
    rng = np.random.default_rng(21)
    g = [
        GaussianMF(c, w)
        for c, w in zip(rng.uniform(-1, 1, 4), rng.uniform(0.4, 1.0, 4), strict=True)
    ]
    t = TriangularMF(-3.0, 0.0, 3.0)
    antecedents = [
        [g[0], None, g[1]],
        [None, g[2], None],
        [t, g[3], g[0]],
        [g[1], g[1], None],
        [None, None, None],  # always fires with strength 1
    ]
    theta = rng.normal(size=(5, 2))
    rb = RuleBase(antecedents, theta)
    for x in rng.uniform(-2.0, 2.0, size=(10, 3)):
        z_ref, f_ref = brute_force_rulebase(antecedents, theta, x)
        np.testing.assert_allclose(rb.firing_strengths(x), z_ref, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(rb(x), f_ref, rtol=1e-12, atol=1e-14)
    rb2 = rb.with_consequents(theta[:, 0])
    assert rb2.output_shape == () and rb.output_shape == (2,)
    x = np.zeros(3)
    assert float(rb2(x)) == pytest.approx(rb(x)[0], rel=1e-14)


def test_rulebase_no_fire_raise_or_zero():
    antecedents = [[TriangularMF(0.0, 1.0, 2.0)], [TrapezoidalMF(1.0, 2.0, 3.0, 4.0)]]
    rb = RuleBase(antecedents, [1.0, 3.0])
    assert float(rb(1.5)) == pytest.approx(0.5 * 1 + 0.5 * 3)  # mu = 0.5 and 0.5
    with pytest.raises(InvalidParameterError, match="x must activate at least one rule"):
        rb(10.0)
    with pytest.raises(InvalidParameterError, match="no_fire"):
        rb(np.array([[1.0], [-5.0]]))
    rz = RuleBase(antecedents, [1.0, 3.0], no_fire="zero")
    y = rz(np.array([[1.5], [-5.0], [10.0]]))
    np.testing.assert_allclose(y, [2.0, 0.0, 0.0])
    np.testing.assert_array_equal(rz.firing_strengths([-5.0]), [0.0, 0.0])


# --------------------------------------------------------------------------------------------
# membership functions
# --------------------------------------------------------------------------------------------


def test_gaussian_is_eq40_without_one_half_and_broadcasts():
    assert gaussian(1.7, 1.2, 0.5) == pytest.approx(np.exp(-1.0), rel=1e-15)
    assert GaussianMF(1.2, 0.5)(1.7) == pytest.approx(np.exp(-1.0), rel=1e-15)
    x = np.linspace(-1, 1, 5)[:, None]
    c = np.array([-0.5, 0.0, 0.5])
    w = np.array([0.3, 0.4, 0.5])
    mu = gaussian(x, c, w)
    assert mu.shape == (5, 3)
    np.testing.assert_allclose(mu, np.exp(-(((x - c) / w) ** 2)), rtol=1e-15)
    np.testing.assert_allclose(log_gaussian(x, c, w), -(((x - c) / w) ** 2), rtol=1e-15)
    np.testing.assert_allclose(GaussianMF(0.5, 0.5).log_membership([100.0]), [-39601.0])


def test_triangular_and_trapezoidal_known_values():
    tri = TriangularMF(0.0, 1.0, 3.0)
    xs = np.array([-1.0, 0.0, 0.5, 1.0, 2.0, 3.0, 4.0])
    expected = [0.0, 0.0, 0.5, 1.0, 0.5, 0.0, 0.0]
    np.testing.assert_allclose(tri(xs), expected, rtol=0, atol=1e-15)
    np.testing.assert_allclose(triangular(xs, 0.0, 1.0, 3.0), expected, atol=1e-15)
    trap = TrapezoidalMF(-2.0, -1.0, 1.0, 3.0)
    xs = np.array([-3.0, -2.0, -1.5, -1.0, 0.0, 1.0, 2.0, 3.0, 5.0])
    expected = [0.0, 0.0, 0.5, 1.0, 1.0, 1.0, 0.5, 0.0, 0.0]
    np.testing.assert_allclose(trap(xs), expected, rtol=0, atol=1e-15)
    np.testing.assert_allclose(trapezoidal(xs, -2.0, -1.0, 1.0, 3.0), expected, atol=1e-15)
    # vertical edges and singletons
    np.testing.assert_array_equal(
        TrapezoidalMF(0, 0, 1, 1)([-0.1, 0, 0.5, 1, 1.1]), [0, 1, 1, 1, 0]
    )
    np.testing.assert_array_equal(TriangularMF(1, 1, 1)([0.9, 1.0, 1.1]), [0, 1, 0])
    np.testing.assert_array_equal(TriangularMF(0, 0, 2)([-1, 0, 1]), [0, 1, 0.5])
    # vectorised parameters broadcast
    vals = triangular(np.array([[0.5]]), np.array([0.0, 0.0]), np.array([1.0, 0.5]), 2.0)
    np.testing.assert_allclose(vals, [[0.5, 1.0]])
    assert tri.log_membership(5.0) == -np.inf
    assert TrapezoidalMF(0, 1, 2, 3).log_membership(1.5) == 0.0


def test_evenly_spaced_gaussians_width_rule():
    for overlap in (0.25, 0.5, 0.8):
        c, w = evenly_spaced_gaussians(-2.0, 2.0, 5, overlap=overlap)
        np.testing.assert_allclose(c, [-2, -1, 0, 1, 2])
        mid = 0.5 * (c[1:] + c[:-1])
        np.testing.assert_allclose(gaussian(mid, c[:-1], w[:-1]), overlap, rtol=1e-13)
        np.testing.assert_allclose(gaussian(mid, c[1:], w[1:]), overlap, rtol=1e-13)
    c, w = evenly_spaced_gaussians(0.0, 4.0, 1, overlap=0.5)
    np.testing.assert_allclose(c, [2.0])
    assert gaussian(0.0, c, w)[0] == pytest.approx(0.5)


# --------------------------------------------------------------------------------------------
# eq 54 basis
# --------------------------------------------------------------------------------------------


def test_normalized_gaussian_basis_equals_per_joint_scalar_computation():
    rng = np.random.default_rng(54)
    n, m = 6, 5
    x = rng.uniform(-3.0, 3.0, n)
    c = np.sort(rng.uniform(-2.0, 2.0, (n, m)), axis=1)
    w = rng.uniform(0.2, 1.5, (n, m))
    zeta = normalized_gaussian_basis(x, c, w)
    assert zeta.shape == (n, m)
    for j in range(n):
        mu = np.array([np.exp(-(((x[j] - c[j, i]) / w[j, i]) ** 2)) for i in range(m)])
        np.testing.assert_allclose(zeta[j], mu / mu.sum(), rtol=1e-12, atol=1e-300)
    np.testing.assert_allclose(zeta.sum(axis=1), 1.0, atol=1e-15)
    # unchecked fast path gives identical numbers; shared (M,) sets broadcast over joints
    np.testing.assert_array_equal(normalized_gaussian_basis(x, c, w, validate=False), zeta)
    shared = normalized_gaussian_basis(x, c[0], w[0])
    np.testing.assert_allclose(shared[2], normalized_gaussian_basis(x[2:3], c[:1], w[:1])[0])


def test_normalized_gaussian_basis_far_out_is_one_hot_nearest():
    c = np.tile(np.array([-1.0, 0.0, 1.0]), (3, 1))
    w = np.full((3, 3), 0.1)
    z = normalized_gaussian_basis(np.array([-1e3, 0.04, 1e8]), c, w)
    huge = normalized_gaussian_basis(np.array([1e300, -1e300, 1e200]), c, np.full((3, 3), 1e-5))
    assert np.all(np.isfinite(huge))
    np.testing.assert_allclose(huge.sum(axis=1), 1.0)
    assert np.all(np.isfinite(z))
    np.testing.assert_allclose(z[0], [1, 0, 0], atol=1e-300)
    np.testing.assert_allclose(z[2], [0, 0, 1], atol=1e-300)
    assert np.argmax(z[1]) == 1


# --------------------------------------------------------------------------------------------
# universal approximation sanity check
# --------------------------------------------------------------------------------------------


def test_least_squares_fit_error_falls_with_more_sets():
    def target(x):
        return np.sin(2.0 * x[..., 0]) * np.cos(1.5 * x[..., 1]) + 0.3 * x[..., 0] ** 2

    g = np.linspace(-1.0, 1.0, 41)
    train = np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)
    test = np.random.default_rng(0).uniform(-1.0, 1.0, size=(500, 2))
    errors = []
    for m in (3, 5, 9):
        grid = GridRuleBase.evenly_spaced([-1.0, -1.0], [1.0, 1.0], m, overlap=0.5)
        zeta = grid.firing_strengths(train)
        theta, *_ = np.linalg.lstsq(zeta, target(train), rcond=None)
        fitted = grid.with_consequents(theta)
        errors.append(np.max(np.abs(fitted(test) - target(test))))
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 0.1 * errors[0]


# --------------------------------------------------------------------------------------------
# triangular partitions, sums of grids, fits, and their compiled evaluation
# --------------------------------------------------------------------------------------------


def random_triangular(rng: np.random.Generator, ms: list[int], n_out: int = 2) -> GridRuleBase:
    centers = [np.sort(rng.uniform(-1.0, 1.0, m)) for m in ms]
    return GridRuleBase(centers, None, rng.normal(size=(*ms, n_out)), membership="triangular")


@pytest.mark.parametrize("ms", [[2], [4], [3, 5], [4, 2, 3]])
def test_triangular_grid_is_multilinear_interpolation_of_its_consequents(ms):
    """Against SciPy's linear grid interpolation (inputs clamped to the grid: the end sets
    are shoulders), and the same rules as an explicit RuleBase of triangles."""
    rng = np.random.default_rng(len(ms) * 10 + ms[0])
    grid = random_triangular(rng, ms)
    lo = np.array([c[0] for c in grid.centers])
    hi = np.array([c[-1] for c in grid.centers])
    x = rng.uniform(lo - 0.3, hi + 0.3, size=(200, len(ms)))
    interp = RegularGridInterpolator(grid.centers, grid.consequents, method="linear")
    np.testing.assert_allclose(grid(x), interp(np.clip(x, lo, hi)), rtol=1e-12, atol=1e-13)
    z = grid.firing_strengths(x)
    np.testing.assert_allclose(z.sum(axis=1), 1.0, rtol=0, atol=1e-14)
    assert np.all(np.count_nonzero(z, axis=1) <= 2 ** len(ms))  # two sets per input fire
    np.testing.assert_allclose(grid.to_rule_base()(x), grid(x), rtol=1e-12, atol=1e-13)
    # exactly the consequents at the rule centres
    np.testing.assert_array_equal(grid(grid.rule_centers()), grid.theta)
    assert grid.membership == "triangular" and grid.widths is None


def test_a_large_grid_evaluates_a_batch_in_bounded_memory():
    """5^8 rules, 2 outputs, 300 points: one contraction of the whole batch would allocate
    300 × 5^7 × 2 × 8 bytes = 375 MB; the points are taken in chunks instead."""
    import tracemalloc

    rng = np.random.default_rng(21)
    grid = GridRuleBase.evenly_spaced(
        [-1.0] * 8, [1.0] * 8, 5, consequents=rng.normal(size=(5,) * 8 + (2,))
    )
    x = rng.uniform(-1.0, 1.0, size=(300, 8))
    tracemalloc.start()
    batch = grid(x)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 120 * 2**20
    rows = np.array([grid(xi) for xi in x[:5]])
    np.testing.assert_allclose(batch[:5], rows, rtol=1e-12, atol=1e-12)


def test_evenly_spaced_triangular_sets_are_linspace():
    grid = GridRuleBase.evenly_spaced([-1.0, 0.0], [1.0, 3.0], [3, 4], membership="triangular")
    np.testing.assert_array_equal(grid.centers[1], np.linspace(0.0, 3.0, 4))
    assert grid.grid_shape == (3, 4) and "triangular" in repr(grid)


def test_additive_rule_base_is_one_rule_base_with_dont_care_inputs():
    """Σ_t g_t(x_S_t) of triangular terms equals the RuleBase of all their rules (don't care
    on the other inputs, consequents × T), and the sum of SciPy interpolations of the terms."""
    rng = np.random.default_rng(8)
    terms = [((0,), random_triangular(rng, [4])), ((2, 0), random_triangular(rng, [3, 5]))]
    terms.append(((1, 3, 2), random_triangular(rng, [2, 3, 2])))
    system = AdditiveRuleBase(4, terms)
    assert system.n_rules == 4 + 15 + 12 and system.output_shape == (2,)
    x = rng.uniform(-1.2, 1.2, size=(100, 4))
    want = np.zeros((100, 2))
    for inputs, grid in terms:
        lo = [c[0] for c in grid.centers]
        hi = [c[-1] for c in grid.centers]
        interp = RegularGridInterpolator(grid.centers, grid.consequents)
        want += interp(np.clip(x[:, list(inputs)], lo, hi))
    np.testing.assert_allclose(system(x), want, rtol=1e-12, atol=1e-12)
    rb = system.to_rule_base()
    assert rb.n_rules == system.n_rules
    np.testing.assert_allclose(rb(x), system(x), rtol=1e-12, atol=1e-12)
    assert system(x[0]).shape == (2,)
    gauss = AdditiveRuleBase(1, [((0,), GridRuleBase([[0.0, 1.0]], [[1.0, 1.0]], [1.0, 2.0]))])
    with pytest.raises(InvalidParameterError, match="triangular"):
        gauss.to_rule_base()


@pytest.mark.parametrize(
    ("ticks", "budget", "per_call"),
    [
        # 10 timed calls take 10 * 2^-20 s (2^-20 each, exact in binary), so the 2 ms budget
        # is int(2e-3 * 2^20) = int(2097.152) = 2097 calls, and 5 ms is 5242
        ([0.0, 10 * 2.0**-20, 0.0, 4e-3], None, 4e-3 / 2097),
        ([0.0, 10 * 2.0**-20, 0.0, 4e-3], 5e-3, 4e-3 / 5242),
        # calls that look slower than the budget: still 10
        ([0.0, 10.0, 0.0, 5.0], None, 0.5),
        # a clock that did not move: 1 ns a call is assumed, and the calls capped at 10^6
        ([0.0, 0.0, 0.0, 1.0], None, 1e-6),
    ],
)
def test_sum_seconds_per_call_sizes_its_burst_from_the_clock(
    ticks: list[float], budget: float | None, per_call: float
) -> None:
    """The timing burst has budget / (cost of one of 10 calls) calls, 10 to 10^6, and the
    result is the clock's time over the burst divided by its calls."""
    rng = np.random.default_rng(3)
    packed = pack_sum(random_grid(rng, 2, [2, 2], n_out=1))
    clock = iter(ticks).__next__
    kwargs = {} if budget is None else {"budget": budget}
    got = sum_seconds_per_call(packed, np.zeros(2), clock=clock, **kwargs)
    assert got == pytest.approx(per_call, rel=1e-12, abs=0)
    with pytest.raises(StopIteration):  # the clock was read exactly four times
        clock()


def test_compiled_sum_evaluates_every_layout_as_python_does():
    """A Gaussian grid through the sum layout is grid_eval's result bit for bit; triangular
    grids and sums agree with Python to rounding and are exact at the rule centres."""
    rng = np.random.default_rng(12)
    gauss = random_grid(rng, 3, [3, 4, 2], n_out=2)
    tri = random_triangular(rng, [3, 4, 2])
    added = AdditiveRuleBase(
        3,
        [
            ((1,), random_triangular(rng, [5])),
            ((0, 2), random_triangular(rng, [3, 3])),
            ((0, 1, 2), tri),
        ],
    )
    packed_grid = pack_grid(gauss)
    grid_scratch = np.empty(grid_scratch_size(packed_grid))
    out_a, out_b = np.empty(2), np.empty(2)
    xs = rng.uniform(-1.5, 1.5, size=(100, 3))
    for system in (gauss, tri, added):
        packed = pack_sum(system)
        scratch = np.empty(sum_scratch_size(packed))
        for x in xs:
            sum_eval(packed, x, out_a, scratch)
            np.testing.assert_allclose(out_a, system(x), rtol=1e-12, atol=1e-12)
            if system is gauss:
                grid_eval(packed_grid, x, out_b, grid_scratch)
                np.testing.assert_array_equal(out_a, out_b)
    packed = pack_sum(tri)
    scratch = np.empty(sum_scratch_size(packed))
    for c, theta in zip(tri.rule_centers(), tri.theta, strict=True):
        sum_eval(packed, c, out_a, scratch)
        np.testing.assert_array_equal(out_a, theta)
    with pytest.raises(InvalidParameterError, match="pack_sum"):
        pack_grid(tri)


def _pairs_function(x):
    """Parts of single inputs and of the pairs (1, 2) and (0, 3) only; two outputs."""
    a = np.sin(2.0 * x[:, 0]) + x[:, 1] ** 2 * np.cos(x[:, 2]) + 0.5 * x[:, 3]
    b = np.exp(0.5 * x[:, 3]) * x[:, 0] - x[:, 2] ** 3 + np.tanh(x[:, 1] * x[:, 2])
    return np.column_stack([a, b])


def test_anova_fit_is_exact_at_the_nodes_for_sums_of_single_and_pair_parts():
    low, high = [-1.0, -0.5, 0.0, -2.0], [1.0, 1.5, 2.0, 1.0]
    fit = fit_anova(_pairs_function, low, high, 5, 2, max_pairs=2, completions=9, seed=2)
    assert set(fit.pairs) == {(1, 2), (0, 3)}  # the two pairs that carry a part
    for pair, share in fit.importance.items():
        assert (share > 1e-3) if pair in fit.pairs else (share < 1e-20)
    assert fit.rule_base.n_rules == 4 * 5 + 2 * 25
    nodes = np.array(
        list(itertools.product(*(np.linspace(a, b, 5) for a, b in zip(low, high, strict=True))))
    )
    want = _pairs_function(nodes)
    np.testing.assert_allclose(fit.rule_base(nodes), want, rtol=0, atol=1e-12 * np.abs(want).max())
    size = anova_fit_size(5, 4, 2, max_pairs=2, completions=9)
    assert fit.evaluations == size.evaluations == 9 * (1 + 4 * 5 + 6 * 25)
    assert size.n_rules == fit.rule_base.n_rules
    again = fit_anova(_pairs_function, low, high, 5, 2, max_pairs=2, completions=9, seed=2)
    for (_, g1), (_, g2) in zip(fit.rule_base.terms, again.rule_base.terms, strict=True):
        np.testing.assert_array_equal(g1.theta, g2.theta)  # same seed, same numbers
    # without the pairs it is the additive part only: no longer exact
    additive = fit_anova(_pairs_function, low, high, 5, 2, max_pairs=0, completions=9, seed=2)
    assert np.abs(additive.rule_base(nodes) - want).max() > 0.1


def test_fit_grid_consequents_are_the_function_at_the_rule_centres():
    low, high = [-1.0, -0.5, 0.0, -2.0], [1.0, 1.5, 2.0, 1.0]
    grid = fit_grid(_pairs_function, low, high, [3, 2, 4, 3], 2, overlap=0.4)
    np.testing.assert_array_equal(grid.theta, _pairs_function(grid.rule_centers()))
    chunked = fit_grid(_pairs_function, low, high, [3, 2, 4, 3], 2, overlap=0.4, chunk=7)
    np.testing.assert_array_equal(chunked.theta, grid.theta)
    ref = GridRuleBase.evenly_spaced(low, high, [3, 2, 4, 3], overlap=0.4)
    for a, b in zip(grid.widths, ref.widths, strict=True):
        np.testing.assert_array_equal(a, b)
    size = grid_fit_size([3, 2, 4, 3], 4, 2)
    assert size.n_rules == size.evaluations == 72 and size.table_bytes == 72 * 2 * 8


# --------------------------------------------------------------------------------------------
# bad parameters
# --------------------------------------------------------------------------------------------

_C = [np.array([0.0, 1.0]), np.array([0.0, 1.0, 2.0])]
_W = [np.array([1.0, 1.0]), np.array([1.0, 1.0, 1.0])]
_T = np.zeros((2, 3))


@pytest.mark.parametrize(
    "make, name",
    [
        (lambda: GaussianMF(0.0, 0.0), "width"),
        (lambda: GaussianMF(0.0, -1.0), "width"),
        (lambda: GaussianMF(np.nan, 1.0), "center"),
        (lambda: TriangularMF(1.0, 0.0, 2.0), "a must be <= b"),
        (lambda: TriangularMF(0.0, 1.0, np.nan), "c"),
        (lambda: TrapezoidalMF(0.0, 1.0, 3.0, 2.0), "c must be <= d"),
        (lambda: gaussian(0.0, 0.0, [1.0, 0.0]), "widths"),
        (lambda: gaussian(0.0, [0.0, np.nan], 1.0), "centers"),
        (lambda: gaussian([np.nan], 0.0, 1.0), "x"),
        (lambda: gaussian(np.zeros(3), np.zeros(2), 1.0), "centers"),
        (lambda: triangular(0.0, [0.0, 2.0], 1.0, 3.0), "a must be <= b"),
        (lambda: evenly_spaced_gaussians(1.0, 0.0, 3), "high"),
        (lambda: evenly_spaced_gaussians(0.0, 1.0, 0), "m"),
        (lambda: evenly_spaced_gaussians(0.0, 1.0, 3, overlap=1.0), "overlap"),
        (lambda: evenly_spaced_gaussians(0.0, np.inf, 3), "high"),
        (lambda: GridRuleBase(_C, [_W[0], np.array([1.0, 0.0, 1.0])], _T), "widths[1]"),
        (lambda: GridRuleBase(_C, [_W[0], np.ones(2)], _T), "widths[1]"),
        (lambda: GridRuleBase(_C, _W[:1], _T), "widths"),
        (lambda: GridRuleBase([_C[0], np.array([0.0, np.nan, 2.0])], _W, _T), "centers[1]"),
        (lambda: GridRuleBase(_C, _W, np.zeros((3, 2))), "consequents"),
        (lambda: GridRuleBase(_C, _W, np.full((2, 3), np.nan)), "consequents"),
        (lambda: GridRuleBase([], [], np.zeros(1)), "centers"),
        (lambda: GridRuleBase(np.array([0.0, 1.0]), [np.ones(2)], np.zeros(2)), "centers"),
        (lambda: GridRuleBase(_C, _W, _T)([0.0, np.nan]), "x"),
        (lambda: GridRuleBase(_C, _W, _T)([0.0, 1.0, 2.0]), "x"),
        (lambda: GridRuleBase(_C, _W, _T).firing_strengths(np.zeros((4, 3))), "x"),
        (lambda: GridRuleBase(_C, _W, _T).with_consequents(np.zeros(5)), "theta"),
        (lambda: RuleBase([], []), "antecedents"),
        (
            lambda: RuleBase([[GaussianMF(0, 1)], [GaussianMF(0, 1), None]], [0, 1]),
            "antecedents[1]",
        ),
        (lambda: RuleBase([[GaussianMF(0, 1)]], [0.0, 1.0]), "consequents"),
        (lambda: RuleBase([[GaussianMF(0, 1)]], [np.inf]), "consequents"),
        (lambda: RuleBase([[GaussianMF(0, 1)]], [0.0], no_fire="nan"), "no_fire"),
        (lambda: RuleBase([[GaussianMF(0, 1)]], [0.0])([np.inf]), "x"),
        (lambda: RuleBase([[GaussianMF(0, 1)]], [0.0]).with_consequents([1.0, 2.0]), "theta"),
        (
            lambda: normalized_gaussian_basis([0.0, 1.0], np.zeros((2, 3)), np.zeros((2, 3))),
            "widths",
        ),
        (
            lambda: normalized_gaussian_basis([0.0, 1.0], np.zeros((3, 3)), np.ones((3, 3))),
            "centers",
        ),
        (lambda: normalized_gaussian_basis([np.nan, 1.0], np.zeros((2, 3)), np.ones((2, 3))), "x"),
        (lambda: GridRuleBase(_C, _W, _T, membership="triangular"), "widths must be None"),
        (lambda: GridRuleBase(_C, None, _T), "widths"),
        (lambda: GridRuleBase(_C, _W, _T, membership="bell"), "membership"),
        (
            lambda: GridRuleBase([[0.0, 1.0], [0.0, 2.0, 1.0]], None, _T, membership="triangular"),
            "centers[1]",
        ),
        (lambda: GridRuleBase([[0.0]], None, [1.0], membership="triangular"), "centers[0]"),
        (lambda: GridRuleBase.evenly_spaced([0.0], [1.0], 1, membership="triangular"), "m"),
        (lambda: AdditiveRuleBase(2, []), "terms"),
        (lambda: AdditiveRuleBase(2, [((0, 2), GridRuleBase(_C, _W, _T))]), "terms[0] inputs"),
        (lambda: AdditiveRuleBase(2, [((1, 1), GridRuleBase(_C, _W, _T))]), "terms[0] inputs"),
        (lambda: AdditiveRuleBase(2, [((0,), GridRuleBase(_C, _W, _T))]), "terms[0] inputs"),
        (
            lambda: AdditiveRuleBase(
                2,
                [
                    ((0, 1), GridRuleBase(_C, _W, _T)),
                    ((0,), GridRuleBase([[0.0]], [[1.0]], [[1.0, 2.0]])),
                ],
            ),
            "terms[1] must have output shape",
        ),
        (lambda: fit_anova(_pairs_function, [0.0] * 4, [1.0] * 4, 3, 2, max_pairs=-1), "max_pairs"),
        (lambda: fit_anova(_pairs_function, [0.0] * 4, [1.0] * 4, 3, 3), "func must return"),
        (lambda: fit_anova(_pairs_function, [0.0] * 4, [1.0] * 4, 1, 2), "m"),
        (
            lambda: fit_anova(_pairs_function, [0.0] * 4, [1.0] * 4, 3, 2, completions=0),
            "completions",
        ),
        (lambda: fit_grid(_pairs_function, [1.0] * 4, [0.0] * 4, 3, 2), "high"),
    ],
)
def test_bad_parameters_raise_named_error(make, name):
    with pytest.raises(InvalidParameterError) as info:
        make()
    assert name in str(info.value)
    assert isinstance(info.value, ValueError)


def test_a_wrong_type_of_term_is_a_type_error() -> None:
    with pytest.raises(InvalidTypeError, match=r"terms\[0\] must pair .* GridRuleBase, got str"):
        AdditiveRuleBase(2, [((0, 1), "grid")])
    with pytest.raises(InvalidTypeError, match=r"antecedents\[0\]\[1\] must be a GaussianMF"):
        RuleBase([[GaussianMF(0, 1), 3.0]], [0.0])


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (
            lambda: log_gaussian([0.0], "a", 1.0),
            "centers must be a number or an array of numbers, got 'a' of type str",
        ),
        (
            lambda: log_gaussian([0.0], [np.nan], 1.0),
            "centers must be finite (no NaN or inf), got [nan]",
        ),
        (
            lambda: log_gaussian([0.0], 0.0, "w"),
            "widths must be a number or an array of numbers, got 'w' of type str",
        ),
        (lambda: log_gaussian([0.0], 0.0, [0.0]), "widths must be > 0 everywhere, got [0.]"),
        (
            lambda: log_gaussian(np.zeros(3), np.zeros(2), 1.0),
            "x, centers and widths must have broadcast-compatible shapes, got x(3,), centers(2,), widths()",
        ),
        (
            lambda: log_gaussian(np.zeros(3), 0.0, np.ones(2)),
            "x, centers and widths must have broadcast-compatible shapes, got x(3,), centers(), widths(2,)",
        ),
        (lambda: gaussian([np.nan], 0.0, 1.0), "x must not contain NaN, got [nan]"),
        (
            lambda: gaussian("x", 0.0, 1.0),
            "x must be a number or an array of numbers, got 'x' of type str",
        ),
        (
            lambda: triangular(0.0, "p", 0.0, 1.0),
            "a must be a number or an array of numbers, got 'p' of type str",
        ),
        (
            lambda: triangular(0.0, 0.0, [np.inf], 1.0),
            "b must be finite (no NaN or inf), got [inf]",
        ),
        (
            lambda: triangular(0.0, 0.0, 0.0, "p"),
            "c must be a number or an array of numbers, got 'p' of type str",
        ),
        (
            lambda: triangular(0.0, 1.0, 0.0, 2.0),
            "a must be <= b (expected a <= b <= c), got a=1.0, b=0.0",
        ),
        (
            lambda: triangular(0.0, 0.0, 2.0, 1.0),
            "b must be <= c (expected a <= b <= c), got b=2.0, c=1.0",
        ),
        (
            lambda: triangular(0.0, np.zeros(2), np.zeros(3), 1.0),
            "a, b, c must have broadcast-compatible shapes, got a(2,), b(3,), c()",
        ),
        (
            lambda: triangular(np.zeros(3), np.zeros(2), np.ones(2), 2 * np.ones(2)),
            "x must broadcast against the membership parameters, got x(3,) and parameters of shape (2,)",
        ),
        (
            lambda: trapezoidal(0.0, "p", 0, 1, 2),
            "a must be a number or an array of numbers, got 'p' of type str",
        ),
        (
            lambda: trapezoidal(0.0, 0, "p", 1, 2),
            "b must be a number or an array of numbers, got 'p' of type str",
        ),
        (
            lambda: trapezoidal(0.0, 0, 0, "p", 2),
            "c must be a number or an array of numbers, got 'p' of type str",
        ),
        (
            lambda: trapezoidal(0.0, 0, 0, 1, "p"),
            "d must be a number or an array of numbers, got 'p' of type str",
        ),
        (
            lambda: trapezoidal(0.0, 0, 1, 0.5, 2),
            "b must be <= c (expected a <= b <= c <= d), got b=1.0, c=0.5",
        ),
        (
            lambda: trapezoidal(0.0, 0, 0.5, 1, 0.8),
            "c must be <= d (expected a <= b <= c <= d), got c=1.0, d=0.8",
        ),
        (
            lambda: trapezoidal(0.0, 1, 0.5, 1, 2),
            "a must be <= b (expected a <= b <= c <= d), got a=1.0, b=0.5",
        ),
        (
            lambda: trapezoidal(
                np.zeros(3), np.zeros(2), np.ones(2), 2 * np.ones(2), 3 * np.ones(2)
            ),
            "x must broadcast against the membership parameters, got x(3,) and parameters of shape (2,)",
        ),
        (
            lambda: trapezoidal(np.zeros(3), 0.0, np.ones(2), 2 * np.ones(2), 3 * np.ones(2)),
            "x must broadcast against the membership parameters, got x(3,) and parameters of shape (2,)",
        ),
        (
            lambda: trapezoidal(np.zeros(3), 0.0, 1.0, 2.0, 3 * np.ones(2)),
            "x must broadcast against the membership parameters, got x(3,) and parameters of shape (2,)",
        ),
        (lambda: GaussianMF("a", 1.0), "center must be a number, got 'a' of type str"),
        (lambda: GaussianMF(0.0, 0.0), "width must be finite and > 0, got 0.0"),
        (
            lambda: TriangularMF(0.0, -1.0, 1.0),
            "a must be <= b (expected a <= b <= c), got a=0.0, b=-1.0",
        ),
        (
            lambda: TrapezoidalMF(0.0, 1.0, 0.5, 2.0),
            "b must be <= c (expected a <= b <= c <= d), got b=1.0, c=0.5",
        ),
        (lambda: GaussianMF(0.0, 1.0)(np.nan), "x must not contain NaN, got nan"),
        (lambda: evenly_spaced_gaussians(1.0, 0.0, 3), "high must be > low, got low=1.0, high=0.0"),
        (lambda: evenly_spaced_gaussians(0.0, 1.0, 0), "m must be an integer >= 1, got 0"),
        (
            lambda: evenly_spaced_gaussians(0.0, 1.0, 3, overlap=1.0),
            "overlap must be in the open interval (0, 1), got 1.0",
        ),
        (
            lambda: evenly_spaced_gaussians(0.0, 1.0, 3, overlap="a"),
            "overlap must be a number, got 'a' of type str",
        ),
        (lambda: evenly_spaced_gaussians("a", 1.0, 3), "low must be a number, got 'a' of type str"),
        (
            lambda: evenly_spaced_gaussians(0.0, "b", 3),
            "high must be a number, got 'b' of type str",
        ),
    ],
)
def test_membership_errors_say_exactly_what_was_expected(call: object, message: str) -> None:
    """Each bad argument is named, with what was expected and what was given; a wrong type
    is an :class:`InvalidTypeError`, a wrong value an :class:`InvalidParameterError`."""
    with pytest.raises((InvalidParameterError, InvalidTypeError)) as info:
        call()  # type: ignore[operator]
    assert str(info.value) == message
    wrong_type = "of type" in message
    assert isinstance(info.value, InvalidTypeError) == wrong_type
