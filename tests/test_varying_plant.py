"""Plants whose parameters change during a run (VaryingPlant), against independent truth.

- Energy: with zero input and no friction the energy of the plant of the moment is conserved
  before and after a payload step, and across it jumps by the two models' energy difference
  at the state of the switch, computed with Pinocchio; under control with friction, the
  energy change of every interval is the work of the held torque less the friction's, with
  the plant of each side of the switch.
- When: a step at t is seen from the first sample instant at or after t, in both loops.
- Torque balance: τ_k = M(q) q̈ + C q̇ + G + F at the logged states (Pinocchio's RNEA with q̈
  from the logged velocities) holds with the model of each sample's instant and not with the
  other — for a payload step, a drift and a step in friction.
- A drift's parameters at mid-ramp are the average of the two sets, and so are M, C and G.
- The compiled and Python loops, and a batch of varying and fixed plants, agree bit for bit
  with separate ``simulate`` runs, also when a change drives a joint past its limit.
"""

from __future__ import annotations

import functools
import re
from typing import Any

import numpy as np
import pinocchio as pin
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
from armcontrol.models import JointFriction, Manipulator, puma560, puma560_3dof, two_link_arm
from armcontrol.models.kernels import pack_inertials
from armcontrol.references import Quintic, Step
from armcontrol.simulation import (
    Plant,
    PlantChange,
    SimulationResult,
    VaryingPlant,
    make_plant,
    simulate,
    simulate_batch,
    stable_substeps,
)
from armcontrol.simulation.integrators import RK4Plant, RK4VaryingPlant, blend_inertials
from helpers import InPython

TS = 1e-3
COMPILED = sorted(k for k, v in CONTROLLERS.items() if issubclass(v, CompiledController))


@functools.cache
def puma() -> Manipulator:
    return puma560_3dof()


def move() -> Quintic:
    """0.6 s quintic move of the 3-joint PUMA, fast enough that no joint sticks on friction
    in the middle of it."""
    return Quintic(puma().poses["ready"], puma().poses["ready"] + [0.5, -0.4, 0.6], 0.6)


class ZeroTorque(StaticController):
    name = "zero"

    def torque(self, t, q, dq, q_d, dq_d, ddq_d):  # type: ignore[no-untyped-def]
        return np.zeros(self.n_joints)


def pinocchio_energy(model: Manipulator, q: np.ndarray, dq: np.ndarray) -> float:
    pm = model.pinocchio_model
    data = pm.createData()
    m = pin.crba(pm, data, q)
    m = np.triu(m) + np.triu(m, 1).T
    return float(0.5 * dq @ m @ dq + pin.computePotentialEnergy(pm, data, q))


def balance_residual(plant: Plant, res: SimulationResult) -> np.ndarray:
    """τ_k − (M q̈ + C q̇ + G + F) over each interval k, (N, n), by Pinocchio's RNEA at the
    interval's midpoint with q̈ = (q̇_{k+1} − q̇_k) / T_s (second order in T_s)."""
    pm = plant.model.pinocchio_model
    data = pm.createData()
    q = 0.5 * (res.q[1:] + res.q[:-1])
    dq = 0.5 * (res.dq[1:] + res.dq[:-1])
    ddq = np.diff(res.dq, axis=0) / res.sample_time
    out = np.empty_like(res.tau)
    for k in range(res.tau.shape[0]):
        friction = 0.0 if plant.friction is None else plant.friction.torque(dq[k])
        out[k] = res.tau[k] - pin.rnea(pm, data, q[k], dq[k], ddq[k]) - friction
    return out


def smooth_intervals(res: SimulationResult, v_min: float = 1e-2) -> np.ndarray:
    """(N,) True where every joint moves at > v_min rad/s in one direction over the interval
    (the Coulomb term is constant there, so the finite difference is accurate)."""
    v0, v1 = res.dq[:-1], res.dq[1:]
    same = (np.abs(v0) > v_min) & (np.abs(v1) > v_min) & (np.sign(v0) == np.sign(v1))
    return np.asarray(np.all(same, axis=1))


# --------------------------------------------------------------------------------------------
# energy across a payload step (Python loop, zero input, no friction)
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("case", ["pick-up", "drop"])
def test_energy_is_conserved_on_each_side_and_jumps_by_the_model_difference(case: str) -> None:
    arm = two_link_arm()
    light, heavy = Plant(arm), Plant(arm.perturbed(payload_mass=1.5))
    before, after = (light, heavy) if case == "pick-up" else (heavy, light)
    k_s = 300
    plant = VaryingPlant(before, after, k_s * TS)
    res = simulate(
        plant,
        ZeroTorque(arm),
        Step([0.0, 0.0], [0.0, 0.0]),
        duration=0.6,
        q0=[0.3, -0.5],
        dq0=[1.0, -2.0],
        limit_margin=None,  # free motion: the swing passes the arm's stated speeds
    )
    states = list(zip(res.q, res.dq, strict=True))
    e0 = np.array([pinocchio_energy(before.model, q, v) for q, v in states])
    e1 = np.array([pinocchio_energy(after.model, q, v) for q, v in states])
    assert np.abs(res.dq).max() > 5.0  # it swung
    tol = 1e-7 * abs(e0[0])  # RK4 at 1 ms drifts ~1e-9 of E here
    # conserved: the before-model's energy up to the switch, the after-model's from it on
    assert np.abs(e0[: k_s + 1] - e0[0]).max() < tol
    assert np.abs(e1[k_s:] - e1[k_s]).max() < tol
    # ... and the plant changed at the switch and nowhere else
    assert np.abs(e0[k_s:] - e0[k_s]).max() > 1e4 * tol
    assert np.abs(e1[: k_s + 1] - e1[k_s]).max() > 1e4 * tol
    # the jump is ½ q̇ᵀ(M₁ − M₀)q̇ + P₁(q) − P₀(q) at the state of the switch
    q, v = res.q[k_s], res.dq[k_s]
    pm0, pm1 = before.model.pinocchio_model, after.model.pinocchio_model
    d0, d1 = pm0.createData(), pm1.createData()
    m0, m1 = (np.triu(pin.crba(p, d, q)) for p, d in ((pm0, d0), (pm1, d1)))
    dm = (m1 - m0) + np.triu(m1 - m0, 1).T
    jump = 0.5 * v @ dm @ v + (
        pin.computePotentialEnergy(pm1, d1, q) - pin.computePotentialEnergy(pm0, d0, q)
    )
    assert abs(jump) > 1e4 * tol
    assert e1[-1] - e0[0] == pytest.approx(jump, abs=2 * tol)


