"""Tests of armcontrol.simulation: energy conservation, RK4 order, the sampled loop's timing and
zero-order hold, the disturbance, failures and argument validation."""

from __future__ import annotations

import itertools
import threading
from typing import Any

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from armcontrol.controllers import make_controller
from armcontrol.controllers.base import Controller, Layout, StaticController
from armcontrol.controllers.idc import InverseDynamicControl
from armcontrol.disturbances import BandLimitedNoise, SensorNoise
from armcontrol.errors import InvalidParameterError, InvalidTypeError, SimulationError
from armcontrol.models import (
    DHLink,
    JointFriction,
    LinkInertial,
    Manipulator,
    from_dh,
    puma560,
    puma560_3dof,
    puma560_friction,
    two_link_arm,
)
from armcontrol.references import Quintic, Reference, Step
from armcontrol.simulation import Plant, SimulationResult, rk4_step, simulate
from helpers import InPython

# --------------------------------------------------------------------------------------------
# test controllers and a one-link arm
# --------------------------------------------------------------------------------------------


class ZeroTorque(StaticController):
    name = "zero"

    def torque(self, t, q, dq, q_d, dq_d, ddq_d):
        return np.zeros(self.n_joints)


class ConstantTorque(StaticController):
    name = "constant"

    def __init__(self, model, tau):
        super().__init__(model)
        self.tau = np.asarray(tau, dtype=float)

    def torque(self, t, q, dq, q_d, dq_d, ddq_d):
        return self.tau.copy()


class Recorder(Controller):
    """τ = a + b t (depends on t, so a re-evaluation inside an interval would show); counts its
    calls in its explicit state and logs the t it was given."""

    name = "recorder"

    def __init__(self, model, a=1.0, b=2.0):
        super().__init__(model)
        self.a, self.b = a, b

    @property
    def state_layout(self) -> Layout:
        return Layout((("calls", ()),))

    def step(self, state, t, q, dq, q_d, dq_d, ddq_d, *, sample_time, log=False):
        signals = {"t": np.array(t), "q": q.copy()} if log else {}
        return np.full(self.n_joints, self.a + self.b * t), state + 1.0, signals


class Failing(StaticController):
    """Returns ``bad`` from ``t_fail`` on, zeros before."""

    name = "failing"

    def __init__(self, model, t_fail, bad):
        super().__init__(model)
        self.t_fail, self.bad = t_fail, np.asarray(bad, dtype=float)

    def torque(self, t, q, dq, q_d, dq_d, ddq_d):
        return self.bad.copy() if t >= self.t_fail - 1e-12 else np.zeros(self.n_joints)


ROD_M, ROD_L = 2.0, 0.5
ROD_I = ROD_M * ROD_L**2 / 3  # slender rod about its end


def one_link(gravity=(0.0, 0.0, 0.0)):
    return from_dh(
        [DHLink(d=0.0, a=ROD_L, alpha=0.0)],
        [
            LinkInertial(
                ROD_M, (-ROD_L / 2, 0.0, 0.0), (0.0, ROD_M * ROD_L**2 / 12, ROD_M * ROD_L**2 / 12)
            )
        ],
        gravity=gravity,
        name="rod",
    )


HOLD = Step([0.0], [0.0])


# --------------------------------------------------------------------------------------------
# energy and integration order
# --------------------------------------------------------------------------------------------


def test_energy_conserved_in_free_motion(two_link):
    """No friction, zero torque, released from q0 = (1.2, 0.4) rad with q̇0 = (0.5, −1) rad/s.

    The potential is zero at the base origin; this state has E(0) ≈ 24.2 J (≫ 0, mostly
    potential), so |E(t) − E(0)| / |E(0)| is a well-posed relative drift. The arm swings
    chaotically (|q̇| reaches ~40 rad/s, far past the arm's stated range and speed: no limit
    check); RK4 at h = 1 ms drifts ~1e-7 of E(0) over 10 s.
    """
    plant = Plant(two_link)
    q0, dq0 = np.array([1.2, 0.4]), np.array([0.5, -1.0])
    res = simulate(
        plant,
        ZeroTorque(two_link),
        Step([0.0, 0.0], [0.0, 0.0]),
        duration=10.0,
        sample_time=1e-3,
        substeps=1,
        q0=q0,
        dq0=dq0,
        position_bound=1e6,
        limit_margin=None,
    )
    assert res.completed
    E = np.array([plant.energy(q, dq) for q, dq in zip(res.q, res.dq, strict=True)])
    assert abs(E[0]) > 20.0
    assert E[0] == pytest.approx(two_link.kinetic_energy(q0, dq0) + two_link.potential_energy(q0))
    assert np.abs(res.dq).max() > 10.0  # it really moved
    assert np.abs(E - E[0]).max() < 1e-6 * abs(E[0])
    np.testing.assert_array_equal(res.tau, 0.0)


def test_viscous_friction_dissipates_energy(two_link):
    friction = JointFriction(viscous=[0.2, 0.1], coulomb_positive=[0, 0], coulomb_negative=[0, 0])
    plant = Plant(two_link, friction)
    res = simulate(
        plant,
        ZeroTorque(two_link),
        Step([0.0, 0.0], [0.0, 0.0]),
        duration=2.0,
        q0=[1.2, 0.4],
        dq0=[0.5, -1.0],
        limit_margin=None,  # a free fall, faster than the arm's stated speed
    )
    E = np.array([plant.energy(q, dq) for q, dq in zip(res.q, res.dq, strict=True)])
    # dE/dt = −q̇ᵀ B q̇ ≤ 0; per step, RK4 error ~1e-10 J at most
    assert np.all(np.diff(E) <= 1e-9)
    assert E[-1] < E[0] - 0.5


def _one_link_exact(t, q0, dq0, tau, b):
    """I q̈ = τ − b q̇: q̇ = τ/b + (q̇0 − τ/b) e^{−λt}, q = q0 + τ t / b + (q̇0 − τ/b)(1 − e^{−λt})/λ,
    λ = b / I."""
    lam, vinf = b / ROD_I, tau / b
    decay = np.exp(-lam * t)
    return q0 + vinf * t + (dq0 - vinf) * (1 - decay) / lam, vinf + (dq0 - vinf) * decay


def test_rk4_fourth_order_linear_closed_form():
    """One link without gravity, viscous friction b, constant torque: closed-form solution.
    λh = 0.12 and 0.06 (λ = b/I = 6 /s); the max error over [0, 2] s drops by 16 ± 2 when the
    step is halved (by 2⁴ = 16 up to O(λh) corrections; measured 16.8)."""
    arm = one_link()
    b, tau, q0, dq0 = 1.0, 0.7, 0.1, -0.5
    plant = Plant(arm, JointFriction(viscous=[b], coulomb_positive=[0.0], coulomb_negative=[0.0]))
    errors = []
    for substeps in (1, 2):
        res = simulate(
            plant,
            ConstantTorque(arm, [tau]),
            HOLD,
            duration=2.0,
            sample_time=0.02,
            substeps=substeps,
            q0=[q0],
            dq0=[dq0],
        )
        q_ex, dq_ex = _one_link_exact(res.t, q0, dq0, tau, b)
        errors.append(max(np.abs(res.q[:, 0] - q_ex).max(), np.abs(res.dq[:, 0] - dq_ex).max()))
    assert errors[0] > 1e-8  # well above rounding, so the ratio means something
    assert 14.0 <= errors[0] / errors[1] <= 18.0


