"""Details of the gain rules: full argument messages, exact boundaries and the by-hand rules."""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import armcontrol as ac
from armcontrol.controllers import joint_inertia, suggest_gains
from armcontrol.controllers.gains import basis_energy, neutral_configuration
from armcontrol.errors import InvalidParameterError, InvalidTypeError
from armcontrol.references import Sinusoid


def _exact(message: str) -> str:
    return f"^{re.escape(message)}$"


def _effective(arm: ac.models.Manipulator, q: np.ndarray) -> np.ndarray:
    """1/(M⁻¹)_jj at q, straight from the model's mass matrix."""
    return 1.0 / np.diag(np.linalg.inv(arm.mass_matrix(q)))


class _Held:
    """A reference with evaluate() only (no end time, no frequency) holding q_d = q."""

    def __init__(self, q: list[float]) -> None:
        self.q = np.asarray(q, dtype=float)

    def evaluate(self, t: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        q = np.tile(self.q, (t.size, 1))
        return q, np.zeros_like(q), np.zeros_like(q)


class _Shaped:
    """A reference whose q_d has a given shape per sample (to test the joint-count check)."""

    def __init__(self, per_sample: tuple[int, ...]) -> None:
        self.per_sample = per_sample
        self.end_time = 0.05

    def evaluate(self, t: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        q = np.zeros((t.size, *self.per_sample))
        return q, q, q


# --------------------------------------------------------------------------------------------
# neutral configuration
# --------------------------------------------------------------------------------------------


def test_a_limit_at_zero_keeps_the_joint_at_zero() -> None:
    # 0 inside the closed interval [low, high] is kept, also when it is an end of it
    arm = ac.models.puma560_3dof()
    edged = ac.models.Manipulator(
        arm.pinocchio_model, joint_limits=[[0.0, 1.0], [-1.0, 0.0], [0.2, 0.4]]
    )
    q = neutral_configuration(edged)
    assert q[0] == 0.0 and q[1] == 0.0
    assert q[2] == pytest.approx(0.3, abs=1e-15)


# --------------------------------------------------------------------------------------------
# full messages of the argument checks
# --------------------------------------------------------------------------------------------


_NOT_A_MODEL = "model must be a Manipulator, got NoneType"


@pytest.mark.parametrize(
    "call",
    [
        lambda: neutral_configuration(None),  # type: ignore[arg-type]
        lambda: joint_inertia(None),  # type: ignore[arg-type]
        lambda: suggest_gains("smc", None),  # type: ignore[arg-type]
    ],
    ids=["neutral_configuration", "joint_inertia", "suggest_gains"],
)
def test_a_missing_model_is_named_in_full(call: Callable[[], Any]) -> None:
    with pytest.raises(InvalidTypeError, match=_exact(_NOT_A_MODEL)):
        call()


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (
            lambda m: joint_inertia(m, object()),
            "reference must have evaluate(t) -> (q_d, dq_d, ddq_d), e.g. a "
            "armcontrol.references.Ramp, got object",
        ),
        (
            lambda m: joint_inertia(m, _Held([0.0] * 3), duration=1.0, step=0.0),
            "step must be finite and > 0, got 0.0",
        ),
        (
            lambda m: joint_inertia(m, _Held([0.0] * 3)),
            "duration is needed for a _Held, which has no end time: give the horizon to "
            "average the joint inertia over (s)",
        ),
        (
            lambda m: joint_inertia(m, _Shaped((2,))),
            "reference has 2 joints, the model 3",
        ),
        (
            # one array per sample instead of one row: the last axis is what is counted
            lambda m: joint_inertia(m, _Shaped((3, 2))),
            "reference has 2 joints, the model 3",
        ),
        (
            lambda m: suggest_gains("smc", m, bandwidth=0.0),
            "bandwidth must be finite and > 0, got 0.0",
        ),
        (
            lambda m: suggest_gains("smc", m, inertia=[1.0, 0.0, 1.0]),
            "inertia must be > 0 per joint, got [1.0, 0.0, 1.0]",
        ),
        (
            # finite as well as positive: an infinite inertia is not a gain rule's input
            lambda m: suggest_gains("smc", m, inertia=[1.0, np.inf, 1.0]),
            "inertia must be > 0 per joint, got [1.0, inf, 1.0]",
        ),
        (
            lambda m: suggest_gains("smc", m, inertia=[[1.0, 1.0, 1.0]]),
            "inertia must be a scalar or have shape (3,), got shape (1, 3)",
        ),
        (
            lambda m: suggest_gains("smc", m, inertia=[1.0, 1.0]),
            "inertia must be a scalar or have shape (3,), got shape (2,)",
        ),
        (
            lambda m: suggest_gains("smc", m, boundary_layer=0.0),
            "boundary_layer must be > 0 per joint, got [0.0, 0.0, 0.0]",
        ),
        (
            lambda m: suggest_gains("aidlc", m, s_range=[1.0, -1.0, 1.0]),
            "s_range must be > 0 per joint, got [1.0, -1.0, 1.0]",
        ),
        (
            lambda m: suggest_gains("fidlc", m, integral=True),
            "integral applies to 'idc' only, not 'fidlc'",
        ),
    ],
)
def test_bad_values_are_named_in_full(call: Callable[[Any], Any], message: str) -> None:
    with pytest.raises(InvalidParameterError, match=_exact(message)):
        call(ac.models.puma560_3dof())


