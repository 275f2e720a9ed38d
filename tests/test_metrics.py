"""Tests of armcontrol.metrics against closed forms.

Tolerances are stated next to each check. ``DT`` is the grid step of the step-response grids;
the linear interpolation used by the rise/settling metrics makes their error far below one step,
but the contract (and the check) is "within a grid step".
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import pytest
from scipy.optimize import brentq

from armcontrol.errors import InvalidParameterError, InvalidTypeError
from armcontrol.metrics import (
    JOINT_METRICS,
    METRIC_DEFINITIONS,
    METRIC_UNITS,
    Metrics,
    compute_metrics,
    iae,
    ise,
    itae,
    overshoot,
    peak_torque,
    rise_time,
    rms,
    settling_time,
    steady_state_error,
    torque_rms,
    total_variation,
)
from armcontrol.simulation.result import SimulationResult

DT = 1e-3

# --------------------------------------------------------------------------------------------
# second-order underdamped step response, zeta = 0.5, wn = 2
# --------------------------------------------------------------------------------------------

ZETA = 0.5
WN = 2.0
WD = WN * math.sqrt(1.0 - ZETA**2)
SIGMA = ZETA * WN


def second_order(t: Any) -> Any:
    """Exact unit-step response of wn² / (s² + 2 zeta wn s + wn²)."""
    c = ZETA / math.sqrt(1.0 - ZETA**2)
    return 1.0 - np.exp(-SIGMA * t) * (np.cos(WD * t) + c * np.sin(WD * t))


@pytest.fixture(scope="module")
def step2() -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(0.0, 15.0 + DT / 2, DT)
    return t, np.asarray(second_order(t))


def test_second_order_overshoot(step2: tuple[np.ndarray, np.ndarray]) -> None:
    t, y = step2
    expected = 100.0 * math.exp(-math.pi * ZETA / math.sqrt(1.0 - ZETA**2))
    assert expected == pytest.approx(16.30, abs=5e-3)
    # sampled peak: error O(dt²) ~ 1e-7 relative; required 1e-3 relative
    assert overshoot(t, y, 1.0) == pytest.approx(expected, rel=1e-3)


def test_second_order_rise_time(step2: tuple[np.ndarray, np.ndarray]) -> None:
    t, y = step2
    t_peak = math.pi / WD  # y is increasing on (0, t_peak): unique first crossings there
    t10 = brentq(lambda s: second_order(s) - 0.1, 0.0, t_peak, xtol=1e-14)
    t90 = brentq(lambda s: second_order(s) - 0.9, 0.0, t_peak, xtol=1e-14)
    assert abs(rise_time(t, y, 1.0) - (t90 - t10)) < DT


def test_second_order_settling_time(step2: tuple[np.ndarray, np.ndarray]) -> None:
    t, y = step2
    band = 0.02
    # The extrema of y - 1 are at t_k = k pi / wd with |y(t_k) - 1| = exp(-sigma t_k), and y - 1
    # is monotone between consecutive extrema. The last exit from the band therefore lies in
    # [t_k, t_{k+1}] for the last k whose extremum is outside the band, and is unique there.
    k = math.floor(math.log(1.0 / band) * WD / (SIGMA * math.pi))
    t_k, t_k1 = k * math.pi / WD, (k + 1) * math.pi / WD
    assert math.exp(-SIGMA * t_k) > band > math.exp(-SIGMA * t_k1)
    t_s = brentq(lambda s: abs(second_order(s) - 1.0) - band, t_k, t_k1, xtol=1e-14)
    assert t_s == pytest.approx(4.038, abs=1e-3)
    assert abs(settling_time(t, y, 1.0, band=band) - t_s) < DT


# --------------------------------------------------------------------------------------------
# first-order response
# --------------------------------------------------------------------------------------------


def test_first_order_response() -> None:
    tc = 0.7
    t = np.arange(0.0, 10.0 + DT / 2, DT)
    y = 1.0 - np.exp(-t / tc)
    assert abs(rise_time(t, y, 1.0) - tc * math.log(9.0)) < DT
    assert overshoot(t, y, 1.0) == 0.0
    assert abs(settling_time(t, y, 1.0) - tc * math.log(50.0)) < DT
    # 5 % band: T ln 20
    assert abs(settling_time(t, y, 1.0, band=0.05) - tc * math.log(20.0)) < DT


def test_settling_time_measured_from_first_sample() -> None:
    tc = 0.7
    t0 = 3.0
    t = np.arange(0.0, 10.0 + DT / 2, DT)
    y = 1.0 - np.exp(-t / tc)
    assert abs(settling_time(t + t0, y, 1.0) - tc * math.log(50.0)) < DT


def test_negative_move_mirrors_positive(step2: tuple[np.ndarray, np.ndarray]) -> None:
    t, y = step2
    start, size = 2.0, 3.0
    pos = start + size * y
    neg = start - size * y  # mirror image about start
    assert overshoot(t, neg, start - size) == pytest.approx(overshoot(t, pos, start + size), 1e-12)
    assert overshoot(t, neg, start - size) == pytest.approx(overshoot(t, y, 1.0), rel=1e-9)
    assert rise_time(t, neg, start - size) == pytest.approx(rise_time(t, pos, start + size), 1e-9)
    assert settling_time(t, neg, start - size) == pytest.approx(
        settling_time(t, pos, start + size), rel=1e-9
    )


def test_step_metric_special_cases() -> None:
    t = np.linspace(0.0, 1.0, 11)
    y = np.linspace(0.0, 0.5, 11)
    # zero-size move: undefined
    assert math.isnan(overshoot(t, y, 0.0))
    assert math.isnan(rise_time(t, y, 0.0))
    assert math.isnan(settling_time(t, y, 0.0))
    assert math.isnan(overshoot(t, y, 0.3, start=0.3))
    # 90 % never reached, last sample outside the band
    assert math.isnan(rise_time(t, y, 1.0))
    assert math.isnan(settling_time(t, y, 1.0))
    # always inside the band (explicit start far away): settling 0
    assert settling_time(t, np.ones(11), 1.0, start=0.0) == 0.0
    # undershoot in the opposite direction is not overshoot
    assert overshoot(t, np.array([0, -0.5, 0.2, 0.8, 1, 1, 1, 1, 1, 1, 1.0]), 1.0) == 0.0
    # explicit start: overshoot relative to |target - start|
    assert overshoot(t, np.full(11, 1.5), 1.0, start=0.0) == pytest.approx(50.0, rel=1e-12)
    # linear interpolation of the crossings: y = t, 10 % at 0.1 s, 90 % at 0.9 s
    assert rise_time(t, t.copy(), 1.0) == pytest.approx(0.8, rel=1e-12)
    assert rise_time(t, t.copy(), 1.0, low=0.2, high=0.6) == pytest.approx(0.4, rel=1e-12)


def test_settling_interpolates_last_exit_through_whole_band() -> None:
    # y jumps from above the band to inside it: exit through the upper edge 1.02
    t = np.array([0.0, 1.0, 2.0, 3.0])
    y = np.array([0.0, 1.2, 1.0, 1.0])
    assert settling_time(t, y, 1.0) == pytest.approx(1.0 + 0.18 / 0.2, rel=1e-12)
    y = np.array([0.0, 0.5, 1.01, 1.0])  # from below: lower edge 0.98
    assert settling_time(t, y, 1.0) == pytest.approx(1.0 + 0.48 / 0.51, rel=1e-12)


# --------------------------------------------------------------------------------------------
# error integrals and RMS
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("a", [0.5, 2.0, 5.0])
def test_exponential_error_integrals(a: float) -> None:
    # Horizon 40/a: the tails (exp(-40) and smaller) are negligible. Trapezoid error for a
    # decay rate r is ~ (r dt)² / 12 relative; allowed: twice that for the fastest rate involved
    # (2a for ISE), i.e. rtol = 2 (2 a dt)² / 12.
    t = np.arange(0.0, 40.0 / a + DT / 2, DT)
    e = np.exp(-a * t)
    rtol = 2.0 * (2.0 * a * DT) ** 2 / 12.0
    assert iae(t, e) == pytest.approx(1.0 / a, rel=rtol)
    assert iae(t, -e) == pytest.approx(1.0 / a, rel=rtol)
    assert ise(t, e) == pytest.approx(1.0 / (2.0 * a), rel=rtol)
    assert itae(t, e) == pytest.approx(1.0 / a**2, rel=rtol)


def test_itae_time_is_measured_from_first_sample() -> None:
    a = 2.0
    t = np.arange(0.0, 20.0 + DT / 2, DT)
    e = np.exp(-a * t)
    assert itae(t + 5.0, e) == pytest.approx(itae(t, e), rel=1e-12)


def test_iae_of_sine_over_whole_periods() -> None:
    # grid through the zeros: trapezoid error dt²/3 over [0, 2 pi] (kinks on sample points)
    t = np.linspace(0.0, 2.0 * math.pi, 2001)
    dt = t[1] - t[0]
    assert abs(iae(t, np.sin(t)) - 4.0) < dt**2 / 3 * 1.01
    # four periods, amplitude 3: 3 * 4 * 4
    t = np.linspace(0.0, 8.0 * math.pi, 8001)
    dt = t[1] - t[0]
    assert abs(iae(t, 3.0 * np.sin(t)) - 48.0) < 3 * 4 * dt**2 / 3 * 1.01
    # zeros inside intervals (shifted grid): still O(dt²), bound dt² per unit amplitude & period
    t = np.linspace(0.0, 2.0 * math.pi, 2001)
    dt = t[1] - t[0]
    assert abs(iae(t, np.sin(t + 0.3 * dt)) - 4.0) < dt**2


def test_ise_of_sine() -> None:
    # integral of sin² over [0, 2 pi] = pi; trapezoid is exact for a whole period of a
    # trigonometric polynomial of degree < number of intervals (to rounding)
    t = np.linspace(0.0, 2.0 * math.pi, 101)
    assert ise(t, np.sin(t)) == pytest.approx(math.pi, rel=1e-12)


def test_rms_of_sine() -> None:
    amp = 2.5
    t = np.linspace(0.0, 6.0 * math.pi, 3000, endpoint=False)  # whole periods, no duplicate end
    assert rms(amp * np.sin(t)) == pytest.approx(amp / math.sqrt(2.0), rel=1e-12)
    assert rms(np.array([3.0, -4.0])) == pytest.approx(math.sqrt(12.5), rel=1e-15)


def test_steady_state_error_constant_tail() -> None:
    t = np.linspace(0.0, 10.0, 1001)
    c = -0.0125
    e = np.where(t < 9.0, np.exp(-t), c)  # constant over the last 10 % of the record
    assert steady_state_error(t, e) == pytest.approx(c, rel=1e-12)  # default: last 5 %
    assert steady_state_error(t, e, window=0.1) == pytest.approx(c, rel=1e-12)
    # window edge at 9.0 exactly lands on a sample: it is included (101 samples)
    assert steady_state_error(t, np.where(t < 9.0, 0.0, 1.0), window=0.1) == pytest.approx(1.0)
    # tiny window: at least the last sample
    assert steady_state_error(t, t, window=1e-9) == pytest.approx(10.0, rel=1e-12)
    # whole record
    assert steady_state_error(t, t, window=1.0) == pytest.approx(5.0, rel=1e-12)


# --------------------------------------------------------------------------------------------
# torque metrics
# --------------------------------------------------------------------------------------------


def test_square_wave_total_variation_and_rms() -> None:
    amp = 4.0
    periods = 7
    half = 25  # intervals per half period
    tau = amp * np.tile(np.r_[np.ones(half), -np.ones(half)], periods)
    switches = 2 * periods - 1
    assert total_variation(tau) == pytest.approx(2.0 * amp * switches, rel=1e-15)
    assert torque_rms(tau) == pytest.approx(amp, rel=1e-15)
    assert peak_torque(tau) == amp
    assert total_variation(np.array([5.0])) == 0.0
    assert total_variation(np.linspace(-1.0, 3.0, 50)) == pytest.approx(4.0, rel=1e-12)


def test_torque_rms_time_weighted() -> None:
    # held 3 over 1 s, then 1 over 3 s: RMS = sqrt((9 * 1 + 1 * 3) / 4) = sqrt(3)
    t = np.array([0.0, 1.0, 4.0])
    tau = np.array([3.0, -1.0])
    assert torque_rms(tau, t) == pytest.approx(math.sqrt(3.0), rel=1e-15)
    assert torque_rms(tau) == pytest.approx(math.sqrt(5.0), rel=1e-15)  # equal intervals
    assert peak_torque(tau) == 3.0
    with pytest.raises(InvalidParameterError, match="t must have len"):
        torque_rms(tau, np.array([0.0, 1.0]))


# --------------------------------------------------------------------------------------------
# compute_metrics on a hand-built result
# --------------------------------------------------------------------------------------------


def hand_result() -> SimulationResult:
    """Three joints, N = 4 intervals of 1 s.

    joint 0: 0 -> 1 with a 20 % overshoot, settles at 2.9 s (interpolated exit of 1.02);
    joint 1: regulation at 0 (zero-size move);
    joint 2: 0 -> -1, not settled at the end (|e| = 0.1 > 2 %).
    """
    t = np.arange(5.0)
    q = np.array(
        [
            [0.0, 0.0, 0.0],
            [0.5, 0.1, -0.3],
            [1.2, -0.1, -0.6],
            [1.0, 0.05, -0.8],
            [1.0, 0.0, -0.9],
        ]
    )
    q_ref = np.tile([1.0, 0.0, -1.0], (5, 1))
    tau = np.array(
        [
            [2.0, 0.0, 1.0],
            [-2.0, 0.5, 1.0],
            [2.0, 0.0, 3.0],
            [-2.0, -0.5, 3.0],
        ]
    )
    zeros = np.zeros_like(q)
    return SimulationResult(
        t=t,
        q=q,
        dq=zeros,
        q_ref=q_ref,
        dq_ref=zeros,
        ddq_ref=zeros,
        tau=tau,
        disturbance=np.zeros_like(tau),
        controller_time=np.array([1e-4, 3e-4, 2e-4, 2e-4]),
        sample_time=1.0,
    )


def test_compute_metrics_hand_built() -> None:
    m = compute_metrics(hand_result())
    assert isinstance(m, Metrics)
    assert m.n_joints == 3
    ap = pytest.approx

    # joint 0: e = [1, .5, -.2, 0, 0]
    # joint 1: e = [0, -.1, .1, -.05, 0]
    # joint 2: e = [-1, -.7, -.4, -.2, -.1]
    np.testing.assert_allclose(m.overshoot[[0, 2]], [20.0, 0.0], rtol=1e-12, atol=1e-12)
    assert math.isnan(m.overshoot[1])
    # joint 0: 10 % at 0.2 s, 90 % at 1 + 0.4 / 0.7 s; joint 2: 10 % at 1/3 s, 90 % at 4 s
    np.testing.assert_allclose(m.rise_time[[0, 2]], [1.0 + 0.4 / 0.7 - 0.2, 4.0 - 1.0 / 3.0])
    assert math.isnan(m.rise_time[1])
    assert m.settling_time[0] == ap(2.9, rel=1e-12)
    assert math.isnan(m.settling_time[1])
    assert math.isnan(m.settling_time[2])
    # last 5 % of 4 s = 0.2 s: only the last sample
    np.testing.assert_allclose(m.steady_state_error, [0.0, 0.0, -0.1], atol=1e-15)
    np.testing.assert_allclose(m.iae, [1.2, 0.25, 1.85], rtol=1e-12)
    np.testing.assert_allclose(m.ise, [0.79, 0.0225, 1.195], rtol=1e-12)
    # t|e| rows: [0, .5, .4, 0, 0], [0, .1, .2, .15, 0], [0, .7, .8, .6, .4]
    np.testing.assert_allclose(m.itae, [0.9, 0.45, 2.3], rtol=1e-12)
    rms_e = np.sqrt(np.array([1.29, 0.0225, 1.7]) / 5.0)
    np.testing.assert_allclose(m.rms_error, rms_e, rtol=1e-12)
    np.testing.assert_allclose(m.torque_rms, [2.0, math.sqrt(0.125), math.sqrt(5.0)], rtol=1e-12)
    np.testing.assert_allclose(m.peak_torque, [2.0, 0.5, 3.0])
    np.testing.assert_allclose(m.torque_variation, [12.0, 1.5, 2.0])

    tot = m.totals
    assert tot["overshoot"] == ap(20.0)  # max over moving joints 0 and 2
    assert tot["rise_time"] == ap(4.0 - 1.0 / 3.0)
    assert math.isnan(tot["settling_time"])  # joint 2 does not settle
    assert tot["steady_state_error"] == ap(0.1)  # max |.|
    assert tot["iae"] == ap(1.2 + 0.25 + 1.85)
    assert tot["ise"] == ap(0.79 + 0.0225 + 1.195)
    assert tot["itae"] == ap(0.9 + 0.45 + 2.3)
    assert tot["rms_error"] == ap(math.sqrt((1.29 + 0.0225 + 1.7) / 15.0))
    assert tot["torque_rms"] == ap(math.sqrt((4.0 + 0.125 + 5.0) / 3.0))
    assert tot["peak_torque"] == 3.0
    assert tot["torque_variation"] == ap(15.5)
    assert m.controller_time_mean == ap(2e-4)
    assert m.controller_time_max == ap(3e-4)


def test_compute_metrics_totals_ignore_non_moving_joints() -> None:
    r = hand_result()
    r.q[-1, 2] = -1.0  # joint 2 now ends exactly on target: settles
    m = compute_metrics(r)
    # joint 2: |e| = [1, .7, .4, .2, 0]; last exit of 0.98 between t = 3 (-0.8) and 4 (-1.0)
    assert m.settling_time[2] == pytest.approx(3.0 + 0.18 / 0.2, rel=1e-12)
    assert m.totals["settling_time"] == pytest.approx(3.9, rel=1e-12)  # joint 1 (nan) excluded
    # no joint moves: step totals are nan
    r = hand_result()
    r.q_ref[:] = 0.0
    r.q[0, :] = 0.0
    m = compute_metrics(r)
    for name in ("overshoot", "rise_time", "settling_time"):
        assert np.all(np.isnan(m.joint(name)))
        assert math.isnan(m.totals[name])


def test_compute_metrics_settings_are_passed() -> None:
    m = compute_metrics(hand_result(), band=0.25, low=0.0, high=0.5, window=0.25)
    # joint 0 with a 25 % band: |e| = [1, .5, .2, 0, 0]; last exit (through 0.75) between
    # t = 1 (q = 0.5) and t = 2 (q = 1.2)
    assert m.settling_time[0] == pytest.approx(1.0 + 0.25 / 0.7, rel=1e-12)
    # joint 0: 0 % at t = 0, 50 % at t = 1
    assert m.rise_time[0] == pytest.approx(1.0, rel=1e-12)
    # window 25 % of 4 s: samples t = 3, 4
    assert m.steady_state_error[2] == pytest.approx(-0.15, rel=1e-12)
    assert (m.band, m.rise_low, m.rise_high, m.window) == (0.25, 0.0, 0.5, 0.25)


def test_metrics_is_frozen_and_read_only() -> None:
    m = compute_metrics(hand_result())
    with pytest.raises(AttributeError):
        m.iae = np.zeros(3)  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        m.iae[0] = 1.0
    with pytest.raises(TypeError):
        m.totals["iae"] = 1.0  # type: ignore[index]


def test_as_dict_is_json_friendly() -> None:
    m = compute_metrics(hand_result())
    d = m.as_dict()
    text = json.dumps(d, allow_nan=False)  # raises if a nan slipped through
    back = json.loads(text)
    assert back["n_joints"] == 3
    assert set(back["per_joint"]) == set(JOINT_METRICS)
    assert set(back["total"]) == set(JOINT_METRICS)
    assert back["per_joint"]["overshoot"][1] is None
    assert back["per_joint"]["overshoot"][0] == pytest.approx(20.0)
    assert back["total"]["settling_time"] is None
    assert back["total"]["torque_variation"] == pytest.approx(15.5)
    assert back["controller_time"] == {"mean": pytest.approx(2e-4), "max": pytest.approx(3e-4)}
    assert back["settings"] == {"band": 0.02, "rise_low": 0.1, "rise_high": 0.9, "window": 0.05}


def test_table() -> None:
    m = compute_metrics(hand_result())
    text = m.table(["shoulder", "elbow", "wrist"])
    lines = text.splitlines()
    assert lines[0].split() == ["metric", "shoulder", "elbow", "wrist", "total"]
    row = next(line for line in lines if line.startswith("overshoot [%]"))
    assert row.split()[2:] == ["20", "nan", "0", "20"]
    row = next(line for line in lines if line.startswith("torque_variation"))
    assert row.split()[-1] == "15.5"
    row = next(line for line in lines if line.startswith("controller_time_max"))
    assert row.split()[2:] == ["-", "-", "-", "0.0003"]
    for name, definition in METRIC_DEFINITIONS.items():
        assert definition in text
        assert f"{name} [{METRIC_UNITS[name]}]" in text
    # default names, no legend
    short = m.table(legend=False)
    assert short.splitlines()[0].split() == ["metric", "q1", "q2", "q3", "total"]
    assert len(short.splitlines()) == 2 + len(JOINT_METRICS) + 2
    with pytest.raises(InvalidParameterError, match="joint_names"):
        m.table(["a", "b"])


def test_metric_definitions_cover_every_metric() -> None:
    names = set(JOINT_METRICS) | {"controller_time_mean", "controller_time_max"}
    assert set(METRIC_DEFINITIONS) == names
    assert set(METRIC_UNITS) == names


# --------------------------------------------------------------------------------------------
# invalid input
# --------------------------------------------------------------------------------------------

T = np.linspace(0.0, 1.0, 11)
Y = np.linspace(0.0, 1.0, 11)


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: overshoot(T, Y[:-1], 1.0), "y"),
        (lambda: rise_time(T, Y[:-1], 1.0), "y"),
        (lambda: settling_time(T, Y[:-1], 1.0), "y"),
        (lambda: iae(T, Y[:-1]), "e"),
        (lambda: ise(T[:-1], Y), "e"),
        (lambda: itae(T, np.r_[Y, 1.0]), "e"),
        (lambda: steady_state_error(T, Y[:5]), "e"),
        (lambda: iae(np.r_[T[:-1], np.nan], Y), "t"),
        (lambda: overshoot(np.r_[np.nan, T[1:]], Y, 1.0), "t"),
        (lambda: rise_time(T[::-1], Y, 1.0), "t"),
        (lambda: settling_time(np.r_[T[:5], T[4:10]], Y, 1.0), "t"),
        (lambda: ise(np.zeros(11), Y), "t"),
        (lambda: iae(T[:1], Y[:1]), "t"),
        (lambda: iae(T, np.r_[Y[:-1], np.inf]), "e"),
        (lambda: steady_state_error(T, Y, window=0.0), "window"),
        (lambda: steady_state_error(T, Y, window=1.5), "window"),
        (lambda: steady_state_error(T, Y, window=-0.1), "window"),
        (lambda: steady_state_error(T, Y, window=math.nan), "window"),
        (lambda: settling_time(T, Y, 1.0, band=0.0), "band"),
        (lambda: settling_time(T, Y, 1.0, band=1.0), "band"),
        (lambda: rise_time(T, Y, 1.0, low=-0.1), "low"),
        (lambda: rise_time(T, Y, 1.0, high=1.1), "high"),
        (lambda: rise_time(T, Y, 1.0, low=0.6, high=0.5), "low"),
        (lambda: overshoot(T, Y, math.nan), "target"),
        (lambda: overshoot(T, Y, 1.0, start=math.inf), "start"),
        (lambda: rms(np.array([])), "x"),
        (lambda: rms(np.ones((2, 2))), "x"),
        (lambda: peak_torque(np.array([])), "tau"),
        (lambda: total_variation(np.array([1.0, np.nan])), "tau"),
    ],
)
def test_invalid_input_names_argument(call: object, name: str) -> None:
    with pytest.raises(InvalidParameterError, match=rf"^{name}\b"):
        call()  # type: ignore[operator]


def test_invalid_result_names_field() -> None:
    r = hand_result()
    r.tau = r.tau[:-1]
    with pytest.raises(InvalidParameterError, match=r"^result\.tau"):
        compute_metrics(r)
    r = hand_result()
    r.q_ref = r.q_ref[:, :2]
    with pytest.raises(InvalidParameterError, match=r"^result\.q_ref"):
        compute_metrics(r)
    r = hand_result()
    r.t = r.t[::-1].copy()
    with pytest.raises(InvalidParameterError, match=r"^result\.t"):
        compute_metrics(r)
    r = hand_result()
    r.q[2, 1] = np.nan
    with pytest.raises(InvalidParameterError, match=r"^result\.q\b"):
        compute_metrics(r)
    r = hand_result()
    r.controller_time = r.controller_time[:2]
    with pytest.raises(InvalidParameterError, match=r"^result\.controller_time"):
        compute_metrics(r)
    with pytest.raises(InvalidParameterError, match=r"^window"):
        compute_metrics(hand_result(), window=2.0)
    with pytest.raises(InvalidTypeError, match=r"^result"):
        compute_metrics("not a result")  # type: ignore[arg-type]
    # InvalidParameterError is a ValueError
    with pytest.raises(ValueError, match=r"^band"):
        compute_metrics(hand_result(), band=-1.0)