def test_rk4_fourth_order_nonlinear_pendulum():
    """One link under gravity from q0 = −0.5 rad (1.07 rad from hanging): reference by DOP853
    at rtol = atol = 1e-13; h = 10, 5, 2.5 ms (substeps 2, 4, 8 of T_s = 20 ms). Measured ratios
    15.7 and 15.9."""
    arm = one_link(gravity=(0.0, -9.81, 0.0))
    plant = Plant(arm)

    def f(_t, x):
        return [x[1], arm.forward_dynamics([x[0]], [x[1]], [0.0])[0]]

    sol = solve_ivp(
        f, (0.0, 2.0), [-0.5, 0.0], method="DOP853", rtol=1e-13, atol=1e-13, dense_output=True
    )
    errors = []
    for substeps in (2, 4, 8):
        res = simulate(
            plant,
            ZeroTorque(arm),
            HOLD,
            duration=2.0,
            sample_time=0.02,
            substeps=substeps,
            q0=[-0.5],
            dq0=[0.0],
        )
        x = sol.sol(res.t)
        errors.append(np.hypot(res.q[:, 0] - x[0], res.dq[:, 0] - x[1]).max())
    assert errors[-1] > 1e-10
    for coarse, fine in itertools.pairwise(errors):
        assert 14.0 <= coarse / fine <= 18.0


# --------------------------------------------------------------------------------------------
# the sampled loop: timing and zero-order hold
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("substeps", [1, 4])
def test_controller_called_once_per_sample_with_held_torque(substeps):
    """I q̈ = τ_k on [t_k, t_k+1), τ_k = a + b t_k: RK4 is exact for a constant acceleration, so
    q_{k+1} = q_k + q̇_k T_s + τ_k T_s² / 2I and q̇_{k+1} = q̇_k + τ_k T_s / I to rounding. A
    τ re-evaluated inside the interval (τ(t) = a + b t) would differ by b T_s² / 2I per step in q̇."""
    arm = one_link()
    ts, n = 0.01, 50
    ctrl = Recorder(arm, a=1.0, b=2.0)
    res = simulate(
        Plant(arm),
        ctrl,
        HOLD,
        duration=n * ts,
        sample_time=ts,
        substeps=substeps,
        q0=[0.3],
        dq0=[-0.2],
    )
    assert int(res.controller_state["calls"]) == n
    assert (
        ctrl.state_vector.size == 0 and ctrl.sample_time is None
    )  # the caller's object is untouched
    np.testing.assert_array_equal(res.signals["t"], np.arange(n) * ts)
    np.testing.assert_array_equal(res.t, np.arange(n + 1) * ts)
    np.testing.assert_array_equal(res.t_control, np.arange(n) * ts)
    assert res.tau.shape == (n, 1) and res.q.shape == (n + 1, 1)
    np.testing.assert_allclose(res.tau[:, 0], 1.0 + 2.0 * np.arange(n) * ts, rtol=0, atol=1e-15)
    # the controller saw the true state at each sample (no sensor noise)
    np.testing.assert_array_equal(res.signals["q"], res.q[:-1])
    q, dq = 0.3, -0.2
    q_exp, dq_exp = [q], [dq]
    for k in range(n):
        tau = 1.0 + 2.0 * k * ts
        q, dq = q + dq * ts + tau * ts**2 / (2 * ROD_I), dq + tau * ts / ROD_I
        q_exp.append(q)
        dq_exp.append(dq)
    np.testing.assert_allclose(res.q[:, 0], q_exp, rtol=0, atol=1e-13)
    np.testing.assert_allclose(res.dq[:, 0], dq_exp, rtol=0, atol=1e-13)
    # ...and not the continuously applied τ(t): that is b T_s² / 2I = 7.5e-4 rad/s off per step
    dq_cont = -0.2 + (1.0 * res.t + res.t**2) / ROD_I
    assert np.abs(res.dq[:, 0] - dq_cont).max() > 1e-2


def test_duration_must_be_whole_samples(two_link):
    """Nothing is rounded silently: a duration that is not a whole number of samples is refused,
    and one that is (up to float rounding, e.g. 0.3 / 1e-3) runs exactly that many samples."""
    with pytest.raises(InvalidParameterError, match=r"duration must be a whole number"):
        simulate(
            Plant(two_link),
            ZeroTorque(two_link),
            Step([0, 0], [0, 0]),
            duration=0.01049,
            sample_time=1e-3,
        )
    res = simulate(
        Plant(two_link),
        ZeroTorque(two_link),
        Step([0, 0], [0, 0]),
        duration=0.3,
        sample_time=1e-3,
    )
    assert res.tau.shape[0] == 300 and res.t[-1] == pytest.approx(0.3)


def test_step_reference_starts_before_the_step(two_link):
    """With a step at t = 0 the default initial state is the step's start, not its goal."""
    res = simulate(
        Plant(two_link), ZeroTorque(two_link), Step([0.1, 0.2], [0.5, 0.5]), duration=0.01
    )
    np.testing.assert_array_equal(res.q[0], [0.1, 0.2])
    np.testing.assert_array_equal(res.q_ref[0], [0.5, 0.5])


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [({"disturbance": np.ones(2)}, "disturbance"), ({"sensor_noise": 0.1}, "sensor_noise")],
)
def test_wrong_disturbance_or_noise_type_is_named(two_link, kwargs, name):
    with pytest.raises(InvalidTypeError, match=name):
        simulate(
            Plant(two_link), ZeroTorque(two_link), Step([0, 0], [0, 0]), duration=0.01, **kwargs
        )


# --------------------------------------------------------------------------------------------
# disturbance and sensor noise
# --------------------------------------------------------------------------------------------


def test_band_limited_noise_std():
    """1e5 samples: the sample std has relative standard error 1/√(2N) ≈ 0.22 %, so ±2 % is
    ~9 standard errors."""
    noise = BandLimitedNoise(std=[0.5, 3.0, 0.0], correlation_time=1e-3)
    x = noise.samples(99.9995, np.random.default_rng(123))
    assert x.shape == (100_001, 3)  # ceil(duration / T_n) + 1
    np.testing.assert_allclose(x.std(axis=0)[:2], [0.5, 3.0], rtol=0.02)
    np.testing.assert_array_equal(x[:, 2], 0.0)
    assert np.abs(x.mean(axis=0)[:2]).max() < 4 * 3.0 / np.sqrt(x.shape[0])
    # independent samples: lag-1 autocorrelation ~ N(0, 1/N)
    c = np.corrcoef(x[:-1, 1], x[1:, 1])[0, 1]
    assert abs(c) < 5 / np.sqrt(x.shape[0])


@pytest.fixture(scope="module")
def idc_setup():
    robot = puma560_3dof()
    ref = Quintic(start=[0.0, 0.3, -0.5], goal=[0.5, 0.8, -1.0], duration=0.5)
    return robot, Plant(robot), InverseDynamicControl(robot, kp=100.0, kv=20.0), ref


def test_disturbance_held_over_correlation_time(idc_setup):
    _, plant, ctrl, ref = idc_setup
    ts = 1e-3
    noise = BandLimitedNoise(std=[2.0, 2.0, 1.0], correlation_time=10 * ts)
    res = simulate(plant, ctrl, ref, duration=0.3, sample_time=ts, disturbance=noise, seed=7)
    d = res.disturbance
    assert d.shape == (300, 3)
    blocks = d.reshape(30, 10, 3)
    np.testing.assert_array_equal(blocks, np.repeat(blocks[:, :1], 10, axis=1))
    assert np.all(np.diff(blocks[:, 0], axis=0) != 0.0)  # a new value every 10 samples
    # the logged values are the simulator's draws from the seed's first spawned stream
    rng = np.random.default_rng(np.random.SeedSequence(7).spawn(2)[0])
    np.testing.assert_array_equal(blocks[:, 0], noise.samples(0.3, rng)[:30])


def test_disturbance_enters_plant_input():
    """One link, no gravity, no friction, zero controller: q̇(t_N) = T_s Σ d_k / I (RK4 exact)."""
    arm = one_link()
    ts = 1e-3
    noise = BandLimitedNoise(std=[1.0], correlation_time=ts)
    res = simulate(
        Plant(arm),
        ZeroTorque(arm),
        HOLD,
        duration=0.2,
        sample_time=ts,
        substeps=2,
        disturbance=noise,
        seed=3,
        q0=[0.0],
        dq0=[0.0],
    )
    np.testing.assert_allclose(
        res.dq[1:, 0], np.cumsum(res.disturbance[:, 0]) * ts / ROD_I, rtol=0, atol=1e-13
    )


