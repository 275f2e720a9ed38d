"""Controllers: conformance of every registered controller on every shipped robot, parameter
validation, sliding mode control (C2) and the fuzzy-estimator controller FIDLC (C3).

AIDLC (C4) has its own file, tests/test_aidlc.py.
"""

from __future__ import annotations

import copy
import functools
import inspect
import json
import re
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from armcontrol.controllers import (
    CONTROLLERS,
    FuzzyInverseDynamicControl,
    FuzzyNonlinearEstimator,
    InverseDynamicControl,
    SlidingModeControl,
    make_controller,
)
from armcontrol.controllers.base import StaticController
from armcontrol.disturbances import BandLimitedNoise, ConstantDisturbance
from armcontrol.errors import InvalidParameterError, InvalidTypeError
from armcontrol.models import ROBOTS, Manipulator
from armcontrol.references import Quintic
from armcontrol.simulation import Plant, SimulationResult, simulate

TS = 1e-3  # control period T_s used throughout (the library's default)

#: The registry itself, so that a newly registered robot is tested too.
ROBOT_FACTORIES: Mapping[str, Callable[[], Manipulator]] = ROBOTS


@functools.cache
def robot(name: str) -> Manipulator:
    """Each shipped robot, built once (a Manipulator is never modified)."""
    return ROBOT_FACTORIES[name]()


def home(model: Manipulator) -> np.ndarray:
    """A configuration away from singular or symmetric poses."""
    if model.n_joints == 2:
        return np.array([0.3, -0.4])
    return model.poses["ready"].copy()


def inertia_weights(model: Manipulator) -> np.ndarray:
    """diag M̂(home) / M̂_11(home): per-joint scale of the inertia a torque gain acts on."""
    w = np.diag(model.mass_matrix(home(model)))
    return w / w[0]


def conformance_kwargs(name: str, robot_name: str, model: Manipulator) -> dict[str, Any]:
    """Defaults, except a small rule base for FIDLC and wrist-scaled gains on the 6-joint PUMA.

    * FIDLC: the default grid is m^(2n) rules (5^4 = 625, 5^6 = 15625, 5^12 ≈ 2.4e8). Use m = 3
      for n <= 3 (81 and 729 rules) and m = 2 for n = 6 (2^12 = 4096 rules), so building and
      running stay well under a second.
    * SMC and AIDLC act with torque-unit gains (a, k, γ in N·m per rad/s). On the 6-joint PUMA
      the wrist inertias are tiny (M̂_66 = 4e-5 kg·m²), so the defaults give
      T_s · λ_max(M̂⁻¹) · a ≈ 500 ≫ 2: the sampled loop is unstable and the run diverges in
      3 ms; reset() now refuses them (test_default_gains_too_stiff_for_the_six_joint_puma_are_rejected). Here the gains are
      scaled joint by joint with diag(M̂)/M̂_11, which leaves joint 1 at the default.
    """
    if name == "fidlc":
        return {"sets_per_input": 2 if model.n_joints == 6 else 3}
    if robot_name == "puma560" and name in ("smc", "aidlc"):
        w = inertia_weights(model)
        if name == "smc":
            return {"a": 20.0 * w, "k": 10.0 * w}
        return {"a": 20.0 * w, "adaptation_rate": 50.0 * w}
    return {}


