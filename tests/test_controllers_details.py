"""Controllers in detail: the object API of a user's own law, keyword checks of classes defined
at run time, documented defaults of IDC and SMC, and the FIDLC estimators' options, sizes,
error messages and approximation report, each against a hand calculation, Pinocchio or the
documented rule.
"""

from __future__ import annotations

import inspect
import re
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from armcontrol.controllers import (
    FuzzyInverseDynamicControl,
    FuzzyNonlinearEstimator,
    InverseDynamicControl,
    SlidingModeControl,
    make_controller,
)
from armcontrol.controllers.base import Controller, Layout, StaticController
from armcontrol.controllers.fidlc import DecomposedNonlinearEstimator
from armcontrol.errors import (
    InvalidParameterError,
    InvalidTypeError,
    SizeLimitError,
    UnknownParameterError,
)
from armcontrol.fuzzy import GridRuleBase, grid_fit_size
from armcontrol.models import Manipulator, two_link_arm
from armcontrol.models.dh import DHLink, LinkInertial, from_dh

RANGE = [[-1.0, 1.0], [-1.0, 1.0]]  # q and q̇ ranges of the two-link estimators here


@pytest.fixture(scope="module")
def arm() -> Manipulator:
    return two_link_arm()


def exactly(message: str) -> str:
    """A ``match`` pattern for the whole message."""
    return f"^{re.escape(message)}$"