@pytest.mark.parametrize(
    ("controller", "keyword", "value"),
    [
        ("smc", "inertia", [1.0, None, 1.0]),
        ("aidlc", "inertia", "1.0"),
        ("smc", "boundary_layer", None),
        ("aidlc", "s_range", True),
    ],
)
def test_a_per_joint_value_that_is_not_a_number_is_a_type_error(
    controller: str, keyword: str, value: Any
) -> None:
    # a missing entry or a string is a wrong type, not a value read as nan or parsed
    with pytest.raises(InvalidTypeError, match=f"^{keyword} must be a number or an array of"):
        suggest_gains(controller, ac.models.puma560_3dof(), **{keyword: value})


@pytest.mark.parametrize(
    ("name", "hint"),
    [
        ("idcc", "; did you mean 'idc' or 'fidlc' or 'aidlc'?"),
        ("smcc", "; did you mean 'smc'?"),
        ("fidl", "; did you mean 'fidlc' or 'aidlc'?"),
        ("lqr", ""),
    ],
)
def test_an_unknown_controller_lists_the_closest_names(name: str, hint: str) -> None:
    message = f"controller must be one of 'idc', 'smc', 'fidlc', 'aidlc', got {name!r}{hint}"
    with pytest.raises(InvalidParameterError, match=_exact(message)):
        suggest_gains(name, ac.models.two_link_arm())


def test_a_reference_without_end_time_or_frequency_asks_for_the_duration() -> None:
    class Wave(_Held):
        end_time = None
        frequency = None

    arm = ac.models.puma560_3dof()
    message = (
        "duration is needed for a Wave, which has no end time: give the horizon to "
        "average the joint inertia over (s)"
    )
    with pytest.raises(InvalidParameterError, match=_exact(message)):
        joint_inertia(arm, Wave([0.0] * 3))


# --------------------------------------------------------------------------------------------
# the rules
# --------------------------------------------------------------------------------------------


def test_fidlc_gets_the_idc_pd_rule() -> None:
    # FIDLC's error is IDC's: kp = ω², kv = 2ω, (s + ω)²
    w = 7.0
    gains = suggest_gains("fidlc", ac.models.puma560_3dof(), bandwidth=w)
    assert sorted(gains) == ["kp", "kv"]
    np.testing.assert_allclose(np.roots([1.0, gains["kv"][0], gains["kp"][0]]), [-w, -w])
    np.testing.assert_array_equal(gains["kp"], [49.0] * 3)
    np.testing.assert_array_equal(gains["kv"], [14.0] * 3)


def test_a_given_inertia_is_used_as_is() -> None:
    w = 4.0
    m = [1.0, 2.0, 0.5]
    smc = suggest_gains("smc", ac.models.puma560_3dof(), bandwidth=w, inertia=m)
    np.testing.assert_allclose(smc["a"], [4.0, 8.0, 2.0])
    np.testing.assert_allclose(smc["k"], [0.8, 1.6, 0.4])  # ω Φ M̂_jj with Φ = 0.2


