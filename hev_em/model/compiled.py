"""numba's njit with its on-disk cache where numba can write one: the rule in one place.

The compiled kernels (the S/P-HEV's envelope, the DP's stages and pass, the batch loops)
are compiled once per install and then loaded; where numba finds no cache directory to
write (its "no locator" RuntimeError: a read-only install without a home) each process
compiles them instead.
"""

from __future__ import annotations

from collections.abc import Callable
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