def nle(model: Manipulator, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """N(q, q̇) = C q̇ + G by Pinocchio."""
    pm = model.pinocchio_model
    return pin.nonLinearEffects(pm, pm.createData(), q, dq)


def mass(model: Manipulator, q: np.ndarray) -> np.ndarray:
    pm = model.pinocchio_model
    m = pin.crba(pm, pm.createData(), q)
    return np.triu(m) + np.triu(m, 1).T


# -------------------------------------------------------------------------------------------
# base: Layout, set_state, the object API and the keyword check
# -------------------------------------------------------------------------------------------


def test_layout_packs_integer_arrays_as_floats() -> None:
    # the flat state is a float vector even when every value given is an integer
    flat = Layout((("a", (2,)), ("b", (1,)))).pack({"a": [1, 2], "b": [3]})
    assert flat.dtype == np.float64 and flat.tolist() == [1.0, 2.0, 3.0]


def test_set_state_broadcasts_a_scalar_but_a_static_law_refuses_one(arm: Manipulator) -> None:
    # like every vector argument, a scalar fills the whole state; a static law has none
    ctrl = make_controller("aidlc", arm)
    ctrl.reset(1e-3)
    ctrl.set_state(0.5)
    np.testing.assert_array_equal(ctrl.state_vector, np.full(14, 0.5))

    class Zero(StaticController):
        def torque(self, t: float, q: Any, dq: Any, q_d: Any, dq_d: Any, ddq_d: Any) -> Any:
            return np.zeros(2)

    static = Zero(arm)
    with pytest.raises(
        InvalidParameterError, match=exactly("state must have shape (n,), got shape ()")
    ):
        static.set_state(1.0)


class _Integrator(Controller):
    """A law with state: I_{k+1} = I_k + T_s e_k, τ = I_{k+1}; logs e when asked."""

    @property
    def state_layout(self) -> Layout:
        return Layout((("integral", (2,)),))

    def step(
        self,
        state: Any,
        t: float,
        q: Any,
        dq: Any,
        q_d: Any,
        dq_d: Any,
        ddq_d: Any,
        *,
        sample_time: float,
        log: bool = False,
    ) -> Any:
        nxt = state + sample_time * (q_d - q)
        return nxt.copy(), nxt, ({"error": q_d - q} if log else {})


def test_the_object_api_passes_the_sample_time_and_the_log_switch_to_step(
    arm: Manipulator,
) -> None:
    ctrl = _Integrator(arm)
    ctrl.reset(0.002, log=True)
    z = np.zeros(2)
    tau = ctrl(0.0, [0.1, -0.2], z, [0.4, 0.3], z, z)
    np.testing.assert_allclose(tau, 0.002 * np.array([0.3, 0.5]), rtol=1e-15)
    np.testing.assert_allclose(ctrl.state["integral"], tau, rtol=0)
    assert list(ctrl.signals) == ["error"]
    np.testing.assert_allclose(ctrl.signals["error"], [0.3, 0.5], rtol=1e-15)
    ctrl.reset(0.002)  # without logging nothing is kept
    ctrl(0.0, z, z, z, z, z)
    assert ctrl.signals == {}


def test_static_law_signals_are_an_empty_mapping_while_logging(arm: Manipulator) -> None:
    class Zero(StaticController):
        def torque(self, t: float, q: Any, dq: Any, q_d: Any, dq_d: Any, ddq_d: Any) -> Any:
            return np.zeros(2)

    ctrl = Zero(arm)
    ctrl.reset(1e-3, log=True)
    z = np.zeros(2)
    np.testing.assert_array_equal(ctrl(0.0, z, z, z, z, z), z)
    assert ctrl.signals == {}


def test_a_class_defined_at_run_time_checks_its_keywords_by_its_qualified_name(
    arm: Manipulator,
) -> None:
    class Local(StaticController):
        def __init__(self, model: Manipulator, gain: float = 1.0, *, width: float = 2.0) -> None:
            super().__init__(model)
            self.gain, self.width = gain, width

        def torque(self, t: float, q: Any, dq: Any, q_d: Any, dq_d: Any, ddq_d: Any) -> Any:
            return self.gain * (q_d - q)

    owner = "test_a_class_defined_at_run_time_checks_its_keywords_by_its_qualified_name.<locals>"
    with pytest.raises(UnknownParameterError) as info:
        Local(arm, wdth=1.0)  # type: ignore[call-arg]
    assert str(info.value) == (
        f"{owner}.Local() got an unexpected keyword argument 'wdth'; valid parameters: gain, "
        "width; did you mean 'width'?"
    )
    ok = Local(model=arm, gain=4.0, width=5.0)  # valid keywords reach __init__
    assert (ok.model, ok.gain, ok.width) == (arm, 4.0, 5.0)
    assert list(inspect.signature(Local).parameters) == ["model", "gain", "width"]

    class Positional(StaticController):
        # parameters before "/" cannot be given by keyword, so they are not listed
        def __init__(self, model: Manipulator, scale: float = 1.0, /, gain: float = 1.0) -> None:
            super().__init__(model)
            self.scale, self.gain = scale, gain

        def torque(self, t: float, q: Any, dq: Any, q_d: Any, dq_d: Any, ddq_d: Any) -> Any:
            return np.zeros(2)

    with pytest.raises(UnknownParameterError) as info:
        Positional(arm, 2.0, gian=1.0)  # type: ignore[call-arg]
    assert str(info.value) == (
        f"{owner}.Positional() got an unexpected keyword argument 'gian'; valid parameters: "
        "gain; did you mean 'gain'?"
    )

    class Open(StaticController):
        # a constructor with **options takes any keyword: it is left as it is
        def __init__(self, model: Manipulator, **options: float) -> None:
            super().__init__(model)
            self.options = options

        def torque(self, t: float, q: Any, dq: Any, q_d: Any, dq_d: Any, ddq_d: Any) -> Any:
            return np.zeros(2)

    assert Open(arm, anything=1.0).options == {"anything": 1.0}


# -------------------------------------------------------------------------------------------
# IDC and SMC
# -------------------------------------------------------------------------------------------


def test_idc_defaults_are_the_documented_gains(arm: Manipulator) -> None:
    # docs/gains.md: IDC's defaults kp = 100, kv = 20 (the rule at ω = 10); ki = 0 is PD
    ctrl = InverseDynamicControl(arm)
    assert ctrl.kp.tolist() == [100.0, 100.0] and ctrl.kv.tolist() == [20.0, 20.0]
    assert ctrl.ki.tolist() == [0.0, 0.0]
    assert ctrl.facts().signal_units == {"error": "rad"}


def test_idc_integral_gain_below_one_enters_the_torque(arm: Manipulator) -> None:
    # τ = rnea(q, q̇, v), v = q̈_d + K_v ė + K_p e + K_i I, I_1 = T_s e_0 (eq 12-13)
    ts, kp, kv, ki = 1e-3, 80.0, 15.0, 0.5
    ctrl = InverseDynamicControl(arm, kp=kp, kv=kv, ki=ki)
    ctrl.reset(ts)
    q, dq = np.array([0.3, -0.4]), np.array([0.2, 0.1])
    q_d, dq_d, ddq_d = np.array([0.5, 0.1]), np.array([-0.1, 0.3]), np.array([0.7, -0.2])
    tau = ctrl(0.0, q, dq, q_d, dq_d, ddq_d)
    e = q_d - q
    v = ddq_d + kv * (dq_d - dq) + kp * e + ki * ts * e
    pm = arm.pinocchio_model
    want = pin.rnea(pm, pm.createData(), q, dq, v)
    np.testing.assert_allclose(tau, want, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(ctrl.state["error_integral"], ts * e, rtol=1e-15)


def test_smc_defaults_are_the_documented_rule_for_its_boundary_layer(arm: Manipulator) -> None:
    # docs/gains.md: λ = ω, a = ω M̂_jj, k = ω Φ_j M̂_jj with ω = 10 rad/s and
    # M̂_jj = 1/(M̂⁻¹)_jj at the neutral configuration (q = 0 lies inside the limits here)
    assert np.all(arm.joint_limits[:, 0] < 0) and np.all(arm.joint_limits[:, 1] > 0)
    m_jj = 1.0 / np.diag(np.linalg.inv(mass(arm, np.zeros(2))))
    ctrl = SlidingModeControl(arm, boundary_layer=0.5)
    np.testing.assert_allclose(ctrl.lam, [10.0, 10.0], rtol=0)
    np.testing.assert_allclose(ctrl.a, 10.0 * m_jj, rtol=1e-12)
    np.testing.assert_allclose(ctrl.k, 10.0 * 0.5 * m_jj, rtol=1e-12)


# -------------------------------------------------------------------------------------------
# FIDLC: the estimators' approximation report
# -------------------------------------------------------------------------------------------


def one_link(gravity: tuple[float, float, float]) -> Manipulator:
    """One revolute joint about the base z axis: N = G(q) only (no Coriolis term on one
    joint), zero when gravity is along z."""
    return from_dh(
        [DHLink(d=0.0, a=0.3, alpha=0.0)],
        [LinkInertial(1.0, com=(-0.15, 0.0, 0.0), inertia=(0.01, 0.01, 0.01))],
        gravity=gravity,
    )


def test_approximation_error_is_measured_on_1000_states_drawn_with_seed_12345(
    arm: Manipulator,
) -> None:
    # the documented defaults (1000 held-out states, seed 12345), each figure recomputed from
    # Pinocchio's N and the rule base's firing strengths at those states
    est = FuzzyNonlinearEstimator(arm, 3, q_range=RANGE, dq_range=RANGE).fit()
    got = est.approximation_error()
    assert set(got) == {"max_abs", "rms", "rms_of_N", "relative_rms", "seconds_per_call"}
    x = est.sample_states(1000, 12345)
    y = np.array([nle(arm, r[:2], r[2:]) for r in x])
    rb = est.rule_base
    err = rb.firing_strengths(x) @ rb.theta.reshape(rb.n_rules, -1) - y
    rms, ref = np.sqrt(np.mean(err**2)), np.sqrt(np.mean(y**2))
    assert got["max_abs"] == pytest.approx(np.max(np.abs(err)), rel=1e-9)
    assert got["rms"] == pytest.approx(rms, rel=1e-9)
    assert got["rms_of_N"] == pytest.approx(ref, rel=1e-12)
    assert got["relative_rms"] == pytest.approx(rms / ref, rel=1e-9)
    # the cost of one compiled evaluation: a positive time, far below a millisecond
    per_call = got["seconds_per_call"]
    assert isinstance(per_call, float) and 0.0 < per_call < 1e-3


def test_relative_error_is_nan_only_when_n_is_zero() -> None:
    # with gravity along the joint axis N ≡ 0: no ratio; with a weak sideways gravity the
    # RMS of N is below 1 N·m and the ratio is still reported
    ranges = {"q_range": [[-1.0, 1.0]], "dq_range": [[-1.0, 1.0]]}
    flat = FuzzyNonlinearEstimator(one_link((0.0, 0.0, -9.81)), 3, **ranges).fit()
    zero = flat.approximation_error(200, 1)
    assert zero["rms_of_N"] == 0.0 and zero["rms"] == 0.0 and np.isnan(zero["relative_rms"])
    weak = FuzzyNonlinearEstimator(one_link((0.5, 0.0, 0.0)), 3, **ranges).fit()
    got = weak.approximation_error(200, 1)
    assert 0.0 < got["rms_of_N"] < 1.0
    assert got["relative_rms"] == pytest.approx(got["rms"] / got["rms_of_N"], rel=1e-12)


# -------------------------------------------------------------------------------------------
# FIDLC: the grid estimator's options, a user's rule base, its size and its refusals
# -------------------------------------------------------------------------------------------


def test_grid_estimator_defaults_are_those_fidlc_documents(arm: Manipulator) -> None:
    # m = 5 (docs/fuzzy.md: 5^12 rules on the UR5 with the defaults), damping 0.2
    # (docs/conventions.md); FIDLC passes its own defaults on, so building the estimator
    # directly gives the same one
    est = FuzzyNonlinearEstimator(arm)
    assert est.sets_per_input == 5 and est.n_rules == 5**4 and est.damping == 0.2
    fidlc = inspect.signature(FuzzyInverseDynamicControl).parameters
    for name in ("sets_per_input", "n_samples", "seed", "damping"):
        assert getattr(est, name) == fidlc[name].default, name
    assert est.overlap == 0.5 and est.refined is False


def user_rule_base(n_inputs: int, n_out: int, value: float = 1.5) -> GridRuleBase:
    centers = [[-1.0, 0.0, 1.0]] * n_inputs
    return GridRuleBase(centers, [[0.6] * 3] * n_inputs, np.full((3**n_inputs, n_out), value))


def test_a_users_rule_base_replaces_the_fit(arm: Manipulator) -> None:
    rb = user_rule_base(4, 2)
    est = FuzzyNonlinearEstimator(arm, rule_base=rb)
    assert est.fitted and est.rule_base is rb and est.sets_per_input == 3
    assert est.fit() is est and est.rule_base is rb  # fitting keeps the user's rules
    np.testing.assert_allclose(est(np.zeros(2), np.zeros(2)), [1.5, 1.5], rtol=1e-12)


@pytest.mark.parametrize(
    ("rule_base", "error", "message"),
    [
        ("rules", InvalidTypeError, "rule_base must be a GridRuleBase, got str"),
        (
            user_rule_base(4, 3),
            InvalidParameterError,
            "rule_base must have 4 inputs (q, q̇) and 2 outputs, got 4 inputs and output shape (3,)",
        ),
        (
            user_rule_base(2, 2),
            InvalidParameterError,
            "rule_base must have 4 inputs (q, q̇) and 2 outputs, got 2 inputs and output shape (2,)",
        ),
    ],
)
def test_a_users_rule_base_of_the_wrong_kind_or_shape_is_refused(
    arm: Manipulator, rule_base: Any, error: type[Exception], message: str
) -> None:
    with pytest.raises(error, match=exactly(message)):
        FuzzyNonlinearEstimator(arm, rule_base=rule_base)


def test_fit_uses_the_overlap_given(arm: Manipulator) -> None:
    # neighbouring Gaussians cross at membership `overlap`: μ(midpoint) = exp(−(h/2δ)²)
    est = FuzzyNonlinearEstimator(arm, 3, q_range=RANGE, dq_range=RANGE, overlap=0.3).fit()
    c, w = est.rule_base.centers[0], est.rule_base.widths[0]
    mid = 0.5 * (c[0] + c[1])
    assert np.exp(-(((mid - c[0]) / w[0]) ** 2)) == pytest.approx(0.3, rel=1e-12)


def test_refinement_size_counts_its_samples_one_block_and_two_tables(arm: Manipulator) -> None:
    # samples x (2n) and their N̂ (n): 3n floats each; one block of 256 samples × 81 rules of
    # firing strengths; the refined table and its copy; evaluations: the grid's 81 + samples
    n_samples = 20_000
    est = FuzzyNonlinearEstimator(arm, 3, refine=True, n_samples=n_samples)
    grid = grid_fit_size(3, 4, 2)
    table = 81 * 2 * 8
    work = n_samples * 3 * 2 * 8 + 256 * 81 * 8 + 2 * table
    assert work > grid.work_bytes  # so the refinement's memory is what counts
    size = est.size()
    assert (size.n_rules, size.n_outputs, size.table_bytes) == (81, 2, table)
    assert size.work_bytes == work
    assert size.evaluations == 81 + n_samples


def _count_states(est: Any) -> list[int]:
    """Wrap the estimator's nominal-model call; the list gets the rows of every call."""
    rows: list[int] = []
    nominal = est._nominal

    def counted(x: np.ndarray) -> np.ndarray:
        rows.append(x.shape[0])
        return nominal(x)

    est._nominal = counted
    return rows


def test_the_fit_evaluates_n_at_as_many_states_as_its_size_says(arm: Manipulator) -> None:
    # grid: one evaluation per rule centre, then one per refinement sample
    est = FuzzyNonlinearEstimator(arm, 2, q_range=RANGE, dq_range=RANGE, refine=True, n_samples=40)
    rows = _count_states(est)
    est.fit()
    assert sum(rows) == est.size().evaluations == 2**4 + 40


@pytest.mark.parametrize(("m", "fits"), [(4, 3), (3, 2)])
def test_the_size_advice_names_a_grid_that_fits_exactly(
    arm: Manipulator, m: int, fits: int
) -> None:
    # max_bytes equal to the smaller grid's total: that grid fits (the limit is inclusive)
    limit = grid_fit_size(fits, 4, 2).total_bytes
    assert grid_fit_size(m, 4, 2).total_bytes > limit
    with pytest.raises(SizeLimitError) as info:
        FuzzyNonlinearEstimator(arm, m, max_bytes=limit)
    want = f"Use fewer sets_per_input (at most {fits}: {fits}^4 = {fits**4:,} rules), "
    assert want in str(info.value)


def refinement_case(arm: Manipulator, extra: int) -> tuple[FuzzyNonlinearEstimator, int]:
    """A refined m = 2 grid on 300 samples whose limit leaves room for 2·E·12 + ``extra``
    bytes of design matrix beside the fit's table and work (E: its kept entries)."""
    kw: dict[str, Any] = {"q_range": RANGE, "dq_range": RANGE, "refine": True, "n_samples": 300}
    probe = FuzzyNonlinearEstimator(arm, 2, **kw)
    plain = FuzzyNonlinearEstimator(arm, 2, q_range=RANGE, dq_range=RANGE).fit()
    z = plain.rule_base.firing_strengths(probe.sample_states(300, 0))
    entries = int(np.count_nonzero(z >= 1e-10))
    limit = probe.size().total_bytes + 2 * entries * 12 + extra
    return FuzzyNonlinearEstimator(arm, 2, max_bytes=limit, **kw), entries


def test_the_refinement_fits_when_its_matrix_and_copy_take_exactly_what_is_left(
    arm: Manipulator,
) -> None:
    est, _ = refinement_case(arm, 0)
    assert est.fit().fitted


def test_the_refinement_refusal_names_the_entries_the_samples_and_the_memory(
    arm: Manipulator,
) -> None:
    # one byte short: refused at the second block of 256 samples, after all 300
    est, entries = refinement_case(arm, -1)
    gib = f"{2 * entries * 12 / 2**30:.3g} GiB"
    message = (
        f"FuzzyNonlinearEstimator: the refinement's design matrix has more than {entries:,} "
        f"entries after 300 of 300 samples ({gib} with its copy), over what "
        f"max_bytes={est.max_bytes} leaves beside the table. Use fewer n_samples or "
        "sets_per_input, refine=False, or a larger max_bytes."
    )
    with pytest.raises(SizeLimitError, match=exactly(message)):
        est.fit()
    assert not est.fitted


# -------------------------------------------------------------------------------------------
# FIDLC: the decomposed estimator
# -------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"sets_per_input": 1}, "sets_per_input must be an integer >= 2, got 1"),
        ({"pairs_per_joint": -1}, "pairs_per_joint must be an integer >= 0, got -1"),
        ({"completions": 0}, "completions must be an integer >= 1, got 0"),
    ],
)
def test_decomposed_options_are_checked_by_name(
    arm: Manipulator, kwargs: dict[str, Any], message: str
) -> None:
    with pytest.raises(InvalidParameterError, match=exactly(message)):
        DecomposedNonlinearEstimator(arm, **kwargs)


