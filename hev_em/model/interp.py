"""numpy's linear interpolation formula between two breakpoints, stated once.

np.interp computes y = slope (x - x0) + f0 and, where that is NaN (an infinite slope or
value), falls back to the right end, then to f0 on a flat pair. The model's interpreted
interpolation over short lists (power_split.interp_list) and the DP's compiled one
(dp.forward_kernel.interp_one, which jit-compiles this function) both call it, so each gives
np.interp's float.
"""

from __future__ import annotations

import math


def interp_segment(x: float, x0: float, x1: float, f0: float, f1: float) -> float:
    """np.interp's value at x0 < x < x1 on the segment (x0, f0)-(x1, f1)."""
    slope = (f1 - f0) / (x1 - x0)
    y = slope * (x - x0) + f0
    if math.isnan(y):
        y = slope * (x - x1) + f1
        if math.isnan(y) and f0 == f1:
            y = f0
    return y
