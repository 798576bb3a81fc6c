"""The compiled stage of the backward pass equals its numpy statement bit for bit.

The reference is the numpy code hev_em.dp.stage_values replaced: every piece a
doubling window minimum of V + B*j, the rounded-down floor move, the engine-off window,
np.minimum over them; random value rows with +inf runs, random convex pieces.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import pytest

from hev_em.dp.backward import NARROW, Moves, Piece, _stage_values

F = npt.NDArray[np.float64]


def window_min_ref(x: F, w: int) -> F:
    n = x.size - w + 1
    y, span = x, 1
    while 2 * span <= w:
        y = np.minimum(y[:-span], y[span:])
        span *= 2
    return y[:n] if span == w else np.minimum(y[:n], y[w - span : w - span + n])


def stage_values_ref(vpad: F, pad: int, lo: int, hi: int, mv: Moves, ramp: F) -> F:
    n, base = hi - lo + 1, pad + lo
    best = np.full(n, math.inf)
    for pc in mv.pieces:
        w = pc.m_b - pc.m_a + 1
        if w <= NARROW:
            for m in range(pc.m_a, pc.m_b + 1):
                best = np.minimum(best, vpad[base + m : base + m + n] + (pc.a_g + pc.b_g * m))
            continue
        x = vpad[base + pc.m_a : base + pc.m_b + n]
        offset = pc.a_g + pc.b_g * pc.m_a
        if pc.b_g != 0.0:
            slope = pc.b_g * ramp[: x.size]
            part = window_min_ref(x + slope, w) - slope[:n]
        else:
            part = window_min_ref(x, w)
        best = np.minimum(best, part + offset)
    if mv.floor_move is not None:
        m, cost = mv.floor_move
        best = np.minimum(best, vpad[base + m : base + m + n] + cost)
    if mv.off_window is not None:
        a, b = mv.off_window
        best = np.minimum(best, window_min_ref(vpad[base + a : base + b + n], b - a + 1))
    return best


def _moves(rng: np.random.Generator) -> Moves:
    """Convex pieces over consecutive moves (some narrow), maybe a floor move and a window."""
    cuts = np.sort(rng.choice(np.arange(-60, 61), int(rng.integers(2, 12)), replace=False))
    slopes = np.sort(rng.uniform(-0.02, 0.05, cuts.size - 1))
    slopes[rng.random(slopes.size) < 0.2] = 0.0
    pieces, a_g = [], float(rng.uniform(0.0, 2.0))
    for i in range(cuts.size - 1):
        m_a, m_b = int(cuts[i]) + (1 if i else 0), int(cuts[i + 1])
        pieces.append(Piece(m_a, m_b, a_g, float(slopes[i])))
    floor = (int(cuts[0]) - 1, float(rng.uniform(0, 3))) if rng.random() < 0.5 else None
    off = None
    if rng.random() < 0.7:
        a = int(rng.integers(-70, 0))
        off = (a, a + int(rng.integers(0, 40)))
    if rng.random() < 0.15:
        pieces = []
    return Moves(tuple(pieces), floor, off)


@pytest.mark.parametrize("seed", range(30))
def test_stage_values_equal_the_numpy_statement(seed: int) -> None:
    rng = np.random.default_rng(seed)
    pad, n_nodes = 80, int(rng.integers(1, 400))
    rows = rng.uniform(0.0, 50.0, (3, n_nodes + 2 * pad))
    rows[rng.random(rows.shape) < 0.1] = math.inf
    rows[:, :pad] = rows[:, pad + n_nodes :] = math.inf
    ramp = np.arange(rows.shape[1], dtype=np.float64)
    mv = _moves(rng)
    if not (mv.pieces or mv.floor_move or mv.off_window):
        mv = Moves((), None, (0, 0))
    lo = int(rng.integers(0, n_nodes))
    hi = int(rng.integers(lo, n_nodes))
    got = _stage_values(rows, pad, lo, hi, mv, ramp)
    for s in range(rows.shape[0]):
        want = stage_values_ref(rows[s], pad, lo, hi, mv, ramp)
        assert np.array_equal(got[s], want)
        assert np.array_equal(_stage_values(rows[s].copy(), pad, lo, hi, mv, ramp), want)
