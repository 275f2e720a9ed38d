"""AIDLC (method.md C4): the adaptation law, the Lyapunov argument where it is exact, the
eq 62–64 ultimate bound on an uncertain plant, parameter drift under the paper's 40 % noise,
the safeguards (θ0, projection, σ-modification, dead zone) and the N̂_base options.

Notation: S = ė + Λe, ζ_j(S_j) the normalised Gaussian basis of joint j (eq 54),
K_j(S_j) = θ_jᵀζ_j(S_j) (eq 53), θ̇_j = γ_j S_j ζ_j(S_j) (eq 55), integrated once per sample by
forward Euler: τ_k uses θ_k, then θ_{k+1} = θ_k + T_s θ̇_k.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from armcontrol.controllers import (
    AdaptiveFuzzySlidingControl,
    FuzzyNonlinearEstimator,
    SlidingModeControl,
    suggest_gains,
)
from armcontrol.disturbances import BandLimitedNoise, ConstantDisturbance
from armcontrol.fuzzy import normalized_gaussian_basis
from armcontrol.models import ROBOTS, Manipulator, puma560_friction
from armcontrol.references import Quintic, Step
from armcontrol.simulation import Plant, SimulationResult, simulate

TS = 1e-3


@functools.cache
def robot(name: str) -> Manipulator:
    return ROBOTS[name]()


def home(model: Manipulator) -> np.ndarray:
    if model.n_joints == 2:
        return np.array([0.3, -0.4])
    return model.poses["ready"].copy()


def inputs_with_surface(model: Manipulator, S: np.ndarray, seed: int = 0) -> tuple:
    """(t, q, q̇, q_d, q̇_d, q̈_d) with e = 0 and ė = S, so the controller sees exactly S."""
    rng = np.random.default_rng(seed)
    n = model.n_joints
    q_d = home(model) + rng.uniform(-0.3, 0.3, n)
    dq_d = rng.uniform(-0.5, 0.5, n)
    ddq_d = rng.uniform(-1.0, 1.0, n)
    return 0.0, q_d.copy(), dq_d - S, q_d, dq_d, ddq_d


def basis(ctrl: AdaptiveFuzzySlidingControl, S: np.ndarray) -> np.ndarray:
    """ζ_j(S_j), (n, M), from the NumPy fuzzy library (independent of the compiled law)."""
    return normalized_gaussian_basis(S, ctrl.centers, ctrl.widths)


def compensation(theta: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """K_j = θ_jᵀζ_j (eq 53)."""
    return np.einsum("ij,ij->i", theta, zeta)


def law_rate(ctrl: AdaptiveFuzzySlidingControl, S: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """θ̇ as the compiled law applies it: (θ_1 − θ_0) / T_s for one step from θ_0 = theta with
    the surface held at S."""
    _, nxt, _ = ctrl.step(theta.reshape(-1), *inputs_with_surface(ctrl.model, S), sample_time=TS)
    return (nxt.reshape(theta.shape) - theta) / TS


# -------------------------------------------------------------------------------------------
# Adaptation law: sign and rate
# -------------------------------------------------------------------------------------------


@pytest.mark.parametrize("robot_name", ["two-link", "puma560-3dof"])
def test_adaptation_rate_and_sign_direct(robot_name: str) -> None:
    model = robot(robot_name)
    n = model.n_joints
    rng = np.random.default_rng(11)
    gamma = rng.uniform(10.0, 80.0, n)
    ctrl = AdaptiveFuzzySlidingControl(model, adaptation_rate=gamma)
    for S in (rng.uniform(-0.9, 0.9, n), np.array([0.4, -0.25, 0.05][:n])):
        zeta = basis(ctrl, S)
        assert zeta.shape == (n, ctrl.n_sets)
        np.testing.assert_allclose(zeta.sum(axis=1), 1.0, rtol=1e-14)
        assert np.all(zeta > 0)
        # from θ_0 = 0 the step is T_s θ̇ itself (S is rebuilt from q, q̇ to rounding)
        rate = law_rate(ctrl, S, np.zeros((n, ctrl.n_sets)))
        np.testing.assert_allclose(rate, gamma[:, None] * S[:, None] * zeta, rtol=1e-12, atol=0)
        # Every consequent of joint j moves with the sign of S_j ...
        assert np.all(np.sign(rate) == np.sign(S)[:, None])
        # ... so at fixed S_j the compensation K_j = θ_jᵀζ_j changes at dK_j/dt = θ̇_jᵀζ_j
        # = γ_j S_j Σ_i ζ_i², with the sign of S_j: K grows while the joint lags (S_j > 0),
        # and since K enters τ with +, τ_j grows and drives S_j back (M Ṡ = ... − K).
        dK = np.einsum("ij,ij->i", rate, zeta)
        np.testing.assert_allclose(dK, gamma * S * np.sum(zeta**2, axis=1), rtol=1e-12, atol=0)
        assert np.all(np.sign(dK) == np.sign(S))


@pytest.mark.parametrize("robot_name", ["two-link", "puma560-3dof"])
def test_adaptation_one_compute_step(robot_name: str) -> None:
    """Through compute(): with S held at a given vector, θ_1 − θ_0 = T_s γ_j S_j ζ_j(S_j), the
    compensation at that S moves by T_s γ_j S_j Σζ², and τ at the same state moves by exactly
    the change of K (K enters τ with +)."""
    model = robot(robot_name)
    n = model.n_joints
    S = np.array([0.3, -0.2, 0.7][:n])
    gamma = np.array([40.0, 60.0, 25.0][:n])
    rng = np.random.default_rng(12)
    theta0 = rng.normal(size=(n, 5))
    ctrl = AdaptiveFuzzySlidingControl(model, adaptation_rate=gamma, n_sets=5, theta0=theta0)
    ctrl.reset(sample_time=TS, log=True)
    args = inputs_with_surface(model, S)
    zeta = basis(ctrl, S)
    K0 = compensation(theta0, zeta)
    tau0 = ctrl(*args)
    np.testing.assert_allclose(ctrl.signals["sliding_surface"], S, rtol=0, atol=1e-14)
    # τ_0 used θ_0 (S is rebuilt from q, q̇ inside, hence equality only to rounding).
    np.testing.assert_allclose(ctrl.signals["compensation"], K0, rtol=1e-13, atol=1e-15)
    np.testing.assert_array_equal(ctrl.signals["theta"], theta0)
    theta1 = ctrl.theta
    np.testing.assert_allclose(
        theta1 - theta0, TS * gamma[:, None] * S[:, None] * zeta, rtol=1e-9, atol=1e-15
    )
    K1 = compensation(theta1, zeta)
    np.testing.assert_allclose(
        K1 - K0, TS * gamma * S * np.sum(zeta**2, axis=1), rtol=1e-9, atol=1e-15
    )
    assert np.all(np.sign(K1 - K0) == np.sign(S))
    tau1 = ctrl(*args)
    np.testing.assert_allclose(tau1 - tau0, K1 - K0, rtol=1e-7, atol=1e-12)


# -------------------------------------------------------------------------------------------
# Lyapunov argument where it is exact: nominal plant, constant disturbance
# -------------------------------------------------------------------------------------------

#: (robot, constant disturbance d (N·m), initial offset from the set point (rad)).
LYAPUNOV_CASES = {
    "two-link": (np.array([2.0, -1.0]), np.array([0.1, -0.1])),
    "puma560-3dof": (np.array([5.0, -8.0, 3.0]), np.array([0.1, -0.1, 0.1])),
}


@functools.cache
def lyapunov_run(robot_name: str) -> tuple[AdaptiveFuzzySlidingControl, SimulationResult]:
    """Plant = nominal model, no friction, τ_dist = d: with base="model" Δf = −d exactly, so
    θ*_j = −d_j (1, …, 1) gives θ*_jᵀζ_j ≡ −d_j (Σζ = 1) and e_mj ≡ 0 (eq 61)."""
    model = robot(robot_name)
    d, offset = LYAPUNOV_CASES[robot_name]
    q_set = home(model)
    ctrl = AdaptiveFuzzySlidingControl(model, base="model", theta_star=-d)
    res = simulate(
        Plant(model),
        ctrl,
        Step(q_set, q_set),
        duration=5.0,
        disturbance=ConstantDisturbance(d),
        q0=q_set + offset,
    )
    return ctrl, res


@pytest.mark.parametrize("robot_name", sorted(LYAPUNOV_CASES))
def test_lyapunov_function_is_logged_as_documented(robot_name: str) -> None:
    ctrl, res = lyapunov_run(robot_name)
    model = ctrl.model
    d = LYAPUNOV_CASES[robot_name][0]
    V, S, theta = (res.signals[k] for k in ("lyapunov", "sliding_surface", "theta"))
    for k in (0, 1, 250, 2500, len(V) - 1):
        M = model.mass_matrix(res.q[k])
        phi = theta[k] + d[:, None]  # θ − θ*, θ* = −d (1, …, 1)
        want = 0.5 * S[k] @ M @ S[k] + np.sum(np.sum(phi**2, axis=1) / (2 * ctrl.adaptation_rate))
        np.testing.assert_allclose(V[k], want, rtol=1e-12)


@pytest.mark.parametrize("robot_name", sorted(LYAPUNOV_CASES))
def test_lyapunov_function_never_increases(robot_name: str) -> None:
    """V̇ = Σ S_j e_mj − SᵀAS = −SᵀAS <= 0 (eq 61 with e_m = 0).

    Sampling adds two O(T_s²) terms to each step's change of V: the forward-Euler term
    (T_s² γ_j / 2)|S_j ζ_j|² of the θ part, and the zero-order hold of τ over the interval
    (≈ T_s² |S| |τ̇|). Relative to the step's decrease T_s SᵀAS they are of order
    T_s γ |ζ|² / (2a) ≲ 1e-3 and T_s a λ_max(M⁻¹) ≈ 0.44 (two-link) / 0.13 (PUMA), both < 1,
    so V should fall at every sample; the only allowance is rounding of V itself (1e-12 V(0)).
    Measured: max ΔV = −7.6e-13 (two-link), −1.1e-8 (PUMA) -- strictly decreasing.
    """
    ctrl, res = lyapunov_run(robot_name)
    V = res.signals["lyapunov"]
    S = res.signals["sliding_surface"]
    assert V[0] > 0.5  # V(0) ≈ 0.89 (two-link), 9.2 (PUMA): an initial error and θ0 ≠ θ*
    dV = np.diff(V)
    assert np.max(dV) <= 1e-12 * V[0]
    # The decrease is the dissipation ∫SᵀAS dt (V̇ = −SᵀAS), by the left Riemann sum of the
    # samples; its quadrature error is O(T_s) relative (measured 1.4 % two-link, 0.2 % PUMA).
    dissipated = TS * np.sum(np.einsum("kj,j,kj->k", S[:-1], ctrl.a, S[:-1]))
    np.testing.assert_allclose(V[0] - V[-1], dissipated, rtol=0.03)


@pytest.mark.parametrize("robot_name", sorted(LYAPUNOV_CASES))
def test_sliding_surface_vanishes_and_compensation_learns_the_disturbance(
    robot_name: str,
) -> None:
    """S → 0 and K_j(0) = θ_jᵀζ_j(0) → Δf_j = −d_j (at rest M Ṡ = Δf − K(0)). θ itself need
    not reach θ*: only its weighted mean at S = 0 is determined (V(T) stays > 0)."""
    ctrl, res = lyapunov_run(robot_name)
    d = LYAPUNOV_CASES[robot_name][0]
    S = res.signals["sliding_surface"]
    zeta0 = basis(ctrl, np.zeros(ctrl.n_joints))
    K0 = np.einsum("ij,ij->i", res.controller_state["theta"], zeta0)
    # Measured after 5 s: |S| 5.2e-6 / 7.1e-4 rad/s, |K(0) + d| 1.1e-4 / 1.8e-2 N·m
    # (two-link / PUMA; the PUMA converges slower: |K(0) + d| 0.44 at 3 s, 0.087 at 4 s).
    assert np.max(np.abs(S[-1])) < 2e-3
    assert np.max(np.abs(S[-1])) < 1e-2 * np.max(np.abs(S[0]))
    np.testing.assert_allclose(K0, -d, rtol=0, atol=0.01 * np.max(np.abs(d)))
    np.testing.assert_allclose(res.signals["compensation"][-1], -d, atol=0.01 * np.max(np.abs(d)))
    assert res.signals["lyapunov"][-1] > 0.1 * res.signals["lyapunov"][0]  # φ does not vanish


# -------------------------------------------------------------------------------------------
# Uncertain PUMA: the eq 62–64 ultimate bound with e_m estimated from the run
# -------------------------------------------------------------------------------------------


def uncertain_puma() -> tuple[Manipulator, Manipulator, Plant, Quintic]:
    """Plant 20 % heavier, 1 kg payload at the flange, 10 % of the PUMA's joint friction."""
    nominal = robot("puma560-3dof")
    true = nominal.perturbed(mass_scale=1.2, payload_mass=1.0)
    friction = puma560_friction(3).scaled(0.1)
    q_home = home(nominal)
    ref = Quintic(q_home, q_home + np.array([0.5, -0.4, 0.3]), duration=2.0)
    return nominal, true, Plant(true, friction), ref


