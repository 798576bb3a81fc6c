"""One stage of the backward pass, compiled: V_k on a node range from V_{k+1}.

hev_em.dp.backward states the method (each linear piece of the engine-on fuel is one
sliding-window minimum of V_{k+1}(j) + B*j; engine off is a shift or a window with
slope 0). This is its arithmetic in numba (cache=True), for several value rows at
once (the engine states of hev_em.dp.engine_dp share one stage's moves). The sums are
the same IEEE operations in the same order as the numpy statement; a minimum is exact
whichever way it is taken, so V is the numpy version's bit for bit (test/dp/test_dp_units.py).

Pieces come as rows (m_a, m_b, A, B) of a float array: moves m in [m_a, m_b] cost
A + B*m grams.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from numba import njit

FloatArray = npt.NDArray[np.float64]


@njit(cache=True, fastmath={"nnan"})
def _pairwise_min(src: FloatArray, dst: FloatArray, size: int, span: int) -> None:
    """dst[t] = min(src[t], src[t + span]) for t < size (a loop the compiler vectorises)."""
    for t in range(size):
        lo, up = src[t], src[t + span]
        dst[t] = lo if lo < up else up


@njit(cache=True)
def window_min_into(x: FloatArray, w: int, out: FloatArray, a: FloatArray, b: FloatArray) -> None:
    """out[r] = min(x[r : r + w]) for r = 0 .. len(out) - 1, by doubling (as
    hev_em.dp.backward.window_min); a and b are scratch of at least len(x)."""
    n = out.size
    size = n + w - 1
    a[:size] = x[:size]
    span = 1
    in_a = True
    while 2 * span <= w:
        size -= span
        if in_a:
            _pairwise_min(a, b, size, span)
        else:
            _pairwise_min(b, a, size, span)
        in_a = not in_a
        span *= 2
    src = a if in_a else b
    if span == w:
        out[:] = src[:n]
    else:
        _pairwise_min(src, out, n, w - span)


@njit(cache=True)
def _fold(best: FloatArray, part: FloatArray) -> None:
    for r in range(best.size):
        p, q = part[r], best[r]
        best[r] = p if p < q else q


@njit(cache=True)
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
    base = pad + lo
    out = np.full((vpad.shape[0], n), np.inf)
    part = np.empty(n)
    span = n + int(max(0.0, pieces[:, 1].max() - pieces[:, 0].min())) if pieces.shape[0] else n
    span = max(span, n + off_b - off_a)
    xs, a, b = np.empty(span + 1), np.empty(span + 1), np.empty(span + 1)
    for s in range(vpad.shape[0]):
        v = vpad[s]
        best = out[s]
        for q in range(pieces.shape[0]):
            m_a, m_b = int(pieces[q, 0]), int(pieces[q, 1])
            a_g, b_g = pieces[q, 2], pieces[q, 3]
            w = m_b - m_a + 1
            if w <= narrow:  # a few moves: shifted copies beat a sliding window
                for m in range(m_a, m_b + 1):
                    cost = a_g + b_g * m
                    for r in range(n):
                        part[r] = v[base + m + r] + cost
                    _fold(best, part)
                continue
            x = v[base + m_a : base + m_b + n]
            # cost A + B*m at m = m_a + (t - r): min_t (V + B*t) - B*r + A + B*m_a
            offset = a_g + b_g * m_a
            if b_g != 0.0:
                for t in range(x.size):
                    xs[t] = x[t] + b_g * ramp[t]
                window_min_into(xs[: x.size], w, part, a, b)
                for r in range(n):
                    part[r] = (part[r] - b_g * ramp[r]) + offset
            else:
                window_min_into(x, w, part, a, b)
                for r in range(n):
                    part[r] = part[r] + offset
            _fold(best, part)
        if has_floor:
            for r in range(n):
                part[r] = v[base + floor_m + r] + floor_cost
            _fold(best, part)
        if has_off:
            window_min_into(v[base + off_a : base + off_b + n], off_b - off_a + 1, part, a, b)
            _fold(best, part)
    return out


@njit(cache=True)
def engine_stage(
    vpad: FloatArray,
    pad: int,
    lo: int,
    hi: int,
    moves: tuple[FloatArray, int, float, bool, int, int, bool],
    may_stop: npt.NDArray[np.bool_],
    may_start: npt.NDArray[np.bool_],
    start_g: float,
    ramp: FloatArray,
    narrow: int,
) -> FloatArray:
    """V_k over (engine state, node) of hev_em.dp.engine_dp: rows 0 .. c_on - 1 are (on,
    c = 1 ..), the rest (off, c = 1 ..); the engine-on states take the stage's pieces and
    floor move, the engine-off states its window (moves: Moves.packed);
    may_stop[c - 1] / may_start[c - 1]: the state's c steps lasted their minimum."""
    pieces, floor_m, floor_cost, has_floor, off_a, off_b, has_off = moves
    c_on, c_off = may_stop.size, may_start.size
    n = hi - lo + 1
    on_all = np.full((c_on, n), np.inf)
    off_all = np.full((c_off, n), np.inf)
    if pieces.shape[0] > 0 or has_floor:
        on_all = stage_values(
            vpad[:c_on], pad, lo, hi, pieces, floor_m, floor_cost, has_floor, 0, 0, False,
            ramp, narrow,
        )  # fmt: skip
    if has_off:
        off_all = stage_values(
            vpad[c_on:], pad, lo, hi, pieces[:0], 0, 0.0, False, off_a, off_b, True,
            ramp, narrow,
        )  # fmt: skip
    vk = np.empty((c_on + c_off, n))
    for c in range(1, c_on + 1):
        v = on_all[min(c + 1, c_on) - 1]
        for r in range(n):
            x, y = v[r], off_all[0, r]
            vk[c - 1, r] = (x if x < y else y) if may_stop[c - 1] else x
    for c in range(1, c_off + 1):
        v = off_all[min(c + 1, c_off) - 1]
        for r in range(n):
            x, y = v[r], on_all[0, r] + start_g
            vk[c_on + c - 1, r] = (x if x < y else y) if may_start[c - 1] else x
    return vk
