"""The S/P-HEV polylines of one tick, compiled: engine speeds, points, phi, the best point.

power_split_envelope's module doc states the method; this module is its arithmetic
in numba (hev_em.model.compiled.jit), one call per tick instead of a few hundred numpy calls. It
does the same IEEE operations in the same order as numpy does them (np.interp's
formula for the full-load torque, engine_map's bilinear map, np.minimum /
np.maximum / np.clip on ties), so the points are those of the numpy version bit
for bit; test/model/test_power_split_polylines.py holds it to that.

MG and battery constants come as tuples: mg = (P_em min, P_em max, eta_mm, eta_gm)
of (7)-(8), bat = (eta_minus, eta_plus) of (24).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from hev_em.model.compiled import jit
from hev_em.model.rising_hull import _rising_hull

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
MgConsts = tuple[float, float, float, float]


@jit()
def _lesser(a: float, b: float) -> float:
    """np.minimum of two finite floats (b on ties, as numpy)."""
    return a if a < b else b


@jit()
def _greater(a: float, b: float) -> float:
    """np.maximum of two finite floats (b on ties, as numpy)."""
    return a if a > b else b


@jit()
def _clip(x: float, lo: float, hi: float) -> float:
    """np.clip of a float, lo <= hi (x itself on ties, as numpy)."""
    if x < lo:
        return lo
    if x > hi:
        return hi
    return x


@jit()
def _right(grid: FloatArray, x: float) -> int:
    """np.searchsorted(grid, x, side='right'): how many entries are <= x."""
    lo, hi = 0, grid.size
    while lo < hi:
        mid = (lo + hi) // 2
        if grid[mid] <= x:
            lo = mid + 1
        else:
            hi = mid
    return lo


@jit()
def interp(x: float, xp: FloatArray, fp: FloatArray) -> float:
    """np.interp at one x, its formula: held beyond the ends, exact at nodes."""
    n = xp.size
    if x < xp[0]:
        return fp[0]
    if x > xp[n - 1]:
        return fp[n - 1]
    j = _right(xp, x) - 1
    if j >= n - 1 or xp[j] == x:
        return fp[j]
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
    return slope * (x - xp[j]) + fp[j]


@jit()
def bracket(grid: FloatArray, x: float) -> tuple[int, float]:
    """engine_map._bracket at one x: cell index and local coordinate (clamped)."""
    xc = _clip(x, grid[0], grid[grid.size - 1])
    i = min(max(_right(grid, xc) - 1, 0), grid.size - 2)
    return i, (xc - grid[i]) / (grid[i + 1] - grid[i])


@jit()
def fuel_at(table: FloatArray, i: int, u: float, torque: FloatArray, tau: float) -> float:
    """EngineMap.fuel_rate_gps at one torque, the speed cell (i, u) given."""
    j, v = bracket(torque, tau)
    low = table[i, j] * (1.0 - v) + table[i, j + 1] * v
    high = table[i + 1, j] * (1.0 - v) + table[i + 1, j + 1] * v
    return low * (1.0 - u) + high * u


@jit()
def zero_torque_point(
    speed: FloatArray, torque: FloatArray, table: FloatArray, lo: float, hi: float
) -> tuple[float, float]:
    """(omega, fuel) of the least fuel at zero torque over lo, hi and the map's speed nodes
    between them (f(0, omega) is linear between nodes); the first of equals."""
    best_w, best_f = lo, np.inf
    for k in range(speed.size + 2):
        if k == 0:
            w = lo
        elif k <= speed.size:
            w = speed[k - 1]
            if not lo < w < hi:
                continue
        else:
            w = hi
        i, u = bracket(speed, w)
        f = fuel_at(table, i, u, torque, 0.0)
        if f < best_f:
            best_w, best_f = w, f
    return best_w, best_f


@jit()
def tick_rows(grid: FloatArray, lo: float, hi: float, mech: float) -> FloatArray:
    """Sorted distinct speeds: lo, hi, mech if strictly inside, the grid strictly inside."""
    out = np.empty(grid.size + 3)
    out[0] = lo
    n = 1
    put_mech = lo < mech < hi
    for g in grid:
        if not lo < g < hi:
            continue
        if put_mech and mech <= g:
            if mech > out[n - 1]:
                out[n] = mech
                n += 1
            put_mech = False
        if g > out[n - 1]:
            out[n] = g
            n += 1
    if put_mech and mech > out[n - 1]:
        out[n] = mech
        n += 1
    if hi > out[n - 1]:
        out[n] = hi
        n += 1
    return out[:n].copy()


@jit()
def _elec(p: float, mg: MgConsts) -> float:
    """Inverse of (7) (power_split_envelope._elec)."""
    return _lesser(p / mg[2], mg[3] * p)


@jit()
def _p_b(
    k1: float, k2: float, t: float, p_split: float, p_l: float, mg1: MgConsts, mg2: MgConsts
) -> float:
    """(29) along a row: P_b at torque t."""
    return _elec(k1 * t, mg1) + _elec(k2 * t - p_split, mg2) - p_l


@jit()
def _sort_row(a: FloatArray) -> None:
    """Insertion sort in place: the rows come nearly sorted."""
    for k in range(1, a.size):
        v = a[k]
        m = k - 1
        while m >= 0 and a[m] > v:
            a[m + 1] = a[m]
            m -= 1
        a[m + 1] = v


@jit()
def polylines(
    rows: FloatArray,
    omega_r: float,
    p_split: float,
    p_l: float,
    p_b_lo: float,
    p_b_hi: float,
    z: float,
    mg1: MgConsts,
    mg2: MgConsts,
    bat: tuple[float, float],
    speed: FloatArray,
    torque: FloatArray,
    table: FloatArray,
    torque_max: FloatArray,
    tol_w: float,
) -> tuple[FloatArray, FloatArray, FloatArray, BoolArray]:
    """(tau, P_s, fuel, ok) per engine speed: SplitEnvelopes.polylines' arithmetic."""
    nt = torque.size
    n0 = nt + 5
    width = 4 * n0 - 3
    n = rows.size
    tau = np.empty((n, width))
    p_s = np.empty((n, width))
    fuel = np.empty((n, width))
    ok = np.empty((n, width), dtype=np.bool_)
    base = np.empty(n0)
    pb0 = np.empty(n0)
    k2 = z * omega_r / (z + 1.0)
    for r in range(n):
        w = rows[r]
        k1 = ((z + 1.0) * w - z * omega_r) / (z + 1.0)
        t_max = interp(w, speed, torque_max)
        if k1 != 0.0:
            a, b = mg1[0] / k1, mg1[1] / k1
        else:
            a, b = -np.inf, np.inf
        t_lo = _greater(_greater(0.0, _lesser(a, b)), (mg2[0] + p_split) / k2)
        t_hi = _lesser(_lesser(t_max, _greater(a, b)), (mg2[1] + p_split) / k2)
        row_ok = t_lo <= t_hi
        if not row_ok:
            t_hi = t_lo
        base[:nt] = torque
        base[nt], base[nt + 1], base[nt + 2] = 0.0, t_max, p_split / k2
        base[nt + 3], base[nt + 4] = t_lo, t_hi
        for q in range(n0):
            base[q] = _clip(base[q], t_lo, t_hi)
        _sort_row(base)
        for q in range(n0):
            pb0[q] = _p_b(k1, k2, base[q], p_split, p_l, mg1, mg2)
        row = tau[r]
        c = 0
        for q in range(n0 - 1):  # each segment: its start, then where P_b crosses a level
            t0, t1, b0, b1 = base[q], base[q + 1], pb0[q], pb0[q + 1]
            row[c] = t0
            c += 1
            for level in (p_b_lo, 0.0, p_b_hi):
                s = (level - b0) / (b1 - b0) if (b0 - level) * (b1 - level) < 0.0 else 0.0
                row[c] = t0 + s * (t1 - t0)
                c += 1
        row[c] = base[n0 - 1]
        _sort_row(row)
        i, u = bracket(speed, w)
        for q in range(width):
            t = row[q]
            if q > 0 and t == row[q - 1]:  # most crossings are the segment's start again
                fuel[r, q], p_s[r, q], ok[r, q] = fuel[r, q - 1], p_s[r, q - 1], ok[r, q - 1]
                continue
            pb = _p_b(k1, k2, t, p_split, p_l, mg1, mg2)
            fuel[r, q] = fuel_at(table, i, u, torque, t)
            p_s[r, q] = _lesser(pb / bat[0], bat[1] * pb)
            ok[r, q] = row_ok and pb >= p_b_lo - tol_w and pb <= p_b_hi + tol_w
    return tau, p_s, fuel, ok