def dissipated(plant: Plant, res: SimulationResult) -> np.ndarray:
    """∫ F(q̇)·q̇ dt over each interval, (N,), for intervals where no joint's q̇ changes sign:
    the Coulomb part is exactly T_c^± Δq; the viscous part B ∫ q̇² dt is Simpson's rule with
    the midpoint velocity of the cubic Hermite through the end velocities and the plant's
    accelerations there (Pinocchio's ABA), so its error is O(T_s⁵) per interval."""
    f = plant.friction
    dq = np.diff(res.q, axis=0)
    if f is None:
        return np.zeros(dq.shape[0])
    pm = plant.model.pinocchio_model
    data = pm.createData()
    h = res.sample_time
    v0, v1 = res.dq[:-1], res.dq[1:]
    a0 = np.array(
        [
            pin.aba(pm, data, q, v, t - f.torque(v))
            for q, v, t in zip(res.q[:-1], v0, res.tau, strict=True)
        ]
    )
    a1 = np.array(
        [
            pin.aba(pm, data, q, v, t - f.torque(v))
            for q, v, t in zip(res.q[1:], v1, res.tau, strict=True)
        ]
    )
    vm = 0.5 * (v0 + v1) + h * (a0 - a1) / 8.0
    coulomb = np.array([f.torque(v) for v in 0.5 * (v0 + v1)]) - f.viscous * 0.5 * (v0 + v1)
    viscous = f.viscous * h / 6.0 * (v0**2 + 4.0 * vm**2 + v1**2)
    return np.asarray((coulomb * dq).sum(axis=1) + viscous.sum(axis=1))


@pytest.mark.parametrize("case", ["payload", "friction"])
def test_energy_balance_under_control_holds_with_the_plant_of_each_side(case: str) -> None:
    """E(t_{k+1}) − E(t_k) = τ_k·(q_{k+1} − q_k) − ∫F(q̇)·q̇ dt over every interval (the
    torque is held, so its work is exact), with the energy (Pinocchio's CRBA and potential)
    and friction of the plant before the change up to the switch and of the plant after it
    from there: for a 2 kg payload picked up, and for the friction doubling, under IDC with
    friction on. The other side's plant misses the balance by 1e-4 J or more per interval."""
    k_s = 300
    if case == "payload":
        change = PlantChange(k_s * TS, payload_mass=2.0)
    else:
        change = PlantChange(k_s * TS, friction_scale=1.0)
    plant = make_plant(puma(), friction_scale=0.5, change=change)
    assert isinstance(plant, VaryingPlant)
    res = simulate(plant, make_controller("idc", puma()), move(), duration=0.6)
    work = (res.tau * np.diff(res.q, axis=0)).sum(axis=1)
    ok = smooth_intervals(res)
    assert ok[:k_s].sum() > 80 and ok[k_s:].sum() > 80 and ok[k_s - 1] and ok[k_s]
    residual = {}
    for side, p in (("before", plant.before), ("after", plant.after)):
        e = np.array([pinocchio_energy(p.model, q, v) for q, v in zip(res.q, res.dq, strict=True)])
        residual[side] = np.abs(np.diff(e) - work + dissipated(p, res))
    own = np.concatenate([residual["before"][:k_s], residual["after"][k_s:]])
    other = np.concatenate([residual["after"][:k_s], residual["before"][k_s:]])
    # RK4 at 1 ms and the quadrature: ~1e-12 J per interval, against ~0.05 J of work
    assert own[ok].max() < 1e-9
    assert own[ok].sum() < 1e-8  # and summed over each side
    assert np.median(other[:k_s][ok[:k_s]]) > 1e-4 and np.median(other[k_s:][ok[k_s:]]) > 1e-4


# --------------------------------------------------------------------------------------------
# torque balance with the model of each instant (compiled loop)
# --------------------------------------------------------------------------------------------


def _balance_case(case: str) -> VaryingPlant:
    half = 0.3
    if case == "payload":
        plant = make_plant(puma(), change=PlantChange(half, payload_mass=2.0))
    elif case == "friction":
        plant = make_plant(puma(), friction_scale=0.5, change=PlantChange(half, friction_scale=1.0))
    else:  # a drift over the whole run
        change = PlantChange(0.0, ramp=0.6, mass_scale=1.4, inertia_scale=1.3, payload_mass=1.0)
        plant = make_plant(puma(), friction_scale=0.5, change=change)
    assert isinstance(plant, VaryingPlant)
    return plant


@pytest.mark.parametrize("case", ["payload", "friction"])
def test_torque_balance_holds_with_the_model_of_each_side_of_a_step(case: str) -> None:
    plant = _balance_case(case)
    res = simulate(plant, make_controller("idc", puma()), move(), duration=0.6)
    k_s = 300
    ok = smooth_intervals(res)
    before, after = ok.copy(), ok.copy()
    before[k_s:] = False
    after[:k_s] = False
    assert before.sum() > 100 and after.sum() > 100
    r0 = np.abs(balance_residual(plant.before, res)).max(axis=1)
    r1 = np.abs(balance_residual(plant.after, res)).max(axis=1)
    # the finite difference is good to ~1e-4 N·m; the models differ by ~1 N·m or more
    assert r0[before].max() < 1e-3 and r1[after].max() < 1e-3
    assert r0[after].min() > 0.1 and r1[before].min() > 0.1


