"""One stage of the backward pass by the code the pass runs, for the tests of test/dp.

hev_em.dp.stage_values.rows_values on one stage's moves, packed by
hev_em.dp.backward.flat_moves and with the scratch hev_em.dp.backward.scratch gives, as
hev_em.dp.pass_kernel calls it.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from hev_em.dp.backward import NARROW, Moves, flat_moves, scratch
from hev_em.dp.stage_values import rows_values

F = npt.NDArray[np.float64]


def compiled_rows(vpad: F, s0: int, s1: int, pad: int, lo: int, hi: int, mv: Moves, ramp: F,
                  ref: int = -1) -> F:  # fmt: skip
    """V_k on nodes lo..hi for rows s0..s1-1 of vpad (V_{k+1}, padded by pad), one row each."""
    fm = flat_moves([mv])
    out = np.empty((s1 - s0, hi - lo + 1))
    rows_values(
        vpad, s0, s1, pad, lo, hi - lo + 1, fm.pieces, 0, int(fm.p_start[1]), int(fm.floor_m[0]),
        float(fm.floor_c[0]), bool(fm.has_floor[0]), int(fm.off_a[0]), int(fm.off_b[0]),
        bool(fm.has_off[0]), ramp, NARROW, out, scratch(fm), ref,
    )  # fmt: skip
    return out
