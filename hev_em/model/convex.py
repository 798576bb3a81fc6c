"""Lower convex hulls of fuel points: what makes the engine-on fuel convex for the law.

The exact law (51)-(53) needs the engine-on fuel convex and piecewise linear in
one power. The S-HEV takes the lower hull of its e-line (4) over P_m
(engine_map.convex_fit), the S/P-HEV the nondecreasing part of the lower hull of
its engine points over P_s (power_split_envelope, phi of (66)).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def lower_hull(x: FloatArray, y: FloatArray, merge_w: float | None = None) -> npt.NDArray[np.intp]:
    """Indices of the lower convex hull of points sorted by x (monotone chain).

    With merge_w, a point at most merge_w to the right of the last one kept is dropped
    (it burns more for a rounding-error gain), so the breakpoints increase strictly.
    """
    hull: list[int] = []
    for k in range(x.size):
        if merge_w is not None and hull and x[k] - x[hull[-1]] <= merge_w:
            continue
        while len(hull) >= 2:
            i, j = hull[-2], hull[-1]
            # Drop j if it lies on or above the chord i -> k.
            if (y[j] - y[i]) * (x[k] - x[i]) >= (y[k] - y[i]) * (x[j] - x[i]):
                hull.pop()
            else:
                break
        hull.append(k)
    return np.asarray(hull, dtype=np.intp)


def rising_lower_hull(
    x: FloatArray, y: FloatArray, merge_w: float
) -> tuple[FloatArray, FloatArray]:
    """Lower convex hull of points right of their least-y point: convex, nondecreasing.

    Only points no other point beats in both x (more) and y (less) can lie on that
    part of the hull, so the Pareto front is taken first (numpy), then the hull.
    """
    order = np.lexsort((y, -x))  # x descending, y ascending
    p, f = x[order], y[order]
    best_right = np.minimum.accumulate(f)
    keep = np.empty(p.size, dtype=np.bool_)
    keep[0] = True
    keep[1:] = f[1:] < best_right[:-1]
    p, f = p[keep][::-1], f[keep][::-1]
    idx = lower_hull(p, f, merge_w)
    return p[idx].copy(), f[idx].copy()