def test_ultimate_bound_on_the_sliding_surface() -> None:
    """|S_j| <= max|e_mj| / a_j at the end of a run on the uncertain PUMA (eq 62–64).

    e_mj(t) = Δf_j(t) − θ*_jᵀζ_j(S_j(t)) (eq 61) is not observable; it is estimated as follows.

    * Δf: from the closed loop M Ṡ = Δf − (C + A)S − K(S) (eq 59) with the TRUE plant M, C,
      over each sample interval: Ṡ = (S_{k+1} − S_k)/T_s and M, C, S at the interval's midpoint,
      K = K_k (held). This is the Δf the loop actually feels, averaged over the interval, which
      matters because Coulomb friction switches inside intervals once a joint nearly stops;
      a point evaluation of F(q̇_k) then misses it. While the arm moves the estimate agrees
      with the model difference (M − M̂)q̈_r + (C − Ĉ)q̇_r + (G − Ĝ) + F(q̇) at the samples
      (checked below; measured within 0.017 N·m).
    * θ*: a constant θ*_j fitted by least squares to Δf_j over the last 2 s. Once the arm is
      near the goal |S_j| ≲ 0.03 ≪ the set spacing 1/3 of ζ_j, the basis is almost constant
      there and the full M-parameter fit is ill-conditioned (it returns |θ*| ~ 1e8, which
      makes V(0) huge and the bound vacuous in finite time). θ*_j = c_j (1, …, 1) is the
      well-posed choice: θ*_jᵀζ_j = c_j for every S_j, and c_j is the mean of Δf_j.
    * The bound: V̇ = Σ S_j e_mj − SᵀAS (eq 61) is negative when every |S_j| > |e_mj|/a_j;
      with the window's max|e_mj| the paper's region is |S_j| <= max|e_mj| / a_j.

    Measured: max|e_m| ≈ (2.26, 0.83, 0.56) N·m, bound ≈ (0.113, 0.041, 0.028) rad/s,
    max |S| over the last 2 s ≈ (0.025, 0.013, 0.011) rad/s, S(6 s) ≈ (−0.020, −0.012, 0.004).
    """
    nominal, true, plant, ref = uncertain_puma()
    ctrl = AdaptiveFuzzySlidingControl(nominal)
    res = simulate(plant, ctrl, ref, duration=6.0)
    friction = plant.friction
    assert friction is not None
    n_s = res.tau.shape[0]
    lam, a = ctrl.lam, ctrl.a
    S_all = res.error_rate + lam * res.error  # at all N + 1 instants
    np.testing.assert_allclose(res.signals["sliding_surface"], S_all[:-1], rtol=0, atol=1e-15)
    K = res.signals["compensation"]

    def delta_f_closed_loop(k: int) -> np.ndarray:
        q = 0.5 * (res.q[k] + res.q[k + 1])
        dq = 0.5 * (res.dq[k] + res.dq[k + 1])
        s_mid = 0.5 * (S_all[k] + S_all[k + 1])
        s_dot = (S_all[k + 1] - S_all[k]) / TS
        return (
            true.mass_matrix(q) @ s_dot + (true.coriolis_matrix(q, dq) + np.diag(a)) @ s_mid + K[k]
        )

    def delta_f_model(k: int) -> np.ndarray:
        q, dq = res.q[k], res.dq[k]
        e, de = res.error[k], res.error_rate[k]
        dq_r, ddq_r = res.dq_ref[k] + lam * e, res.ddq_ref[k] + lam * de
        return (
            (true.mass_matrix(q) - nominal.mass_matrix(q)) @ ddq_r
            + (true.coriolis_matrix(q, dq) - nominal.coriolis_matrix(q, dq)) @ dq_r
            + true.gravity_torque(q)
            - nominal.gravity_torque(q)
            + friction.torque(dq)
        )

    # Cross-check of the two estimates while the arm moves (away from q̇ = 0).
    moving = range(200, 1800, 20)
    diff = np.array([delta_f_closed_loop(k) - delta_f_model(k) for k in moving])
    size = np.array([delta_f_model(k) for k in moving])
    assert np.max(np.abs(diff)) < 0.05 < 0.1 * np.max(np.abs(size))  # |Δf| up to ≈ 5 N·m

    window = range(n_s - 2000, n_s)  # t in [4, 6) s: the arm holds the goal
    df = np.array([delta_f_closed_loop(k) for k in window])
    c = df.mean(axis=0)  # θ*_j = c_j (1, …, 1): the least-squares constant fit
    e_m = df - c
    bound = np.max(np.abs(e_m), axis=0) / a
    S_win = S_all[n_s - 2000 : n_s]
    assert np.all(np.abs(S_all[n_s]) <= bound)  # at the end of the run
    assert np.all(np.max(np.abs(S_win), axis=0) <= bound)  # and over the whole window
    assert np.all(bound < 0.2)  # not vacuous: S is pinned to a few hundredths of a rad/s
    # The least-squares constant also predicts the final compensation: at equilibrium
    # K + AS + CS ≈ Δf, so K_j ≈ c_j − a_j S_j (within the window's e_m spread).
    np.testing.assert_allclose(
        K[-500:].mean(axis=0) + a * S_win[-500:].mean(axis=0),
        c,
        atol=float(np.max(np.abs(e_m))),
    )


