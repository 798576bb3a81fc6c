"""Backward pass of the DP: V_k(i) = min over decisions of stage fuel + V_{k+1}.

The discretised problem (what the DP and the exhaustive enumeration in the
tests both solve): from node i at boundary k, any P_s that the stage allows
lands at E + P_s*dt; the landing is rounded down to the node below (exact
when it is on a node) and costs the least fuel of all P_s that round to that
node. With the engine on the fuel is nondecreasing in P_s, so that is the fuel
at the lowest such P_s: node j gets c(max(j - i, t_lo)) with m = j - i in grid
steps and t_lo the lower bound in grid steps. With the engine off it costs 0.

Speed from structure (no control grid):

* S = 1: on each linear piece of c, c(m) = A + B*m, so the piece's share is
  A - B*i + min over j in a window of (V(j) + B*j): a sliding-window minimum,
  O(N) per piece by doubling (log2 of the window width passes of np.minimum).
* S = 0: one shifted copy of V (MO) or a sliding minimum with slope 0 (R).

Infeasible nodes hold +inf. Only inf + finite and min occur, never inf - inf,
so no NaN can arise; no large constant stands in for infeasibility.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import numpy.typing as npt

from hev_em.dp.grid import Grid, floor_snapped, snap
from hev_em.dp.stages import Stage

FloatArray = npt.NDArray[np.float64]
INF = math.inf

#: Pieces at most this wide are evaluated move by move (cheaper than a window minimum).
NARROW = 4


class DpInfeasibleError(ValueError):
    """No decision sequence meets the bounds, the SOE window and the end constraint."""


@dataclass(frozen=True)
class Piece:
    """Integer moves m in [m_a, m_b] cost A + B*m grams (one linear piece of c)."""

    m_a: int
    m_b: int
    a_g: float
    b_g: float


@dataclass(frozen=True)
class Moves:
    """All decisions of one stage in grid steps m = j - i (independent of i)."""

    pieces: tuple[Piece, ...]  # S = 1, landings exactly on nodes
    floor_move: tuple[int, float] | None  # S = 1 at P_s = lo, rounded down: (m, cost g)
    off_window: tuple[int, int] | None  # S = 0: m in [a, b], cost 0

    @cached_property
    def packed(self) -> tuple[FloatArray, int, float, bool, int, int, bool]:
        """The moves as hev_em.dp.stage_values.stage_values takes them (after vpad, pad,
        lo, hi): pieces as rows (m_a, m_b, A, B), the floor move, the engine-off window."""
        pieces = np.array(
            [(p.m_a, p.m_b, p.a_g, p.b_g) for p in self.pieces], dtype=np.float64
        ).reshape(-1, 4)
        fm, fc = self.floor_move if self.floor_move is not None else (0, 0.0)
        oa, ob = self.off_window if self.off_window is not None else (0, 0)
        has_floor, has_off = self.floor_move is not None, self.off_window is not None
        return pieces, int(fm), float(fc), has_floor, int(oa), int(ob), has_off

    @property
    def m_range(self) -> tuple[int, int] | None:
        """Smallest and largest move of any decision (None: no decision at all)."""
        lo: list[int] = []
        hi: list[int] = []
        if self.pieces:
            lo.append(self.pieces[0].m_a)
            hi.append(self.pieces[-1].m_b)
        if self.floor_move is not None:
            lo.append(self.floor_move[0])
            hi.append(self.floor_move[0])
        if self.off_window is not None:
            lo.append(self.off_window[0])
            hi.append(self.off_window[1])
        return (min(lo), max(hi)) if lo else None


def stage_moves(stage: Stage, delta: float, de_j: float) -> Moves:
    """The moves of a stage whose grid shifts by delta steps (o_{k+1} - o_k)."""
    dt = stage.dt_s
    pieces: list[Piece] = []
    floor_move: tuple[int, float] | None = None
    if stage.on_p_s_w is not None and stage.on_fuel_gps is not None:
        t = [snap(p * dt / de_j - delta) for p in stage.on_p_s_w.tolist()]
        f = stage.on_fuel_gps.tolist()
        if t[0] != math.floor(t[0]):
            floor_move = (math.floor(t[0]), f[0] * dt)
        last = len(t) - 1
        for s in range(last):
            m_a = math.ceil(t[s])
            m_b = math.floor(t[s + 1]) if s == last - 1 else math.ceil(t[s + 1]) - 1
            if m_b < m_a:
                continue
            slope = (f[s + 1] - f[s]) / (t[s + 1] - t[s])  # g/s per grid step
            pieces.append(Piece(m_a, m_b, dt * (f[s] - slope * t[s]), dt * slope))
        if last == 0 and t[0] == math.floor(t[0]):  # a single, on-node point
            m = int(t[0])
            pieces.append(Piece(m, m, dt * f[0], 0.0))
    off_window: tuple[int, int] | None = None
    if stage.off_p_s_w is not None:
        lo, hi = stage.off_p_s_w
        off_window = (floor_snapped(lo * dt / de_j - delta), floor_snapped(hi * dt / de_j - delta))
    return Moves(tuple(pieces), floor_move, off_window)


def window_min(x: FloatArray, w: int) -> FloatArray:
    """out[r] = min(x[r : r + w]) for r = 0 .. len(x) - w, by doubling: O(n log w)."""
    from hev_em.dp.stage_values import window_min_into  # compiled: load numba on first use

    xs = np.ascontiguousarray(x, dtype=np.float64)
    out = np.empty(xs.size - w + 1)
    window_min_into(xs, w, out, np.empty(xs.size), np.empty(xs.size))
    return out


@dataclass
class Backward:
    """The value function of every stage boundary, as stored for the forward pass.

    V_k(i) = rows[k, i] + base[k]; rows are relative to the stage minimum, so
    float32 storage keeps ~1e-6 g resolution however large the total fuel.
    """

    rows: npt.NDArray[np.floating]
    base_g: FloatArray
    moves: list[Moves]
    grid: Grid
    i0: int

    @property
    def value_g(self) -> float:
        """Optimal fuel of the discretised problem from the initial node."""
        return float(self.rows[0, self.i0]) + float(self.base_g[0])

    def v(self, k: int) -> FloatArray:
        """V_k as float64 (inf where infeasible)."""
        return self.rows[k].astype(np.float64) + self.base_g[k]


def reachable_ranges(moves: Sequence[Moves], n_nodes: int, i0: int) -> list[tuple[int, int]]:
    """Forward-reachable node range of each boundary (a superset; for trimming)."""
    out = [(i0, i0)]
    lo, hi = i0, i0
    for k, mv in enumerate(moves):
        r = mv.m_range
        if r is None:
            raise DpInfeasibleError(f"step {k}: neither engine on nor engine off is feasible")
        lo, hi = max(0, lo + r[0]), min(n_nodes - 1, hi + r[1])
        if lo > hi:
            raise DpInfeasibleError(f"step {k}: the SOE window cannot be kept")
        out.append((lo, hi))
    return out


@dataclass(frozen=True)
class Setup:
    """What both backward passes (hev_em.dp.backward, hev_em.dp.engine_dp) start from: the
    moves of each stage, the reachable node ranges, the pad around V_{k+1}, SOE_ref's node
    and the top node of the end window."""

    moves: list[Moves]
    reach: list[tuple[int, int]]
    pad: int
    i_ref: int
    top: int

    def bounds(self, k: int, b_lo: int, b_hi: int, grid: Grid) -> tuple[int, int]:
        """Nodes of step k both reachable from SOE0 and able to reach [b_lo, b_hi] of k+1."""
        r = self.moves[k].m_range
        assert r is not None
        lo = max(self.reach[k][0], b_lo - r[1])
        hi = min(self.reach[k][1], b_hi - r[0], grid.n_valid(k) - 1)
        if lo > hi:
            raise DpInfeasibleError(
                f"step {k}: no state reachable from SOE0 can still reach the end constraint"
            )
        return lo, hi


def setup(stages: Sequence[Stage], grid: Grid, i0: int) -> Setup:
    """The checked start of a backward pass (DpInfeasibleError: no such start or end)."""
    if not 0 <= i0 < grid.n_valid(0):
        raise DpInfeasibleError("the initial SOE is not a node inside the SOE window")
    i_ref, top = grid.i_ref, grid.n_valid(len(stages))
    if not 0 <= i_ref < top:
        raise DpInfeasibleError("SOE_ref lies outside the SOE window")
    moves = [
        stage_moves(st, float(grid.offset[k + 1] - grid.offset[k]), grid.de_j)
        for k, st in enumerate(stages)
    ]
    reach = reachable_ranges(moves, grid.n_nodes, i0)
    span = max((max(-r[0], r[1]) for mv in moves if (r := mv.m_range) is not None), default=0)
    return Setup(moves, reach, span + 1, i_ref, top)


def solve_backward(
    stages: Sequence[Stage],
    grid: Grid,
    i0: int,
    at_least: bool = False,
    store_dtype: type[np.floating] = np.float64,
    progress: Callable[[int], None] | None = None,
) -> Backward:
    """Fill V_N .. V_0; terminal V_N = 0 at E_ref (or at every node >= E_ref), inf elsewhere."""
    n = len(stages)
    m_nodes = grid.n_nodes
    su = setup(stages, grid, i0)
    moves, pad, i_ref, top = su.moves, su.pad, su.i_ref, su.top
    rows = np.empty((n + 1, m_nodes), dtype=store_dtype)
    base = np.zeros(n + 1)
    # V_{k+1} lives in vpad[pad : pad + m_nodes], +inf around it: windows never run out.
    vpad = np.full(m_nodes + 2 * pad, INF)
    ramp = np.arange(m_nodes + 2 * pad, dtype=np.float64)
    if at_least:
        vpad[pad + i_ref : pad + top] = 0.0
        b_lo, b_hi = i_ref, top - 1
    else:
        vpad[pad + i_ref] = 0.0
        b_lo, b_hi = i_ref, i_ref
    rows[n] = vpad[pad : pad + m_nodes]
    for k in range(n - 1, -1, -1):
        mv = moves[k]
        lo, hi = su.bounds(k, b_lo, b_hi, grid)
        vk = _stage_values(vpad, pad, lo, hi, mv, ramp)
        b_lo, b_hi = lo, hi
        vpad[pad : pad + lo] = INF
        vpad[pad + lo : pad + hi + 1] = vk
        vpad[pad + hi + 1 : pad + m_nodes] = INF
        row = rows[k]
        row[:lo] = INF
        row[hi + 1 :] = INF
        if store_dtype is np.float64:
            row[lo : hi + 1] = vk
        else:
            vmin = float(np.min(vk))
            if math.isfinite(vmin):
                base[k] = vmin
                vk -= vmin
            row[lo : hi + 1] = vk
        if progress is not None:
            progress(k)
    if not math.isfinite(float(rows[0, i0])):
        raise DpInfeasibleError("the end constraint cannot be reached from SOE0")
    return Backward(rows, base, moves, grid, i0)


def _stage_values(
    vpad: FloatArray, pad: int, lo: int, hi: int, mv: Moves, ramp: FloatArray
) -> FloatArray:
    """V_k on nodes lo..hi from V_{k+1} (in vpad), all decisions of the stage; vpad may
    hold several value rows (one per engine state), each answered in its own row."""
    from hev_em.dp.stage_values import stage_values  # compiled: load numba on first use

    rows = vpad if vpad.ndim == 2 else vpad[None, :]
    out = stage_values(rows, pad, lo, hi, *mv.packed, ramp, NARROW)
    return out if vpad.ndim == 2 else out[0]
