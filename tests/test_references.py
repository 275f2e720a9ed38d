"""Tests of armcontrol.references: endpoints, derivatives against finite differences,
scalar-versus-vector evaluation and argument validation."""

from __future__ import annotations

import numpy as np
import pytest

from armcontrol.errors import InvalidParameterError, InvalidTypeError
from armcontrol.references import Quintic, Ramp, Reference, Sinusoid, Step

START = np.array([0.2, -1.0, 0.5])
GOAL = np.array([1.2, 0.5, 0.5])  # joint 3 does not move
D = GOAL - START

#: Central-difference step for q̇_d and q̈_d checks: truncation h²|q⁽³⁾|/6 ≲ 1e-12 for these
#: trajectories, rounding eps·|q|/h ≈ 1e-10 for q̇ and eps·|q|/h² ≈ 1e-4 for q̈ with the same h;
#: so q̈ is checked by differencing q̇ (rounding eps·|q̇|/h ≈ 1e-10).
H = 1e-6
TOL = 1e-6


def fd_check(ref: Reference, times: np.ndarray) -> None:
    """q̇_d ≈ dq_d/dt and q̈_d ≈ dq̇_d/dt by central differences at ``times``."""
    q_p, dq_p, _ = ref.evaluate(times + H)
    q_m, dq_m, _ = ref.evaluate(times - H)
    _, dq, ddq = ref.evaluate(times)
    np.testing.assert_allclose(dq, (q_p - q_m) / (2 * H), rtol=0, atol=TOL)
    np.testing.assert_allclose(ddq, (dq_p - dq_m) / (2 * H), rtol=0, atol=TOL)


def scalar_vector_check(ref: Reference, times: np.ndarray) -> None:
    vec = ref.evaluate(times)
    for k, t in enumerate(times):
        one = ref.evaluate(float(t))
        for a, b in zip(one, vec, strict=True):
            assert a.shape == (ref.n_joints,)
            np.testing.assert_allclose(a, b[k], rtol=1e-15, atol=1e-15)
    for b in vec:
        assert b.shape == (times.size, ref.n_joints)


def away_from(corners: list[float], t0: float, t1: float, count: int, seed: int) -> np.ndarray:
    """Random times in [t0, t1] at least 1e-3 s from every corner."""
    rng = np.random.default_rng(seed)
    t = rng.uniform(t0, t1, 4 * count)
    keep = np.all(np.abs(t[:, None] - np.array(corners)[None, :]) > 1e-3, axis=1)
    return t[keep][:count]


# --------------------------------------------------------------------------------------------
# Ramp
# --------------------------------------------------------------------------------------------


