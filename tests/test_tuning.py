"""Fast checks of the fair tuner (armcontrol.experiments.tuning) against independent truth.

Closed forms (the two-link arm's mass matrix written out by hand, the roots of the matched
sliding gains, a triple-pole equivalent PID), hand-worked examples of the documented rules
(which point wins within a budget, which limit binds, which gains sit at the edge, the refined
box) and invariants of the design (every stratum used once, the same seed the same points).
The closed-loop checks run a few points of a 0.2 s move of the two-link arm and compare each
with its own run by ``simulate``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from armcontrol.controllers import (
    CONTROLLERS,
    DecomposedNonlinearEstimator,
    FuzzyNonlinearEstimator,
    InverseDynamicControl,
    SlidingModeControl,
    make_controller,
)
from armcontrol.controllers.base import StaticController
from armcontrol.disturbances import BandLimitedNoise
from armcontrol.errors import InvalidParameterError, InvalidTypeError, SimulationError
from armcontrol.experiments.definition import FuzzyRangeSpec, ReferenceSpec, SearchDimension
from armcontrol.experiments.tuning import (
    Budget,
    Evaluation,
    TuningResult,
    auto_ranges,
    equivalent_pid,
    evaluate_points,
    inertia_coupling,
    match_sliding_gains,
    point_params,
    reference_budget,
    refine_box,
    representative_inertia,
    select_best,
    space_design,
    stage_designs,
    tune,
)
from armcontrol.metrics import compute_metrics
from armcontrol.models import two_link_arm
from armcontrol.models.robots import TWO_LINK_LENGTHS, TWO_LINK_MASSES
from armcontrol.references import Ramp, Sinusoid
from armcontrol.simulation import Plant, simulate

# --------------------------------------------------------------------------------------------
# the two-link arm's mass matrix, by hand
# --------------------------------------------------------------------------------------------


def _mass_matrix(q2: float) -> np.ndarray:
    """M(q) of the two-link arm of uniform slender bars (I_i = m_i l_i²/12 about the centre of
    mass, centres at l_i/2); it depends on q2 only."""
    (l1, l2), (m1, m2) = TWO_LINK_LENGTHS, TWO_LINK_MASSES
    i1, i2 = m1 * l1**2 / 12, m2 * l2**2 / 12
    c1, c2 = l1 / 2, l2 / 2
    m22 = i2 + m2 * c2**2
    m12 = m22 + m2 * l1 * c2 * math.cos(q2)
    m11 = i1 + m1 * c1**2 + i2 + m2 * (l1**2 + c2**2 + 2 * l1 * c2 * math.cos(q2))
    return np.array([[m11, m12], [m12, m22]])


def _q2_along(times: np.ndarray) -> list[float]:
    """q2 of the move of MOVE: 0 to π/2 over 1 s, then held."""
    return [math.pi / 2 * min(t, 1.0) for t in times]


#: q1 fixed at 0.3 rad, q2 from 0 to π/2 over 1 s (a ramp), then held
MOVE = Ramp(np.array([0.3, 0.0]), np.array([0.3, math.pi / 2]), duration=1.0)
MOVE_SPEC = ReferenceSpec(
    start_deg=(0.3 * 180 / math.pi, 0.0), goal_deg=(0.3 * 180 / math.pi, 90.0), move_time=1.0
)


def test_two_link_mass_matrix_by_hand_is_the_model() -> None:
    model = two_link_arm()
    for q in ([0.3, 0.0], [-1.0, 0.7], [2.0, math.pi / 2], [0.0, 2.5]):
        np.testing.assert_allclose(model.mass_matrix(np.array(q)), _mass_matrix(q[1]), rtol=1e-12)


# --------------------------------------------------------------------------------------------
# representative inertia and coupling along a trajectory
# --------------------------------------------------------------------------------------------


def _diag_mean(times: np.ndarray) -> np.ndarray:
    return np.mean([np.diag(_mass_matrix(q2)) for q2 in _q2_along(times)], axis=0)


def _coupling_mean(times: np.ndarray) -> np.ndarray:
    out = []
    for q2 in _q2_along(times):
        m = _mass_matrix(q2)
        det = m[0, 0] * m[1, 1] - m[0, 1] ** 2
        # (M⁻¹)_11 = M22/det, (M⁻¹)_22 = M11/det
        out.append([m[1, 1] / det * m[0, 0], m[0, 0] / det * m[1, 1]])
    return np.mean(out, axis=0)


@pytest.mark.parametrize("reference", [MOVE, MOVE_SPEC], ids=["reference", "spec"])
def test_representative_inertia_is_the_mean_diagonal_along_the_move(reference: Any) -> None:
    """The mean of diag M(q_d(t)) over t = 0, step, ..., duration (both ends included; the
    horizon runs past the move, whose end is held)."""
    model = two_link_arm()
    coarse = np.array([0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5])
    np.testing.assert_allclose(
        representative_inertia(model, reference, 1.5, step=0.25), _diag_mean(coarse), rtol=1e-12
    )
    # the default spacing is 0.01 s
    np.testing.assert_allclose(
        representative_inertia(model, reference, 1.5),
        _diag_mean(np.linspace(0.0, 1.5, 151)),
        rtol=1e-12,
    )


@pytest.mark.parametrize("reference", [MOVE, MOVE_SPEC], ids=["reference", "spec"])
def test_inertia_coupling_is_the_mean_of_inverse_times_diagonal(reference: Any) -> None:
    model = two_link_arm()
    coarse = np.array([0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5])
    got = inertia_coupling(model, reference, 1.5, step=0.25)
    assert got.shape == (2,)
    np.testing.assert_allclose(got, _coupling_mean(coarse), rtol=1e-12)
    assert np.all(got > 1.0)  # the two joints are coupled
    np.testing.assert_allclose(
        inertia_coupling(model, reference, 1.5),
        _coupling_mean(np.linspace(0.0, 1.5, 151)),
        rtol=1e-12,
    )


# --------------------------------------------------------------------------------------------
# auto fuzzy ranges
# --------------------------------------------------------------------------------------------


def test_auto_ranges_widen_by_the_fraction_or_the_minimum() -> None:
    """A ramp of (1, -0.5) rad over 2 s seen for 1 s: q1 in [0, 0.5], q2 in [-0.25, 0],
    q̇ = (0.5, -0.25) rad/s. Margins: q 0.2 of the span, at least 5°; q̇ 0.5 of the span, at
    least 0.2 rad/s."""
    ref = Ramp(np.zeros(2), np.array([1.0, -0.5]), duration=2.0)
    five = math.radians(5.0)
    q, dq = auto_ranges(FuzzyRangeSpec(), ref, 1.0)
    np.testing.assert_allclose(q[0], [-0.1, 0.6], rtol=1e-12)  # 0.2 · 0.5 = 0.1 > 5°
    np.testing.assert_allclose(q[1], [-0.25 - five, five], rtol=1e-12)  # 0.05 < 5°
    np.testing.assert_allclose(dq[0], [-0.25, 0.75], rtol=1e-12)  # 0.25 > 0.2
    np.testing.assert_allclose(dq[1], [-0.25 - 0.2, 0.2], rtol=1e-12)  # 0.125 < 0.2
    wide = FuzzyRangeSpec(q_margin=0.5, q_margin_min_deg=1.0, dq_margin=0.1, dq_margin_min=0.01)
    q, dq = auto_ranges(wide, ref, 1.0)
    np.testing.assert_allclose(q[0], [-0.25, 0.75], rtol=1e-12)
    np.testing.assert_allclose(q[1], [-0.375, 0.125], rtol=1e-12)
    np.testing.assert_allclose(dq[0], [-0.05, 0.55], rtol=1e-12)
    np.testing.assert_allclose(dq[1], [-0.275, 0.025], rtol=1e-12)
    assert all(isinstance(x, float) for pair in q + dq for x in pair)


@pytest.mark.parametrize("as_spec", [False, True])
def test_auto_ranges_include_the_mean_speed_of_a_move_the_samples_miss(as_spec: bool) -> None:
    """A 4 ms move between the 10 ms samples: no sample sees its speed, the range of q̇ is
    still widened to include its mean speed (goal − start) / move time."""
    start, goal = np.array([0.1, 0.2]), np.array([0.12, 0.19])
    ref: Any = (
        ReferenceSpec(
            tuple(np.degrees(start)), tuple(np.degrees(goal)), move_time=0.004, t_start=0.003
        )
        if as_spec
        else Ramp(start, goal, duration=0.004, t_start=0.003)
    )
    fr = FuzzyRangeSpec(dq_margin=0.5, dq_margin_min=0.1)
    _, dq = auto_ranges(fr, ref, 0.05)
    np.testing.assert_allclose(dq[0], [-2.5, 7.5], rtol=1e-9)  # speed 5 rad/s
    np.testing.assert_allclose(dq[1], [-2.5 - 1.25, 1.25], rtol=1e-9)  # speed -2.5 rad/s


def test_auto_ranges_of_a_sinusoid_sample_the_whole_horizon() -> None:
    """q = o + A sin(πt) over 1 s: q from o to o + A (at t = 0.5 s), q̇ from πA to −πA; a
    sinusoid has no move time."""
    ref = Sinusoid(np.array([0.1, -0.2]), np.array([0.5, 0.05]), np.array([0.5, 0.5]))
    five = math.radians(5.0)
    q, dq = auto_ranges(FuzzyRangeSpec(), ref, 1.0)
    np.testing.assert_allclose(q[0], [0.0, 0.7], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(q[1], [-0.2 - five, -0.15 + five], rtol=1e-9)
    np.testing.assert_allclose(dq[0], [-math.pi, math.pi], rtol=1e-9)
    np.testing.assert_allclose(dq[1], [-0.05 * math.pi - 0.2, 0.05 * math.pi + 0.2], rtol=1e-9)


# --------------------------------------------------------------------------------------------
# matched sliding gains and the equivalent PID
# --------------------------------------------------------------------------------------------


def test_matched_sliding_gains_are_the_roots_of_the_pd() -> None:
    """x² − kv x + kp = (x − 10)(x − 20) and (x − 4)(x − 6): λ the slower root, a = the faster
    root times M̂_jj; a double root for a critically damped PD."""
    inertia = np.array([2.0, 0.5])
    lam, a = match_sliding_gains([200.0, 24.0], [30.0, 10.0], inertia)
    np.testing.assert_allclose(lam, [10.0, 4.0], rtol=1e-12)
    np.testing.assert_allclose(a, [40.0, 3.0], rtol=1e-12)
    lam, a = match_sliding_gains(200.0, 30.0, inertia)  # scalars apply to every joint
    np.testing.assert_allclose(lam, [10.0, 10.0], rtol=1e-12)
    np.testing.assert_allclose(a, [40.0, 10.0], rtol=1e-12)
    lam, a = match_sliding_gains(100.0, 20.0, inertia)  # kv² = 4 kp exactly
    np.testing.assert_allclose(lam, [10.0, 10.0], rtol=1e-12)
    np.testing.assert_allclose(a, [20.0, 5.0], rtol=1e-12)
    lam, a = match_sliding_gains(0.0225, 0.3, inertia)  # kv² = 4 kp up to rounding
    np.testing.assert_allclose(lam, [0.15, 0.15], rtol=1e-6)


@pytest.mark.parametrize(
    "kp, kv",
    [(1.0, 1.9), (400.0, 39.0), ([1.0, 100.0], [2.0, 19.99]), (1, 1), ([4, 9], [3, 6])],
)
def test_matched_sliding_gains_need_real_roots(kp: Any, kv: Any) -> None:
    n = 2
    kp_a = np.broadcast_to(np.asarray(kp, dtype=float), (n,))
    kv_a = np.broadcast_to(np.asarray(kv, dtype=float), (n,))
    with pytest.raises(ValueError) as info:
        match_sliding_gains(kp, kv, np.ones(n))
    assert str(info.value) == (
        f"gains: kv² must be >= 4 kp for a real match of λ and a (kp={kp_a}, kv={kv_a})"
    )


def test_equivalent_pid_of_a_triple_pole() -> None:
    """λ = ω, a = 2ω M̂_jj, γ c = ω² M̂_jj make s³ + Kv s² + Kp s + Ki = (s + ω)³:
    Kp = 3ω², Kv = 3ω, Ki = ω³."""
    w, inertia, c = np.array([5.0, 8.0]), np.array([2.0, 0.5]), np.array([0.8, 1.3])
    gamma = w**2 * inertia / c
    eq = equivalent_pid(list(w), list(2 * w * inertia), list(gamma), list(inertia), list(c))
    np.testing.assert_allclose(eq.kp, 3 * w**2, rtol=1e-12)
    np.testing.assert_allclose(eq.kv, 3 * w, rtol=1e-12)
    np.testing.assert_allclose(eq.ki, w**3, rtol=1e-12)
    np.testing.assert_array_equal(eq.d, [0.0, 0.0])  # no d: no growing gain
    assert eq.d.shape == (2,) and eq.as_dict()["d"] == [0.0, 0.0]
    np.testing.assert_array_equal(eq.growing_gain([3.0, 4.0]), [0.0, 0.0])
    for name, want in (("lam", w), ("a", 2 * w * inertia), ("gamma", gamma), ("c", c)):
        np.testing.assert_allclose(getattr(eq, name), want, rtol=1e-12)
    np.testing.assert_array_equal(eq.inertia, inertia)
    d = np.array([0.1, 0.4])
    eq = equivalent_pid(w, 2 * w * inertia, gamma, inertia, c, list(d))
    np.testing.assert_allclose(eq.growing_gain([3.0, 4.0]), gamma * d * [3.0, 4.0], rtol=1e-12)
    as_dict = eq.as_dict()
    assert list(as_dict) == ["lam", "a", "gamma", "inertia", "c", "d", "kp", "kv", "ki"]
    assert as_dict["kv"] == pytest.approx([15.0, 24.0], rel=1e-12)
    assert as_dict["d"] == [0.1, 0.4]
    assert all(type(x) is float for v in as_dict.values() for x in v)


# --------------------------------------------------------------------------------------------
# the design
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("n_dims, n", [(1, 1), (1, 5), (3, 7), (2, 16)])
def test_latin_hypercube_uses_every_stratum_once_and_is_scrambled(n_dims: int, n: int) -> None:
    u = space_design(n_dims, n, seed=3)
    assert u.shape == (n, n_dims)
    cells = np.floor(u * n).astype(int)
    for j in range(n_dims):
        assert sorted(cells[:, j]) == list(range(n))
    # scrambled: the points are not the cells' centres
    assert not np.allclose(u, (cells + 0.5) / n)
    np.testing.assert_array_equal(space_design(n_dims, n, seed=3), u)  # the same seed
    np.testing.assert_array_equal(space_design(n_dims, n, seed=np.int64(3)), u)
    np.testing.assert_array_equal(space_design(n_dims, n, 3, "latin-hypercube"), u)
    if n > 1:
        assert not np.array_equal(space_design(n_dims, n, seed=4), u)
    assert space_design(n_dims, n, seed=0).shape == (n, n_dims)  # 0 is a seed


@pytest.mark.parametrize("n", [1, 2, 8, 16])
def test_sobol_design_is_balanced_scrambled_and_seeded(n: int) -> None:
    u = space_design(2, n, seed=1, sampler="sobol")
    assert u.shape == (n, 2)
    assert np.all((u >= 0) & (u < 1))
    for j in range(2):  # a scrambled Sobol net: one point in each of n strata
        assert sorted(np.floor(u[:, j] * n).astype(int)) == list(range(n))
    assert not np.allclose(u * n, np.round(u * n))  # scrambled: not on the grid k/n
    np.testing.assert_array_equal(space_design(2, n, seed=1, sampler="sobol"), u)
    assert not np.array_equal(space_design(2, n, seed=2, sampler="sobol"), u)


SPACE = (
    SearchDimension("k", 1.0, 1000.0, "log", times_inertia=True),
    SearchDimension("boundary_layer", 0.01, 1.0, "linear"),
    SearchDimension("switching", choices=("sat", "sgn", "tanh")),
)


@pytest.mark.parametrize(
    "units, expected",
    [
        ([0.0, 0.0, 0.0], {"k": [2.0, 0.5], "boundary_layer": 0.01, "switching": "sat"}),
        # 1000^(1/3) = 10; 0.01 + 0.123456 · 0.99 = 0.13222... to 4 digits
        ([1 / 3, 0.123456, 0.34], {"k": [20.0, 5.0], "boundary_layer": 0.1322, "switching": "sgn"}),
        ([2 / 3, 0.5, 0.6667], {"k": [200.0, 50.0], "boundary_layer": 0.505, "switching": "tanh"}),
        (
            [0.999999, 0.999999, 0.999],
            {"k": [2000.0, 500.0], "boundary_layer": 1.0, "switching": "tanh"},
        ),
        ([0.0, 0.3, 0.3333], {"k": [2.0, 0.5], "boundary_layer": 0.307, "switching": "sat"}),
    ],
)
def test_point_params_map_the_unit_cube(units: list[float], expected: dict[str, Any]) -> None:
    """Log and linear ranges, a list of choices in equal cells, and a value in acceleration
    units times each joint's inertia, all to 4 significant digits."""
    got = point_params(SPACE, np.array(units), np.array([2.0, 0.5]))
    assert got == expected
    assert list(got) == ["k", "boundary_layer", "switching"]


