"""Details of the compiled controllers' Python side: the one compiled signature, the single and
batch paths of ``step``, full messages, and AIDLC's declared facts and checks."""

from __future__ import annotations

import contextlib
import re
from collections.abc import Callable, Iterator

import numpy as np
import pytest

import armcontrol as ac
from armcontrol.controllers import laws, make_controller
from armcontrol.controllers.base import StaticController
from armcontrol.controllers.compiled import CompiledController, batch_parameters
from armcontrol.errors import InvalidParameterError, InvalidTypeError

TS = 1e-3


def _exact(message: str) -> str:
    return f"^{re.escape(message)}$"


def _arm() -> ac.models.Manipulator:
    return ac.models.two_link_arm()


def _inputs() -> tuple[np.ndarray, ...]:
    """q, dq, q_d, dq_d, ddq_d of the two-link arm, off the reference so every term acts."""
    return (
        np.array([0.1, -0.2]),
        np.array([0.3, 0.1]),
        np.array([0.2, 0.1]),
        np.array([0.0, 0.5]),
        np.array([1.0, -1.0]),
    )


class _Free(StaticController):
    """τ = 0: a user's law that is not compiled."""

    name = "free"

    def torque(self, t, q, dq, q_d, dq_d, ddq_d):  # type: ignore[no-untyped-def]
        return np.zeros_like(q)


# --------------------------------------------------------------------------------------------
# one compiled signature: every input reaches the law as float64
# --------------------------------------------------------------------------------------------


@contextlib.contextmanager
def _no_new_compilation() -> Iterator[None]:
    """While active, a call of the compiled law with argument types it was not compiled for
    raises instead of compiling another version."""
    dispatchers = (laws.control_one, laws.control_batch)
    for d in dispatchers:
        d.disable_compile(True)
    try:
        yield
    finally:
        for d in dispatchers:
            d.disable_compile(False)


@pytest.mark.parametrize("name", ["idc", "aidlc"])
def test_integer_inputs_reach_the_one_compiled_signature(name: str) -> None:
    """The law is compiled for float64 arrays (and a float time) only; integer lists, integer
    arrays and an integer time are converted before the call, with the float inputs' result."""
    ctrl = make_controller(name, _arm())
    s0 = ctrl.initial_state(TS)
    q, dq, q_d, dq_d, ddq_d = ([1, 0], [0, 2], [0, 1], [1, 1], [2, 0])
    floats = [np.array(x, dtype=float) for x in (q, dq, q_d, dq_d, ddq_d)]
    # the float calls, one state and a batch, load the compiled law
    tau_f, s_f, sig_f = ctrl.step(s0, 0.0, *floats, sample_time=TS, log=True)
    two = [np.stack([x, x]) for x in floats]
    ctrl.step(np.stack([s0, s0]), 0.0, *two, sample_time=TS)
    with _no_new_compilation():
        # one state: lists of ints, an int state and an int time
        tau, s1, sig = ctrl.step(
            s0.astype(int), 0, q, dq, q_d, dq_d, ddq_d, sample_time=TS, log=True
        )
        np.testing.assert_array_equal(tau, tau_f)
        np.testing.assert_array_equal(s1, s_f)
        for key, value in sig_f.items():
            np.testing.assert_array_equal(sig[key], value)
        # a batch of two states: integer rows, a shared integer reference, an int time
        tau_b, s_b, _ = ctrl.step(
            np.stack([s0, s0]), 0, [q, q], [dq, dq], q_d, dq_d, ddq_d, sample_time=TS
        )
        np.testing.assert_array_equal(tau_b, [tau_f, tau_f])
        np.testing.assert_array_equal(s_b, [s_f, s_f])
        # the object API: integer ndarrays of the right shape and an int time
        ctrl.reset(TS)
        tau_c = ctrl(0, *(np.array(x) for x in (q, dq, q_d, dq_d, ddq_d)))
        np.testing.assert_array_equal(tau_c, tau_f)
        np.testing.assert_array_equal(ctrl.state_vector, s_f)


