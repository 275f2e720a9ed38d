"""Argument checks shared by the public API.

Each helper raises :class:`~armcontrol.errors.InvalidParameterError` naming the argument.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ._types import Array
from .errors import InvalidParameterError


def as_vector(name: str, value: ArrayLike, n: int | None = None, *, finite: bool = True) -> Array:
    """Return ``value`` as a float array of shape ``(n,)``; a scalar is broadcast to ``(n,)``."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidParameterError(f"{name} must be numeric, got {value!r}") from exc
    if arr.ndim == 0 and n is not None:
        arr = np.full(n, float(arr))
    if arr.ndim != 1 or (n is not None and arr.shape[0] != n):
        want = f"({n},)" if n is not None else "(n,)"
        raise InvalidParameterError(f"{name} must have shape {want}, got shape {arr.shape}")
    if finite and not np.all(np.isfinite(arr)):
        raise InvalidParameterError(f"{name} must be finite, got {arr}")
    return arr


def as_gain(name: str, value: ArrayLike, n: int, *, allow_zero: bool = False) -> Array:
    """Return a per-joint gain vector of shape ``(n,)``; must be finite and > 0 (or >= 0)."""
    arr = as_vector(name, value, n)
    bad = arr < 0 if allow_zero else arr <= 0
    if np.any(bad):
        rel = ">= 0" if allow_zero else "> 0"
        raise InvalidParameterError(f"{name} must be {rel} for every joint, got {arr}")
    return arr


def as_scalar(name: str, value: Any) -> float:
    """Return a finite float (any sign)."""
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidParameterError(f"{name} must be a finite number, got {value!r}") from exc
    if not np.isfinite(x):
        raise InvalidParameterError(f"{name} must be a finite number, got {value!r}")
    return x


def as_positive(name: str, value: Any, *, allow_zero: bool = False) -> float:
    """Return a finite positive scalar."""
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidParameterError(f"{name} must be a number, got {value!r}") from exc
    if not np.isfinite(x) or x < 0 or (x == 0 and not allow_zero):
        rel = ">= 0" if allow_zero else "> 0"
        raise InvalidParameterError(f"{name} must be finite and {rel}, got {value!r}")
    return x


def as_fraction(name: str, value: Any) -> float:
    """Return a float strictly between 0 and 1."""
    x = as_scalar(name, value)
    if not 0.0 < x < 1.0:
        raise InvalidParameterError(f"{name} must be in (0, 1), got {value!r}")
    return x


def as_int(name: str, value: Any, *, minimum: int = 1) -> int:
    """Return an integer >= ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InvalidParameterError(f"{name} must be an integer >= {minimum}, got {value!r}")
    if value < minimum:
        raise InvalidParameterError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def one_of(name: str, value: Any, choices: Sequence[str]) -> str:
    """Check that ``value`` is one of ``choices``."""
    if value not in choices:
        raise InvalidParameterError(f"{name} must be one of {list(choices)}, got {value!r}")
    return str(value)