def test_point_params_round_the_product_with_the_inertia() -> None:
    space = (
        SearchDimension("x", 0.0, 20.0, times_inertia=True),
        SearchDimension("c", choices=(1.5, 3.0), times_inertia=True),
        SearchDimension("y", -1.0, 1.0),
        SearchDimension("z", 0.1, 1000.0, "log"),
    )
    got = point_params(space, [0.5, 0.7, 0.5, 0.25], np.array([0.123456, 1.0]))
    assert got == {"x": [1.235, 10.0], "c": [0.3704, 3.0], "y": 0.0, "z": 1.0}
    assert point_params(space, [0.0, 0.0, 0.0, 0.5], np.ones(2))["z"] == 10.0


@pytest.mark.parametrize(
    "center, width, low, high",
    [
        ([0.5, 0.5, 0.5], 0.25, [0.375, 0.375, 0.5], [0.625, 0.625, 0.5]),
        ([0.05, 0.125, 0.1], 0.25, [0.0, 0.0, 1 / 6], [0.25, 0.25, 1 / 6]),
        ([0.95, 0.875, 0.9], 0.25, [0.75, 0.75, 5 / 6], [1.0, 1.0, 5 / 6]),
        ([0.2, 0.9, 0.4], 1.0, [0.0, 0.0, 0.5], [1.0, 1.0, 0.5]),
        ([0.3, 0.6, 0.0], 0.1, [0.25, 0.55, 1 / 6], [0.35, 0.65, 1 / 6]),
    ],
)
def test_refine_box_follows_the_rule(
    center: list[float], width: float, low: list[float], high: list[float]
) -> None:
    """``width`` around the centre, shifted into [0, 1]; a list of choices keeps the centre's
    choice, at the middle of its cell."""
    lo, hi = refine_box(SPACE, np.array(center), width)
    np.testing.assert_allclose(lo, low, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(hi, high, rtol=1e-12, atol=1e-15)
    choice = point_params(SPACE, center, np.ones(2))["switching"]
    assert point_params(SPACE, lo, np.ones(2))["switching"] == choice
    assert point_params(SPACE, hi, np.ones(2))["switching"] == choice


@pytest.mark.parametrize(
    "center, message",
    [
        ([0.5, 0.5], "center must have shape (3,), got shape (2,)"),
        ([0.5, 0.5, 0.5, 0.5], "center must have shape (3,), got shape (4,)"),
        ([0.5, float("nan"), 0.5], "center must be finite, got [0.5 nan 0.5]"),
    ],
)
def test_refine_box_refuses_a_centre_that_is_not_a_point_of_the_space(
    center: list[float], message: str
) -> None:
    with pytest.raises(InvalidParameterError) as info:
        refine_box(SPACE, center, 0.25)
    assert str(info.value) == message


# --------------------------------------------------------------------------------------------
# the budget and the choice of the winner
# --------------------------------------------------------------------------------------------


def test_budget_limits_are_inclusive_and_nan_exceeds_both() -> None:
    b = Budget(peak_torque=100.0, torque_variation=1000.0)
    assert b.violations(100.0, 1000.0) == ()
    assert b.admits(100.0, 1000.0)
    assert b.violations(100.0001, 1000.0) == ("peak_torque",)
    assert b.violations(50.0, 1000.001) == ("torque_variation",)
    assert b.violations(101.0, 1001.0) == ("peak_torque", "torque_variation")
    assert b.violations(math.nan, math.nan) == ("peak_torque", "torque_variation")
    assert b.violations(0.0, math.nan) == ("torque_variation",)
    assert not b.admits(100.0001, 10.0)
    assert not b.admits(1.0, 1000.001)
    assert b.as_dict() == {"peak_torque": 100.0, "torque_variation": 1000.0}
    assert Budget(1e-9, math.inf).admits(1e-9, 1e300)


def _ev(
    i: int,
    objective: float,
    peak: float = 10.0,
    tv: float = 10.0,
    budget: Budget | None = None,
    completed: bool = True,
    units: tuple[float, ...] = (0.5,),
    params: dict[str, Any] | None = None,
    message: str | None = None,
) -> Evaluation:
    viol = budget.violations(peak, tv) if budget is not None else ()
    ok = completed and math.isfinite(objective)
    return Evaluation(
        index=i,
        params=params if params is not None else {"x": float(i)},
        units=units,
        objective=objective if ok else math.inf,
        completed=completed,
        feasible=ok and not viol,
        peak_torque=peak,
        torque_variation=tv,
        violations=viol,
        message=message,
    )


def test_select_best_takes_the_lowest_feasible_objective() -> None:
    b = Budget(peak_torque=100.0, torque_variation=1000.0)
    evs = [
        _ev(0, 5.0, 50.0, 500.0, b),
        _ev(1, 1.0, 150.0, 500.0, b),  # better, over the peak limit
        _ev(2, 2.0, 90.0, 1500.0, b),  # better, over the variation limit
        _ev(3, 0.5, 150.0, 1500.0, b),  # the best, over both
        _ev(4, 3.0, 100.0, 1000.0, b),  # the best within the budget (on both limits)
        _ev(5, 0.1, completed=False, message="failed at t = 0.010 s: x"),
        _ev(6, 9.0, 20.0, 100.0, b),
        _ev(7, 3.0, 10.0, 10.0, b),  # as good as 4, later
    ]
    space = (SearchDimension("x", 0.0, 1.0),)
    r = select_best("pd", evs[::-1], b, space=space, stage_sizes=(6, 2), objective="ise")
    assert [e.index for e in r.evaluations] == list(range(8))  # in index order
    assert r.best == 4 and r.best_objective == 3.0 and r.feasible_found
    assert r.best_evaluation is r.evaluations[4]
    assert r.best_params == {"x": 4.0}
    assert r.controller == "pd" and r.budget is b and r.objective == "ise"
    assert r.space == space and r.stage_sizes == (6, 2)
    # points better than the winner: 1 over the peak, 2 over the variation, 3 over both
    assert r.binding() == {"peak_torque": 2, "torque_variation": 2}
    free = select_best("pd", evs)
    # no budget given: the points' own flags decide; a tie goes to the lower index
    assert free.best == 4 and free.feasible_found
    assert free.stage_sizes == (8,) and free.space == () and free.objective == "iae"
    assert free.budget is None


def test_select_best_falls_back_to_the_best_completed_point() -> None:
    b = Budget(peak_torque=10.0, torque_variation=10.0)
    evs = [
        _ev(0, 2.0, 50.0, 5.0, b),
        _ev(1, 1.0, 60.0, 5.0, b),
        _ev(2, 0.5, completed=False),
        _ev(3, 1.0, 5.0, 50.0, b),
        _ev(4, math.nan, 1.0, 1.0, b),  # completed, objective undefined
    ]
    r = select_best("pd", evs, b)
    assert r.best == 1 and not r.feasible_found
    # nothing is better than the winner among the completed points
    assert r.binding() == {"peak_torque": 0, "torque_variation": 0}


def test_binding_counts_only_completed_points_better_than_the_winner() -> None:
    b = Budget(peak_torque=10.0, torque_variation=10.0)
    evs = [
        _ev(0, 2.0, 5.0, 5.0, b),  # the winner
        _ev(1, 3.0, 50.0, 50.0, b),  # worse, over both: does not bind
        _ev(2, 2.0, 50.0, 5.0, b),  # as good, over the peak: does not bind
        _ev(3, 1.0, 5.0, 50.0, b),  # better, over the variation: binds
    ]
    assert select_best("pd", evs, b).binding() == {"peak_torque": 0, "torque_variation": 1}


def test_pareto_front_of_objective_against_peak_torque() -> None:
    evs = [
        _ev(0, 3.0, peak=50.0),
        _ev(1, 2.0, peak=50.0),  # the same peak as 0, lower objective: 0 is dominated
        _ev(2, 5.0, peak=20.0),
        _ev(3, 5.0, peak=20.0),  # a copy of 2 with a higher index: not on the front
        _ev(4, 1.0, peak=80.0),
        _ev(5, 1.5, peak=90.0),  # dominated by 4
        _ev(6, 0.1, peak=5.0, completed=False),  # failed
        _ev(7, math.nan, peak=1.0),  # completed, objective undefined
        _ev(8, 6.0, peak=10.0),
    ]
    assert select_best("pd", evs).pareto() == [8, 2, 1, 4]


def test_every_evaluation_failed_names_the_first_failure() -> None:
    evs = [
        _ev(1, 1.0, completed=False, message="second"),
        _ev(0, 1.0, completed=False, message="failed at t = 0.010 s: diverged"),
        _ev(2, math.nan),
    ]
    with pytest.raises(SimulationError) as info:
        select_best("smc", evs)
    assert str(info.value) == (
        "tuning of 'smc': every evaluation failed (failed at t = 0.010 s: diverged)"
    )
    with pytest.raises(SimulationError) as info:
        select_best("smc", [])
    assert str(info.value) == "tuning of 'smc': every evaluation failed (no evaluations)"


EDGE_SPACE = (
    SearchDimension("x", 0.0, 1.0),
    SearchDimension("y", 1.0, 100.0, "log"),
    SearchDimension("z", choices=("a", "b", "c")),
    SearchDimension("w", choices=("only",)),
    SearchDimension("v", choices=("p", "q")),
)


@pytest.mark.parametrize(
    "units, params, stage_sizes, expected",
    [
        # n = 4: the outer quarters of a range are its edges
        ((0.2499, 0.75, 0.0), {"z": "a", "w": "only", "v": "p"}, (4, 3), ["x", "y", "z", "v"]),
        ((0.25, 0.7499, 0.5), {"z": "b", "w": "only", "v": "q"}, (4, 3), ["v"]),
        ((0.5, 0.0, 0.9), {"z": "c", "w": "only", "v": "q"}, (4,), ["y", "z", "v"]),
        ((0.999, 0.5, 0.5), {"z": "b", "w": "only", "v": "p"}, (4,), ["x", "v"]),
        # n = 5 from the number of evaluations when no stage sizes are given
        ((0.2, 0.8, 0.5), {"z": "b", "w": "only", "v": "p"}, (), ["y", "v"]),
        ((0.1999, 0.7999, 0.5), {"z": "b", "w": "only", "v": "p"}, (), ["x", "v"]),
        # n = 10: the first stage decides, not the second
        ((0.15, 0.5, 0.5), {"z": "b", "w": "only", "v": "p"}, (10, 2), ["v"]),
    ],
)
def test_at_edge_names_the_gains_at_the_edge_of_the_search(
    units: tuple[float, ...],
    params: dict[str, Any],
    stage_sizes: tuple[int, ...],
    expected: list[str],
) -> None:
    """Within the outer 1/N of a range (N the first stage's count), or the first or last of
    two or more choices."""
    u = (*units[:2], 0.5, 0.5, 0.5)
    winner = _ev(0, 1.0, units=u, params={"x": 0.0, "y": 1.0, **params})
    others = tuple(_ev(i, 2.0, units=(0.5,) * 5) for i in range(1, 5))
    r = TuningResult("pd", (winner, *others), 0, None, True, EDGE_SPACE, stage_sizes)
    assert r.at_edge() == expected


# --------------------------------------------------------------------------------------------
# closed-loop runs: two-link arm, 0.2 s move
# --------------------------------------------------------------------------------------------

NOMINAL = two_link_arm()
PLANT = Plant(NOMINAL.perturbed(mass_scale=1.3))
REF = Ramp(np.zeros(2), np.array([0.2, -0.1]), duration=0.2)
NOISE = BandLimitedNoise(np.array([0.5, 0.2]), 0.01)
#: a move too fast for the arm's velocity limits under a 20 rad/s IDC
FAST = Ramp(np.zeros(2), np.array([0.6, -0.4]), duration=0.1)
DURATION = 0.2


def _single(controller: Any, reference: Any = REF, **options: Any) -> tuple[bool, dict[str, float]]:
    """One run by simulate() + compute_metrics(): completed, totals (up to a failure)."""
    opts: dict[str, Any] = {"duration": DURATION, "log_signals": False, **options}
    try:
        r = simulate(PLANT, controller, reference, **opts)
    except SimulationError as exc:
        assert exc.result is not None
        return False, dict(compute_metrics(exc.result).totals)
    return True, dict(compute_metrics(r).totals)


def test_reference_budget_is_the_factors_times_a_reference_idc() -> None:
    """peak_factor × peak |τ| and variation_factor × Σ|Δτ| of an IDC with kp = ω², kv = 2ω,
    run on the same scenario."""
    ok, want = _single(InverseDynamicControl(NOMINAL, kp=400.0, kv=40.0))
    assert ok
    b = reference_budget(NOMINAL, PLANT, REF, duration=DURATION)
    assert b.peak_torque == pytest.approx(2.0 * want["peak_torque"], rel=1e-9)
    assert b.torque_variation == pytest.approx(5.0 * want["torque_variation"], rel=1e-9)
    options = dict(sample_time=2e-3, substeps=5, disturbance=NOISE, seed=7)
    ok, want = _single(InverseDynamicControl(NOMINAL, kp=225.0, kv=30.0), **options)
    assert ok
    b = reference_budget(
        NOMINAL,
        PLANT,
        REF,
        duration=DURATION,
        disturbance=NOISE,
        noise_seed=7,
        sample_time=2e-3,
        substeps=5,
        bandwidth=15.0,
        peak_factor=1.5,
        variation_factor=3.0,
    )
    # to 1e-12: the run's explicit substeps change the totals by about 1e-11
    assert b.peak_torque == pytest.approx(1.5 * want["peak_torque"], rel=1e-12)
    assert b.torque_variation == pytest.approx(3.0 * want["torque_variation"], rel=1e-12)


def test_reference_budget_says_when_its_idc_fails() -> None:
    with pytest.raises(SimulationError) as single:
        simulate(PLANT, InverseDynamicControl(NOMINAL, kp=400.0, kv=40.0), FAST, duration=DURATION)
    with pytest.raises(SimulationError) as info:
        reference_budget(NOMINAL, PLANT, FAST, duration=DURATION)
    assert str(info.value).startswith(
        "the reference IDC (kp = 400, kv = 40) of the budget rule failed on the tuning "
        f"scenario at t = {single.value.time:.3f} s: joint "
    )
    assert info.value.time == pytest.approx(single.value.time)


class PythonPD(StaticController):
    """τ = kp e + kv ė, run by simulate's Python loop (not compiled)."""

    name = "python-pd"

    def __init__(self, model: Any, kp: float = 100.0, kv: float = 10.0) -> None:
        super().__init__(model)
        if kp <= 0:
            raise InvalidParameterError(f"kp must be > 0, got {kp}")
        self.kp, self.kv = kp, kv

    def torque(self, t, q, dq, q_d, dq_d, ddq_d):  # type: ignore[no-untyped-def]
        return self.kp * (q_d - q) + self.kv * (dq_d - dq)


def test_evaluate_points_of_a_controller_in_python(monkeypatch: pytest.MonkeyPatch) -> None:
    """A controller that is not compiled runs with simulate: a completed run has the totals
    of compute_metrics (the same metrics as a batch's), a diverging one its totals up to the
    failure and simulate's message, a rejected one the constructor's message."""
    monkeypatch.setitem(CONTROLLERS, "python-pd", PythonPD)
    points = [{"kp": 400.0, "kv": 20.0}, {"kp": -1.0}, {"kp": 1e5, "kv": -200.0}, {"kv": 5.0}]
    opts = dict(duration=DURATION, disturbance=NOISE, seed=5, sample_time=2e-3, substeps=5)
    runs = evaluate_points("python-pd", NOMINAL, points, PLANT, REF, fixed={"kv": 30.0}, **opts)
    assert len(runs) == 4
    batch_keys = set(evaluate_points("idc", NOMINAL, [{}], PLANT, REF, **opts)[0].totals)
    for k in (0, 3):
        assert runs[k].completed and runs[k].message is None
        ok, want = _single(PythonPD(NOMINAL, **{"kv": 30.0, **points[k]}), **opts)
        assert ok and set(runs[k].totals) == batch_keys
        for name in batch_keys:
            assert runs[k].totals[name] == pytest.approx(want[name], rel=1e-12, abs=0), name
    assert runs[1] == type(runs[1])(
        False, {}, "rejected by the controller: kp must be > 0, got -1.0"
    )
    with pytest.raises(SimulationError) as failure:
        simulate(PLANT, PythonPD(NOMINAL, 1e5, -200.0), REF, log_signals=False, **opts)
    assert runs[2].completed is False and runs[2].message == str(failure.value)
    assert failure.value.result is not None
    want = compute_metrics(failure.value.result).totals
    assert runs[2].totals == pytest.approx(
        {k: float(v) for k, v in want.items()}, rel=1e-12, nan_ok=True
    )


def test_evaluate_points_of_compiled_controllers() -> None:
    """Batched runs equal their single runs, in the order of the points; a rejected point and
    a diverging one are failed runs that say why."""
    opts = dict(duration=DURATION, disturbance=NOISE, seed=5)
    points = [{"kp": 100.0, "kv": 20.0}, {"kp": 900.0, "kv": 60.0, "ki": 50.0}]
    runs = evaluate_points("idc", NOMINAL, points, PLANT, REF, **opts)
    for p, run in zip(points, runs, strict=True):
        ok, want = _single(InverseDynamicControl(NOMINAL, **p), **opts)
        assert ok and run.completed and run.message is None
        for name in ("iae", "ise", "peak_torque", "torque_variation", "rms_error"):
            assert run.totals[name] == pytest.approx(want[name], rel=1e-12, abs=0), name
    smc = [{"lam": 10.0, "a": 20.0}, {"a": 1e6}, {"lam": 10.0, "a": 20.0, "switching": "sgn"}]
    runs = evaluate_points("smc", NOMINAL, smc, PLANT, REF, **opts)
    with pytest.raises(InvalidParameterError) as info:
        SlidingModeControl(NOMINAL, a=1e6).check_sample_time(1e-3)
    assert runs[1] == type(runs[1])(False, {}, f"rejected by the controller: {info.value}")
    for k in (0, 2):
        ok, want = _single(SlidingModeControl(NOMINAL, **smc[k]), **opts)
        assert ok and runs[k].completed
        assert runs[k].totals["iae"] == pytest.approx(want["iae"], rel=1e-12, abs=0)
    fast = evaluate_points("idc", NOMINAL, [{"kp": 400.0, "kv": 40.0}, {}], PLANT, FAST, **opts)
    with pytest.raises(SimulationError) as failure:
        simulate(PLANT, InverseDynamicControl(NOMINAL, 400.0, 40.0), FAST, **opts)
    assert not fast[0].completed
    assert (fast[0].message or "").startswith(f"failed at t = {failure.value.time:.3f} s: joint ")
    assert fast[1].completed and fast[1].message is None
    with pytest.raises(InvalidParameterError) as info:
        evaluate_points("pid", NOMINAL, points, PLANT, REF, duration=DURATION)
    assert str(info.value) == (f"controller_type must be one of {sorted(CONTROLLERS)}, got 'pid'")


def test_evaluate_points_fit_one_estimator_per_set_of_options(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """FIDLC points of different rule bases, in one call, each equal its own controller's
    run, and each distinct set of estimator options is fitted once; an option of the other
    estimator kind, or an unknown kind, is the constructor's error."""
    fits: list[tuple[str, int]] = []
    for est in (FuzzyNonlinearEstimator, DecomposedNonlinearEstimator):

        def counted(self: Any, _fit: Any = est.fit) -> Any:
            if self.rule_base_ is None:
                fits.append((type(self).__name__, self.sets_per_input))
            return _fit(self)

        monkeypatch.setattr(est, "fit", counted)
    opts = dict(duration=DURATION, seed=5)
    points: list[dict[str, Any]] = [
        {"kp": 400.0, "kv": 40.0, "sets_per_input": 2},
        {"kp": 400.0, "kv": 40.0, "sets_per_input": 3},
        {"kp": 900.0, "kv": 60.0, "sets_per_input": 2},
        {"kp": 400.0, "kv": 40.0, "estimator": "decomposed", "sets_per_input": 3},
        {"kp": 900.0, "kv": 60.0, "estimator": "decomposed", "sets_per_input": 3},
        {"kp": 900.0, "kv": 60.0, "estimator": "grid", "sets_per_input": 3},
        {"kp": 100.0, "kv": 20.0, "estimator": "grid", "pairs_per_joint": 1},
        {"kp": 100.0, "kv": 20.0, "estimator": "mystery"},
        {"kp": 100.0, "kv": 20.0, "estimator": "decomposed", "overlap": 0.5},
    ]
    runs = evaluate_points("fidlc", NOMINAL, points, PLANT, REF, **opts)
    grid, decomposed = "FuzzyNonlinearEstimator", "DecomposedNonlinearEstimator"
    assert fits == [(grid, 2), (grid, 3), (decomposed, 3)]
    assert len(runs) == len(points)
    for k in range(6):
        ok, want = _single(make_controller("fidlc", NOMINAL, **points[k]), **opts)
        assert ok and runs[k].completed, k
        assert runs[k].totals["iae"] == pytest.approx(want["iae"], rel=1e-12, abs=0), k
    assert runs[0].totals["iae"] != runs[1].totals["iae"]
    for k in (6, 7, 8):
        with pytest.raises(InvalidParameterError) as info:
            make_controller("fidlc", NOMINAL, **points[k])
        assert runs[k] == type(runs[k])(False, {}, f"rejected by the controller: {info.value}")


# ---- tune ----------------------------------------------------------------------------------

TUNE_SPACE = (
    SearchDimension("kp", 10.0, 1000.0, "log", times_inertia=True),
    SearchDimension("kv", 2.0, 60.0, "log"),
)
INERTIA = np.array([1.5, 0.2])
TUNE_RUN = dict(
    duration=DURATION,
    sample_time=2e-3,
    substeps=5,
    disturbance=NOISE,
    seed=5,
)
TUNE_OPTIONS = dict(
    duration=DURATION,
    evaluations=6,
    seed=2,
    fixed={"ki": 5.0},
    disturbance=NOISE,
    noise_seed=5,
    sample_time=2e-3,
    substeps=5,
    objective="ise",
    inertia=INERTIA,
)


def _truth(units: np.ndarray) -> list[tuple[dict[str, Any], bool, dict[str, float]]]:
    """Each point's parameters and its own run."""
    out = []
    for u in units:
        p = point_params(TUNE_SPACE, u, INERTIA)
        ok, totals = _single(InverseDynamicControl(NOMINAL, ki=5.0, **p), **TUNE_RUN)
        out.append((p, ok, totals))
    return out


def _clip_box(center: np.ndarray, width: float) -> tuple[np.ndarray, np.ndarray]:
    lo = np.clip(center - width / 2, 0.0, 1.0 - width)
    return lo, lo + width


def test_tune_takes_the_lowest_objective_and_refines_around_it() -> None:
    """Stage 1: the seeded design's points; stage 2: the second design, scaled into the box
    around stage 1's winner; the winner of all is the lowest ISE of the independent runs."""
    u1 = space_design(2, 6, 2)
    first = _truth(u1)
    ise1 = [t["ise"] if ok else math.inf for _, ok, t in first]
    assert sum(math.isfinite(x) for x in ise1) >= 3
    low, high = _clip_box(u1[int(np.argmin(ise1))], 0.3)
    u2 = low + (high - low) * space_design(2, 3, 3)
    second = _truth(u2)
    r = tune(
        "idc",
        NOMINAL,
        TUNE_SPACE,
        None,
        PLANT,
        REF,
        refine_evaluations=3,
        refine_width=0.3,
        name="pid-gains",
        **TUNE_OPTIONS,  # type: ignore[arg-type]
    )
    assert r.controller == "pid-gains" and r.objective == "ise" and r.budget is None
    assert r.stage_sizes == (6, 3) and r.space == TUNE_SPACE and r.feasible_found
    evs = r.evaluations
    assert [e.index for e in evs] == list(range(9))
    assert [e.stage for e in evs] == [1] * 6 + [2] * 3
    objectives = []
    for e, u, (p, ok, totals) in zip(evs, [*u1, *u2], first + second, strict=True):
        assert e.units == pytest.approx(tuple(u), rel=1e-12) and e.params == p
        assert e.completed == ok and e.violations == ()
        assert e.feasible == (ok and math.isfinite(totals["ise"]))
        want = totals["ise"] if ok else math.inf
        # to 1e-12: the explicit substeps change the totals by about 1e-11
        assert e.objective == pytest.approx(want, rel=1e-12)
        assert e.peak_torque == pytest.approx(totals["peak_torque"], rel=1e-12)
        assert e.torque_variation == pytest.approx(totals["torque_variation"], rel=1e-12)
        assert (e.message is None) == ok
        objectives.append(want)
    assert r.best == int(np.argmin(objectives))  # the minimum, not the maximum
    assert r.best_params == evs[r.best].params
    # without a name the result carries the controller type
    plain = tune("idc", NOMINAL, TUNE_SPACE, None, PLANT, REF, **TUNE_OPTIONS)  # type: ignore[arg-type]
    assert plain.controller == "idc" and plain.stage_sizes == (6,)
    assert [e.objective for e in plain.evaluations] == [e.objective for e in evs[:6]]


@pytest.mark.parametrize("limit", ["peak_torque", "torque_variation"])
def test_tune_takes_the_best_point_within_the_budget(limit: str) -> None:
    """A limit just under the unconstrained winner's effort moves the winner to the best
    point within it, and that limit binds."""
    truth = _truth(space_design(2, 6, 2))
    done = [(i, t) for i, (_, ok, t) in enumerate(truth) if ok]
    best = min(done, key=lambda it: it[1]["ise"])[1]
    cap = 0.999 * best[limit]
    within = [i for i, t in done if t[limit] <= cap]
    assert within, "the test needs a point within the budget"
    budget = Budget(
        peak_torque=cap if limit == "peak_torque" else math.inf,
        torque_variation=cap if limit == "torque_variation" else math.inf,
    )
    r = tune("idc", NOMINAL, TUNE_SPACE, budget, PLANT, REF, **TUNE_OPTIONS)  # type: ignore[arg-type]
    assert r.best == min(within, key=lambda i: truth[i][2]["ise"])
    assert r.feasible_found and r.budget is budget
    for e, (_, ok, t) in zip(r.evaluations, truth, strict=True):
        assert e.violations == (((limit,) if t[limit] > cap else ()) if ok else e.violations)
        assert e.feasible == (ok and t[limit] <= cap)
    better = [i for i, t in done if t["ise"] < truth[r.best][2]["ise"]]
    assert r.binding() == {
        "peak_torque": 0,
        "torque_variation": 0,
        limit: sum(truth[i][2][limit] > cap for i in better),
    }
    assert r.binding()[limit] >= 1
    # the second stage's box (0.25 wide by default) is around the winner within the budget
    refined = tune(
        "idc", NOMINAL, TUNE_SPACE, budget, PLANT, REF, refine_evaluations=2, **TUNE_OPTIONS
    )  # type: ignore[arg-type]
    low, high = _clip_box(np.array(r.best_evaluation.units), 0.25)
    u2 = low + (high - low) * space_design(2, 2, 3)
    units = [e.units for e in refined.evaluations[6:]]
    np.testing.assert_allclose(units, u2, rtol=1e-12)


def _tune_call(**changes: Any) -> Any:
    args: dict[str, Any] = dict(
        controller_type="idc",
        nominal=NOMINAL,
        space=TUNE_SPACE,
        budget=None,
        plant="not run",
        reference=REF,
        duration=DURATION,
        evaluations=4,
        inertia=INERTIA,
    )
    args.update(changes)
    return lambda: tune(**args)


# --------------------------------------------------------------------------------------------
# the messages
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "call, error, message",
    [
        (
            lambda: space_design(0, 4, 0),
            InvalidParameterError,
            "n_dims must be an integer >= 1, got 0",
        ),
        (
            lambda: space_design(True, 4, 0),
            InvalidParameterError,
            "n_dims must be an integer >= 1, got True",
        ),
        (
            lambda: space_design(2.0, 4, 0),
            InvalidParameterError,
            "n_dims must be an integer >= 1, got 2.0",
        ),
        (
            lambda: space_design(2, 0, 0),
            InvalidParameterError,
            "evaluations must be an integer >= 1, got 0",
        ),
        (
            lambda: space_design(2, False, 0),
            InvalidParameterError,
            "evaluations must be an integer >= 1, got False",
        ),
        (
            lambda: space_design(2, 4, -1),
            InvalidParameterError,
            "seed must be an integer >= 0, got -1",
        ),
        (
            lambda: space_design(2, 4, True),
            InvalidParameterError,
            "seed must be an integer >= 0, got True",
        ),
        (
            lambda: space_design(2, 4, 1.0),
            InvalidParameterError,
            "seed must be an integer >= 0, got 1.0",
        ),
        (
            lambda: space_design(2, 12, 1, "sobol"),
            InvalidParameterError,
            "a Sobol design needs a power of 2 of evaluations, got 12",
        ),
        (
            lambda: space_design(2, 8, 1, "grid"),
            InvalidParameterError,
            "sampler must be one of ['latin-hypercube', 'sobol'], got 'grid'",
        ),
        (
            lambda: point_params(SPACE, [0.5, 0.5, 0.5]),
            InvalidParameterError,
            "search dimension 'k' has times_inertia: pass the inertia",
        ),
        (
            lambda: point_params(SPACE, [0.5, 0.5], np.ones(2)),
            InvalidParameterError,
            "units must have 3 entries, got 2",
        ),
        (
            lambda: refine_box(SPACE, [0.5] * 3, 0),
            InvalidParameterError,
            "width must lie in (0, 1], got 0",
        ),
        (
            lambda: refine_box(SPACE, [0.5] * 3, 1.01),
            InvalidParameterError,
            "width must lie in (0, 1], got 1.01",
        ),
        (
            lambda: refine_box(SPACE, [0.5] * 3, "0.5"),
            InvalidTypeError,
            "width must lie in (0, 1], got '0.5' of type str",
        ),
        (
            lambda: Budget(0.0, 1.0),
            InvalidParameterError,
            "peak_torque must be a number > 0 (N·m), got 0.0",
        ),
        (
            lambda: Budget(True, 1.0),
            InvalidTypeError,
            "peak_torque must be a number > 0 (N·m), got True of type bool",
        ),
        (
            lambda: Budget(math.nan, 1.0),
            InvalidParameterError,
            "peak_torque must be a number > 0 (N·m), got nan",
        ),
        (
            lambda: Budget(1.0, -5),
            InvalidParameterError,
            "torque_variation must be a number > 0 (N·m), got -5",
        ),
        (
            lambda: Budget(1.0, "7"),
            InvalidTypeError,
            "torque_variation must be a number > 0 (N·m), got '7' of type str",
        ),
        (
            _tune_call(space=[]),
            InvalidParameterError,
            "space must be a non-empty sequence of SearchDimension",
        ),
        (
            _tune_call(space=[("kp", 1.0, 2.0)]),
            InvalidParameterError,
            "space must be a non-empty sequence of SearchDimension",
        ),
        (
            _tune_call(evaluations=0),
            InvalidParameterError,
            "evaluations must be an integer >= 1, got 0",
        ),
        (
            _tune_call(refine_evaluations=1.5),
            InvalidTypeError,
            "refine_evaluations must be an integer >= 0, got 1.5",
        ),
        (
            _tune_call(refine_evaluations=True),
            InvalidTypeError,
            "refine_evaluations must be an integer >= 0, got True",
        ),
        (
            _tune_call(refine_evaluations=-1),
            InvalidParameterError,
            "refine_evaluations must be an integer >= 0, got -1",
        ),
        (
            _tune_call(objective="mse"),
            InvalidParameterError,
            "objective must be one of ['iae', 'ise', 'itae', 'rms_error'], got 'mse'",
        ),
        (
            _tune_call(sampler="grid"),
            InvalidParameterError,
            "sampler must be one of ['latin-hypercube', 'sobol'], got 'grid'",
        ),
        # both stages' designs are checked before any run (the plant is not one)
        (
            _tune_call(sampler="sobol", refine_evaluations=3),
            InvalidParameterError,
            "a Sobol design needs a power of 2 of evaluations, got 3",
        ),
        (
            _tune_call(sampler="sobol", evaluations=6),
            InvalidParameterError,
            "a Sobol design needs a power of 2 of evaluations, got 6",
        ),
        (
            _tune_call(refine_evaluations=2, refine_width=0.0),
            InvalidParameterError,
            "width must lie in (0, 1], got 0.0",
        ),
        (
            _tune_call(inertia=None),
            InvalidParameterError,
            "search dimension 'kp' has times_inertia: pass the inertia",
        ),
        (
            _tune_call(controller_type="pid"),
            InvalidParameterError,
            f"controller_type must be one of {sorted(CONTROLLERS)}, got 'pid'",
        ),
    ],
)
def test_tuning_errors_say_exactly_what_was_expected(
    call: Any, error: type[Exception], message: str
) -> None:
    with pytest.raises(error) as info:
        call()
    assert str(info.value) == message


def _tuned(**changes: Any) -> Any:
    """tune of IDC on the test arm with TUNE_OPTIONS and ``changes``."""
    return tune("idc", NOMINAL, TUNE_SPACE, None, PLANT, REF, **{**TUNE_OPTIONS, **changes})


def test_tune_runs_the_designs_it_is_given() -> None:
    """A study draws each tuning's designs in its main process and sends them with the task:
    tune evaluates exactly the given first design, and scales the given second one into the
    box around the first stage's winner; a point on the cube's lower face (0) is in it."""
    unit1 = np.array([[0.0, 0.5], [0.25, 0.0], [0.6, 0.3], [0.9, 0.9], [0.4, 0.7], [0.1, 0.2]])
    unit2 = np.array([[0.0, 0.0], [0.5, 0.5], [0.99, 0.2]])
    r = _tuned(refine_evaluations=3, refine_width=0.3, designs=(unit1, unit2))
    first, second = r.evaluations[:6], r.evaluations[6:]
    assert [e.units for e in first] == [tuple(u) for u in unit1]
    winner = min(range(6), key=lambda i: first[i].objective)
    low, high = _clip_box(unit1[winner], 0.3)
    np.testing.assert_allclose([e.units for e in second], low + (high - low) * unit2, rtol=1e-15)
    assert [e.stage for e in r.evaluations] == [1] * 6 + [2] * 3


@pytest.mark.parametrize("refine", [0, 3])
def test_tune_with_the_designs_of_its_settings_is_tune_itself(refine: int) -> None:
    """stage_designs draws what tune would: the same evaluations with or without them, and
    no second design without a second stage."""
    own = _tuned(refine_evaluations=refine)
    designs = stage_designs(2, 6, refine, seed=2)
    given = _tuned(refine_evaluations=refine, designs=designs)
    assert given.evaluations == own.evaluations and given.best == own.best
    assert given.stage_sizes == own.stage_sizes == ((6, 3) if refine else (6,))
    # the default sampler is the Latin hypercube; the second stage's seed is the next one
    want = (space_design(2, 6, 2, "latin-hypercube"), space_design(2, 3, 3, "latin-hypercube"))
    assert np.array_equal(designs[0], want[0])
    if refine:
        assert designs[1] is not None and np.array_equal(designs[1], want[1])
    else:
        assert designs[1] is None


@pytest.mark.parametrize(
    "changes, message",
    [
        (
            dict(designs=(np.zeros((3, 2)), None)),
            "designs: the first stage needs 4 points of [0, 1)^2, got an array of shape (3, 2)",
        ),
        (
            dict(designs=(np.zeros((4, 3)), None)),
            "designs: the first stage needs 4 points of [0, 1)^2, got an array of shape (4, 3)",
        ),
        (
            dict(designs=(np.full((4, 2), 1.0), None)),
            "designs: the first stage needs 4 points of [0, 1)^2, got an array of shape (4, 2)",
        ),
        (
            dict(designs=(np.full((4, 2), -0.1), None)),
            "designs: the first stage needs 4 points of [0, 1)^2, got an array of shape (4, 2)",
        ),
        (
            dict(refine_evaluations=2, designs=(np.zeros((4, 2)), np.zeros((3, 2)))),
            "designs: the second stage needs 2 points of [0, 1)^2, got an array of shape (3, 2)",
        ),
        (
            dict(refine_evaluations=2, designs=(np.zeros((4, 2)), np.full((2, 2), 1.0))),
            "designs: the second stage needs 2 points of [0, 1)^2, got an array of shape (2, 2)",
        ),
    ],
)
def test_tune_refuses_designs_that_do_not_fit_before_any_run(
    changes: dict[str, Any], message: str
) -> None:
    # the plant is not one: the designs are checked before any run
    with pytest.raises(InvalidParameterError) as info:
        _tune_call(**changes)()
    assert str(info.value) == message


def test_tune_refines_around_a_first_stage_of_one_point() -> None:
    """One point in the first stage is a valid design: the second stage is drawn around it."""
    r = _tuned(evaluations=1, refine_evaluations=2)
    assert r.stage_sizes == (1, 2) and [e.stage for e in r.evaluations] == [1, 2, 2]
    low, high = _clip_box(np.array(r.evaluations[0].units), 0.3)
    for e in r.evaluations[1:]:
        assert np.all((low <= e.units) & (np.array(e.units) <= high))


def test_a_fidlc_point_with_a_rule_base_is_refused_by_the_controller() -> None:
    """FIDLC takes no rule_base (its estimator builds one): a point that sets it is refused
    with the controller's own error, as docs/errors.md says of an unknown parameter, and is
    not passed on to the estimator."""
    from armcontrol.errors import UnknownParameterError

    with pytest.raises(UnknownParameterError) as info:
        evaluate_points("fidlc", NOMINAL, [{"rule_base": "grid", "sets_per_input": 3}], PLANT,
                        REF, duration=0.05)  # fmt: skip
    assert str(info.value).startswith(
        "FuzzyInverseDynamicControl() got an unexpected keyword argument 'rule_base'"
    )


def test_tune_defaults() -> None:
    """Without the options: design seed 0, noise seed 0, 1 ms samples, IAE, a Latin
    hypercube; evaluate_points and reference_budget use noise seed 0 and 1 ms too."""
    space = (SearchDimension("kp", 10.0, 1000.0, "log"), SearchDimension("kv", 2.0, 60.0, "log"))
    units = space_design(2, 4, 0)
    iae = []
    for u in units:
        ok, totals = _single(
            InverseDynamicControl(NOMINAL, **point_params(space, u)), disturbance=NOISE
        )
        iae.append(totals["iae"] if ok else math.inf)
    r = tune(
        "idc", NOMINAL, space, None, PLANT, REF, duration=DURATION, evaluations=4, disturbance=NOISE
    )
    np.testing.assert_allclose([e.units for e in r.evaluations], units, rtol=1e-12)
    assert [e.objective for e in r.evaluations] == pytest.approx(iae, rel=1e-9)
    assert r.best == int(np.argmin(iae)) and r.objective == "iae"
    run = evaluate_points("idc", NOMINAL, [{}], PLANT, REF, duration=DURATION, disturbance=NOISE)
    ok, want = _single(InverseDynamicControl(NOMINAL), disturbance=NOISE)
    assert ok and run[0].totals["iae"] == pytest.approx(want["iae"], rel=1e-12)
    b = reference_budget(NOMINAL, PLANT, REF, duration=DURATION, disturbance=NOISE)
    ok, want = _single(InverseDynamicControl(NOMINAL, kp=400.0, kv=40.0), disturbance=NOISE)
    assert ok and b.peak_torque == pytest.approx(2.0 * want["peak_torque"], rel=1e-9)
    # the tests' explicit substeps=5 is not what the plant would choose: the totals differ
    # by more than the 1e-12 the comparisons allow
    idc = InverseDynamicControl(NOMINAL, kp=225.0, kv=30.0, ki=5.0)
    _, other = _single(idc, **TUNE_RUN)
    _, default = _single(idc, **{**TUNE_RUN, "substeps": None})
    assert abs(other["iae"] / default["iae"] - 1) > 2e-12


def test_tune_with_a_sobol_design_refines_with_one_too() -> None:
    space = (SearchDimension("kp", 10.0, 1000.0, "log"), SearchDimension("kv", 2.0, 60.0, "log"))
    r = tune(
        "idc",
        NOMINAL,
        space,
        None,
        PLANT,
        REF,
        duration=DURATION,
        evaluations=4,
        refine_evaluations=2,
        sampler="sobol",
        seed=3,
    )
    u1 = space_design(2, 4, 3, "sobol")
    np.testing.assert_allclose([e.units for e in r.evaluations[:4]], u1, rtol=1e-12)
    first = min(range(4), key=lambda i: (r.evaluations[i].objective, i))
    low, high = _clip_box(u1[first], 0.25)
    u2 = low + (high - low) * space_design(2, 2, 4, "sobol")
    np.testing.assert_allclose([e.units for e in r.evaluations[4:]], u2, rtol=1e-12)


def test_tune_counts_rejected_and_failed_points_as_failed_evaluations() -> None:
    """A point the controller rejects and a run that diverges are failed evaluations: not
    completed, objective inf, not feasible, with why; a rejected point's effort is undefined
    (NaN) and exceeds both limits."""
    space = (SearchDimension("kp", -300.0, 1000.0), SearchDimension("kv", 2.0, 60.0, "log"))
    budget = Budget(peak_torque=1e4, torque_variation=1e5)
    r = tune("idc", NOMINAL, space, budget, PLANT, FAST, duration=DURATION, evaluations=8, seed=4)
    kinds = []
    for e, u in zip(r.evaluations, space_design(2, 8, 4), strict=True):
        p = point_params(space, u)
        assert e.params == p
        try:
            ctrl = InverseDynamicControl(NOMINAL, **p)
        except InvalidParameterError as exc:
            kinds.append("rejected")
            assert e.message == f"rejected by the controller: {exc}"
            assert math.isnan(e.peak_torque) and math.isnan(e.torque_variation)
            assert e.violations == ("peak_torque", "torque_variation")
            assert e.completed is False and e.objective == math.inf and not e.feasible
            continue
        ok, totals = _single(ctrl, FAST)
        kinds.append("completed" if ok else "failed")
        assert e.completed is ok and e.feasible is ok
        if ok:
            assert e.message is None and e.violations == ()
            assert e.objective == pytest.approx(totals["iae"], rel=1e-9)
        else:
            assert (e.message or "").startswith("failed at t = ")
            assert e.objective == math.inf
    assert {"rejected", "failed", "completed"} <= set(kinds), kinds
    done = [i for i, k in enumerate(kinds) if k == "completed"]
    assert r.best == min(done, key=lambda i: r.evaluations[i].objective)


def test_tune_says_when_every_point_of_the_first_stage_failed() -> None:
    space = (SearchDimension("kp", -300.0, -1.0),)
    first = point_params(space, space_design(1, 3, 0)[0])
    with pytest.raises(InvalidParameterError) as rejected:
        InverseDynamicControl(NOMINAL, **first)
    for refine in (0, 2):
        with pytest.raises(SimulationError) as info:
            tune(
                "idc",
                NOMINAL,
                space,
                None,
                PLANT,
                REF,
                duration=DURATION,
                evaluations=3,
                refine_evaluations=refine,
                name="negative",
            )
        assert str(info.value) == (
            "tuning of 'negative': every evaluation failed "
            f"(rejected by the controller: {rejected.value})"
        )


def test_joint_inertia_averages_over_the_references_horizon() -> None:
    """1/(M⁻¹)_jj (or M_jj) of the closed-form M, averaged over t = 0, step, ..., T where T is
    the given duration, else the reference's end time, else one period of its slowest
    joint; a reference with neither needs a duration."""
    from armcontrol.controllers.gains import joint_inertia
    from armcontrol.references import Sinusoid, Step

    model = two_link_arm()

    def by_hand(q2s: list[float], effective: bool = True) -> np.ndarray:
        ms = [_mass_matrix(q2) for q2 in q2s]
        per = [1.0 / np.diag(np.linalg.inv(m)) if effective else np.diag(m) for m in ms]
        return np.mean(per, axis=0)

    t = np.arange(0.0, 1.0 + 0.005, 0.01)  # the Ramp's end time, 1 s
    np.testing.assert_allclose(joint_inertia(model, MOVE), by_hand(_q2_along(t)), rtol=1e-12)
    np.testing.assert_allclose(
        joint_inertia(model, MOVE, effective=False), by_hand(_q2_along(t), False), rtol=1e-12
    )
    t2 = np.arange(0.0, 2.0 + 0.025, 0.05)  # an explicit horizon and step
    np.testing.assert_allclose(
        joint_inertia(model, MOVE, duration=2.0, step=0.05), by_hand(_q2_along(t2)), rtol=1e-12
    )
    wave = Sinusoid([0.0, 0.0], [0.0, 1.0], [0.5, 2.0])  # slowest joint: 0.5 Hz, T = 2 s
    t3 = np.arange(0.0, 2.0 + 0.005, 0.01)
    q2 = list(np.sin(2 * np.pi * 2.0 * t3))
    np.testing.assert_allclose(joint_inertia(model, wave), by_hand(q2), rtol=1e-12)
    for endless in (Sinusoid([0.0, 0.0], [0.0, 1.0], [0.0, 2.0]), Step([0.0, 0.0], [0.0, 1.0])):
        with pytest.raises(InvalidParameterError) as info:
            joint_inertia(model, endless)
        assert str(info.value) == (
            f"duration is needed for a {type(endless).__name__}, which has no end time: give "
            "the horizon to average the joint inertia over (s)"
        )
    with pytest.raises(InvalidParameterError) as info:
        joint_inertia(model, MOVE, duration=0.0)
    assert str(info.value) == "duration must be finite and > 0, got 0.0"