def test_friction_torque_changes_at_the_switch_sample_and_not_before() -> None:
    """The friction torque the plant applied, τ − (M q̈ + C q̇ + G), is F₀(q̇) up to the
    interval that ends at the switch and F₁(q̇) from the interval that starts there."""
    plant = _balance_case("friction")
    res = simulate(plant, make_controller("idc", puma()), move(), duration=0.6)
    k_s = 300
    rigid = balance_residual(Plant(plant.before.model), res)  # = the friction torque
    dq = 0.5 * (res.dq[1:] + res.dq[:-1])
    assert plant.before.friction is not None and plant.after.friction is not None
    f0 = np.array([plant.before.friction.torque(v) for v in dq])
    f1 = np.array([plant.after.friction.torque(v) for v in dq])
    ok = smooth_intervals(res)
    assert ok[k_s - 1] and ok[k_s]  # the joints move through the switch
    for k in (k_s - 20, k_s - 1):
        np.testing.assert_allclose(rigid[k], f0[k], atol=1e-3)
    for k in (k_s, k_s + 20):
        np.testing.assert_allclose(rigid[k], f1[k], atol=1e-3)
    assert np.abs(f1[k_s] - f0[k_s]).min() > 1.0


def test_a_drift_follows_the_model_of_each_sample_instant() -> None:
    plant = _balance_case("drift")
    res = simulate(plant, make_controller("idc", puma()), move(), duration=0.6)
    ok = smooth_intervals(res)
    for k in (150, 300, 450):
        assert ok[k]
        now = plant.at(res.t[k])
        fits = np.abs(balance_residual(now, res)[k]).max()
        ends = [np.abs(balance_residual(p, res)[k]).max() for p in (plant.before, plant.after)]
        assert fits < 1e-3 and min(ends) > 0.1, (k, fits, ends)


# --------------------------------------------------------------------------------------------
# the blend
# --------------------------------------------------------------------------------------------


def test_a_drift_at_mid_ramp_is_the_average_of_the_two_plants() -> None:
    base = puma560(rotor_inertia=True)
    arm = np.asarray(base.pinocchio_model.armature)
    heavy = base.perturbed(mass_scale=1.3, inertia_scale=0.8, payload_mass=2.0)
    f = JointFriction(np.full(6, 1.0), np.full(6, 2.0), np.full(6, -1.0))
    plant = VaryingPlant(
        Plant(base, f), Plant(heavy.with_rotor_inertia(2.0 * arm), f.scaled(3.0)), 1.0, ramp=2.0
    )
    assert [plant.weight(t) for t in (0.0, 1.0, 2.0, 3.0, 4.0)] == [0.0, 0.0, 0.5, 1.0, 1.0]
    mid = plant.at(2.0)
    p0, p1, pm = (p.model.pinocchio_model for p in (plant.before, plant.after, mid))
    for i in range(1, pm.njoints):
        avg = 0.5 * (p0.inertias[i].toDynamicParameters() + p1.inertias[i].toDynamicParameters())
        np.testing.assert_allclose(pm.inertias[i].toDynamicParameters(), avg, rtol=1e-12)
    np.testing.assert_allclose(pm.armature, 1.5 * arm, rtol=1e-15)
    assert mid.friction is not None
    np.testing.assert_allclose(mid.friction.viscous, 2.0)
    np.testing.assert_allclose(mid.friction.coulomb_negative, -2.0)
    # M, C and G are linear in these parameters: those of the mid plant are the averages
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, dq = rng.uniform(-2, 2, 6), rng.uniform(-2, 2, 6)
        for what in ("mass_matrix", "gravity_torque"):
            a, b, c = (getattr(p.model, what)(q) for p in (plant.before, plant.after, mid))
            np.testing.assert_allclose(c, 0.5 * (a + b), rtol=1e-10, atol=1e-12, err_msg=what)
        a, b, c = (p.model.coriolis_matrix(q, dq) for p in (plant.before, plant.after, mid))
        np.testing.assert_allclose(c, 0.5 * (a + b), rtol=1e-10, atol=1e-12)
    # the compiled blend the loops use gives the same packed parameters
    out = np.empty((6, 11))
    blend_inertials(0.5, pack_inertials(p0), pack_inertials(p1), out)
    np.testing.assert_allclose(out, pack_inertials(pm), rtol=1e-10, atol=1e-13)


def test_every_intermediate_plant_is_physical() -> None:
    """Each link's blended inertia about its centre of mass is positive semidefinite and obeys
    the triangle inequality, at every weight, for a payload far out on a light link."""
    arm = two_link_arm()
    plant = VaryingPlant(Plant(arm), Plant(arm.perturbed(payload_mass=5.0)), 0.0, ramp=1.0)
    for t in np.linspace(0.0, 1.0, 11):
        for body in list(plant.at(t).model.pinocchio_model.inertias)[1:]:
            eig = np.linalg.eigvalsh(np.asarray(body.inertia))
            assert eig.min() >= -1e-12
            assert eig[0] + eig[1] >= eig[2] - 1e-12


# --------------------------------------------------------------------------------------------
# the loops agree, and before a change nothing differs
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("ramp", [0.0, 0.2])
def test_python_loop_equals_compiled_loop_bit_for_bit(ramp: float) -> None:
    plant = make_plant(
        puma(), friction_scale=0.5, change=PlantChange(0.2, ramp=ramp, payload_mass=2.0,
                                                       friction_scale=1.0)
    )  # fmt: skip
    compiled = simulate(plant, make_controller("aidlc", puma()), move(), duration=0.6)
    python = simulate(plant, InPython(make_controller("aidlc", puma())), move(), duration=0.6)
    np.testing.assert_array_equal(python.q, compiled.q)
    np.testing.assert_array_equal(python.dq, compiled.dq)
    np.testing.assert_array_equal(python.tau, compiled.tau)


def plant_cases() -> list[Plant | VaryingPlant]:
    """A payload picked up, one dropped, a drift, a step in friction and a fixed plant."""
    nominal = puma()
    cases: list[Any] = [
        make_plant(nominal, friction_scale=0.5, change=PlantChange(0.2, payload_mass=1.5)),
        make_plant(nominal, payload_mass=1.5, change=PlantChange(0.3004, payload_mass=0.0)),
        make_plant(
            nominal, change=PlantChange(0.0, ramp=0.6, mass_scale=[1.3, 0.9, 1.2], friction_scale=1)
        ),
        make_plant(nominal, friction_scale=0.3, change=PlantChange(0.4, friction_scale=1.0)),
        make_plant(nominal, mass_scale=1.1, friction_scale=0.5),
    ]
    return cases


