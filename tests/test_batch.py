"""The batched closed loop and the explicit-state controllers it runs.

A batch member must be the run that ``simulate`` gives for the same (plant, gains, seed), bit
for bit, whatever the batch size and chunking; a diverging member is marked and frozen while
the others go on; online metrics equal :func:`armcontrol.metrics.compute_metrics`; the object
API, run in a hand-written loop, gives the same numbers as the simulator.
"""

from __future__ import annotations

import functools
import warnings
from typing import Any

import numpy as np
import pytest

from armcontrol.controllers import CONTROLLERS, make_controller
from armcontrol.controllers.base import StaticController
from armcontrol.controllers.compiled import CompiledController
from armcontrol.disturbances import BandLimitedNoise, SensorNoise
from armcontrol.errors import (
    ArmControlError,
    InvalidParameterError,
    InvalidTypeError,
    SimulationError,
)
from armcontrol.metrics import compute_metrics
from armcontrol.models import (
    JointFriction,
    Manipulator,
    puma560,
    puma560_3dof,
    puma560_friction,
    two_link_arm,
)
from armcontrol.models.robots import TWO_LINK_LENGTHS
from armcontrol.references import Ramp, Step
from armcontrol.simulation import Plant, simulate, simulate_batch
from armcontrol.simulation.batch import ONLINE_METRICS

COMPILED = sorted(k for k, v in CONTROLLERS.items() if issubclass(v, CompiledController))
#: The compiled laws and the variants of a law with another layout of its tables: FIDLC with
#: the decomposed estimator (a sum of triangular rule bases instead of one Gaussian grid).
VARIANTS: dict[str, tuple[str, dict[str, Any]]] = {
    "fidlc-decomposed": ("fidlc", {"estimator": "decomposed", "sets_per_input": 3}),
}
LAWS = COMPILED + sorted(VARIANTS)
DURATION = 0.6


@functools.cache
def nominal() -> Manipulator:
    return puma560_3dof()


def reference() -> Ramp:
    return Ramp(nominal().poses["ready"], nominal().poses["ready"] + [0.3, -0.2, 0.25], 0.4)


def controller(name: str, **extra: Any) -> CompiledController:
    name, kwargs = VARIANTS.get(name, (name, {"fidlc": {"sets_per_input": 3}}.get(name, {})))
    ctrl = make_controller(name, nominal(), **kwargs, **extra)
    assert isinstance(ctrl, CompiledController)
    return ctrl


def plants(count: int) -> list[Plant]:
    """Distinct uncertain plants: masses, inertias, payload and friction all differ."""
    rng = np.random.default_rng(7)
    out = []
    for _ in range(count):
        model = nominal().perturbed(
            mass_scale=rng.uniform(0.8, 1.3, 3),
            inertia_scale=rng.uniform(0.8, 1.3, 3),
            payload_mass=rng.uniform(0.0, 2.0),
        )
        out.append(Plant(model, puma560_friction(3).scaled(rng.uniform(0.2, 1.0))))
    return out


def noise() -> BandLimitedNoise:
    return BandLimitedNoise.relative_to_nominal(nominal(), reference(), DURATION, level=0.4)


SENSOR = SensorNoise(q_std=1e-4, dq_std=1e-3)


@pytest.mark.parametrize("name", LAWS)
def test_batch_member_equals_simulate_bit_for_bit(name: str) -> None:
    members = plants(3)
    seeds = [3, 11, 5]
    batch = simulate_batch(
        members,
        controller(name),
        reference(),
        duration=DURATION,
        disturbance=noise(),
        sensor_noise=SENSOR,
        seeds=seeds,
    )
    assert batch.completed.all()
    for i, plant in enumerate(members):
        single = simulate(
            plant,
            controller(name),
            reference(),
            duration=DURATION,
            disturbance=noise(),
            sensor_noise=SENSOR,
            seed=seeds[i],
        )
        for field in ("q", "dq", "tau", "disturbance"):
            np.testing.assert_array_equal(getattr(batch, field)[i], getattr(single, field))
        assert batch.signals.keys() == single.signals.keys() and single.signals
        for key, value in single.signals.items():
            np.testing.assert_array_equal(batch.signals[key][i], value, err_msg=key)
        for key, value in single.controller_state.items():
            np.testing.assert_array_equal(batch.controller_state[key][i], value)