def test_the_duration_of_the_average_reaches_the_inertia() -> None:
    # half a second of a 2 s sinusoid is not its full period: the average differs
    arm = ac.models.puma560_3dof()
    wave = Sinusoid([0.0, 0.0, 0.0], [0.8, 0.8, 0.8], frequency=0.5)
    t = np.arange(0.0, 0.5 + 0.005, 0.01)
    q_d = wave.evaluate(t)[0]
    by_hand = np.mean([_effective(arm, q) for q in q_d], axis=0)
    full = np.mean(
        [_effective(arm, q) for q in wave.evaluate(np.arange(0.0, 2.005, 0.01))[0]], axis=0
    )
    assert not np.allclose(by_hand, full, rtol=1e-3)
    gains = suggest_gains("smc", arm, wave, bandwidth=3.0, duration=0.5)
    np.testing.assert_allclose(gains["a"], 3.0 * by_hand, rtol=1e-12)


def test_a_reference_with_evaluate_only_is_averaged_over_the_given_duration() -> None:
    arm = ac.models.puma560_3dof()
    q = [0.3, -0.7, 1.1]
    np.testing.assert_allclose(
        joint_inertia(arm, _Held(q), duration=0.1), _effective(arm, np.array(q)), rtol=1e-12
    )


def _normalized(s: float, centers: np.ndarray, sigma: float) -> np.ndarray:
    mu = np.exp(-(((s - centers) / sigma) ** 2))
    return mu / mu.sum()


@pytest.mark.parametrize(("n_sets", "overlap"), [(7, 0.5), (4, 0.3), (2, 0.8)])
def test_the_basis_energies_are_those_of_the_normalized_gaussians(
    n_sets: int, overlap: float
) -> None:
    """c = Σ ζ_i(0)² and d = Σ ζ_i'(0)² from the sets built by hand: centres evenly over
    [−r, r], widths σ with neighbours crossing at ``overlap`` half-way, exp(−(h/2σ)²) = overlap,
    and ζ' by a central difference."""
    ranges = [0.5, 1.0, 3.0]
    c, d = basis_energy(n_sets, overlap, ranges)
    for j, r in enumerate(ranges):
        centers = np.linspace(-r, r, n_sets)
        h = 2 * r / (n_sets - 1)
        sigma = h / (2 * np.sqrt(-np.log(overlap)))
        zeta = _normalized(0.0, centers, sigma)
        eps = 1e-6 * r
        dzeta = (_normalized(eps, centers, sigma) - _normalized(-eps, centers, sigma)) / (2 * eps)
        assert c[j] == pytest.approx(np.sum(zeta**2), rel=1e-12)
        assert d[j] == pytest.approx(np.sum(dzeta**2), rel=1e-6)
    # c does not depend on the width of the range, d scales as 1/r²
    np.testing.assert_allclose(c, c[0], rtol=1e-12)
    np.testing.assert_allclose(d * np.square(ranges), d[0] * ranges[0] ** 2, rtol=1e-9)


@pytest.mark.parametrize(
    "s_range, error, message",
    [
        ("1.0", InvalidTypeError, "s_range must be a number or an array of numbers"),
        (True, InvalidTypeError, "s_range must be a number or an array of numbers"),
        (
            0.0,
            InvalidParameterError,
            "s_range must be a number or a 1-D array of finite numbers > 0",
        ),
        ([1.0, -1.0], InvalidParameterError, "s_range must be a number or a 1-D array"),
        (float("nan"), InvalidParameterError, "s_range must be a number or a 1-D array"),
        ([[1.0]], InvalidParameterError, "s_range must be a number or a 1-D array"),
    ],
)
def test_basis_energy_takes_only_positive_numbers_as_ranges(
    s_range: object, error: type[Exception], message: str
) -> None:
    """The half-width of the S interval is a number > 0 (per joint): a string or a boolean is
    not read as one, and a range of zero, of either sign or not finite has no basis."""
    with pytest.raises(error, match=re.escape(message)):
        basis_energy(7, 0.5, s_range)  # type: ignore[arg-type]