def test_ramp_no_blend_endpoints_and_slope():
    ref = Ramp(START, GOAL, duration=2.0, t_start=0.5)
    q, dq, ddq = ref.evaluate(np.array([0.0, 0.5, 2.5, 4.0]))
    np.testing.assert_array_equal(q[0], START)
    np.testing.assert_array_equal(q[1], START)
    np.testing.assert_allclose(q[2], GOAL, rtol=0, atol=1e-15)
    np.testing.assert_allclose(q[3], GOAL, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(dq, 0.0)  # at and outside the corners
    np.testing.assert_array_equal(ddq, 0.0)
    qm, dqm, ddqm = ref.evaluate(1.5)  # middle of the ramp
    np.testing.assert_allclose(qm, 0.5 * (START + GOAL), atol=1e-15)
    np.testing.assert_allclose(dqm, D / 2.0, atol=1e-15)
    np.testing.assert_array_equal(ddqm, 0.0)  # the corners' Diracs are dropped (paper)
    assert ref.n_joints == 3


def test_ramp_no_blend_derivatives_and_scalar():
    ref = Ramp(START, GOAL, duration=2.0, t_start=0.5)
    times = away_from([0.5, 2.5], 0.0, 3.5, 40, seed=1)
    fd_check(ref, times)
    scalar_vector_check(ref, times)


def test_ramp_blend_endpoints_continuity_and_levels():
    T, b, t0 = 2.0, 0.4, 0.5
    ref = Ramp(START, GOAL, duration=T, t_start=t0, blend=b)
    q, dq, ddq = ref.evaluate(np.array([t0, t0 + T, t0 + T + 1.0]))
    np.testing.assert_allclose(q[0], START, atol=1e-15)
    np.testing.assert_allclose(q[1], GOAL, atol=1e-15)
    np.testing.assert_allclose(q[2], GOAL, atol=1e-15)
    np.testing.assert_array_equal(dq, 0.0)
    np.testing.assert_array_equal(ddq, 0.0)
    np.testing.assert_allclose(ref.evaluate(t0 + T / 2)[0], 0.5 * (START + GOAL), atol=1e-15)
    # cruise speed d/(T − b), blend acceleration ± d/(b (T − b))
    v, a = D / (T - b), D / (b * (T - b))
    np.testing.assert_allclose(ref.evaluate(t0 + T / 2)[1], v, atol=1e-14)
    np.testing.assert_allclose(ref.evaluate(t0 + b / 2)[2], a, atol=1e-12)
    np.testing.assert_allclose(ref.evaluate(t0 + T - b / 2)[2], -a, atol=1e-12)
    np.testing.assert_array_equal(ref.evaluate(t0 + T / 2)[2], 0.0)
    # q̇_d continuous at all four corners (jump ≤ |a|·2δ), q_d continuous
    delta = 1e-9
    for corner in (t0, t0 + b, t0 + T - b, t0 + T):
        lo, hi = ref.evaluate(np.array([corner - delta, corner + delta]))[:2]
        np.testing.assert_allclose(lo[0], lo[1], atol=1e-8)
        np.testing.assert_allclose(hi[0], hi[1], atol=3 * np.abs(a).max() * delta)


def test_ramp_blend_derivatives_and_scalar():
    T, b, t0 = 2.0, 0.4, 0.5
    ref = Ramp(START, GOAL, duration=T, t_start=t0, blend=b)
    times = away_from([t0, t0 + b, t0 + T - b, t0 + T], 0.0, 3.5, 60, seed=2)
    fd_check(ref, times)
    scalar_vector_check(ref, times)


def test_ramp_full_blend_is_bang_bang():
    """blend = duration / 2 is allowed: accelerate then decelerate, no cruise."""
    ref = Ramp(START, GOAL, duration=1.0, blend=0.5)
    np.testing.assert_allclose(ref.evaluate(0.5)[0], 0.5 * (START + GOAL), atol=1e-15)
    np.testing.assert_allclose(ref.evaluate(1.0)[0], GOAL, atol=1e-15)
    fd_check(ref, away_from([0.0, 0.5, 1.0], 0.0, 1.5, 30, seed=3))


# --------------------------------------------------------------------------------------------
# Step, Quintic, Sinusoid
# --------------------------------------------------------------------------------------------


def test_step():
    ref = Step(START, GOAL, t_step=0.3)
    q, dq, ddq = ref.evaluate(np.array([0.0, 0.2999, 0.3, 1.0]))
    np.testing.assert_array_equal(q, [START, START, GOAL, GOAL])
    np.testing.assert_array_equal(dq, 0.0)
    np.testing.assert_array_equal(ddq, 0.0)
    times = away_from([0.3], 0.0, 1.0, 20, seed=4)
    fd_check(ref, times)
    scalar_vector_check(ref, times)
    # start == goal at t = 0: a constant reference
    const = Step(GOAL, GOAL)
    np.testing.assert_array_equal(const.evaluate(np.linspace(0, 1, 5))[0], np.tile(GOAL, (5, 1)))


def test_quintic_endpoints_and_shape():
    T, t0 = 1.5, 0.2
    ref = Quintic(START, GOAL, duration=T, t_start=t0)
    q, dq, ddq = ref.evaluate(np.array([0.0, t0, t0 + T, 5.0]))
    np.testing.assert_allclose(q, [START, START, GOAL, GOAL], atol=1e-15)
    np.testing.assert_allclose(dq, 0.0, atol=1e-15)
    np.testing.assert_allclose(ddq, 0.0, atol=1e-15)
    qm, dqm, ddqm = ref.evaluate(t0 + T / 2)
    np.testing.assert_allclose(qm, 0.5 * (START + GOAL), atol=1e-15)
    np.testing.assert_allclose(dqm, 15.0 / 8.0 * D / T, atol=1e-14)  # peak speed of 10-15-6
    np.testing.assert_allclose(ddqm, 0.0, atol=1e-14)


def test_quintic_derivatives_and_scalar():
    ref = Quintic(START, GOAL, duration=1.5, t_start=0.2)
    times = away_from([0.2, 1.7], 0.0, 2.5, 40, seed=5)
    fd_check(ref, times)
    scalar_vector_check(ref, times)


def test_sinusoid():
    off, amp, f, ph = np.array([0.1, -0.2]), np.array([0.5, 0.3]), np.array([0.5, 2.0]), 0.7
    ref = Sinusoid(off, amp, f, ph)
    np.testing.assert_allclose(ref.evaluate(0.0)[0], ref.start, atol=1e-15)
    np.testing.assert_allclose(ref.start, off + amp * np.sin(ph), atol=1e-15)
    np.testing.assert_array_equal(ref.goal, off)
    q, dq, ddq = ref.evaluate(0.0)
    np.testing.assert_allclose(dq, amp * 2 * np.pi * f * np.cos(ph), atol=1e-14)
    # q̈ = −ω² (q − offset), and periodic with period 1/f (per joint)
    t = np.linspace(0.0, 3.0, 31)
    q, dq, ddq = ref.evaluate(t)
    np.testing.assert_allclose(ddq, -((2 * np.pi * f) ** 2) * (q - off), atol=1e-12)
    q_later = ref.evaluate(t + 2.0)[0]  # 2 s is a whole number of periods of both joints
    np.testing.assert_allclose(q_later, q, atol=1e-12)
    times = np.random.default_rng(6).uniform(0.0, 3.0, 40)
    fd_check(ref, times)
    scalar_vector_check(ref, times)
    # frequency 0 is a constant
    const = Sinusoid([0.0], [1.0], [0.0], np.pi / 2)
    np.testing.assert_allclose(const.evaluate(np.linspace(0, 1, 4))[0], 1.0, atol=1e-15)


# --------------------------------------------------------------------------------------------
# validation
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("make", "name"),
    [
        (lambda: Ramp([0, 0], [1, 1, 1]), "goal"),
        (lambda: Ramp([0, np.nan], [1, 1]), "start"),
        (lambda: Ramp([[0, 0]], [1, 1]), "start"),
        (lambda: Ramp([0], [1], duration=0.0), "duration"),
        (lambda: Ramp([0], [1], duration=-1.0), "duration"),
        (lambda: Ramp([0], [1], duration=np.inf), "duration"),
        (lambda: Ramp([0], [1], t_start=-0.1), "t_start"),
        (lambda: Ramp([0], [1], blend=-0.1), "blend"),
        (lambda: Ramp([0], [1], duration=1.0, blend=0.6), "blend"),
        (lambda: Ramp([0], [1], blend=np.nan), "blend"),
        (lambda: Step([0, 0], [1]), "goal"),
        (lambda: Step([0], [1], t_step=-1.0), "t_step"),
        (lambda: Quintic([0], [1], duration=0.0), "duration"),
        (lambda: Quintic([0], [1], duration=np.nan), "duration"),
        (lambda: Quintic([0], [1], t_start=-2.0), "t_start"),
        (lambda: Quintic([0], [np.inf]), "goal"),
        (lambda: Sinusoid([0, 0], [1, 1], [-1, 1]), "frequency"),
        (lambda: Sinusoid([0, 0], [1, 1, 1], [1, 1]), "amplitude"),
        (lambda: Sinusoid([0, 0], [1, 1], [1, 1], [0, 0, 0]), "phase"),
        (lambda: Sinusoid([0, np.nan], [1, 1], [1, 1]), "offset"),
    ],
)
def test_bad_arguments(make, name):
    with pytest.raises(InvalidParameterError, match=name):
        make()