@pytest.mark.parametrize("name", COMPILED)
def test_batch_of_varying_and_fixed_plants_equals_separate_runs(name: str) -> None:
    kwargs: dict[str, Any] = {"fidlc": {"sets_per_input": 3}}.get(name, {})
    ctrl = make_controller(name, puma(), **kwargs)
    assert isinstance(ctrl, CompiledController)
    noise = BandLimitedNoise.relative_to_nominal(puma(), move(), 0.6, level=0.3)
    sensor = SensorNoise(q_std=1e-4, dq_std=1e-3)
    members = plant_cases()
    seeds = [1, 2, 3, 4, 5]
    run: dict[str, Any] = {"duration": 0.6, "disturbance": noise, "sensor_noise": sensor}
    batch = simulate_batch(members, ctrl, move(), seeds=seeds, **run)
    assert batch.completed.all()
    for i, plant in enumerate(members):
        single = simulate(plant, ctrl, move(), seed=seeds[i], **run)
        for field in ("q", "dq", "tau"):
            np.testing.assert_array_equal(getattr(batch, field)[i], getattr(single, field))
        for key, value in single.controller_state.items():
            np.testing.assert_array_equal(batch.controller_state[key][i], value)
    # the changes acted: each varying member differs from its plant before the change
    fixed = simulate_batch([p.before for p in members[:4]], ctrl, move(), seeds=seeds[:4], **run)
    for i in range(4):
        assert not np.array_equal(fixed.q[i], batch.q[i])


def test_a_change_that_drives_a_joint_past_its_limit_fails_there_in_batch_and_single() -> None:
    """20 kg picked up at 0.2004 s (seen from 0.201 s) while a soft IDC holds the ready pose:
    the arm sags and joint 3 exceeds its 2 rad/s (limit_margin 0 on velocity). The joint-limit
    check stops that member at the same sample in simulate and simulate_batch, with the same
    logs; the plant before the change and a lighter pick-up finish."""
    ref = Step(puma().poses["ready"], puma().poses["ready"])
    ctrl = make_controller("idc", puma(), kp=9.0, kv=6.0)
    assert isinstance(ctrl, CompiledController)
    heavy = make_plant(puma(), change=PlantChange(0.2004, payload_mass=20.0))
    light = make_plant(puma(), change=PlantChange(0.2004, payload_mass=5.0))
    assert isinstance(heavy, VaryingPlant)
    run: dict[str, Any] = {"duration": 0.6, "limit_margin": (0.25, 0.0)}
    batch = simulate_batch([heavy.before, heavy, light], ctrl, ref, **run)
    assert batch.completed.tolist() == [True, False, True]
    with pytest.raises(SimulationError) as info:
        simulate(heavy, ctrl, ref, **run)
    err = info.value
    assert err.joint == batch.failure_joint[1] == 2
    assert err.time == batch.failure_time[1] and 0.201 < err.time < 0.6
    assert "velocity limit 2 rad/s" in str(err) and "dq exceeds" in batch.failure_reason[1]
    steps = int(batch.steps_completed[1])
    assert err.result is not None and err.result.q.shape[0] == steps + 1
    np.testing.assert_array_equal(batch.q[1, : steps + 1], err.result.q)
    np.testing.assert_array_equal(batch.tau[1, :steps], err.result.tau)
    assert np.abs(err.result.dq[-1, 2]) > 2.0 >= np.abs(err.result.dq[-2]).max()
    for ctrl_python in (InPython(ctrl),):  # the Python loop stops at the same sample
        with pytest.raises(SimulationError) as again:
            simulate(heavy, ctrl_python, ref, **run)
        assert again.value.time == err.time and again.value.joint == err.joint


def test_closed_loop_payload_pick_up_idc_keeps_an_offset_aidlc_recovers() -> None:
    """2 kg picked up at 0.75 s, 0.25 s after a 0.5 s move ends. Up to the switch the run is
    the fixed plant's bit for bit; after it IDC (PD, no integral) settles to a steady offset
    against the payload's weight, while AIDLC's adaptation brings its error back down."""
    ref = Quintic(puma().poses["ready"], puma().poses["ready"] + [0.3, -0.2, 0.25], 0.5)
    k_s = 750
    plant = make_plant(puma(), change=PlantChange(k_s * TS, payload_mass=2.0))
    assert isinstance(plant, VaryingPlant)
    gains = {
        "idc": {},
        "aidlc": {"lam": 20, "a": [45, 53, 7], "adaptation_rate": [2000, 2400, 330]},
    }
    peak, final = {}, {}
    for name, kw in gains.items():
        ctrl = make_controller(name, puma(), **kw)
        res = simulate(plant, ctrl, ref, duration=1.5)
        fixed = simulate(plant.before, ctrl, ref, duration=1.5)
        np.testing.assert_array_equal(res.q[: k_s + 1], fixed.q[: k_s + 1])
        assert not np.array_equal(res.q[k_s + 1], fixed.q[k_s + 1])
        err = np.abs(res.q_ref - res.q).max(axis=1)
        err_fixed = np.abs(fixed.q_ref - fixed.q).max(axis=1)
        peak[name], final[name] = err[k_s:].max(), err[-1]
        assert peak[name] > 10 * err[k_s - 50 : k_s + 1].max()  # the payload is felt
        assert final[name] > 10 * err_fixed[-1]
    assert final["idc"] > 0.9 * peak["idc"]  # a steady offset: no recovery
    assert final["aidlc"] < 0.5 * peak["aidlc"]  # recovering
    assert peak["aidlc"] < 0.1 * final["idc"]


# --------------------------------------------------------------------------------------------
# building and checking
# --------------------------------------------------------------------------------------------


