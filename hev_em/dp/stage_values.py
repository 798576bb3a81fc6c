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

import numpy as np
import numpy.typing as npt

from hev_em.model.compiled import jit

FloatArray = npt.NDArray[np.float64]

#: Nodes per chunk: the chunk's scratch (CHUNK + the widest window doubles) stays in L1.
CHUNK = 512

#: Windows at least this wide take van Herk-Gil-Werman (3 passes), narrower ones doubling.
VHGW_MIN = 8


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
def _shifts(
    v: FloatArray, b0: int, r0: int, c: int, sm: npt.NDArray[np.int64], sc: FloatArray,
    best: FloatArray,
) -> None:  # fmt: skip
    """Fold v[b0 + sm[j] + r] + sc[j] into best[r0 + r] for every shift move j, four moves
    a pass (one load and store of best for four moves)."""
    ns, j = sm.size, 0
    while ns - j >= 4:
        m1, m2, m3, m4 = b0 + sm[j], b0 + sm[j + 1], b0 + sm[j + 2], b0 + sm[j + 3]
        c1, c2, c3, c4 = sc[j], sc[j + 1], sc[j + 2], sc[j + 3]
        for r in range(c):
            u = best[r0 + r]
            p = v[m1 + r] + c1
            u = p if p < u else u
            p = v[m2 + r] + c2
            u = p if p < u else u
            p = v[m3 + r] + c3
            u = p if p < u else u
            p = v[m4 + r] + c4
            best[r0 + r] = p if p < u else u
        j += 4
    while j < ns:
        m1, c1 = b0 + sm[j], sc[j]
        for r in range(c):
            p, u = v[m1 + r] + c1, best[r0 + r]
            best[r0 + r] = p if p < u else u
        j += 1


@jit(fastmath={"nnan"})
def _block_scans(
    v: FloatArray, x0: int, b_g: float, ramp: FloatArray, r0: int, size: int, w: int,
    g: FloatArray, h: FloatArray,
) -> None:  # fmt: skip
    """x[t] = v[x0 + t] (+ b_g * ramp[r0 + t] when b_g != 0) for t < size, in blocks of w:
    g[t] the least of x from t's block start to t, h[t] from t to its block end (van Herk,
    Gil and Werman: min(x[r : r + w]) = min(h[r], g[r + w - 1]))."""
    for t0 in range(0, size, w):
        t1 = min(t0 + w, size)
        m = np.inf
        for t in range(t0, t1):
            y = v[x0 + t] + b_g * ramp[r0 + t] if b_g != 0.0 else v[x0 + t]
            m = y if y < m else m
            g[t] = m
        m = np.inf
        for t in range(t1 - 1, t0 - 1, -1):
            y = v[x0 + t] + b_g * ramp[r0 + t] if b_g != 0.0 else v[x0 + t]
            m = y if y < m else m
            h[t] = m


