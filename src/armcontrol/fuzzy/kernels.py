"""Compiled evaluation of the fuzzy systems used inside the control laws.

:func:`pack_grid` flattens a Gaussian :class:`~armcontrol.fuzzy.GridRuleBase` into one float
vector that a compiled law carries in its ``aux`` data; :func:`grid_eval` evaluates it
(eq 44) with the same log-domain stabilisation and the same order of contractions as
``GridRuleBase.__call__``; :func:`normalized_basis` is eq 54 for one SISO system.

:func:`pack_sum` flattens a grid rule base of either set shape, or an
:class:`~armcontrol.fuzzy.AdditiveRuleBase` (a sum of grids over subsets of the inputs), into
the *sum layout* that :func:`sum_eval` evaluates: each term's inputs are gathered from ``x``
and its grid evaluated by :func:`grid_eval` (Gaussian) or :func:`triangular_eval`
(triangular: the ``2^p`` rules around ``x``, multilinear interpolation), and the terms are
added in order.  A single grid is the sum of one term over all inputs, which :func:`sum_eval`
returns bit for bit as :func:`grid_eval` does.

Packed grid layout (float64): ``[p, n_out, m_1 … m_p, centres (Σm), widths (Σm),
consequents (R·n_out, C order of the grid)]``; a triangular grid has no widths.

Sum layout: ``[T, n_out, p, then per term: kind (0 Gaussian, 1 triangular), p_t, L_t,
inputs (p_t), packed grid (L_t)]``.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from .._borrowed import borrow
from .._jit import njit
from .._types import Array
from ..errors import InvalidParameterError, InvalidTypeError
from .additive import AdditiveRuleBase
from .membership import _D_MAX
from .rulebase import GridRuleBase

#: Term kinds of the sum layout.
GAUSSIAN, TRIANGULAR = 0, 1


def pack_grid(rule_base: GridRuleBase) -> Array:
    """The flat vector of a Gaussian grid rule base (layout in the module docstring).

    Raises
    ------
    InvalidParameterError
        For triangular sets (:func:`grid_eval` evaluates Gaussians; use :func:`pack_sum`).
    """
    if rule_base.widths is None:
        raise InvalidParameterError(
            "rule_base must have Gaussian sets for pack_grid, got triangular ones; use pack_sum"
        )
    shape = rule_base.grid_shape
    n_out = int(np.prod(rule_base.output_shape)) if rule_base.output_shape else 1
    return np.concatenate(
        [
            [float(len(shape)), float(n_out)],
            np.asarray(shape, dtype=float),
            np.concatenate(rule_base.centers),
            np.concatenate(rule_base.widths),
            np.asarray(rule_base.consequents, dtype=float).reshape(-1),
        ]
    )


def grid_scratch_size(packed: Array) -> int:
    """Scratch floats :func:`grid_eval` needs for this packed grid (0 for an empty vector)."""
    if packed.size == 0:
        return 0
    p, n_out = int(packed[0]), int(packed[1])
    m = packed[2 : 2 + p].astype(np.int64)
    return int(m.sum() + np.prod(m) * n_out // m[0])


@njit()
def grid_eval(packed, x, out, scratch):  # type: ignore[no-untyped-def]
    """f(x) of the packed grid rule base into ``out`` (n_out,); ``scratch`` as sized above."""
    p = int(packed[0])
    n_out = int(packed[1])
    total = 0
    for i in range(p):
        total += int(packed[2 + i])
    c0 = 2 + p
    w0 = c0 + total
    th0 = w0 + total
    phi = scratch[:total]
    buf = scratch[total:]
    # per-input normalised memberships, stabilised by the smallest distance of each input
    start = 0
    for i in range(p):
        m = int(packed[2 + i])
        dmin = _D_MAX
        for j in range(m):
            z = (x[i] - packed[c0 + start + j]) / packed[w0 + start + j]
            d = min(z * z, _D_MAX)
            phi[start + j] = d
            dmin = min(dmin, d)
        s = 0.0
        for j in range(m):
            e = np.exp(dmin - phi[start + j])
            phi[start + j] = e
            s += e
        for j in range(m):
            phi[start + j] /= s
        start += m
    # contract input 1, then 2, ...; the set index j is the outer loop and each inner loop
    # runs over a slice with a range index, so that it vectorises (an index the compiler
    # cannot prove non-negative keeps Numba's wraparound check and a scalar loop, 4-6×
    # slower). In place: the result's entry r (< size) reads only its own entry (j = 0)
    # and entries >= size.
    m1 = int(packed[2])
    size = 1
    for i in range(1, p):
        size *= int(packed[2 + i])
    size *= n_out
    acc = buf[:size]
    src = packed[th0 : th0 + size]
    w = phi[0]
    for r in range(size):
        acc[r] = w * src[r]
    for j in range(1, m1):
        w = phi[j]
        src = packed[th0 + j * size : th0 + (j + 1) * size]
        for r in range(size):
            acc[r] += w * src[r]
    start = m1
    for i in range(1, p):
        m = int(packed[2 + i])
        size //= m
        acc = buf[:size]
        w = phi[start]
        for r in range(size):
            acc[r] = w * acc[r]
        for j in range(1, m):
            w = phi[start + j]
            src = buf[j * size : (j + 1) * size]
            for r in range(size):
                acc[r] += w * src[r]
        start += m
    for o in range(n_out):
        out[o] = buf[o]


@njit()
def normalized_basis(x, centers, widths, out):  # type: ignore[no-untyped-def]
    """ζ_i(x) = μ_i(x) / Σ_k μ_k(x) of eq 54 for one input ``x`` and M sets, into ``out``."""
    m = centers.shape[0]
    dmin = _D_MAX
    for i in range(m):
        z = (x - centers[i]) / widths[i]
        d = min(z * z, _D_MAX)
        out[i] = d
        dmin = min(dmin, d)
    s = 0.0
    for i in range(m):
        e = np.exp(dmin - out[i])
        out[i] = e
        s += e
    for i in range(m):
        out[i] /= s


# --------------------------------------------------------------------------------------------
# triangular grids and sums of grids
# --------------------------------------------------------------------------------------------


def _pack_triangular(rule_base: GridRuleBase) -> Array:
    shape = rule_base.grid_shape
    n_out = int(np.prod(rule_base.output_shape)) if rule_base.output_shape else 1
    return np.concatenate(
        [
            [float(len(shape)), float(n_out)],
            np.asarray(shape, dtype=float),
            np.concatenate(rule_base.centers),
            np.asarray(rule_base.consequents, dtype=float).reshape(-1),
        ]
    )


def pack_sum(rule_base: GridRuleBase | AdditiveRuleBase) -> Array:
    """The sum layout (module docstring) of a grid or additive rule base, for :func:`sum_eval`.

    A grid rule base is one term over all its inputs.
    """
    if isinstance(rule_base, GridRuleBase):
        terms: tuple[tuple[tuple[int, ...], GridRuleBase], ...] = (
            (tuple(range(rule_base.n_inputs)), rule_base),
        )
        p = rule_base.n_inputs
    elif isinstance(rule_base, AdditiveRuleBase):
        terms, p = rule_base.terms, rule_base.n_inputs
    else:
        raise InvalidTypeError(
            f"rule_base must be a GridRuleBase or an AdditiveRuleBase, got "
            f"{type(rule_base).__name__}"
        )
    out_shape = terms[0][1].output_shape
    n_out = int(np.prod(out_shape)) if out_shape else 1
    parts: list[Array] = [np.array([float(len(terms)), float(n_out), float(p)])]
    for inputs, grid in terms:
        if grid.membership == "triangular":
            kind, block = TRIANGULAR, _pack_triangular(grid)
        else:
            kind, block = GAUSSIAN, pack_grid(grid)
        parts.append(np.array([float(kind), float(len(inputs)), float(block.shape[0])]))
        parts.append(np.asarray(inputs, dtype=float))
        parts.append(block)
    return np.concatenate(parts)


def sum_scratch_size(packed: Array) -> int:
    """Scratch floats :func:`sum_eval` needs for this packed sum (0 for an empty vector)."""
    if packed.size == 0:
        return 0
    n_terms, n_out, p = int(packed[0]), int(packed[1]), int(packed[2])
    most, pos = 0, 3
    for _ in range(n_terms):
        kind, pt, length = int(packed[pos]), int(packed[pos + 1]), int(packed[pos + 2])
        block = packed[pos + 3 + pt : pos + 3 + pt + length]
        most = max(most, grid_scratch_size(block) if kind == GAUSSIAN else 2 * pt)
        pos += 3 + pt + length
    return p + n_out + most


@njit()
def triangular_eval(packed, x, out, scratch):  # type: ignore[no-untyped-def]
    """f(x) of a packed triangular grid into ``out`` (n_out,); ``scratch`` of 2p floats.

    Per input the interval ``[c_k, c_{k+1}]`` holding ``x_i`` (clamped to the end centres)
    and the weight ``t_i`` of its upper end; then the ``2^p`` rules around ``x``, each with
    firing strength ``prod_i (t_i or 1 - t_i)``.  At a rule centre the other rules' strengths
    are exactly 0, so the result is exactly that rule's consequents.
    """
    _triangular_at(packed, 0, x, out, scratch)


@njit(inline="always")  # inlined: halves the cost of a small term
def _triangular_at(packed, pos, x, out, scratch):  # type: ignore[no-untyped-def]
    """:func:`triangular_eval` of the grid packed from ``packed[pos]`` on (no slice made)."""
    p = int(packed[pos])
    n_out = int(packed[pos + 1])
    c0 = pos + 2 + p
    total = 0
    for i in range(p):
        total += int(packed[pos + 2 + i])
    th0 = c0 + total
    start = c0
    for i in range(p):
        m = int(packed[pos + 2 + i])
        xi = x[i]
        if xi <= packed[start]:
            k, t = 0, 0.0
        elif xi >= packed[start + m - 1]:
            k, t = m - 2, 1.0
        else:
            lo, hi = 0, m - 1  # c[lo] <= xi < c[hi]
            while hi - lo > 1:
                mid = (lo + hi) // 2
                if packed[start + mid] <= xi:
                    lo = mid
                else:
                    hi = mid
            k = lo
            a = packed[start + k]
            t = (xi - a) / (packed[start + k + 1] - a)
        scratch[i] = k
        scratch[p + i] = t
        start += m
    # one and two inputs (the terms of an ANOVA fit) written out: the general loop below
    # costs several times more per rule
    if p == 1:
        k, t = int(scratch[0]), scratch[1]
        b0 = th0 + k * n_out
        for o in range(n_out):
            out[o] = (1.0 - t) * packed[b0 + o] + t * packed[b0 + n_out + o]
        return
    if p == 2:
        m2 = int(packed[pos + 3])
        k, j, t, u = int(scratch[0]), int(scratch[1]), scratch[2], scratch[3]
        b00 = th0 + (k * m2 + j) * n_out
        b10 = b00 + m2 * n_out
        w00, w01, w10, w11 = (1.0 - t) * (1.0 - u), (1.0 - t) * u, t * (1.0 - u), t * u
        for o in range(n_out):
            out[o] = (
                w00 * packed[b00 + o]
                + w01 * packed[b00 + n_out + o]
                + w10 * packed[b10 + o]
                + w11 * packed[b10 + n_out + o]
            )
        return
    for o in range(n_out):
        out[o] = 0.0
    for corner in range(1 << p):
        w = 1.0
        flat = 0
        for i in range(p):
            m = int(packed[pos + 2 + i])
            k = int(scratch[i])
            if (corner >> (p - 1 - i)) & 1:
                w *= scratch[p + i]
                k += 1
            else:
                w *= 1.0 - scratch[p + i]
            flat = flat * m + k
        if w != 0.0:
            base = th0 + flat * n_out
            for o in range(n_out):
                out[o] += w * packed[base + o]


@njit()
def sum_eval(packed, x, out, scratch):  # type: ignore[no-untyped-def]
    """f(x) of a packed sum of grids (module docstring) into ``out`` (n_out,).

    ``scratch`` as sized by :func:`sum_scratch_size`. The first term is written, the others
    added in order. The arguments are borrowed for the call (see :mod:`armcontrol._borrowed`),
    so the per-term calls and views count no references.
    """
    packed, x, out, scratch = borrow(packed), borrow(x), borrow(out), borrow(scratch)
    n_terms = int(packed[0])
    n_out = int(packed[1])
    p = int(packed[2])
    xs = scratch[:p]
    part = scratch[p : p + n_out]
    rest = scratch[p + n_out :]
    pos = 3
    for term in range(n_terms):
        kind = int(packed[pos])
        pt = int(packed[pos + 1])
        length = int(packed[pos + 2])
        for i in range(pt):
            xs[i] = x[int(packed[pos + 3 + i])]
        if kind == GAUSSIAN:
            grid_eval(packed[pos + 3 + pt : pos + 3 + pt + length], xs, part, rest)
        else:
            _triangular_at(packed, pos + 3 + pt, xs, part, rest)
        if term == 0:
            for o in range(n_out):
                out[o] = part[o]
        else:
            for o in range(n_out):
                out[o] += part[o]
        pos += 3 + pt + length


@njit()
def _sum_loop(packed, x, calls, scratch):  # type: ignore[no-untyped-def]
    out = np.empty(int(packed[1]))
    total = 0.0
    for _ in range(calls):
        sum_eval(packed, x, out, scratch)
        total += out[0]
    return total


def sum_seconds_per_call(
    packed: Array,
    x: Array,
    budget: float = 2e-3,
    clock: Callable[[], float] = time.perf_counter,
) -> float:
    """Mean cost (s) of one :func:`sum_eval` at ``x``, timed over about ``budget`` seconds
    of ``clock`` (wall time by default; ``time.process_time`` leaves out the time the process
    waits for a core on a busy machine)."""
    scratch = np.empty(sum_scratch_size(packed))
    x = np.ascontiguousarray(x, dtype=float)
    _sum_loop(packed, x, 1, scratch)
    t0 = clock()
    _sum_loop(packed, x, 10, scratch)
    first = (clock() - t0) / 10
    calls = max(10, min(1_000_000, int(budget / max(first, 1e-9))))
    t0 = clock()
    _sum_loop(packed, x, calls, scratch)
    return (clock() - t0) / calls
