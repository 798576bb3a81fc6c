"""The DP on any drive: the best run where the exact problem has none (docs/shortfall.md).

Three things can leave the exact DP without an answer, and each is relaxed as little as
it takes, in this order:

1. a step beyond the drive train (neither engine state feasible): it is served as the
   plant serves it, by the fallback (stages.forced_stage), and the run's trace shortfall
   is the plant's own (Run.shortfall);
2. an end constraint (41) that no decision sequence reaches: the end SOE becomes the
   reachable node closest to SOE_ref;
3. a SOE window that no decision sequence keeps: the window is widened by the smallest
   of WIDEN_SOE that makes the problem feasible, and the run goes through a plant with
   that window.

Where the exact problem is feasible nothing is relaxed: the same stages, grid and
backward pass give the same run as solve_dp(relax=False), bit for bit.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from hev_em.dp import result
from hev_em.dp.backward import DpInfeasibleError, stage_moves
from hev_em.dp.engine_dp import solve_with_policy
from hev_em.dp.forward import DpPolicy
from hev_em.dp.grid import Grid, make_grid
from hev_em.dp.result import DpResult, Store, Terminal
from hev_em.dp.stages import Stage, build_stages
from hev_em.model.demand import DemandSeries
from hev_em.model.factory import make_topology
from hev_em.model.topology import Topology
from hev_em.sim.run import Run
from hev_em.sim.simulate import simulate
from hev_em.strategy.modes import ModeSet

#: Widenings of the SOE window tried in turn (fraction of E_cap on each side, within
#: [0, 1]); inf: beyond [0, 1] by what the steps' least |P_s| can move (the plant's fallback
#: books a battery beyond empty too, so the run then says how far beyond).
WIDEN_SOE = (0.0, 0.01, 0.02, 0.05, 0.1, 0.2, 1.0, math.inf)

#: Reachable end nodes tried, closest to SOE_ref first (the first one normally solves).
TERMINAL_TRIES = 4

#: SOE excursions beyond the window smaller than this are rounding, not a violation.
SOE_TOL = 1e-9


def _widened(model: Topology, delta: float, stages: list[Stage]) -> Topology:
    """The same vehicle with its SOE window widened by delta on each side (within [0, 1]);
    delta = inf: by the energy the steps' forced P_s could move, unbounded (not validated:
    model_copy, the window then lies beyond a physical battery on purpose)."""
    v = model.vehicle
    b = v.battery
    if math.isfinite(delta):
        lo, hi = max(0.0, b.soe_min - delta), min(1.0, b.soe_max + delta)
    else:
        reach_j = sum(_least_abs_p_s_w(st) * st.dt_s for st in stages)
        d = 0.01 + reach_j / model.battery.e_cap_j
        lo, hi = b.soe_min - d, b.soe_max + d
    bat = b.model_copy(update={"soe_min": lo, "soe_max": hi})
    return make_topology(v.model_copy(update={"battery": bat}))


def _least_abs_p_s_w(st: Stage) -> float:
    """The smallest |P_s| any decision of a stage allows (0 if it can hold the charge)."""
    pts = []
    if st.on_p_s_w is not None:
        lo, hi = float(st.on_p_s_w[0]), float(st.on_p_s_w[-1])
        pts.append(0.0 if lo <= 0.0 <= hi else min(abs(lo), abs(hi)))
    if st.off_p_s_w is not None:
        lo, hi = st.off_p_s_w
        pts.append(0.0 if lo <= 0.0 <= hi else min(abs(lo), abs(hi)))
    return min(pts) if pts else 0.0


def _move_ranges(stages: list[Stage], grid: Grid) -> list[list[tuple[int, int]]]:
    """Per step, the node moves m = j - i of every decision, as ranges (backward.Moves)."""
    out = []
    for k, st in enumerate(stages):
        mv = stage_moves(st, float(grid.offset[k + 1] - grid.offset[k]), grid.de_j)
        r = [(pc.m_a, pc.m_b) for pc in mv.pieces]
        if mv.floor_move is not None:
            r.append((mv.floor_move[0], mv.floor_move[0]))
        if mv.off_window is not None:
            r.append(mv.off_window)
        out.append(r)
    return out


def reachable_end_nodes(stages: list[Stage], grid: Grid, i0: int) -> np.ndarray:
    """Nodes of the last boundary reachable from i0 with the backward pass's own moves
    and SOE window (exact, not the superset of reachable_ranges); raises
    DpInfeasibleError naming the step where no node of the window is reachable."""
    n_nodes = grid.n_nodes
    cur = np.zeros(n_nodes, dtype=bool)
    cur[i0] = True
    idx = np.arange(n_nodes)
    for k, ranges in enumerate(_move_ranges(stages, grid)):
        c = np.concatenate([[0], np.cumsum(cur)])
        new = np.zeros(n_nodes, dtype=bool)
        for a, b in ranges:  # j reachable if some i in [j - b, j - a] is
            hi = np.clip(idx - a + 1, 0, n_nodes)
            lo = np.clip(idx - b, 0, n_nodes)
            new |= c[hi] > c[lo]
        new[grid.n_valid(k + 1) :] = False
        if not new.any():
            raise DpInfeasibleError(f"step {k}: the SOE window cannot be kept")
        cur = new
    return np.flatnonzero(cur)


def _terminal_candidates(stages: list[Stage], grid: Grid, i0: int, at_least: bool) -> list[int]:
    """End nodes to solve for: SOE_ref if reachable (the exact problem), else the
    reachable node closest to it (then the next closest, should the first fail)."""
    ends = reachable_end_nodes(stages, grid, i0)
    i_ref = grid.i_ref
    if (ends == i_ref).any() or (at_least and (ends >= i_ref).any()):
        return [i_ref]
    order = np.argsort(np.abs(ends - i_ref), kind="stable")
    return [int(j) for j in ends[order][:TERMINAL_TRIES]]


def solve_relaxed(
    model: Topology,
    demand: DemandSeries,
    soe_res: float,
    *,
    soe0: float | None,
    soe_ref: float | None,
    terminal: Terminal,
    modes: ModeSet | None,
    store: Store,
    progress: bool | None,
) -> DpResult:
    """solve_dp(relax=True): see the module doc."""
    t_start = time.perf_counter()
    bat0 = model.battery
    soe0, soe_ref = result.start_and_reference(model, soe0, soe_ref)
    e_cap = bat0.e_cap_j
    e0 = soe0 * e_cap
    last_error = ""
    stages0: list[Stage] = []
    for delta in WIDEN_SOE:
        m = model if delta == 0.0 else _widened(model, delta, stages0)
        bat = m.battery
        stages = build_stages(m, demand, modes, serve_beyond=True)
        stages0 = stages0 or stages
        t_stages = time.perf_counter()
        de = soe_res * e_cap
        grid = make_grid(stages, bat.e_min_j, bat.e_max_j, soe_ref * e_cap, e0, de)
        i0 = round(grid.position(0, e0))
        n = len(stages)
        size = (n + 1) * grid.n_nodes
        dtype = lambda values: result.value_dtype(store, values)  # noqa: E731
        try:
            candidates = _terminal_candidates(stages, grid, i0, terminal == "at_least")
        except DpInfeasibleError as exc:  # the window cannot be kept: widen it
            last_error = str(exc)
            continue
        for j in candidates:
            e_end = soe_ref * e_cap if j == grid.i_ref else float(grid.energy_j(n, j))
            g = (
                grid
                if j == grid.i_ref
                else make_grid(stages, bat.e_min_j, bat.e_max_j, e_end, e0, de)
            )
            show = result.show_progress(size, progress)
            try:
                with result.progress_bar(2 * n, show, f"DP {demand.cycle_name}") as tick:
                    bw, policy = solve_with_policy(
                        m, stages, g, i0, terminal == "at_least", dtype, modes, tick, True
                    )
                    t_back = time.perf_counter()
                    run = simulate(m, demand, policy, soe0=e0 / bat.e_cap_j)
            except DpInfeasibleError as exc:
                last_error = str(exc)
                continue
            t_end = time.perf_counter()
            wall = result.wall_parts(t_start, t_stages, t_back, t_end)
            relaxed = {
                "soe_min": bat.soe_min,
                "soe_max": bat.soe_max,
                "soe_end_target": e_end / e_cap,
                "forced_steps": int(sum(st.forced for st in stages)),
            }
            viol = violations(
                run, bat0.soe_min, bat0.soe_max, soe_ref, terminal, policy, e_end / e_cap
            )
            return DpResult(run, bw.value_g, g, soe_res, terminal, wall, None, viol, relaxed)
    raise DpInfeasibleError(f"no relaxation of the SOE window helps: {last_error}")


def violations(
    run: Run,
    soe_min: float,
    soe_max: float,
    soe_ref: float,
    terminal: Terminal,
    policy: DpPolicy | None = None,
    end_target_soe: float | None = None,
) -> list[dict[str, Any]]:
    """What `run` breaks: the SOE window (worst step and amount), the end constraint (41)
    when it had to be relaxed to end_target_soe (the forward run of an exact DP ends within
    a grid step of SOE_ref: rounding, not a violation)."""
    out: list[dict[str, Any]] = []
    soe = run["soe"]
    steps = run["step"].astype(int)
    below = soe_min - soe
    above = soe - soe_max
    worst = np.maximum(below, above)
    bad = np.flatnonzero(worst > SOE_TOL)
    if bad.size:
        k = int(bad[np.argmax(worst[bad])])
        side = "below soe_min" if below[k] > above[k] else "above soe_max"
        bound = soe_min if below[k] > above[k] else soe_max
        out.append(
            {
                "constraint": "soe_window",
                "step": int(steps[k]),
                "first_step": int(steps[bad[0]]),
                "steps": int(bad.size),
                "amount_soe": float(worst[k]),
                "message": (
                    f"SOE window: {bad.size} steps outside [{soe_min}, {soe_max}] from step "
                    f"{int(steps[bad[0]])}; worst at step {int(steps[k])}: SOE "
                    f"{float(soe[k]):.4f}, {float(worst[k]):.4f} {side} {bound}"
                ),
            }
        )
    end = run.e_s_end_j / run.e_cap_j
    miss = end - soe_ref
    if end_target_soe is not None and end_target_soe != soe_ref:
        out.append(
            {
                "constraint": "end",
                "step": run.n_steps - 1,
                "amount_soe": float(miss),
                "message": (
                    f"end constraint (41): SOE {end:.4f} at the end instead of SOE_ref "
                    f"{soe_ref:.4f} ({miss:+.4f}, the closest reachable)"
                ),
            }
        )
    if policy is not None and policy.left_region:
        ks = policy.left_region
        out.append(
            {
                "constraint": "forward",
                "step": ks[0],
                "steps": len(ks),
                "amount_soe": 0.0,
                "message": (
                    f"forward pass: {len(ks)} steps from step {ks[0]} left the solved region "
                    "and got the plant's fallback"
                ),
            }
        )
    return out
