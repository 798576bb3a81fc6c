"""DP against exhaustive enumeration of every decision sequence, same discretisation.

The discretised problem (hev_em.dp.backward): from node E at boundary k, a
decision (S, P_s) lands at E + P_s*dt, rounded down to the node below unless it
is on a node, and costs the fuel rate at P_s times dt (0 with the engine off).
The enumeration below knows nothing of pieces, windows or offsets: for each
node and engine state it lists every node that some P_s reaches with the
least fuel to reach it (fuel is nondecreasing in P_s, so that is the fuel at
the lowest such P_s), then walks every sequence of such decisions.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pytest

from hev_em.cycles import Cycle, load_cycle
from hev_em.dp import DpInfeasibleError, Stage, solve_dp
from hev_em.dp.backward import solve_backward
from hev_em.dp.engine_dp import solve_backward_engine
from hev_em.dp.grid import Grid, make_grid
from hev_em.model.demand import demand_series
from hev_em.model.engine_state import EngineState, StartRules
from hev_em.model.paper import paper_vehicle
from hev_em.model.parallel_hybrid import ParallelHybrid
from hev_em.model.params import load_vehicle
from hev_em.share import default_vehicle_path
from hev_em.strategy.ecms import EcmsLaw

#: A landing this close below a node counts as on it (the DP snaps at 1e-7 steps).
LAND_TOL_STEPS = 1e-6

#: Enumeration budget: decision sequences alive at any stage.
MAX_PATHS = 3_000_000

#: A decision: (cost g, next node, engine on).
Option = tuple[float, int, bool]
#: options(k, i, e_s_j) -> every decision from node i at boundary k.
OptionsFn = Callable[[int, int, float], list[Option]]


def cells(
    grid: Grid, k1: int, e_s_j: float, dt: float, p_lo: float, p_hi: float
) -> list[tuple[int, float]]:
    """(node j, lowest P_s) for every node of boundary k1 that some landing
    E_s + P_s*dt, P_s in [p_lo, p_hi], rounds down to."""
    out = []
    tol = LAND_TOL_STEPS * grid.de_j
    for j in range(grid.n_nodes):
        e_j = float(grid.energy_j(k1, j))
        if e_j > grid.e_max_j + tol or e_j < grid.e_min_j - tol:
            continue  # not a node inside the SOE window
        lo_j = (e_j - tol - e_s_j) / dt  # the cell of node j: [E_j, E_{j+1}) up to tol
        hi_j = (float(grid.energy_j(k1, j + 1)) - tol - e_s_j) / dt
        p_first = max(p_lo, lo_j)
        if p_first <= p_hi and p_first < hi_j:  # the exact node, or the bound above it
            out.append((j, min(p_hi, max(p_lo, (e_j - e_s_j) / dt))))
    return out


def enumerate_optimum(
    grid: Grid,
    n_steps: int,
    i0: int,
    terminal_ok: Callable[[int], bool],
    options: OptionsFn,
    rules: StartRules | None = None,
    dts: Sequence[float] = (),
) -> float:
    """Least total cost over all decision sequences from node i0 (inf if none is feasible).

    With `rules` every sequence also carries the engine's state in seconds, as the plant
    does (hev_em.model.engine_state): a switch inside a minimum time is not a decision, and
    a start costs start_fuel_g (dts: the step lengths)."""
    cost = np.zeros(1)
    node = np.array([i0])
    engine = [StartRules().initial() if rules is None else rules.initial()]
    for k in range(n_steps):
        new_cost: list[float] = []
        new_node: list[int] = []
        new_engine: list[EngineState] = []
        table = {
            int(i): options(k, int(i), float(grid.energy_j(k, int(i)))) for i in np.unique(node)
        }
        for c, i, s in zip(cost.tolist(), node.tolist(), engine, strict=True):
            for oc, j, on in table[i]:
                if rules is not None:
                    if not rules.allowed(s, on):
                        continue
                    oc += rules.start_fuel_of(s, on)
                    new_engine.append(rules.advance(s, on, dts[k]))
                else:
                    new_engine.append(s)
                new_cost.append(c + oc)
                new_node.append(j)
        if not new_cost:
            return math.inf
        if len(new_cost) > MAX_PATHS:
            raise AssertionError("enumeration too large for this test case")
        cost, node, engine = np.array(new_cost), np.array(new_node), new_engine
    ok = np.array([terminal_ok(int(j)) for j in node])
    return float(np.min(cost[ok])) if ok.any() else math.inf


def stage_options(grid: Grid, stages: list[Stage]) -> OptionsFn:
    """Decisions of synthetic stages, evaluated point by point (np.interp on the breakpoints)."""

    def options(k: int, i: int, e_s_j: float) -> list[Option]:
        st = stages[k]
        out: list[Option] = []
        if st.on_p_s_w is not None and st.on_fuel_gps is not None:
            p, f = st.on_p_s_w, st.on_fuel_gps
            for j, p_first in cells(grid, k + 1, e_s_j, st.dt_s, float(p[0]), float(p[-1])):
                out.append((float(np.interp(p_first, p, f)) * st.dt_s, j, True))
        if st.off_p_s_w is not None:
            lo, hi = st.off_p_s_w
            for j, _ in cells(grid, k + 1, e_s_j, st.dt_s, lo, hi):
                out.append((0.0, j, False))
        return out

    return options


def random_stage(rng: np.random.Generator, de_j: float) -> Stage:
    """A random stage: convex nondecreasing PWL fuel, MO point or R interval or none."""
    dt = float(rng.choice([1.0, 1.0, 2.0]))
    scale = de_j / dt  # power of one grid step per step
    on_p = on_f = None
    if rng.random() < 0.9:
        lo = rng.uniform(-2.6, 0.3) * scale
        width = rng.choice([0.0, rng.uniform(0.05, 0.9)] + 3 * [rng.uniform(1.0, 4.0)]) * scale
        kinks = np.sort(rng.uniform(lo, lo + width, size=int(rng.integers(0, 4))))
        p = np.unique(np.concatenate([[lo], kinks, [lo + width]]))
        p = p[np.concatenate([[True], np.diff(p) > 1e-3 * scale])]
        slopes = np.sort(rng.uniform(0.0, 2.0, size=p.size - 1)) / scale
        f = rng.uniform(0.0, 1.0) + np.concatenate([[0.0], np.cumsum(slopes * np.diff(p))])
        on_p, on_f = p, f
    off = None
    r = rng.random()
    if r < 0.4:
        x = rng.uniform(-2.2, 0.3) * scale
        off = (x, x)
    elif r < 0.7:
        x = rng.uniform(-1.5, 1.0) * scale
        off = (x, x + rng.uniform(0.0, 2.5) * scale)
    if on_p is None and off is None:
        x = rng.uniform(-1.0, 0.0) * scale
        off = (x, x)
    return Stage(dt, on_p, on_f, off)


@dataclass(frozen=True)
class Problem:
    stages: list[Stage]
    grid: Grid
    i0: int
    at_least: bool


def random_problem(seed: int) -> Problem:
    """3-5 nodes, up to 12 steps, random stages, offsets on or off, both end constraints."""
    rng = np.random.default_rng(seed)
    n_nodes = int(rng.integers(3, 6))
    n_steps = int(rng.integers(1, {3: 13, 4: 10, 5: 8}[n_nodes]))
    de = float(rng.choice([1.0, 250.0]))
    e_min, e_max = 1000.0 * de, (1000.0 + n_nodes - 1) * de
    e_ref = e_min + float(rng.integers(0, n_nodes)) * de
    e0 = e_min + float(rng.integers(0, n_nodes)) * de
    if rng.random() < 0.3:  # an initial state between nodes of the reference's grid
        e0 = min(e_max, e0 + rng.uniform(0.1, 0.9) * de)
    stages = [random_stage(rng, de) for _ in range(n_steps)]
    at_least = bool(rng.random() < 0.3)
    grid = make_grid(stages, e_min, e_max, e_ref, e0, de, align=bool(rng.random() < 0.8))
    i0 = round(grid.position(0, e0))
    assert abs(float(grid.energy_j(0, i0)) - e0) < 1e-9 * de
    return Problem(stages, grid, i0, at_least)


def end_window(grid: Grid, n_steps: int, at_least: bool) -> Callable[[int], bool]:
    """Is node j of the last boundary inside the end constraint: SOE_ref's node, or (at_least)
    any node from it up to the top of the SOE window."""
    if at_least:
        top = grid.n_valid(n_steps)
        return lambda j: grid.i_ref <= j < top
    return lambda j: j == grid.i_ref


SEEDS = range(200)


@pytest.mark.parametrize("seed", SEEDS)
def test_random_problems_equal_enumeration(seed: int) -> None:
    pb = random_problem(seed)
    grid, n_steps = pb.grid, len(pb.stages)
    ok = end_window(grid, n_steps, pb.at_least)
    best = enumerate_optimum(grid, n_steps, pb.i0, ok, stage_options(grid, pb.stages))
    if not math.isfinite(best):
        with pytest.raises(DpInfeasibleError):
            solve_backward(pb.stages, grid, pb.i0, pb.at_least)
        return
    bw = solve_backward(pb.stages, grid, pb.i0, pb.at_least)
    assert bw.value_g == pytest.approx(best, rel=1e-9, abs=1e-9)
    assert not np.any(np.isnan(bw.rows))


def random_rules(seed: int) -> StartRules:
    """Start fuel and minimum times of a few steps (0 among them), for the engine-state DP."""
    rng = np.random.default_rng(10_000 + seed)
    return StartRules(
        float(rng.choice([0.0, 0.3, 2.0])),
        float(rng.choice([0.0, 1.0, 2.0, 3.0])),
        float(rng.choice([0.0, 1.0, 2.0, 4.0])),
    )


@pytest.mark.parametrize("seed", SEEDS)
def test_random_problems_with_starts_equal_enumeration(seed: int) -> None:
    """The engine-state DP (dp/engine_dp.py) against sequences that carry the plant's engine
    state in seconds: start fuel in the cost, minimum times as constraints."""
    pb = random_problem(seed)
    rules = random_rules(seed)
    grid, n_steps = pb.grid, len(pb.stages)
    ok = end_window(grid, n_steps, pb.at_least)
    dts = [st.dt_s for st in pb.stages]
    opts = stage_options(grid, pb.stages)
    best = enumerate_optimum(grid, n_steps, pb.i0, ok, opts, rules, dts)
    if not math.isfinite(best):
        with pytest.raises(DpInfeasibleError):
            solve_backward_engine(pb.stages, grid, pb.i0, rules, pb.at_least)
        return
    bw = solve_backward_engine(pb.stages, grid, pb.i0, rules, pb.at_least)
    assert bw.value_g == pytest.approx(best, rel=1e-9, abs=1e-9)
    assert not np.any(np.isnan(bw.rows))


def test_starts_matter_in_enough_random_problems() -> None:
    """The start family must exercise the rules: in many feasible problems they change the
    optimum (more fuel), not only the infeasibility path."""
    changed = 0
    for seed in SEEDS:
        pb = random_problem(seed)
        try:
            free = solve_backward(pb.stages, pb.grid, pb.i0, pb.at_least).value_g
            rules = random_rules(seed)
            cost = solve_backward_engine(pb.stages, pb.grid, pb.i0, rules, pb.at_least).value_g
        except DpInfeasibleError:
            continue
        changed += cost > free + 1e-9
    assert changed >= 0.2 * len(SEEDS)


def test_enough_random_problems_are_feasible() -> None:
    """The random family must exercise the DP, not only its infeasibility path."""
    feasible = 0
    for seed in SEEDS:
        pb = random_problem(seed)
        try:
            solve_backward(pb.stages, pb.grid, pb.i0, pb.at_least)
            feasible += 1
        except DpInfeasibleError:
            pass
    assert feasible >= 0.4 * len(SEEDS)


def _short_cycle(start: int, n_steps: int) -> Cycle:
    nedc = load_cycle("nedc")
    sl = slice(start, start + n_steps + 1)
    gear = None if nedc.gear is None else nedc.gear[sl]
    return Cycle(
        f"nedc[{start}:+{n_steps}]",
        np.arange(n_steps + 1, dtype=float),
        nedc.speed_mps[sl],
        nedc.grade[sl],
        gear,
    )


@pytest.mark.parametrize("starts", [False, True], ids=["paper", "starts"])
@pytest.mark.parametrize(
    ("start", "n_steps", "soe_res", "soe0", "soe_ref", "terminal"),
    [
        (0, 8, 2e-3, None, None, "equal"),  # idling: MO point or engine on
        (12, 8, 2e-3, None, None, "equal"),  # launch and acceleration
        (84, 8, 2e-3, None, None, "at_least"),  # braking in gear: R intervals, zero fuel
        (86, 8, 2e-3, None, 0.751, "equal"),  # braking with an end above the start
        (45, 8, 3e-3, 0.4015, 0.4, "equal"),  # the SOE window binds
        (800, 7, 2e-3, 0.899, 0.9, "at_least"),  # extra-urban, at the top of the window
        (1150, 8, 2e-3, None, 0.749, "equal"),  # the final deceleration
    ],
)
def test_real_model_equals_enumeration(
    start: int,
    n_steps: int,
    soe_res: float,
    soe0: float | None,
    soe_ref: float | None,
    terminal: str,
    starts: bool,
) -> None:
    """Tiny cycles with the real model; the enumeration asks the model itself at every node.
    starts: the vehicle file's start fuel and minimum times (else the paper's free starts)."""
    vehicle = load_vehicle(default_vehicle_path())
    vehicle = vehicle if starts else paper_vehicle(vehicle)
    model = ParallelHybrid(vehicle)
    law = EcmsLaw(model)
    demand = demand_series(vehicle, _short_cycle(start, n_steps))
    steps = demand.steps()
    res = solve_dp(
        model,
        demand,
        soe_res,
        soe0=soe0,
        soe_ref=soe_ref,
        terminal=terminal,  # type: ignore[arg-type]
        store="float64",
    )
    grid = res.grid

    def options(k: int, i: int, e_s_j: float) -> list[Option]:
        d = steps[k]
        out: list[Option] = []
        on = law.engine_on_interval_w(d, e_s_j)  # true bounds at this E_s, SOE window included
        if on is not None:
            for j, p in cells(grid, k + 1, e_s_j, d.dt_s, on[0], on[1]):
                out.append((law.engine_on_cost(d, p, 0.0)[1] * d.dt_s, j, True))
        em = model.feasible_p_em_w(d, e_s_j, engine_on=False)
        if em is not None:
            lo = model.p_s_from_p_em(em[0], d.p_l_w)
            hi = model.p_s_from_p_em(em[1], d.p_l_w)
            for j, _ in cells(grid, k + 1, e_s_j, d.dt_s, lo, hi):
                out.append((0.0, j, False))
        return out

    e0 = res.run.e_s0_j
    i0 = round(grid.position(0, e0))
    ok = end_window(grid, n_steps, terminal != "equal")
    rules = StartRules.of(vehicle.engine) if starts else None
    best = enumerate_optimum(grid, n_steps, i0, ok, options, rules, list(demand.dt_s))
    assert math.isfinite(best)
    assert res.value_g == pytest.approx(best, rel=1e-9, abs=1e-9)
    # the physical run of the policy costs what the DP said (its landings are on nodes here)
    assert res.fuel_g == pytest.approx(best, rel=1e-9, abs=1e-9)