# -------------------------------------------------------------------------------------------
# 60 s with the paper's 40 % noise: projection versus the plain law
# -------------------------------------------------------------------------------------------

NOISE_BOUND = 5.0  # N·m: below the plain law's max |θ| (≈ 7.3 at 20 s), so projection acts
NOISE_SEED = 0


@functools.cache
def noisy_runs() -> dict[str, SimulationResult]:
    """60 s on the uncertain PUMA with BandLimitedNoise.relative_to_nominal(level=0.4)
    (std ≈ (0.08, 5.8, 0.45) N·m: 40 % of the RMS nominal torque, mostly gravity on joint 2).
    """
    nominal, _, plant, ref = uncertain_puma()
    noise = BandLimitedNoise.relative_to_nominal(nominal, ref, 60.0, level=0.4)
    out = {}
    for label, bound in (("plain", None), ("projection", NOISE_BOUND)):
        ctrl = AdaptiveFuzzySlidingControl(nominal, theta_bound=bound)
        out[label] = simulate(plant, ctrl, ref, duration=60.0, disturbance=noise, seed=NOISE_SEED)
    return out


def running_max_theta(res: SimulationResult, times: tuple[float, ...]) -> np.ndarray:
    th = np.abs(res.signals["theta"]).reshape(len(res.tau), -1).max(axis=1)
    return np.array([th[: int(round(t / TS))].max() for t in times])


