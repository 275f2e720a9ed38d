"""Performance metrics of a closed-loop run.

Two layers:

* **signal-level** pure functions on 1-D arrays (one joint): step-response metrics
  (:func:`overshoot`, :func:`rise_time`, :func:`settling_time`), error indices
  (:func:`steady_state_error`, :func:`iae`, :func:`ise`, :func:`itae`, :func:`rms`) and torque
  metrics for zero-order-hold signals (:func:`torque_rms`, :func:`peak_torque`,
  :func:`total_variation`);
* **result-level** :func:`compute_metrics`, which applies them joint by joint to a
  :class:`~armcontrol.simulation.result.SimulationResult` and returns a frozen :class:`Metrics`.

Conventions
-----------
* A *move* goes from ``start`` (default: the first sample ``y[0]``) to ``target`` (the final
  reference value). Its size is ``target - start``; the step-response metrics are relative to
  ``|target - start|`` and are **undefined (nan) for a move of zero size** (``target == start``).
* Times returned by :func:`settling_time` are measured from ``t[0]`` (the step is taken to be
  applied at the first sample); :func:`rise_time` is a difference of two times; :func:`itae`
  weights with ``t - t[0]``.
* Error integrals use the trapezoidal rule on the samples (:func:`numpy.trapezoid`).
* Invalid arguments raise :class:`~armcontrol.errors.InvalidParameterError` (a ``ValueError``)
  whose message names the argument.

See ``docs/metrics.md`` for the definitions and the choices made for the totals.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._types import Array
from ._validation import as_int, as_scalar, as_vector
from .errors import InvalidParameterError, InvalidTypeError
from .simulation.result import SimulationResult

__all__ = [
    "JOINT_METRICS",
    "METRIC_DEFINITIONS",
    "METRIC_UNITS",
    "Metrics",
    "compute_metrics",
    "iae",
    "ise",
    "itae",
    "overshoot",
    "peak_torque",
    "rise_time",
    "rms",
    "settling_time",
    "steady_state_error",
    "torque_rms",
    "total_variation",
]

#: Names of the per-joint metrics held by :class:`Metrics`, in table order.
JOINT_METRICS: tuple[str, ...] = (
    "overshoot",
    "rise_time",
    "settling_time",
    "steady_state_error",
    "iae",
    "ise",
    "itae",
    "rms_error",
    "torque_rms",
    "peak_torque",
    "torque_variation",
)

#: Metric name -> one-line definition (with unit). Used by :meth:`Metrics.table` and the docs.
METRIC_DEFINITIONS: dict[str, str] = {
    "overshoot": (
        "largest excursion beyond the target in the direction of the move, % of |target - start|"
    ),
    "rise_time": (
        "time from the first crossing of 10 % to the first crossing of 90 % of the move, s"
    ),
    "settling_time": (
        "time from t[0] after which |q - target| stays within 2 % of |target - start|, s"
    ),
    "steady_state_error": "mean of e = q_d - q over the final 5 % of the record, rad",
    "iae": "integral of |e| dt (trapezoidal rule on the samples), rad·s",
    "ise": "integral of e² dt (trapezoidal rule on the samples), rad²·s",
    "itae": "integral of (t - t[0])·|e| dt (trapezoidal rule on the samples), rad·s²",
    "rms_error": "root mean square of e over the samples, rad",
    "torque_rms": "root mean square of the held torque, time-weighted over the intervals, N·m",
    "peak_torque": "largest |tau| over the intervals, N·m",
    "torque_variation": "total variation sum_k |tau[k+1] - tau[k]| (chattering measure), N·m",
    "controller_time_mean": "mean wall-clock time of one controller call, s",
    "controller_time_max": "largest wall-clock time of one controller call, s",
}

#: Metric name -> unit, as printed by :meth:`Metrics.table`. Angles are in rad (m for a
#: prismatic joint), torques in N·m (N for a prismatic joint).
METRIC_UNITS: dict[str, str] = {
    "overshoot": "%",
    "rise_time": "s",
    "settling_time": "s",
    "steady_state_error": "rad",
    "iae": "rad·s",
    "ise": "rad²·s",
    "itae": "rad·s²",
    "rms_error": "rad",
    "torque_rms": "N·m",
    "peak_torque": "N·m",
    "torque_variation": "N·m",
    "controller_time_mean": "s",
    "controller_time_max": "s",
}

# Relative slack (of the record length) when selecting the samples of the final window, so that
# a sample lying exactly on the window edge is not lost to rounding.
_WINDOW_EDGE_RTOL = 1e-9


# --------------------------------------------------------------------------------------------
# argument checks
# --------------------------------------------------------------------------------------------


def _time(t: ArrayLike, name: str = "t") -> Array:
    """Return ``t`` as a finite, strictly increasing float vector with at least 2 samples."""
    arr = as_vector(name, t)
    if arr.shape[0] < 2:
        raise InvalidParameterError(f"{name} must have at least 2 samples, got {arr.shape[0]}")
    if not np.all(np.diff(arr) > 0):
        k = int(np.argmax(np.diff(arr) <= 0))
        raise InvalidParameterError(
            f"{name} must be strictly increasing, but {name}[{k + 1}] = {float(arr[k + 1])!r} "
            f"<= {name}[{k}] = {float(arr[k])!r}"
        )
    return arr


def _signal(name: str, y: ArrayLike, length: int | None = None, minimum: int = 1) -> Array:
    """Return ``y`` as a finite float vector (of ``length`` samples if given)."""
    arr = as_vector(name, y)
    if length is not None and arr.shape[0] != length:
        raise InvalidParameterError(
            f"{name} must have the same length as t ({length}), got {arr.shape[0]}"
        )
    if arr.shape[0] < minimum:
        raise InvalidParameterError(
            f"{name} must have at least {minimum} sample(s), got {arr.shape[0]}"
        )
    return arr


def _fraction(name: str, value: Any, *, low_open: bool, high_open: bool) -> float:
    """Return a float in the interval (0 or [0) .. (1) or 1]."""
    x = as_scalar(name, value)
    bad_low = x <= 0 if low_open else x < 0
    bad_high = x >= 1 if high_open else x > 1
    if bad_low or bad_high:
        interval = ("(" if low_open else "[") + "0, 1" + (")" if high_open else "]")
        raise InvalidParameterError(f"{name} must lie in {interval}, got {value!r}")
    return x


def _move(y: Array, target: Any, start: Any) -> tuple[float, float, float]:
    """Return ``(target, start, size)`` of the move, ``size = target - start``."""
    tgt = as_scalar("target", target)
    s0 = float(y[0]) if start is None else as_scalar("start", start)
    return tgt, s0, tgt - s0


# --------------------------------------------------------------------------------------------
# step-response metrics
# --------------------------------------------------------------------------------------------


def overshoot(t: ArrayLike, y: ArrayLike, target: float, start: float | None = None) -> float:
    r"""Percent overshoot of a response moving from ``start`` to ``target``.

    .. math::

        M_p = 100 \, \frac{\max\left(0,\ \max_k\, \sigma\,(y_k - y_\mathrm{target})\right)}
                          {|y_\mathrm{target} - y_0|},
        \qquad \sigma = \operatorname{sign}(y_\mathrm{target} - y_0)

    i.e. the largest excursion beyond the target *in the direction of the move*, relative to the
    size of the move. An excursion beyond the start in the opposite direction (undershoot) is not
    counted.

    Parameters
    ----------
    t : (K,) array_like, s
        Strictly increasing sample times (only checked; the value uses the samples).
    y : (K,) array_like
        Response samples.
    target : float
        Final reference value.
    start : float, optional
        Start value ``y_0`` of the move; default ``y[0]``.

    Returns
    -------
    float
        Overshoot in percent, >= 0; 0 if the response never passes the target; nan for a move of
        zero size (``target == start``), where it is undefined.

    Notes
    -----
    The maximum is taken over the samples (no interpolation), so a smooth peak that falls between
    samples is under-estimated by O(dt²).
    """
    tt = _time(t)
    yy = _signal("y", y, tt.shape[0])
    tgt, _, size = _move(yy, target, start)
    if size == 0.0:
        return math.nan
    excess = float(np.max(np.sign(size) * (yy - tgt)))
    return 100.0 * max(0.0, excess) / abs(size)


def _first_crossing(t: Array, p: Array, level: float) -> float:
    """First time the linear interpolant of the progress ``p`` reaches ``level`` (nan if never)."""
    hits = np.flatnonzero(p >= level)
    if hits.size == 0:
        return math.nan
    k = int(hits[0])
    if k == 0:
        return float(t[0])
    # p[k - 1] < level <= p[k]: linear interpolation inside [t[k - 1], t[k]]
    frac = (level - p[k - 1]) / (p[k] - p[k - 1])
    return float(t[k - 1] + frac * (t[k] - t[k - 1]))


def rise_time(
    t: ArrayLike,
    y: ArrayLike,
    target: float,
    start: float | None = None,
    low: float = 0.1,
    high: float = 0.9,
) -> float:
    r"""Rise time from ``low`` to ``high`` fraction of the move (default 10 % to 90 %).

    With the normalised progress :math:`p(t) = (y(t) - y_0) / (y_\mathrm{target} - y_0)`,

    .. math::

        t_r = t_\mathrm{high} - t_\mathrm{low}, \qquad
        t_\alpha = \min\{t : p(t) \ge \alpha\},

    where :math:`p` is linearly interpolated between samples (first crossings only, so a
    later dip below a level is ignored).

    Parameters
    ----------
    t : (K,) array_like, s
        Strictly increasing sample times.
    y : (K,) array_like
        Response samples.
    target : float
        Final reference value.
    start : float, optional
        Start value of the move; default ``y[0]``.
    low, high : float
        Fractions of the move, ``0 <= low < high <= 1``.

    Returns
    -------
    float
        Rise time in s; nan if the response never reaches ``high`` of the move within the record,
        or for a move of zero size (``target == start``).
    """
    tt = _time(t)
    yy = _signal("y", y, tt.shape[0])
    lo = _fraction("low", low, low_open=False, high_open=True)
    hi = _fraction("high", high, low_open=True, high_open=False)
    if not lo < hi:
        raise InvalidParameterError(f"low must be < high, got low={low!r}, high={high!r}")
    _, y0, size = _move(yy, target, start)
    if size == 0.0:
        return math.nan
    p = (yy - y0) / size
    t_lo = _first_crossing(tt, p, lo)
    t_hi = _first_crossing(tt, p, hi)
    return t_hi - t_lo  # nan propagates if either level is not reached


def settling_time(
    t: ArrayLike,
    y: ArrayLike,
    target: float,
    start: float | None = None,
    band: float = 0.02,
) -> float:
    r"""Settling time into a band of ``band`` (default 2 %) of the move around the target.

    .. math::

        t_s = \inf\{\tau \ge t_0 : |y(t) - y_\mathrm{target}| \le \beta\,|y_\mathrm{target} - y_0|
              \ \ \forall t \in [\tau, t_{K-1}]\} - t_0

    with :math:`y` the linear interpolant of the samples and :math:`\beta` = ``band``. The last
    exit from the band is located by linear interpolation between the last sample outside the
    band and the next one (inside).

    Parameters
    ----------
    t : (K,) array_like, s
        Strictly increasing sample times.
    y : (K,) array_like
        Response samples.
    target : float
        Final reference value.
    start : float, optional
        Start value of the move; default ``y[0]``.
    band : float
        Half-width of the band as a fraction of ``|target - start|``, ``0 < band < 1``.

    Returns
    -------
    float
        Settling time in s, measured from ``t[0]``; 0 if every sample is inside the band; nan if
        the last sample is outside the band (the response does not settle within the record) or
        for a move of zero size (``target == start``).

    Notes
    -----
    Only the record is seen: a response that enters the band at the last sample counts as settled.
    """
    tt = _time(t)
    yy = _signal("y", y, tt.shape[0])
    beta = _fraction("band", band, low_open=True, high_open=True)
    tgt, _, size = _move(yy, target, start)
    if size == 0.0:
        return math.nan
    tol = beta * abs(size)
    outside = np.flatnonzero(np.abs(yy - tgt) > tol)
    if outside.size == 0:
        return 0.0
    m = int(outside[-1])
    if m == yy.shape[0] - 1:
        return math.nan
    # y[m] is outside, y[m + 1] inside: the linear interpolant leaves the band (for the last
    # time) through the edge on the side of y[m].
    edge = tgt + math.copysign(tol, yy[m] - tgt)
    frac = (edge - yy[m]) / (yy[m + 1] - yy[m])
    return float(tt[m] + frac * (tt[m + 1] - tt[m]) - tt[0])


# --------------------------------------------------------------------------------------------
# error indices
# --------------------------------------------------------------------------------------------


def steady_state_error(t: ArrayLike, e: ArrayLike, window: float = 0.05) -> float:
    r"""Mean error over the final ``window`` fraction of the record (default: last 5 %).

    .. math::

        e_\mathrm{ss} = \frac{1}{|W|} \sum_{k \in W} e_k, \qquad
        W = \{k : t_k \ge t_{K-1} - w\,(t_{K-1} - t_0)\}

    The window always holds at least the last sample. The mean is the plain sample mean (the
    time average for uniform sampling) and is signed.

    Parameters
    ----------
    t : (K,) array_like, s
        Strictly increasing sample times.
    e : (K,) array_like
        Error samples.
    window : float
        Fraction of the record duration, ``0 < window <= 1``; 1 averages the whole record.

    Returns
    -------
    float
        Steady-state error, in the unit of ``e``.
    """
    tt = _time(t)
    ee = _signal("e", e, tt.shape[0])
    w = _fraction("window", window, low_open=True, high_open=False)
    duration = tt[-1] - tt[0]
    cut = tt[-1] - w * duration - _WINDOW_EDGE_RTOL * duration
    return float(np.mean(ee[tt >= cut]))


def iae(t: ArrayLike, e: ArrayLike) -> float:
    r"""Integral of the absolute error, :math:`\int_{t_0}^{t_{K-1}} |e(t)|\,dt` (paper eq. 65).

    Computed with the trapezoidal rule on the samples of :math:`|e|`. Where :math:`e` changes sign
    inside an interval this over-estimates the integral of the interpolant (the kink of
    :math:`|e|` is cut off by the chord), by at most ``dt·max(|e_k|, |e_{k+1}|)/2`` for that
    interval, which is O(dt²) for a smooth error crossing zero; with finitely many zero crossings
    the total error stays O(dt²).

    Parameters
    ----------
    t : (K,) array_like, s
        Strictly increasing sample times.
    e : (K,) array_like
        Error samples.

    Returns
    -------
    float
        IAE, in (unit of e)·s.
    """
    tt = _time(t)
    ee = _signal("e", e, tt.shape[0])
    return float(np.trapezoid(np.abs(ee), tt))


def ise(t: ArrayLike, e: ArrayLike) -> float:
    r"""Integral of the squared error, :math:`\int_{t_0}^{t_{K-1}} e(t)^2\,dt`.

    Trapezoidal rule on the samples of :math:`e^2` (error O(dt²)).

    Parameters
    ----------
    t : (K,) array_like, s
        Strictly increasing sample times.
    e : (K,) array_like
        Error samples.

    Returns
    -------
    float
        ISE, in (unit of e)²·s.
    """
    tt = _time(t)
    ee = _signal("e", e, tt.shape[0])
    return float(np.trapezoid(ee * ee, tt))


def itae(t: ArrayLike, e: ArrayLike) -> float:
    r"""Integral of time-weighted absolute error, :math:`\int (t - t_0)\,|e(t)|\,dt`.

    Time is measured from the first sample ``t[0]``. Trapezoidal rule on the samples of
    :math:`(t - t_0)|e|` (same sign-change remark as :func:`iae`; error O(dt²)).

    Parameters
    ----------
    t : (K,) array_like, s
        Strictly increasing sample times.
    e : (K,) array_like
        Error samples.

    Returns
    -------
    float
        ITAE, in (unit of e)·s².
    """
    tt = _time(t)
    ee = _signal("e", e, tt.shape[0])
    return float(np.trapezoid((tt - tt[0]) * np.abs(ee), tt))


def rms(x: ArrayLike) -> float:
    r"""Root mean square over the samples, :math:`\sqrt{\frac{1}{K}\sum_k x_k^2}`.

    Parameters
    ----------
    x : (K,) array_like
        Samples (K >= 1), equally weighted.

    Returns
    -------
    float
        RMS, in the unit of ``x``.
    """
    xx = _signal("x", x)
    return float(np.sqrt(np.mean(xx * xx)))


# --------------------------------------------------------------------------------------------
# torque metrics (zero-order-hold signals, one value per interval)
# --------------------------------------------------------------------------------------------


def torque_rms(tau: ArrayLike, t: ArrayLike | None = None) -> float:
    r"""RMS of a torque held constant over each interval (zero-order hold).

    .. math::

        \tau_\mathrm{rms} = \sqrt{\frac{\sum_k \tau_k^2\,(t_{k+1} - t_k)}{t_N - t_0}}

    which is the exact RMS of the piecewise-constant signal. Without ``t`` the intervals are taken
    equal and this is the plain RMS of the N values.

    Parameters
    ----------
    tau : (N,) array_like, N·m
        Torque held over ``[t[k], t[k + 1])``.
    t : (N + 1,) array_like, optional, s
        Interval boundaries (the sample instants).

    Returns
    -------
    float
        RMS torque, N·m.
    """
    tq = _signal("tau", tau)
    if t is None:
        return float(np.sqrt(np.mean(tq * tq)))
    tt = _time(t)
    if tt.shape[0] != tq.shape[0] + 1:
        raise InvalidParameterError(
            f"t must have len(tau) + 1 = {tq.shape[0] + 1} samples (interval boundaries), "
            f"got {tt.shape[0]}"
        )
    dt = np.diff(tt)
    return float(np.sqrt(np.sum(tq * tq * dt) / (tt[-1] - tt[0])))


def peak_torque(tau: ArrayLike) -> float:
    r"""Peak absolute torque, :math:`\max_k |\tau_k|`.

    Parameters
    ----------
    tau : (N,) array_like, N·m
        Torque values (N >= 1).

    Returns
    -------
    float
        Peak ``|tau|``, N·m.
    """
    tq = _signal("tau", tau)
    return float(np.max(np.abs(tq)))


def total_variation(tau: ArrayLike) -> float:
    r"""Total variation :math:`\sum_{k=0}^{N-2} |\tau_{k+1} - \tau_k|` (chattering measure).

    For a held (piecewise-constant) signal this is exactly the total variation of the signal. It
    grows with the number and size of the jumps: a switching ("chattering") control of amplitude
    A that flips sign m times scores 2·A·m, a smooth control scores about the range it spans.

    Parameters
    ----------
    tau : (N,) array_like
        Values (N >= 1; a single value gives 0).

    Returns
    -------
    float
        Total variation, in the unit of ``tau``.
    """
    tq = _signal("tau", tau)
    return float(np.sum(np.abs(np.diff(tq))))


# --------------------------------------------------------------------------------------------
# result-level metrics
# --------------------------------------------------------------------------------------------


def _json_float(x: float) -> float | None:
    """Float for JSON: nan and ±inf become None."""
    x = float(x)
    return x if math.isfinite(x) else None


def _fmt(x: float, precision: int) -> str:
    return "nan" if math.isnan(x) else f"{x:.{precision}g}"


@dataclass(frozen=True, eq=False)
class Metrics:
    """Metrics of one run: per-joint arrays, totals over joints and controller timing.

    Build it with :func:`compute_metrics`. Every per-joint attribute is a read-only (n,) float
    array; see :data:`METRIC_DEFINITIONS` for the definitions and ``docs/metrics.md`` for the
    details.

    Attributes
    ----------
    overshoot, rise_time, settling_time : (n,) arrays, %, s, s
        Step-response metrics of the move ``q[0, j] -> q_ref[-1, j]``; nan for a joint whose move
        has zero size, and nan for a rise/settling that is not reached within the record.
    steady_state_error : (n,) array, rad
        Signed mean of ``e = q_ref - q`` over the final ``window`` of the record.
    iae, ise, itae : (n,) arrays, rad·s, rad²·s, rad·s²
        Error integrals (trapezoidal rule).
    rms_error : (n,) array, rad
        RMS of e over the N + 1 samples.
    torque_rms, peak_torque, torque_variation : (n,) arrays, N·m
        Metrics of the held torque over the N intervals.
    totals : mapping of metric name -> float
        One number per metric in :data:`JOINT_METRICS`:

        * ``iae``, ``ise``, ``itae``, ``torque_variation``: sum over joints;
        * ``overshoot``, ``rise_time``, ``settling_time``: max over the joints that move
          (non-zero move); nan if any moving joint's value is nan (e.g. one joint does not
          settle, so the arm does not settle) or if no joint moves;
        * ``peak_torque``: max over joints;
        * ``steady_state_error``: max over joints of the absolute value (sign dropped);
        * ``rms_error``, ``torque_rms``: RMS over all joints and samples (intervals),
          ``sqrt(mean_j rms_j²)``.
    controller_time_mean, controller_time_max : float, s
        Mean and max wall-clock time of one controller call.
    band, rise_low, rise_high, window : float
        The settings the metrics were computed with.
    """

    overshoot: Array
    rise_time: Array
    settling_time: Array
    steady_state_error: Array
    iae: Array
    ise: Array
    itae: Array
    rms_error: Array
    torque_rms: Array
    peak_torque: Array
    torque_variation: Array
    totals: Mapping[str, float]
    controller_time_mean: float
    controller_time_max: float
    band: float = 0.02
    rise_low: float = 0.1
    rise_high: float = 0.9
    window: float = 0.05

    def __post_init__(self) -> None:
        n: int | None = None
        for name in JOINT_METRICS:
            arr = np.array(getattr(self, name), dtype=float)  # private copy
            if arr.ndim != 1 or (n is not None and arr.shape[0] != n):
                want = "(n,)" if n is None else f"({n},)"
                raise InvalidParameterError(f"{name} must have shape {want}, got shape {arr.shape}")
            n = arr.shape[0]
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        totals = {k: float(v) for k, v in dict(self.totals).items()}
        if set(totals) != set(JOINT_METRICS):
            raise InvalidParameterError(
                f"totals must have exactly the keys {list(JOINT_METRICS)}, got {sorted(totals)}"
            )
        object.__setattr__(self, "totals", MappingProxyType(totals))
        for name in ("controller_time_mean", "controller_time_max"):
            object.__setattr__(self, name, float(getattr(self, name)))

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return int(self.overshoot.shape[0])

    def joint(self, name: str) -> Array:
        """Per-joint array of metric ``name`` (one of :data:`JOINT_METRICS`)."""
        if name not in JOINT_METRICS:
            raise InvalidParameterError(f"name must be one of {list(JOINT_METRICS)}, got {name!r}")
        arr: Array = getattr(self, name)
        return arr

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly nested dict; nan (and ±inf) become ``None``.

        Layout::

            {"n_joints": n,
             "per_joint": {metric: [v_0, ..., v_{n-1}]},
             "total": {metric: v},
             "controller_time": {"mean": s, "max": s},
             "settings": {"band": ..., "rise_low": ..., "rise_high": ..., "window": ...}}
        """
        return {
            "n_joints": self.n_joints,
            "per_joint": {
                name: [_json_float(v) for v in self.joint(name)] for name in JOINT_METRICS
            },
            "total": {name: _json_float(self.totals[name]) for name in JOINT_METRICS},
            "controller_time": {
                "mean": _json_float(self.controller_time_mean),
                "max": _json_float(self.controller_time_max),
            },
            "settings": {
                "band": float(self.band),
                "rise_low": float(self.rise_low),
                "rise_high": float(self.rise_high),
                "window": float(self.window),
            },
        }

    def table(
        self,
        joint_names: Sequence[str] | None = None,
        *,
        precision: int = 4,
        legend: bool = True,
    ) -> str:
        """Plain-text table for a terminal: one row per metric, columns joints + total.

        Parameters
        ----------
        joint_names : sequence of n str, optional
            Column headers; default ``q1 .. qn``.
        precision : int
            Significant digits of each value (``g`` format). nan prints as ``nan``.
        legend : bool
            Append the one-line definition of every metric (:data:`METRIC_DEFINITIONS`) and the
            meaning of the total column.

        Returns
        -------
        str
            The table (no trailing newline).
        """
        n = self.n_joints
        if joint_names is None:
            names = [f"q{j + 1}" for j in range(n)]
        else:
            names = [str(s) for s in joint_names]
            if len(names) != n:
                raise InvalidParameterError(
                    f"joint_names must have {n} entries (one per joint), got {len(names)}"
                )
        as_int("precision", precision)

        header = ["metric", *names, "total"]
        rows: list[list[str]] = []
        for name in JOINT_METRICS:
            values = [_fmt(float(v), precision) for v in self.joint(name)]
            rows.append(
                [f"{name} [{METRIC_UNITS[name]}]", *values, _fmt(self.totals[name], precision)]
            )
        for name, value in (
            ("controller_time_mean", self.controller_time_mean),
            ("controller_time_max", self.controller_time_max),
        ):
            rows.append([f"{name} [{METRIC_UNITS[name]}]", *(["-"] * n), _fmt(value, precision)])

        widths = [max(len(r[c]) for r in [header, *rows]) for c in range(len(header))]

        def line(cells: list[str]) -> str:
            first = cells[0].ljust(widths[0])
            rest = [cell.rjust(w) for cell, w in zip(cells[1:], widths[1:], strict=True)]
            return "  ".join([first, *rest]).rstrip()

        out = [line(header), "  ".join("-" * w for w in widths)]
        out.extend(line(r) for r in rows)
        if legend:
            out.append("")
            key_width = max(len(k) for k in METRIC_DEFINITIONS)
            out.extend(f"{k.ljust(key_width)}  {v}" for k, v in METRIC_DEFINITIONS.items())
            out.extend(
                [
                    "total: sum over joints (iae, ise, itae, torque_variation); max over the moving",
                    "       joints, nan if one of them is nan (overshoot, rise_time, settling_time);",
                    "       max (peak_torque); max |.| (steady_state_error); RMS over all joints and",
                    "       samples (rms_error, torque_rms)",
                ]
            )
            if (self.band, self.rise_low, self.rise_high, self.window) != (0.02, 0.1, 0.9, 0.05):
                out.append(
                    f"settings: band={self.band:g}, rise {self.rise_low:g}-{self.rise_high:g}, "
                    f"window={self.window:g} (the definitions above quote the defaults)"
                )
        return "\n".join(out)