@pytest.mark.parametrize(
    ("make", "name"),
    [
        (lambda: Step(["a"], [1]), "start"),
        (lambda: Ramp([0], [True]), "goal"),
        (lambda: Quintic([0], [1], duration="2"), "duration"),
    ],
)
def test_wrong_types_are_type_errors(make, name):
    with pytest.raises(InvalidTypeError, match=name):
        make()


@pytest.mark.parametrize("t", [np.nan, np.inf, [0.0, np.nan], [[0.0, 1.0]]])
def test_bad_time(t):
    with pytest.raises(InvalidParameterError, match="t must"):
        Quintic([0], [1]).evaluate(t)


def test_references_are_frozen():
    ref = Ramp(START, GOAL)
    with pytest.raises(AttributeError):
        ref.duration = 3.0  # type: ignore[misc]


def test_make_reference_builds_every_kind_and_names_a_bad_one() -> None:
    from armcontrol.references import REFERENCES, make_reference

    start, goal = np.zeros(2), np.array([0.5, -0.2])
    for kind, cls in REFERENCES.items():
        ref = make_reference(kind, start, goal, move_time=1.5, t_start=0.2, frequency=0.3)
        assert isinstance(ref, cls)
        q, _, _ = ref.evaluate(0.0 if kind == "sinusoid" else 5.0)
        if kind != "sinusoid":
            np.testing.assert_array_equal(q, goal)  # the move is over by t = 5 s
    sine = make_reference("sinusoid", start, goal, frequency=0.3, t_start=0.2)
    np.testing.assert_allclose(sine.evaluate(0.2)[0], start, atol=1e-15)  # shifted by t_start
    with pytest.raises(InvalidParameterError, match="kind must be one of"):
        make_reference("spline", start, goal)
