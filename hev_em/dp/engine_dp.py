"""The DP with engine starts: the engine state and its timer as DP states.

docs/engine_starts.md, eq. (E7)-(E9). Beside E_s the state holds whether the engine runs
and for how many steps c it has been in that state, counted up to C (C steps last at least
the minimum time on every step of the cycle: C = ceil(min_s / min dt), at least 1). From
(on, c) the engine stays on to (on, min(c + 1, C_on)) at the stage's engine-on fuel, or stops
to (off, 1) if the c steps lasted min_on_s; from (off, c) it stays off to (off, min(c + 1,
C_off)), or starts to (on, 1) at the engine-on fuel plus start_fuel_g if the c steps lasted
min_off_s. The engine is off, free to start, before step 0; any engine state may end the
cycle. Each transition uses the stage's own moves (hev_em.dp.backward), split by engine
state, on the same grid, so the discretised problem is the one hev_em.dp.reference
enumerates with the same states (test/dp/test_dp_starts.py); with free starts the plain
DP of hev_em.dp.backward is used, unchanged. A value table over ROWS_BUDGET_BYTES (a day
at 0.05 %) is not kept whole: the forward pass reads its rows from checkpoints of the
backward pass, recomputed by the same stage code (hev_em.dp.checkpoint), so every value and
result is the one the whole table gives.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hev_em.dp.backward import (
    INF,
    NARROW,
    PROGRESS_STAGES,
    Backward,
    DpInfeasibleError,
    Moves,
    Setup,
    scratch,
    setup,
    solve_backward,
)
from hev_em.dp.checkpoint import ROWS_BUDGET_BYTES, CheckpointedRows, segment_rows
from hev_em.dp.forward import (
    _LEFT,
    _NO_FUEL,
    _NO_START,
    TIE_REL,
    DpPolicy,
    _costate_gpj,
    _fk,
    _fold,
)
from hev_em.dp.grid import Grid
from hev_em.dp.stages import Stage
from hev_em.model.demand import Demand
from hev_em.model.engine_state import TIME_TOL_S, EngineState, StartRules
from hev_em.model.topology import Topology
from hev_em.strategy.controller import Command
from hev_em.strategy.modes import ModeSet, classify

FloatArray = npt.NDArray[np.float64]


def _count(min_s: float, dt_min_s: float) -> int:
    return max(1, math.ceil(min_s / dt_min_s - 1e-9)) if min_s > 0.0 else 1


@dataclass(frozen=True)
class EngineLayout:
    """The engine states (on, c) c = 1..c_on and (off, c) c = 1..c_off, and their rules."""

    rules: StartRules
    c_on: int
    c_off: int
    t_s: FloatArray  # start time of each stage boundary, t_s[0] = 0

    @classmethod
    def of(cls, rules: StartRules, stages: Sequence[Stage]) -> EngineLayout:
        dt = np.array([st.dt_s for st in stages], dtype=np.float64)
        dt_min = float(dt.min()) if dt.size else 1.0
        t = np.concatenate([[0.0], np.cumsum(dt)])
        return cls(rules, _count(rules.min_on_s, dt_min), _count(rules.min_off_s, dt_min), t)

    @property
    def n_states(self) -> int:
        return self.c_on + self.c_off

    def on(self, c: int) -> int:
        return c - 1

    def off(self, c: int) -> int:
        return self.c_on + c - 1

    @property
    def initial(self) -> int:
        """Off, and free to start."""
        return self.off(self.c_off)

    def decode(self, s: int) -> tuple[bool, int]:
        return (True, s + 1) if s < self.c_on else (False, s - self.c_on + 1)

    def lasted(self, k: int, c: int, cap: int, min_s: float) -> bool:
        """Did c steps in state, up to boundary k, last min_s (c = cap: always)?"""
        return c >= cap or float(self.t_s[k] - self.t_s[k - c]) >= min_s - TIME_TOL_S

    def may_stop(self, k: int, c: int) -> bool:
        return self.lasted(k, c, self.c_on, self.rules.min_on_s)

    def may_start(self, k: int, c: int) -> bool:
        return self.lasted(k, c, self.c_off, self.rules.min_off_s)

    def state_of(self, k: int, engine: EngineState) -> int:
        """The DP state of the plant's engine at boundary k."""
        cap = self.c_on if engine.on else self.c_off
        if not engine.on and engine.for_s > float(self.t_s[k]) + 1e-6:
            return self.initial  # off since before the start
        d = self.t_s[k] - self.t_s[max(0, k - cap) : k][::-1]  # d[c-1]: c steps back
        c = int(np.count_nonzero(d <= engine.for_s + 1e-6))
        c = min(max(c, 1), cap)
        return self.on(c) if engine.on else self.off(c)