def test_make_plant_builds_the_four_cases_from_numbers() -> None:
    nominal = puma()
    masses = nominal.link_masses()
    pick = make_plant(nominal, change=PlantChange(1.0, payload_mass=2.0))
    drop = make_plant(nominal, payload_mass=2.0, change=PlantChange(1.0, payload_mass=0.0))
    drift = make_plant(nominal, change=PlantChange(0.0, ramp=5.0, mass_scale=1.3))
    rub = make_plant(nominal, friction_scale=0.5, change=PlantChange(2.0, friction_scale=1.0))
    assert isinstance(pick, VaryingPlant) and isinstance(drop, VaryingPlant)
    assert isinstance(drift, VaryingPlant) and isinstance(rub, VaryingPlant)
    np.testing.assert_allclose(pick.before.model.link_masses(), masses)
    np.testing.assert_allclose(pick.after.model.link_masses(), masses + np.array([0, 0, 2.0]))
    np.testing.assert_allclose(drop.before.model.link_masses(), masses + np.array([0, 0, 2.0]))
    np.testing.assert_allclose(drop.after.model.link_masses(), masses)
    assert (pick.start, pick.ramp, drift.start, drift.ramp) == (1.0, 0.0, 0.0, 5.0)
    np.testing.assert_allclose(drift.after.model.link_masses(), 1.3 * masses)
    assert rub.before.friction is not None and rub.after.friction is not None
    np.testing.assert_allclose(rub.after.friction.viscous, 2 * rub.before.friction.viscous)
    np.testing.assert_allclose(rub.after.model.link_masses(), masses)
    assert isinstance(make_plant(nominal), Plant)  # no change: the fixed plant, as before


def test_a_varying_plant_gets_the_substeps_of_its_stiffer_end() -> None:
    """The 6-joint PUMA's wrist needs 3 RK4 steps per ms with its published friction and 1
    without: a plant whose friction appears during the run needs 3."""
    plant = make_plant(puma560(), change=PlantChange(0.5, friction_scale=1.0))
    assert isinstance(plant, VaryingPlant)
    q = np.zeros((1, 6))
    assert stable_substeps(plant.before, TS, q) == 1
    assert stable_substeps(plant, TS, q) == stable_substeps(plant.after, TS, q) == 3


def _run(plant: Any, **kw: Any) -> None:
    simulate(plant, make_controller("idc", puma()), move(), **{"duration": 0.6, **kw})


@pytest.mark.parametrize(
    ("build", "error", "message"),
    [
        (
            lambda: VaryingPlant(Plant(puma()), Plant(two_link_arm()), 0.1),
            ValueError,
            "after has 2 joints, before has 3: a varying plant changes its parameters, not its "
            "kinematic chain",
        ),
        (
            lambda: VaryingPlant(
                Plant(two_link_arm()), Plant(two_link_arm(lengths=(0.7, 0.5))), 0.1
            ),
            ValueError,
            "after must share before's kinematic chain and gravity (only inertial parameters, "
            "rotor inertias and friction may change): two-link (models[1]): joint 'joint2' "
            "(joint 2) differs from two-link's (placement translation [0.7 0.  0. ] vs "
            "[0.6 0.  0. ]): plants must share kinematics",
        ),
        (
            lambda: VaryingPlant(puma(), Plant(puma()), 0.1),
            TypeError,
            "before must be a Plant (the built-in plant), got Manipulator",
        ),
        (
            lambda: VaryingPlant(Plant(puma()), puma(), 0.1),
            TypeError,
            "after must be a Plant (the built-in plant), got Manipulator",
        ),
        (
            lambda: VaryingPlant(Plant(puma()), Plant(puma()), -1.0),
            ValueError,
            "start must be finite and >= 0, got -1.0",
        ),
        (
            lambda: VaryingPlant(Plant(puma()), Plant(puma()), 0.1, ramp=np.nan),
            ValueError,
            "ramp must be finite and >= 0, got nan",
        ),
        (
            lambda: PlantChange(0.1, ramp=-1.0),
            ValueError,
            "change.ramp must be finite and >= 0, got -1.0",
        ),
        (
            lambda: PlantChange(0.1),
            ValueError,
            "change sets nothing: give at least one of mass_scale, inertia_scale, payload_mass, "
            "friction_scale",
        ),
        (
            lambda: PlantChange(0.1, payload_mass=-1.0),
            ValueError,
            "change.payload_mass must be finite and >= 0, got -1.0",
        ),
        (
            lambda: PlantChange(0.1, mass_scale=[1.0, 0.0, 1.0]),
            ValueError,
            "change.mass_scale must be finite and > 0, got [1.0, 0.0, 1.0]",
        ),
        (
            lambda: PlantChange(0.1, friction_scale="1"),
            TypeError,
            "change.friction_scale must be a number, got '1' of type str",
        ),
        (
            lambda: PlantChange("1", payload_mass=1.0),
            TypeError,
            "change.start must be a number, got '1' of type str",
        ),
        (
            lambda: make_plant(puma(), change={"start": 1.0}),
            TypeError,
            "change must be a PlantChange or None, got dict",
        ),
        (
            lambda: make_plant(puma(), change=PlantChange(0.1, payload_mass=1e4)),
            ValueError,
            "change.payload_mass = 10000 kg exceeds MAX_PAYLOAD_RATIO × the arm's mass = 10 × "
            "24.45 kg = 244.5 kg",
        ),
        (
            lambda: make_plant(puma(), engine="mujoco", change=PlantChange(0.1, payload_mass=1)),
            ValueError,
            "change: a plant that changes during the run needs engine='builtin' (a MuJoCo plant "
            "is fixed for a run)",
        ),
    ],
)
def test_bad_varying_plants_are_refused_before_any_work(
    build: Any, error: type[Exception], message: str
) -> None:
    with pytest.raises(error) as info:
        build()
    assert isinstance(info.value, ArmControlError)
    assert str(info.value) == message


def test_a_varying_plant_describes_itself_as_plain_data() -> None:
    heavy = puma().perturbed(payload_mass=1.0)
    plant = VaryingPlant(Plant(puma()), Plant(heavy), 0.5, ramp=0.25)
    assert plant.describe() == {
        "before": puma().name,
        "after": heavy.name,
        "start": 0.5,
        "ramp": 0.25,
    }


def test_after_must_keep_the_joint_limits_of_before() -> None:
    arm = two_link_arm()
    other = Manipulator(
        arm.pinocchio_model.copy(),
        "narrow",
        joint_limits=arm.joint_limits * 0.5,
        velocity_limits=arm.velocity_limits,
    )
    with pytest.raises(InvalidParameterError, match=r"joint_limits differ .*\(joint 1\)"):
        VaryingPlant(Plant(arm), Plant(other), 0.1)


