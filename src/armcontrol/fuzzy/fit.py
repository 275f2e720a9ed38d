"""Rule bases fitted to a function of the inputs, with their size known before any work.

Two fits of a vector function ``f : R^p -> R^{n_out}`` on a box ``[low, high]``:

:func:`fit_grid`
    One :class:`~armcontrol.fuzzy.rulebase.GridRuleBase` over all ``p`` inputs, consequents
    ``theta^l = f(centre of rule l)`` (Wang's universal-approximator recipe).  ``m^p`` rules.
:func:`fit_anova`
    An :class:`~armcontrol.fuzzy.additive.AdditiveRuleBase` with one triangular term per input
    and one per selected pair of inputs: the truncated ANOVA (high-dimensional model
    representation) of ``f``,

    ``f(x) ~ f_0 + sum_i f_i(x_i) + sum_{(i,k) in P} f_ik(x_i, x_k)``

    with ``f_u(x_u) = g_u(x_u) - sum_{v strict subset of u} f_v(x_v)`` and ``g_u(x_u)`` the
    mean of ``f`` over ``S`` random completions ``X^s`` of the other inputs,
    ``g_u(x_u) = (1/S) sum_s f(x_u, X^s_{-u})``.  Each component is tabulated at its grid
    nodes and interpolated by its triangular partition.  Because the same completions serve
    every component, the sum is exact at every grid node for any ``f`` that is a sum of
    functions of single inputs and of the pairs in ``P`` (the averages cancel term by term),
    whatever ``S``; for other ``f`` it approximates the ANOVA truncation, better as ``S``
    grows.  ``P`` is every pair, or the ``max_pairs`` pairs whose component has the largest
    mean square relative to the variance of ``f`` (the largest share over the outputs).
    ``p m + |P| m^2`` rules.

:func:`grid_fit_size` and :func:`anova_fit_size` give a fit's :class:`FitSize` (rules, the
table's bytes, the evaluations of ``f`` and the working memory) from the options alone, so a
caller can refuse a fit before anything is allocated.  Both fits evaluate ``f`` on chunks of
at most ``chunk`` states, so their working memory does not grow with the grid.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .._types import Array
from .._validation import as_int, as_vector
from ..errors import InvalidParameterError, InvalidTypeError
from .additive import AdditiveRuleBase
from .membership import evenly_spaced_gaussians
from .rulebase import GridRuleBase

__all__ = [
    "AnovaFit",
    "FitSize",
    "anova_fit_size",
    "fit_anova",
    "fit_grid",
    "grid_fit_size",
]

#: States per call of the fitted function (bounds the fits' working memory).
CHUNK = 1 << 15

#: Bytes per float64.
_F = 8


@dataclass(frozen=True)
class FitSize:
    """Size of a fitted rule base and of its fit, known before the fit runs.

    Attributes
    ----------
    n_rules : int
        Rules of the fitted rule base.
    n_outputs : int
        Outputs of each rule (the function's ``n_out``).
    evaluations : int
        States at which the fit evaluates the function.
    work_bytes : int
        Largest working memory of the fit besides the table: one chunk of states, the
        function's output and copies of them, and any intermediate tables.
    """

    n_rules: int
    n_outputs: int
    evaluations: int
    work_bytes: int

    @property
    def table_bytes(self) -> int:
        """Bytes of the consequent table, ``n_rules * n_outputs * 8``."""
        return self.n_rules * self.n_outputs * _F

    @property
    def total_bytes(self) -> int:
        """Peak memory of the fit: the table and the working memory."""
        return self.table_bytes + self.work_bytes


def _chunk_bytes(chunk: int, p: int, n_out: int) -> int:
    # per state of a chunk: its grid indices and its inputs (2p), one copy of the inputs and
    # three n_out-wide arrays made by the function (e.g. contiguous q and q̇, a zero q̈ and its
    # result), and two more floats of bookkeeping
    return chunk * (3 * p + 3 * n_out + 2) * _F


def _ints(name: str, m: int | Sequence[int], p: int, minimum: int) -> list[int]:
    if isinstance(m, (int, np.integer)) and not isinstance(m, bool):
        return [as_int(name, m, minimum=minimum)] * p
    try:
        ms = list(m)  # type: ignore[arg-type]
    except TypeError as exc:
        raise InvalidTypeError(f"{name} must be an int or {p} ints, got {m!r}") from exc
    if len(ms) != p:
        raise InvalidParameterError(f"{name} must be an int or {p} ints (one per input), got {m!r}")
    return [as_int(f"{name}[{i}]", k, minimum=minimum) for i, k in enumerate(ms)]


def _box(low: ArrayLike, high: ArrayLike) -> tuple[Array, Array]:
    lo = as_vector("low", low)
    hi = as_vector("high", high, lo.shape[0])
    if not np.all(lo < hi):
        raise InvalidParameterError(f"high must be > low for every input, got low={lo}, high={hi}")
    return lo, hi


def _evaluate(func: Callable[[Array], Array], x: Array, n_out: int) -> Array:
    y = np.asarray(func(x), dtype=float)
    if y.shape != (x.shape[0], n_out):
        raise InvalidParameterError(
            f"func must return shape ({x.shape[0]}, {n_out}) for {x.shape[0]} states, got {y.shape}"
        )
    if not np.all(np.isfinite(y)):
        raise InvalidParameterError("func must return finite values (no NaN or inf)")
    return y


# --------------------------------------------------------------------------------------------
# one grid over all inputs
# --------------------------------------------------------------------------------------------


def grid_fit_size(m: int | Sequence[int], p: int, n_out: int, *, chunk: int = CHUNK) -> FitSize:
    """Size of :func:`fit_grid` with ``m`` sets per input over ``p`` inputs and ``n_out``
    outputs, evaluated in chunks of ``chunk`` states (no allocation).

    Parameters
    ----------
    m : int or sequence of int
        Sets per input.
    p : int
        Number of inputs.
    n_out : int
        Number of outputs.
    chunk : int, optional
        States per evaluation of the function.
    """
    ms = _ints("m", m, as_int("p", p), 1)
    n_rules = int(np.prod(np.array(ms, dtype=object)))  # exact, no overflow
    c = min(as_int("chunk", chunk), n_rules)
    return FitSize(n_rules, as_int("n_out", n_out), n_rules, _chunk_bytes(c, p, n_out))


def fit_grid(
    func: Callable[[Array], Array],
    low: ArrayLike,
    high: ArrayLike,
    m: int | Sequence[int],
    n_out: int,
    *,
    overlap: float = 0.5,
    chunk: int = CHUNK,
) -> GridRuleBase:
    """Gaussian grid rule base with consequents ``f(centre of rule l)``.

    Parameters
    ----------
    func : callable
        ``func(x)`` with ``x`` of shape ``(B, p)`` returns ``(B, n_out)``.
    low, high : array_like, shape (p,)
        The box of the inputs; the sets are
        :func:`~armcontrol.fuzzy.membership.evenly_spaced_gaussians` over it.
    m : int or sequence of int
        Sets per input.
    n_out : int
        Number of outputs of ``func``.
    overlap : float, optional
        Crossing membership of neighbouring sets.
    chunk : int, optional
        States per call of ``func``; the consequents are written chunk by chunk into the
        table, so the peak memory is :attr:`FitSize.total_bytes` of :func:`grid_fit_size`.

    Returns
    -------
    GridRuleBase
        Output shape ``(n_out,)``; the rules in C order of the grid.
    """
    lo, hi = _box(low, high)
    p = lo.shape[0]
    ms = _ints("m", m, p, 1)
    n_out = as_int("n_out", n_out)
    chunk = as_int("chunk", chunk)
    parts = [evenly_spaced_gaussians(a, b, k, overlap) for a, b, k in zip(lo, hi, ms, strict=True)]
    centers = [c for c, _ in parts]
    n_rules = int(np.prod(ms))
    theta = np.empty((n_rules, n_out))
    for start in range(0, n_rules, chunk):
        stop = min(start + chunk, n_rules)
        idx = np.unravel_index(np.arange(start, stop), ms)  # C order, as rule_centers()
        x = np.empty((stop - start, p))
        for i in range(p):
            x[:, i] = centers[i][idx[i]]
        theta[start:stop] = _evaluate(func, x, n_out)
    return GridRuleBase._from_owned(
        centers, [w for _, w in parts], theta.reshape((*ms, n_out)), "gaussian"
    )


# --------------------------------------------------------------------------------------------
# truncated ANOVA: one term per input and per selected pair
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class AnovaFit:
    """Result of :func:`fit_anova`.

    Attributes
    ----------
    rule_base : AdditiveRuleBase
        The fitted system: terms ``(i,)`` for every input, then the pairs of :attr:`pairs`.
    pairs : tuple of (int, int)
        The pairs kept, most important first.
    importance : dict of (int, int) -> float
        Every pair's share: the mean square of its component over its nodes divided by the
        variance of ``f`` over the completions, the largest over the outputs.
    evaluations : int
        States at which ``f`` was evaluated.
    """

    rule_base: AdditiveRuleBase
    pairs: tuple[tuple[int, int], ...]
    importance: dict[tuple[int, int], float]
    evaluations: int


def _n_pairs(p: int, max_pairs: int | None) -> int:
    total = p * (p - 1) // 2
    return total if max_pairs is None else min(as_int("max_pairs", max_pairs, minimum=0), total)


def anova_fit_size(
    m: int,
    p: int,
    n_out: int,
    *,
    max_pairs: int | None = None,
    completions: int = 64,
    chunk: int = CHUNK,
) -> FitSize:
    """Size of :func:`fit_anova` (no allocation); parameters as there, ``p`` inputs and
    ``n_out`` outputs.

    Every pair is screened, so the evaluations are ``S (1 + p m + p(p-1)/2 m^2)`` whatever
    ``max_pairs``; the working memory holds the components of every pair.

    Parameters
    ----------
    m : int
        Sets per input.
    p : int
        Number of inputs.
    n_out : int
        Number of outputs.
    max_pairs : int or None, optional
        Pairs kept.
    completions : int, optional
        ``S``.
    chunk : int, optional
        States per evaluation of the function.
    """
    m = as_int("m", m, minimum=2)
    p = as_int("p", p)
    n_out = as_int("n_out", n_out)
    s = as_int("completions", completions)
    all_pairs = p * (p - 1) // 2
    kept = _n_pairs(p, max_pairs)
    nodes = 1 + p * m + all_pairs * m * m
    c = max(s, min(as_int("chunk", chunk), nodes * s))
    tables = (1 + p * m + all_pairs * m * m) * n_out * _F + s * p * _F
    return FitSize(p * m + kept * m * m, n_out, nodes * s, _chunk_bytes(c, p, n_out) + tables)


def fit_anova(
    func: Callable[[Array], Array],
    low: ArrayLike,
    high: ArrayLike,
    m: int,
    n_out: int,
    *,
    max_pairs: int | None = None,
    completions: int = 64,
    seed: int = 0,
    chunk: int = CHUNK,
) -> AnovaFit:
    """Truncated ANOVA of ``func`` as an additive rule base of triangular terms.

    See the module docstring for the decomposition.  The completions are ``S`` uniform random
    states in the box drawn with ``seed``; the components are tabulated at ``m`` evenly spaced
    nodes per input (``numpy.linspace(low_i, high_i, m)``).

    Parameters
    ----------
    func : callable
        ``func(x)`` with ``x`` of shape ``(B, p)`` returns ``(B, n_out)``.
    low, high : array_like, shape (p,)
        The box of the inputs.
    m : int, >= 2
        Nodes (triangular sets) per input.
    n_out : int
        Number of outputs of ``func``.
    max_pairs : int or None, optional
        Pairs to keep, the most important ones (ties in index order); ``None`` keeps every
        pair, 0 none (a first-order, purely additive system).
    completions : int, optional
        ``S``, completions of the other inputs averaged over.
    seed : int, optional
        Seed of the completions.
    chunk : int, optional
        States per call of ``func``.

    Returns
    -------
    AnovaFit
    """
    lo, hi = _box(low, high)
    p = lo.shape[0]
    m = as_int("m", m, minimum=2)
    n_out = as_int("n_out", n_out)
    s = as_int("completions", completions)
    chunk = as_int("chunk", chunk)
    kept = _n_pairs(p, max_pairs)
    rng = np.random.default_rng(as_int("seed", seed, minimum=0))
    completion = rng.uniform(lo, hi, size=(s, p))
    nodes = [np.linspace(a, b, m) for a, b in zip(lo, hi, strict=True)]
    y0 = _evaluate(func, completion, n_out)
    g0, var = y0.mean(axis=0), np.var(y0, axis=0)
    singles = [(i,) for i in range(p)]
    all_pairs = list(itertools.combinations(range(p), 2))
    means = _means_over_completions(func, [*singles, *all_pairs], nodes, completion, n_out, chunk)
    count = s * (1 + p * m + len(all_pairs) * m * m)
    g1 = [means[u] for u in singles]
    scale = np.where(var > 1e-30 * max(float(var.max()), 1e-300), var, np.inf)
    if not np.isfinite(scale).any():
        scale = np.ones(n_out)  # a constant f: every pair component is ~0 anyway
    components: dict[tuple[int, int], Array] = {}
    importance: dict[tuple[int, int], float] = {}
    for i, k in all_pairs:
        f = means[(i, k)] - g1[i][:, None, :] - g1[k][None, :, :] + g0
        components[(i, k)] = f
        importance[(i, k)] = float(np.max(np.mean(f * f, axis=(0, 1)) / scale))
    ranked = sorted(components, key=lambda ik: -importance[ik])  # stable: ties in index order
    pairs = tuple(ranked[:kept])
    terms: list[tuple[tuple[int, ...], GridRuleBase]] = []
    for i in range(p):
        theta = g1[i] if i == 0 else g1[i] - g0  # f_0 + f_1 = g_1: the constant rides on term 0
        terms.append(((i,), GridRuleBase([nodes[i]], None, theta, membership="triangular")))
    for i, k in pairs:
        grid = GridRuleBase([nodes[i], nodes[k]], None, components[(i, k)], membership="triangular")
        terms.append(((i, k), grid))
    return AnovaFit(AdditiveRuleBase(p, terms), pairs, importance, count)


def _means_over_completions(
    func: Callable[[Array], Array],
    subsets: Sequence[tuple[int, ...]],
    nodes: Sequence[Array],
    completion: Array,
    n_out: int,
    chunk: int,
) -> dict[tuple[int, ...], Array]:
    """g_u at the nodes of each subset u: the mean of ``func`` over the completions with the
    inputs u set to the node, shape ``(m,) * |u| + (n_out,)``.

    The states of consecutive subsets share calls of ``func`` of at most ``max(S, chunk)``
    states, so a fit makes a few large calls instead of one per subset.
    """
    s, p = completion.shape
    per = max(1, chunk // s)  # nodes per call
    grids = {u: np.array(list(itertools.product(*(nodes[i] for i in u)))) for u in subsets}
    out = {u: np.empty((g.shape[0], n_out)) for u, g in grids.items()}
    calls: list[list[tuple[tuple[int, ...], int, int]]] = []
    current: list[tuple[tuple[int, ...], int, int]] = []
    size = 0
    for u, g in grids.items():
        start = 0
        while start < g.shape[0]:
            take = min(per - size, g.shape[0] - start)
            current.append((u, start, start + take))
            size += take
            start += take
            if size == per:
                calls.append(current)
                current, size = [], 0
    if current:
        calls.append(current)
    for blocks in calls:
        parts = []
        for u, a, b in blocks:
            x = np.repeat(completion[None, :, :], b - a, axis=0)
            x[:, :, list(u)] = grids[u][a:b, None, :]
            parts.append(x.reshape(-1, p))
        y = _evaluate(func, parts[0] if len(parts) == 1 else np.concatenate(parts), n_out)
        pos = 0
        for u, a, b in blocks:
            k = (b - a) * s
            out[u][a:b] = y[pos : pos + k].reshape(b - a, s, n_out).mean(axis=1)
            pos += k
    m = nodes[0].shape[0]
    return {u: v.reshape((m,) * len(u) + (n_out,)) for u, v in out.items()}