@dataclass
class EngineBackward:
    """V_k(s, i) of every boundary k, engine state s and node i: rows[k, s, i] + base[k].

    rows is the full table, or beyond the budget a CheckpointedRows serving rows[k] (and
    rows[k, s, i]) from checkpoints with the same values (hev_em.dp.checkpoint)."""

    rows: npt.NDArray[np.floating] | CheckpointedRows
    base_g: FloatArray
    moves: list[Moves]
    grid: Grid
    i0: int
    layout: EngineLayout
    value_g: float  # V_0 at the initial engine state and SOE0's node


@dataclass(frozen=True)
class _StagePass:
    """The backward stages over (engine state, node), the one code path of the backward pass
    and of every recomputed segment (so both give the same floats): a compiled run of stages
    (hev_em.dp.pass_kernel.engine_pass) on node ranges fixed before the pass."""

    su: Setup
    store_dtype: type[np.floating]
    ramp: FloatArray
    lo: npt.NDArray[np.int64]
    hi: npt.NDArray[np.int64]
    may_stop: npt.NDArray[np.bool_]
    may_start: npt.NDArray[np.bool_]
    start_g: float
    scratch: FloatArray

    def segment(
        self, k0: int, k1: int, vpad: FloatArray, out: np.ndarray, base: FloatArray
    ) -> None:
        """V_k for k = k1-1 .. k0 from V_k1 in vpad: vpad then holds V_k0, out[k - k0] (and
        base[k]) row k as stored."""
        from hev_em.dp.pass_kernel import engine_pass  # compiled: load numba on first use

        rules = (self.may_stop, self.may_start, self.start_g)
        store = (out, k0, base, self.store_dtype is not np.float64)
        engine_pass(
            vpad, self.su.pad, (k0, k1, self.lo, self.hi), self.su.flat.kernel_args, rules,
            self.ramp, NARROW, store, self.scratch,
        )  # fmt: skip

    def refill(
        self, k0: int, k1: int, vpad: FloatArray, b_lo: int, b_hi: int, out: np.ndarray
    ) -> None:
        """Rows k1-1 .. k0 into out[k - k0], from padded V_k1 (a copy: it is overwritten);
        the node ranges (b_lo, b_hi at k1) are the pass's own."""
        self.segment(k0, k1, vpad, out, np.zeros(k1 + 1))  # the bases, already known


def _may(lay: EngineLayout, n: int, cap: int, min_s: float) -> npt.NDArray[np.bool_]:
    """EngineLayout.lasted(k, c, cap, min_s) for k < n, c = 1..cap, as a (n, cap) table (the
    same float comparisons; t_s[k - c] counts from the end for k < c, as the index does)."""
    k = np.arange(n)[:, None]
    c = np.arange(1, cap + 1)[None, :]
    idx = k - c
    idx = np.where(idx < 0, idx + lay.t_s.size, idx)
    back = lay.t_s[np.clip(idx, 0, lay.t_s.size - 1)]
    lasted = (lay.t_s[k] - back) >= min_s - TIME_TOL_S
    return (c >= cap) | (lasted & (idx >= 0))