@pytest.mark.parametrize("name", ["idc", "aidlc"])
def test_batch_of_gain_sets_equals_separate_runs(name: str) -> None:
    gains = (
        [{"kp": 100.0 * s, "kv": 20.0 * np.sqrt(s), "ki": 50.0 * s} for s in (0.5, 1.0, 2.0)]
        if name == "idc"
        else [{"adaptation_rate": g, "lam": 8.0 + g / 20} for g in (10.0, 50.0, 200.0)]
    )
    ctrls = [controller(name, **g) for g in gains]
    plant = plants(1)[0]
    batch = simulate_batch(
        plant, ctrls, reference(), duration=DURATION, disturbance=noise(), seeds=4
    )
    for i, ctrl in enumerate(ctrls):
        single = simulate(plant, ctrl, reference(), duration=DURATION, disturbance=noise(), seed=4)
        np.testing.assert_array_equal(batch.q[i], single.q)
        np.testing.assert_array_equal(batch.tau[i], single.tau)
    assert not np.array_equal(batch.q[0], batch.q[2])  # the gains did act


def test_batch_result_does_not_depend_on_size_or_split() -> None:
    members = plants(6)
    kwargs: dict[str, Any] = {
        "duration": DURATION,
        "disturbance": noise(),
        "seeds": list(range(6)),
        "log": "decimated",
        "log_every": 7,
    }
    whole = simulate_batch(members, controller("aidlc"), reference(), **kwargs, chunk_size=6)
    split = simulate_batch(members, controller("aidlc"), reference(), **kwargs, chunk_size=4)
    kwargs["seeds"] = [2, 3]
    part = simulate_batch(members[2:4], controller("aidlc"), reference(), **kwargs)
    for field in ("q", "dq", "tau", "q_final"):
        np.testing.assert_array_equal(getattr(whole, field), getattr(split, field))
        np.testing.assert_array_equal(getattr(whole, field)[2:4], getattr(part, field))
    for key in ONLINE_METRICS:
        np.testing.assert_array_equal(whole.metrics.totals[key], split.metrics.totals[key])
        np.testing.assert_array_equal(whole.metrics.totals[key][2:4], part.metrics.totals[key])


def test_diverging_member_is_marked_and_frozen_while_the_others_finish() -> None:
    """Member 1's plant is 50× lighter than the model: IDC's torque throws it past its joint's
    velocity limit (2 rad/s, widened by the default margin to 4 rad/s); members 0 and 2 are
    unaffected and nothing raises."""
    good = plants(2)
    light = Plant(nominal().perturbed(mass_scale=0.02, inertia_scale=0.02))
    batch = simulate_batch(
        [good[0], light, good[1]],
        controller("idc", kp=2500.0, kv=100.0),
        reference(),
        duration=DURATION,
        position_bound=4.0,
        velocity_bound=20.0,
        seeds=[1, 2, 3],
    )
    assert batch.completed.tolist() == [True, False, True]
    assert batch.n_members == 3
    fail = batch.failures()
    assert [f["member"] for f in fail] == [1]
    assert list(fail[0]) == ["member", "time", "joint", "reason"]
    steps = int(batch.steps_completed[1])
    assert 0 < steps < int(round(DURATION / 1e-3))
    assert batch.failure_time[1] == pytest.approx(steps * 1e-3)
    assert "velocity limit" in fail[0]["reason"]
    assert 1 <= fail[0]["joint"] <= 3
    # the reason names the joint counted from 1; joints and step counts are integers
    assert batch.failure_reason[1].startswith(f"joint {batch.failure_joint[1] + 1}: dq ")
    assert batch.failure_reason[0] == batch.failure_reason[2] == ""
    assert batch.failure_joint.dtype == batch.steps_completed.dtype == np.int64
    # logs are finite up to and including the state that failed, NaN after
    assert np.all(np.isfinite(batch.tau[1, :steps])) and np.all(np.isnan(batch.tau[1, steps:]))
    assert np.all(np.isnan(batch.q[1, steps + 1 :]))
    # the same member alone raises with the same time and joint, and keeps its log
    with pytest.raises(SimulationError) as info:
        simulate(
            light,
            controller("idc", kp=2500.0, kv=100.0),
            reference(),
            duration=DURATION,
            position_bound=4.0,
            velocity_bound=20.0,
            seed=2,
        )
    assert info.value.time == pytest.approx(batch.failure_time[1])
    assert info.value.joint == fail[0]["joint"] - 1
    np.testing.assert_array_equal(info.value.result.q, batch.q[1, : steps + 1])