def run_pair_equal(a: SimulationResult, b: SimulationResult) -> None:
    for field in ("t", "q", "dq", "tau", "disturbance", "q_ref", "dq_ref", "ddq_ref"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
    assert a.signals.keys() == b.signals.keys()
    for key in a.signals:
        np.testing.assert_array_equal(a.signals[key], b.signals[key], err_msg=key)


def state_copy(ctrl: Any) -> dict[str, np.ndarray]:
    return {k: np.array(v, copy=True) for k, v in ctrl.state.items()}


# -------------------------------------------------------------------------------------------
# Conformance: every registered controller x every shipped robot
# -------------------------------------------------------------------------------------------


@pytest.mark.parametrize("robot_name", sorted(ROBOT_FACTORIES))
@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_conformance(name: str, robot_name: str) -> None:
    model = robot(robot_name)
    n = model.n_joints
    kwargs = conformance_kwargs(name, robot_name, model)
    ctrl = make_controller(name, model, **kwargs)
    assert isinstance(ctrl, CONTROLLERS[name])
    assert ctrl.name == name
    assert ctrl.n_joints == n

    # Unknown keyword arguments: TypeError, like any Python callable.
    with pytest.raises(TypeError):
        make_controller(name, model, not_a_parameter=1.0, **kwargs)
    with pytest.raises(TypeError):
        CONTROLLERS[name](model, not_a_parameter=1.0, **kwargs)

    # Called on its own, with lists, after reset.
    q_home = home(model)
    ref = Quintic(q_home, q_home + 0.2, duration=0.5)
    q_d, dq_d, ddq_d = ref.evaluate(0.1)
    rng = np.random.default_rng(1)
    q = q_d + rng.uniform(-0.02, 0.02, n)
    dq = dq_d + rng.uniform(-0.1, 0.1, n)
    ctrl.reset(sample_time=TS / 2)
    tau = ctrl(0.1, q.tolist(), dq.tolist(), q_d.tolist(), dq_d.tolist(), ddq_d.tolist())
    assert isinstance(tau, np.ndarray)
    assert tau.shape == (n,)
    assert tau.dtype == np.float64
    assert np.all(np.isfinite(tau))

    # `state` is a copy and JSON-serialisable after .tolist(); so is parameters().
    state = ctrl.state
    json.dumps({k: np.asarray(v).tolist() for k, v in state.items()})
    for v in state.values():
        np.asarray(v)[...] = 1e9
    for k, v in ctrl.state.items():
        assert not np.any(np.asarray(v) == 1e9), f"state[{k!r}] is not a copy"
    params = ctrl.parameters()
    assert json.loads(json.dumps(params)) == params

    # simulate(): finite 0.2 s run on the nominal plant; the seed fixes the noise bit for bit.
    before = state_copy(ctrl)
    scale = np.diag(model.mass_matrix(q_home))  # noise of ~0.05 rad/s² on every joint
    noise = BandLimitedNoise(std=0.05 * scale, correlation_time=0.01)
    q0 = q_home + 0.01
    runs = [
        simulate(Plant(model), ctrl, ref, duration=0.2, disturbance=noise, seed=s, q0=q0)
        for s in (7, 7, 8)
    ]
    r1, r2, r3 = runs
    assert r1.completed
    assert r1.tau.shape == (200, n)
    for arr in (r1.q, r1.dq, r1.tau):
        assert np.all(np.isfinite(arr))
    assert np.max(np.abs(r1.error)) < 0.1  # every controller holds a 0.2 rad move near q_d
    run_pair_equal(r1, r2)
    assert not np.array_equal(r1.q, r3.q), "the seed must change the noise"
    json.dumps({k: np.asarray(v).tolist() for k, v in r1.controller_state.items()})
    json.dumps(r1.info)

    # The caller's object is left untouched: state, sample time, logging flag.
    assert ctrl.sample_time == TS / 2
    assert ctrl.logging is False
    after = state_copy(ctrl)
    assert after.keys() == before.keys()
    for k in before:
        np.testing.assert_array_equal(after[k], before[k])

    # The simulator's first torque is the law evaluated at the initial state.
    fresh = copy.deepcopy(ctrl)
    fresh.reset(sample_time=TS)
    q_d0, dq_d0, ddq_d0 = ref.evaluate(0.0)
    tau0 = fresh(0.0, q0, dq_d0, q_d0, dq_d0, ddq_d0)  # simulate starts at dq0 = q̇_d(0)
    np.testing.assert_array_equal(tau0, r1.tau[0])


@pytest.mark.parametrize("name", ["smc", "aidlc"])
def test_gains_too_stiff_for_the_six_joint_puma_are_rejected(name: str) -> None:
    """A = 20 N·m·s/rad on every joint, the old fixed default, on the PUMA's wrist
    (M̂_66 = 4e-5 kg·m²) gives T_s·λ_max(M̂⁻¹A) ≈ 500 ≫ 2: the sampled loop would diverge, so
    reset() refuses it before the run starts. The defaults, scaled by each joint's inertia,
    pass the same check and track the move."""
    model = robot("puma560")
    q_home = home(model)
    ref = Quintic(q_home, q_home + 0.2, duration=0.5)
    with pytest.raises(InvalidParameterError, match="too large for sample_time"):
        simulate(Plant(model), make_controller(name, model, a=20.0), ref, duration=0.2)
    res = simulate(Plant(model), make_controller(name, model), ref, duration=1.0)
    assert np.max(np.abs(res.q_ref[-1] - res.q[-1])) < 0.01 * 0.2


@pytest.mark.parametrize(
    "name, kwargs",
    [
        ("idc", {"kp": [50.0, 80.0], "kv": [14.0, 18.0], "ki": [1.0, 0.0]}),
        ("smc", {"lam": [5.0, 8.0], "a": 3.0, "k": [0.0, 2.0], "switching": "sgn"}),
        ("aidlc", {"lam": 4.0, "n_sets": 5, "theta_bound": 9.0, "sigma": 0.1, "dead_zone": 0.01}),
        ("fidlc", {"sets_per_input": 3, "overlap": 0.4, "seed": 3}),
        ("aidlc", {"base": "fuzzy", "estimator_options": {"sets_per_input": 2}, "theta_star": 1.0}),
    ],
)
def test_parameters_rebuild_the_same_controller(name: str, kwargs: dict[str, Any]) -> None:
    """parameters() is 'the constructor parameters' for a run's settings file: rebuilding from
    them gives the same law (same torque, bit for bit, over a few adapted samples)."""
    model = robot("two-link")
    a = make_controller(name, model, **kwargs)
    b = make_controller(name, model, **json.loads(json.dumps(a.parameters())))
    assert b.parameters() == a.parameters()
    rng = np.random.default_rng(5)
    for c in (a, b):
        c.reset(sample_time=TS)
    for k in range(5):
        args = (k * TS, *rng.normal(size=(5, 2)))
        np.testing.assert_array_equal(a(*args), b(*args))


# -------------------------------------------------------------------------------------------
# Validation: (controller, parameter, bad value) -> InvalidParameterError naming the parameter
# -------------------------------------------------------------------------------------------

NAN = float("nan")

BAD_PARAMETERS: list[Any] = [
    # IDC
    ("idc", "kp", -1.0),
    ("idc", "kp", 0.0),
    ("idc", "kp", NAN),
    ("idc", "kp", [1.0, 2.0, 3.0]),
    ("idc", "kp", [[1.0, 2.0]]),
    ("idc", "kv", 0.0),
    ("idc", "kv", [20.0, -1.0]),
    ("idc", "kv", float("inf")),
    ("idc", "ki", -0.5),
    ("idc", "ki", NAN),
    ("idc", "ki", [1.0]),
    # SMC
    ("smc", "lam", 0.0),
    ("smc", "lam", [10.0, NAN]),
    ("smc", "lam", np.ones(3)),
    ("smc", "a", -20.0),
    ("smc", "a", 0.0),
    ("smc", "k", -1.0),
    ("smc", "k", NAN),
    ("smc", "k", np.ones((2, 2))),
    ("smc", "boundary_layer", 0.0),
    ("smc", "boundary_layer", -0.1),
    ("smc", "boundary_layer", [0.1, NAN]),
    ("smc", "switching", "tanh"),
    # FIDLC
    ("fidlc", "kp", 0.0),
    ("fidlc", "kv", [NAN, 1.0]),
    ("fidlc", "sets_per_input", 1),
    ("fidlc", "q_range", [[-1.0, 1.0]]),
    ("fidlc", "q_range", [[1.0, -1.0], [-1.0, 1.0]]),
    ("fidlc", "q_range", [[-1.0, NAN], [-1.0, 1.0]]),
    ("fidlc", "dq_range", [[0.0, 0.0], [-1.0, 1.0]]),
    ("fidlc", "dq_range", np.zeros(4)),
    ("fidlc", "overlap", 0.0),
    ("fidlc", "overlap", 1.0),
    ("fidlc", "overlap", NAN),
    # AIDLC
    ("aidlc", "lam", -1.0),
    ("aidlc", "a", [20.0]),
    ("aidlc", "a", NAN),
    ("aidlc", "adaptation_rate", 0.0),
    ("aidlc", "adaptation_rate", [50.0, -50.0]),
    ("aidlc", "n_sets", 1),
    ("aidlc", "s_range", 0.0),
    ("aidlc", "s_range", [1.0, 1.0, 1.0]),
    ("aidlc", "overlap", 1.5),
    ("aidlc", "overlap", NAN),
    ("aidlc", "base", "slotine"),
    ("aidlc", "theta0", NAN),
    ("aidlc", "theta0", np.zeros((2, 3))),
    ("aidlc", "theta_bound", 0.0),
    ("aidlc", "theta_bound", [1.0, NAN]),
    ("aidlc", "sigma", -0.1),
    ("aidlc", "sigma", NAN),
    ("aidlc", "dead_zone", -0.01),
    ("aidlc", "dead_zone", float("inf")),
    ("aidlc", "theta_star", [1.0, 2.0, 3.0]),
    ("aidlc", "theta_star", NAN),
    ("aidlc", "base_estimator", "fuzzy"),  # with the default base="model"
]


#: (controller, parameter, value) whose value has the wrong type.
BAD_TYPES = [
    ("idc", "kp", "stiff"),
    ("idc", "kv", True),
    ("smc", "switching", None),
    ("fidlc", "sets_per_input", 2.5),
    ("fidlc", "sets_per_input", True),
    ("fidlc", "estimator", 3),
    ("aidlc", "n_sets", 7.0),
    ("aidlc", "adaptation_rate", [50.0, "50"]),
]


@pytest.mark.parametrize("name, param, value", BAD_PARAMETERS)
def test_bad_parameter_is_rejected_by_name(name: str, param: str, value: Any) -> None:
    model = robot("two-link")
    # the message starts with the parameter's own name
    with pytest.raises(InvalidParameterError, match=rf"^{re.escape(param)}\b") as info:
        make_controller(name, model, **{param: value})
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize("name, param, value", BAD_TYPES)
def test_wrong_parameter_type_is_a_type_error_by_name(name: str, param: str, value: Any) -> None:
    model = robot("two-link")
    with pytest.raises(InvalidTypeError, match=rf"^{re.escape(param)}\b") as info:
        make_controller(name, model, **{param: value})
    assert isinstance(info.value, TypeError)


@pytest.mark.parametrize(
    "kwargs, param",
    [
        ({"refine": True, "sets_per_input": 2, "n_samples": 0}, "n_samples"),
        ({"refine": True, "sets_per_input": 2, "seed": -1}, "seed"),
        ({"sets_per_input": 2, "seed": -1}, "seed"),
        ({"sets_per_input": 2, "n_samples": 0}, "n_samples"),
        ({"refine": True, "sets_per_input": 2, "damping": 0.0}, "damping"),
    ],
)
def test_bad_refinement_parameter_is_rejected_by_name(kwargs: dict[str, Any], param: str) -> None:
    with pytest.raises(InvalidParameterError, match=rf"^{re.escape(param)}\b"):
        FuzzyInverseDynamicControl(robot("two-link"), **kwargs)


def test_aidlc_theta0_outside_the_projection_bound_is_rejected() -> None:
    with pytest.raises(InvalidParameterError, match="theta0"):
        make_controller("aidlc", robot("two-link"), theta0=2.0, theta_bound=1.0)


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_call_and_reset_validate_their_arguments(name: str) -> None:
    model = robot("two-link")
    ctrl = make_controller(name, model, **conformance_kwargs(name, "two-link", model))
    z = np.zeros(2)
    with pytest.raises(InvalidParameterError, match="sample_time"):
        ctrl(0.0, z, z, z, z, z)  # not reset yet
    for bad in (0.0, -1e-3, NAN):
        with pytest.raises(InvalidParameterError, match="sample_time"):
            ctrl.reset(sample_time=bad)
    ctrl.reset(sample_time=TS)
    for i, arg in enumerate(("q", "dq", "q_d", "dq_d", "ddq_d")):
        for bad in (np.zeros(3), [0.0, NAN]):
            args = [z] * 5
            args[i] = bad
            with pytest.raises(InvalidParameterError, match=arg):
                ctrl(0.0, *args)
    with pytest.raises(InvalidTypeError, match="Manipulator"):
        make_controller(name, "two-link")  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="controller"):
        make_controller("pid", model)