def test_an_integer_time_gives_the_float_times_torque() -> None:
    ctrl = make_controller("idc", _arm())
    ctrl.reset(TS)
    tau_f = ctrl(1.0, *_inputs())
    ctrl.reset(TS)
    np.testing.assert_array_equal(ctrl(1, *_inputs()), tau_f)
    ctrl.reset(TS)
    np.testing.assert_array_equal(ctrl(np.float32(1.0), *_inputs()), tau_f)


# --------------------------------------------------------------------------------------------
# step: the single path, the batch path, signals
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["idc", "smc", "aidlc"])
def test_step_logs_the_signals_only_when_asked(name: str) -> None:
    ctrl = make_controller(name, _arm())
    layout = ctrl.signal_layout
    s0 = ctrl.initial_state(TS)
    # one state; log defaults to False
    _, _, quiet = ctrl.step(s0, 0.0, *_inputs(), sample_time=TS)
    assert quiet == {}
    _, _, sig = ctrl.step(s0, 0.0, *_inputs(), sample_time=TS, log=True)
    assert list(sig) == list(layout.names)
    for key, shape in layout.fields:
        assert sig[key].shape == shape
    # a batch (3, 2) of states
    q, dq, q_d, dq_d, ddq_d = _inputs()
    lead = (3, 2)
    states = np.broadcast_to(s0, (*lead, s0.size))
    qs = np.broadcast_to(q, (*lead, 2))
    _, _, quiet_b = ctrl.step(states, 0.0, qs, dq, q_d, dq_d, ddq_d, sample_time=TS)
    assert quiet_b == {}
    _, _, sig_b = ctrl.step(states, 0.0, qs, dq, q_d, dq_d, ddq_d, sample_time=TS, log=True)
    assert list(sig_b) == list(layout.names)
    for key, shape in layout.fields:
        assert sig_b[key].shape == (*lead, *shape)
        np.testing.assert_array_equal(sig_b[key], np.broadcast_to(sig[key], (*lead, *shape)))


def test_a_scalar_reference_is_every_joints_reference() -> None:
    # a 0-d q_d, dq_d, ddq_d broadcasts over the joints like any shared reference
    ctrl = make_controller("aidlc", _arm())
    s0 = ctrl.initial_state(TS)
    q, dq = np.array([0.1, -0.2]), np.array([0.3, 0.1])
    tau, s1, _ = ctrl.step(s0, 0.0, q, dq, 0.25, 0.5, -1.0, sample_time=TS)
    full = [np.full(2, v) for v in (0.25, 0.5, -1.0)]
    tau_v, s1_v, _ = ctrl.step(s0, 0.0, q, dq, *full, sample_time=TS)
    assert tau.shape == (2,) and s1.shape == s0.shape
    np.testing.assert_array_equal(tau, tau_v)
    np.testing.assert_array_equal(s1, s1_v)


@pytest.mark.parametrize(("index", "name"), [(0, "q"), (1, "dq"), (4, "ddq_d")])
def test_step_of_one_state_names_a_non_finite_input(index: int, name: str) -> None:
    ctrl = make_controller("smc", _arm())
    args = list(_inputs())
    args[index] = np.array([0.0, np.nan])
    with pytest.raises(InvalidParameterError, match=_exact(f"{name} must be finite")):
        ctrl.step(ctrl.initial_state(TS), 0.0, *args, sample_time=TS)


# --------------------------------------------------------------------------------------------
# the object API's messages
# --------------------------------------------------------------------------------------------


def test_a_compiled_controller_needs_reset_before_its_first_call() -> None:
    ctrl = make_controller("aidlc", _arm())
    message = "sample_time is not set: call reset(sample_time) before the first call"
    with pytest.raises(InvalidParameterError, match=_exact(message)):
        ctrl(0.0, *_inputs())