@jit()
def hull_of(
    p_s: FloatArray,
    fuel: FloatArray,
    ok: BoolArray,
    extra_p: float,
    extra_f: float,
    has_extra: bool,
    merge_w: float,
) -> tuple[FloatArray, FloatArray]:
    """convex.rising_lower_hull of the ok points (row-major) and an optional extra point;
    empty arrays if there is no point."""
    x = np.empty(ok.size + 1)
    y = np.empty(ok.size + 1)
    c = 0
    for r in range(ok.shape[0]):
        for q in range(ok.shape[1]):
            if not ok[r, q]:
                continue
            # A repeated point changes no hull: keep one of each run along the row.
            same = q > 0 and ok[r, q - 1] and p_s[r, q] == p_s[r, q - 1]
            if same and fuel[r, q] == fuel[r, q - 1]:
                continue
            x[c], y[c] = p_s[r, q], fuel[r, q]
            c += 1
    if has_extra:
        x[c], y[c] = extra_p, extra_f
        c += 1
    if c == 0:
        return x[:0], y[:0]
    return _rising_hull(x[:c], y[:c], merge_w)


@jit()
def best_point(
    tau: FloatArray, p_s: FloatArray, fuel: FloatArray, ok: BoolArray, p: float, tol_w: float
) -> tuple[int, float, float]:
    """SplitEnvelope.point off the idle band: (row, tau, fuel) of the least-fuel polyline
    point at P_s = p (first of equals, row-major), row -1 if no segment holds p."""
    best_f = np.inf
    best_r = -1
    best_t = 0.0
    up, down = p + tol_w, p - tol_w
    for r in range(ok.shape[0]):
        for q in range(ok.shape[1] - 1):
            if not (ok[r, q] and ok[r, q + 1]):
                continue
            p0, p1 = p_s[r, q], p_s[r, q + 1]
            if not (_lesser(p0, p1) <= up and _greater(p0, p1) >= down):
                continue
            f0, f1 = fuel[r, q], fuel[r, q + 1]
            dp = p1 - p0
            flat = abs(dp) <= tol_w  # the flat share: the lesser end
            s = (1.0 if f1 < f0 else 0.0) if flat else _clip((p - p0) / dp, 0.0, 1.0)
            f = f0 + s * (f1 - f0)
            if f < best_f or best_r < 0:
                t0, t1 = tau[r, q], tau[r, q + 1]
                best_f, best_r, best_t = f, r, t0 + s * (t1 - t0)
    return best_r, best_t, best_f