@pytest.mark.parametrize("name", COMPILED)
def test_online_metrics_equal_compute_metrics(name: str) -> None:
    members = plants(2)
    batch = simulate_batch(
        members, controller(name), reference(), duration=DURATION, disturbance=noise(), seeds=9
    )
    for i, plant in enumerate(members):
        single = simulate(
            plant, controller(name), reference(), duration=DURATION, disturbance=noise(), seed=9
        )
        want = compute_metrics(single)
        for key in ONLINE_METRICS:
            np.testing.assert_allclose(
                batch.metrics.per_joint[key][i], want.joint(key), rtol=1e-12, atol=1e-15
            )
            np.testing.assert_allclose(
                batch.metrics.totals[key][i], want.totals[key], rtol=1e-12, atol=1e-15
            )


def test_online_metrics_of_moves_that_end_late_or_never_start() -> None:
    """The overshoot is measured against the reference's last sample, also when the move is
    still under way at the end of the run; a hold (no joint moves) has no overshoot (NaN)."""
    members = plants(2)
    ready = nominal().poses["ready"]
    for ref, duration in ((reference(), 0.3), (Ramp(ready, ready, 0.4), 0.1)):
        batch = simulate_batch(members, controller("idc"), ref, duration=duration)
        for i, plant in enumerate(members):
            want = compute_metrics(simulate(plant, controller("idc"), ref, duration=duration))
            for key in ONLINE_METRICS:
                np.testing.assert_allclose(
                    batch.metrics.totals[key][i], want.totals[key], rtol=1e-12, atol=1e-15
                )
        assert batch.metrics.totals["overshoot"].shape == (2,)
    assert np.isnan(batch.metrics.totals["overshoot"]).all()


def test_the_overshoot_is_measured_against_the_last_reference_sample() -> None:
    """BatchMetrics' overshoot, by its definition on the full log: the largest excursion past
    q_ref[-1] in the direction of the move q0 → q_ref[-1], in % of its size (NaN for a joint
    that does not move); for a move still under way at the last sample (a joint past the
    sample before it, not yet at the last), one that has ended, and a step on the last sample."""
    ready = nominal().poses["ready"]
    step = Step(ready, ready + np.array([0.1, 0.0, -0.1]), t_step=0.0195)
    members = [Plant(nominal()), *plants(1)]
    for ref, duration in ((reference(), 0.3), (reference(), 0.6), (step, 0.02)):
        batch = simulate_batch(members, controller("aidlc"), ref, duration=duration)
        target, start = batch.q_ref[-1], batch.q[:, 0]
        direction = np.sign(target - start)
        excess = np.max((batch.q - target) * direction[:, None, :], axis=1)
        size = np.where(direction != 0, np.abs(target - start), np.nan)
        want = 100.0 * np.maximum(0.0, excess) / size
        got = batch.metrics.per_joint["overshoot"]
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=0)
        np.testing.assert_allclose(batch.metrics.totals["overshoot"], np.nanmax(want, axis=1))
        assert np.any(got > 0) or ref is step