def test_projection_keeps_theta_in_bounds_under_noise() -> None:
    res = noisy_runs()["projection"]
    theta = res.signals["theta"]
    assert res.completed
    assert np.all(np.isfinite(theta))
    assert np.max(np.abs(theta)) <= NOISE_BOUND
    assert np.max(np.abs(theta)) == NOISE_BOUND  # the projection was active
    assert np.max(np.abs(res.controller_state["theta"])) <= NOISE_BOUND
    # Tracking stays bounded (measured max |e| after 10 s ≈ (0.0011, 0.0118, 0.0028) rad).
    err = np.max(np.abs(res.error[10_000:]), axis=0)
    assert np.all(err < 0.03)
    plain = np.max(np.abs(noisy_runs()["plain"].error[10_000:]), axis=0)
    assert np.all(err < 3.0 * plain + 1e-3)  # clipping θ costs at most a small factor


def test_plain_law_parameter_drift_under_noise() -> None:
    """The plain law (no projection, σ = 0, no dead zone) under 40 % noise: θ keeps growing.

    Measured running max |θ| (N·m) at 20 / 40 / 60 s with seed 0: 7.27 / 7.98 / 8.88 (with
    seed 1: 7.65 / 8.92 / 9.98; with seed 3 it happens to stay at 7.43 from 20 s on). The
    growth is slow (≈ 0.04 N·m/s) and tracking is unaffected over 60 s.
    """
    res = noisy_runs()["plain"]
    theta = res.signals["theta"]
    assert res.completed
    assert np.all(np.isfinite(theta))
    m20, m40, m60 = running_max_theta(res, (20.0, 40.0, 60.0))
    assert m20 < m40 < m60
    assert m60 > 1.1 * m20  # measured ratio 1.22
    assert m60 < 3.0 * m20  # but no blow-up within 60 s
    assert m20 > NOISE_BOUND  # so the projection test above clips
    err = np.max(np.abs(res.error[10_000:]), axis=0)
    assert np.all(err < 0.03)  # measured ≈ (0.0011, 0.0070, 0.0028) rad


