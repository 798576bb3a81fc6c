"""The backward pass over a run of stages in one compiled call (numba, cache=True).

hev_em.dp.backward (one engine state) and hev_em.dp.engine_dp (engine states with their
timers) state the recursion; this is its loop: for k = k1 - 1 down to k0, V_k on the
stage's node range lo_k..hi_k from V_{k+1} in vpad (hev_em.dp.stage_values.rows_values),
then vpad holds V_k and row k - row0 of `rows` what is stored of it (float64 as is, or
float32 relative to the stage minimum, which goes to base[k]). Each stage does the same
IEEE operations in the same order as the per-stage code it replaces, so V, the stored
rows and the bases are the same bits; what goes is the interpreter between stages and
the per-stage allocation.

The stages' moves come flattened (Moves.packed of each stage): pieces[p_start[k] :
p_start[k + 1]] are stage k's pieces, floor_m/floor_c/has_floor its rounded-down lowest
move, off_a/off_b/has_off its engine-off window.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from hev_em.dp.stage_values import rows_values
from hev_em.model.compiled import jit

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


@jit()
def pass_bounds(
    reach_lo: IntArray,
    reach_hi: IntArray,
    r_lo: IntArray,
    r_hi: IntArray,
    n_valid: IntArray,
    b_lo: int,
    b_hi: int,
    lo_out: IntArray,
    hi_out: IntArray,
) -> int:
    """Node range of each stage k = N-1 .. 0: reachable from SOE0 (reach) and able to reach
    the next stage's range (moves r_lo..r_hi), below n_valid (Setup.ranges). Returns -1, or
    the first stage (counting down) with an empty range."""
    for k in range(reach_lo.size - 1, -1, -1):
        lo = max(reach_lo[k], b_lo - r_hi[k])
        hi = min(reach_hi[k], b_hi - r_lo[k], n_valid[k] - 1)
        if lo > hi:
            return k
        lo_out[k], hi_out[k] = lo, hi
        b_lo, b_hi = lo, hi
    return -1


@jit()
def _store(
    vk: FloatArray,
    n_rows: int,
    n: int,
    lo: int,
    pad: int,
    vpad: FloatArray,
    row: FloatArray,
    base: FloatArray,
    k: int,
    relative: bool,
) -> None:
    """vpad := V_k (inf outside lo..lo+n-1); row := V_k as stored (relative: less its
    minimum, which goes to base[k], when that is finite)."""
    m_nodes = row.shape[1]
    vmin = np.inf
    for s in range(n_rows):
        vs, ps, rs = vk[s], vpad[s], row[s]
        for i in range(lo):
            ps[pad + i] = np.inf
            rs[i] = np.inf
        for i in range(lo + n, m_nodes):
            ps[pad + i] = np.inf
            rs[i] = np.inf
        for r in range(n):
            x = vs[r]
            ps[pad + lo + r] = x
            vmin = x if x < vmin else vmin
    shift = relative and np.isfinite(vmin)
    if shift:
        base[k] = vmin
    for s in range(n_rows):
        vs, rs = vk[s], row[s]
        if shift:
            for r in range(n):
                rs[lo + r] = vs[r] - vmin
        else:
            for r in range(n):
                rs[lo + r] = vs[r]


@jit()
def plain_pass(
    vpad: FloatArray,
    pad: int,
    span: tuple,
    moves: tuple,
    ramp: FloatArray,
    narrow: int,
    store: tuple,
    scratch: FloatArray,
) -> None:
    """Stages k1-1 .. k0 of the DP with one engine state (vpad of shape (1, ...)): every
    decision of the stage on the one row (hev_em.dp.backward.solve_backward). span:
    (k0, k1, lo, hi), lo and hi each stage's node range; moves: FlatMoves.kernel_args;
    store: (rows, row0, base, relative)."""
    k0, k1, lo_arr, hi_arr = span
    pieces, p_start, floor_m, floor_c, has_floor, off_a, off_b, has_off = moves
    rows, row0, base, relative = store
    m_nodes = rows.shape[-1]
    vk = np.empty((1, m_nodes))
    for k in range(k1 - 1, k0 - 1, -1):
        lo, n = lo_arr[k], hi_arr[k] - lo_arr[k] + 1
        rows_values(
            vpad, 0, 1, pad, lo, n, pieces, p_start[k], p_start[k + 1], floor_m[k], floor_c[k],
            has_floor[k], off_a[k], off_b[k], has_off[k], ramp, narrow, vk, scratch,
        )  # fmt: skip
        _store(vk, 1, n, lo, pad, vpad, rows[k - row0 : k - row0 + 1], base, k, relative)


@jit()
def engine_pass(
    vpad: FloatArray,
    pad: int,
    span: tuple,
    moves: tuple,
    rules: tuple,
    ramp: FloatArray,
    narrow: int,
    store: tuple,
    scratch: FloatArray,
) -> None:
    """Stages k1-1 .. k0 over (engine state, node) of hev_em.dp.engine_dp: rows 0 .. c_on - 1
    are (on, c = 1 ..), the rest (off, c = 1 ..); the engine-on states take the stage's
    pieces and floor move, the engine-off states its window; may_stop[k, c - 1] /
    may_start[k, c - 1]: at stage k the state's c steps lasted their minimum; rules:
    (may_stop, may_start, start fuel); span, moves and store as plain_pass's."""
    k0, k1, lo_arr, hi_arr = span
    pieces, p_start, floor_m, floor_c, has_floor, off_a, off_b, has_off = moves
    may_stop, may_start, start_g = rules
    rows, row0, base, relative = store
    c_on, c_off = may_stop.shape[1], may_start.shape[1]
    n_s, m_nodes = c_on + c_off, rows.shape[-1]
    on_all = np.empty((c_on, m_nodes))
    off_all = np.empty((c_off, m_nodes))
    vk = np.empty((n_s, m_nodes))
    for k in range(k1 - 1, k0 - 1, -1):
        lo, n = lo_arr[k], hi_arr[k] - lo_arr[k] + 1
        q0, q1 = p_start[k], p_start[k + 1]
        if q1 > q0 or has_floor[k]:
            rows_values(
                vpad, 0, c_on, pad, lo, n, pieces, q0, q1, floor_m[k], floor_c[k],
                has_floor[k], 0, 0, False, ramp, narrow, on_all, scratch, c_on - 1,
            )  # fmt: skip
        else:
            on_all[:, :n] = np.inf
        if has_off[k]:
            rows_values(
                vpad, c_on, n_s, pad, lo, n, pieces, q0, q0, 0, 0.0, False, off_a[k], off_b[k],
                True, ramp, narrow, off_all, scratch, n_s - 1,
            )  # fmt: skip
        else:
            off_all[:, :n] = np.inf
        for c in range(1, c_on + 1):
            v, stop = on_all[min(c + 1, c_on) - 1], may_stop[k, c - 1]
            for r in range(n):
                x, y = v[r], off_all[0, r]
                vk[c - 1, r] = (x if x < y else y) if stop else x
        for c in range(1, c_off + 1):
            v, start = off_all[min(c + 1, c_off) - 1], may_start[k, c - 1]
            for r in range(n):
                x, y = v[r], on_all[0, r] + start_g
                vk[c_on + c - 1, r] = (x if x < y else y) if start else x
        _store(vk, n_s, n, lo, pad, vpad, rows[k - row0], base, k, relative)