# -------------------------------------------------------------------------------------------
# SMC (C2): boundary layer reached and kept; sgn chatters
# -------------------------------------------------------------------------------------------

#: Two-link arm, plant 10 % heavier than the model, constant load d, start 0.1 rad off.
SMC_D = np.array([1.0, -0.5])
SMC_Q0 = np.array([0.1, -0.1])
#: Φ = 0.2 rad/s: inside the layer the law is linear, M Ṡ ≈ −(A + K/Φ) S, and the sampled loop
#: is stable only if T_s · λ_max(M⁻¹) · (a + k/Φ) < 2 (checked in the test: ≈ 1.47). The
#: default Φ = 0.05 gives ≈ 3.7–4.8 on this arm and a period-2 limit cycle (|S_2| jumps between
#: 0.15 and −0.06 every sample, torque total variation ≈ 7e4 N·m in 3 s against ≈ 60).
SMC_PHI = 0.2


@functools.cache
def smc_runs() -> dict[str, tuple[SlidingModeControl, SimulationResult, Manipulator]]:
    nominal = robot("two-link")
    true = nominal.perturbed(mass_scale=1.1)
    ref = Quintic(np.zeros(2), np.array([1.0, -0.5]), duration=1.5)
    out = {}
    for switching in ("sat", "sgn"):
        # K must bound |Δf| (about 2.5, 1.2 N·m here) for the reaching claim
        ctrl = SlidingModeControl(
            nominal, a=20.0, k=10.0, switching=switching, boundary_layer=SMC_PHI
        )
        res = simulate(
            Plant(true), ctrl, ref, duration=3.0, disturbance=ConstantDisturbance(SMC_D), q0=SMC_Q0
        )
        out[switching] = (ctrl, res, true)
    return out