def test_seed_reproducibility(idc_setup):
    _, plant, ctrl, ref = idc_setup
    noise = BandLimitedNoise(std=[2.0, 2.0, 1.0], correlation_time=0.01)
    sensor = SensorNoise(q_std=1e-3, dq_std=1e-2)
    kw = {"duration": 0.3, "disturbance": noise}

    a = simulate(plant, ctrl, ref, seed=11, sensor_noise=sensor, **kw)
    b = simulate(plant, ctrl, ref, seed=11, sensor_noise=sensor, **kw)
    c = simulate(plant, ctrl, ref, seed=12, sensor_noise=sensor, **kw)
    quiet = simulate(plant, ctrl, ref, seed=11, **kw)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.tau, b.tau)
    np.testing.assert_array_equal(a.disturbance, b.disturbance)
    assert not np.array_equal(a.q, c.q)
    assert not np.array_equal(a.disturbance, c.disturbance)
    # sensor noise draws from its own stream: same disturbance, different closed loop
    np.testing.assert_array_equal(a.disturbance, quiet.disturbance)
    assert not np.array_equal(a.tau, quiet.tau)


# --------------------------------------------------------------------------------------------
# failure
# --------------------------------------------------------------------------------------------


def test_huge_torque_raises_with_partial_result(two_link):
    """1e5 N·m on joint 2 from t = 0.05 s: q̈₂ ≈ (M⁻¹)₂₂ 1e5 ≈ 2e6 rad/s², so |q̇₂| > 1000 rad/s
    after one 1 ms step, while |q̇₁| ≈ |(M⁻¹)₁₂| 1e5 · 1e-3 ≈ 500 stays below."""
    ts = 1e-3
    ctrl = Failing(two_link, t_fail=0.05, bad=[0.0, 1e5])
    with pytest.raises(SimulationError) as info:
        simulate(
            Plant(two_link),
            ctrl,
            Step([0.0, 0.0], [0.0, 0.0]),
            duration=1.0,
            sample_time=ts,
            q0=[0.0, 0.0],
        )
    exc = info.value
    assert exc.time == pytest.approx(0.051, abs=1e-12)
    assert exc.joint == 1
    assert "t = 0.051" in str(exc) and "joint 2" in str(exc) and "dq" in str(exc)
    res = exc.result
    assert isinstance(res, SimulationResult) and res.completed is False
    assert res.t[-1] == exc.time
    assert len(res.t) == 52 and res.q.shape == (52, 2) and res.tau.shape == (51, 2)
    assert res.disturbance.shape == (51, 2) and res.controller_time.shape == (51,)
    np.testing.assert_array_equal(res.tau[-1], [0.0, 1e5])
    np.testing.assert_array_equal(res.tau[:-1], 0.0)
    assert abs(res.dq[-1, 1]) > 1000 and abs(res.dq[-1, 0]) < 1000
    assert np.all(np.isfinite(res.q))


def test_nan_torque_raises(two_link):
    ts = 1e-3
    ctrl = Failing(two_link, t_fail=0.02, bad=[np.nan, 0.0])
    with pytest.raises(
        SimulationError, match=r"t = 0\.021 s: joint 1 q = nan is not finite"
    ) as info:
        simulate(Plant(two_link), ctrl, Step([0.0, 0.0], [0.0, 0.0]), duration=0.1, sample_time=ts)
    exc = info.value
    assert exc.joint == 0 and exc.time == pytest.approx(0.021)
    assert exc.result.completed is False and exc.result.q.shape == (22, 2)
    assert isinstance(exc, RuntimeError)


def test_position_bound(two_link):
    with pytest.raises(SimulationError) as info:
        simulate(
            Plant(two_link),
            ZeroTorque(two_link),
            Step([0, 0], [0, 0]),
            duration=1.0,
            q0=[0.0, 0.0],
            dq0=[5.0, 0.0],
            position_bound=0.5,
        )
    exc = info.value
    assert exc.joint == 0 and "exceeds the bound 0.5 rad" in str(exc)
    assert np.abs(exc.result.q[-1, 0]) > 0.5 and np.all(np.abs(exc.result.q[:-1, 0]) <= 0.5)
    assert exc.result.t[-1] == exc.time


# --------------------------------------------------------------------------------------------
# validation
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"sample_time": 0.0}, "sample_time"),
        ({"sample_time": -1e-3}, "sample_time"),
        ({"sample_time": np.nan}, "sample_time"),
        ({"substeps": 0}, "substeps"),
        ({"duration": -1.0}, "duration"),
        ({"duration": 0.0}, "duration"),
        ({"duration": 1e-4}, "duration"),  # rounds to zero samples
        ({"seed": -1}, "seed"),
        ({"q0": [0.0, 0.0, 0.0]}, "q0"),
        ({"dq0": [np.nan, 0.0]}, "dq0"),
        ({"position_bound": 0.0}, "position_bound"),
        ({"velocity_bound": -1.0}, "velocity_bound"),
        (
            {"disturbance": BandLimitedNoise(std=[1.0, 1.0], correlation_time=1.5e-3)},
            "correlation_time",
        ),
        (
            {
                "disturbance": BandLimitedNoise(std=[1.0, 1.0], correlation_time=2.5e-4),
                "substeps": 2,
            },
            "correlation_time",
        ),
        ({"disturbance": BandLimitedNoise(std=[1.0, 1.0, 1.0])}, "disturbance"),
        ({"sensor_noise": SensorNoise(q_std=-1.0)}, "q_std"),
    ],
)
def test_simulate_validation(two_link, kwargs, name):
    args = {"duration": 0.01, "sample_time": 1e-3, **kwargs}
    with pytest.raises(InvalidParameterError, match=name):
        simulate(Plant(two_link), ZeroTorque(two_link), Step([0, 0], [0, 0]), **args)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [({"substeps": 1.5}, "substeps"), ({"seed": 1.0}, "seed"), ({"duration": "1"}, "duration")],
)
def test_simulate_wrong_types_are_type_errors(two_link, kwargs, name):
    args = {"duration": 0.01, "sample_time": 1e-3, **kwargs}
    with pytest.raises(InvalidTypeError, match=name):
        simulate(Plant(two_link), ZeroTorque(two_link), Step([0, 0], [0, 0]), **args)


def test_correlation_time_multiple_of_substep_is_accepted(two_link):
    noise = BandLimitedNoise(std=[1.0, 1.0], correlation_time=5e-4)
    res = simulate(
        Plant(two_link),
        InverseDynamicControl(two_link),
        Step([0, 0], [0, 0]),
        duration=0.01,
        substeps=2,
        disturbance=noise,
    )
    assert res.completed


def test_mismatched_joint_counts(two_link):
    three = puma560_3dof()
    plant = Plant(two_link)
    with pytest.raises(InvalidParameterError, match="joint counts"):
        simulate(plant, ZeroTorque(three), Step([0, 0], [0, 0]), duration=0.01)
    with pytest.raises(InvalidParameterError, match="joint counts"):
        simulate(plant, ZeroTorque(two_link), Step([0, 0, 0], [0, 0, 0]), duration=0.01)
    with pytest.raises(InvalidParameterError, match="friction"):
        Plant(two_link, JointFriction([0, 0, 0], [0, 0, 0], [0, 0, 0]))
    with pytest.raises(InvalidTypeError, match="model"):
        Plant("two-link")  # type: ignore[arg-type]
    with pytest.raises(InvalidTypeError, match="plant"):
        simulate(object(), ZeroTorque(two_link), Step([0, 0], [0, 0]), duration=0.01)  # type: ignore[arg-type]
    with pytest.raises(InvalidTypeError, match="controller"):
        simulate(plant, object(), Step([0, 0], [0, 0]), duration=0.01)  # type: ignore[arg-type]
    with pytest.raises(InvalidTypeError, match="reference"):
        simulate(plant, ZeroTorque(two_link), object(), duration=0.01)  # type: ignore[arg-type]