@pytest.mark.parametrize(("index", "name"), [(0, "q"), (2, "q_d"), (3, "dq_d")])
def test_a_call_names_a_non_finite_input_and_its_value(index: int, name: str) -> None:
    ctrl = make_controller("idc", _arm())
    ctrl.reset(TS)
    before = ctrl.state_vector
    args = list(_inputs())
    args[index] = np.array([np.inf, 1.0])
    with pytest.raises(
        InvalidParameterError, match=_exact(f"{name} must be finite, got [inf  1.]")
    ):
        ctrl(0.0, *args)
    # nothing was advanced
    np.testing.assert_array_equal(ctrl.state_vector, before)


@pytest.mark.parametrize("t", [float("nan"), float("inf"), np.float64("nan"), np.nan])
def test_a_call_refuses_a_time_that_is_not_finite(t: float) -> None:
    """A time that is not finite is refused as every other input is, whether it is a Python
    float (the path that skips the conversion) or a NumPy one, and the state is not advanced."""
    ctrl = make_controller("idc", _arm())
    ctrl.reset(TS)
    before = ctrl.state_vector
    with pytest.raises(
        InvalidParameterError, match=_exact(f"t must be a finite number, got {t!r}")
    ):
        ctrl(t, *_inputs())
    np.testing.assert_array_equal(ctrl.state_vector, before)


# --------------------------------------------------------------------------------------------
# batch_parameters
# --------------------------------------------------------------------------------------------


def test_batch_parameters_names_what_cannot_share_a_batch() -> None:
    arm = _arm()
    with pytest.raises(InvalidParameterError, match=_exact("controllers must not be empty")):
        batch_parameters([])
    idc = make_controller("idc", arm)
    assert isinstance(idc, CompiledController)
    message = "controllers of a batch must be compiled controllers, got _Free"
    with pytest.raises(InvalidTypeError, match=_exact(message)):
        batch_parameters([_Free(arm), idc])  # type: ignore[list-item]
    with pytest.raises(InvalidTypeError, match=_exact(message)):
        batch_parameters([idc, _Free(arm)])  # type: ignore[list-item]
    message = (
        "controllers of a batch must be of one type, got InverseDynamicControl "
        "and SlidingModeControl"
    )
    with pytest.raises(InvalidParameterError, match=_exact(message)):
        batch_parameters([idc, make_controller("smc", arm)])


# --------------------------------------------------------------------------------------------
# AIDLC
# --------------------------------------------------------------------------------------------


def test_aidlc_names_an_a_too_large_for_the_sample_time() -> None:
    """T_s λ_max(M̂(0)⁻¹ A) >= 2 diverges; with A = a·I, λ_max(M̂⁻¹A) = a·λ_max(M̂⁻¹)."""
    arm = _arm()
    lam_inv = float(np.max(np.linalg.eigvalsh(np.linalg.inv(arm.mass_matrix(np.zeros(2))))))
    a = 4.0 / (TS * lam_inv)  # T_s·λ_max = 4
    ctrl = make_controller("aidlc", arm, a=a)
    message = (
        "a is too large for sample_time = 0.001 s on two-link: T_s·λ_max(M̂⁻¹·gain) = 4 >= 2 "
        "makes the sampled loop diverge; lower it (per joint, in proportion to the joint "
        "inertia) or the sample time"
    )
    with pytest.raises(InvalidParameterError, match=_exact(message)):
        ctrl.reset(TS)
    ctrl.reset(TS / 4)  # T_s·λ_max = 1 is sustained


def test_aidlc_declares_its_rules_and_the_units_of_its_signals() -> None:
    # n·M adjustable rules; S in rad/s, θ and K in N·m, V = ½SᵀM̂S + Σθ̃²/(2γ) in J
    ctrl = make_controller("aidlc", _arm(), n_sets=5)
    facts = ctrl.facts()
    assert facts.n_rules == 10 and ctrl.n_rules == 10
    assert facts.estimator is None
    assert facts.signal_units == {
        "sliding_surface": "rad/s",
        "theta": "N·m",
        "compensation": "N·m",
        "lyapunov": "J",
    }
    assert set(facts.signal_units) == set(ctrl.signal_layout.names)


