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
  O(N) per piece (van Herk-Gil-Werman, three passes, for windows of 8 moves or
  more; doubling, log2 of the width passes, below); pieces a few moves wide are
  shifted copies of V.
* S = 0: one shifted copy of V (MO) or a sliding minimum with slope 0 (R).

The whole pass is one compiled loop over the stages (hev_em.dp.pass_kernel, the
arithmetic of one stage in hev_em.dp.stage_values): node ranges, moves and
engine-state rules are laid out as arrays before it starts.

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

from hev_em.dp.grid import SNAP_TOL, Grid, floor_snapped, snap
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
        """The moves as one stage's arguments of hev_em.dp.stage_values.rows_values: pieces
        as rows (m_a, m_b, A, B), the floor move, the engine-off window (flat_moves lays
        them out for every stage of the pass)."""
        pieces = np.array(
            [(p.m_a, p.m_b, p.a_g, p.b_g) for p in self.pieces], dtype=np.float64
        ).reshape(-1, 4)
        fm, fc = self.floor_move if self.floor_move is not None else (0, 0.0)
        oa, ob = self.off_window if self.off_window is not None else (0, 0)
        has_floor, has_off = self.floor_move is not None, self.off_window is not None
        return pieces, int(fm), float(fc), has_floor, int(oa), int(ob), has_off

    @cached_property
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
class FlatMoves:
    """The moves of every stage as hev_em.dp.pass_kernel takes them: pieces[p_start[k] :
    p_start[k + 1]] are stage k's rows (m_a, m_b, A, B), then its floor move and its
    engine-off window, one array each; r_lo/r_hi its smallest and largest move."""

    pieces: FloatArray
    p_start: npt.NDArray[np.int64]
    floor_m: npt.NDArray[np.int64]
    floor_c: FloatArray
    has_floor: npt.NDArray[np.bool_]
    off_a: npt.NDArray[np.int64]
    off_b: npt.NDArray[np.int64]
    has_off: npt.NDArray[np.bool_]
    r_lo: npt.NDArray[np.int64]
    r_hi: npt.NDArray[np.int64]

    @property
    def kernel_args(self) -> tuple[np.ndarray, ...]:
        """pieces .. has_off in the order the pass kernels take them."""
        return (self.pieces, self.p_start, self.floor_m, self.floor_c, self.has_floor,
                self.off_a, self.off_b, self.has_off)  # fmt: skip

    @property
    def widest(self) -> int:
        """The widest window of any stage (pieces and engine-off windows), in moves."""
        w = self.pieces[:, 1] - self.pieces[:, 0] + 1.0 if self.pieces.size else np.ones(1)
        off = np.where(self.has_off, self.off_b - self.off_a + 1, 1)
        return int(max(float(w.max()), float(off.max(initial=1))))


def flat_moves(moves: Sequence[Moves]) -> FlatMoves:
    """The FlatMoves of a list of stage moves (every stage has some decision); equal stages
    hold one Moves object (setup), which is packed once."""
    n = len(moves)
    index: dict[int, int] = {}
    uniq: list[Moves] = []
    u_list = []
    for mv in moves:
        i = index.get(id(mv))
        if i is None:
            i = index[id(mv)] = len(uniq)
            uniq.append(mv)
        u_list.append(i)
    u = np.array(u_list, dtype=np.int64)
    packed = [mv.packed for mv in uniq]
    counts_u = np.array([p[0].shape[0] for p in packed], dtype=np.int64)
    start_u = np.concatenate([[0], np.cumsum(counts_u)]).astype(np.int64)
    pieces_u = np.concatenate([p[0] for p in packed]) if uniq else np.empty((0, 4))
    counts = counts_u[u] if n else np.zeros(0, dtype=np.int64)
    p_start = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts, out=p_start[1:])
    take = np.repeat(start_u[u] - p_start[:-1], counts) + np.arange(p_start[-1])
    ranges = np.array([mv.m_range for mv in uniq], dtype=np.int64).reshape(-1, 2)[u]
    col = [np.array(c) for c in zip(*[p[1:] for p in packed], strict=True)] if uniq else []
    cols = [c[u] for c in col] if col else [np.zeros(0)] * 6
    return FlatMoves(
        pieces_u.reshape(-1, 4)[take],
        p_start,
        cols[0].astype(np.int64),
        cols[1].astype(np.float64),
        cols[2].astype(np.bool_),
        cols[3].astype(np.int64),
        cols[4].astype(np.int64),
        cols[5].astype(np.bool_),
        ranges[:, 0].copy(),
        ranges[:, 1].copy(),
    )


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

    @cached_property
    def flat(self) -> FlatMoves:
        return flat_moves(self.moves)

    def ranges(
        self, grid: Grid, b_lo: int, b_hi: int
    ) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
        """The node range lo[k]..hi[k] of every stage k = N-1 .. 0 from the end window [b_lo,
        b_hi]: reachable from SOE0 and able to reach the next stage's range
        (hev_em.dp.pass_kernel.pass_bounds); DpInfeasibleError at the first empty one,
        counting down."""
        from hev_em.dp.pass_kernel import pass_bounds  # compiled: load numba on first use

        n = len(self.moves)
        reach = np.array(self.reach[:n], dtype=np.int64).reshape(n, 2)
        lo, hi = np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64)
        k = pass_bounds(
            reach[:, 0].copy(), reach[:, 1].copy(), self.flat.r_lo, self.flat.r_hi,
            n_valid_all(grid), b_lo, b_hi, lo, hi,
        )  # fmt: skip
        if k >= 0:
            raise DpInfeasibleError(
                f"step {k}: no state reachable from SOE0 can still reach the end constraint"
            )
        return lo, hi


