"""The compiled stage of the backward pass equals its numpy statement bit for bit.

The reference is the numpy code hev_em.dp.stage_values replaced: every piece a
doubling window minimum of V + B*j, the rounded-down floor move, the engine-off window,
np.minimum over them; random value rows with +inf runs, random convex pieces. The code
checked is the one the pass runs: hev_em.dp.stage_values.rows_values on the moves as
hev_em.dp.backward.flat_moves lays them out, with the pass's scratch; and the whole pass
(hev_em.dp.pass_kernel) stage by stage, on node ranges stated here.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import pytest
from dp.compiled_stage import compiled_rows
from topologies.cases import car_model, paper_model

from hev_em.cycles import load_cycle
from hev_em.dp import build_stages
from hev_em.dp.backward import NARROW, Moves, Piece, Setup, setup, solve_backward
from hev_em.dp.engine_dp import EngineLayout, solve_backward_engine
from hev_em.dp.grid import Grid, make_grid
from hev_em.model.demand import demand_series
from hev_em.model.engine_state import StartRules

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
    """Several rows at once, each row alone (the plain pass), and rows that share a stretch
    of V_{k+1} with a reference row (the engine pass: equal chunks are copied)."""
    rng = np.random.default_rng(seed)
    pad, n_nodes = 80, int(rng.integers(1, 1200))
    rows = rng.uniform(0.0, 50.0, (3, n_nodes + 2 * pad))
    rows[rng.random(rows.shape) < 0.1] = math.inf
    rows[:, :pad] = rows[:, pad + n_nodes :] = math.inf
    ramp = np.arange(rows.shape[1], dtype=np.float64)
    mv = _moves(rng)
    if not (mv.pieces or mv.floor_move or mv.off_window):
        mv = Moves((), None, (0, 0))
    lo = int(rng.integers(0, n_nodes))
    hi = int(rng.integers(lo, n_nodes))
    shared = int(rng.integers(0, rows.shape[1] + 1))
    rows[2, :shared] = rows[0, :shared]
    got = compiled_rows(rows, 0, 3, pad, lo, hi, mv, ramp)
    with_ref = compiled_rows(rows, 0, 3, pad, lo, hi, mv, ramp, ref=0)
    for s in range(rows.shape[0]):
        want = stage_values_ref(rows[s], pad, lo, hi, mv, ramp)
        assert np.array_equal(got[s], want)
        assert np.array_equal(with_ref[s], want)
        assert np.array_equal(compiled_rows(rows, s, s + 1, pad, lo, hi, mv, ramp)[0], want)


def _engine_stage_ref(vpad: F, pad: int, lo: int, hi: int, mv: Moves, ramp: F, k: int,
                      lay: EngineLayout, start_g: float, forced: bool) -> F:  # fmt: skip
    """One stage over (engine state, node) in numpy (docs/engine_starts.md (E7)-(E9))."""
    on_mv, off_mv = Moves(mv.pieces, mv.floor_move, None), Moves((), None, mv.off_window)
    n = hi - lo + 1
    inf = np.full(n, math.inf)
    on = [stage_values_ref(vpad[s], pad, lo, hi, on_mv, ramp) if on_mv.m_range else inf
          for s in range(lay.c_on)]  # fmt: skip
    off = [stage_values_ref(vpad[lay.c_on + s], pad, lo, hi, off_mv, ramp) if off_mv.m_range
           else inf for s in range(lay.c_off)]  # fmt: skip
    out = np.empty((lay.n_states, n))
    for c in range(1, lay.c_on + 1):
        stay = on[min(c + 1, lay.c_on) - 1]
        out[c - 1] = np.minimum(stay, off[0]) if lay.may_stop(k, c) else stay
    for c in range(1, lay.c_off + 1):
        stay = off[min(c + 1, lay.c_off) - 1]
        start = forced or lay.may_start(k, c)
        out[lay.c_on + c - 1] = np.minimum(stay, on[0] + start_g) if start else stay
    return out


def node_range(su: Setup, grid: Grid, k: int, b_lo: int, b_hi: int) -> tuple[int, int]:
    """Nodes of step k both reachable from SOE0 and able to reach [b_lo, b_hi] of step k+1,
    inside the SOE window."""
    r = su.moves[k].m_range
    assert r is not None
    lo = max(su.reach[k][0], b_lo - r[1])
    hi = min(su.reach[k][1], b_hi - r[0], grid.n_valid(k) - 1)
    assert lo <= hi, k
    return lo, hi


@pytest.mark.parametrize("starts", [False, True])
def test_compiled_pass_equals_the_numpy_stages(starts: bool) -> None:
    """The whole backward pass in one compiled call (hev_em.dp.pass_kernel) stores, stage by
    stage, the rows the numpy statement gives (float32 relative to each stage's minimum)."""
    model = car_model("p_hev") if starts else paper_model("p_hev")
    demand = demand_series(model.vehicle, load_cycle("nedc"))
    stages = build_stages(model, demand)[:300]
    bat = model.battery
    e0 = model.vehicle.battery.soe0 * bat.e_cap_j
    grid = make_grid(stages, bat.e_min_j, bat.e_max_j, e0, e0, 2e-4 * bat.e_cap_j)
    i0 = round(grid.position(0, e0))
    rules = StartRules.of(model.vehicle.engine)
    if starts:
        bw = solve_backward_engine(stages, grid, i0, rules, True, np.float32)
        rows, lay = np.asarray(bw.rows), bw.layout
    else:
        pb = solve_backward(stages, grid, i0, True, np.float32)
        rows, lay = pb.rows[:, None, :], None
    su = setup(stages, grid, i0)
    m, pad = grid.n_nodes, su.pad
    ramp = np.arange(m + 2 * pad, dtype=np.float64)
    n_s = rows.shape[1]
    vpad = np.full((n_s, m + 2 * pad), math.inf)
    b_lo, b_hi = grid.i_ref, su.top - 1
    vpad[:, pad + b_lo : pad + b_hi + 1] = 0.0
    lo_all, hi_all = su.ranges(grid, b_lo, b_hi)
    for k in range(len(stages) - 1, -1, -1):
        lo, hi = node_range(su, grid, k, b_lo, b_hi)
        assert (lo_all[k], hi_all[k]) == (lo, hi), k
        mv = su.moves[k]
        if lay is None:
            vk = stage_values_ref(vpad[0], pad, lo, hi, mv, ramp)[None, :]
        else:
            start_g, forced = rules.start_fuel_g, stages[k].forced
            vk = _engine_stage_ref(vpad, pad, lo, hi, mv, ramp, k, lay, start_g, forced)
        vpad[:] = math.inf
        vpad[:, pad + lo : pad + hi + 1] = vk
        want = np.full((n_s, m), math.inf, dtype=np.float32)
        vmin = float(np.min(vk))
        want[:, lo : hi + 1] = vk - vmin if math.isfinite(vmin) else vk
        assert np.array_equal(rows[k], want), k
        b_lo, b_hi = lo, hi
