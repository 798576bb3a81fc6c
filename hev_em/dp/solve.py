"""Sim2: the dynamic-programming benchmark over a whole cycle.

Same model, bounds and SOE window as the online law. The end constraint is
SOE(t_e) = SOE_ref (or >= SOE_ref). The DP solves the discretised problem
(hev_em.dp.backward) and then replays its policy from the true state through
the plant (hev_em.dp.forward), so the fuel and end SOE it reports are those of
the true model.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from hev_em.dp.backward import DpInfeasibleError
from hev_em.dp.engine_dp import solve_with_policy
from hev_em.dp.forward import DpPolicy
from hev_em.dp.grid import make_grid
from hev_em.dp.relax import solve_relaxed
from hev_em.dp.result import (
    DEFAULT_SOE_RES,
    DpResult,
    Store,
    Terminal,
    progress_bar,
    show_progress,
    start_and_reference,
    value_dtype,
    wall_parts,
)
from hev_em.dp.stages import Stage, build_stages
from hev_em.model.demand import DemandSeries
from hev_em.model.topology import Topology
from hev_em.sim.run import Run
from hev_em.sim.simulate import simulate
from hev_em.strategy.modes import ModeSet


def solve_dp(
    model: Topology,
    demand: DemandSeries,
    soe_res: float = DEFAULT_SOE_RES,
    *,
    soe0: float | None = None,
    soe_ref: float | None = None,
    terminal: Terminal = "equal",
    modes: ModeSet | None = None,
    store: Store = "auto",
    progress: bool | None = None,
    keep_backward: bool = False,
    relax: bool = False,
) -> DpResult:
    """Optimal fuel over `demand` with E_s on a grid of soe_res * E_cap (module doc).

    soe0 and soe_ref default to the vehicle's battery.soe0 and strategy.soe_ref.
    Raises DpInfeasibleError when no decision sequence meets the constraints, unless
    relax: then a step beyond the drive train is served as the plant serves it, and an
    unreachable end or SOE window is relaxed (hev_em.dp.relax); the result's
    `violations` say what the returned run breaks, where and by how much.
    """
    if relax:
        return solve_relaxed(
            model,
            demand,
            soe_res,
            soe0=soe0,
            soe_ref=soe_ref,
            terminal=terminal,
            modes=modes,
            store=store,
            progress=progress,
        )
    if terminal not in ("equal", "at_least"):
        raise ValueError(f"terminal must be 'equal' or 'at_least', got {terminal!r}")
    if not 0.0 < soe_res < 1.0:
        raise ValueError(f"soe_res must lie in (0, 1), got {soe_res}")
    t_start = time.perf_counter()
    bat = model.battery
    soe0, soe_ref = start_and_reference(model, soe0, soe_ref)
    stages = build_stages(model, demand, modes)
    t_stages = time.perf_counter()
    e0 = soe0 * bat.e_cap_j
    grid = make_grid(
        stages, bat.e_min_j, bat.e_max_j, soe_ref * bat.e_cap_j, e0, soe_res * bat.e_cap_j
    )
    i0 = round(grid.position(0, e0))
    n = len(stages)
    size = (n + 1) * grid.n_nodes
    show = show_progress(size, progress)
    with progress_bar(2 * n, show, f"DP {demand.cycle_name}") as tick:
        bw, policy = solve_with_policy(
            model, stages, grid, i0, terminal == "at_least", _dtype(store), modes, tick
        )
        t_back = time.perf_counter()
        run = _forward_run(model, demand, policy, e0)
    t_end = time.perf_counter()
    wall = wall_parts(t_start, t_stages, t_back, t_end)
    return DpResult(run, bw.value_g, grid, soe_res, terminal, wall, bw if keep_backward else None)


def _dtype(store: Store) -> Callable[[int], type[np.floating]]:
    """The value function's float type for a number of values (result.value_dtype)."""
    return lambda size: value_dtype(store, size)


def _forward_run(model: Topology, demand: DemandSeries, policy: DpPolicy, e0: float) -> Run:

    return simulate(model, demand, policy, soe0=e0 / model.battery.e_cap_j)


__all__ = [
    "DEFAULT_SOE_RES",
    "DpInfeasibleError",
    "DpResult",
    "Stage",
    "solve_dp",
]
