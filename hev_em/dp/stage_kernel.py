"""Stage's check of its engine-on breakpoints in one compiled call (numba, cache=True).

hev_em.dp.stages.Stage states the checks (strictly increasing P_s, finite, fuel
nondecreasing and convex in P_s within CONVEX_TOL); over a handful of breakpoints numpy's
per-call cost (diff, any, isfinite, abs, max) was a third of the S/P-HEV's stage build.
The loop makes the same comparisons on the same floats (slopes and their differences as
np.diff computes them), so it accepts and rejects exactly what the numpy code did.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from hev_em.model.compiled import jit

FloatArray = npt.NDArray[np.float64]

#: check_on_breakpoints' answers: which check failed first (OK: none).
OK, NOT_INCREASING, NOT_FINITE, DECREASING, NOT_CONVEX = 0, 1, 2, 3, 4
#: Stage's error message for each answer.
FAILURES = (
    "",
    "on_p_s_w must increase strictly",
    "engine-on breakpoints must be finite",
    "engine-on fuel must not decrease with P_s",
    "engine-on fuel must be convex in P_s",
)


@jit()
def check_on_breakpoints(p: FloatArray, f: FloatArray, convex_tol: float) -> int:
    """The first failed check of Stage's engine-on breakpoints (the codes above)."""
    n = p.size
    for i in range(n - 1):
        if p[i + 1] - p[i] <= 0.0:
            return NOT_INCREASING
    for i in range(n):
        if not (math.isfinite(p[i]) and math.isfinite(f[i])):
            return NOT_FINITE
    if n < 2:
        return OK
    slope = np.empty(n - 1)
    top = 0.0  # np.max(np.abs(slope)): NaN if any slope is
    for i in range(n - 1):
        slope[i] = (f[i + 1] - f[i]) / (p[i + 1] - p[i])
        s = abs(slope[i])
        if math.isnan(s) or math.isnan(top):
            top = math.nan
        elif s > top:
            top = s
    scale = convex_tol * (top if top > 1.0 else 1.0)  # max(1.0, top), NaN -> 1.0 as Python's
    for i in range(n - 1):
        if slope[i] < -scale:
            return DECREASING
    for i in range(n - 2):
        if slope[i + 1] - slope[i] < -scale:
            return NOT_CONVEX
    return OK
