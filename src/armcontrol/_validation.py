"""Argument checks shared by the public API.

Each helper names the argument in its error: a wrong type (a bool or a string where a number
is expected, None, an object of another class) raises
:class:`~armcontrol.errors.InvalidTypeError` (a TypeError), a wrong value of the right type
(sign, range, shape, non-finite) :class:`~armcontrol.errors.InvalidParameterError` (a
ValueError). Numbers are numbers: ``True`` is not 1 and ``"5"`` is not 5.
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ._names import did_you_mean
from ._types import Array
from .errors import InvalidParameterError, InvalidTypeError

_OK: Any = object()


def is_real(value: Any) -> bool:
    """Whether ``value`` is one real number: an int or float (NumPy's too), not a bool."""
    kind = type(value)
    if kind is float or kind is int:  # the common case first: the ABC check below is slow
        return True
    if isinstance(value, (bool, np.bool_)):
        return False
    if isinstance(value, (np.floating, np.integer, numbers.Real)):
        return True
    return isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf"


def _non_number(value: Any) -> Any:
    """The first element of ``value`` (a number, or nested lists, tuples or arrays of them)
    that is not a real number, or ``_OK``."""
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "iuf":
            return _OK
        if value.dtype.kind != "O":
            return value.flat[0] if value.size else value
        for item in value.flat:
            bad = _non_number(item)
            if bad is not _OK:
                return bad
        return _OK
    if is_real(value):
        return _OK
    if isinstance(value, (list, tuple)):
        if all(type(item) is float or type(item) is int for item in value):
            return _OK  # a flat list of plain numbers (bool is not int here)
        for item in value:
            bad = _non_number(item)
            if bad is not _OK:
                return bad
        return _OK
    return value


def check_numbers(name: str, value: Any) -> None:
    """Raise :class:`InvalidTypeError` unless ``value`` is a real number or an array (nested
    sequence) of them: no bool, string, None or complex anywhere in it."""
    bad = _non_number(value)
    if bad is _OK:
        return
    where = "" if bad is value else f" (in {_short(value)})"
    raise InvalidTypeError(
        f"{name} must be a number or an array of numbers, got {_short(bad)} "
        f"of type {type(bad).__name__}{where}"
    )


def _short(value: Any, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def check_type(name: str, value: Any, types: type | tuple[type, ...], expected: str) -> None:
    """Raise :class:`InvalidTypeError` ("``name`` must be ``expected``") unless ``value`` is an
    instance of ``types``."""
    if not isinstance(value, types):
        raise InvalidTypeError(f"{name} must be {expected}, got {type(value).__name__}")


def as_float_array(name: str, value: Any, *, copy: bool = False) -> Array:
    """Return ``value`` (numbers, or nested sequences or arrays of them) as a float array of
    any shape; a new array if ``copy``. Nothing is checked beyond the types and regularity."""
    check_numbers(name, value)
    try:
        return np.array(value, dtype=float) if copy else np.asarray(value, dtype=float)
    except ValueError as exc:  # ragged nesting: the types were checked above
        raise InvalidParameterError(
            f"{name} must be a regular array of numbers, got {_short(value)}"
        ) from exc


def as_vector(name: str, value: ArrayLike, n: int | None = None, *, finite: bool = True) -> Array:
    """Return ``value`` as a float array of shape ``(n,)``; a scalar is broadcast to ``(n,)``."""
    arr = as_float_array(name, value, copy=True)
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


def _real(name: str, value: Any) -> float:
    if not is_real(value):
        raise InvalidTypeError(
            f"{name} must be a number, got {_short(value)} of type {type(value).__name__}"
        )
    return float(value)


def as_scalar(name: str, value: Any) -> float:
    """Return a finite float (any sign)."""
    x = _real(name, value)
    if not np.isfinite(x):
        raise InvalidParameterError(f"{name} must be a finite number, got {value!r}")
    return x


def as_positive(name: str, value: Any, *, allow_zero: bool = False) -> float:
    """Return a finite positive scalar."""
    x = _real(name, value)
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
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise InvalidTypeError(
            f"{name} must be an integer >= {minimum}, got {_short(value)} "
            f"of type {type(value).__name__}"
        )
    if value < minimum:
        raise InvalidParameterError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def one_of(name: str, value: Any, choices: Sequence[str]) -> str:
    """Check that ``value`` is one of ``choices``."""
    if not isinstance(value, str):
        raise InvalidTypeError(
            f"{name} must be one of {list(choices)}, got {_short(value)} "
            f"of type {type(value).__name__}"
        )
    if value not in choices:
        raise InvalidParameterError(
            f"{name} must be one of {list(choices)}, got {value!r}{did_you_mean(value, choices)}"
        )
    return str(value)


def whole_samples(duration: float, sample_time: float, name: str = "duration") -> int:
    """The number N >= 1 of samples of ``sample_time`` in ``duration`` (both s, checked > 0).

    ``duration`` must be N whole samples (to 1e-9 relative): a horizon is never rounded.
    """
    ts = as_positive("sample_time", sample_time)
    d = as_positive(name, duration)
    ratio = d / ts
    if ratio > 2**62:
        raise InvalidParameterError(
            f"{name} = {d:g} s is {ratio:.3g} samples of sample_time = {ts:g} s: far too many"
        )
    n = int(round(ratio))
    if n < 1 or abs(n * ts - d) > 1e-9 * max(1.0, d):
        near = max(1, n) * ts
        raise InvalidParameterError(
            f"{name} must be a whole number (>= 1) of sample_time = {ts:g} s, got {d:.12g} s "
            f"(nearest: {near:.12g} s)"
        )
    return n


def format_bytes(size: float) -> str:
    """A byte count in the largest binary unit that keeps it >= 1 (e.g. ``'5.40 GiB'``)."""
    for unit, scale in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if size >= scale:
            return f"{size / scale:.3g} {unit}"
    return f"{size:.0f} B"


def format_seconds(seconds: float) -> str:
    """A duration in s, min, h or days, whichever reads best."""
    for unit, scale in (("days", 86400.0), ("h", 3600.0), ("min", 60.0)):
        if seconds >= scale:
            return f"{seconds / scale:.3g} {unit}"
    return f"{seconds:.3g} s"


def as_flag(name: str, value: Any) -> bool:
    """Return ``value`` if it is a bool (NumPy's too); a number or a string is not a flag."""
    if not isinstance(value, (bool, np.bool_)):
        raise InvalidTypeError(
            f"{name} must be True or False, got {_short(value)} of type {type(value).__name__}"
        )
    return bool(value)
