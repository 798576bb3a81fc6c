"""phi's hull for the S/P-HEV, compiled: the rising part of a lower convex hull.

phi of (66) is the nondecreasing part of the lower convex hull of a tick's engine
points over P_s (power_split_envelope), a few thousand points per tick. This is
convex.py's monotone chain (the same chord test, the same IEEE arithmetic) in numba
(hev_em.model.compiled.jit), after two exact reductions: points left of the least-fuel point and
points clearly above a cheap upper bound of the hull are dropped before sorting
(_near_hull; docs/topologies.md, "Speed", argues why that leaves the hull as it was),
then the Pareto front, then the chain. test/model/test_power_split_polylines.py holds it
to the plain sort and convex.lower_hull bit for bit. Kept apart from convex.py so that
the drive trains that do not need it do not load the compiler.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from hev_em.model.compiled import jit

FloatArray = npt.NDArray[np.float64]
IndexArray = npt.NDArray[np.intp]

#: Points higher than this above a known upper bound of the hull (relative to the
#: largest |y|, at least 1 in y's unit) cannot be on it and are dropped before sorting.
NEAR_HULL_REL = 1e-7

#: Buckets in x of the upper bound (their least-y points span it).
N_BUCKETS = 64


@jit()
def _chain(x: FloatArray, y: FloatArray, merge: bool, merge_w: float) -> IndexArray:
    """Monotone chain over points sorted by x: indices of the lower hull."""
    hull = np.empty(x.size, dtype=np.intp)
    m = 0
    for k in range(x.size):
        if merge and m > 0 and x[k] - x[hull[m - 1]] <= merge_w:
            continue
        while m >= 2:
            i, j = hull[m - 2], hull[m - 1]
            # Drop j if it lies on or above the chord i -> k.
            if (y[j] - y[i]) * (x[k] - x[i]) >= (y[k] - y[i]) * (x[j] - x[i]):
                m -= 1
            else:
                break
        hull[m] = k
        m += 1
    return hull[:m].copy()


@jit()
def _near_hull(x: FloatArray, y: FloatArray) -> IndexArray:
    """Indices of the points that may lie on the rising lower hull (a superset).

    The least-y point A (the rightmost of equals) starts that hull; points left of it
    are beaten by A. The polyline through any points, sorted by x, lies on or above
    the hull of all, so the hull of A, each bucket's least-y point and the rightmost
    point bounds it from above; points more than a rounding margin above it go.
    """
    n = x.size
    ia, ib = 0, 0
    for k in range(n):
        if y[k] < y[ia] or (y[k] == y[ia] and x[k] > x[ia]):
            ia = k
        if x[k] > x[ib] or (x[k] == x[ib] and y[k] < y[ib]):
            ib = k
    x0 = x[ia]
    if not x[ib] > x0:
        return np.array([ia], dtype=np.intp)
    best = np.full(N_BUCKETS, -1, dtype=np.intp)
    scale = N_BUCKETS / (x[ib] - x0)
    for k in range(n):
        if x[k] > x0:
            b = min(int((x[k] - x0) * scale), N_BUCKETS - 1)
            if best[b] < 0 or y[k] < y[best[b]]:
                best[b] = k
    sx = np.empty(N_BUCKETS + 2)
    sy = np.empty(N_BUCKETS + 2)
    sx[0], sy[0] = x0, y[ia]
    m = 1
    for b in range(N_BUCKETS + 1):
        k = ib if b == N_BUCKETS else best[b]
        if k < 0:
            continue
        if x[k] > sx[m - 1]:
            sx[m], sy[m] = x[k], y[k]
            m += 1
        elif y[k] < sy[m - 1]:
            sy[m - 1] = y[k]
    hi = _chain(sx[:m], sy[:m], False, 0.0)
    hx, hy = sx[hi], sy[hi]
    tol = NEAR_HULL_REL * max(1.0, np.max(np.abs(y)))
    # The bound is nondecreasing (it starts at the least y): over a bucket it is at most
    # its value one bucket further right, which keeps rounding of the bucket on the safe side.
    cap = np.empty(N_BUCKETS)
    for b in range(N_BUCKETS):
        cap[b] = _polyline_at(hx, hy, min(x0 + (b + 2) / scale, hx[hx.size - 1])) + tol
    keep = np.empty(n, dtype=np.intp)
    keep[0] = ia
    c = 1
    for k in range(n):
        if not x[k] > x0 or y[k] > cap[min(int((x[k] - x0) * scale), N_BUCKETS - 1)]:
            continue
        if y[k] <= _polyline_at(hx, hy, x[k]) + tol:
            keep[c] = k
            c += 1
    return keep[:c].copy()


@jit()
def _polyline_at(hx: FloatArray, hy: FloatArray, x: float) -> float:
    """The polyline through (hx, hy), hx increasing, at x within its span."""
    if hx.size == 1:
        return hy[0]
    s = min(max(int(np.searchsorted(hx, x)), 1), hx.size - 1)
    return hy[s - 1] + (hy[s] - hy[s - 1]) * ((x - hx[s - 1]) / (hx[s] - hx[s - 1]))


@jit()
def _rising_hull(x: FloatArray, y: FloatArray, merge_w: float) -> tuple[FloatArray, FloatArray]:
    """rising_lower_hull's work: the Pareto front of the near points, then the chain."""
    near = _near_hull(x, y)
    px, py = x[near], y[near]
    by_y = np.argsort(py, kind="mergesort")
    order = by_y[np.argsort(-px[by_y], kind="mergesort")]  # x descending, y ascending
    front = np.empty(order.size, dtype=np.intp)
    c = 0
    best = 0.0
    for r in range(order.size):
        k = order[r]
        if r == 0 or py[k] < best:
            front[c] = k
            c += 1
        best = py[k] if r == 0 else min(best, py[k])
    front = front[:c][::-1]
    fx, fy = px[front], py[front]
    idx = _chain(fx, fy, True, merge_w)
    return fx[idx], fy[idx]


def rising_lower_hull(
    x: FloatArray, y: FloatArray, merge_w: float
) -> tuple[FloatArray, FloatArray]:
    """Lower convex hull of points right of their least-y point: convex, nondecreasing.

    Only points no other point beats in both x (more) and y (less) can lie on that
    part of the hull, so that Pareto front is taken first, then the hull; points
    clearly above the hull are dropped before either (_near_hull).
    """
    xs = np.ascontiguousarray(x, dtype=np.float64)
    ys = np.ascontiguousarray(y, dtype=np.float64)
    if xs.size == 0 or xs.shape != ys.shape:
        raise ValueError("rising_lower_hull needs one or more points, x and y of one shape")
    return _rising_hull(xs, ys, float(merge_w))
