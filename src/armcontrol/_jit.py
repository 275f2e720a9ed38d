"""Numba compilation with an on-disk cache that is never stale.

Numba's cache (``cache=True``) keys each compiled function by a hash of *its own* source
file only. A cached function that calls a compiled function of another file, or reads a
constant from it, keeps the machine code built against the old version when only that other
file changes (Numba's documentation, "Cache notes"): the next run loads it and computes with
yesterday's kernel, silently. armcontrol's laws call the rigid-body kernels, the engine calls
the laws and the integrators, so every compiled function here is cached under the hash of all
the files listed in :data:`KERNEL_SOURCES` together: change any of them and every cached
kernel is compiled again.

:func:`njit` is ``numba.njit`` with that cache; use it for every compiled function of the
package. A locator set by the user through ``NUMBA_CACHE_LOCATOR_CLASSES`` still decides
where the cache lives; only the freshness test changes.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba
from numba.core import caching

_PACKAGE = Path(__file__).resolve().parent

#: The files whose code or constants Numba compiles into armcontrol's kernels, relative to
#: the package. A test checks that every module defining a compiled function, and every
#: module a compiled function takes a constant from, is listed.
KERNEL_SOURCES: tuple[str, ...] = (
    "_borrowed.py",  # borrow(), an intrinsic compiled into the laws and the loop
    "models/kernels.py",
    "fuzzy/kernels.py",
    "fuzzy/membership.py",  # _D_MAX, read by the fuzzy kernels
    "controllers/laws.py",
    "simulation/integrators.py",
    "simulation/engine.py",
)


def kernels_digest() -> str:
    """SHA-256 of the bytes of every file of :data:`KERNEL_SOURCES`, in that order."""
    digest = hashlib.sha256()
    for rel in KERNEL_SOURCES:
        digest.update(rel.encode())
        digest.update((_PACKAGE / rel).read_bytes())
    return digest.hexdigest()


_DIGEST: str | None = None


def _digest() -> str:
    global _DIGEST
    if _DIGEST is None:  # once per process: the files do not change under a running process
        _DIGEST = kernels_digest()
    return _DIGEST


class _WholeKernelsLocator:
    """Numba's own locator for a function, whose source stamp also covers every kernel file."""

    def __init__(self, inner: Any) -> None:
        self._inner = inner

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)

    def get_source_stamp(self) -> tuple[Any, str]:
        return (self._inner.get_source_stamp(), _digest())


class _KernelsCacheImpl(caching.CompileResultCacheImpl):  # type: ignore[misc]
    def __init__(self, py_func: Callable[..., Any]) -> None:
        super().__init__(py_func)
        self._locator = _WholeKernelsLocator(self._locator)


class _KernelsFunctionCache(caching.FunctionCache):  # type: ignore[misc]
    _impl_class = _KernelsCacheImpl


def njit(**options: Any) -> Callable[[Callable[..., Any]], Any]:
    """``numba.njit(**options)`` cached on disk under the digest of all kernel files.

    ``cache`` is not an option here: every compiled function of the package is cached.
    """
    if "cache" in options:
        raise TypeError("njit() caches every function; do not pass cache")

    def decorate(func: Callable[..., Any]) -> Any:
        dispatcher = numba.njit(**options)(func)
        # what Dispatcher.enable_caching() does, with the cache class above
        dispatcher._cache = _KernelsFunctionCache(dispatcher.py_func)
        return dispatcher

    return decorate