def n_valid_all(grid: Grid) -> npt.NDArray[np.int64]:
    """Grid.n_valid of every stage boundary 0..N-1, the same floats elementwise."""
    top = grid.n_lo + grid.n_nodes - 1 + grid.offset[:-1]
    limit = (grid.e_max_j - grid.e_ref_j) / grid.de_j
    return np.where(top <= limit + SNAP_TOL, grid.n_nodes, grid.n_nodes - 1).astype(np.int64)


def setup(stages: Sequence[Stage], grid: Grid, i0: int) -> Setup:
    """The checked start of a backward pass (DpInfeasibleError: no such start or end)."""
    if not 0 <= i0 < grid.n_valid(0):
        raise DpInfeasibleError("the initial SOE is not a node inside the SOE window")
    i_ref, top = grid.i_ref, grid.n_valid(len(stages))
    if not 0 <= i_ref < top:
        raise DpInfeasibleError("SOE_ref lies outside the SOE window")
    cache: dict[tuple[int, float], Moves] = {}  # equal stages at equal offset steps: one Moves
    moves = []
    for st, delta in zip(stages, np.diff(grid.offset).tolist(), strict=True):
        mv = cache.get((id(st), delta))
        if mv is None:
            mv = cache[(id(st), delta)] = stage_moves(st, delta, grid.de_j)
        moves.append(mv)
    reach = reachable_ranges(moves, grid.n_nodes, i0)
    ranges = [r for mv in cache.values() if (r := mv.m_range) is not None]
    span = max((max(-r[0], r[1]) for r in ranges), default=0)
    return Setup(moves, reach, span + 1, i_ref, top)


#: Stages per compiled call when a progress bar is ticked (else the whole pass is one call).
PROGRESS_STAGES = 1000


def solve_backward(
    stages: Sequence[Stage],
    grid: Grid,
    i0: int,
    at_least: bool = False,
    store_dtype: type[np.floating] = np.float64,
    progress: Callable[[int], None] | None = None,
) -> Backward:
    """Fill V_N .. V_0; terminal V_N = 0 at E_ref (or at every node >= E_ref), inf elsewhere."""
    from hev_em.dp.pass_kernel import plain_pass  # compiled: load numba on first use

    n = len(stages)
    m_nodes = grid.n_nodes
    su = setup(stages, grid, i0)
    pad, i_ref, top = su.pad, su.i_ref, su.top
    rows = np.empty((n + 1, m_nodes), dtype=store_dtype)
    base = np.zeros(n + 1)
    # V_{k+1} lives in vpad[0, pad : pad + m_nodes], +inf around it: windows never run out.
    vpad = np.full((1, m_nodes + 2 * pad), INF)
    ramp = np.arange(m_nodes + 2 * pad, dtype=np.float64)
    b_lo, b_hi = (i_ref, top - 1) if at_least else (i_ref, i_ref)
    vpad[0, pad + b_lo : pad + b_hi + 1] = 0.0
    rows[n] = vpad[0, pad : pad + m_nodes]
    lo, hi = su.ranges(grid, b_lo, b_hi)
    fm = su.flat
    work = scratch(fm)
    step = n if progress is None else PROGRESS_STAGES
    for k1 in range(n, 0, -step):
        k0 = max(0, k1 - step)
        store = (rows, 0, base, store_dtype is not np.float64)
        plain_pass(vpad, pad, (k0, k1, lo, hi), fm.kernel_args, ramp, NARROW, store, work)
        if progress is not None:
            for k in range(k1 - 1, k0 - 1, -1):
                progress(k)
    if not math.isfinite(float(rows[0, i0])):
        raise DpInfeasibleError("the end constraint cannot be reached from SOE0")
    return Backward(rows, base, su.moves, grid, i0)


def scratch(fm: FlatMoves) -> FloatArray:
    """Scratch the pass kernels need (hev_em.dp.stage_values.rows_values)."""
    from hev_em.dp.stage_values import scratch_size  # compiled module: load numba on first use

    return np.empty(scratch_size(fm.widest))