def model_error(
    nominal: Manipulator, true: Manipulator, res: SimulationResult, lam: np.ndarray, d: np.ndarray
) -> np.ndarray:
    """Δf = (M − M̂) q̈_r + (C − Ĉ) q̇_r + (G − Ĝ) − τ_dist at the sample instants (method.md C2)."""
    n_s = res.tau.shape[0]
    e, de = res.error[:n_s], res.error_rate[:n_s]
    dq_r = res.dq_ref[:n_s] + lam * e
    ddq_r = res.ddq_ref[:n_s] + lam * de
    out = np.empty((n_s, res.n_joints))
    for k in range(n_s):
        q, dq = res.q[k], res.dq[k]
        out[k] = (
            (true.mass_matrix(q) - nominal.mass_matrix(q)) @ ddq_r[k]
            + (true.coriolis_matrix(q, dq) - nominal.coriolis_matrix(q, dq)) @ dq_r[k]
            + true.gravity_torque(q)
            - nominal.gravity_torque(q)
            - d
        )
    return out


def test_smc_sat_reaches_and_keeps_the_boundary_layer() -> None:
    ctrl, res, true = smc_runs()["sat"]
    nominal = ctrl.model
    phi = ctrl.boundary_layer
    # Preconditions of the claim: uncertainty within K, and a stable sampled boundary layer.
    df = model_error(nominal, true, res, ctrl.lam, SMC_D)
    assert np.all(np.max(np.abs(df), axis=0) < 0.6 * ctrl.k)  # measured max |Δf| ≈ (2.5, 1.2) N·m
    worst = max(
        np.max(np.linalg.eigvals(np.linalg.inv(true.mass_matrix(q))).real) for q in res.q[::50]
    )
    assert TS * worst * np.max(ctrl.a + ctrl.k / phi) < 2.0

    S = res.signals["sliding_surface"]
    assert np.all(np.abs(S[0]) > phi)  # starts outside the layer: |S(0)| = λ·0.1 = 1 rad/s
    outside = np.nonzero(np.any(np.abs(S) > phi, axis=1))[0]
    k_reach = int(outside[-1]) + 1
    t_reach = res.t[k_reach]
    assert t_reach < 0.5  # measured 0.052 s
    assert np.all(np.abs(S[k_reach:]) <= phi)  # ... and never leaves it again
    assert np.max(np.abs(S[1000:])) < 0.1 * np.max(phi)  # measured (0.0094, 0.013) after 1 s

    # Inside the layer the error is a first-order filter of S: ė = −Λe + S, so
    # |e_j(t)| <= |e_j(t_r)| exp(−λ_j (t − t_r)) + Φ_j/λ_j for all t >= t_r.
    e = res.error[k_reach:-1]
    t = res.t[k_reach:-1] - t_reach
    bound = np.abs(e[0]) * np.exp(-ctrl.lam * t[:, None]) + phi / ctrl.lam
    assert np.all(np.abs(e) <= 1.001 * bound)


def total_variation(tau: np.ndarray) -> np.ndarray:
    """Σ_k |τ_{k+1} − τ_k| per joint, N·m: the chattering measure of method.md."""
    return np.sum(np.abs(np.diff(tau, axis=0)), axis=0)


def test_smc_sgn_chatters_more_than_sat() -> None:
    runs = smc_runs()
    tv_sat = total_variation(runs["sat"][1].tau)
    tv_sgn = total_variation(runs["sgn"][1].tau)
    # Measured over 3 s: sat ≈ (67, 64) N·m, sgn ≈ (6.1e4, 7.5e4) N·m. With sgn the switching
    # term alone flips by 2k = 20 N·m whenever S_j changes sign, which it does every sample
    # once on the surface; a ratio of 100 is far inside the measured ≈ 1000.
    assert np.all(tv_sgn > 100.0 * tv_sat)
    S_sgn = runs["sgn"][1].signals["sliding_surface"][1000:]
    flips = np.mean(np.diff(np.sign(S_sgn), axis=0) != 0, axis=0)
    assert np.all(flips > 0.3)  # measured: the sign of S_j flips at every sample (sat: never)
    S_sat = runs["sat"][1].signals["sliding_surface"][1000:]
    assert np.all(np.mean(np.diff(np.sign(S_sat), axis=0) != 0, axis=0) < 0.01)


