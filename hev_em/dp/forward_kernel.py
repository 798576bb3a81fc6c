"""The forward pass's per-step arithmetic in compiled calls (numba, cache=True).

hev_em.dp.forward states the step: the landing nodes a..b of a P_s interval, the P_s landing
on each, the stage fuel there (the exact PWL interpolation), the value of each decision and
the best of them by the tie rule. Over a few to a few hundred nodes numpy's per-call cost
(arange, minimum, maximum, astype, interp, argmin, flatnonzero) was most of the step; here
each is one loop doing the same IEEE operations in the same order (no fastmath, so no fused
multiply-add), so every P_s, fuel, value and choice is the same bits as the numpy code.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from hev_em.model.compiled import jit
from hev_em.model.interp import interp_segment

FloatArray = npt.NDArray[np.float64]


#: numpy's formula between two breakpoints (hev_em.model.interp), compiled.
_segment = jit()(interp_segment)


@jit()
def floor_snapped(x: float, tol: float) -> int:
    """hev_em.dp.grid.floor_snapped: floor of x, or of the nearest integer within tol."""
    r = np.round(x)  # half to even as Python's round (at a half |x - r| = 0.5 >= tol anyway)
    if abs(x - r) < tol:
        x = r
    return int(math.floor(x))


@jit()
def landings(
    grid: tuple[float, float, int, int, float, float],
    e_s_j: float,
    dt_s: float,
    lo: float,
    hi: float,
    snap_tol: float,
) -> tuple[int, int, FloatArray]:
    """Nodes a..b of the next boundary reachable with P_s in [lo, hi] and the P_s landing on
    each, (E(j) - E_s) / dt clipped to [lo, hi]; a > b (and no P_s) when none is.

    grid = (e_ref, dE, n_lo, n_nodes, e_max, offset of that boundary): position, n_valid and
    energy_j as hev_em.dp.grid.Grid computes them, operation for operation."""
    e_ref_j, de_j, n_lo, n_nodes, e_max_j, offset = grid
    top = float(n_lo + n_nodes - 1) + offset
    n_valid = n_nodes if top <= (e_max_j - e_ref_j) / de_j + snap_tol else n_nodes - 1
    pos_lo = (e_s_j + lo * dt_s - e_ref_j) / de_j - float(n_lo) - offset
    pos_hi = (e_s_j + hi * dt_s - e_ref_j) / de_j - float(n_lo) - offset
    a = max(0, floor_snapped(pos_lo, snap_tol))
    b = min(n_valid - 1, floor_snapped(pos_hi, snap_tol))
    p = np.empty(max(0, b - a + 1))
    for i in range(p.size):
        e = e_ref_j + (float(n_lo + a + i) + offset) * de_j
        x = (e - e_s_j) / dt_s
        # np.maximum(x, lo) then np.minimum(x, hi) as numpy gives them on equal operands
        # (the second, so -0.0 stays -0.0); x is finite here
        x = x if x > lo else lo
        p[i] = x if x < hi else hi
    return a, b, p


@jit()
def interp_one(x: float, xp: FloatArray, fp: FloatArray) -> float:
    """np.interp(x, xp, fp) for one x: numpy's formula and its special cases."""
    n = xp.size
    if n == 1 or x < xp[0]:
        return fp[0]
    if x > xp[n - 1]:
        return fp[n - 1]
    j = np.searchsorted(xp, x, side="right") - 1  # xp[j] <= x < xp[j + 1]
    if j == n - 1:
        return fp[n - 1]
    if xp[j] == x:
        return fp[j]
    return _segment(x, xp[j], xp[j + 1], fp[j], fp[j + 1])


@jit()
def interp(x: FloatArray, xp: FloatArray, fp: FloatArray) -> FloatArray:
    """np.interp(x, xp, fp) elementwise (interp_one)."""
    out = np.empty(x.size)
    for i in range(x.size):
        out[i] = interp_one(x[i], xp, fp)
    return out


@jit()
def best_index(val: FloatArray, p: FloatArray, tie_rel: float) -> int:
    """The choice within one branch: argmin of val (the first NaN if any, as np.argmin),
    then among the values within tie_rel * max(1, |min|) of it the smallest |P_s| (the
    first such). -1 when the minimum is not finite."""
    i = 0
    vmin = val[0]
    for j in range(val.size):
        v = val[j]
        if math.isnan(v):
            return -1
        if v < vmin:
            vmin, i = v, j
    if not math.isfinite(vmin):
        return -1
    cut = vmin + tie_rel * max(1.0, abs(vmin))
    first, best_abs, seen = i, 0.0, False  # val[i] <= cut: the loop meets at least i
    for j in range(val.size):
        if val[j] <= cut and (not seen or abs(p[j]) < best_abs):
            first, best_abs, seen = j, abs(p[j]), True
    return first


@jit()
def branch_best(
    p: FloatArray,
    xp: FloatArray,
    fp: FloatArray,
    dt_s: float,
    start_g: float,
    row: npt.NDArray[np.floating],
    a: int,
    base_g: float,
    tie_rel: float,
) -> tuple[int, float]:
    """One branch of a forward step: the value of landing j = a + i with P_s = p[i], stage
    fuel np.interp(p, xp, fp) * dt (plus start_g when it is not nan: a start's fuel, added
    as the engine-state step adds it; none when xp is empty: the engine off) plus
    float64(row[j]) + base, and its best_index (i, value); (-1, nan) when none is finite."""
    val = np.empty(p.size)
    for i in range(p.size):
        v_next = np.float64(row[a + i]) + base_g
        if xp.size:
            fuel = interp_one(p[i], xp, fp) * dt_s
            if not math.isnan(start_g):
                fuel = fuel + start_g
            val[i] = fuel + v_next
        else:
            val[i] = v_next
    i = best_index(val, p, tie_rel)
    return (i, val[i]) if i >= 0 else (-1, math.nan)