def solve_backward_engine(
    stages: Sequence[Stage],
    grid: Grid,
    i0: int,
    rules: StartRules,
    at_least: bool = False,
    store_dtype: type[np.floating] = np.float64,
    progress: Callable[[int], None] | None = None,
    budget_bytes: int = ROWS_BUDGET_BYTES,
) -> EngineBackward:
    """Fill V_N .. V_0 over (engine state, node); V_N = 0 at E_ref (or >= E_ref) in every
    engine state, inf elsewhere (module doc). A table over budget_bytes is checkpointed
    (hev_em.dp.checkpoint): the same values, one more backward pass in the forward."""
    lay = EngineLayout.of(rules, stages)
    n, m_nodes, n_s = len(stages), grid.n_nodes, lay.n_states
    su = setup(stages, grid, i0)
    pad, i_ref, top = su.pad, su.i_ref, su.top
    vpad = np.full((n_s, m_nodes + 2 * pad), INF)
    ramp = np.arange(m_nodes + 2 * pad, dtype=np.float64)
    b_lo, b_hi = (i_ref, top - 1) if at_least else (i_ref, i_ref)
    lo, hi = su.ranges(grid, b_lo, b_hi)
    forced = np.array([st.forced for st in stages], dtype=np.bool_)[:, None]
    sp = _StagePass(
        su, store_dtype, ramp, lo, hi,
        _may(lay, n, lay.c_on, rules.min_on_s),
        forced | _may(lay, n, lay.c_off, rules.min_off_s),
        rules.start_fuel_g, scratch(su.flat),
    )  # fmt: skip
    row_bytes = n_s * m_nodes * np.dtype(store_dtype).itemsize
    rows: np.ndarray | CheckpointedRows
    if (n + 1) * row_bytes <= budget_bytes:
        rows = np.empty((n + 1, n_s, m_nodes), dtype=store_dtype)
        step = n if progress is None else PROGRESS_STAGES
    else:
        step = segment_rows(n, row_bytes, vpad.nbytes, budget_bytes)
        rows = CheckpointedRows(n, step, (n_s, m_nodes), store_dtype, sp.refill)
    base = np.zeros(n + 1)
    vpad[:, pad + b_lo : pad + b_hi + 1] = 0.0
    (rows.slot(n) if isinstance(rows, CheckpointedRows) else rows[n])[...] = vpad[
        :, pad : pad + m_nodes
    ]
    k1 = n
    while k1 > 0:
        k0 = ((k1 - 1) // step) * step
        if isinstance(rows, CheckpointedRows):
            rows.keep(k1, vpad, int(lo[k1]) if k1 < n else b_lo, int(hi[k1]) if k1 < n else b_hi)
            sp.segment(k0, k1, vpad, rows.buffer, base)
        else:
            sp.segment(k0, k1, vpad, rows[k0:], base)
        if progress is not None:
            for k in range(k1 - 1, k0 - 1, -1):
                progress(k)
        k1 = k0
    first = rows.slot(0) if isinstance(rows, CheckpointedRows) else rows[0]
    value_g = float(first[lay.initial, i0]) + float(base[0])
    if not math.isfinite(value_g):
        raise DpInfeasibleError("the end constraint cannot be reached from SOE0")
    return EngineBackward(rows, base, su.moves, grid, i0, lay, value_g)


class EngineDpPolicy(DpPolicy):
    """The forward pass over (engine state, E_s): the plant's engine state picks the DP
    state, and each branch lands in the engine state it leads to (module doc)."""

    def __init__(
        self,
        model: Topology,
        stages: Sequence[Stage],
        backward: EngineBackward,
        modes: ModeSet | None = None,
        on_step: Callable[[int], None] | None = None,
        serve_beyond: bool = False,
    ) -> None:
        super().__init__(model, stages, backward, modes, on_step, serve_beyond)  # type: ignore[arg-type]
        self.ebw = backward
        self.layout = backward.layout

    def step(self, d: Demand, e_s_j: float, engine: EngineState | None = None) -> Command:
        k = d.step
        st = self.stages[k]
        if st.forced:
            return self._served_as_plant(d, e_s_j)
        lay = self.layout
        s = lay.initial if engine is None else lay.state_of(k, engine)
        is_on, c = lay.decode(s)
        dt = st.dt_s
        rows_k1, base = self.ebw.rows[k + 1], float(self.ebw.base_g[k + 1])
        on_to = lay.on(min(c + 1, lay.c_on)) if is_on else lay.on(1)
        on_ok = is_on or lay.may_start(k, c)
        off_to = lay.off(1) if is_on else lay.off(min(c + 1, lay.c_off))
        off_ok = (not is_on) or lay.may_stop(k, c)
        start_g = 0.0 if is_on else lay.rules.start_fuel_g
        best = None
        interval = (
            self.law.engine_on_interval_w(d, e_s_j) if on_ok and st.on_p_s_w is not None else None
        )
        if interval is not None and (cand := self._landings(k, e_s_j, dt, interval)) is not None:
            a, _, p = cand
            assert st.on_fuel_gps is not None
            i, vmin = _fk.branch_best(
                p, st.on_p_s_w, st.on_fuel_gps, dt, start_g, rows_k1[on_to], a, base, TIE_REL
            )  # stage fuel * dt + start fuel + V_{k+1}, in that order
            best = _fold(vmin, p, i, True, a, best)
        off = self._engine_off_interval(d, e_s_j) if off_ok and st.off_p_s_w is not None else None
        if off is not None and (cand := self._landings(k, e_s_j, dt, off)) is not None:
            a, _, p = cand
            i, vmin = _fk.branch_best(
                p, _NO_FUEL, _NO_FUEL, dt, _NO_START, rows_k1[off_to], a, base, TIE_REL
            )
            best = _fold(vmin, p, i, False, a, best)
        chosen = self._chosen(k, e_s_j, best, "and the engine state " + _LEFT)
        if chosen is None:
            return self._served_as_plant(d, e_s_j)
        engine_on, p_s, node = chosen
        fuel = _fk.interp_one(p_s, st.on_p_s_w, st.on_fuel_gps) if engine_on else 0.0
        act = self.model.actuators(d, engine_on, p_s)
        target = on_to if engine_on else off_to
        lam = _costate_gpj(rows_k1[target], node, self.bw.grid.de_j)
        mode = classify(engine_on, d.p_d_w, p_s, fuel)
        return Command(k, engine_on, act.p_em_w, p_s, lam, mode, fuel, act.p_em1_w, act.p_em2_w)


def solve_with_policy(
    model: Topology,
    stages: Sequence[Stage],
    grid: Grid,
    i0: int,
    at_least: bool,
    store: Callable[[int], type[np.floating]],
    modes: ModeSet | None,
    tick: Callable[[int], None] | None,
    serve_beyond: bool = False,
    budget_bytes: int | None = None,
) -> tuple[Backward | EngineBackward, DpPolicy]:
    """The backward pass and its forward policy for the model's engine: the plain DP when
    starts are free (the paper's case, unchanged), the engine-state DP otherwise.
    `store(n_values)` gives the value function's float type for that many values;
    budget_bytes (None: ROWS_BUDGET_BYTES as this module holds it now) bounds the
    engine-state table (hev_em.dp.checkpoint)."""
    rules = StartRules.of(model.vehicle.engine)
    size = (len(stages) + 1) * grid.n_nodes
    if rules.free:
        bw = solve_backward(stages, grid, i0, at_least, store(size), tick)
        return bw, DpPolicy(model, stages, bw, modes, tick, serve_beyond)
    n_s = EngineLayout.of(rules, stages).n_states
    budget = ROWS_BUDGET_BYTES if budget_bytes is None else budget_bytes
    dtype = store(size * n_s)
    ebw = solve_backward_engine(stages, grid, i0, rules, at_least, dtype, tick, budget)
    return ebw, EngineDpPolicy(model, stages, ebw, modes, tick, serve_beyond)