def test_smc_switching_term_and_torque_formula() -> None:
    """τ = M̂ q̈_r + Ĉ q̇_r + Ĝ + A S + K sat(S/Φ) (or K sgn S), from the model's own matrices
    (Pinocchio), for sat inside and outside the boundary layer and for sgn."""
    model = robot("two-link")
    rng = np.random.default_rng(2)
    for switching, phi in (("sat", [0.1, 0.2]), ("sgn", [0.2, 0.2])):
        ctrl = SlidingModeControl(model, k=[4.0, 6.0], switching=switching, boundary_layer=phi)
        ctrl.reset(sample_time=TS)
        for _ in range(4):
            q, dq, q_d, dq_d, ddq_d = rng.normal(scale=0.2, size=(5, 2))
            tau = ctrl(0.0, q, dq, q_d, dq_d, ddq_d)
            e, de = q_d - q, dq_d - dq
            S = de + ctrl.lam * e
            switch = np.array([4.0, 6.0]) * (
                np.sign(S) if switching == "sgn" else np.clip(S / np.array(phi), -1.0, 1.0)
            )
            want = (
                model.mass_matrix(q) @ (ddq_d + ctrl.lam * de)
                + model.coriolis_matrix(q, dq) @ (dq_d + ctrl.lam * e)
                + model.gravity_torque(q)
                + ctrl.a * S
                + switch
            )
            np.testing.assert_allclose(tau, want, rtol=1e-12, atol=1e-12)


# -------------------------------------------------------------------------------------------
# FIDLC (C3)
# -------------------------------------------------------------------------------------------

RANGE = [[-1.0, 1.0], [-1.0, 1.0]]  # q_range (rad) and dq_range (rad/s) of the two-link tests


@functools.cache
def estimator(m: int, refine: bool) -> FuzzyNonlinearEstimator:
    return FuzzyNonlinearEstimator(
        robot("two-link"), m, q_range=RANGE, dq_range=RANGE, refine=refine
    ).fit()


def test_the_estimator_is_fitted_by_fit_and_controllers_fit_what_they_are_given() -> None:
    est = FuzzyNonlinearEstimator(robot("two-link"), 3, q_range=RANGE, dq_range=RANGE)
    assert not est.fitted and est.n_rules == 3**4
    with pytest.raises(InvalidParameterError, match=r"not fitted: call fit\(\) first"):
        est(np.zeros(2), np.zeros(2))
    ctrl = FuzzyInverseDynamicControl(robot("two-link"), estimator=est)
    assert ctrl.estimator is est and est.fitted and est.rule_base_ is est.rule_base
    assert est.fit() is est  # fitting again keeps the rule base
    np.testing.assert_array_equal(est.rule_base.theta, estimator(3, False).rule_base.theta)


@pytest.mark.parametrize("robot_name, m", [("two-link", 2), ("two-link", 5), ("puma560-3dof", 2)])
def test_fidlc_rule_count_is_m_to_the_2n(robot_name: str, m: int) -> None:
    model = robot(robot_name)
    ctrl = FuzzyInverseDynamicControl(model, sets_per_input=m)
    assert ctrl.n_rules == ctrl.estimator.n_rules == m ** (2 * model.n_joints)


def test_fidlc_default_consequents_and_torque_formula() -> None:
    """Default rule base: θ^l = N̂(centre of rule l) (method.md C3); the law is
    τ = M̂(q)[q̈_d + K_v ė + K_p e] + N̂_F(q, q̇) with N̂_F = Σ_l ε_l θ^l (eq 44)."""
    model = robot("two-link")
    est = estimator(3, False)
    centres = est.rule_base.rule_centers()
    theta = est.rule_base.theta.reshape(est.n_rules, -1)
    want = np.array([model.nonlinear_effects(c[:2], c[2:]) for c in centres])
    np.testing.assert_allclose(theta, want, rtol=1e-12, atol=1e-12)

    ctrl = FuzzyInverseDynamicControl(model, kp=[60.0, 90.0], kv=[15.0, 19.0], estimator=est)
    assert ctrl.estimator is est
    ctrl.reset(sample_time=TS)
    rng = np.random.default_rng(3)
    q, dq, q_d, dq_d, ddq_d = rng.uniform(-0.8, 0.8, size=(5, 2))
    tau = ctrl(0.0, q, dq, q_d, dq_d, ddq_d)
    x = np.concatenate([q, dq])
    n_f = est.rule_base.firing_strengths(x) @ theta
    v = ddq_d + ctrl.kv * (dq_d - dq) + ctrl.kp * (q_d - q)
    np.testing.assert_allclose(tau, model.mass_matrix(q) @ v + n_f, rtol=1e-12, atol=1e-12)


def test_fidlc_approximation_error_falls_with_sets_per_input() -> None:
    # Held-out RMS error (N·m), measured: m=2 6.56, m=3 1.70, m=5 0.465 (RMS of N̂ 15.2).
    errs = {m: estimator(m, False).approximation_error() for m in (2, 3, 5)}
    rms = [errs[m]["rms"] for m in (2, 3, 5)]
    worst = [errs[m]["max_abs"] for m in (2, 3, 5)]
    assert rms[0] > 2.0 * rms[1] > 4.0 * rms[2]  # each refinement at least halves it
    assert worst[0] > worst[1] > worst[2]
    assert errs[5]["relative_rms"] < 0.05
    for e in errs.values():
        assert e["rms_of_N"] == errs[2]["rms_of_N"]  # the same held-out states


@pytest.mark.parametrize("m", [2, 3, 5])
def test_fidlc_refinement_lowers_the_rms_error(m: int) -> None:
    # Measured RMS (N·m) without / with refine: m=2 6.56/2.51, m=3 1.70/0.63, m=5 0.465/0.259.
    # (For m >= 7, 2401+ rules on the default 4000 samples, refinement overfits and the
    # held-out error rises: m=7 0.235 -> 0.476, m=9 0.153 -> 0.457; not asserted here.)
    plain = estimator(m, False).approximation_error()["rms"]
    refined = estimator(m, True).approximation_error()["rms"]
    assert refined < 0.75 * plain