# --------------------------------------------------------------------------------------------
# when: the first sample instant at or after the start
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("start", "k_first"),
    [(0.3, 300), (0.1 + 0.2, 300), (0.3004, 301), (0.3009999, 301), (0.301, 301), (0.0, 0)],
)
def test_the_first_changed_sample_is_the_first_at_or_after_the_start(
    start: float, k_first: int
) -> None:
    plant = make_plant(puma(), change=PlantChange(start, payload_mass=2.0))
    assert isinstance(plant, VaryingPlant)
    t_grid = np.arange(601) * TS
    assert plant.first_sample(t_grid) == k_first
    assert plant.weight(t_grid[k_first]) == 1.0
    assert k_first == 0 or plant.weight(t_grid[k_first - 1]) == 0.0


@pytest.mark.parametrize("case", ["pick-up", "drop"])
@pytest.mark.parametrize("start", [0.3, 0.3004])
def test_a_step_at_time_t_is_seen_at_the_first_sample_at_or_after_t(
    case: str, start: float
) -> None:
    """Both loops: the run equals the run of the plant before the change up to and including
    the state at the first sample t_k >= t (integrated over [t_{k-1}, t_k) with the old
    parameters), and the interval that starts at t_k obeys the new plant's dynamics."""
    k_first = int(np.ceil(start / TS - 1e-9))
    if case == "pick-up":
        plant = make_plant(puma(), change=PlantChange(start, payload_mass=2.0))
    else:
        plant = make_plant(puma(), payload_mass=2.0, change=PlantChange(start, payload_mass=0.0))
    assert isinstance(plant, VaryingPlant)
    for ctrl in (make_controller("idc", puma()), InPython(make_controller("idc", puma()))):
        res = simulate(plant, ctrl, move(), duration=0.6)
        fixed = simulate(plant.before, ctrl, move(), duration=0.6)
        np.testing.assert_array_equal(res.q[: k_first + 1], fixed.q[: k_first + 1])
        np.testing.assert_array_equal(res.dq[: k_first + 1], fixed.dq[: k_first + 1])
        assert not np.array_equal(res.dq[k_first + 1], fixed.dq[k_first + 1])
        # torque balance of the intervals either side of t_k, with Pinocchio's RNEA
        r0 = np.abs(balance_residual(plant.before, res)).max(axis=1)
        r1 = np.abs(balance_residual(plant.after, res)).max(axis=1)
        for k in (k_first - 2, k_first - 1):
            assert r0[k] < 1e-3 < 0.1 < r1[k], (k, r0[k], r1[k])
        for k in (k_first, k_first + 1):
            assert r1[k] < 1e-3 < 0.1 < r0[k], (k, r0[k], r1[k])


def test_a_change_after_the_end_of_the_run_does_not_happen_in_it() -> None:
    """One plant serves runs of any length: a run that ends before the change is the fixed
    plant's, bit for bit, in both loops."""
    plant = make_plant(puma(), change=PlantChange(0.6, payload_mass=2.0))
    assert isinstance(plant, VaryingPlant)
    for ctrl in (make_controller("idc", puma()), InPython(make_controller("idc", puma()))):
        for duration in (0.3, 0.6):
            res = simulate(plant, ctrl, move(), duration=duration)
            fixed = simulate(plant.before, ctrl, move(), duration=duration)
            np.testing.assert_array_equal(res.q, fixed.q)
            np.testing.assert_array_equal(res.tau, fixed.tau)


def test_a_step_at_the_start_of_the_run_is_the_plant_after_from_the_first_sample() -> None:
    """A step at t = 0 acts from the first interval on: both loops equal the run of ``after``
    bit for bit."""
    plant = make_plant(puma(), change=PlantChange(0.0, payload_mass=2.0, friction_scale=0.5))
    assert isinstance(plant, VaryingPlant)
    for ctrl in (make_controller("idc", puma()), InPython(make_controller("idc", puma()))):
        res = simulate(plant, ctrl, move(), duration=0.05)
        after = simulate(plant.after, ctrl, move(), duration=0.05)
        np.testing.assert_array_equal(res.q, after.q)
        np.testing.assert_array_equal(res.tau, after.tau)


def test_the_integrator_of_a_varying_plant_follows_any_instant_asked() -> None:
    """``set_time`` sets the parameters of the instant given, in any order: back before the
    change a step is the fixed plant's before, after it the fixed plant's after."""
    plant = make_plant(
        puma(), friction_scale=0.3, change=PlantChange(0.2, ramp=0.1, payload_mass=2.0,
                                                       friction_scale=1.0)
    )  # fmt: skip
    assert isinstance(plant, VaryingPlant)
    q0, dq0, u = puma().poses["ready"], np.array([0.3, -0.2, 0.5]), np.array([5.0, -20.0, 3.0])

    def step(integrator: RK4Plant) -> np.ndarray:
        q, dq = q0.copy(), dq0.copy()
        integrator.step(q, dq, u, 1e-3)
        return np.concatenate([q, dq])

    varying = RK4VaryingPlant(plant)
    before = step(RK4Plant(plant.before.model, plant.before.friction))
    after = step(RK4Plant(plant.after.model, plant.after.friction))
    for t, want in ((0.5, after), (0.0, before), (0.25, None), (0.45, after), (0.1, before)):
        varying.set_time(t)
        got = step(varying)
        if want is None:  # mid-ramp: neither end
            assert not np.array_equal(got, before) and not np.array_equal(got, after)
        else:
            np.testing.assert_array_equal(got, want, err_msg=f"t = {t}")


@pytest.mark.parametrize("what", ["joint_limits", "velocity_limits"])
def test_limits_that_differ_name_the_first_joint_that_differs(what: str) -> None:
    arm = puma()
    limits = {
        "joint_limits": arm.joint_limits.copy(),
        "velocity_limits": arm.velocity_limits.copy(),
    }
    limits[what][1] *= 0.5  # joint 2 only
    other = Manipulator(arm.pinocchio_model.copy(), "narrow", **limits)
    with pytest.raises(InvalidParameterError, match=rf"after's {what} differ .*\(joint 2\)"):
        VaryingPlant(Plant(arm), Plant(other), 0.1)