# -------------------------------------------------------------------------------------------
# Safeguards and options
# -------------------------------------------------------------------------------------------


def test_theta0_shapes_and_reset() -> None:
    model = robot("puma560-3dof")
    m = 5
    per_joint = np.array([1.0, -2.0, 3.0])
    full = np.arange(15.0).reshape(3, 5)
    for theta0, want in (
        (2.5, np.full((3, m), 2.5)),
        (per_joint, np.repeat(per_joint[:, None], m, axis=1)),
        (full, full),
    ):
        ctrl = AdaptiveFuzzySlidingControl(model, n_sets=m, theta0=theta0)
        ctrl.reset(sample_time=TS)
        np.testing.assert_array_equal(ctrl.theta, want)
        np.testing.assert_array_equal(ctrl.state["theta"], want)
        assert ctrl.parameters()["theta0"] == want.tolist()
        # Adapt a few samples, then reset restores θ0.
        args = inputs_with_surface(model, np.array([0.2, -0.3, 0.1]))
        for _ in range(3):
            ctrl(*args)
        assert not np.array_equal(ctrl.theta, want)
        ctrl.reset(sample_time=TS)
        np.testing.assert_array_equal(ctrl.theta, want)
    # A constant θ0 = c per joint is a constant compensation (the basis sums to 1).
    ctrl = AdaptiveFuzzySlidingControl(model, theta0=per_joint)
    ctrl.reset(sample_time=TS, log=True)
    for S in (np.zeros(3), np.array([0.9, -0.4, 3.0])):
        ctrl.set_state({"theta": np.repeat(per_joint[:, None], ctrl.n_sets, axis=1)})
        ctrl(*inputs_with_surface(model, S))
        np.testing.assert_allclose(ctrl.signals["compensation"], per_joint, rtol=1e-14)