def _max_moving(values: Array, moving: NDArray[np.bool_]) -> float:
    """Max over the moving joints, nan if none moves or any of their values is nan."""
    if not np.any(moving):
        return math.nan
    return float(np.max(values[moving]))  # np.max propagates nan


def _check_result(result: SimulationResult) -> tuple[Array, Array, Array, Array, Array]:
    """Validate the arrays of ``result`` used here; return t, q, q_ref, tau, controller_time."""
    if not isinstance(result, SimulationResult):
        raise InvalidTypeError(f"result must be a SimulationResult, got {type(result).__name__}")
    t = _time(result.t, "result.t")
    k = t.shape[0]
    arrays: dict[str, Array] = {}
    for name, rows in (("q", k), ("q_ref", k), ("tau", k - 1)):
        arr = np.asarray(getattr(result, name), dtype=float)
        if arr.ndim != 2 or arr.shape[0] != rows or arr.shape[1] < 1:
            raise InvalidParameterError(
                f"result.{name} must have shape ({rows}, n) with n >= 1, got shape {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            raise InvalidParameterError(f"result.{name} must be finite")
        arrays[name] = arr
    n = arrays["q"].shape[1]
    for name in ("q_ref", "tau"):
        if arrays[name].shape[1] != n:
            raise InvalidParameterError(
                f"result.{name} must have n = {n} columns (like result.q), "
                f"got {arrays[name].shape[1]}"
            )
    ct = np.asarray(result.controller_time, dtype=float)
    if ct.shape != (k - 1,):
        raise InvalidParameterError(
            f"result.controller_time must have shape ({k - 1},), got shape {ct.shape}"
        )
    if not np.all(np.isfinite(ct)):
        raise InvalidParameterError("result.controller_time must be finite")
    return t, arrays["q"], arrays["q_ref"], arrays["tau"], ct


def compute_metrics(
    result: SimulationResult,
    *,
    band: float = 0.02,
    low: float = 0.1,
    high: float = 0.9,
    window: float = 0.05,
) -> Metrics:
    """Compute every metric of a run, joint by joint, plus totals over joints.

    For joint j the move goes from the initial position ``q[0, j]`` to the final reference
    ``q_ref[-1, j]``; the error is ``e = q_ref - q`` (sampled at the N + 1 instants) and the
    torque ``tau[:, j]`` is held over the N intervals. The step-response metrics describe a
    set-point (step) move; for a trajectory-tracking run they still follow these definitions but
    are rarely meaningful, use the error indices there.

    Parameters
    ----------
    result : SimulationResult
        The run. A run that stopped early (``completed=False``) is measured on the part that was
        recorded.
    band : float
        Settling band, fraction of the move (see :func:`settling_time`).
    low, high : float
        Rise-time levels, fractions of the move (see :func:`rise_time`).
    window : float
        Steady-state window, fraction of the record (see :func:`steady_state_error`).

    Returns
    -------
    Metrics
        Per-joint arrays, totals (see :class:`Metrics` for how each total is formed) and the mean
        and max controller time per call.
    """
    t, q, q_ref, tau, ct = _check_result(result)
    # check the settings once, so that an error names them even for a zero-size move
    band = _fraction("band", band, low_open=True, high_open=True)
    low = _fraction("low", low, low_open=False, high_open=True)
    high = _fraction("high", high, low_open=True, high_open=False)
    if not low < high:
        raise InvalidParameterError(f"low must be < high, got low={low!r}, high={high!r}")
    window = _fraction("window", window, low_open=True, high_open=False)

    n = q.shape[1]
    e = q_ref - q
    values: dict[str, Array] = {name: np.empty(n) for name in JOINT_METRICS}
    for j in range(n):
        y, target, start = q[:, j], float(q_ref[-1, j]), float(q[0, j])
        ej, tj = e[:, j], tau[:, j]
        values["overshoot"][j] = overshoot(t, y, target, start)
        values["rise_time"][j] = rise_time(t, y, target, start, low=low, high=high)
        values["settling_time"][j] = settling_time(t, y, target, start, band=band)
        values["steady_state_error"][j] = steady_state_error(t, ej, window=window)
        values["iae"][j] = iae(t, ej)
        values["ise"][j] = ise(t, ej)
        values["itae"][j] = itae(t, ej)
        values["rms_error"][j] = rms(ej)
        values["torque_rms"][j] = torque_rms(tj, t)
        values["peak_torque"][j] = peak_torque(tj)
        values["torque_variation"][j] = total_variation(tj)

    moving = q_ref[-1, :] != q[0, :]
    totals = {
        "overshoot": _max_moving(values["overshoot"], moving),
        "rise_time": _max_moving(values["rise_time"], moving),
        "settling_time": _max_moving(values["settling_time"], moving),
        "steady_state_error": float(np.max(np.abs(values["steady_state_error"]))),
        "iae": float(np.sum(values["iae"])),
        "ise": float(np.sum(values["ise"])),
        "itae": float(np.sum(values["itae"])),
        "rms_error": float(np.sqrt(np.mean(values["rms_error"] ** 2))),
        "torque_rms": float(np.sqrt(np.mean(values["torque_rms"] ** 2))),
        "peak_torque": float(np.max(values["peak_torque"])),
        "torque_variation": float(np.sum(values["torque_variation"])),
    }
    return Metrics(
        overshoot=values["overshoot"],
        rise_time=values["rise_time"],
        settling_time=values["settling_time"],
        steady_state_error=values["steady_state_error"],
        iae=values["iae"],
        ise=values["ise"],
        itae=values["itae"],
        rms_error=values["rms_error"],
        torque_rms=values["torque_rms"],
        peak_torque=values["peak_torque"],
        torque_variation=values["torque_variation"],
        totals=totals,
        controller_time_mean=float(np.mean(ct)),
        controller_time_max=float(np.max(ct)),
        band=band,
        rise_low=low,
        rise_high=high,
        window=window,
    )
