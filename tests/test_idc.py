"""Tests of the inverse dynamic (computed-torque) controller, C1 (eq 11–16)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import fsolve

from armcontrol.controllers.idc import InverseDynamicControl
from armcontrol.errors import InvalidParameterError, InvalidTypeError
from armcontrol.models import puma560_3dof, two_link_arm
from armcontrol.references import Quintic, Step
from armcontrol.simulation import Plant, simulate

# --------------------------------------------------------------------------------------------
# the error dynamics ë + K_v ė + K_p e = 0 in closed form (eq 14), per joint
# --------------------------------------------------------------------------------------------


def error_closed_form(t, e0, de0, kp, kv):
    """e(t), ė(t) of ë + kv ė + kp e = 0 with e(0) = e0, ė(0) = de0.

    Roots r = (−kv ± √(kv² − 4kp)) / 2:
    * distinct real r1 ≠ r2: e = A e^{r1 t} + B e^{r2 t}, A = (ė0 − r2 e0)/(r1 − r2), B = e0 − A;
    * repeated r = −ω, ω = kv/2 (kv² = 4kp): e = (e0 + (ė0 + ω e0) t) e^{−ωt};
    * complex −σ ± iω_d: e = e^{−σt}(e0 cos ω_d t + (ė0 + σ e0)/ω_d sin ω_d t).
    """
    disc = kv**2 - 4.0 * kp
    if disc == 0.0:
        w = kv / 2.0
        c = de0 + w * e0
        ex = np.exp(-w * t)
        return (e0 + c * t) * ex, (c - w * (e0 + c * t)) * ex
    if disc > 0.0:
        r1, r2 = (-kv + np.sqrt(disc)) / 2.0, (-kv - np.sqrt(disc)) / 2.0
        a = (de0 - r2 * e0) / (r1 - r2)
        b = e0 - a
        return (
            a * np.exp(r1 * t) + b * np.exp(r2 * t),
            a * r1 * np.exp(r1 * t) + b * r2 * np.exp(r2 * t),
        )
    s, wd = kv / 2.0, np.sqrt(-disc) / 2.0
    b = (de0 + s * e0) / wd
    ex, c, sn = np.exp(-s * t), np.cos(wd * t), np.sin(wd * t)
    return ex * (e0 * c + b * sn), ex * (-s * (e0 * c + b * sn) + wd * (b * c - e0 * sn))


def test_closed_form_solves_the_ode():
    """The helper itself: residual of ë + kv ė + kp e by differencing ė, all three root cases."""
    t = np.linspace(0.0, 2.0, 2001)
    for kp, kv in ((100.0, 25.0), (100.0, 20.0), (150.0, 15.0)):
        e, de = error_closed_form(t, 0.1, -0.3, kp, kv)
        assert e[0] == pytest.approx(0.1) and de[0] == pytest.approx(-0.3)
        np.testing.assert_allclose(np.gradient(e, t)[1:-1], de[1:-1], atol=1e-4)
        dde = np.gradient(de, t)
        np.testing.assert_allclose((dde + kv * de + kp * e)[1:-1], 0.0, atol=2e-2)


def impulse_response_l1(kp, kv):
    """(∫₀^∞ |h| dt, ∫₀^∞ |ḣ| dt) of h, the impulse response of 1/(s² + kv s + kp);
    ∫|h| = 1/kp for real roots (h ≥ 0)."""
    t = np.linspace(0.0, 40.0 / kv, 400_001)
    h, dh = error_closed_form(t, 0.0, 1.0, kp, kv)
    dt = t[1] - t[0]
    return float(np.sum(np.abs(h)) * dt), float(np.sum(np.abs(dh)) * dt)


def zoh_bound(robot, ref, t, e, de, kp, kv, ts):
    """A priori bounds on |e_sampled − e_continuous| and |ė_sampled − ė_continuous| per joint
    from the zero-order hold.

    With a perfect model, q̈(t_k) = v_k exactly at each sample. Inside [t_k, t_k + T_s) the
    torque is held, so q̈ drifts at the rate a_h = d/dt[M⁻¹(q)(τ_k − N(q, q̇))] (τ fixed),
    while the continuous law would have q̈ = v(t) drifting at the rate q⃛. Averaged over an
    interval the input to the error dynamics is therefore off by (T_s/2)(a_h − q⃛) plus a
    zero-mean sawtooth whose effect is O(T_s²). The error dynamics are decoupled per joint with
    impulse response h, so |Δe_j| ≤ (T_s/2) max_t |a_h − q⃛|_j ∫|h_j| and likewise |Δė_j| with
    ∫|ḣ_j|. Evaluated here along the
    continuous (analytic) trajectory, q = q_d − e, and q⃛ = q⃛_d − e⃛ with e⃛ = −kv ë − kp ė.
    """
    q_d, dq_d, ddq_d = ref.evaluate(t)
    hh = 1e-6
    jerk_d = (ref.evaluate(t + hh)[2] - ref.evaluate(t - hh)[2]) / (2 * hh)
    dde = -kv * de - kp * e
    ddde = -kv * dde - kp * de
    q, dq, ddq, jerk = q_d - e, dq_d - de, ddq_d - dde, jerk_d - ddde
    eps = 1e-6
    rate = np.empty_like(q)
    for k in range(t.size):
        tau = robot.inverse_dynamics(q[k], dq[k], ddq[k])
        a_plus = robot.forward_dynamics(q[k] + eps * dq[k], dq[k] + eps * ddq[k], tau)
        a_minus = robot.forward_dynamics(q[k] - eps * dq[k], dq[k] - eps * ddq[k], tau)
        rate[k] = (a_plus - a_minus) / (2 * eps) - jerk[k]
    l1 = np.array([impulse_response_l1(a, b) for a, b in zip(kp, kv, strict=True)])
    forcing = 0.5 * ts * np.abs(rate).max(axis=0)
    return forcing * l1[:, 0], forcing * l1[:, 1]


CASES = {
    # two-link: joint 1 distinct real roots (−5, −20), joint 2 repeated (−10, −10)
    "two_link": (two_link_arm, [0.5, 0.3], [100.0, 100.0], [25.0, 20.0], [0.1, -0.15]),
    # 3-joint PUMA: repeated, distinct, complex (−7.5 ± 9.68i)
    "puma3": (
        puma560_3dof,
        [0.2, 0.5, -0.8],
        [100.0, 100.0, 150.0],
        [20.0, 25.0, 15.0],
        [0.1, -0.1, 0.15],
    ),
}


@pytest.mark.parametrize("reference", ["constant", "quintic"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_perfect_model_error_follows_eq14(case, reference):
    """Plant model == nominal model, no friction, no disturbance, q0 = q_d(0) − e0, q̇0 = q̇_d(0).

    Deviation from the closed form at T_s = 1e-4 is 1.4e-5 … 5.4e-5 rad (|e0| = 0.1–0.15 rad);
    the bound of :func:`zoh_bound` is 1e-4 … 1.6e-4 (dominated by the initial jerk
    q⃛(0) = −e⃛(0) = −kp kv e0). Halving T_s to 1e-4 from 2e-4 halves the deviation (ratio 2.000),
    so what is left is the O(T_s) of the hold and not a model or controller error.
    """
    factory, qd, kp, kv, e0 = CASES[case]
    robot = factory()
    qd, kp, kv, e0 = (np.array(x, dtype=float) for x in (qd, kp, kv, e0))
    ref = Step(qd, qd) if reference == "constant" else Quintic(qd, qd + 0.4, duration=1.0)
    ctrl = InverseDynamicControl(robot, kp=kp, kv=kv)
    deviations = {}
    for ts in (2e-4, 1e-4):
        res = simulate(
            Plant(robot), ctrl, ref, duration=1.0, sample_time=ts, q0=ref.evaluate(0.0)[0] - e0
        )
        cols = [error_closed_form(res.t, e0[j], 0.0, kp[j], kv[j]) for j in range(robot.n_joints)]
        e = np.column_stack([c[0] for c in cols])
        de = np.column_stack([c[1] for c in cols])
        deviations[ts] = np.abs(res.error - e).max(axis=0)
        if ts == 1e-4:
            every = slice(None, None, 20)
            bound, bound_rate = zoh_bound(robot, ref, res.t[every], e[every], de[every], kp, kv, ts)
            assert np.all(deviations[ts] <= bound), (deviations[ts], bound)
            rate_dev = np.abs(res.error_rate - de).max(axis=0)
            assert np.all(rate_dev <= bound_rate), (rate_dev, bound_rate)
            # and the error really was large at first and has been driven down
            np.testing.assert_allclose(res.error[0], e0, atol=1e-15)
            assert np.all(np.abs(res.error[-1]) < 0.02 * np.abs(e0))
    ratio = deviations[2e-4] / deviations[1e-4]
    np.testing.assert_allclose(ratio, 2.0, rtol=0.05)


# --------------------------------------------------------------------------------------------
# PID versus PD under a model error
# --------------------------------------------------------------------------------------------


def test_pid_removes_steady_state_error_pd_does_not():
    """Plant: the two-link arm with a 0.5 kg payload at the tool; controller: the nominal arm.
    At rest the PD law balances M̂(q) K_p e + Ĝ(q) = G(q), an offset solved for here
    (≈ (−0.017, 0.163) rad); the integral action drives it to 0 (closed-loop poles of
    s³ + 20s² + 100s + 200 at −13.8 and −3.1 ± 2.2i for the nominal model)."""
    nominal = two_link_arm()
    true = nominal.perturbed(payload_mass=0.5)
    qd = np.array([0.5, 0.3])
    kp, kv, ki = 100.0, 20.0, 200.0
    ref = Step(qd, qd)
    pd = simulate(Plant(true), InverseDynamicControl(nominal, kp, kv), ref, duration=6.0)
    pid = simulate(Plant(true), InverseDynamicControl(nominal, kp, kv, ki), ref, duration=6.0)

    def balance(q):
        return (
            nominal.mass_matrix(q) @ (kp * (qd - q))
            + nominal.gravity_torque(q)
            - true.gravity_torque(q)
        )

    e_pd = qd - fsolve(balance, qd, xtol=1e-12)
    assert np.abs(e_pd).max() > 0.1
    np.testing.assert_allclose(pd.error[-1], e_pd, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(pd.error[-1000:], np.tile(e_pd, (1000, 1)), atol=1e-8)  # settled
    assert np.abs(pid.error[-1]).max() < 1e-4
    assert np.abs(pid.error[-1]).max() < 1e-3 * np.abs(e_pd).max()
    # at rest with e = 0 the integral alone balances the model error: M̂(q_d) K_i ∫e = ΔG(q_d)
    delta_g = true.gravity_torque(qd) - nominal.gravity_torque(qd)
    np.testing.assert_allclose(
        ki * pid.controller_state["error_integral"],
        np.linalg.solve(nominal.mass_matrix(qd), delta_g),
        rtol=1e-3,
    )


# --------------------------------------------------------------------------------------------
# the controller on its own
# --------------------------------------------------------------------------------------------


@pytest.fixture
def two_link():
    return two_link_arm()


def test_call_equals_model_expression(two_link):
    rng = np.random.default_rng(42)
    kp, kv = np.array([50.0, 80.0]), np.array([12.0, 15.0])
    ctrl = InverseDynamicControl(two_link, kp=kp, kv=kv)
    ctrl.reset(1e-3)
    for _ in range(50):
        q, dq, qd, dqd, ddqd = (rng.uniform(-2, 2, 2) for _ in range(5))
        tau = ctrl(0.0, list(q), list(dq), list(qd), list(dqd), list(ddqd))
        assert isinstance(tau, np.ndarray) and tau.shape == (2,)
        v = ddqd + kv * (dqd - dq) + kp * (qd - q)
        expected = two_link.mass_matrix(q) @ v + two_link.nonlinear_effects(q, dq)
        np.testing.assert_allclose(tau, expected, rtol=0, atol=1e-10)


def test_pid_integral_rectangle_rule(two_link):
    """I_k = I_{k−1} + T_s e_k, and I_k already enters τ_k; reset clears it."""
    ts, ki = 2e-3, np.array([30.0, 40.0])
    ctrl = InverseDynamicControl(two_link, kp=10.0, kv=5.0, ki=ki)
    ctrl.reset(ts)
    q, dq = np.array([0.1, 0.2]), np.zeros(2)
    e1, e2 = np.array([0.3, -0.1]), np.array([0.2, 0.4])
    z = np.zeros(2)
    tau1 = ctrl(0.0, q, dq, q + e1, z, z)
    v1 = 10.0 * e1 + ki * ts * e1
    np.testing.assert_allclose(tau1, two_link.inverse_dynamics(q, dq, v1), atol=1e-12)
    ctrl(ts, q, dq, q + e2, z, z)
    np.testing.assert_allclose(ctrl.state["error_integral"], ts * (e1 + e2), atol=1e-15)
    ctrl.reset(ts)
    np.testing.assert_array_equal(ctrl.state["error_integral"], 0.0)
    assert ctrl.parameters() == {"kp": [10.0, 10.0], "kv": [5.0, 5.0], "ki": [30.0, 40.0]}


@pytest.mark.parametrize("ki, grows", [(0.0, False), ([0.0, 5.0], True)])
def test_the_pd_form_keeps_its_integral_at_the_start(two_link, ki, grows):
    """With ki = 0 on every joint (the PD form) the integral is not accumulated: the state a
    run reports stays at its start; one joint with ki > 0 makes it the rectangle rule on
    every joint (a joint's own ki = 0 then only keeps its integral out of τ)."""
    ts = 1e-3
    ctrl = InverseDynamicControl(two_link, kp=10.0, kv=5.0, ki=ki)
    ctrl.reset(ts)
    q, z = np.array([0.1, 0.2]), np.zeros(2)
    errors = [np.array([0.3, -0.1]), np.array([0.2, 0.4]), np.array([-0.5, 0.1])]
    for k, e in enumerate(errors):
        ctrl(k * ts, q, z, q + e, z, z)
    want = ts * np.sum(errors, axis=0) if grows else np.zeros(2)
    np.testing.assert_allclose(ctrl.state["error_integral"], want, rtol=0, atol=1e-15)


def test_call_before_reset_raises(two_link):
    ctrl = InverseDynamicControl(two_link)
    with pytest.raises(InvalidParameterError, match="reset"):
        ctrl(0.0, [0, 0], [0, 0], [0, 0], [0, 0], [0, 0])


@pytest.mark.parametrize(
    ("args", "name"),
    [
        (([0, 0, 0], [0, 0], [0, 0], [0, 0], [0, 0]), "q"),
        (([0, 0], [np.nan, 0], [0, 0], [0, 0], [0, 0]), "dq"),
        (([0, 0], [0, 0], [[0, 0]], [0, 0], [0, 0]), "q_d"),
        (([0, 0], [0, 0], [0, 0], [0], [0, 0]), "dq_d"),
        (([0, 0], [0, 0], [0, 0], [0, 0], [np.inf, 0]), "ddq_d"),
    ],
)
def test_call_validation(two_link, args, name):
    ctrl = InverseDynamicControl(two_link)
    ctrl.reset(1e-3)
    with pytest.raises(InvalidParameterError, match=rf"^{name} must"):
        ctrl(0.0, *args)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"kp": 0.0}, "kp"),
        ({"kp": [-1.0, 1.0]}, "kp"),
        ({"kp": [1.0, 1.0, 1.0]}, "kp"),
        ({"kv": 0.0}, "kv"),
        ({"kv": -3.0}, "kv"),
        ({"kv": np.nan}, "kv"),
        ({"ki": -1.0}, "ki"),
        ({"ki": [0.0, -0.1]}, "ki"),
    ],
)
def test_gain_validation(two_link, kwargs, name):
    with pytest.raises(InvalidParameterError, match=rf"^{name} must"):
        InverseDynamicControl(two_link, **kwargs)


def test_constructor_misc(two_link):
    with pytest.raises(TypeError):
        InverseDynamicControl(two_link, kd=3.0)  # type: ignore[call-arg]
    with pytest.raises(InvalidTypeError, match="model"):
        InverseDynamicControl("two-link")  # type: ignore[arg-type]
    ctrl = InverseDynamicControl(two_link)
    with pytest.raises(InvalidParameterError, match="sample_time"):
        ctrl.reset(0.0)
    ctrl.reset(1e-3, log=True)
    ctrl(0.0, [0, 0], [0, 0], [0.1, 0.2], [0, 0], [0, 0])
    np.testing.assert_allclose(ctrl.signals["error"], [0.1, 0.2])