@jit()
def _piece_fold(
    v: FloatArray, x0: int, b_g: float, offset: float, shifted: bool, ramp: FloatArray,
    r0: int, c: int, w: int, a: FloatArray, best: FloatArray,
) -> None:  # fmt: skip
    """Fold p[r] = min(x[r : r + w]) (x as _block_scans) into best[r0 + r] for r < c, with
    p := (p - b_g * ramp[r0 + r]) + offset when b_g != 0, p + offset when b_g == 0 (if
    shifted). The minimum by van Herk-Gil-Werman for w >= VHGW_MIN (three passes whatever
    w), else by doubling in place; a: scratch of 2 * (c + w)."""
    size, half = c + w - 1, a.size // 2
    if w >= VHGW_MIN:
        g, h, d = a[:half], a[half:], w - 1
        _block_scans(v, x0, b_g, ramp, r0, size, w, g, h)
    else:
        g = h = a
        if b_g != 0.0:
            for t in range(size):
                a[t] = v[x0 + t] + b_g * ramp[r0 + t]
        else:
            for t in range(size):
                a[t] = v[x0 + t]
        d = w - _doubling(a, size, w)
    for r in range(c):
        x, y = h[r], g[r + d]
        p = x if x < y else y
        if shifted:
            p = (p - b_g * ramp[r0 + r]) + offset if b_g != 0.0 else p + offset
        u = best[r0 + r]
        best[r0 + r] = p if p < u else u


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
    ref: int = -1,
) -> None:
    """out[s - s0, :n] = V_k on nodes lo .. lo + n - 1 for rows s0 .. s1 - 1 of vpad: the least
    over pieces q0 .. q1 - 1, the rounded-down lowest move and the engine-off window; +inf
    where a row has no decision. a: scratch of at least scratch_size(widest window).

    ref (a row in s0..s1-1, or -1): a chunk of another row whose V_{k+1} equals row ref's
    over every node its moves reach takes ref's values, which are the same arithmetic on the
    same floats (engine states whose timer does not bind hold equal values).

    Single moves (the moves of pieces at most `narrow` wide, the floor move, a one-move
    engine-off window) are folded four a pass, the wider pieces and windows one window
    minimum each: the same values as the numpy statement in another order of an exact min."""
    ns = (1 if has_floor else 0) + (1 if has_off and off_a == off_b else 0)
    for q in range(q0, q1):
        w = int(pieces[q, 1] - pieces[q, 0]) + 1
        ns += w if w <= narrow else 0
    sm, sc = np.empty(ns, dtype=np.int64), np.empty(ns)
    j = 0
    for q in range(q0, q1):
        m_a, m_b = int(pieces[q, 0]), int(pieces[q, 1])
        if m_b - m_a + 1 <= narrow:
            for m in range(m_a, m_b + 1):
                sm[j], sc[j] = m, pieces[q, 2] + pieces[q, 3] * m
                j += 1
    if has_floor:
        sm[j], sc[j] = floor_m, floor_cost
        j += 1
    if has_off and off_a == off_b:  # MO: V_{k+1} itself, one shifted copy
        sm[j], sc[j] = off_a, 0.0
    m_lo, m_hi = _move_span(pieces, q0, q1, floor_m, has_floor, off_a, off_b, has_off)
    base = pad + lo
    order = np.arange(s0, s1)
    if s0 <= ref < s1:  # the reference row first: the others may copy its chunks
        order[0], order[ref - s0] = ref, s0
    for s in order:
        v = vpad[s]
        best = out[s - s0]
        for r0 in range(0, n, CHUNK):
            c = min(CHUNK, n - r0)
            b0 = base + r0
            if s != ref and s0 <= ref < s1 and _same(v, vpad[ref], b0 + m_lo, b0 + c - 1 + m_hi):
                best[r0 : r0 + c] = out[ref - s0, r0 : r0 + c]  # same V_{k+1} in reach
                continue
            for r in range(c):
                best[r0 + r] = np.inf
            for q in range(q0, q1):
                m_a, m_b = int(pieces[q, 0]), int(pieces[q, 1])
                a_g, b_g = pieces[q, 2], pieces[q, 3]
                w = m_b - m_a + 1
                if w > narrow:
                    # cost A + B*m at m = m_a + (t - r): min_t (V + B*t) - B*r + A + B*m_a
                    offset = a_g + b_g * m_a
                    _piece_fold(v, b0 + m_a, b_g, offset, True, ramp, r0, c, w, a, best)
            if has_off and off_b > off_a:
                w = off_b - off_a + 1
                _piece_fold(v, b0 + off_a, 0.0, 0.0, False, ramp, r0, c, w, a, best)
            _shifts(v, b0, r0, c, sm, sc, best)


@jit()
def _move_span(
    pieces: FloatArray, q0: int, q1: int, floor_m: int, has_floor: bool, off_a: int,
    off_b: int, has_off: bool,
) -> tuple[int, int]:  # fmt: skip
    """Smallest and largest move of the decisions rows_values folds."""
    lo, hi = 1 << 62, -(1 << 62)
    for q in range(q0, q1):
        lo, hi = min(lo, int(pieces[q, 0])), max(hi, int(pieces[q, 1]))
    if has_floor:
        lo, hi = min(lo, floor_m), max(hi, floor_m)
    if has_off:
        lo, hi = min(lo, off_a), max(hi, off_b)
    return lo, hi


@jit()
def _same(x: FloatArray, y: FloatArray, i0: int, i1: int) -> bool:
    """x[i0 : i1 + 1] == y[i0 : i1 + 1] elementwise (inf equals inf); a loop that stops at
    the first difference (numba compiles it; a generator in all() it would not inline)."""
    for i in range(i0, i1 + 1):  # noqa: SIM110
        if x[i] != y[i]:
            return False
    return True


def scratch_size(widest: int) -> int:
    """Length of the scratch rows_values needs when no window of its moves (a piece or the
    engine-off window) is wider than `widest` moves: two halves (_piece_fold's g and h),
    each a chunk plus the window."""
    return 2 * (CHUNK + widest)
