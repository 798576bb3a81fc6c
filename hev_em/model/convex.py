"""Lower convex hulls of fuel points: what makes the engine-on fuel convex for the law.

The exact law (51)-(53) needs the engine-on fuel convex and piecewise linear in
one power. The S-HEV takes the lower hull of its e-line (4) over P_m
(engine_map.convex_fit), the S/P-HEV the nondecreasing part of the lower hull of
its engine points over P_s (phi of (66): rising_hull, which compiles this chain).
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