def test_fidlc_tracks_like_idc_up_to_its_estimation_error() -> None:
    """On the nominal plant, IDC's error obeys ë + K_v ė + K_p e = 0, FIDLC's obeys
    ë + K_v ė + K_p e = −w with w = M⁻¹(N̂_F − N). With K_p = 100, K_v = 20 (critically
    damped) the impulse response t·e^{−10t} is non-negative with integral 1/K_p, so from zero
    initial error |e_j(t)| <= sup|w_j| / K_p,j: FIDLC is IDC plus an error bounded by what its
    estimator gets wrong, and that bound falls as the rule base gets finer."""
    model = robot("two-link")
    ref = Quintic(np.array([-0.5, 0.5]), np.array([0.5, -0.3]), duration=1.5)
    idc = simulate(Plant(model), InverseDynamicControl(model), ref, duration=2.0)
    e_idc = np.max(np.abs(idc.error), axis=0)
    assert np.all(e_idc < 2e-4)  # sampling error of computed torque, measured ≈ (6.5e-5, 1.3e-4)
    rms = {}
    for m in (3, 5, 7):
        ctrl = FuzzyInverseDynamicControl(model, sets_per_input=m, q_range=RANGE, dq_range=RANGE)
        res = simulate(Plant(model), ctrl, ref, duration=2.0)
        nf = res.signals["nonlinear_estimate"]
        w = np.array(
            [
                np.linalg.solve(model.mass_matrix(q), f - model.nonlinear_effects(q, dq))
                for q, dq, f in zip(res.q, res.dq, nf, strict=False)
            ]
        )
        bound = np.max(np.abs(w), axis=0) / ctrl.kp
        e_max = np.max(np.abs(res.error), axis=0)
        assert np.all(e_max <= bound + e_idc)  # measured e_max / bound ≈ 0.57 ... 0.93
        rms[m] = np.sqrt(np.mean(res.error**2, axis=0))
    # RMS error (rad), measured: m=3 (3.8e-3, 4.3e-2), m=5 (1.8e-3, 1.0e-2), m=7 (8.2e-4, 5.3e-3);
    # IDC (3.3e-5, 6.2e-5).
    assert np.all(rms[3] > rms[5]) and np.all(rms[5] > rms[7])
    assert np.all(rms[7] < 0.01 * np.abs(ref.goal - ref.start))  # < 1 % of the move


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_facts_declare_every_logged_signal_and_the_fuzzy_parts(name: str) -> None:
    model = robot("two-link")
    ctrl = make_controller(name, model, **conformance_kwargs(name, "two-link", model))
    facts = ctrl.facts()
    assert set(facts.signal_units) == set(ctrl.signal_layout.names)
    assert all(isinstance(u, str) and u for u in facts.signal_units.values())
    if facts.n_rules is not None:
        assert facts.n_rules == ctrl.n_rules > 0
    if facts.estimator is not None:
        # the declared estimator is the one the law evaluates, and its error can be reported
        assert facts.estimator.n_rules <= ctrl.n_rules
        err = facts.estimator.approximation_error(n_samples=50)
        assert err["rms"] >= 0.0 and np.isfinite(err["relative_rms"])


def test_aidlc_declares_its_fuzzy_base_only_when_it_uses_one() -> None:
    model = robot("two-link")
    assert make_controller("aidlc", model).facts().estimator is None
    fuzzy = make_controller("aidlc", model, base="fuzzy", estimator_options={"sets_per_input": 3})
    assert fuzzy.facts().estimator is fuzzy.base_estimator
    cost = CONTROLLERS["aidlc"].estimated_step_seconds
    assert cost({"base": "fuzzy"}) > cost({})


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_parameters_are_read_from_the_constructor_and_rebuild_the_same_law(name: str) -> None:
    model = robot("two-link")
    ctrl = make_controller(name, model, **conformance_kwargs(name, "two-link", model))
    params = ctrl.parameters()
    signature = set(inspect.signature(type(ctrl).__init__).parameters) - {"self", "model"}
    # every constructor parameter but a fitted object is reported, and nothing else
    assert set(params) <= signature
    assert signature - set(params) <= {"estimator", "base_estimator"}
    json.dumps(params)
    again = CONTROLLERS[name](model, **params)
    assert again.parameters() == params
    np.testing.assert_array_equal(again.parameter_vector(), ctrl.parameter_vector())
    np.testing.assert_array_equal(again.aux_data(), ctrl.aux_data())


class _Spring(StaticController):
    """τ = k (q_d − q) + d (q̇_d − q̇) + q̈_d + t, a user's own law written as a torque function."""

    name = "spring"

    def __init__(self, model: Manipulator, k: float = 2.0, d: float = 0.5) -> None:
        super().__init__(model)
        self.k, self.d = k, d

    def torque(self, t, q, dq, q_d, dq_d, ddq_d):  # type: ignore[no-untyped-def]
        return self.k * (q_d - q) + self.d * (dq_d - dq) + ddq_d + t


def test_a_users_own_law_runs_in_their_loop_through_the_object_api() -> None:
    """``reset`` then ``ctrl(t, q, dq, q_d, dq_d, ddq_d)`` checks every input by name, passes
    floats to the law and returns its torque; a static law's state stays empty."""
    model = robot("two-link")
    ctrl = _Spring(model, k=3.0)
    with pytest.raises(InvalidParameterError) as info:
        ctrl(0.0, [0, 0], [0, 0], [0, 0], [0, 0], [0, 0])
    assert (
        str(info.value) == "sample_time is not set: call reset(sample_time) before the first call"
    )
    ctrl.reset(1e-3)
    tau = ctrl(0.5, [0, 1], [0, 0], [1, 1], [2, 0], [0, -1])
    np.testing.assert_array_equal(tau, [3.0 * 1 + 0.5 * 2 + 0.5, 0.0 + 0.0 - 1.0 + 0.5])
    assert ctrl.state == {} and ctrl.state_vector.shape == (0,) and ctrl.signals == {}
    state = np.zeros(0)
    tau2, nxt, sig = ctrl.step(
        state,
        0.5,
        *(np.array(v, float) for v in ([0, 1], [0, 0], [1, 1], [2, 0], [0, -1])),
        sample_time=1e-3,
    )
    np.testing.assert_array_equal(tau2, tau)
    assert nxt is state and sig == {}
    good = ([0.0, 0.0],) * 5
    for i, name in enumerate(("q", "dq", "q_d", "dq_d", "ddq_d")):
        args = list(good)
        args[i] = [0.0, 0.0, 0.0]
        with pytest.raises(InvalidParameterError) as info:
            ctrl(0.0, *args)
        assert str(info.value) == f"{name} must have shape (2,), got shape (3,)"
    with pytest.raises(InvalidTypeError) as info:
        ctrl("0", *good)  # type: ignore[arg-type]
    assert str(info.value) == "t must be a number, got '0' of type str"