def test_sigma_modification_decays_theta_when_s_is_zero() -> None:
    """With S ≡ 0, θ̇ = −γσθ: each sample multiplies θ by (1 − T_s γ σ), so
    θ(t) = θ0 (1 − T_s γσ)^(t/T_s) ≈ θ0 e^{−γσ t}; the plain law leaves θ unchanged."""
    model = robot("two-link")
    gamma = np.array([50.0, 20.0])
    sigma = 0.2
    theta0 = np.array([[1.0, -2.0, 3.0, 0.5, -0.5], [4.0, 0.0, -1.0, 2.0, 1.0]])
    args = inputs_with_surface(model, np.zeros(2))
    ctrl = AdaptiveFuzzySlidingControl(
        model, n_sets=5, adaptation_rate=gamma, sigma=sigma, theta0=theta0
    )
    plain = AdaptiveFuzzySlidingControl(model, n_sets=5, adaptation_rate=gamma, theta0=theta0)
    for c in (ctrl, plain):
        c.reset(sample_time=TS)
    factor = (1.0 - TS * gamma * sigma)[:, None]
    ctrl(*args)
    np.testing.assert_allclose(ctrl.theta, theta0 * factor, rtol=1e-14)
    steps = 1000
    for _ in range(steps - 1):
        ctrl(*args)
        plain(*args)
    np.testing.assert_allclose(ctrl.theta, theta0 * factor**steps, rtol=1e-12)
    # ≈ e^{−γσ t} at t = 1 s: e^{−10} and e^{−4}; Euler's relative error ≈ (γσ)² T_s t / 2.
    np.testing.assert_allclose(
        ctrl.theta, theta0 * np.exp(-(gamma * sigma)[:, None] * 1.0), rtol=0.06
    )
    np.testing.assert_array_equal(plain.theta, theta0)
    # With S ≠ 0 the rate is γ(Sζ − σθ) (through one step from θ: (θ_1 − θ_0)/T_s loses
    # about |θ|/|T_s θ̇| ≈ 1e3 of the 1e-16 relative precision to cancellation).
    S = np.array([0.3, -0.6])
    zeta = basis(ctrl, S)
    np.testing.assert_allclose(
        law_rate(ctrl, S, ctrl.theta),
        gamma[:, None] * (S[:, None] * zeta - sigma * ctrl.theta),
        rtol=1e-10,
    )