def test_metrics_of_a_hold_and_of_no_interval_are_nan_without_a_warning() -> None:
    """Run with warnings as errors: a hold (no joint moves) has no overshoot, and a member
    that fails in its first interval (a non-finite torque) has no torque RMS over no time;
    both are NaN, and NumPy's 0/0 behind them warns about nothing."""
    ready = nominal().poses["ready"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        hold = simulate_batch(plants(2), controller("idc"), Step(ready, ready), duration=0.02)
        fails = simulate_batch(plants(2), controller("idc"), Step(ready, ready), duration=0.02,
                               dq0=[1e200, 0.0, 0.0])  # fmt: skip
    assert hold.completed.all() and np.isnan(hold.metrics.per_joint["overshoot"]).all()
    assert np.isnan(hold.metrics.totals["overshoot"]).all()
    assert list(fails.steps_completed) == [0, 0]
    assert fails.failure_reason == ["joint 1: the controller returned a non-finite torque"] * 2
    assert np.isnan(fails.metrics.per_joint["torque_rms"]).all()


def test_the_batch_reports_its_settings() -> None:
    ctrl = controller("idc")
    run: dict[str, Any] = {"duration": 0.02, "sample_time": 2e-3, "seeds": [3, 4]}
    batch = simulate_batch(
        plants(2), ctrl, reference(), limit_margin=(0.1, 0.2), log="decimated", log_every=2, **run
    )
    assert batch.sample_time == 2e-3 and batch.log_every == 2
    assert batch.info["controller"] == "idc"
    assert batch.info["controller_parameters"].keys() == ctrl.parameters().keys()
    for key, value in ctrl.parameters().items():
        np.testing.assert_array_equal(batch.info["controller_parameters"][key], value)
    assert batch.info["seeds"] == [3, 4]
    assert batch.info["position_bound"] == 100.0 and batch.info["velocity_bound"] == 1000.0
    assert batch.info["limit_margin"] == [0.1, 0.2]
    off = simulate_batch(plants(2), ctrl, reference(), limit_margin=None, **run)
    assert off.info["limit_margin"] is None and off.log_every == 1
    bare = simulate_batch(plants(2), ctrl, reference(), log="metrics", **run)
    assert bare.t.shape == (0,) and bare.log_every == 0
    for name in ("q_ref", "dq_ref", "ddq_ref"):
        assert getattr(bare, name).shape == (0, 3)


def test_a_run_of_one_interval_logs_its_signals() -> None:
    batch = simulate_batch(plants(2), controller("aidlc"), reference(), duration=1e-3)
    single = simulate(plants(2)[1], controller("aidlc"), reference(), duration=1e-3)
    assert batch.signals.keys() == single.signals.keys() and "theta" in batch.signals
    for key, value in single.signals.items():
        assert batch.signals[key].shape[:2] == (2, 1) and np.all(np.isfinite(value))
        np.testing.assert_array_equal(batch.signals[key][1], value)


def test_the_sub_steps_are_chosen_for_the_stiffest_plant_of_the_batch() -> None:
    """A rigid PUMA 560 first and the same arm with its published viscous friction second:
    the batch takes the sub-steps the second needs, and its member equals its own run."""
    model = puma560()
    viscous = Plant(model, JointFriction(puma560_friction(6).viscous, np.zeros(6), np.zeros(6)))
    ready = model.poses["ready"]
    ref = Ramp(ready, ready + 0.2, 0.5)
    ctrl = make_controller("idc", model)
    alone = simulate(viscous, ctrl, ref, duration=0.01)
    assert alone.info["substeps"] >= 2
    batch = simulate_batch([Plant(model), viscous], ctrl, ref, duration=0.01)
    assert batch.info["substeps"] == alone.info["substeps"]
    np.testing.assert_array_equal(batch.q[1], alone.q)


def test_a_controller_on_another_kinematic_chain_is_refused() -> None:
    """The plants of a batch may differ from the controller's model in inertia and friction,
    not in link lengths (10 cm, 0.1 %, 1e-6 relative or 1 nm longer): one chain is one to
    1e-12, as ChainDynamics.from_models compares the plants of a batch."""
    arm = two_link_arm()
    ref = Ramp([0.0, 0.0], [0.2, 0.1], 0.1)
    length = TWO_LINK_LENGTHS[0]
    for longer in (length + 0.1, length * 1.001, length * (1 + 1e-6), length + 1e-9):
        other = two_link_arm(lengths=(longer, TWO_LINK_LENGTHS[1]))
        ctrl = make_controller("idc", other)
        with pytest.raises(
            InvalidParameterError,
            match=r"^the controller's nominal model and the plant must share one kinematic chain$",
        ):
            simulate_batch([Plant(arm), Plant(arm)], ctrl, ref, duration=0.01)
        with pytest.raises(ArmControlError, match=r"plants must share kinematics$"):
            simulate_batch([Plant(arm), Plant(other)], ctrl, ref, duration=0.01)


def test_a_list_of_disturbances_makes_the_batch_and_they_share_one_correlation_time() -> None:
    one = BandLimitedNoise(std=[1.0, 1.0, 1.0], correlation_time=1e-3)
    batch = simulate_batch(plants(1)[0], controller("idc"), reference(), duration=0.01,
                           disturbance=[one, one])  # fmt: skip
    assert batch.n_members == 2
    slower = BandLimitedNoise(std=[1.0, 1.0, 1.0], correlation_time=2e-3)
    with pytest.raises(
        InvalidParameterError,
        match=r"^disturbances of one batch must have one correlation time, got several$",
    ):
        simulate_batch(plants(1)[0], controller("idc"), reference(), duration=0.01,
                       disturbance=[one, slower])  # fmt: skip


def test_members_of_another_size_or_noise_of_another_size_are_named() -> None:
    with pytest.raises(InvalidParameterError, match=r"^plants must all have 3 joints, got 2$"):
        simulate_batch(
            [plants(1)[0], Plant(two_link_arm())], controller("idc"), reference(), duration=0.01
        )
    with pytest.raises(InvalidParameterError, match=r"^q_std must have shape \(3,\), got"):
        simulate_batch(plants(1), controller("idc"), reference(), duration=0.01,
                       sensor_noise=SensorNoise(q_std=[1e-3, 1e-3]))  # fmt: skip


def test_log_modes_agree() -> None:
    members = plants(2)
    kwargs: dict[str, Any] = {"duration": DURATION, "disturbance": noise(), "seeds": [1, 2]}
    full = simulate_batch(members, controller("aidlc"), reference(), **kwargs, log="full")
    dec = simulate_batch(
        members, controller("aidlc"), reference(), **kwargs, log="decimated", log_every=25
    )
    bare = simulate_batch(members, controller("aidlc"), reference(), **kwargs, log="metrics")
    np.testing.assert_array_equal(dec.q, full.q[:, ::25])
    np.testing.assert_array_equal(dec.tau, full.tau[:, ::25])
    np.testing.assert_array_equal(dec.signals["theta"], full.signals["theta"][:, ::25])
    np.testing.assert_array_equal(dec.t, full.t[::25])
    assert bare.q.shape == (2, 0, 3) and bare.tau.shape == (2, 0, 3) and bare.signals == {}
    for other in (dec, bare):
        np.testing.assert_array_equal(other.q_final, full.q_final)
        np.testing.assert_array_equal(
            other.controller_state["theta"], full.controller_state["theta"]
        )
        for key in ONLINE_METRICS:
            np.testing.assert_array_equal(other.metrics.totals[key], full.metrics.totals[key])


def test_logs_too_large_are_refused_before_work() -> None:
    with pytest.raises(InvalidParameterError, match="GiB"):
        simulate_batch(
            plants(1) * 1000,
            controller("aidlc"),
            reference(),
            duration=10.0,
            max_log_bytes=2**30,
        )


def test_batch_refuses_members_it_cannot_run_together() -> None:
    with pytest.raises(InvalidParameterError, match="one type"):
        simulate_batch(
            plants(1), [controller("idc"), controller("smc")], reference(), duration=0.01
        )
    with pytest.raises(InvalidParameterError, match="plants has 2, seeds has 3"):
        simulate_batch(plants(2), controller("idc"), reference(), duration=0.01, seeds=[1, 2, 3])
    with pytest.raises(InvalidParameterError, match="log"):
        simulate_batch(plants(1), controller("idc"), reference(), duration=0.01, log="some")


def test_stiff_six_joint_puma_with_friction_gets_the_substeps_it_needs() -> None:
    """The wrist's viscous friction is too stiff for RK4 at 1 ms (h·B₆/M₆₆ ≈ 5.4 > 2.785; the run
    used to fail at t = 2 ms): the run chooses more sub-steps, refuses too few, and with the
    viscous part alone agrees with a 4× finer integration. (With the Coulomb part too the
    wrist chatters around q̇ = 0, where no step size converges; the run must still finish.)"""
    model = puma560()
    published = puma560_friction(6)
    viscous = JointFriction(published.viscous, np.zeros(6), np.zeros(6))
    ready = model.poses["ready"]
    ref = Ramp(ready, ready + 0.2, 0.5)
    w = np.diag(model.mass_matrix(ready)) / model.mass_matrix(ready)[0, 0]
    ctrl = make_controller("aidlc", model, a=20.0 * w, adaptation_rate=50.0 * w)
    full = simulate(Plant(model, published), ctrl, ref, duration=1.0)
    assert full.completed and full.info["substeps"] >= 2
    res = simulate(Plant(model, viscous), ctrl, ref, duration=1.0)
    assert res.info["substeps"] == full.info["substeps"]
    finer = simulate(
        Plant(model, viscous), ctrl, ref, duration=1.0, substeps=4 * res.info["substeps"]
    )
    assert np.max(np.abs(res.q - finer.q)) < 1e-6
    for plant in (Plant(model, published), Plant(model, viscous)):
        with pytest.raises(InvalidParameterError, match=f"substeps >= {res.info['substeps']}"):
            simulate(plant, ctrl, ref, duration=1.0, substeps=1)
    # a batch runs at the sub-steps of its stiffest member, wherever it stands; a plant that
    # several members share is checked once, a distinct one never skipped
    stiff, soft = Plant(model, viscous), Plant(model)
    for members in ([stiff, soft], [soft, stiff], [stiff, soft, soft], [soft, stiff, stiff]):
        batch = simulate_batch(members, ctrl, ref, duration=0.01, log="metrics")
        assert batch.info["substeps"] == res.info["substeps"], members
    assert simulate_batch([soft, soft], ctrl, ref, duration=0.01).info["substeps"] == 1


# -------------------------------------------------------------------------------------------
# explicit state and the object API
# -------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", LAWS)
def test_object_api_in_a_hand_written_loop_equals_simulate(name: str) -> None:
    """The same law, held by the object and called from a user's loop with the built-in
    integrator, gives simulate()'s numbers bit for bit."""
    plant = plants(1)[0]
    ref = reference()
    ts, steps = 1e-3, 300
    res = simulate(plant, controller(name), ref, duration=steps * ts, log_signals=False)
    ctrl = controller(name)
    ctrl.reset(ts)
    integrator = plant.make_integrator()
    q, dq = ref.start.copy(), np.zeros(3)
    for k in range(steps):
        tau = ctrl(k * ts, q, dq, *ref.evaluate(k * ts))
        np.testing.assert_array_equal(tau, res.tau[k])
        integrator.step(q, dq, tau, ts)
    np.testing.assert_array_equal(q, res.q[-1])
    for key, value in res.controller_state.items():
        np.testing.assert_array_equal(ctrl.state[key], value)


@pytest.mark.parametrize("name", LAWS)
def test_step_carries_a_batch_axis(name: str) -> None:
    ctrl = controller(name)
    rng = np.random.default_rng(0)
    q = nominal().poses["ready"] + rng.uniform(-0.1, 0.1, (2, 4, 3))
    dq = rng.uniform(-0.5, 0.5, (2, 4, 3))
    q_d, dq_d, ddq_d = reference().evaluate(0.2)
    s0 = ctrl.initial_state(1e-3)
    state = np.broadcast_to(s0, (2, 4, s0.size)) + rng.uniform(-1, 1, (2, 4, s0.size))
    tau, s1, sig = ctrl.step(state, 0.2, q, dq, q_d, dq_d, ddq_d, sample_time=1e-3, log=True)
    assert tau.shape == (2, 4, 3) and s1.shape == state.shape
    for i in range(2):
        for j in range(4):
            t1, n1, g1 = ctrl.step(
                state[i, j], 0.2, q[i, j], dq[i, j], q_d, dq_d, ddq_d, sample_time=1e-3, log=True
            )
            np.testing.assert_array_equal(tau[i, j], t1)
            np.testing.assert_array_equal(s1[i, j], n1)
            for key in g1:
                np.testing.assert_array_equal(sig[key][i, j], g1[key])


def test_state_can_be_inspected_set_copied_and_restarted() -> None:
    ctrl = controller("aidlc")
    ctrl.reset(1e-3)
    start = ctrl.state_vector
    q_d, dq_d, ddq_d = reference().evaluate(0.1)
    q = q_d + 0.05
    for _ in range(5):
        ctrl(0.1, q, dq_d, q_d, dq_d, ddq_d)
    moved = ctrl.state
    assert moved["theta"].shape == (3, ctrl.n_sets) and np.any(moved["theta"] != 0)
    saved = ctrl.state_vector
    tau_a = ctrl(0.1, q, dq_d, q_d, dq_d, ddq_d)
    ctrl.set_state(saved)  # back to the saved state: the same call gives the same torque
    np.testing.assert_array_equal(ctrl(0.1, q, dq_d, q_d, dq_d, ddq_d), tau_a)
    ctrl.set_state(moved)  # named arrays work too
    np.testing.assert_array_equal(ctrl.state_vector, saved)
    ctrl.reset(1e-3)
    np.testing.assert_array_equal(ctrl.state_vector, start)
    with pytest.raises(InvalidParameterError, match="theta"):
        ctrl.set_state({"theta": np.zeros(3)})
    with pytest.raises(InvalidParameterError, match="state"):
        ctrl.set_state(np.zeros(2))


def test_object_api_checks_its_inputs() -> None:
    ctrl = controller("idc")
    with pytest.raises(InvalidParameterError, match="reset"):
        ctrl(0.0, np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))
    ctrl.reset(1e-3)
    with pytest.raises(InvalidParameterError, match="dq"):
        ctrl(0.0, np.zeros(3), [0.0, np.nan, 0.0], np.zeros(3), np.zeros(3), np.zeros(3))
    with pytest.raises(InvalidParameterError, match="q_d"):
        ctrl(0.0, np.zeros(3), np.zeros(3), np.zeros(2), np.zeros(3), np.zeros(3))


