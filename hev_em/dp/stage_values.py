"""One stage of the backward pass, compiled: V_k on a node range from V_{k+1}.

hev_em.dp.backward states the method (each linear piece of the engine-on fuel is one
sliding-window minimum of V_{k+1}(j) + B*j; engine off is a shift or a window with
slope 0). This is its arithmetic in numba (cache=True), for several value rows at
once (the engine states of hev_em.dp.engine_dp share one stage's moves). The sums are
the same IEEE operations in the same order as the numpy statement; a minimum is exact
whichever way it is taken, so V is the numpy version's bit for bit
(test/dp/test_dp_stage_values.py).

Speed: the nodes are taken in chunks of CHUNK, and each chunk runs all its passes (V + B*j,
the doubling minimum in place, the piece's offset and the fold into the running best) on a
scratch that stays in the first-level cache; each node is folded in the same order as the
numpy statement (pieces, the floor move, the engine-off window), so chunking changes no bit.

Pieces come as rows (m_a, m_b, A, B) of a float array: moves m in [m_a, m_b] cost
A + B*m grams.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt
from numba import njit

FloatArray = npt.NDArray[np.float64]

#: Nodes per chunk: the chunk's scratch (CHUNK + the widest window doubles) stays in L1.
CHUNK = 512


def jit(fastmath: Any = False) -> Callable[[Any], Any]:
    """njit(cache=True), or without the cache where numba finds no cache directory to write
    (its "no locator" RuntimeError, as hev_em/sim/batch.py::_kernels handles it)."""

    def wrap(f: Any) -> Any:
        try:
            return njit(cache=True, fastmath=fastmath)(f)
        except RuntimeError:
            return njit(fastmath=fastmath)(f)

    return wrap


@jit(fastmath={"nnan"})
def _doubling(a: FloatArray, size: int, w: int) -> int:
    """In place: a[t] = min(a[t : t + span]) for the largest power of two span <= w, for
    t < size - span + 1 (a[:size] the input); returns span."""
    span = 1
    while 2 * span <= w:
        size -= span
        for t in range(size):
            lo, up = a[t], a[t + span]
            a[t] = lo if lo < up else up
        span *= 2
    return span


@jit()
def window_min_into(x: FloatArray, w: int, out: FloatArray, a: FloatArray, b: FloatArray) -> None:
    """out[r] = min(x[r : r + w]) for r = 0 .. len(out) - 1, by doubling (as
    hev_em.dp.backward.window_min); a is scratch of at least len(out) + w - 1 (b: unused,
    kept for the callers' signature)."""
    n = out.size
    size = n + w - 1
    a[:size] = x[:size]
    span = _doubling(a, size, w)
    d = w - span
    for r in range(n):
        lo, up = a[r], a[r + d]
        out[r] = lo if lo < up else up


@jit()
def rows_values(
    vpad: FloatArray,
    s0: int,
    s1: int,
    pad: int,
    lo: int,
    n: int,
    pieces: FloatArray,
    q0: int,
    q1: int,
    floor_m: int,
    floor_cost: float,
    has_floor: bool,
    off_a: int,
    off_b: int,
    has_off: bool,
    ramp: FloatArray,
    narrow: int,
    out: FloatArray,
    a: FloatArray,
) -> None:
    """out[s - s0, :n] = V_k on nodes lo .. lo + n - 1 for rows s0 .. s1 - 1 of vpad: the least
    over pieces q0 .. q1 - 1, the rounded-down lowest move and the engine-off window; +inf
    where a row has no decision. a: scratch of at least CHUNK + the widest window."""
    base = pad + lo
    for s in range(s0, s1):
        v = vpad[s]
        best = out[s - s0]
        for r0 in range(0, n, CHUNK):
            c = min(CHUNK, n - r0)
            b0 = base + r0
            for r in range(c):
                best[r0 + r] = np.inf
            for q in range(q0, q1):
                m_a, m_b = int(pieces[q, 0]), int(pieces[q, 1])
                a_g, b_g = pieces[q, 2], pieces[q, 3]
                w = m_b - m_a + 1
                if w <= narrow:  # a few moves: shifted copies beat a sliding window
                    for m in range(m_a, m_b + 1):
                        cost = a_g + b_g * m
                        for r in range(c):
                            p, u = v[b0 + m + r] + cost, best[r0 + r]
                            best[r0 + r] = p if p < u else u
                    continue
                # cost A + B*m at m = m_a + (t - r): min_t (V + B*t) - B*r + A + B*m_a
                offset = a_g + b_g * m_a
                x0, size = b0 + m_a, c + w - 1
                if b_g != 0.0:
                    for t in range(size):
                        a[t] = v[x0 + t] + b_g * ramp[r0 + t]
                else:
                    for t in range(size):
                        a[t] = v[x0 + t]
                d = w - _doubling(a, size, w)
                if b_g != 0.0:
                    for r in range(c):
                        x, y = a[r], a[r + d]
                        p = ((x if x < y else y) - b_g * ramp[r0 + r]) + offset
                        u = best[r0 + r]
                        best[r0 + r] = p if p < u else u
                else:
                    for r in range(c):
                        x, y = a[r], a[r + d]
                        p = (x if x < y else y) + offset
                        u = best[r0 + r]
                        best[r0 + r] = p if p < u else u
            if has_floor:
                for r in range(c):
                    p, u = v[b0 + floor_m + r] + floor_cost, best[r0 + r]
                    best[r0 + r] = p if p < u else u
            if has_off:
                w = off_b - off_a + 1
                x0 = b0 + off_a
                if w == 1:  # MO: one shifted copy
                    for r in range(c):
                        p, u = v[x0 + r], best[r0 + r]
                        best[r0 + r] = p if p < u else u
                else:
                    for t in range(c + w - 1):
                        a[t] = v[x0 + t]
                    d = w - _doubling(a, c + w - 1, w)
                    for r in range(c):
                        x, y = a[r], a[r + d]
                        p = x if x < y else y
                        u = best[r0 + r]
                        best[r0 + r] = p if p < u else u


@jit()
def scratch_size(pieces: FloatArray, off_a: int, off_b: int, has_off: bool) -> int:
    """Length of the scratch rows_values needs for these moves."""
    w = 1
    for q in range(pieces.shape[0]):
        w = max(w, int(pieces[q, 1] - pieces[q, 0]) + 1)
    if has_off:
        w = max(w, off_b - off_a + 1)
    return CHUNK + w


@jit()
def stage_values(
    vpad: FloatArray,
    pad: int,
    lo: int,
    hi: int,
    pieces: FloatArray,
    floor_m: int,
    floor_cost: float,
    has_floor: bool,
    off_a: int,
    off_b: int,
    has_off: bool,
    ramp: FloatArray,
    narrow: int,
) -> FloatArray:
    """V_k on nodes lo..hi for each row of vpad (V_{k+1}, padded by pad): the least over
    the stage's pieces, its rounded-down lowest move and its engine-off window; +inf
    where a row has no decision."""
    n = hi - lo + 1
    out = np.empty((vpad.shape[0], n))
    a = np.empty(scratch_size(pieces, off_a, off_b, has_off))
    rows_values(
        vpad, 0, vpad.shape[0], pad, lo, n, pieces, 0, pieces.shape[0], floor_m, floor_cost,
        has_floor, off_a, off_b, has_off, ramp, narrow, out, a,
    )  # fmt: skip
    return out