def test_dead_zone_stops_adaptation_inside() -> None:
    model = robot("puma560-3dof")
    dz = np.array([0.1, 0.05, 0.2])
    theta0 = np.random.default_rng(9).normal(size=(3, 7))
    ctrl = AdaptiveFuzzySlidingControl(model, dead_zone=dz, theta0=theta0)
    ctrl.reset(sample_time=TS)
    # Joint 1 inside (|S| < dz), joint 2 exactly on the edge (|S| = dz: still no adaptation,
    # the zone is |S_j| <= dead_zone_j), joint 3 outside.
    S = np.array([-0.09, 0.05, 0.25])
    zeta = basis(ctrl, S)
    rate = law_rate(ctrl, S, np.zeros((3, ctrl.n_sets)))
    np.testing.assert_array_equal(rate[:2], 0.0)
    np.testing.assert_allclose(rate[2], ctrl.adaptation_rate[2] * S[2] * zeta[2], rtol=1e-12)
    # Through compute(), many samples inside the zone: θ stays put, torque still uses K(S).
    S_in = np.array([0.08, -0.04, 0.15])
    args = inputs_with_surface(model, S_in)
    ctrl.reset(sample_time=TS, log=True)
    for _ in range(100):
        ctrl(*args)
    np.testing.assert_array_equal(ctrl.theta, theta0)
    np.testing.assert_allclose(
        ctrl.signals["compensation"], compensation(theta0, basis(ctrl, S_in)), rtol=1e-13
    )
    # One joint outside: only that joint adapts.
    S_out = np.array([0.08, -0.3, 0.15])
    ctrl(*inputs_with_surface(model, S_out))
    changed = np.any(ctrl.theta != theta0, axis=1)
    np.testing.assert_array_equal(changed, [False, True, False])


def test_projection_clips_each_step() -> None:
    model = robot("two-link")
    ctrl = AdaptiveFuzzySlidingControl(
        model, adaptation_rate=1e4, theta_bound=[0.5, 2.0], theta0=[0.4, -1.9]
    )
    ctrl.reset(sample_time=TS)
    args = inputs_with_surface(model, np.array([0.9, -0.9]))
    for _ in range(20):
        ctrl(*args)
    theta = ctrl.theta
    assert np.all(np.abs(theta[0]) <= 0.5) and np.all(np.abs(theta[1]) <= 2.0)
    # The sets near S = ±0.9 are driven hard and clip; θ moves with the sign of S.
    assert np.max(theta[0]) == 0.5 and np.min(theta[1]) == -2.0


@functools.cache
def fuzzy_base(robot_name: str) -> FuzzyNonlinearEstimator:
    return FuzzyNonlinearEstimator(robot(robot_name), 3).fit()


