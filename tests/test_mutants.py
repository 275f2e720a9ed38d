"""Checks that close gaps found by mutation testing (docs/testing.md).

Each test names the mutation it kills and checks the behaviour against an independent truth: a
closed form, a statistic with a stated tolerance, or a hand-written example whose answer follows
from the documented rule.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from armcontrol.controllers import AdaptiveFuzzySlidingControl, SlidingModeControl
from armcontrol.disturbances import BandLimitedNoise
from armcontrol.errors import InvalidParameterError
from armcontrol.experiments.tuning import Evaluation, select_best, within_budget
from armcontrol.metrics import overshoot, rise_time, settling_time
from armcontrol.models import two_link_arm
from armcontrol.models.robots import TWO_LINK_LENGTHS, TWO_LINK_MASSES

# --------------------------------------------------------------------------------------------
# tuning: the lowest objective wins, the effort budget checks both limits
# --------------------------------------------------------------------------------------------


def _ev(index: int, objective: float, *, feasible: bool = True) -> Evaluation:
    return Evaluation(
        index=index,
        params={"x": float(index)},
        units={"x": index / 10},
        objective=objective,
        completed=math.isfinite(objective),
        feasible=feasible,
    )


def test_select_best_keeps_the_lowest_objective_not_the_highest() -> None:
    """Mutant: ``min`` → ``max`` in select_best. The objective is a cost (total IAE)."""
    evs = [_ev(0, 3.0), _ev(1, 0.5), _ev(2, 2.0), _ev(3, 7.0)]
    result = select_best("c", evs)
    assert result.best == 1
    assert result.best_objective == 0.5
    assert result.best_params == {"x": 1.0}
    assert result.feasible_found
    # the order of the input does not matter: evaluations are kept sorted by index
    shuffled = select_best("c", [evs[3], evs[1], evs[0], evs[2]])
    assert [e.index for e in shuffled.evaluations] == [0, 1, 2, 3]
    assert shuffled.best == 1


def test_select_best_breaks_ties_by_the_first_index() -> None:
    evs = [_ev(0, 2.0), _ev(1, 1.0), _ev(2, 1.0)]
    assert select_best("c", [evs[2], evs[0], evs[1]]).best == 1


def test_select_best_prefers_a_feasible_point_to_a_lower_infeasible_one() -> None:
    evs = [_ev(0, 0.1, feasible=False), _ev(1, 5.0), _ev(2, 4.0), _ev(3, math.inf)]
    result = select_best("c", evs, {"peak_torque": 10.0, "torque_variation": 100.0})
    assert result.best == 2
    assert result.feasible_found
    assert result.limits == {"peak_torque": 10.0, "torque_variation": 100.0}


def test_select_best_falls_back_to_the_lowest_completed_point() -> None:
    """No point is feasible: the completed one with the lowest objective, flagged."""
    evs = [_ev(0, 3.0, feasible=False), _ev(1, math.inf, feasible=False)]
    evs.append(_ev(2, 1.5, feasible=False))
    evs.append(_ev(3, math.nan, feasible=True))  # feasible but failed: never picked
    result = select_best("c", evs)
    assert result.best == 2
    assert not result.feasible_found
    assert result.limits == {}


def test_select_best_refuses_when_every_run_failed() -> None:
    evs = [
        Evaluation(0, {}, {}, math.inf, False, False, message="diverged at t = 0.3 s"),
        Evaluation(1, {}, {}, math.nan, False, False),
    ]
    with pytest.raises(RuntimeError, match=r"'c'.*every evaluation failed.*diverged at t = 0\.3"):
        select_best("c", evs)
    with pytest.raises(RuntimeError, match="no evaluations"):
        select_best("c", [])


LIMITS = {"peak_torque": 10.0, "torque_variation": 100.0}


@pytest.mark.parametrize(
    "peak, variation, expected",
    [
        (9.0, 90.0, True),
        (10.0, 100.0, True),  # the limits themselves are allowed
        (10.5, 90.0, False),  # mutant: the peak-torque check removed
        (1e6, 0.0, False),
        (9.0, 100.5, False),  # the variation check removed
        (0.0, 1e6, False),
        (11.0, 101.0, False),
    ],
)
def test_within_budget_checks_the_peak_and_the_variation(
    peak: float, variation: float, expected: bool
) -> None:
    assert within_budget(peak, variation, LIMITS) is expected


def test_an_empty_budget_admits_everything() -> None:
    assert within_budget(1e9, 1e9, {}) is True


# --------------------------------------------------------------------------------------------
# disturbances: the held samples have the stated standard deviation
# --------------------------------------------------------------------------------------------


def test_band_limited_noise_samples_have_the_stated_std() -> None:
    """Mutant: the std scaled by 1.1. With K = 60 001 independent samples per joint the sample
    std's relative standard error is 1/√(2K) ≈ 0.29 %, so a 1.5 % tolerance (> 5 σ) holds for
    the right std and fails for one 10 % off."""
    std = np.array([0.3, 2.5, 0.0])
    noise = BandLimitedNoise(std=std, correlation_time=0.01)
    held = noise.samples(600.0, np.random.default_rng(20240611))
    assert held.shape == (60_001, 3)  # ceil(600 / 0.01) + 1
    k = held.shape[0]
    sample_std = held.std(axis=0, ddof=1)
    np.testing.assert_allclose(sample_std[:2], std[:2], rtol=0.015)
    assert np.all(held[:, 2] == 0.0)
    # zero mean: |mean| < 5 standard errors
    assert np.all(np.abs(held[:, :2].mean(axis=0)) < 5 * std[:2] / math.sqrt(k))
    # independent joints and independent successive samples: |correlation| < 5/√K ≈ 0.02
    z = held[:, :2] / std[:2]
    assert abs(np.corrcoef(z[:, 0], z[:, 1])[0, 1]) < 5 / math.sqrt(k)
    for j in range(2):
        assert abs(np.corrcoef(z[:-1, j], z[1:, j])[0, 1]) < 5 / math.sqrt(k)


@pytest.mark.parametrize(
    "duration, expected", [(0.05, 6), (0.0501, 7), (0.01, 2), (0.001, 2), (1.0, 101)]
)
def test_band_limited_noise_covers_the_run(duration: float, expected: int) -> None:
    """K = ceil(duration / T_n) + 1 samples: sample k holds on [k T_n, (k + 1) T_n)."""
    noise = BandLimitedNoise(std=[1.0, 1.0], correlation_time=0.01)
    assert noise.samples(duration, np.random.default_rng(0)).shape == (expected, 2)


def test_band_limited_noise_same_seed_same_samples() -> None:
    noise = BandLimitedNoise(std=[1.0, 2.0], correlation_time=0.005)
    a = noise.samples(1.0, np.random.default_rng(7))
    b = noise.samples(1.0, np.random.default_rng(7))
    c = noise.samples(1.0, np.random.default_rng(8))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


# --------------------------------------------------------------------------------------------
# metrics: the settling band is relative to the size of the move
# --------------------------------------------------------------------------------------------

TAU = 0.4
DT = 1e-4


@pytest.mark.parametrize("move", [0.2, 3.0, -0.2, -3.0])
@pytest.mark.parametrize("band", [0.02, 0.05])
def test_settling_band_is_relative_to_the_move(move: float, band: float) -> None:
    """Mutant: the band ``band`` instead of ``band·|move|``. For a first-order response
    y = y_0 + A(1 − exp(−t/τ)) the error A·exp(−t/τ) enters the band β|A| at t = τ ln(1/β),
    whatever A: τ ln 50 for 2 %, τ ln 20 for 5 %. An absolute band would give τ ln(|A|/β):
    off by τ ln 5 for A = 0.2 and τ ln 3 for A = 3. The linear interpolation between samples
    errs by O(dt²/τ) ≈ 1e-8 s; required 1e-6 s."""
    t = np.arange(0.0, 12 * TAU + DT / 2, DT)
    y0 = 0.7
    y = y0 + move * (1.0 - np.exp(-t / TAU))
    got = settling_time(t, y, y0 + move, band=band)
    assert got == pytest.approx(TAU * math.log(1.0 / band), abs=1e-6)
    # an explicit start gives the same move
    assert settling_time(t, y, y0 + move, start=y0, band=band) == pytest.approx(got, abs=1e-12)


@pytest.mark.parametrize("move", [0.2, 3.0, -3.0])
def test_rise_and_overshoot_are_relative_to_the_move(move: float) -> None:
    """Rise time τ ln 9 (10 % → 90 %) and the second-order overshoot
    100·exp(−ζπ/√(1 − ζ²)) do not depend on the size or sign of the move."""
    t = np.arange(0.0, 12 * TAU + DT / 2, DT)
    y = move * (1.0 - np.exp(-t / TAU))
    assert rise_time(t, y, move) == pytest.approx(TAU * math.log(9.0), abs=1e-6)
    assert overshoot(t, y, move) == 0.0
    zeta, wn = 0.3, 8.0
    wd = wn * math.sqrt(1 - zeta**2)
    phi = math.acos(zeta)
    y2 = move * (1 - np.exp(-zeta * wn * t) * np.sin(wd * t + phi) / math.sqrt(1 - zeta**2))
    expected = 100.0 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    # sampled peak: relative error O((wd dt)²) ≈ 1e-7; required 1e-5
    assert overshoot(t, y2, move) == pytest.approx(expected, rel=1e-5)


# --------------------------------------------------------------------------------------------
# sampled-loop stability: T_s λ_max(M̂⁻¹ G) < 2
# --------------------------------------------------------------------------------------------

TS = 1e-3
#: direction of the torque gain G = c·diag(G_DIR) per joint
G_DIR = np.array([1.0, 0.3])


def _two_link_mass_matrix_at_zero() -> np.ndarray:
    """M(q = 0) of the two-link arm of uniform slender bars, in closed form (not Pinocchio):
    I_i = m_i l_i²/12 about the centre of mass, centres at l_i/2."""
    (l1, l2), (m1, m2) = TWO_LINK_LENGTHS, TWO_LINK_MASSES
    i1, i2 = m1 * l1**2 / 12, m2 * l2**2 / 12
    c1, c2 = l1 / 2, l2 / 2
    m22 = i2 + m2 * c2**2
    m12 = m22 + m2 * l1 * c2  # cos q2 = 1
    m11 = i1 + m1 * c1**2 + i2 + m2 * (l1**2 + c2**2 + 2 * l1 * c2)
    return np.array([[m11, m12], [m12, m22]])


def _critical_scale() -> float:
    """The c at which T_s λ_max(M⁻¹ c·diag(G_DIR)) = 2.

    The eigenvalues λ of M⁻¹G solve det(G − λM) = 0, i.e. for 2×2
    det(M) λ² − (g1 M22 + g2 M11) λ + g1 g2 = 0; λ scales with c.
    """
    m = _two_link_mass_matrix_at_zero()
    g1, g2 = G_DIR
    a = m[0, 0] * m[1, 1] - m[0, 1] ** 2
    b = g1 * m[1, 1] + g2 * m[0, 0]
    lam_max = (b + math.sqrt(b * b - 4 * a * g1 * g2)) / (2 * a)
    return 2.0 / (TS * lam_max)


def _spectral_radius_of_sampled_loop(scale: float) -> float:
    """ρ(I − T_s M⁻¹ G): the sampled S-loop S_{k+1} = (I − T_s M⁻¹G) S_k decays iff ρ < 1."""
    m = _two_link_mass_matrix_at_zero()
    step = np.eye(2) - TS * np.linalg.solve(m, np.diag(scale * G_DIR))
    return float(np.max(np.abs(np.linalg.eigvals(step))))


def test_two_link_mass_matrix_closed_form_matches_the_model() -> None:
    """The closed form used below is the model's M(0) (Pinocchio's CRBA)."""
    np.testing.assert_allclose(
        two_link_arm().mass_matrix(np.zeros(2)), _two_link_mass_matrix_at_zero(), rtol=1e-12
    )


@pytest.mark.parametrize("factor, stable", [(0.99, True), (1.01, False), (0.5, True), (3, False)])
def test_sampled_loop_threshold_is_two(factor: float, stable: bool) -> None:
    """Mutant: the bound 2 raised (to 20, or 3). Gains 1 % below the closed-form critical gain
    are accepted and the discretised loop decays; 1 % above, it diverges and reset() refuses."""
    scale = factor * _critical_scale()
    assert (_spectral_radius_of_sampled_loop(scale) < 1.0) is stable
    model = two_link_arm()
    a = scale * G_DIR
    smc = SlidingModeControl(model, lam=5.0, a=a, k=0.0, switching="sgn")
    aidlc = AdaptiveFuzzySlidingControl(model, lam=5.0, a=a)
    for ctrl in (smc, aidlc):
        if stable:
            ctrl.reset(sample_time=TS)
        else:
            with pytest.raises(InvalidParameterError, match=r"too large for sample_time.*>= 2"):
                ctrl.reset(sample_time=TS)


def test_sampled_loop_gain_of_smc_includes_the_boundary_layer() -> None:
    """Inside the boundary layer SMC's feedback gain is A + K/Φ: A alone at half the critical
    gain is accepted, A + K/Φ at 1.2 times it is refused; with ``sgn`` only A counts."""
    half = 0.5 * _critical_scale() * G_DIR
    k = 0.7 * _critical_scale() * G_DIR * 0.1  # K/Φ = 0.7 × critical with Φ = 0.1
    model = two_link_arm()
    SlidingModeControl(model, a=half, k=0.0, boundary_layer=0.1).reset(sample_time=TS)
    SlidingModeControl(model, a=half, k=k, switching="sgn").reset(sample_time=TS)
    with pytest.raises(InvalidParameterError, match=r"a \+ k / boundary_layer is too large"):
        SlidingModeControl(model, a=half, k=k, boundary_layer=0.1).reset(sample_time=TS)
    # a shorter sample time raises the bound: the same gains at T_s/2 are accepted
    SlidingModeControl(model, a=half, k=k, boundary_layer=0.1).reset(sample_time=TS / 2)