def test_an_unknown_keyword_names_the_valid_parameters_and_the_closest() -> None:
    model = robot("two-link")
    with pytest.raises(TypeError) as info:
        _Spring(model, kk=1.0)  # type: ignore[call-arg]
    assert str(info.value) == (
        "_Spring() got an unexpected keyword argument 'kk'; valid parameters: k, d; "
        "did you mean 'k'?"
    )
    assert list(inspect.signature(_Spring).parameters) == ["model", "k", "d"]  # kept


def test_layout_packs_named_arrays_with_a_batch_axis_and_names_what_is_wrong() -> None:
    """Fields in order, each flattened; leading batch axes broadcast across fields."""
    from armcontrol.controllers.base import EMPTY, Layout

    layout = Layout((("theta", (2, 3)), ("integral", (2,))))
    assert layout.size == 8 and layout.names == ("theta", "integral")
    values = {"theta": np.arange(6.0).reshape(2, 3), "integral": [7, 8]}
    flat = layout.pack(values)
    assert flat.tolist() == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 7.0, 8.0] and flat.dtype == float
    batch = layout.pack({"theta": np.arange(24.0).reshape(4, 2, 3), "integral": [7.0, 8.0]})
    assert batch.shape == (4, 8)
    np.testing.assert_array_equal(batch[:, 6:], [[7.0, 8.0]] * 4)
    np.testing.assert_array_equal(batch[2, :6], np.arange(12.0, 18.0))
    back = layout.unpack(batch)
    assert back["theta"].shape == (4, 2, 3) and back["integral"].shape == (4, 2)
    assert EMPTY.pack({}).shape == (0,)
    cases = [
        (
            {"theta": values["theta"]},
            "state must have exactly the keys ['theta', 'integral'], got ['theta']",
        ),
        (
            {**values, "integral": [1.0, 2.0, 3.0]},
            "state['integral'] must have shape (2,), got (3,)",
        ),
        ({**values, "theta": np.full((2, 3), np.nan)}, "state['theta'] must be finite"),
    ]
    for bad, message in cases:
        with pytest.raises(InvalidParameterError) as info:
            layout.pack(bad)
        assert str(info.value) == message
    with pytest.raises(InvalidTypeError) as info:
        layout.pack({**values, "integral": ["a", "b"]}, what="gains")
    assert str(info.value) == (
        "gains['integral'] must be a number or an array of numbers, got 'a' of type str "
        "(in ['a', 'b'])"
    )


def test_set_state_takes_a_flat_vector_or_named_arrays_and_refuses_a_wrong_length() -> None:
    ctrl = make_controller("aidlc", robot("two-link"))
    ctrl.reset(1e-3)
    flat = np.arange(14.0)
    ctrl.set_state(list(flat))
    np.testing.assert_array_equal(ctrl.state_vector, flat)
    np.testing.assert_array_equal(ctrl.state["theta"], flat.reshape(2, 7))
    flat[0] = 99.0  # copied: the held state does not change with the caller's array
    ctrl.set_state(flat)
    flat[1] = -1.0
    assert ctrl.state_vector[1] == 1.0 and ctrl.state_vector.dtype == float
    ctrl.set_state({"theta": np.ones((2, 7))})
    np.testing.assert_array_equal(ctrl.state_vector, np.ones(14))
    with pytest.raises(InvalidParameterError) as info:
        ctrl.set_state([1.0, 2.0])
    assert str(info.value) == "state must have shape (14,), got shape (2,)"
    static = _Spring(robot("two-link"))
    static.set_state([])
    with pytest.raises(InvalidParameterError) as info:
        static.set_state([1.0])  # a static law has no state to set
    assert str(info.value) == "state must have shape (0,), got shape (1,)"


def test_smc_sampled_loop_check_uses_the_gain_of_its_switching() -> None:
    """With sgn the linear part is a alone; with sat it is a + k / boundary_layer, since the
    saturation is k S / boundary_layer inside the layer. The check names the sum it tested."""
    model = robot("two-link")
    kw = {"a": 20.0, "k": 1000.0, "boundary_layer": 0.001}
    make_controller("smc", model, switching="sgn", **kw).reset(1e-3)  # a = 20 is fine
    with pytest.raises(InvalidParameterError) as info:
        make_controller("smc", model, switching="sat", **kw).reset(1e-3)
    assert str(info.value).startswith(
        "a + k / boundary_layer is too large for sample_time = 0.001 s on two-link: "
    )
    with pytest.raises(InvalidParameterError) as info:
        make_controller("smc", model, switching="sgn", a=5000.0).reset(1e-3)
    assert str(info.value).startswith("a is too large for sample_time = 0.001 s on two-link: ")
    assert SlidingModeControl(model).facts().signal_units == {"sliding_surface": "rad/s"}


def test_fidlc_reports_its_rule_base_as_plain_parameters_and_facts() -> None:
    """The estimator's kind and options are reported where they live (on the estimator);
    the grid has m^(2n) rules: 3⁴ = 81 on the two-link arm."""
    model = robot("two-link")
    grid = make_controller("fidlc", model, sets_per_input=3)
    p = grid.parameters()
    assert p["estimator"] == "grid" and p["sets_per_input"] == 3 and p["refine"] is False
    assert p["overlap"] == 0.5 and p["kp"] == [100.0, 100.0]
    facts = grid.facts()
    assert facts.n_rules == 81 and facts.estimator is grid.estimator
    assert facts.signal_units == {"nonlinear_estimate": "N·m"}
    refined = make_controller("fidlc", model, sets_per_input=2, refine=True, n_samples=50)
    assert refined.parameters()["refine"] is True and refined.parameters()["n_samples"] == 50
    assert (
        make_controller("fidlc", model, sets_per_input=3, estimator="decomposed").parameters()[
            "estimator"
        ]
        == "decomposed"
    )