@pytest.mark.parametrize("robot_name", ["two-link", "puma560-3dof"])
@pytest.mark.parametrize("base", ["fuzzy", "model", "gravity", "none"])
def test_every_base_runs_and_is_what_it_says(base: str, robot_name: str) -> None:
    model = robot(robot_name)
    n = model.n_joints
    kw = {"base_estimator": fuzzy_base(robot_name)} if base == "fuzzy" else {}
    ctrl = AdaptiveFuzzySlidingControl(model, base=base, **kw)
    if base == "fuzzy":
        assert ctrl.n_rules == n * ctrl.n_sets + 3 ** (2 * n)
    else:
        assert ctrl.n_rules == n * ctrl.n_sets
    ctrl.reset(sample_time=TS)
    rng = np.random.default_rng(21)
    t, q, dq, q_d, dq_d, ddq_d = 0.0, *rng.uniform(-0.5, 0.5, size=(5, n))
    q, q_d = q + home(model), q_d + home(model)
    e, de = q_d - q, dq_d - dq
    S = de + ctrl.lam * e
    dq_r, ddq_r = dq_d + ctrl.lam * e, ddq_d + ctrl.lam * de
    want_base = {
        "model": model.coriolis_matrix(q, dq) @ dq_r + model.gravity_torque(q),
        "gravity": model.gravity_torque(q),
        "none": np.zeros(n),
        "fuzzy": fuzzy_base(robot_name)(q, dq) if base == "fuzzy" else None,
    }[base]
    K = compensation(ctrl.theta, basis(ctrl, S))
    tau = ctrl(t, q, dq, q_d, dq_d, ddq_d)
    assert tau.shape == (n,) and np.all(np.isfinite(tau))
    want = model.mass_matrix(q) @ ddq_r + want_base + ctrl.a * S + K
    np.testing.assert_allclose(tau, want, rtol=1e-12, atol=1e-10)
    # And in closed loop: a finite 0.3 s run that follows a 0.2 rad move, with gains fast
    # enough for it (poles at -30 rad/s: the base "none" learns all of gravity within it).
    ref = Quintic(home(model), home(model) + 0.2, duration=0.3)
    fast = suggest_gains("aidlc", model, ref, bandwidth=30.0)
    ctrl = AdaptiveFuzzySlidingControl(model, base=base, **fast, **kw)
    res = simulate(Plant(model), ctrl, ref, duration=0.3)
    assert res.completed and np.all(np.isfinite(res.tau))
    assert np.max(np.abs(res.error)) < 0.1


@pytest.mark.parametrize("switching", ["sat", "sgn"])
@pytest.mark.parametrize("robot_name", ["two-link", "puma560-3dof"])
def test_model_base_is_smc_with_adaptive_switching(robot_name: str, switching: str) -> None:
    """base="model": τ_AIDLC − K(S) = τ_SMC − K sat(S/Φ) (or K sgn S) at the same state and
    equal Λ, A: AIDLC is SMC with the switching term replaced by the fuzzy compensator."""
    model = robot(robot_name)
    n = model.n_joints
    rng = np.random.default_rng(31)
    lam = rng.uniform(3.0, 12.0, n)
    a = rng.uniform(5.0, 30.0, n)
    aidlc = AdaptiveFuzzySlidingControl(model, lam=lam, a=a, theta0=rng.normal(size=(n, 7)))
    smc = SlidingModeControl(model, lam=lam, a=a, k=rng.uniform(1.0, 10.0, n), switching=switching)
    for c in (aidlc, smc):
        c.reset(sample_time=TS)
    for _ in range(5):
        q, dq, q_d, dq_d, ddq_d = rng.uniform(-1.0, 1.0, size=(5, n))
        S = (dq_d - dq) + lam * (q_d - q)
        K = compensation(aidlc.theta, basis(aidlc, S))  # θ before the call: τ_k uses θ_k
        tau_a = aidlc(0.0, q, dq, q_d, dq_d, ddq_d)
        tau_s = smc(0.0, q, dq, q_d, dq_d, ddq_d)
        switch = smc.k * (
            np.sign(S) if switching == "sgn" else np.clip(S / smc.boundary_layer, -1, 1)
        )
        scale = 1.0 + np.max(np.abs(tau_s))
        np.testing.assert_allclose(tau_a - K, tau_s - switch, rtol=0, atol=1e-12 * scale)


def test_dead_zone_stops_the_sigma_leak_too() -> None:
    """Inside the dead zone a joint does not adapt at all; outside it, σ still leaks."""
    model = robot("two-link")
    theta0 = np.full((2, 5), 2.0)
    ctrl = AdaptiveFuzzySlidingControl(
        model, n_sets=5, sigma=0.5, dead_zone=[0.1, 0.1], theta0=theta0
    )
    ctrl.reset(sample_time=TS)
    ctrl(*inputs_with_surface(model, np.array([0.05, 0.5])))
    np.testing.assert_array_equal(ctrl.theta[0], theta0[0])
    assert np.all(ctrl.theta[1] != theta0[1])
