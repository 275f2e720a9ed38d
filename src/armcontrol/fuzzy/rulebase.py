"""Zero-order Takagi-Sugeno fuzzy systems (Piltan et al. 2011, eq 41-45 and 53-54).

A zero-order TSK system with product inference and weighted-average defuzzification is

``f(x) = sum_l theta_l prod_i mu_i^l(x_i) / sum_l prod_i mu_i^l(x_i) = theta^T zeta(x)``  (eq 44)

with the normalised firing strengths (fuzzy basis functions, eq 45)

``zeta_l(x) = prod_i mu_i^l(x_i) / sum_k prod_i mu_i^k(x_i)``.

Three entry points:

:class:`GridRuleBase`
    Gaussian sets per input and the *full grid* of rules.  For a full grid the denominator
    factorises, ``sum_k prod_i mu_i^k = prod_i sum_j mu_ij``, hence ``zeta`` is the outer
    product over inputs of the per-input normalised memberships
    ``phi_ij = mu_ij / sum_k mu_ik``.  Evaluation is a chain of ``p`` tensor contractions of the
    consequent tensor with the ``phi_i``; neither a loop over rules nor the ``R = prod m_i``
    vector ``zeta`` is needed (unless asked for with :meth:`GridRuleBase.firing_strengths`).
:class:`RuleBase`
    A general, sparse rule list; each rule uses one membership function per input or ``None``
    ("don't care").  Memberships are evaluated once per distinct set and input, in the log
    domain, and gathered into the rules with integer indexing.
:func:`normalized_gaussian_basis`
    The single-input, per-joint basis of eq 54 used by the adaptive controllers.

Numerical safety
----------------
Far from every set, Gaussian memberships underflow to 0 and the quotient in eq 44 becomes
``0 / 0``.  All Gaussian computations here are done in the log domain: per input (grid, eq 54)
or per evaluation point (general rule base) the largest log-membership is subtracted before
exponentiating.  This multiplies numerator and denominator of eq 44 by the same positive
factor, so ``zeta`` is unchanged mathematically, while the largest term becomes exactly
``exp(0) = 1`` and the denominator is >= 1.  Consequently outputs are finite for every finite
input: far outside the sets ``zeta`` tends to the indicator of the set with the smallest
normalised distance ``|x - center| / width`` (for equal widths: the nearest centre) and the
output to that rule's consequent.

Triangular and trapezoidal sets have compact support, so in a :class:`RuleBase` an input can
genuinely activate no rule.  This is reported, never returned as NaN: by default an
:class:`~armcontrol.errors.InvalidParameterError` naming ``x`` is raised; with
``no_fire="zero"`` the firing strengths and the output at such points are 0 (the convention of
simpful's Sugeno inference).  Inputs must be finite (NaN/inf raise).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._types import Array
from .._validation import as_float_array, as_int, as_vector, one_of
from ..errors import InvalidParameterError, InvalidTypeError
from .membership import (
    _D_MAX,
    GaussianMF,
    MembershipFunction,
    TrapezoidalMF,
    TriangularMF,
    _as_float_array,
    _as_widths,
    _log_gaussian_unchecked,
    _log_of_membership,
    _trapezoidal_unchecked,
    evenly_spaced_gaussians,
)

__all__ = ["MEMBERSHIPS", "GridRuleBase", "RuleBase", "normalized_gaussian_basis"]

#: Set shapes of a :class:`GridRuleBase`.
MEMBERSHIPS = ("gaussian", "triangular")

#: Floats of the first contraction of one chunk of points in :meth:`GridRuleBase.__call__`
#: (64 MiB).
_CONTRACTION_FLOATS = 1 << 23

#: The largest float: the outer edge of a triangular partition's shoulder sets, so that they
#: are finite trapezoids (:meth:`GridRuleBase.to_rule_base`).
_FAR = float(np.finfo(float).max)


# --------------------------------------------------------------------------------------------
# eq 54: per-joint normalised Gaussian basis
# --------------------------------------------------------------------------------------------


def normalized_gaussian_basis(
    x: ArrayLike, centers: ArrayLike, widths: ArrayLike, *, validate: bool = True
) -> Array:
    """Normalised Gaussian fuzzy basis of eq 54, one small SISO fuzzy system per row.

    ``zeta_j^i(S_j) = mu_i(S_j) / sum_k mu_k(S_j)`` with ``mu`` the Gaussian of eq 40,
    ``mu_i(s) = exp(-((s - alpha_i) / delta_i)^2)``.

    Computed as ``exp(d_min - d) / sum(exp(d_min - d))`` with ``d = ((x - alpha) / delta)^2``
    and ``d_min`` its minimum over the sets of each row, which equals the quotient above but
    cannot underflow to ``0 / 0``: the closest set (in normalised distance) always has weight
    1 before normalisation, and far outside all sets the row tends to its indicator.  (At
    astronomically large ``|x|``, where ``x - alpha`` rounds to the same value for several sets
    or ``((x - alpha) / delta)^2`` exceeds ``1e300`` and is capped, the tied sets share the
    weight; the result is still finite and sums to 1.  With ``validate=False`` NumPy may emit
    an overflow ``RuntimeWarning`` in that regime; with validation it is silenced.)

    Parameters
    ----------
    x : array_like, shape (n,)
        One input per system, e.g. the sliding surfaces ``S_j`` of the ``n`` joints.  More
        generally any shape ``S``; the last axis of the parameters is the set axis.
    centers, widths : array_like, shape (n, M)
        Centres ``alpha`` and widths ``delta > 0`` of the ``M`` sets of each system.  Anything
        broadcastable against ``x[..., None]`` is accepted, e.g. shape ``(M,)`` for the same
        sets in every row.
    validate : bool, optional
        Check finiteness, positivity and shapes (default).  Pass ``False`` in a hot loop with
        parameters checked once beforehand; then invalid input propagates as NaN.

    Returns
    -------
    ndarray, shape (n, M)
        Non-negative, each row sums to 1.

    Raises
    ------
    InvalidParameterError
        With ``validate=True``: if ``x``, ``centers`` or ``widths`` are not finite, ``widths``
        is not > 0, or the shapes do not broadcast.
    """
    if validate:
        x = _as_float_array("x", x)
        centers = _as_float_array("centers", centers)
        widths = _as_widths("widths", widths)
        try:
            shape = np.broadcast_shapes((*x.shape, 1), centers.shape, widths.shape)
        except ValueError as exc:
            raise InvalidParameterError(
                f"centers and widths must have shape (n, M) matching x of shape (n,), got "
                f"x{x.shape}, centers{centers.shape}, widths{widths.shape}"
            ) from exc
        if len(shape) == 0 or shape[-1] == 0:
            raise InvalidParameterError(
                f"centers must have a non-empty last (set) axis, got shape {centers.shape}"
            )
        with np.errstate(over="ignore"):
            return _basis_unchecked(x, centers, widths)
    return _basis_unchecked(x, centers, widths)


def _basis_unchecked(x: ArrayLike, centers: ArrayLike, widths: ArrayLike) -> Array:
    xa = np.asarray(x, dtype=float)
    z = (xa[..., None] - np.asarray(centers, dtype=float)) / np.asarray(widths, dtype=float)
    d = z * z
    np.minimum(d, _D_MAX, out=d)  # finite even if z overflowed (|x| ~ 1e154 / delta)
    e = np.subtract(d.min(axis=-1, keepdims=True), d, out=d)
    np.exp(e, out=e)
    e /= e.sum(axis=-1, keepdims=True)
    return e


# --------------------------------------------------------------------------------------------
# shared helpers
# --------------------------------------------------------------------------------------------


def _as_points(x: ArrayLike, p: int) -> tuple[Array, tuple[int, ...]]:
    """Return ``x`` as ``(B, p)`` plus its leading (batch) shape."""
    arr = as_float_array("x", x)
    if arr.ndim == 0 and p == 1:
        arr = arr.reshape(1)
    if arr.ndim == 0 or arr.shape[-1] != p:
        raise InvalidParameterError(
            f"x must have shape ({p},) or (B, {p}) (one value per input), got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise InvalidParameterError(f"x must be finite (no NaN or inf), got {arr}")
    lead = arr.shape[:-1]
    return arr.reshape(-1, p), lead


def _split_output_shape(
    arr: Array, grid_shape: tuple[int, ...], n_rules: int, name: str = "consequents"
) -> tuple[Array, tuple[int, ...]]:
    """Interpret consequents given grid-shaped or flattened; return ``(flat, output_shape)``.

    Accepted shapes: ``grid_shape``, ``grid_shape + (n_out,)``, ``(R,)``, ``(R, n_out)``.
    """
    p = len(grid_shape)
    if arr.shape == grid_shape:
        out: tuple[int, ...] = ()
    elif arr.ndim == p + 1 and arr.shape[:p] == grid_shape:
        out = arr.shape[p:]
    elif arr.shape == (n_rules,):
        out = ()
    elif arr.ndim == 2 and arr.shape[0] == n_rules:
        out = arr.shape[1:]
    else:
        grid = ", ".join(str(m) for m in grid_shape)
        raise InvalidParameterError(
            f"{name} must have shape ({grid}) or ({grid}, n_out) (or flattened ({n_rules},) "
            f"/ ({n_rules}, n_out)), got shape {arr.shape}"
        )
    if out and out[0] == 0:
        raise InvalidParameterError(f"{name} must have n_out >= 1, got shape {arr.shape}")
    return arr.reshape((n_rules, *out)), out


def _readonly(arr: Array) -> Array:
    arr = np.array(arr, dtype=float, copy=True)
    arr.flags.writeable = False
    return arr


def _finish(values: Array, lead: tuple[int, ...], tail: tuple[int, ...]) -> Any:
    """Reshape a ``(B, *tail)`` result to ``lead + tail``; a 0-d result becomes a scalar."""
    res = values.reshape(lead + tail)
    return res[()] if res.ndim == 0 else res


# --------------------------------------------------------------------------------------------
# triangular partitions
# --------------------------------------------------------------------------------------------


def _hat_memberships(xi: Array, centers: Array) -> Array:
    """``(B, m)`` memberships of the triangular partition on ``centers`` at ``xi`` ``(B,)``.

    Two neighbouring sets share each point (weights ``1 - t`` and ``t``); beyond the end
    centres the end set has membership 1.
    """
    m = centers.shape[0]
    x = np.clip(xi, centers[0], centers[-1])
    k = np.clip(np.searchsorted(centers, x, side="right") - 1, 0, m - 2)
    t = (x - centers[k]) / (centers[k + 1] - centers[k])
    out = np.zeros((xi.shape[0], m))
    rows = np.arange(xi.shape[0])
    out[rows, k] = 1.0 - t
    out[rows, k + 1] += t
    return out


def _triangular_partition(centers: Array) -> list[MembershipFunction]:
    """The sets of a triangular partition as membership-function objects."""
    c = [float(v) for v in centers]
    sets: list[MembershipFunction] = [TrapezoidalMF(-_FAR, -_FAR, c[0], c[1])]
    sets += [TriangularMF(c[j - 1], c[j], c[j + 1]) for j in range(1, len(c) - 1)]
    sets.append(TrapezoidalMF(c[-2], c[-1], _FAR, _FAR))
    return sets


# --------------------------------------------------------------------------------------------
# grid rule base
# --------------------------------------------------------------------------------------------


class GridRuleBase:
    """Zero-order TSK system on the full grid of sets (eq 44, product inference).

    Input ``i`` has ``m_i`` fuzzy sets with centres ``centers[i]``; there is one rule per
    combination ``(j_1, ..., j_p)``,

    ``IF x_1 is A_1^{j_1} AND ... AND x_p is A_p^{j_p} THEN f = theta[j_1, ..., j_p]``,

    so ``R = prod m_i`` rules.  Rules are numbered in C order of the grid (the last input's set
    index varies fastest), the order used by :meth:`firing_strengths`, :meth:`rule_centers`
    and :attr:`theta`.  The sets are one of

    ``"gaussian"`` (default)
        The Gaussians of eq 40 with widths ``widths[i]``.
    ``"triangular"``
        A triangular partition (Ruspini): set ``j`` peaks at ``c_j`` and has its feet at the
        neighbouring centres ``c_{j-1}``, ``c_{j+1}``; the two end sets are shoulders that stay
        at 1 beyond the end centres.  At every ``x`` at most two sets per input are non-zero
        and they sum to 1, so the firing strengths of the grid already sum to 1 and ``f`` is
        the multilinear interpolation of the consequents between the rule centres: exactly
        ``theta`` at a rule centre, and held at the edge values outside the grid.  Centres
        must be strictly increasing, at least two per input; ``widths`` must be ``None``.

    Because the grid denominator factorises, ``zeta(x) = phi_1(x_1) (x) ... (x) phi_p(x_p)``
    (outer product of the per-input normalised memberships, eq 54 for Gaussians), and ``f(x)``
    is computed as ``p`` successive contractions of the consequent tensor, costing
    ``O(B R n_out)`` flops without a loop over rules.  See the module docstring for the
    (log-domain) numerical safety: outputs are finite for every finite input.

    Parameters
    ----------
    centers : sequence of array_like, each of shape (m_i,)
        Centres of the sets of each input (finite); ``p = len(centers) >= 1``.
    widths : sequence of array_like, each of shape (m_i,), or None
        Gaussian widths ``delta > 0`` matching ``centers``; a scalar is broadcast to
        ``(m_i,)``.  ``None`` for triangular sets.
    consequents : array_like, shape (m_1, ..., m_p) or (m_1, ..., m_p, n_out)
        Constant consequents ``theta`` (finite).  Flattened ``(R,)`` / ``(R, n_out)`` in C
        order is accepted too.  Without an output axis the system is scalar-valued.
    membership : {"gaussian", "triangular"}, optional
        Shape of the sets (see above).

    Raises
    ------
    InvalidParameterError
        On empty or non-finite centres, non-positive widths, mismatched lengths, or
        consequents of the wrong shape; for triangular sets, on fewer than two or not strictly
        increasing centres or widths that are not ``None``; the message names the parameter.
    """

    def __init__(
        self,
        centers: Sequence[ArrayLike],
        widths: Sequence[ArrayLike] | None,
        consequents: ArrayLike,
        *,
        membership: str = "gaussian",
    ) -> None:
        self._init_sets(centers, widths, membership)
        theta = _as_float_array("consequents", consequents)
        flat, out = _split_output_shape(theta, self._grid_shape, self._n_rules)
        self._output_shape = out
        self._consequents = _readonly(flat.reshape(self._grid_shape + out))

    @classmethod
    def _from_owned(
        cls,
        centers: Sequence[ArrayLike],
        widths: Sequence[ArrayLike] | None,
        consequents: Array,
        membership: str,
    ) -> GridRuleBase:
        """A rule base that takes ownership of ``consequents`` instead of copying it.

        For tables built in this package (e.g. fitted in chunks), where a copy would double
        the peak memory: the sets are checked as by the constructor; ``consequents`` must be a
        finite float64 array of shape ``grid_shape + (n_out,)``, and is made read-only in place.
        """
        new = object.__new__(cls)
        new._init_sets(centers, widths, membership)
        shape = new._grid_shape
        if (
            not isinstance(consequents, np.ndarray)
            or consequents.dtype != np.float64
            or consequents.ndim != len(shape) + 1
            or consequents.shape[:-1] != shape
            or consequents.shape[-1] < 1
            or not consequents.flags.c_contiguous
        ):
            raise InvalidParameterError(
                f"consequents must be a C-contiguous float64 array of shape {shape} + (n_out,), "
                f"got {getattr(consequents, 'shape', consequents)!r}"
            )
        if not np.isfinite(consequents).all():
            raise InvalidParameterError("consequents must be finite (no NaN or inf)")
        consequents.flags.writeable = False
        new._output_shape = consequents.shape[-1:]
        new._consequents = consequents
        return new

    def _init_sets(
        self, centers: Sequence[ArrayLike], widths: Sequence[ArrayLike] | None, membership: str
    ) -> None:
        """Check and store the sets (everything but the consequents)."""
        self._membership = one_of("membership", membership, MEMBERSHIPS)
        triangular = self._membership == "triangular"
        if isinstance(centers, np.ndarray) and centers.ndim == 1:
            raise InvalidParameterError(
                "centers must be a sequence of per-input arrays (e.g. [c_1, c_2]), got a 1-D "
                "array; wrap it in a list for a single input"
            )
        try:
            p = len(centers)
        except TypeError as exc:
            raise InvalidTypeError(
                f"centers must be a sequence of per-input arrays, got {centers!r}"
            ) from exc
        if p < 1:
            raise InvalidParameterError("centers must contain at least one input, got 0")
        if triangular:
            if widths is not None:
                raise InvalidParameterError(
                    "widths must be None for triangular sets (their feet are the neighbouring "
                    f"centres), got {widths!r}"
                )
        else:
            if widths is None:
                raise InvalidParameterError(
                    "widths must be a sequence of per-input arrays for Gaussian sets, got None"
                )
            try:
                n_w = len(widths)
            except TypeError as exc:
                raise InvalidTypeError(
                    f"widths must be a sequence of per-input arrays, got {widths!r}"
                ) from exc
            if n_w != p:
                raise InvalidParameterError(
                    f"widths must have one entry per input ({p}, as centers), got {n_w}"
                )
        gauss_widths: Sequence[ArrayLike] = () if widths is None else widths
        cs: list[Array] = []
        ws: list[Array] = []
        for i in range(p):
            c = _as_float_array(f"centers[{i}]", centers[i])
            if c.ndim != 1 or c.size == 0:
                raise InvalidParameterError(
                    f"centers[{i}] must be a non-empty 1-D array (m_i,), got shape {c.shape}"
                )
            cs.append(_readonly(c))
            if triangular:
                if c.size < 2 or np.any(np.diff(c) <= 0):
                    raise InvalidParameterError(
                        f"centers[{i}] of triangular sets must be at least two strictly "
                        f"increasing values, got {c}"
                    )
                continue
            w = _as_widths(f"widths[{i}]", gauss_widths[i])
            if w.ndim == 0:
                w = np.full(c.shape, float(w))
            if w.shape != c.shape:
                raise InvalidParameterError(
                    f"widths[{i}] must have shape {c.shape} like centers[{i}], got {w.shape}"
                )
            ws.append(_readonly(w))
        self._centers = tuple(cs)
        self._widths: tuple[Array, ...] | None = None if triangular else tuple(ws)
        self._grid_shape = tuple(c.shape[0] for c in cs)
        self._n_rules = int(np.prod(self._grid_shape))
        self._init_concatenated()

    def _init_concatenated(self) -> None:
        # all sets of all inputs side by side, for evaluating every input in one pass
        self._cat_centers = _readonly(np.concatenate(self._centers))
        self._cat_widths = None if self._widths is None else _readonly(np.concatenate(self._widths))
        self._set_input = np.repeat(np.arange(len(self._grid_shape)), self._grid_shape)
        self._starts = np.concatenate(([0], np.cumsum(self._grid_shape)[:-1])).astype(np.intp)

    # ---- construction helpers -------------------------------------------------------------

    @classmethod
    def evenly_spaced(
        cls,
        low: ArrayLike,
        high: ArrayLike,
        m: int | Sequence[int],
        *,
        overlap: float = 0.5,
        consequents: ArrayLike | None = None,
        membership: str = "gaussian",
    ) -> GridRuleBase:
        """Grid of evenly spaced sets per input.

        Gaussian sets are :func:`~armcontrol.fuzzy.membership.evenly_spaced_gaussians`;
        triangular sets have their centres at ``numpy.linspace(low_i, high_i, m_i)``.

        Parameters
        ----------
        low, high : array_like, shape (p,)
            Bounds of each input's universe of discourse.
        m : int or sequence of int
            Sets per input (same for all inputs if an int); at least 2 for triangular sets.
        overlap : float, optional
            Crossing membership of neighbouring Gaussian sets, see
            ``evenly_spaced_gaussians`` (triangular neighbours always cross at 0.5).
        consequents : array_like, optional
            As in the constructor; zeros of the grid shape (scalar output) by default.
        membership : {"gaussian", "triangular"}, optional
            Shape of the sets (see the class docstring).
        """
        membership = one_of("membership", membership, MEMBERSHIPS)
        lo = as_vector("low", low)
        hi = as_vector("high", high, lo.shape[0])
        want = f"m must be an int or have one entry per input ({lo.shape[0]}), got {m!r}"
        if isinstance(m, (int, np.integer)):  # a bool too: as_int rejects it below
            ms = [m] * lo.shape[0]
        else:
            try:
                ms = list(m)
            except TypeError as exc:
                raise InvalidTypeError(want) from exc
        if len(ms) != lo.shape[0]:
            raise InvalidParameterError(want)
        if membership == "triangular":
            for i, k in enumerate(ms):
                as_int(f"m[{i}]" if len(ms) > 1 else "m", k, minimum=2)
            if not np.all(lo < hi):
                raise InvalidParameterError(f"high must be > low for every input, got {lo}, {hi}")
            centers = [np.linspace(a, b, k) for a, b, k in zip(lo, hi, ms, strict=True)]
            grid = tuple(len(c) for c in centers)
            theta = np.zeros(grid) if consequents is None else consequents
            return cls(centers, None, theta, membership="triangular")
        parts = [
            evenly_spaced_gaussians(a, b, k, overlap) for a, b, k in zip(lo, hi, ms, strict=True)
        ]
        grid = tuple(len(c) for c, _ in parts)
        theta = np.zeros(grid) if consequents is None else consequents
        return cls([c for c, _ in parts], [w for _, w in parts], theta)

    def with_consequents(self, theta: ArrayLike) -> GridRuleBase:
        """Return a new rule base with the same sets and consequents ``theta``.

        ``theta`` may have shape ``(m_1, ..., m_p)``, ``(m_1, ..., m_p, n_out)``, ``(R,)`` or
        ``(R, n_out)`` (C order of the grid); ``n_out`` may differ from the current one.
        """
        new = object.__new__(GridRuleBase)
        new.__dict__.update(self.__dict__)  # shares the (read-only) set arrays
        arr = _as_float_array("theta", theta)
        flat, out = _split_output_shape(arr, self._grid_shape, self._n_rules, "theta")
        new._output_shape = out
        new._consequents = _readonly(flat.reshape(self._grid_shape + out))
        return new

    def to_rule_base(self) -> RuleBase:
        """The same system as an explicit :class:`RuleBase` (``R`` rules, C order).

        Triangular partitions become :class:`TriangularMF` sets with trapezoidal shoulders at
        both ends (flat out to the largest float).
        """
        sets: list[list[MembershipFunction]]
        if self._widths is None:
            sets = [_triangular_partition(ci) for ci in self._centers]
        else:
            sets = [
                [GaussianMF(c, w) for c, w in zip(ci, wi, strict=True)]
                for ci, wi in zip(self._centers, self._widths, strict=True)
            ]
        antecedents = [list(rule) for rule in itertools.product(*sets)]
        return RuleBase(antecedents, self.theta)

    # ---- properties -----------------------------------------------------------------------

    @property
    def n_inputs(self) -> int:
        """Number of inputs ``p``."""
        return len(self._grid_shape)

    @property
    def n_rules(self) -> int:
        """Number of rules ``R = prod_i m_i``."""
        return self._n_rules

    @property
    def grid_shape(self) -> tuple[int, ...]:
        """``(m_1, ..., m_p)``."""
        return self._grid_shape

    @property
    def output_shape(self) -> tuple[int, ...]:
        """``()`` for a scalar system, ``(n_out,)`` otherwise."""
        return self._output_shape

    @property
    def centers(self) -> tuple[Array, ...]:
        """Per-input centres (read-only arrays)."""
        return self._centers

    @property
    def widths(self) -> tuple[Array, ...] | None:
        """Per-input Gaussian widths (read-only arrays); ``None`` for triangular sets."""
        return self._widths

    @property
    def membership(self) -> str:
        """Shape of the sets, ``"gaussian"`` or ``"triangular"``."""
        return self._membership

    @property
    def consequents(self) -> Array:
        """Consequents, shape ``grid_shape + output_shape`` (read-only)."""
        return self._consequents

    @property
    def theta(self) -> Array:
        """Consequents flattened in C order, shape ``(R,) + output_shape``; ``f = theta^T zeta``."""
        return self._consequents.reshape((self._n_rules, *self._output_shape))

    def rule_centers(self) -> Array:
        """Centres of all rules, shape ``(R, p)``, in the rule order of :meth:`firing_strengths`."""
        mesh = np.meshgrid(*self._centers, indexing="ij")
        return np.stack(mesh, axis=-1).reshape(self._n_rules, self.n_inputs)

    # ---- evaluation -----------------------------------------------------------------------

    def _phis(self, x2: Array) -> list[Array]:
        """Per-input normalised memberships ``phi_i`` (eq 54 per input), each ``(B, m_i)``.

        Triangular partitions are already normalised (two neighbouring sets per point).

        All inputs at once on the concatenated sets (``reduceat`` per input segment), i.e. a
        fixed handful of NumPy calls independent of ``p``; stable as
        :func:`normalized_gaussian_basis`.
        """
        if self._cat_widths is None:
            return [_hat_memberships(x2[:, i], c) for i, c in enumerate(self._centers)]
        inp, starts = self._set_input, self._starts
        with np.errstate(over="ignore"):
            z = (x2[:, inp] - self._cat_centers) / self._cat_widths
            d = z * z
        np.minimum(d, _D_MAX, out=d)
        e = np.subtract(np.minimum.reduceat(d, starts, axis=1)[:, inp], d, out=d)
        np.exp(e, out=e)
        e /= np.add.reduceat(e, starts, axis=1)[:, inp]
        return np.split(e, starts[1:], axis=1)

    def __call__(self, x: ArrayLike) -> Any:
        """Evaluate ``f(x)`` (eq 44).

        Parameters
        ----------
        x : array_like, shape (p,) or (B, p)
            One point or a batch (any leading shape is allowed).  For ``p == 1`` a scalar is
            accepted too.

        Returns
        -------
        ndarray or numpy.float64
            Shape ``output_shape`` for one point (a NumPy scalar if the system is scalar),
            ``(B,) + output_shape`` for a batch.
        """
        x2, lead = _as_points(x, self.n_inputs)
        # the first contraction has B * R * n_out / m_1 entries: points are taken in chunks
        # that keep it near _CONTRACTION_FLOATS (a grid of 5^12 rules would otherwise need
        # gigabytes for a handful of points)
        width = max(1, self._consequents.size // self._grid_shape[0])
        rows = max(1, _CONTRACTION_FLOATS // width)
        parts = [self._contract(x2[i : i + rows]) for i in range(0, x2.shape[0], rows)]
        t = parts[0] if len(parts) == 1 else np.concatenate(parts)
        return _finish(t, lead, self._output_shape)

    def _contract(self, x2: Array) -> Array:
        """``(B, n_out)`` (or ``(B, 1)``) outputs at the points ``x2`` ``(B, p)``."""
        phis = self._phis(x2)
        # f_b = sum_{j_1..j_p} phi_1[b, j_1] ... phi_p[b, j_p] theta[j_1, ..., j_p, :]
        # contract input 1, then 2, ...: t has shape (B, m_{i+1} * ... * m_p * n_out)
        b = x2.shape[0]
        t = phis[0] @ self._consequents.reshape(self._grid_shape[0], -1)
        for phi in phis[1:]:
            t = np.matmul(phi[:, None, :], t.reshape(b, phi.shape[1], -1))[:, 0]
        return np.asarray(t)

    def firing_strengths(self, x: ArrayLike) -> Array:
        """Normalised firing strengths ``zeta(x)`` (eq 45), flattened in C order of the grid.

        Parameters
        ----------
        x : array_like, shape (p,) or (B, p)

        Returns
        -------
        ndarray, shape (R,) or (B, R)
            Non-negative, summing to 1 over the rule axis; ``f(x) = zeta(x) @ theta``.
        """
        x2, lead = _as_points(x, self.n_inputs)
        phis = self._phis(x2)
        z = phis[0]
        for phi in phis[1:]:
            z = (z[:, :, None] * phi[:, None, :]).reshape(z.shape[0], -1)
        return np.asarray(z.reshape((*lead, self._n_rules)))

    def __repr__(self) -> str:
        return (
            f"GridRuleBase(grid_shape={self._grid_shape}, n_rules={self._n_rules}, "
            f"output_shape={self._output_shape}, membership={self._membership!r})"
        )


# --------------------------------------------------------------------------------------------
# general (sparse) rule base
# --------------------------------------------------------------------------------------------


class _InputTable:
    """Distinct sets used on one input, evaluated together; ``index[l]`` = column of rule l."""

    def __init__(self, column_sets: list[MembershipFunction], index: NDArray[np.intp]) -> None:
        gauss = [s for s in column_sets if isinstance(s, GaussianMF)]
        traps = [s for s in column_sets if not isinstance(s, GaussianMF)]
        # columns are ordered [gaussians..., trapezoids..., don't care]
        ordered: list[MembershipFunction] = [*gauss, *traps]
        order = {s: k for k, s in enumerate(ordered)}
        remap = np.array([order[s] for s in column_sets] + [len(order)], dtype=np.intp)
        self.index = remap[index]
        self.gc = np.array([s.center for s in gauss], dtype=float)
        self.gw = np.array([s.width for s in gauss], dtype=float)
        corners = np.array([s.as_trapezoid() for s in traps], dtype=float).reshape(-1, 4)
        self.trap = tuple(corners[:, k] for k in range(4))
        self.n_gauss = len(gauss)
        self.n_trap = len(traps)
        self.all_dont_care = len(order) == 0

    def log_table(self, xi: Array) -> Array:
        """``(B, n_columns)`` log-memberships at ``xi`` of shape ``(B,)``."""
        cols: list[Array] = []
        xc = xi[:, None]
        if self.n_gauss:
            cols.append(_log_gaussian_unchecked(xc, self.gc, self.gw))
        if self.n_trap:
            cols.append(_log_of_membership(_trapezoidal_unchecked(xc, *self.trap)))
        cols.append(np.zeros((xi.shape[0], 1)))
        return np.concatenate(cols, axis=1)


class RuleBase:
    """General zero-order TSK rule base with product inference (eq 44-45).

    Rule ``l`` reads

    ``IF x_1 is A_1^l AND ... AND x_p is A_p^l THEN f = theta_l``

    where each ``A_i^l`` is a :class:`~armcontrol.fuzzy.membership.GaussianMF`,
    :class:`~armcontrol.fuzzy.membership.TriangularMF` or
    :class:`~armcontrol.fuzzy.membership.TrapezoidalMF`, or ``None`` for "don't care"
    (membership 1, the input does not appear in the rule).

    Evaluation loops over the ``p`` inputs only: for each input the distinct sets are evaluated
    together (one vectorised call per set type), in the log domain, and summed into the
    ``(B, R)`` log firing strengths by integer indexing.  The per-point maximum is subtracted
    before exponentiating, so rule bases of Gaussians never produce ``0 / 0``.  If at some point
    every firing strength is exactly 0 (only possible with triangular/trapezoidal sets),
    ``no_fire`` decides: ``"raise"`` (default) raises
    :class:`~armcontrol.errors.InvalidParameterError` naming ``x``; ``"zero"`` returns zero
    firing strengths and output 0 there.

    Parameters
    ----------
    antecedents : sequence of sequences
        ``R >= 1`` rules, each a sequence of ``p >= 1`` entries (the same ``p`` for all).
    consequents : array_like, shape (R,) or (R, n_out)
        Constant consequents (finite).
    no_fire : {"raise", "zero"}, optional
        Behaviour at inputs that activate no rule.

    Raises
    ------
    InvalidTypeError
        If ``antecedents`` is not a sequence of sequences, or an entry is not a membership
        function or ``None``.
    InvalidParameterError
        On an empty rule list, rules of unequal length, consequents of the wrong shape or not
        finite, or a bad ``no_fire``.
    """

    def __init__(
        self,
        antecedents: Sequence[Sequence[MembershipFunction | None]],
        consequents: ArrayLike,
        *,
        no_fire: str = "raise",
    ) -> None:
        self._no_fire = one_of("no_fire", no_fire, ("raise", "zero"))
        try:
            rules = [tuple(rule) for rule in antecedents]
        except TypeError as exc:
            raise InvalidTypeError(
                "antecedents must be a sequence of rules, each a sequence of membership "
                f"functions or None, got {antecedents!r}"
            ) from exc
        if not rules:
            raise InvalidParameterError("antecedents must contain at least one rule, got 0")
        p = len(rules[0])
        if p < 1:
            raise InvalidParameterError("antecedents[0] must have at least one input, got 0")
        allowed = (GaussianMF, TriangularMF, TrapezoidalMF)
        for l_idx, rule in enumerate(rules):
            if len(rule) != p:
                raise InvalidParameterError(
                    f"antecedents[{l_idx}] must have {p} entries (one per input, as "
                    f"antecedents[0]), got {len(rule)}"
                )
            for i, s in enumerate(rule):
                if s is not None and not isinstance(s, allowed):
                    raise InvalidTypeError(
                        f"antecedents[{l_idx}][{i}] must be a GaussianMF, TriangularMF, "
                        f"TrapezoidalMF or None, got {s!r}"
                    )
        self._antecedents = tuple(rules)
        self._n_rules = len(rules)
        self._n_inputs = p
        theta = _as_float_array("consequents", consequents)
        if theta.ndim not in (1, 2) or theta.shape[0] != self._n_rules or 0 in theta.shape:
            raise InvalidParameterError(
                f"consequents must have shape ({self._n_rules},) or ({self._n_rules}, n_out) "
                f"(one row per rule), got shape {theta.shape}"
            )
        self._theta = _readonly(theta)
        self._output_shape = theta.shape[1:]
        self._tables = [self._build_table(i) for i in range(p)]

    def _build_table(self, i: int) -> _InputTable:
        columns: dict[MembershipFunction, int] = {}
        raw = np.empty(self._n_rules, dtype=np.intp)
        for l_idx, rule in enumerate(self._antecedents):
            s = rule[i]
            raw[l_idx] = -1 if s is None else columns.setdefault(s, len(columns))
        raw[raw < 0] = len(columns)  # the don't-care column is last
        return _InputTable(list(columns), raw)

    # ---- properties -----------------------------------------------------------------------

    @property
    def n_inputs(self) -> int:
        """Number of inputs ``p``."""
        return self._n_inputs

    @property
    def n_rules(self) -> int:
        """Number of rules ``R``."""
        return self._n_rules

    @property
    def output_shape(self) -> tuple[int, ...]:
        """``()`` for a scalar system, ``(n_out,)`` otherwise."""
        return self._output_shape

    @property
    def antecedents(self) -> tuple[tuple[MembershipFunction | None, ...], ...]:
        """The rules' antecedents, ``antecedents[l][i]``."""
        return self._antecedents

    @property
    def consequents(self) -> Array:
        """Consequents, shape ``(R,) + output_shape`` (read-only)."""
        return self._theta

    @property
    def no_fire(self) -> str:
        """Behaviour at inputs that activate no rule (``"raise"`` or ``"zero"``)."""
        return self._no_fire

    def with_consequents(self, theta: ArrayLike) -> RuleBase:
        """Return a new rule base with the same antecedents and consequents ``theta``.

        ``theta`` must have shape ``(R,)`` or ``(R, n_out)``.
        """
        arr = _as_float_array("theta", theta)
        if arr.ndim not in (1, 2) or arr.shape[0] != self._n_rules or 0 in arr.shape:
            raise InvalidParameterError(
                f"theta must have shape ({self._n_rules},) or ({self._n_rules}, n_out), got "
                f"shape {arr.shape}"
            )
        new = object.__new__(RuleBase)
        new.__dict__.update(self.__dict__)
        new._theta = _readonly(arr)
        new._output_shape = arr.shape[1:]
        return new

    # ---- evaluation -----------------------------------------------------------------------

    def _zeta(self, x2: Array) -> Array:
        log_w = np.zeros((x2.shape[0], self._n_rules))
        for i, table in enumerate(self._tables):
            if table.all_dont_care:
                continue
            log_w += table.log_table(x2[:, i])[:, table.index]
        top = log_w.max(axis=1, keepdims=True)
        dead = np.isneginf(top[:, 0])
        if np.any(dead):
            if self._no_fire == "raise":
                raise InvalidParameterError(
                    "x must activate at least one rule (all firing strengths are exactly 0 "
                    f"outside the supports of the sets), got x = {x2[dead][:3].tolist()}"
                    + (" ..." if np.count_nonzero(dead) > 3 else "")
                    + "; use no_fire='zero' to return 0 instead"
                )
            top[dead] = 0.0
        w = np.exp(log_w - top)
        s = w.sum(axis=1, keepdims=True)
        s[dead] = 1.0
        return np.asarray(w / s)

    def firing_strengths(self, x: ArrayLike) -> Array:
        """Normalised firing strengths ``zeta(x)`` (eq 45) in rule order.

        Parameters
        ----------
        x : array_like, shape (p,) or (B, p)

        Returns
        -------
        ndarray, shape (R,) or (B, R)
            Non-negative; sums to 1 over rules (0 at non-firing points with ``no_fire="zero"``).
        """
        x2, lead = _as_points(x, self._n_inputs)
        return np.asarray(self._zeta(x2).reshape((*lead, self._n_rules)))

    def __call__(self, x: ArrayLike) -> Any:
        """Evaluate ``f(x) = theta^T zeta(x)`` (eq 44).

        Parameters
        ----------
        x : array_like, shape (p,) or (B, p)

        Returns
        -------
        ndarray or numpy.float64
            Shape ``output_shape`` for one point (a NumPy scalar if the system is scalar),
            ``(B,) + output_shape`` for a batch.
        """
        x2, lead = _as_points(x, self._n_inputs)
        f = self._zeta(x2) @ self._theta
        return _finish(np.asarray(f), lead, self._output_shape)

    def __repr__(self) -> str:
        return (
            f"RuleBase(n_rules={self._n_rules}, n_inputs={self._n_inputs}, "
            f"output_shape={self._output_shape}, no_fire={self._no_fire!r})"
        )
