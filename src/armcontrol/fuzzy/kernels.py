"""Compiled evaluation of the fuzzy systems used inside the control laws.

:func:`pack_grid` flattens a :class:`~armcontrol.fuzzy.GridRuleBase` into one float vector
that a compiled law carries in its ``aux`` data; :func:`grid_eval` evaluates it (eq 44) with
the same log-domain stabilisation and the same order of contractions as
``GridRuleBase.__call__``; :func:`normalized_basis` is eq 54 for one SISO system.

Packed grid layout (float64): ``[p, n_out, m_1 … m_p, centres (Σm), widths (Σm),
consequents (R·n_out, C order of the grid)]``.
"""

from __future__ import annotations

import time

import numba
import numpy as np

from .._types import Array
from .membership import _D_MAX
from .rulebase import GridRuleBase


def pack_grid(rule_base: GridRuleBase) -> Array:
    """The flat vector of a grid rule base (layout in the module docstring)."""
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


@numba.njit(cache=True)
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


@numba.njit(cache=True)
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


@numba.njit(cache=True)
def _grid_loop(packed, x, calls):  # type: ignore[no-untyped-def]
    out = np.empty(int(packed[1]))
    scratch = np.empty(grid_scratch_size_compiled(packed))
    total = 0.0
    for _ in range(calls):
        grid_eval(packed, x, out, scratch)
        total += out[0]
    return total


@numba.njit(cache=True)
def grid_scratch_size_compiled(packed):  # type: ignore[no-untyped-def]
    """:func:`grid_scratch_size` inside compiled code."""
    p, n_out = int(packed[0]), int(packed[1])
    total, rules = 0, 1
    for i in range(p):
        m = int(packed[2 + i])
        total += m
        rules *= m
    return total + rules * n_out // int(packed[2])


def grid_seconds_per_call(packed: Array, x: Array, budget: float = 2e-3) -> float:
    """Mean cost (s) of one :func:`grid_eval` at ``x``, timed over about ``budget`` seconds."""
    _grid_loop(packed, x, 1)
    t0 = time.perf_counter()
    _grid_loop(packed, x, 10)
    first = (time.perf_counter() - t0) / 10
    calls = max(10, min(100_000, int(budget / max(first, 1e-9))))
    t0 = time.perf_counter()
    _grid_loop(packed, x, calls)
    return (time.perf_counter() - t0) / calls