def test_decomposed_size_advice_names_its_own_options(arm: Manipulator) -> None:
    with pytest.raises(SizeLimitError) as info:
        DecomposedNonlinearEstimator(arm, 3, max_bytes=1000)
    assert str(info.value).endswith(
        "(max_bytes=1000). Use fewer sets_per_input, pairs_per_joint or completions, or a "
        "larger max_bytes."
    )


def test_decomposed_fit_uses_its_completions_and_seed(arm: Manipulator) -> None:
    # evaluations S (1 + p m + p(p−1)/2 m²) with S = 8 completions, p = 4, m = 2: 8·33;
    # the fitted attributes are unset (None) until fit, then pairs_ and every pair's share
    kw: dict[str, Any] = {"q_range": RANGE, "dq_range": RANGE, "completions": 8}
    est = DecomposedNonlinearEstimator(arm, 2, **kw)
    assert est.pairs_ is None and est.pair_importance_ is None
    assert est.size().evaluations == 8 * 33
    rows = _count_states(est)
    est.fit()
    assert sum(rows) == 8 * 33
    assert est.pair_importance_ is not None
    assert sorted(est.pair_importance_) == [(i, k) for i in range(4) for k in range(i + 1, 4)]
    # other completions (another seed) give other averages
    again = DecomposedNonlinearEstimator(arm, 2, seed=0, **kw).fit()
    other = DecomposedNonlinearEstimator(arm, 2, seed=7, **kw).fit()
    x = est.sample_states(50, 3)
    np.testing.assert_array_equal(est.rule_base(x), again.rule_base(x))
    assert np.max(np.abs(np.asarray(other.rule_base(x)) - np.asarray(again.rule_base(x)))) > 1e-6


