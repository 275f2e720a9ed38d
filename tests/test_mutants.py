"""Checks that close gaps found by mutation testing (docs/testing.md).

Each test names the mutation it kills and checks the behaviour against an independent truth: a
closed form, a statistic with a stated tolerance, or a hand-written example whose answer follows
from the documented rule.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from armcontrol.controllers import AdaptiveFuzzySlidingControl, SlidingModeControl
from armcontrol.disturbances import (
    BandLimitedNoise,
    ConstantDisturbance,
    SensorNoise,
    nominal_torque_rms,
)
from armcontrol.errors import InvalidParameterError, InvalidTypeError
from armcontrol.metrics import (
    JOINT_METRICS,
    METRIC_DEFINITIONS,
    Metrics,
    compute_metrics,
    iae,
    overshoot,
    peak_torque,
    rise_time,
    settling_time,
    steady_state_error,
    torque_rms,
)
from armcontrol.models import two_link_arm
from armcontrol.models.robots import TWO_LINK_LENGTHS, TWO_LINK_MASSES
from armcontrol.references import Quintic
from armcontrol.simulation.result import SimulationResult

# The tuning mutants (min → max, either budget check removed) are killed by the fast tests of
# tests/test_tuning.py (test_select_best_takes_the_lowest_feasible_objective,
# test_tune_takes_the_best_point_within_the_budget) and by the slower
# tests/test_experiments.py::test_tune_takes_the_best_point_within_the_budget.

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


def test_nominal_torque_rms_is_the_rms_of_rnea_along_the_reference() -> None:
    """τ_nom = M(q_d) q̈_d + N(q_d, q̇_d), here from Pinocchio's RNEA on the quintic written
    out by hand (s = 10x³ − 15x⁴ + 6x⁵), sampled every 1 ms on [0, 0.8] s (801 samples,
    the move takes 0.5 s, then holds against gravity)."""
    model = two_link_arm()
    start, goal, dur = np.array([0.3, -0.4]), np.array([1.1, 0.5]), 0.5
    ref = Quintic(start, goal, duration=dur)
    t = np.arange(801) * 1e-3
    x = np.clip(t / dur, 0.0, 1.0)[:, None]
    q = start + (10 * x**3 - 15 * x**4 + 6 * x**5) * (goal - start)
    dq = 30 * x**2 * (1 - x) ** 2 / dur * (goal - start)
    ddq = 60 * x * (1 - x) * (1 - 2 * x) / dur**2 * (goal - start)
    pm = model.pinocchio_model
    data = pm.createData()
    tau = np.array([pin.rnea(pm, data, q[k], dq[k], ddq[k]) for k in range(t.shape[0])])
    expected = np.sqrt(np.mean(tau**2, axis=0))
    np.testing.assert_allclose(nominal_torque_rms(model, ref, 0.8), expected, rtol=1e-9)
    noise = BandLimitedNoise.relative_to_nominal(model, ref, 0.8, level=0.4, correlation_time=0.02)
    np.testing.assert_allclose(noise.std, 0.4 * expected, rtol=1e-9)
    assert noise.correlation_time == 0.02
    assert np.all(BandLimitedNoise.relative_to_nominal(model, ref, 0.8, level=0.0).std == 0.0)
    with pytest.raises(InvalidParameterError, match="level"):
        BandLimitedNoise.relative_to_nominal(model, ref, 0.8, level=-0.1)
    for bad in ({"duration": 0.0}, {"sample_time": -1e-3}):
        kwargs = {"duration": 0.8, "sample_time": 1e-3, **bad}
        with pytest.raises(InvalidParameterError, match=next(iter(bad))):
            nominal_torque_rms(model, ref, kwargs.pop("duration"), **kwargs)


def test_noise_hold_steps_and_checks() -> None:
    noise = BandLimitedNoise(std=[1.0, 0.5], correlation_time=0.01)
    assert noise.n_joints == 2
    assert noise.hold_steps(1e-3) == 10
    assert noise.hold_steps(0.01) == 1
    for step in (3e-3, 0.02, 0.015):  # not a whole number of steps, or fewer than one
        with pytest.raises(InvalidParameterError, match="whole number of integration steps"):
            noise.hold_steps(step)
    with pytest.raises(InvalidParameterError, match="std must be >= 0"):
        BandLimitedNoise(std=[1.0, -0.1])
    with pytest.raises(InvalidParameterError, match="correlation_time"):
        BandLimitedNoise(std=[1.0], correlation_time=0.0)
    with pytest.raises(InvalidParameterError, match="duration"):
        noise.samples(0.0, np.random.default_rng(0))


def test_constant_disturbance_is_one_held_value() -> None:
    d = ConstantDisturbance(torque=[1.5, -2.0])
    assert d.n_joints == 2
    assert d.hold_steps(1e-3) >= 10**15  # longer than any run
    held = d.samples(10.0, np.random.default_rng(0))
    np.testing.assert_array_equal(held, [[1.5, -2.0]])
    held[0, 0] = 99.0  # a copy: the disturbance is not changed
    np.testing.assert_array_equal(d.torque, [1.5, -2.0])


def test_sensor_noise_arrays() -> None:
    q, dq = SensorNoise(q_std=1e-3, dq_std=[0.1, 0.2]).arrays(2)
    np.testing.assert_array_equal(q, [1e-3, 1e-3])
    np.testing.assert_array_equal(dq, [0.1, 0.2])
    for bad in ({"q_std": -1e-3}, {"dq_std": [0.1, -0.2]}):
        with pytest.raises(InvalidParameterError, match="q_std and dq_std must be >= 0"):
            SensorNoise(**bad).arrays(2)  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="dq_std"):
        SensorNoise(dq_std=[0.1, 0.2, 0.3]).arrays(2)


def _arm_and_move() -> tuple[object, Quintic]:
    return two_link_arm(), Quintic(np.array([0.3, -0.4]), np.array([1.1, 0.5]), duration=0.5)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (
            lambda m, r: nominal_torque_rms(None, r, 1.0),
            "model must be a Manipulator, got NoneType",
        ),
        (
            lambda m, r: nominal_torque_rms(m, None, 1.0),
            "reference must be a Reference, got NoneType",
        ),
        (lambda m, r: nominal_torque_rms(m, r, -1.0), "duration must be finite and > 0, got -1.0"),
        (
            lambda m, r: nominal_torque_rms(m, r, 1.0, sample_time=0.0),
            "sample_time must be finite and > 0, got 0.0",
        ),
        (  # 1e10 samples of t, q_d, dq_d, ddq_d and tau on 2 joints: 72 B each, 671 GiB
            lambda m, r: nominal_torque_rms(m, r, 1e7),
            "duration = 1e+07 s at sample_time = 0.001 s is 1e+10 samples; the nominal torque "
            "along it would take 671 GiB (> MAX_NOMINAL_BYTES = 4 GiB)",
        ),
        (
            lambda m, r: BandLimitedNoise.relative_to_nominal(m, r, 1.0, level=10.5),
            "level = 10.5 exceeds MAX_DISTURBANCE_LEVEL = 10: the noise std would be 10.5 times "
            "the RMS of the torque the move needs (the paper's level is 0.4)",
        ),
        (
            lambda m, r: BandLimitedNoise.relative_to_nominal(m, r, 1.0, level=-1.0),
            "level must be finite and >= 0, got -1.0",
        ),
        (
            lambda m, r: BandLimitedNoise(std="a"),  # type: ignore[arg-type]
            "std must be a number or an array of numbers, got 'a' of type str",
        ),
        (
            lambda m, r: BandLimitedNoise(std=[1.0], correlation_time=-1.0),
            "correlation_time must be finite and > 0, got -1.0",
        ),
        (
            lambda m, r: BandLimitedNoise(std=[1.0]).samples(-1.0, np.random.default_rng(0)),
            "duration must be finite and > 0, got -1.0",
        ),
        (
            lambda m, r: ConstantDisturbance(torque="x"),  # type: ignore[arg-type]
            "torque must be a number or an array of numbers, got 'x' of type str",
        ),
        (
            lambda m, r: ConstantDisturbance(torque=[[1.0]]),
            "torque must have shape (n,), got shape (1, 1)",
        ),
        (
            lambda m, r: SensorNoise(q_std="x"),  # type: ignore[arg-type]
            "q_std must be a number or an array of numbers, got 'x' of type str",
        ),
        (
            lambda m, r: SensorNoise(dq_std="x"),  # type: ignore[arg-type]
            "dq_std must be a number or an array of numbers, got 'x' of type str",
        ),
        (
            lambda m, r: SensorNoise(q_std=[1.0, 2.0, 3.0]).arrays(2),
            "q_std must have shape (2,), got shape (3,)",
        ),
        (
            lambda m, r: SensorNoise(dq_std=[1.0, 2.0, 3.0]).arrays(2),
            "dq_std must have shape (2,), got shape (3,)",
        ),
    ],
)
def test_disturbance_errors_say_exactly_what_was_expected(call: object, message: str) -> None:
    with pytest.raises((InvalidParameterError, InvalidTypeError)) as info:
        call(*_arm_and_move())  # type: ignore[operator]
    assert str(info.value) == message


def test_noise_defaults_and_closed_limits() -> None:
    """The paper's defaults (level 0.4, T_n = 10 ms); the limits' own values are allowed; the
    nominal torque is sampled at the ``sample_time`` asked for."""
    model, ref = _arm_and_move()
    rms = nominal_torque_rms(model, ref, 0.8)
    noise = BandLimitedNoise.relative_to_nominal(model, ref, 0.8)
    np.testing.assert_allclose(noise.std, 0.4 * rms, rtol=1e-12)
    assert noise.correlation_time == 0.01
    assert BandLimitedNoise(std=[1.0]).correlation_time == 0.01
    at_limit = BandLimitedNoise.relative_to_nominal(model, ref, 0.8, level=10.0)
    np.testing.assert_allclose(at_limit.std, 10.0 * rms, rtol=1e-12)
    coarse = nominal_torque_rms(model, ref, 0.8, sample_time=0.1)  # 9 samples
    assert not np.allclose(coarse, rms, rtol=1e-3)
    noise = BandLimitedNoise.relative_to_nominal(model, ref, 0.8, sample_time=0.1)
    np.testing.assert_allclose(noise.std, 0.4 * coarse, rtol=1e-12)
    # a hold within 1e-6 of a whole number of steps is that number
    assert BandLimitedNoise(std=[1.0], correlation_time=0.01 + 1e-10).hold_steps(1e-3) == 10
    assert ConstantDisturbance(torque=[1.0]).hold_steps(1e-3) == 2**62
    assert SensorNoise().arrays(2)[0].tolist() == [0.0, 0.0]  # zero std is allowed
    q, dq = SensorNoise(q_std=0.0, dq_std=[0.0, 0.1]).arrays(2)
    assert q.tolist() == [0.0, 0.0] and dq.tolist() == [0.0, 0.1]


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


def test_sampled_loop_refusal_states_the_product() -> None:
    """The message prints T_s·λ_max, here 3 (the gain at 1.5 × the critical one)."""
    a = 1.5 * _critical_scale() * G_DIR
    with pytest.raises(InvalidParameterError) as info:
        SlidingModeControl(two_link_arm(), a=a, k=0.0, switching="sgn").reset(sample_time=TS)
    assert "T_s·λ_max(M̂⁻¹·gain) = 3 >= 2 makes the sampled loop diverge" in str(info.value)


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


# --------------------------------------------------------------------------------------------
# metrics: every error message in full, edges of the settings, records that start at t_0 > 0
# --------------------------------------------------------------------------------------------

T11 = np.linspace(0.0, 1.0, 11)


def _result(
    t: np.ndarray, q: np.ndarray, q_ref: np.ndarray, tau: np.ndarray, ct: np.ndarray | None = None
) -> SimulationResult:
    zeros = np.zeros_like(q)
    return SimulationResult(
        t=t,
        q=q,
        dq=zeros,
        q_ref=q_ref,
        dq_ref=zeros,
        ddq_ref=zeros,
        tau=tau,
        disturbance=np.zeros_like(tau),
        controller_time=np.full(t.shape[0] - 1, 1e-4) if ct is None else ct,
        sample_time=1.0,
    )


def _one_joint() -> SimulationResult:
    t = np.array([0.0, 1.0, 2.0, 3.0])
    q = np.array([[0.0], [0.5], [1.0], [1.0]])
    return _result(t, q, np.ones((4, 1)), np.array([[1.0], [2.0], [-1.0]]))


def _metrics(**changes: object) -> Metrics:
    kwargs: dict[str, object] = {name: [1.0, 2.0] for name in JOINT_METRICS}
    kwargs.update(totals=dict.fromkeys(JOINT_METRICS, 3.0))
    kwargs.update(controller_time_mean=1e-4, controller_time_max=2e-4)
    kwargs.update(changes)
    return Metrics(**kwargs)  # type: ignore[arg-type]


def _totals_message() -> str:
    return f"totals must have exactly the keys {list(JOINT_METRICS)}, got ['iae']"


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: iae([0.0], [1.0]), "t must have at least 2 samples, got 1"),
        (
            lambda: iae([0.0, 0.1, 0.2, 0.2, 0.3], np.zeros(5)),
            "t must be strictly increasing, but t[3] = 0.2 <= t[2] = 0.2",
        ),
        (
            lambda: iae([0.0, 0.1, 0.2, 0.15, 0.3], np.zeros(5)),
            "t must be strictly increasing, but t[3] = 0.15 <= t[2] = 0.2",
        ),
        (lambda: overshoot(T11, T11[:-1], 1.0), "y must have the same length as t (11), got 10"),
        (lambda: peak_torque([]), "tau must have at least 1 sample(s), got 0"),
        (lambda: torque_rms([]), "tau must have at least 1 sample(s), got 0"),
        (
            lambda: torque_rms([1.0, 2.0], [0.0, 1.0]),
            "t must have len(tau) + 1 = 3 samples (interval boundaries), got 2",
        ),
        (lambda: settling_time(T11, T11, 1.0, band=0.0), "band must lie in (0, 1), got 0.0"),
        (lambda: settling_time(T11, T11, 1.0, band=1.0), "band must lie in (0, 1), got 1.0"),
        (lambda: rise_time(T11, T11, 1.0, low=1.0), "low must lie in [0, 1), got 1.0"),
        (lambda: rise_time(T11, T11, 1.0, high=0.0), "high must lie in (0, 1], got 0.0"),
        (
            lambda: rise_time(T11, T11, 1.0, low=0.5, high=0.5),
            "low must be < high, got low=0.5, high=0.5",
        ),
        (lambda: steady_state_error(T11, T11, window=0.0), "window must lie in (0, 1], got 0.0"),
        (lambda: compute_metrics(_one_joint(), band=0.0), "band must lie in (0, 1), got 0.0"),
        (lambda: compute_metrics(_one_joint(), band=1.0), "band must lie in (0, 1), got 1.0"),
        (lambda: compute_metrics(_one_joint(), low=1.0), "low must lie in [0, 1), got 1.0"),
        (lambda: compute_metrics(_one_joint(), high=0.0), "high must lie in (0, 1], got 0.0"),
        (
            lambda: compute_metrics(_one_joint(), low=0.4, high=0.4),
            "low must be < high, got low=0.4, high=0.4",
        ),
        (lambda: compute_metrics(_one_joint(), window=0.0), "window must lie in (0, 1], got 0.0"),
        (lambda: compute_metrics("run"), "result must be a SimulationResult, got str"),
        (
            lambda: compute_metrics(
                _result(T11[:4], np.zeros((4, 2)), np.zeros((4, 2)), np.zeros((4, 2)))
            ),
            "result.tau must have shape (3, n) with n >= 1, got shape (4, 2)",
        ),
        (
            lambda: compute_metrics(
                _result(T11[:4], np.zeros((4, 2)), np.zeros((4, 1)), np.zeros((3, 2)))
            ),
            "result.q_ref must have n = 2 columns (like result.q), got 1",
        ),
        (
            lambda: compute_metrics(
                _result(T11[:4], np.zeros((4, 1)), np.ones((4, 1)), np.zeros((3, 1)), np.zeros(2))
            ),
            "result.controller_time must have shape (3,), got shape (2,)",
        ),
        (
            lambda: compute_metrics(
                _result(
                    T11[:4],
                    np.zeros((4, 1)),
                    np.ones((4, 1)),
                    np.zeros((3, 1)),
                    np.array([0, np.nan, 0]),
                )
            ),
            "result.controller_time must be finite",
        ),
        (
            lambda: _metrics(overshoot=[[1.0], [2.0]]),
            "overshoot must have shape (n,), got shape (2, 1)",
        ),
        (lambda: _metrics(itae=[1.0, 2.0, 3.0]), "itae must have shape (2,), got shape (3,)"),
        (lambda: _metrics(totals={"iae": 1.0}), _totals_message()),
        (
            lambda: _metrics().joint("iea"),
            f"name must be one of {list(JOINT_METRICS)}, got 'iea'",
        ),
        (lambda: _metrics().table(precision=0), "precision must be an integer >= 1, got 0"),
        (
            lambda: _metrics().table(precision=True),
            "precision must be an integer >= 1, got True of type bool",
        ),
        (
            lambda: _metrics().table(precision=2.0),
            "precision must be an integer >= 1, got 2.0 of type float",
        ),
        (
            lambda: _metrics().table(["a"]),
            "joint_names must have 2 entries (one per joint), got 1",
        ),
    ],
)
def test_metrics_errors_say_exactly_what_was_expected(call: object, message: str) -> None:
    with pytest.raises((InvalidParameterError, InvalidTypeError)) as info:
        call()  # type: ignore[operator]
    assert str(info.value) == message


def test_metrics_settings_accept_their_closed_ends() -> None:
    """low = 0, high = 1 and window = 1 are allowed (the intervals are [0, 1), (0, 1], (0, 1])."""
    m = compute_metrics(_one_joint(), low=0.0, high=1.0, window=1.0)
    assert m.rise_time[0] == pytest.approx(2.0)  # 0 % at t = 0, 100 % at t = 2
    assert m.steady_state_error[0] == pytest.approx((1.0 + 0.5 + 0.0 + 0.0) / 4)
    assert rise_time(T11, T11, 1.0, low=0.0, high=1.0) == pytest.approx(1.0)
    assert steady_state_error(T11, T11, window=1.0) == pytest.approx(0.5)


def test_a_single_joint_result_is_measured() -> None:
    m = compute_metrics(_one_joint())
    assert m.n_joints == 1
    assert m.iae[0] == pytest.approx(1.0)  # e = [1, .5, 0, 0]: trapezoids .75 + .25
    assert m.peak_torque[0] == 2.0


def test_metrics_arrays_are_float_copies() -> None:
    ints = {key: [1, 2] for key in JOINT_METRICS}
    m = _metrics(**ints)
    for name in JOINT_METRICS:
        assert m.joint(name).dtype == np.float64


def test_records_that_start_after_zero() -> None:
    """t_0 = 5 s: durations are t_{K−1} − t_0, not t_{K−1} + t_0."""
    t = 5.0 + np.array([0.0, 1.0, 3.0])  # intervals of 1 s and 2 s
    assert torque_rms([3.0, 0.0], t) == pytest.approx(math.sqrt(9.0 / 3.0))
    # window 50 % of 3 s: samples at t >= 6.5, i.e. only the last one
    assert steady_state_error(t, [4.0, 2.0, 1.0], window=0.5) == 1.0
    # window 2/3 of 3 s: samples at t >= 6, the edge sample included
    assert steady_state_error(t, [4.0, 2.0, 1.0], window=2 / 3) == 1.5


def test_steady_state_window_edge_tolerance_is_relative_to_the_record() -> None:
    """A sample 5e-8 s before the window's edge on a 100 s record is inside it (the edge has a
    relative tolerance of 1e-9 of the record, 1e-7 s here)."""
    t = np.array([0.0, 70.0 - 5e-8, 100.0])
    assert steady_state_error(t, [9.0, 2.0, 4.0], window=0.3) == 3.0


def test_a_sample_on_the_band_edge_is_inside() -> None:
    """|y − target| = β|A| counts as inside: y = [0, 0.9, 0.75, 1] with β = 0.25 leaves the
    band for the last time between t = 0 and t = 1 (through 0.75 at t = 0.75/0.9)."""
    t = np.array([0.0, 1.0, 2.0, 3.0])
    y = np.array([0.0, 0.9, 0.75, 1.0])
    assert settling_time(t, y, 1.0, band=0.25) == pytest.approx(0.75 / 0.9, rel=1e-12)


def test_rise_time_with_an_explicit_start() -> None:
    """The move goes from ``start``, not y[0]. y = 0.5 + t²/2 towards 1: from start = 0 the
    10 % level is passed at the first sample and the 90 % level at t = √0.8; from y[0] = 0.5
    the levels are t² = 0.1 and t² = 0.9. (A straight line would not tell them apart: its rise
    time is the same from any start.)"""
    t = np.linspace(0.0, 1.0, 100_001)
    y = 0.5 + 0.5 * t**2
    assert rise_time(t, y, 1.0, start=0.0) == pytest.approx(math.sqrt(0.8), abs=1e-8)
    assert rise_time(t, y, 1.0) == pytest.approx(math.sqrt(0.9) - math.sqrt(0.1), abs=1e-8)


def test_compute_metrics_on_a_tracked_reference_and_uneven_samples() -> None:
    """The move is q[0] → q_ref[-1] (not q_ref[1] or q_ref[-2]); the torque RMS weighs each
    held value by its interval."""
    t = np.array([0.0, 1.0, 3.0, 4.0])
    q_ref = np.array([[0.2, 1.0], [0.6, 1.0], [1.0, 1.0], [1.0, 0.0]])
    q = np.array([[0.0, 0.0], [0.5, 0.4], [1.2, 0.0], [1.0, 0.0]])
    tau = np.array([[2.0, 1.0], [1.0, 1.0], [0.0, 1.0]])
    m = compute_metrics(_result(t, q, q_ref, tau))
    # joint 0 moves 0 → 1: overshoot 20 %; joint 1 ends where it started: does not move
    assert m.overshoot[0] == pytest.approx(20.0)
    assert math.isnan(m.overshoot[1])
    assert m.totals["overshoot"] == pytest.approx(20.0)
    # joint 0: Σ τ² Δt / 4 = (4·1 + 1·2 + 0·1) / 4
    assert m.torque_rms[0] == pytest.approx(math.sqrt(6.0 / 4.0))


def test_metrics_table_layout() -> None:
    """Columns: the metric left-aligned, values right-aligned to the widest cell, two spaces
    between; a rule of dashes under the header; default precision 4 significant digits."""
    m = _metrics(iae=[1.23456, 20.0], totals={**dict.fromkeys(JOINT_METRICS, 3.0), "iae": 21.23456})
    lines = m.table(legend=False).splitlines()
    # widths: 24 (steady_state_error [rad]), 5 (1.235), 2 (q2, 20), 6 (0.0001)
    assert lines[0] == "metric" + " " * 18 + "     q1  q2   total"
    assert lines[1] == "-" * 24 + "  -----  --  ------"
    assert "iae [rad·s]               1.235  20   21.23" in lines
    assert "overshoot [%]                 1   2       3" in lines
    assert lines[-1] == "controller_time_max [s]       -   -  0.0002"
    # precision 1 is allowed: 1.23456 → "1", 20 and 21.23456 → "2e+01"
    row = next(r for r in m.table(legend=False, precision=1).splitlines() if r.startswith("iae"))
    assert row.split()[2:] == ["1", "2e+01", "2e+01"]
    legend = m.table().splitlines()
    key_width = max(len(k) for k in METRIC_DEFINITIONS)
    assert legend[len(lines)] == ""
    first = next(iter(METRIC_DEFINITIONS))
    assert legend[len(lines) + 1] == f"{first.ljust(key_width)}  {METRIC_DEFINITIONS[first]}"
    assert legend[-4] == (
        "total: sum over joints (iae, ise, itae, torque_variation); max over the moving"
    )
    assert legend[-3] == (
        "       joints, nan if one of them is nan (overshoot, rise_time, settling_time);"
    )
    assert legend[-2] == (
        "       max (peak_torque); max |.| (steady_state_error); RMS over all joints and"
    )
    assert legend[-1] == "       samples (rms_error, torque_rms)"
    for settings in ({"band": 0.05}, {"rise_low": 0.2}, {"rise_high": 0.8}, {"window": 0.1}):
        text = _metrics(**settings).table()
        assert text.splitlines()[-1].startswith("settings: band=")
        assert text.splitlines()[-1].endswith("(the definitions above quote the defaults)")
    assert _metrics(window=0.1).table().splitlines()[-1] == (
        "settings: band=0.02, rise 0.1-0.9, window=0.1 (the definitions above quote the defaults)"
    )