def test_times_of_a_change_are_stored_as_floats() -> None:
    plant = Plant(puma())
    varying = VaryingPlant(plant, plant, np.array(0.5), ramp=1)
    change = PlantChange(np.int64(2), ramp=np.array(1), payload_mass=1.0)  # type: ignore[arg-type]
    for value, want in ((varying.start, 0.5), (varying.ramp, 1.0), (change.start, 2.0),
                        (change.ramp, 1.0)):  # fmt: skip
        assert type(value) is float and value == want


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"inertia_scale": "x"}, InvalidTypeError, "inertia_scale must be a number or an array"),
        ({"friction_scale": -1.0}, InvalidParameterError, "friction_scale must be finite and >= 0"),
        ({"name": 3}, InvalidTypeError, "name must be a string or None, got int"),
        (
            {"change": PlantChange(0.1, payload_mass=1.0), "name": 3},
            InvalidTypeError,
            "name must be a string or None, got int",
        ),
    ],
)
def test_make_plant_names_the_argument_in_its_errors(
    kwargs: dict[str, Any], error: type[Exception], message: str
) -> None:
    with pytest.raises(error, match="^" + re.escape(message)):
        make_plant(puma(), **kwargs)


def test_a_change_names_its_own_scales_in_its_errors() -> None:
    with pytest.raises(InvalidTypeError, match=r"^change\.inertia_scale must be a number"):
        PlantChange(0.1, inertia_scale="x")  # type: ignore[arg-type]


def test_published_friction_is_refused_for_an_arm_that_is_not_the_puma() -> None:
    other = puma().perturbed(name="three-joint arm")
    with pytest.raises(
        InvalidParameterError, match="'three-joint arm' \\(3 joints\\) is not a PUMA"
    ):
        make_plant(other, friction_scale=1.0)


def test_make_plant_applies_the_payload_where_it_is_put_and_the_name() -> None:
    payload = {"payload_mass": 2.0, "payload_com": [0.0, 0.0, 0.3]}
    plant = make_plant(puma(), name="bench", **payload)  # type: ignore[arg-type]
    assert plant.model.name == "bench"
    want = puma().perturbed(**payload)  # type: ignore[arg-type]
    q = puma().poses["ready"]
    np.testing.assert_array_equal(plant.model.mass_matrix(q), want.mass_matrix(q))
    at_flange = make_plant(puma(), payload_mass=2.0)
    assert not np.allclose(at_flange.model.mass_matrix(q), want.mass_matrix(q))


def test_make_plant_builds_the_mujoco_plant_of_the_same_perturbed_arm() -> None:
    """engine="mujoco": the same perturbed arm and published friction in MuJoCo, the PUMA's
    asymmetric Coulomb friction by its mean magnitude (MuJoCo's is symmetric)."""
    pytest.importorskip("mujoco")
    from armcontrol.simulation.mujoco_plant import MujocoPlant

    plant = make_plant(puma(), mass_scale=1.3, friction_scale=0.5, engine="mujoco")
    assert isinstance(plant, MujocoPlant)
    builtin = make_plant(puma(), mass_scale=1.3, friction_scale=0.5)
    assert isinstance(builtin, Plant) and builtin.friction is not None
    assert plant.friction is not None
    for part in ("viscous", "coulomb_positive", "coulomb_negative"):
        np.testing.assert_array_equal(
            getattr(plant.friction, part), getattr(builtin.friction, part)
        )
    mj = plant.mujoco_model
    np.testing.assert_allclose(mj.body_mass[1:], builtin.model.link_masses(), rtol=1e-12)
    np.testing.assert_allclose(mj.dof_damping, builtin.friction.viscous, rtol=1e-12)
    mean = 0.5 * (builtin.friction.coulomb_positive - builtin.friction.coulomb_negative)
    np.testing.assert_allclose(mj.dof_frictionloss, mean, rtol=1e-12)
    assert make_plant(puma(), engine="mujoco").friction is None
    # an arm whose published links no rigid body can have is repaired exactly, as in to_mjcf
    assert isinstance(make_plant(two_link_arm(), engine="mujoco"), MujocoPlant)


def test_plant_acceleration_is_pinocchios_aba_with_the_friction_subtracted() -> None:
    """q̈ = ABA(q, q̇, τ − F(q̇)) with F written out: B q̇ + c⁺ for q̇ > 0, + c⁻ for q̇ < 0."""
    model = puma()
    f = JointFriction(
        np.array([1.5, 2.0, 0.5]), np.array([3.0, 2.0, 1.0]), np.array([-1.0, -4.0, -2.0])
    )
    pm = model.pinocchio_model
    data = pm.createData()
    rng = np.random.default_rng(8)
    for _ in range(5):
        q, dq, tau = rng.uniform(-2, 2, 3), rng.uniform(-2, 2, 3), rng.uniform(-20, 20, 3)
        coulomb = np.where(dq > 0, f.coulomb_positive, f.coulomb_negative)
        want = pin.aba(pm, data, q, dq, tau - f.viscous * dq - coulomb)
        np.testing.assert_allclose(Plant(model, f).acceleration(q, dq, tau), want, rtol=1e-12)
        free = pin.aba(pm, data, q, dq, tau)
        np.testing.assert_allclose(Plant(model).acceleration(q, dq, tau), free, rtol=1e-12)


@pytest.mark.parametrize(
    ("start", "t", "began"),
    [
        # a change is seen from start - 1e-9·max(1, start) on: rounding in t is not a miss
        (1.0, 1.0 - 0.5e-9, True),
        (1.0, 1.0 - 1.5e-9, False),
        (4.0, 4.0 - 3e-9, True),
        (4.0, 4.0 - 5e-9, False),
        (4.0, 4.0 - 1e-9 * 4.0, True),  # the edge itself is in
    ],
)
def test_the_start_tolerance_is_relative_to_the_start(start: float, t: float, began: bool) -> None:
    step = VaryingPlant(Plant(puma()), Plant(puma().perturbed(payload_mass=1.0)), start)
    assert step.weight(t) == (1.0 if began else 0.0)
    assert step.first_sample(np.array([0.0, t])) == (1 if began else 2)
    ramp = VaryingPlant(step.before, step.after, start, ramp=1.0)
    assert ramp.weight(t) == (max(0.0, (t - start) / 1.0) if began else 0.0)


