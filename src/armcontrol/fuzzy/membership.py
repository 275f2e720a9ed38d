"""Membership functions of the fuzzy systems (Piltan et al. 2011, eq 38-40).

Three shapes are provided, each both as a small frozen dataclass (one fuzzy set, callable on
arrays) and as a vectorised function over arrays of parameters:

* Gaussian, in the paper's form of eq 40, ``mu(x) = exp(-((x - alpha) / delta)^2)``.  There is
  **no** factor 1/2 in the exponent: ``delta`` is *not* a standard deviation (a Gaussian with
  standard deviation ``sigma`` has ``delta = sqrt(2) * sigma``).
* triangular ``(a, b, c)`` with ``a <= b <= c``, peak 1 at ``b``, zero outside ``(a, c)``.
* trapezoidal ``(a, b, c, d)`` with ``a <= b <= c <= d``, 1 on ``[b, c]``, zero outside
  ``(a, d)``.

Degenerate edges are allowed: ``a == b`` gives a vertical left edge (membership 1 from ``b`` on),
``c == d`` a vertical right edge, and ``a == b == c`` a singleton.  All parameters must be
finite.

Every function is also available in the log domain (:meth:`GaussianMF.log_membership`, ...),
which the rule bases use to stay finite far outside all sets (see
:mod:`armcontrol.fuzzy.rulebase`).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._types import Array
from .._validation import as_float_array, as_int, as_positive, as_scalar
from ..errors import InvalidParameterError

__all__ = [
    "GaussianMF",
    "MembershipFunction",
    "TrapezoidalMF",
    "TriangularMF",
    "evenly_spaced_gaussians",
    "gaussian",
    "log_gaussian",
    "trapezoidal",
    "triangular",
]


# --------------------------------------------------------------------------------------------
# validation helpers (arrays of any shape)
# --------------------------------------------------------------------------------------------


def _as_float_array(name: str, value: ArrayLike) -> Array:
    """Return ``value`` as a finite float array of any shape."""
    arr = as_float_array(name, value)  # a string, bool or None is a wrong type, not a value
    if not np.all(np.isfinite(arr)):
        raise InvalidParameterError(f"{name} must be finite (no NaN or inf), got {arr}")
    return arr


def _as_widths(name: str, value: ArrayLike) -> Array:
    """Return ``value`` as a finite, strictly positive float array."""
    arr = _as_float_array(name, value)
    if np.any(arr <= 0):
        raise InvalidParameterError(f"{name} must be > 0 everywhere, got {arr}")
    return arr


def _check_ordered(names: tuple[str, ...], arrays: tuple[Array, ...]) -> None:
    """Check ``arrays[0] <= arrays[1] <= ...`` elementwise (after broadcasting)."""
    try:
        np.broadcast_shapes(*(a.shape for a in arrays))
    except ValueError as exc:
        shapes = ", ".join(f"{n}{a.shape}" for n, a in zip(names, arrays, strict=True))
        raise InvalidParameterError(
            f"{', '.join(names)} must have broadcast-compatible shapes, got {shapes}"
        ) from exc
    for (n0, a0), (n1, a1) in itertools.pairwise(zip(names, arrays, strict=True)):
        if np.any(a0 > a1):
            chain = " <= ".join(names)
            raise InvalidParameterError(
                f"{n0} must be <= {n1} (expected {chain}), got {n0}={a0}, {n1}={a1}"
            )


def _as_input(x: ArrayLike) -> Array:
    """Return the evaluation point(s) ``x`` as a float array; NaN is rejected."""
    arr = as_float_array("x", x)
    if np.any(np.isnan(arr)):
        raise InvalidParameterError(f"x must not contain NaN, got {arr}")
    return arr


# --------------------------------------------------------------------------------------------
# unchecked kernels (shared with rulebase.py)
# --------------------------------------------------------------------------------------------


_D_MAX = 1e300
"""Squared normalised distances are capped at _D_MAX so that they stay finite (no inf - inf)."""


def _log_gaussian_unchecked(x: Any, centers: Any, widths: Any) -> Any:
    with np.errstate(over="ignore"):
        z = (x - centers) / widths
        d = z * z
    return -np.minimum(d, _D_MAX)


def _trapezoidal_unchecked(x: Any, a: Any, b: Any, c: Any, d: Any) -> Any:
    """Trapezoid with possibly vertical edges; parameters already checked ``a<=b<=c<=d``."""
    x = np.asarray(x, dtype=float)
    left_w = b - a
    right_w = d - c
    rising = left_w > 0
    falling = right_w > 0
    # Safe denominators: where an edge is vertical the ramp is replaced by a step.  Overflow
    # (|x| ~ 1e308) gives +-inf ramps, which the clip below maps correctly to 0 or 1.
    with np.errstate(over="ignore"):
        left_ramp = (x - a) / np.where(rising, left_w, 1.0)
        right_ramp = (d - x) / np.where(falling, right_w, 1.0)
    left = np.where(rising, left_ramp, np.where(x >= b, 1.0, 0.0))
    right = np.where(falling, right_ramp, np.where(x <= c, 1.0, 0.0))
    return np.clip(np.minimum(left, right), 0.0, 1.0)


def _log_of_membership(mu: Any) -> Any:
    with np.errstate(divide="ignore"):
        return np.log(mu)


# --------------------------------------------------------------------------------------------
# vectorised public functions
# --------------------------------------------------------------------------------------------


def gaussian(x: ArrayLike, centers: ArrayLike, widths: ArrayLike) -> Array:
    """Gaussian membership of eq 40, broadcast over ``x``, ``centers`` and ``widths``.

    ``mu(x) = exp(-((x - alpha) / delta)^2)`` with ``alpha = centers`` and ``delta = widths``
    (no factor 1/2 in the exponent).

    Parameters
    ----------
    x : array_like
        Evaluation points; NumPy broadcasting applies, e.g. ``x`` of shape ``(..., 1)`` against
        ``centers`` of shape ``(M,)`` gives shape ``(..., M)``.  ``+-inf`` gives membership 0.
    centers : array_like
        Centres ``alpha`` (finite).
    widths : array_like
        Widths ``delta`` (finite, > 0).

    Returns
    -------
    ndarray
        Membership values in ``[0, 1]`` of the broadcast shape.

    Raises
    ------
    InvalidTypeError
        If ``x`` or a parameter is not a number or an array of numbers.
    InvalidParameterError
        If ``widths`` is not > 0, any parameter is not finite, ``x`` contains NaN, or the shapes
        do not broadcast.
    """
    return np.exp(log_gaussian(x, centers, widths))


def log_gaussian(x: ArrayLike, centers: ArrayLike, widths: ArrayLike) -> Array:
    """Natural logarithm of :func:`gaussian`, ``-((x - centers) / widths)^2`` (eq 40).

    Finite for every finite ``x`` even where :func:`gaussian` underflows to 0, which is what the
    rule bases use for their numerically stable normalisation.  To stay finite when the square
    would overflow, ``((x - centers) / widths)^2`` is capped at ``1e300`` (the log-membership
    is bounded below by ``-1e300``; the membership itself is 0 there anyway).  Parameters and
    errors as in :func:`gaussian`.
    """
    xa = _as_input(x)
    c = _as_float_array("centers", centers)
    w = _as_widths("widths", widths)
    try:
        np.broadcast_shapes(xa.shape, c.shape, w.shape)
    except ValueError as exc:
        raise InvalidParameterError(
            f"x, centers and widths must have broadcast-compatible shapes, got x{xa.shape}, "
            f"centers{c.shape}, widths{w.shape}"
        ) from exc
    return np.asarray(_log_gaussian_unchecked(xa, c, w), dtype=float)


def triangular(x: ArrayLike, a: ArrayLike, b: ArrayLike, c: ArrayLike) -> Array:
    """Triangular membership, broadcast over ``x`` and the parameters.

    ``mu = max(0, min((x - a) / (b - a), (c - x) / (c - b)))``: 0 outside ``(a, c)``, 1 at
    ``b``.  A vertical edge (``a == b`` or ``b == c``) is a step.

    Parameters
    ----------
    x : array_like
        Evaluation points.
    a, b, c : array_like
        Left foot, peak and right foot, finite with ``a <= b <= c`` elementwise.

    Returns
    -------
    ndarray
        Membership values in ``[0, 1]`` of the broadcast shape.

    Raises
    ------
    InvalidTypeError
        If ``x`` or a parameter is not a number or an array of numbers.
    InvalidParameterError
        If a parameter is not finite, the order ``a <= b <= c`` is violated, ``x`` contains NaN
        or the shapes do not broadcast.
    """
    xa = _as_input(x)
    pa, pb, pc = (_as_float_array(n, v) for n, v in (("a", a), ("b", b), ("c", c)))
    _check_ordered(("a", "b", "c"), (pa, pb, pc))
    _check_broadcast(xa, pa, pb, pc)
    return np.asarray(_trapezoidal_unchecked(xa, pa, pb, pb, pc), dtype=float)


def trapezoidal(x: ArrayLike, a: ArrayLike, b: ArrayLike, c: ArrayLike, d: ArrayLike) -> Array:
    """Trapezoidal membership, broadcast over ``x`` and the parameters.

    ``mu = max(0, min((x - a) / (b - a), 1, (d - x) / (d - c)))``: 0 outside ``(a, d)``, 1 on
    ``[b, c]``.  A vertical edge (``a == b`` or ``c == d``) is a step.

    Parameters
    ----------
    x : array_like
        Evaluation points.
    a, b, c, d : array_like
        Corners, finite with ``a <= b <= c <= d`` elementwise.

    Returns
    -------
    ndarray
        Membership values in ``[0, 1]`` of the broadcast shape.

    Raises
    ------
    InvalidTypeError
        If ``x`` or a parameter is not a number or an array of numbers.
    InvalidParameterError
        If a parameter is not finite, the order ``a <= b <= c <= d`` is violated, ``x``
        contains NaN or the shapes do not broadcast.
    """
    xa = _as_input(x)
    params = tuple(_as_float_array(n, v) for n, v in (("a", a), ("b", b), ("c", c), ("d", d)))
    _check_ordered(("a", "b", "c", "d"), params)
    _check_broadcast(xa, *params)
    return np.asarray(_trapezoidal_unchecked(xa, *params), dtype=float)


def _check_broadcast(x: Array, *params: Array) -> None:
    # the parameters broadcast together (checked by _check_ordered); x must join them
    shape = np.broadcast_shapes(*(p.shape for p in params))
    try:
        np.broadcast_shapes(x.shape, shape)
    except ValueError as exc:
        raise InvalidParameterError(
            f"x must broadcast against the membership parameters, got x{x.shape} and "
            f"parameters of shape {shape}"
        ) from exc


# --------------------------------------------------------------------------------------------
# single fuzzy sets
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class GaussianMF:
    """Gaussian fuzzy set of eq 40, ``mu(x) = exp(-((x - center) / width)^2)``.

    Parameters
    ----------
    center : float
        Centre ``alpha`` (finite).
    width : float
        Width ``delta`` (finite, > 0).  Not a standard deviation: ``width = sqrt(2) * sigma``.
    """

    center: float
    width: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", as_scalar("center", self.center))
        object.__setattr__(self, "width", as_positive("width", self.width))

    def __call__(self, x: ArrayLike) -> Array:
        """Membership of ``x`` (any shape; returns the same shape)."""
        return np.exp(self.log_membership(x))

    def log_membership(self, x: ArrayLike) -> Array:
        """``log mu(x) = -((x - center) / width)^2``, finite for every finite ``x``."""
        return np.asarray(
            _log_gaussian_unchecked(_as_input(x), self.center, self.width), dtype=float
        )


@dataclass(frozen=True)
class TriangularMF:
    """Triangular fuzzy set with feet ``a``, ``c`` and peak ``b`` (``a <= b <= c``, finite)."""

    a: float
    b: float
    c: float

    def __post_init__(self) -> None:
        for name in ("a", "b", "c"):
            object.__setattr__(self, name, as_scalar(name, getattr(self, name)))
        _check_ordered(("a", "b", "c"), tuple(np.asarray(getattr(self, n)) for n in "abc"))

    def as_trapezoid(self) -> tuple[float, float, float, float]:
        """Corners ``(a, b, b, c)`` of the equivalent trapezoid."""
        return (self.a, self.b, self.b, self.c)

    def __call__(self, x: ArrayLike) -> Array:
        """Membership of ``x`` (any shape; returns the same shape)."""
        return np.asarray(_trapezoidal_unchecked(_as_input(x), *self.as_trapezoid()), dtype=float)

    def log_membership(self, x: ArrayLike) -> Array:
        """``log mu(x)``; ``-inf`` outside ``(a, c)``."""
        return np.asarray(_log_of_membership(self(x)), dtype=float)


@dataclass(frozen=True)
class TrapezoidalMF:
    """Trapezoidal fuzzy set with corners ``a <= b <= c <= d`` (finite), 1 on ``[b, c]``."""

    a: float
    b: float
    c: float
    d: float

    def __post_init__(self) -> None:
        for name in ("a", "b", "c", "d"):
            object.__setattr__(self, name, as_scalar(name, getattr(self, name)))
        _check_ordered(("a", "b", "c", "d"), tuple(np.asarray(getattr(self, n)) for n in "abcd"))

    def as_trapezoid(self) -> tuple[float, float, float, float]:
        """Corners ``(a, b, c, d)``."""
        return (self.a, self.b, self.c, self.d)

    def __call__(self, x: ArrayLike) -> Array:
        """Membership of ``x`` (any shape; returns the same shape)."""
        return np.asarray(_trapezoidal_unchecked(_as_input(x), *self.as_trapezoid()), dtype=float)

    def log_membership(self, x: ArrayLike) -> Array:
        """``log mu(x)``; ``-inf`` outside ``(a, d)``."""
        return np.asarray(_log_of_membership(self(x)), dtype=float)


MembershipFunction = GaussianMF | TriangularMF | TrapezoidalMF
"""Any of the fuzzy-set types accepted by :class:`~armcontrol.fuzzy.rulebase.RuleBase`."""


# --------------------------------------------------------------------------------------------
# partitions
# --------------------------------------------------------------------------------------------


def evenly_spaced_gaussians(
    low: float, high: float, m: int, overlap: float = 0.5
) -> tuple[Array, Array]:
    """Centres and widths of ``m`` Gaussian sets (eq 40) spread evenly over ``[low, high]``.

    Width rule: with spacing ``h = (high - low) / (m - 1)`` between neighbouring centres, all
    widths are

    ``delta = h / (2 * sqrt(ln(1 / overlap)))``,

    so that two neighbouring sets cross half-way between their centres at membership exactly
    ``overlap`` (``exp(-(h / (2 delta))^2) = overlap``).  The default ``overlap = 0.5`` gives
    ``delta ~= 0.6006 h``.  For ``m == 1`` the single set is centred at ``(low + high) / 2`` and
    has membership ``overlap`` at ``low`` and ``high`` (``h`` is taken as ``high - low``).

    Parameters
    ----------
    low, high : float
        Bounds of the universe of discourse, finite, ``low < high``.
    m : int
        Number of sets, >= 1.
    overlap : float, optional
        Membership value at which neighbouring sets cross, in the open interval ``(0, 1)``.

    Returns
    -------
    centers : ndarray, shape (m,)
        Increasing centres; ``centers[0] == low`` and ``centers[-1] == high`` for ``m >= 2``.
    widths : ndarray, shape (m,)
        Equal widths.

    Raises
    ------
    InvalidTypeError
        If ``low``, ``high`` or ``overlap`` is not a number, or ``m`` not an integer.
    InvalidParameterError
        If ``low``/``high`` are not finite or ``low >= high``, ``m`` is not an integer >= 1, or
        ``overlap`` is not in ``(0, 1)``.
    """
    lo = as_scalar("low", low)
    hi = as_scalar("high", high)
    if not lo < hi:
        raise InvalidParameterError(f"high must be > low, got low={lo!r}, high={hi!r}")
    m = as_int("m", m, minimum=1)
    ov = as_scalar("overlap", overlap)
    if not 0.0 < ov < 1.0:
        raise InvalidParameterError(f"overlap must be in the open interval (0, 1), got {overlap!r}")
    if m == 1:
        centers = np.array([0.5 * (lo + hi)])
        spacing = hi - lo
    else:
        centers = np.linspace(lo, hi, m)
        spacing = (hi - lo) / (m - 1)
    width = spacing / (2.0 * np.sqrt(np.log(1.0 / ov)))
    return centers, np.full(m, width)