def test_wrong_torque_shape(two_link):
    with pytest.raises(InvalidParameterError, match="torque of shape"):
        simulate(
            Plant(two_link),
            ConstantTorque(two_link, [0.0, 0.0, 0.0]),
            Step([0, 0], [0, 0]),
            duration=0.01,
        )


def test_wrong_torque_shape_later_in_the_run_is_caught() -> None:
    class Shrinks(StaticController):
        def torque(self, t, q, dq, q_d, dq_d, ddq_d):  # type: ignore[no-untyped-def]
            return np.zeros(2) if t < 0.005 else np.array([1.0])

    robot = two_link_arm()
    with pytest.raises(InvalidParameterError, match=r"shape \(1,\) at t = 0.005"):
        simulate(Plant(robot), Shrinks(robot), Step([0, 0], [0, 0]), duration=0.02)


def test_controller_exception_keeps_only_completed_intervals() -> None:
    class Fails(StaticController):
        def torque(self, t, q, dq, q_d, dq_d, ddq_d):  # type: ignore[no-untyped-def]
            if t >= 0.005:
                raise RuntimeError("sensor lost")
            return np.zeros(2)

    robot = two_link_arm()
    with pytest.raises(SimulationError, match=r"t = 0.005 s.*sensor lost") as info:
        simulate(Plant(robot), Fails(robot), Step([0, 0], [0, 0]), duration=0.02)
    res = info.value.result
    assert info.value.time == pytest.approx(0.005)
    assert not res.completed
    assert res.t[-1] == pytest.approx(0.005) and res.tau.shape == (5, 2) and res.q.shape == (6, 2)
    assert np.all(np.isfinite(res.q))


def test_make_plant_is_the_perturbed_model_with_scaled_puma_friction() -> None:
    from armcontrol.models import puma560_3dof, puma560_friction, two_link_arm
    from armcontrol.simulation import make_plant

    nominal = puma560_3dof()
    plant = make_plant(nominal, mass_scale=1.2, payload_mass=1.0, friction_scale=0.5)
    direct = nominal.perturbed(mass_scale=1.2, payload_mass=1.0)
    q = np.array([0.1, -0.4, 0.3])
    np.testing.assert_array_equal(plant.model.mass_matrix(q), direct.mass_matrix(q))
    np.testing.assert_array_equal(plant.friction.viscous, 0.5 * puma560_friction(3).viscous)
    assert make_plant(nominal).friction is None
    with pytest.raises(InvalidParameterError, match=r"friction_scale.*PUMA 560"):
        make_plant(two_link_arm(), friction_scale=1.0)
    with pytest.raises(InvalidParameterError, match="engine"):
        make_plant(nominal, engine="bullet")


def test_rk4_step_is_the_fourth_order_taylor_polynomial_on_a_linear_system() -> None:
    """For ẋ = A x one classical RK4 step is exactly x + hAx + (hA)²x/2 + (hA)³x/6 +
    (hA)⁴x/24 (the method's stability polynomial), here on a damped oscillator."""
    a = np.array([[0.0, 1.0], [-25.0, -3.0]])
    x = np.array([0.7, -1.3])
    for h in (1e-3, 0.05, 0.3):
        ha = h * a
        taylor = np.eye(2)
        term = np.eye(2)
        for k in range(1, 5):
            term = term @ ha / k
            taylor = taylor + term
        np.testing.assert_allclose(rk4_step(lambda y: a @ y, x, h), taylor @ x, rtol=1e-13)


_OFF = "pass limit_margin=None to check only position_bound and velocity_bound"


@pytest.mark.parametrize(
    ("reason", "margin", "words"),
    [
        ("TAU_NOT_FINITE", None, "the controller returned a non-finite torque on joint 2"),
        ("Q_NOT_FINITE", None, "joint 2 q = -1.25 is not finite"),
        ("DQ_NOT_FINITE", None, "joint 2 dq = 3.5 is not finite"),
        ("Q_BOUND", None, "joint 2 q = -1.25 exceeds the bound 100 rad"),
        ("DQ_BOUND", None, "joint 2 dq = 3.5 exceeds the bound 1000 rad/s"),
        (  # widened [-1.3, 2.1], margin 0.25: mid 0.4, half 1.7 / 1.25 = 1.36
            "Q_LIMIT",
            (0.25, 0.6),
            "joint 2 q = -1.25 rad left its range [-0.96, 1.76] rad widened by limit_margin = "
            "0.25 to [-1.3, 2.1] rad (the loop diverged, or it drives the joint through its "
            f"stops; {_OFF})",
        ),
        (
            "DQ_LIMIT",
            (0.25, 0.6),
            "joint 2 dq = 3.5 rad/s exceeds its velocity limit 2 rad/s widened by limit_margin "
            "= 0.6 to 3.2 rad/s (the loop diverged, or it drives the joint far faster than the "
            f"model states; {_OFF})",
        ),
        (  # no margin: the stated limits are the checked ones
            "Q_LIMIT",
            None,
            "joint 2 q = -1.25 rad left its range [-1.3, 2.1] rad widened by limit_margin = 0 "
            "to [-1.3, 2.1] rad (the loop diverged, or it drives the joint through its stops; "
            f"{_OFF})",
        ),
    ],
)
def test_a_failure_is_described_with_its_joint_value_and_limit(
    reason: str, margin: tuple[float, float] | None, words: str
) -> None:
    """The joint counts from 1; a limit is given as stated and as widened by the margin
    (stated range [mid − half, mid + half] with half = (b − a) / 2 / (1 + margin))."""
    from armcontrol.simulation import engine
    from armcontrol.simulation.batch import describe_fault

    q, dq = np.array([0.0, -1.25, 0.0]), np.array([0.0, 3.5, 0.0])
    limits = np.array([[-1.0, -1.3, -1.0], [1.0, 2.1, 1.0], [9.0, 3.2, 9.0]])
    got = describe_fault(getattr(engine, reason), 1, q, dq, (100.0, 1000.0), limits, margin)
    assert got == words


@pytest.mark.parametrize(
    ("returned", "error", "message"),
    [
        (
            ["a", "b"],
            InvalidTypeError,
            "the controller's torque at t = 0 s must be a number or an array of numbers, got "
            "'a' of type str (in ['a', 'b'])",
        ),
        (
            [1.0, 2.0, 3.0],
            InvalidParameterError,
            "controller returned torque of shape (3,) at t = 0 s, expected (2,)",
        ),
    ],
)
def test_a_torque_that_is_not_n_numbers_is_named(returned, error, message) -> None:  # type: ignore[no-untyped-def]
    class Returns(StaticController):
        def torque(self, t, q, dq, q_d, dq_d, ddq_d):  # type: ignore[no-untyped-def]
            return returned

    robot = two_link_arm()
    with pytest.raises(error) as info:
        simulate(Plant(robot), Returns(robot), Step([0, 0], [0, 0]), duration=0.01)
    assert str(info.value) == message


def test_an_array_of_strings_of_the_right_shape_is_refused_too() -> None:
    class Strings(StaticController):
        def torque(self, t, q, dq, q_d, dq_d, ddq_d):  # type: ignore[no-untyped-def]
            return np.array(["0", "0"])

    robot = two_link_arm()
    with pytest.raises(InvalidTypeError, match=r"^the controller's torque at t = 0 s must be"):
        simulate(Plant(robot), Strings(robot), Step([0, 0], [0, 0]), duration=0.01)


def test_a_list_or_integer_torque_is_taken_as_float() -> None:
    class Lists(StaticController):
        def torque(self, t, q, dq, q_d, dq_d, ddq_d):  # type: ignore[no-untyped-def]
            return [1, -2]

    robot = two_link_arm()
    res = simulate(Plant(robot), Lists(robot), Step([0, 0], [0, 0]), duration=0.01)
    assert res.tau.dtype == float and res.tau.tolist() == [[1.0, -2.0]] * 10


