"""numba's njit with its on-disk cache where numba can write one: the rule in one place.

The compiled kernels (the S/P-HEV's envelope, the DP's stages and pass, the batch loops)
are compiled once per install and then loaded; where numba finds no cache directory to
write (its "no locator" RuntimeError: a read-only install without a home) each process
compiles them instead.
"""

from __future__ import annotations

from collections.abc import Callable
from types import ModuleType
from typing import Any


def jit(fastmath: Any = False) -> Callable[[Any], Any]:
    """A decorator: njit(cache=True, fastmath=...), or without the cache (module doc).
    numba loads at the first function decorated, not when this module is imported."""
    from numba import njit

    def wrap(f: Any) -> Any:
        try:
            return njit(cache=True, fastmath=fastmath)(f)
        except RuntimeError:  # numba: "cannot cache function ...: no locator available"
            return njit(fastmath=fastmath)(f)

    return wrap


class Deferred:
    """A compiled module's attributes, imported at the first one asked for: `load` holds the
    import statement (numba loads then, not when the caller is imported) and each attribute
    is then a plain one, so a per-step call costs no import."""

    def __init__(self, load: Callable[[], ModuleType]) -> None:
        self._load = load

    def __getattr__(self, name: str) -> Any:
        value = getattr(self._load(), name)
        setattr(self, name, value)
        return value