def test_the_plant_of_an_instant_is_before_after_or_their_blend() -> None:
    """At and before the start the plant is ``before`` itself, from the end of the ramp on
    ``after`` itself; in between a new plant that keeps ``before``'s limits, poses and tool,
    whose energy (linear in the parameters) is the blend of the two plants' energies, and
    whose friction blends a missing friction as zero."""
    base = puma()
    heavy = base.perturbed(mass_scale=1.3, payload_mass=2.0)
    f = JointFriction(np.full(3, 2.0), np.full(3, 1.0), np.full(3, -3.0))
    plant = VaryingPlant(Plant(base), Plant(heavy, f), 1.0, ramp=2.0)
    assert plant.at(0.5) is plant.before and plant.at(1.0) is plant.before
    assert plant.at(3.0) is plant.after and plant.at(9.0) is plant.after
    mid = plant.at(1.5)  # w = 0.25
    assert mid.model.name == f"{base.name} → {heavy.name} (0.25)"
    np.testing.assert_array_equal(mid.model.joint_limits, base.joint_limits)
    np.testing.assert_array_equal(mid.model.velocity_limits, base.velocity_limits)
    assert mid.model.poses.keys() == base.poses.keys()
    np.testing.assert_array_equal(mid.model.tool_placement, base.tool_placement)
    assert mid.friction is not None
    np.testing.assert_allclose(mid.friction.viscous, 0.5)
    np.testing.assert_allclose(mid.friction.coulomb_positive, 0.25)
    np.testing.assert_allclose(mid.friction.coulomb_negative, -0.75)
    q, dq = base.poses["ready"] + 0.3, np.array([0.5, -1.0, 2.0])
    e0, e1 = Plant(base).energy(q, dq), Plant(heavy).energy(q, dq)
    assert plant.energy(q, dq, 1.5) == pytest.approx(0.75 * e0 + 0.25 * e1, rel=1e-12)
    assert plant.energy(q, dq, 0.0) == e0
    fixed = VaryingPlant(Plant(base), Plant(heavy), 1.0, ramp=2.0)
    assert fixed.at(2.0).friction is None


def test_a_massless_body_blends_to_its_rotational_inertia_alone() -> None:
    """Pinocchio's lumped parameters (m, m c, I_O) back to an inertia: for m = 0 the centre
    of mass is undefined, and the body is its rotational inertia about the origin."""
    from armcontrol.simulation.plant import _inertia_from_lumped

    rotor = np.array([0.0, 0.0, 0.0, 0.0, 1.0, 0.1, 2.0, 0.2, 0.3, 3.0])
    inertia = _inertia_from_lumped(rotor)
    assert inertia.mass == 0.0 and np.all(inertia.lever == 0.0)
    np.testing.assert_array_equal(
        inertia.inertia, [[1.0, 0.1, 0.2], [0.1, 2.0, 0.3], [0.2, 0.3, 3.0]]
    )
    body = pin.Inertia(2.0, np.array([0.1, -0.2, 0.3]), np.diag([0.5, 0.6, 0.7]))
    back = _inertia_from_lumped(body.toDynamicParameters())
    np.testing.assert_allclose(back.toDynamicParameters(), body.toDynamicParameters(), rtol=1e-14)


def test_make_plant_passes_every_number_to_both_sides_of_a_change() -> None:
    """The plant before is ``nominal.perturbed`` of the numbers given; after, the same with the
    change's numbers in their place (the others kept, the payload's position included), named
    '<name> (after the change)'."""
    com = np.array([0.0, 0.05, 0.1])
    plant = make_plant(
        puma(),
        mass_scale=1.2,
        inertia_scale=0.9,
        payload_mass=0.5,
        payload_com=com,
        name="uncertain",
        change=PlantChange(1.0, inertia_scale=2.0, payload_mass=1.5),
    )
    assert isinstance(plant, VaryingPlant)
    before = puma().perturbed(mass_scale=1.2, inertia_scale=0.9, payload_mass=0.5, payload_com=com)
    after = puma().perturbed(mass_scale=1.2, inertia_scale=2.0, payload_mass=1.5, payload_com=com)
    q = puma().poses["ready"] + 0.2
    np.testing.assert_allclose(plant.before.model.mass_matrix(q), before.mass_matrix(q), rtol=1e-14)
    np.testing.assert_allclose(plant.after.model.mass_matrix(q), after.mass_matrix(q), rtol=1e-14)
    np.testing.assert_allclose(
        plant.after.model.gravity_torque(q), after.gravity_torque(q), rtol=1e-14
    )
    assert plant.before.model.name == "uncertain"
    assert plant.after.model.name == "uncertain (after the change)"
    unnamed = make_plant(puma(), change=PlantChange(1.0, payload_mass=1.0))
    assert unnamed.after.model.name == f"{puma().name} (after the change)"
    with pytest.raises(InvalidTypeError) as info:
        make_plant(None)  # type: ignore[arg-type]
    assert str(info.value) == "nominal must be a Manipulator, got NoneType"
    with pytest.raises(InvalidParameterError) as info:
        make_plant(puma(), engine="bullet")
    assert str(info.value).startswith("engine must be one of ")


def test_a_change_takes_its_scales_as_any_real_numbers() -> None:
    """Scales given as exact fractions or as integers beyond 64 bits are numbers: taken as
    their float values, like the same scales given as floats."""
    from fractions import Fraction

    exact = PlantChange(0.1, mass_scale=Fraction(3, 2), inertia_scale=[Fraction(1, 2)] * 3)
    floats = PlantChange(0.1, mass_scale=1.5, inertia_scale=[0.5] * 3)
    assert (
        make_plant(puma(), change=exact).describe() == make_plant(puma(), change=floats).describe()
    )
    PlantChange(0.1, mass_scale=10**20)  # finite and > 0, though beyond int64