def test_aidlc_reports_no_estimator_options_unless_given() -> None:
    ctrl = make_controller("aidlc", _arm())
    assert ctrl.parameters()["estimator_options"] is None
    assert ctrl.estimator_options == {}


@pytest.mark.parametrize(
    ("first", "second"),
    [
        # same kinematics, another payload: the nominal inertials differ
        (lambda: make_controller("idc", _arm()), lambda: make_controller("idc", _heavier())),
        # another rule base on the same model
        (
            lambda: make_controller("fidlc", _arm(), q_range=[[-1.0, 1.0]] * 2),
            lambda: make_controller("fidlc", _arm(), q_range=[[-1.5, 1.5]] * 2),
        ),
        # another number of sets: another parameter length and state layout
        (
            lambda: make_controller("aidlc", _arm(), n_sets=5),
            lambda: make_controller("aidlc", _arm(), n_sets=7),
        ),
    ],
    ids=["inertials", "rule-base", "layout"],
)
def test_batch_parameters_refuses_members_that_differ_beyond_their_gains(
    first: Callable[[], CompiledController], second: Callable[[], CompiledController]
) -> None:
    message = (
        "controllers of a batch may differ only in their gains: same nominal model, "
        "rule base and state layout"
    )
    with pytest.raises(InvalidParameterError, match=_exact(message)):
        batch_parameters([first(), second()])


def test_batch_parameters_stacks_members_that_differ_in_their_gains() -> None:
    arm = _arm()
    a, b = make_controller("smc", arm, lam=3.0), make_controller("smc", arm, lam=4.0)
    stacked, aux = batch_parameters([a, b])
    np.testing.assert_array_equal(stacked, [a.parameter_vector(), b.parameter_vector()])
    assert aux.shape == (0,)


def _heavier() -> ac.models.Manipulator:
    return ac.models.two_link_arm(masses=(3.0, 2.5))


# --------------------------------------------------------------------------------------------
# AIDLC options
# --------------------------------------------------------------------------------------------


def _normalized(s: float, centers: np.ndarray, sigma: float) -> np.ndarray:
    mu = np.exp(-(((s - centers) / sigma) ** 2))
    return mu / mu.sum()


def test_aidlc_default_basis_is_seven_sets_on_plus_minus_one() -> None:
    # examples/compare_controllers.py: "7 sets on S ∈ [−1, 1]" by default, crossing at 0.5
    ctrl = make_controller("aidlc", _arm())
    assert ctrl.n_sets == 7 and ctrl.overlap == 0.5
    np.testing.assert_array_equal(ctrl.s_range, [1.0, 1.0])
    np.testing.assert_allclose(ctrl.centers, [np.linspace(-1.0, 1.0, 7)] * 2, atol=1e-15)


def test_aidlc_basis_options_reach_the_sets_and_the_default_rate() -> None:
    """Widths from the overlap (neighbours cross half-way at membership ``overlap``), and the
    default γ_j = ω² M̂_jj / c_j with c_j = Σ ζ_ji(0)² of *this* basis (ω = 10 rad/s)."""
    arm = _arm()
    n_sets, overlap, r = 4, 0.3, 2.0
    ctrl = make_controller("aidlc", arm, n_sets=n_sets, overlap=overlap, s_range=r)
    h = 2 * r / (n_sets - 1)
    sigma = h / (2 * np.sqrt(-np.log(overlap)))
    np.testing.assert_allclose(ctrl.centers, [np.linspace(-r, r, n_sets)] * 2, atol=1e-15)
    np.testing.assert_allclose(ctrl.widths, sigma, rtol=1e-14)
    c = np.sum(_normalized(0.0, np.linspace(-r, r, n_sets), sigma) ** 2)
    m = 1.0 / np.diag(np.linalg.inv(arm.mass_matrix(np.zeros(2))))
    np.testing.assert_allclose(ctrl.adaptation_rate, 100.0 * m / c, rtol=1e-12)
    np.testing.assert_allclose(ctrl.a, 20.0 * m, rtol=1e-12)