def test_decomposed_input_names(arm: Manipulator) -> None:
    est = DecomposedNonlinearEstimator(arm, 2)
    assert [est.input_name(i) for i in range(4)] == ["q1", "q2", "dq1", "dq2"]
    with pytest.raises(InvalidParameterError, match=exactly("index must be < 4, got 4")):
        est.input_name(4)
    with pytest.raises(
        InvalidParameterError, match=exactly("index must be an integer >= 0, got -1")
    ):
        est.input_name(-1)
    with pytest.raises(
        InvalidTypeError, match=exactly("index must be an integer >= 0, got 1.0 of type float")
    ):
        est.input_name(1.0)  # type: ignore[arg-type]


def test_fidlc_reports_the_grid_options_of_a_decomposed_estimator_as_its_defaults(
    arm: Manipulator,
) -> None:
    # an option of the other kind is reported as the constructor's default
    p = make_controller("fidlc", arm, sets_per_input=2, estimator="decomposed").parameters()
    assert p["refine"] is False and p["damping"] == 0.2 and p["n_samples"] == 4000


def test_the_advice_for_a_refined_grid_names_fewer_sets_than_asked(arm: Manipulator) -> None:
    # here the refinement's samples, not the grid, pass the limit: a grid of 4 sets would fit,
    # but the advice is for fewer sets than the 3 asked
    limit = grid_fit_size(4, 4, 2).total_bytes
    with pytest.raises(SizeLimitError) as info:
        FuzzyNonlinearEstimator(arm, 3, refine=True, n_samples=100_000, max_bytes=limit)
    assert "Use fewer sets_per_input (at most 2: 2^4 = 16 rules), " in str(info.value)