# --------------------------------------------------------------------------------------------
# the compiled loop of simulate() against its Python loop
# --------------------------------------------------------------------------------------------


def test_a_compiled_run_that_fails_is_logged_and_described_as_the_python_loop() -> None:
    """IDC driven past joint 2's upper stop at T_s = 2 ms, with a position margin and a loose
    velocity margin: both loops stop at the same sample with the same words, and the partial
    result of the compiled loop has its sample time, reference rows, final controller state
    and settings as the Python loop's."""
    model = puma560_3dof()
    goal = model.poses["ready"].copy()
    goal[1] = model.joint_limits[1, 1] + 0.5
    reference = Quintic(model.poses["ready"], goal, 0.5)
    noise = BandLimitedNoise(std=[0.5, 0.5, 0.5], correlation_time=2e-3)
    run = {"duration": 1.0, "sample_time": 2e-3, "limit_margin": (0.05, 5.0), "seed": 7}
    failures = []
    for ctrl in (make_controller("idc", model), InPython(make_controller("idc", model))):
        with pytest.raises(SimulationError) as info:
            simulate(Plant(model), ctrl, reference, disturbance=noise, **run)  # type: ignore[arg-type]
        failures.append(info.value)
    compiled, python = failures
    assert str(compiled) == str(python)
    assert "joint 2 q = " in str(compiled) and "widened by limit_margin = 0.05" in str(compiled)
    assert compiled.joint == python.joint == 1 and compiled.time == python.time
    a, b = compiled.result, python.result
    assert a is not None and b is not None
    assert a.sample_time == b.sample_time == 2e-3
    for name in ("t", "q", "dq", "q_ref", "dq_ref", "ddq_ref", "tau", "disturbance"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert a.t.shape[0] == a.q.shape[0] == a.tau.shape[0] + 1
    assert a.controller_state.keys() == b.controller_state.keys() == {"error_integral"}
    for key, value in b.controller_state.items():
        np.testing.assert_array_equal(a.controller_state[key], value)
    shared = (
        "robot", "plant", "plant_change", "reference", "disturbance", "seed", "substeps",
        "limit_margin", "move_end_time", "move_finished",
    )  # fmt: skip
    assert {k: a.info[k] for k in shared} == {k: b.info[k] for k in shared}
    assert a.info["reference"] == "quintic" and a.info["disturbance"] == "BandLimitedNoise"
    assert a.info["seed"] == 7 and a.info["seeds"] is None


def test_the_law_cost_of_a_compiled_run_is_a_mean_over_at_least_20_calls() -> None:
    """law_seconds_per_call: the mean cost of one call, so 20 calls of it fit in the time the
    whole calibration took (it makes at least 20 calls after its first 20)."""
    import time

    from armcontrol.simulation.simulator import law_seconds_per_call

    model = puma560_3dof()
    ctrl = make_controller("aidlc", model)
    q = model.poses["ready"]
    reference = Step(q, q)
    law_seconds_per_call(ctrl, 1e-3, q, np.zeros(3), reference)  # compiled
    for budget in (1e-4, 2e-3):
        t0 = time.perf_counter()
        per_call = law_seconds_per_call(ctrl, 1e-3, q, np.zeros(3), reference, budget=budget)
        whole = time.perf_counter() - t0
        assert 0.0 < 20 * per_call <= whole


@pytest.mark.parametrize("progress", [True, False])
def test_the_progress_bar_counts_samples_and_is_cleared(
    two_link: Manipulator,
    progress: bool,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """progress=True: a tqdm bar over the 250 samples on stderr, advanced every 100 samples
    by what is left, and removed when the run ends (no line is left behind);
    progress=False, and the default: no bar, nothing written. (tqdm redraws at most every
    0.1 s, so the updates are read from the bar itself, not from what it drew.)"""
    import tqdm

    bars: list[Any] = []

    class Recorded(tqdm.tqdm):  # type: ignore[type-arg]
        def __init__(self, *args: Any, **kwargs: Any) -> None:
            super().__init__(*args, **kwargs)
            self.steps: list[int] = []
            bars.append(self)

        def update(self, n: float | None = 1) -> bool | None:
            self.steps.append(int(n))  # type: ignore[arg-type]
            return super().update(n)

    monkeypatch.setattr(tqdm, "tqdm", Recorded)
    # tqdm's default write lock is a multiprocessing lock, shared with every process forked
    # from this one, and its monitor thread takes it from time to time: forked copies of this
    # test (the mutation tests run them) blocked on it for ever; a lock of this process only
    monkeypatch.setattr(tqdm.tqdm, "_lock", threading.RLock(), raising=False)
    monkeypatch.setattr(tqdm.tqdm, "monitor_interval", 0)
    simulate(
        Plant(two_link),
        ZeroTorque(two_link),
        Step([0, 0], [0, 0]),
        duration=0.25,
        progress=progress,
    )
    out = capsys.readouterr()
    assert out.out == ""
    if progress:
        (bar,) = bars
        assert bar.total == 250 and bar.unit == "sample" and bar.steps == [100, 100, 50]
        assert bar.n == 250 and bar.leave is False
        assert "0/250" in out.err and "\n" not in out.err and out.err.endswith("\r")
        assert out.err.rsplit("\r", 2)[-2].strip() == ""  # the bar's line is blanked
    else:
        assert bars == [] and out.err == ""
    bars.clear()
    simulate(Plant(two_link), ZeroTorque(two_link), Step([0, 0], [0, 0]), duration=0.01)
    assert bars == [] and capsys.readouterr().err == ""  # the default is no bar


@pytest.mark.parametrize(
    ("which", "message"),
    [
        ("plant", "plant must be a Plant (or provide n_joints and make_integrator()), got str"),
        ("controller", "controller must be a Controller, got str"),
        ("reference", "reference must be a Reference, got str"),
    ],
)
def test_a_wrong_part_of_the_loop_is_named_in_full(which: str, message: str) -> None:
    arm = two_link_arm()
    parts = {"plant": Plant(arm), "controller": ZeroTorque(arm), "reference": Step([0, 0], [0, 0])}
    parts[which] = "x"
    with pytest.raises(InvalidTypeError) as info:
        simulate(parts["plant"], parts["controller"], parts["reference"], duration=0.01)  # type: ignore[arg-type]
    assert str(info.value) == message


def test_the_documented_defaults_of_a_run() -> None:
    """seed 0, position bound 100 rad, velocity bound 1000 rad/s, and no progress bar."""
    model = puma560_3dof()
    ready = model.poses["ready"]
    res = simulate(Plant(model), make_controller("idc", model), Step(ready, ready), duration=0.01)
    assert res.info["seed"] == 0
    assert res.info["position_bound"] == 100.0 and res.info["velocity_bound"] == 1000.0
    noise = BandLimitedNoise(std=[1.0, 1.0, 1.0])
    ctrl = make_controller("idc", model)
    seeded = simulate(Plant(model), ctrl, Step(ready, ready), duration=0.01, disturbance=noise)
    zero = simulate(
        Plant(model), ctrl, Step(ready, ready), duration=0.01, disturbance=noise, seed=0
    )
    np.testing.assert_array_equal(seeded.disturbance, zero.disturbance)


def test_the_stiff_wrist_alone_gets_the_sub_steps_that_keep_rk4_dissipative() -> None:
    """The PUMA 560's wrist with its published viscous friction only (every B_j < 1 N·m·s):
    one RK4 step of 1 ms makes the free motion gain energy without bound, the sub-steps that
    stable_substeps chooses make viscous friction dissipate it at every sample."""
    import pinocchio as pin

    from armcontrol.simulation import stable_substeps
    from armcontrol.simulation.integrators import RK4Plant

    model = puma560()
    viscous = np.where(np.arange(6) >= 3, puma560_friction(6).viscous, 0.0)
    assert viscous.max() < 1.0
    wrist = JointFriction(viscous, np.zeros(6), np.zeros(6))
    ready = model.poses["ready"]
    substeps = stable_substeps(Plant(model, wrist), 1e-3, ready[None])
    assert substeps >= 2
    pm = model.pinocchio_model
    data = pm.createData()

    def energy(q: np.ndarray, dq: np.ndarray) -> float:
        m = pin.crba(pm, data, q)
        m = np.triu(m) + np.triu(m, 1).T
        return float(0.5 * dq @ m @ dq + pin.computePotentialEnergy(pm, data, q))

    for sub in (1, substeps):
        integrator = RK4Plant(model, wrist)
        q, dq = ready.copy(), np.full(6, 0.5)
        energies = [energy(q, dq)]
        with np.errstate(over="ignore", invalid="ignore"):
            for _ in range(100):
                for _ in range(sub):
                    integrator.step(q, dq, np.zeros(6), 1e-3 / sub)
                energies.append(energy(q, dq))
        change = np.diff(energies)
        if sub == 1:
            assert not np.all(change <= 0.0)
        else:
            assert np.all(change <= 1e-9)


def test_stable_substeps_is_the_fewest_that_keep_h_lambda_within_the_limit() -> None:
    """For any sample time, also long ones: the fewest m with (T_s / m)·λ_max <= 2.5, λ_max
    the largest decay rate of B q̇ over the configurations (the generalized eigenvalues of
    (B, M(q)), by SciPy); weak friction needs 1 sub-step up to T_s = 2.5 / λ_max."""
    from scipy.linalg import eigh

    from armcontrol.simulation import stable_substeps

    arm = two_link_arm()
    friction = JointFriction([1e-3, 2e-3], [0.0, 0.0], [0.0, 0.0])
    configurations = np.array([[0.0, 0.0], [0.5, 1.5], [-1.0, 2.5]])
    lam = max(
        eigh(np.diag(friction.viscous), arm.mass_matrix(q), eigvals_only=True).max()
        for q in configurations
    )
    assert 3.0 * lam < 2.5
    for ts in (1e-3, 3.0, 2.4 / lam, 2.6 / lam, 1e4):
        m = stable_substeps(Plant(arm, friction), ts, configurations)
        assert ts / m * lam <= 2.5 * (1 + 1e-12), ts
        assert m == 1 or ts / (m - 1) * lam > 2.5, ts
    assert stable_substeps(Plant(arm, friction), 3.0, configurations) == 1
    assert stable_substeps(Plant(arm, friction), 2.6 / lam, configurations) == 2
    # no configuration to check: nothing asks for more than one sub-step
    assert stable_substeps(Plant(arm, friction), 2.6 / lam, configurations[:0]) == 1


def test_exact_numbers_as_torques_reach_every_integrator_as_floats() -> None:
    """A controller may return its torque as exact numbers (Fractions: numbers, so accepted);
    the plant's integrator is given float64, and the built-in RK4 step takes them as floats."""
    from fractions import Fraction

    model = two_link_arm()
    seen: list[np.dtype] = []

    class Exact(StaticController):
        name = "exact"

        def torque(self, t, q, dq, q_d, dq_d, ddq_d):  # type: ignore[no-untyped-def]
            return [Fraction(1, 2), Fraction(-1, 4)]

    class Watching:
        n_joints = 2

        def make_integrator(self):  # type: ignore[no-untyped-def]
            inner = Plant(model).make_integrator()

            class Step:
                def step(self, q, dq, u, h):  # type: ignore[no-untyped-def]
                    seen.append(np.asarray(u).dtype)
                    inner.step(q, dq, u, h)

            return Step()

    ready = model.poses["down"]
    own = simulate(Watching(), Exact(model), Step(ready, ready), duration=0.005)  # type: ignore[arg-type]
    assert seen and all(d == np.float64 for d in seen)
    built_in = simulate(Plant(model), Exact(model), Step(ready, ready), duration=0.005)
    floats = simulate(Plant(model), ConstantTorque(model, [0.5, -0.25]), Step(ready, ready),
                      duration=0.005)  # fmt: skip
    np.testing.assert_array_equal(built_in.q, floats.q)
    np.testing.assert_array_equal(own.q, floats.q)
    integrator = Plant(model).make_integrator()
    q, dq = ready.copy(), np.zeros(2)
    integrator.step(q, dq, [Fraction(1, 2), Fraction(-1, 4)], 1e-3)
    q2, dq2 = ready.copy(), np.zeros(2)
    Plant(model).make_integrator().step(q2, dq2, np.array([0.5, -0.25]), 1e-3)
    np.testing.assert_array_equal(q, q2)


def test_a_torque_of_floats_in_another_array_type_runs_as_the_same_numbers() -> None:
    """A torque that is (n,) floats in an array type other than NumPy's (a pandas Series) is
    a torque: the run equals the one with the same floats as an ndarray."""
    pd = pytest.importorskip("pandas")
    model = two_link_arm()

    class AsSeries(StaticController):
        name = "as-series"

        def torque(self, t, q, dq, q_d, dq_d, ddq_d):  # type: ignore[no-untyped-def]
            return pd.Series([0.5 + t, -0.25])

    class AsArray(StaticController):
        name = "as-array"

        def torque(self, t, q, dq, q_d, dq_d, ddq_d):  # type: ignore[no-untyped-def]
            return np.array([0.5 + t, -0.25])

    ready = model.poses["down"]
    series = simulate(Plant(model), AsSeries(model), Step(ready, ready), duration=0.005)
    arrays = simulate(Plant(model), AsArray(model), Step(ready, ready), duration=0.005)
    np.testing.assert_array_equal(series.tau, arrays.tau)
    np.testing.assert_array_equal(series.q, arrays.q)


class _StiffAt(Reference):
    """The 6-joint PUMA's ready pose with the wrist pitched (q5 = 1.5 rad), except at the
    instant ``when``, where q5 = 0: there M⁻¹B's fastest rate is about 2.6 % higher."""

    def __init__(self, when: float) -> None:
        self.soft = puma560().poses["ready"] + np.array([0, 0, 0, 0, 1.5, 0])
        self.stiff = puma560().poses["ready"]
        self.start = self.goal = self.soft
        self.when = when

    def _profile(self, t):  # type: ignore[no-untyped-def]
        q = np.where(np.isclose(t, self.when, rtol=0, atol=1e-12)[:, None], self.stiff, self.soft)
        return q, np.zeros_like(q), np.zeros_like(q)


@pytest.mark.parametrize(
    "samples, stiff_sample, need",
    [(30, 0, 3), (30, 1, 3), (30, 17, 3), (30, 30, 3), (30, 31, 2), (1, 1, 3), (1, 0, 3)],
)
def test_a_short_run_probes_its_sub_steps_at_every_sample_and_none_past_the_end(
    samples: int, stiff_sample: int, need: int
) -> None:
    """A run of fewer than 40 samples looks for its stiffest configuration at every sample
    t = k·T_s, k = 0 … N, and at none past the horizon: the 6-joint PUMA with its published
    friction at T_s = 0.915 ms needs 3 RK4 sub-steps with the wrist straight (h·λ_max = 2.03
    at h = T_s/2) and 2 with it pitched (1.97), whatever sample holds the straight wrist."""
    model = puma560()
    plant = Plant(model, puma560_friction(6))
    ts = 9.15e-4
    reference = _StiffAt(stiff_sample * ts)
    with pytest.raises(InvalidParameterError) as info:
        simulate(plant, make_controller("idc", model), reference, duration=samples * ts,
                 sample_time=ts, substeps=1)  # fmt: skip
    assert str(info.value).endswith(f"use substeps >= {need} (or None to choose it)")


def test_the_python_loop_draws_and_applies_noise_as_the_compiled_loop() -> None:
    """The same law in both loops, with a disturbance held over two samples of two sub-steps
    and sensor noise on q and q̇: equal bit for bit, for two seeds (the two streams of the
    seed are drawn the same way, the noise enters the measurement with its sign, the
    disturbance follows its hold grid)."""
    model = puma560_3dof()
    ready = model.poses["ready"]
    reference = Quintic(ready, ready + np.array([0.3, -0.2, 0.25]), 0.2)
    noise = BandLimitedNoise(std=[3.0, 3.0, 1.0], correlation_time=2e-3)
    sensor = SensorNoise(q_std=[1e-3, 2e-3, 3e-3], dq_std=[1e-2, 2e-2, 3e-2])
    run = {"duration": 0.1, "substeps": 2, "disturbance": noise, "sensor_noise": sensor}
    for seed in (5, 6):
        compiled = simulate(
            Plant(model), make_controller("aidlc", model), reference, seed=seed, **run
        )  # type: ignore[arg-type]
        python = simulate(
            Plant(model),
            InPython(make_controller("aidlc", model)),
            reference,
            seed=seed,
            **run,  # type: ignore[arg-type]
        )
        for name in ("q", "dq", "tau", "disturbance"):
            np.testing.assert_array_equal(getattr(python, name), getattr(compiled, name), name)
    assert not np.array_equal(python.disturbance[0], python.disturbance[2])


def test_a_controller_that_fails_at_once_leaves_the_start_state() -> None:
    class Fails(StaticController):
        def torque(self, t, q, dq, q_d, dq_d, ddq_d):  # type: ignore[no-untyped-def]
            return 1 / 0

    robot = two_link_arm()
    with pytest.raises(SimulationError) as info:
        simulate(Plant(robot), Fails(robot), Step([0, 0], [0, 0]), duration=0.02)
    assert str(info.value) == (
        "simulation failed at t = 0 s: the controller raised ZeroDivisionError: division by zero"
    )
    res = info.value.result
    assert res is not None and not res.completed
    assert res.t.tolist() == [0.0] and res.q.shape == (1, 2) and res.tau.shape == (0, 2)


def test_the_python_loop_times_each_call_of_the_controller() -> None:
    import time

    robot = two_link_arm()
    t0 = time.perf_counter()
    res = simulate(Plant(robot), ZeroTorque(robot), Step([0, 0], [0, 0]), duration=0.05)
    wall = time.perf_counter() - t0
    assert res.controller_time.shape == (50,)
    assert np.all(res.controller_time > 0.0) and res.controller_time.sum() < wall


def test_a_move_that_ends_with_the_run_is_finished_in_both_loops() -> None:
    model = puma560_3dof()
    ready = model.poses["ready"]
    reference = Quintic(ready, ready + 0.1, 0.05)
    for ctrl in (make_controller("idc", model), InPython(make_controller("idc", model))):
        for duration, finished in ((0.05, True), (0.049, False)):
            res = simulate(Plant(model), ctrl, reference, duration=duration)
            assert res.info["move_end_time"] == 0.05
            assert res.info["move_finished"] is finished, (ctrl.name, duration)


def test_progress_must_be_a_flag() -> None:
    robot = two_link_arm()
    with pytest.raises(InvalidTypeError, match=r"^progress must be True or False, got 'yes'"):
        simulate(
            Plant(robot),
            ZeroTorque(robot),
            Step([0, 0], [0, 0]),
            duration=0.01,
            progress="yes",  # type: ignore[arg-type]
        )


def test_the_python_loop_refuses_a_log_too_large_with_its_estimate() -> None:
    """The Python loop holds its logs twice (its arrays, then the result's copies) and logs
    up to n floats of signals a sample: the estimate it refuses with is the one
    tests/test_bounds.py checks against what such a run allocates."""
    from armcontrol.simulation.batch import MAX_RUN_BYTES, MAX_RUN_STEPS, RunSize, run_bytes

    robot = two_link_arm()
    steps = 20_000_000
    assert steps < MAX_RUN_STEPS
    for log_signals in (True, False):
        want = run_bytes(steps, 2, RunSize(n_signals=2 if log_signals else 0, copies=2))
        assert want > MAX_RUN_BYTES
        with pytest.raises(InvalidParameterError) as info:
            simulate(
                Plant(robot), ZeroTorque(robot), Step([0, 0], [0, 0]), duration=steps * 1e-3,
                log_signals=log_signals,
            )  # fmt: skip
        assert f"would take {want / 2**30:.3g} GiB of arrays" in str(info.value)


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"sample_time": 0.0}, InvalidParameterError, "sample_time must be finite and > 0, got 0.0"),
        ({"position_bound": 0.0}, InvalidParameterError, "position_bound must be finite and > 0, got 0.0"),
        ({"velocity_bound": -1.0}, InvalidParameterError, "velocity_bound must be finite and > 0, got -1.0"),
        ({"dq0": [0.0]}, InvalidParameterError, "dq0 must have shape (2,), got shape (1,)"),
        (
            {"disturbance": "x"},
            InvalidTypeError,
            "disturbance must be a BandLimitedNoise or ConstantDisturbance, got str",
        ),
        ({"sensor_noise": "x"}, InvalidTypeError, "sensor_noise must be a SensorNoise, got str"),
        (
            {"limit_margin": (0.1, -1.0)},
            InvalidParameterError,
            "limit_margin (velocity) must be finite and >= 0, got -1.0",
        ),
    ],
)  # fmt: skip
def test_a_bad_setting_of_a_run_is_named_in_full(
    kwargs: dict[str, Any], error: type[Exception], message: str
) -> None:
    arm = two_link_arm()
    with pytest.raises(error) as info:
        simulate(Plant(arm), ZeroTorque(arm), Step([0, 0], [0, 0]), duration=0.01, **kwargs)
    assert str(info.value) == message