def test_batch_metrics_as_dict_is_json_with_nan_as_null() -> None:
    """Totals as a list over members, per-joint values as (B, n) nested lists; a value that
    is not finite (a metric undefined for a member) becomes None, i.e. JSON null."""
    from armcontrol.simulation.batch import BatchMetrics

    m = BatchMetrics(
        per_joint={"iae": np.array([[0.5, np.nan], [1.0, 2.0]])},
        totals={"iae": np.array([np.inf, 3.0]), "peak_torque": np.array([4.0, 5.0])},
    )
    d = m.as_dict()
    assert d == {
        "totals": {"iae": [None, 3.0], "peak_torque": [4.0, 5.0]},
        "per_joint": {"iae": [[0.5, None], [1.0, 2.0]]},
    }
    assert all(type(x) is float for x in d["totals"]["peak_torque"])


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"log": "some"}, "log must be one of ['full', 'decimated', 'metrics'], got 'some'"),
        ({"log": "decimated", "log_every": 0}, "log_every must be an integer >= 1, got 0"),
        (
            {"log": "decimated", "log_every": 2.5},
            "log_every must be an integer >= 1, got 2.5 of type float",
        ),
        ({"chunk_size": 0}, "chunk_size must be an integer >= 1, got 0"),
        ({"log_signals": "yes"}, "log_signals must be True or False, got 'yes' of type str"),
        ({"max_log_bytes": -1.0}, "max_log_bytes must be finite and > 0, got -1.0"),
    ],
)
def test_batch_settings_errors_name_the_setting(kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(ArmControlError) as info:
        simulate_batch(plants(1), controller("idc"), reference(), duration=0.01, **kwargs)
    assert str(info.value) == message


def test_batch_passes_the_start_state_substeps_and_default_seed_to_every_member() -> None:
    """q0, dq0 and substeps reach the loop (the batch equals ``simulate`` with them), the
    default seed is 0, and a decimated log keeps every 10th sample by default."""
    ctrl = controller("aidlc")
    noise = BandLimitedNoise(std=[2.0, 2.0, 1.0], correlation_time=2e-3)
    q0 = nominal().poses["ready"] + [0.05, -0.02, 0.03]
    dq0 = np.array([0.1, -0.2, 0.3])
    kw: dict[str, Any] = {"duration": 0.05, "disturbance": noise, "q0": q0, "dq0": dq0}
    batch = simulate_batch(plants(1), ctrl, reference(), substeps=2, **kw)
    one = simulate(plants(1)[0], ctrl, reference(), substeps=2, seed=0, **kw)
    np.testing.assert_array_equal(batch.q[0], one.q)
    np.testing.assert_array_equal(batch.tau[0], one.tau)
    assert batch.q[0, 0].tolist() == q0.tolist() and batch.dq[0, 0].tolist() == dq0.tolist()
    coarse = simulate(plants(1)[0], ctrl, reference(), substeps=1, seed=0, **kw)
    assert not np.array_equal(coarse.q, one.q)  # the substeps made a difference
    thin = simulate_batch(plants(1), ctrl, reference(), log="decimated", **kw)
    np.testing.assert_array_equal(thin.t, one.t[::10])


def test_batch_argument_types_are_named() -> None:
    """The compiled controllers are listed by name for a controller that is not one."""

    class Zero(StaticController):
        def torque(self, t, q, dq, q_d, dq_d, ddq_d):  # type: ignore[no-untyped-def]
            return np.zeros(3)

    names = ", ".join(
        sorted(k for k, v in CONTROLLERS.items() if issubclass(v, CompiledController))
    )
    cases = [
        (
            (plants(1), Zero(nominal()), reference()),
            f"controller must be a compiled controller ({names}), got Zero; run other "
            "controllers with simulate()",
        ),
        (
            ([object()], controller("idc"), reference()),
            "plants must be Plant or VaryingPlant objects (the built-in plant), got object",
        ),
        ((plants(1), controller("idc"), None), "reference must be a Reference, got NoneType"),
    ]
    assert names == "aidlc, fidlc, idc, smc"
    for args, message in cases:
        with pytest.raises(InvalidTypeError) as info:
            simulate_batch(*args, duration=0.01)  # type: ignore[arg-type]
        assert str(info.value) == message