def test_the_estimators_keep_copies_of_the_ranges_given(arm: Manipulator) -> None:
    # the ranges are checked when the estimator is built; a later change to the caller's
    # array must not reach it
    q_range, dq_range = np.array(RANGE), np.array(RANGE)
    est = FuzzyNonlinearEstimator(arm, 3, q_range=q_range, dq_range=dq_range)
    q_range[0, 0], dq_range[1, 1] = 5.0, -5.0
    assert est.q_range.tolist() == RANGE and est.dq_range.tolist() == RANGE


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"model": "arm"}, InvalidTypeError, "model must be a Manipulator, got str"),
        ({"max_bytes": 0}, InvalidParameterError, "max_bytes must be an integer >= 1, got 0"),
    ],
)
def test_the_estimators_check_model_and_max_bytes_by_name(
    arm: Manipulator, kwargs: dict[str, Any], error: type[Exception], message: str
) -> None:
    args: dict[str, Any] = {"model": arm, "sets_per_input": 2, **kwargs}
    for kind in (FuzzyNonlinearEstimator, DecomposedNonlinearEstimator):
        with pytest.raises(error, match=exactly(message)):
            kind(**args)


def test_fidlc_defaults_and_the_options_it_passes_to_its_estimator(arm: Manipulator) -> None:
    # kp, kv "as in IDC" (docs/gains.md: 100 and 20); the grid estimator it builds is the
    # estimator's own default one; max_bytes and seed reach whichever estimator it builds
    ctrl = FuzzyInverseDynamicControl(arm, sets_per_input=2)
    assert ctrl.kp.tolist() == [100.0, 100.0] and ctrl.kv.tolist() == [20.0, 20.0]
    est, own = ctrl.estimator, FuzzyNonlinearEstimator(arm, 2)
    for name in ("n_samples", "seed", "damping", "overlap", "refined", "max_bytes"):
        assert getattr(est, name) == getattr(own, name), name
    assert est.n_samples == 4000 and est.damping == 0.2  # docs/conventions.md: damping 0.2
    with pytest.raises(SizeLimitError, match=r"\(max_bytes=1000\)"):
        FuzzyInverseDynamicControl(arm, sets_per_input=2, max_bytes=1000)
    dec = FuzzyInverseDynamicControl(
        arm, sets_per_input=2, estimator="decomposed", seed=7, max_bytes=2**25
    )
    assert dec.estimator.seed == 7 and dec.estimator.max_bytes == 2**25
    grid = FuzzyInverseDynamicControl(arm, sets_per_input=2, seed=3, max_bytes=2**25)
    assert grid.estimator.seed == 3 and grid.estimator.max_bytes == 2**25


def test_fidlc_refuses_an_estimator_of_another_type(arm: Manipulator) -> None:
    message = (
        "estimator must be 'grid', 'decomposed', a FuzzyNonlinearEstimator or a "
        "DecomposedNonlinearEstimator, got 3"
    )
    with pytest.raises(InvalidTypeError, match=exactly(message)):
        FuzzyInverseDynamicControl(arm, estimator=3)  # type: ignore[arg-type]