def test_aidlc_takes_two_sets_but_not_one() -> None:
    # n_sets >= 2 (the docstring): two sets work, one is refused by name
    ctrl = make_controller("aidlc", _arm(), n_sets=2)
    assert ctrl.initial_state(TS).shape == (4,)
    with pytest.raises(
        InvalidParameterError, match=_exact("n_sets must be an integer >= 2, got 1")
    ):
        make_controller("aidlc", _arm(), n_sets=1)


def test_aidlc_keeps_its_own_copy_of_theta0_and_theta_star() -> None:
    theta0 = np.arange(6.0).reshape(2, 3) / 10
    star = np.ones((2, 3))
    ctrl = make_controller("aidlc", _arm(), n_sets=3, theta0=theta0, theta_star=star)
    theta0[:] = 9.0
    star[:] = 9.0
    np.testing.assert_array_equal(ctrl.initial_state(TS), np.arange(6.0) / 10)
    np.testing.assert_array_equal(ctrl.theta_star, np.ones((2, 3)))


def test_aidlc_theta0_may_lie_on_the_projection_bound() -> None:
    ctrl = make_controller("aidlc", _arm(), theta0=[1.0, -2.0], theta_bound=[1.0, 2.0])
    np.testing.assert_array_equal(ctrl.initial_state(TS).reshape(2, 7)[:, 0], [1.0, -2.0])
    message = "theta0 must lie within [-theta_bound, theta_bound]"
    with pytest.raises(InvalidParameterError, match=_exact(message)):
        make_controller("aidlc", _arm(), theta0=1.5, theta_bound=1.0)


@pytest.mark.parametrize(
    ("options", "exc", "message"),
    [
        (
            {"estimator_options": [("n_samples", 10)]},
            InvalidTypeError,
            "estimator_options must be a dict of options, got list",
        ),
        (
            {"base": "fuzzy", "base_estimator": object()},
            InvalidTypeError,
            "base_estimator must be a FuzzyNonlinearEstimator, got object",
        ),
    ],
)
def test_aidlc_names_a_bad_estimator_argument(
    options: dict[str, object], exc: type[Exception], message: str
) -> None:
    with pytest.raises(exc, match=_exact(message)):
        make_controller("aidlc", _arm(), **options)


def test_aidlc_logs_the_lyapunov_function_about_the_given_theta_star() -> None:
    """V = ½ SᵀM̂(q)S + Σ_j Σ_i (θ_ji − θ*_ji)²/(2γ_j), at θ_k, with S = ė + Λe."""
    arm = _arm()
    lam, gamma = np.array([4.0, 6.0]), np.array([50.0, 20.0])
    theta0 = np.array([[0.5, -0.2, 0.1], [0.3, 0.0, -0.4]])
    star = np.array([[0.1, 0.1, 0.1], [-0.2, 0.2, 0.0]])
    ctrl = make_controller(
        "aidlc", arm, lam=lam, a=1.0, adaptation_rate=gamma, n_sets=3,
        theta0=theta0, theta_star=star,
    )  # fmt: skip
    q, dq, q_d, dq_d, ddq_d = _inputs()
    _, _, sig = ctrl.step(
        ctrl.initial_state(TS), 0.0, q, dq, q_d, dq_d, ddq_d, sample_time=TS, log=True
    )
    S = (dq_d - dq) + lam * (q_d - q)
    expected = 0.5 * S @ arm.mass_matrix(q) @ S + np.sum(
        np.sum((theta0 - star) ** 2, axis=1) / (2 * gamma)
    )
    np.testing.assert_allclose(sig["sliding_surface"], S, rtol=1e-14)
    np.testing.assert_array_equal(sig["theta"], theta0)
    assert float(sig["lyapunov"]) == pytest.approx(expected, rel=1e-12)