def test_fidlc_refinement_is_the_damped_least_squares_step_from_the_grid() -> None:
    """θ = θ₀ + δ with δ = argmin ‖Z δ − (y − Z θ₀)‖² + λ²‖δ‖², solved densely here:
    Z the firing strengths (below 1e-10 dropped) at the estimator's own random states, y
    Pinocchio's N(q, q̇) there, λ = damping; lsqr's tolerance (1e-10) bounds the match."""
    model = robot("two-link")
    plain = FuzzyNonlinearEstimator(model, 3).fit()
    refined = FuzzyNonlinearEstimator(
        model, 3, refine=True, n_samples=300, seed=5, damping=0.2
    ).fit()
    x = refined.sample_states(300, 5)
    pm = model.pinocchio_model
    data = pm.createData()
    y = np.array([pin.nonLinearEffects(pm, data, r[:2], r[2:]) for r in x])
    rb = plain.rule_base
    z = rb.firing_strengths(x)
    z[z < 1e-10] = 0.0
    t0 = rb.theta.reshape(rb.n_rules, -1)
    delta = np.linalg.solve(z.T @ z + 0.2**2 * np.eye(rb.n_rules), z.T @ (y - z @ t0))
    got = refined.rule_base.theta.reshape(rb.n_rules, -1)
    np.testing.assert_allclose(got, t0 + delta, rtol=0, atol=1e-7 * np.max(np.abs(delta)) + 1e-9)
    assert np.max(np.abs(delta)) > 1.0  # the step is not negligible


def test_fidlc_refinement_blocks_hold_at_most_32_mib_of_firing_strengths() -> None:
    """256 samples a block, fewer for a large grid so that a dense block of firing strengths
    (samples × rules × 8 B) stays within 2²² entries (32 MiB), and at least one."""
    chunk = FuzzyNonlinearEstimator._refine_chunk
    assert chunk(16) == 256 and chunk(2**14) == 256
    assert chunk(2**16) == 64 and chunk(3**12) == (1 << 22) // 3**12 == 7
    assert chunk(2**22) == 1 and chunk(2**23) == 1


@pytest.mark.parametrize(
    ("n_sets", "overlap", "half_width"), [(2, 0.5, 1.0), (5, 0.5, 2.0), (7, 0.3, 0.5)]
)
def test_basis_energy_is_the_basis_and_its_slope_at_zero(
    n_sets: int, overlap: float, half_width: float
) -> None:
    """c = Σ ζ_i(0)² and d = Σ ζ_i'(0)², here with ζ from the fuzzy module and ζ' by central
    differences (h = 1e-5 of the range); d scales as 1 / range²."""
    from armcontrol.controllers.gains import basis_energy
    from armcontrol.fuzzy import evenly_spaced_gaussians, normalized_gaussian_basis

    centers, widths = evenly_spaced_gaussians(-half_width, half_width, n_sets, overlap)

    def zeta(s: float) -> np.ndarray:
        return normalized_gaussian_basis(np.array([s]), centers[None, :], widths[None, :])[0]

    h = 1e-5 * half_width
    slope = (zeta(h) - zeta(-h)) / (2 * h)
    c, d = basis_energy(n_sets, overlap, [half_width, 2 * half_width])
    np.testing.assert_allclose(c, np.sum(zeta(0.0) ** 2), rtol=1e-12)
    np.testing.assert_allclose(d[0], np.sum(slope**2), rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(d[1], d[0] / 4, rtol=1e-10, atol=1e-14)
    assert c.shape == d.shape == (2,)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (
            {"pairs_per_joint": 2},
            "pairs_per_joint applies to estimator='decomposed', got pairs_per_joint=2 with "
            "estimator='grid'",
        ),
        (
            {"completions": 8},
            "completions applies to estimator='decomposed', got completions=8 with "
            "estimator='grid'",
        ),
        (
            {"estimator": "decomposed", "refine": True},
            "refine and overlap apply to estimator='grid' (the decomposed estimator has "
            "triangular sets and no refinement), got refine=True, overlap=None",
        ),
        (
            {"estimator": "decomposed", "overlap": 0.5},
            "refine and overlap apply to estimator='grid' (the decomposed estimator has "
            "triangular sets and no refinement), got refine=False, overlap=0.5",
        ),
        ({"estimator": "kd"}, "estimator must be one of ['grid', 'decomposed'], got 'kd'"),
    ],
)
def test_fidlc_options_of_the_other_estimator_are_refused(
    kwargs: dict[str, Any], message: str
) -> None:
    with pytest.raises(InvalidParameterError) as info:
        make_controller("fidlc", robot("two-link"), sets_per_input=3, **kwargs)
    assert str(info.value) == message


def test_fidlc_passes_its_options_to_the_estimator_it_builds() -> None:
    model = robot("two-link")
    dec = make_controller(
        "fidlc", model, sets_per_input=3, estimator="decomposed", pairs_per_joint=1, completions=8
    )
    p = dec.parameters()
    assert (p["estimator"], p["pairs_per_joint"], p["completions"]) == ("decomposed", 1, 8)
    assert dec.estimator.kind == "decomposed" and dec.estimator.sets_per_input == 3
    grid = make_controller("fidlc", model, sets_per_input=2, q_range=[[-1.0, 1.0]] * 2)
    centers = grid.estimator.rule_base.centers[0]
    assert centers.tolist() == [-1.0, 1.0]