class _FixedStart(Reference):
    """A user's reference: a hold at zero whatever its stated ``start``."""

    def __init__(self, start: Any) -> None:
        self.start = np.asarray(start, dtype=float)
        self.goal = self.start

    def _profile(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q = np.zeros((t.shape[0], 2))
        return q, q.copy(), q.copy()


@pytest.mark.parametrize(
    ("start", "message"),
    [
        ([np.nan, 0.0], "q0 must be finite, got [nan  0.]"),
        ([[0.0, 0.0], [0.0, 0.0]], "q0 must have shape (2,), got shape (2, 2)"),
    ],
)
def test_a_reference_start_that_cannot_be_the_default_q0_is_named_q0(
    start: Any, message: str
) -> None:
    """q0 defaults to reference.start: a user's reference whose start is not finite or not
    (n,) is refused as q0, in both loops, with the shape it must have."""
    arm = two_link_arm()
    ref = _FixedStart(start)
    assert ref.n_joints == 2
    for ctrl in (ZeroTorque(arm), make_controller("idc", arm)):
        with pytest.raises(InvalidParameterError) as info:
            simulate(Plant(arm), ctrl, ref, duration=0.01)
        assert str(info.value) == message
    assert simulate(Plant(arm), ZeroTorque(arm), ref, duration=0.01, q0=[0.0, 0.0]).completed


def test_a_joint_faster_than_its_stated_speed_fails_and_speed_zero_states_none() -> None:
    """A velocity limit below 1 rad/s is checked like any other; 0 means the model states no
    speed for the joint (a URDF's velocity="0"), so nothing is checked there."""
    base = two_link_arm()
    ref = Step([0.0, 0.0], [0.0, 0.0])
    for limits, fails in (([0.4, 10.0], True), ([0.0, 10.0], False)):
        arm = Manipulator(base.pinocchio_model.copy(), "slow", velocity_limits=limits)
        run = {"duration": 0.3, "q0": [0.0, 0.0], "dq0": [0.45, 0.0], "limit_margin": (0.0, 0.0)}
        if fails:
            with pytest.raises(
                SimulationError, match=r"joint 1 dq = .* exceeds its velocity limit 0\.4"
            ):
                simulate(Plant(arm), ZeroTorque(arm), ref, **run)  # type: ignore[arg-type]
        else:
            assert simulate(Plant(arm), ZeroTorque(arm), ref, **run).completed  # type: ignore[arg-type]


def test_too_few_sub_steps_are_refused_with_the_step_they_would_take() -> None:
    model = puma560()
    viscous = np.where(np.arange(6) >= 3, puma560_friction(6).viscous, 0.0)
    plant = Plant(model, JointFriction(viscous, np.zeros(6), np.zeros(6)))
    ready = model.poses["ready"]
    ctrl = make_controller("idc", model)
    with pytest.raises(InvalidParameterError) as info:
        simulate(plant, ctrl, Step(ready, ready), duration=0.01, substeps=2)
    assert str(info.value).startswith(
        "substeps = 2 is too few for the plant's viscous friction: RK4 at h = 0.0005 s would "
        "be unstable"
    )
    with pytest.raises(InvalidTypeError) as wrong:
        simulate(plant, ctrl, Step(ready, ready), duration=0.01, substeps=1.5)
    assert str(wrong.value) == "substeps must be an integer >= 1, got 1.5 of type float"


def test_the_memory_limit_is_the_estimate_to_the_byte() -> None:
    """max_log_bytes at the estimate of run_bytes runs, one byte less is refused: with a
    band-limited disturbance (one row per correlation time and one more), a constant one
    (one row) and sensor noise, in a batch of two."""
    from armcontrol.disturbances import ConstantDisturbance
    from armcontrol.simulation import simulate_batch
    from armcontrol.simulation.batch import RunSize, run_bytes

    model = puma560_3dof()
    ready = model.poses["ready"]
    ref = Step(ready, ready)
    ctrl = make_controller("idc", model)
    steps = 100
    rng = np.random.default_rng(0)
    cases: list[tuple[Any, Any]] = [
        # 100 ms in 4 ms holds: 25 holds (25.000000000000004 in floating point) and the last
        (BandLimitedNoise(std=[1.0, 1.0, 1.0], correlation_time=4e-3), None),
        (BandLimitedNoise(std=[1.0, 1.0, 1.0], correlation_time=3e-3), None),
        (ConstantDisturbance([1.0, 0.0, 0.0]), SensorNoise(q_std=1e-4)),
        (None, SensorNoise(q_std=1e-4)),
    ]
    for disturbance, sensor in cases:
        # the rows of held values the disturbance itself draws for the run
        rows = 0 if disturbance is None else disturbance.samples(steps * 1e-3, rng).shape[0]
        size = RunSize(members=2, chunk=2, n_signals=ctrl.signal_layout.size)
        need = run_bytes(steps, 3, size, noise_rows=rows, sensor_noise=sensor is not None)
        run: dict[str, Any] = {"duration": steps * 1e-3, "disturbance": disturbance,
                               "sensor_noise": sensor, "seeds": [1, 2]}  # fmt: skip
        assert simulate_batch(Plant(model), ctrl, ref, max_log_bytes=need, **run).completed.all()
        with pytest.raises(InvalidParameterError, match="MAX_RUN_BYTES, or max_log_bytes"):
            simulate_batch(Plant(model), ctrl, ref, max_log_bytes=need - 1, **run)


def test_the_step_limit_counts_sub_steps_and_members_and_states_the_cost() -> None:
    """MAX_RUN_STEPS RK4 steps exactly are allowed (a run that size is then refused for its
    memory), one sample more is refused with the count and the time it would take."""
    from armcontrol._validation import format_seconds
    from armcontrol.simulation import simulate_batch
    from armcontrol.simulation.batch import MAX_RUN_STEPS

    model = puma560_3dof()
    ready = model.poses["ready"]
    ctrl = make_controller("idc", model)
    samples = MAX_RUN_STEPS // 4  # × 2 sub-steps × 2 members = MAX_RUN_STEPS
    run: dict[str, Any] = {"substeps": 2, "seeds": [1, 2], "log": "metrics"}
    with pytest.raises(InvalidParameterError, match="max_log_bytes"):
        simulate_batch(Plant(model), ctrl, Step(ready, ready), duration=samples * 1e-3,
                       max_log_bytes=1, **run)  # fmt: skip
    with pytest.raises(InvalidParameterError) as info:
        simulate_batch(Plant(model), ctrl, Step(ready, ready), duration=(samples + 1) * 1e-3, **run)
    steps = (samples + 1) * 4
    per_step = type(ctrl).estimated_step_seconds(ctrl.parameters())
    assert str(info.value).startswith(
        f"duration: {samples + 1:,} samples of 0.001 s × 2 RK4 sub-steps × 2 member(s) = "
        f"{steps:.3g} RK4 steps exceeds MAX_RUN_STEPS = {MAX_RUN_STEPS:.3g}: about "
        f"{format_seconds(steps * per_step)} of compute at {per_step * 1e6:.3g} µs per step"
    )


def test_the_step_limit_states_a_controller_s_own_cost_per_step_in_microseconds() -> None:
    """A controller's stated cost per step, in µs to 3 significant digits: 12.34999 µs is
    12.3 µs (just under the midpoint, not rounded up), 8 µs is 8 µs."""
    from armcontrol.simulation.batch import MAX_RUN_STEPS

    arm = two_link_arm()
    for seconds, said in ((12.34999e-6, "12.3"), (8e-6, "8")):

        class Costly(ZeroTorque):
            step_seconds = seconds

        with pytest.raises(InvalidParameterError) as info:
            simulate(Plant(arm), Costly(arm), Step([0.0, 0.0], [0.0, 0.0]),
                     duration=(MAX_RUN_STEPS + 1) * 1e-3)  # fmt: skip
        assert f" of compute at {said} µs per step; " in str(info.value)


def test_a_plant_names_a_wrong_model_or_friction() -> None:
    with pytest.raises(InvalidTypeError) as info:
        Plant("arm")  # type: ignore[arg-type]
    assert str(info.value) == "model must be a Manipulator, got str"
    with pytest.raises(InvalidTypeError) as info:
        Plant(two_link_arm(), "dry")  # type: ignore[arg-type]
    assert str(info.value) == "friction must be a JointFriction or None, got str"


def test_the_run_info_names_every_part_of_the_loop() -> None:
    """The Python loop's ``info``: the controller and its parameters, the plant (before a
    change, and the change), the reference by its kind or its class, the signals' units, and
    a plant of the user's without a Manipulator named None."""
    from armcontrol.references import Reference
    from armcontrol.simulation import PlantChange, make_plant

    model = puma560_3dof()
    ready = model.poses["ready"]
    ctrl = make_controller("aidlc", model)
    varying = make_plant(model, change=PlantChange(0.005, payload_mass=1.0), name="carrier")
    res = simulate(varying, InPython(ctrl), Step(ready, ready), duration=0.01, log_signals=True)
    assert res.info["plant"] == "carrier"
    assert res.info["plant_change"] == varying.describe()  # type: ignore[union-attr]
    assert res.info["reference"] == "step"
    assert res.info["controller_parameters"] == {}  # InPython holds no parameters of its own
    compiled = simulate(Plant(model), ctrl, Step(ready, ready), duration=0.01)
    assert compiled.info["plant_change"] is None
    assert compiled.info["controller_parameters"].keys() == ctrl.parameters().keys()
    assert compiled.info["signal_units"] == {
        str(k): str(v) for k, v in ctrl.facts().signal_units.items()
    } and compiled.info["signal_units"]["theta"] == "N·m"  # fmt: skip

    class Held(Reference):
        """A user's own reference: the ready pose, held (s = 0)."""

        def __init__(self) -> None:
            self.start = self.goal = ready

        def _profile(self, t):  # type: ignore[no-untyped-def]
            q = np.broadcast_to(ready, (t.shape[0], 3)).copy()
            return q, np.zeros_like(q), np.zeros_like(q)

    class Bare:
        n_joints = 3

        def make_integrator(self):  # type: ignore[no-untyped-def]
            return Plant(model).make_integrator()

    own = simulate(Bare(), ZeroTorque(model), Held(), duration=0.01)  # type: ignore[arg-type]
    assert own.info["reference"] == "Held" and own.info["plant"] is None
    assert own.info["controller"] == "zero"
