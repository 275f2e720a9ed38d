# mypy: disable-error-code="no-untyped-def"
"""Borrowed array views for the hot loops of compiled code.

Numba counts references to every array: each call of a compiled function increments and
decrements the count of each array argument, and each view (``a[k]``, ``a[:n]``) does the
same. The count is updated atomically, about 10 ns each, and one closed-loop step makes
some two hundred such updates (the law, the Newton–Euler passes, four articulated-body
passes): measured, a quarter of the step. :func:`borrow` returns the same array without a
reference count (its ``meminfo`` is null), so that calls and views made with it cost
nothing extra.

A borrowed array does not keep its memory alive. Use it only for arrays that are owned by
a caller for longer than the borrowed view is used — the arguments of the function that
borrows them — and never return or store it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from numba.core import cgutils
from numba.extending import intrinsic

__all__ = ["borrow"]


@intrinsic
def _borrow(typingctx, arr):
    """The array ``arr`` (same data, shape and strides) without a reference count."""

    def codegen(context, builder, signature, args):
        src = context.make_array(arr)(context, builder, value=args[0])
        out = context.make_array(arr)(context, builder)
        for name in ("nitems", "itemsize", "data", "shape", "strides"):
            setattr(out, name, getattr(src, name))
        out.meminfo = cgutils.get_null_value(out.meminfo.type)
        out.parent = cgutils.get_null_value(out.parent.type)
        return out._getvalue()

    return arr(arr), codegen


#: ``borrow(arr)`` inside compiled code (typed here for callers; the object is the intrinsic).
borrow: Callable[[Any], Any] = _borrow  # type: ignore[assignment]
