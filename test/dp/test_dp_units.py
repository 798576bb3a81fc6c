"""Pieces of the DP: window minima, stages against the model, the grid, clear errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from dp.compiled_stage import compiled_rows
from hypothesis import given, settings
from hypothesis import strategies as st

import hev_em
from hev_em.cycles import Cycle, load_cycle
from hev_em.dp import DpInfeasibleError, Stage, build_stages, solve_dp
from hev_em.dp.backward import Moves, solve_backward, stage_moves
from hev_em.dp.grid import make_grid
from hev_em.model.demand import demand_series
from hev_em.model.parallel_hybrid import ParallelHybrid
from hev_em.strategy.ecms import EcmsLaw


def window_min(x: np.ndarray, w: int) -> np.ndarray:
    """min(x[r : r + w]) for every r, by the pass's stage code: an engine-off window of w
    moves (van Herk-Gil-Werman from 8 moves, doubling below, a shifted copy for one)."""
    vpad = np.full((1, x.size + 2 * w), math.inf)
    vpad[0, w : w + x.size] = x
    ramp = np.arange(vpad.shape[1], dtype=np.float64)
    return compiled_rows(vpad, 0, 1, w, 0, x.size - w, Moves((), None, (0, w - 1)), ramp)[0]


@given(
    st.lists(
        st.one_of(st.floats(-1e3, 1e3, allow_nan=False), st.just(math.inf)),
        min_size=1,
        max_size=80,
    ),
    st.integers(1, 80),
)
@settings(max_examples=300, deadline=None)
def test_window_min_is_brute_force(values: list[float], w: int) -> None:
    x = np.array(values)
    w = min(w, x.size)
    expect = np.array([x[r : r + w].min() for r in range(x.size - w + 1)])
    assert np.array_equal(window_min(x, w), expect)


def test_stage_fuel_is_the_model_fuel(model: ParallelHybrid) -> None:
    """The S = 1 fuel is exactly linear between the law's candidates (so the DP is exact)."""
    law = EcmsLaw(model)
    demand = demand_series(model.vehicle, load_cycle("nedc"))
    steps = demand.steps()
    stages = build_stages(model, demand)
    rng = np.random.default_rng(0)
    for k in range(0, len(steps), 7):
        s, d = stages[k], steps[k]
        assert s.on_p_s_w is not None
        p = rng.uniform(s.on_p_s_w[0], s.on_p_s_w[-1], size=25)
        exact = np.array([law.engine_on_cost(d, float(x), 0.0)[1] for x in p])
        np.testing.assert_allclose(s.on_fuel_at(p), exact, rtol=1e-12, atol=1e-12)


def test_stage_off_matches_the_model(model: ParallelHybrid) -> None:
    """S = 0: one P_s when propelling (MO), an interval when braking in gear (R)."""
    demand = demand_series(model.vehicle, load_cycle("nedc"))
    stages = build_stages(model, demand)
    for d, s in zip(demand.steps(), stages, strict=True):
        e_mid = 0.5 * (model.battery.e_min_j + model.battery.e_max_j)
        em = model.feasible_p_em_w(d, e_mid, engine_on=False)
        if em is None:
            assert s.off_p_s_w is None
            continue
        assert s.off_p_s_w is not None
        lo, hi = s.off_p_s_w
        assert lo == model.p_s_from_p_em(em[0], d.p_l_w)
        assert hi == pytest.approx(model.p_s_from_p_em(em[1], d.p_l_w), abs=1e-9)
        if d.p_d_w >= 0.0 or d.gear == 0:
            assert lo == hi


def test_aligned_grid_puts_engine_off_landings_on_nodes(model: ParallelHybrid) -> None:
    demand = demand_series(model.vehicle, load_cycle("nedc"))
    stages = build_stages(model, demand)
    bat = model.battery
    e_ref = 0.75 * bat.e_cap_j
    grid = make_grid(stages, bat.e_min_j, bat.e_max_j, e_ref, e_ref, 100.0)
    assert grid.offset[0] == 0.0 and grid.offset[-1] == 0.0
    assert np.all((grid.offset >= 0.0) & (grid.offset < 1.0))
    for k, s in enumerate(stages):
        mv = stage_moves(s, float(grid.offset[k + 1] - grid.offset[k]), grid.de_j)
        if s.off_p_s_w is None:
            assert mv.off_window is None
            continue
        # the MO point, or the full-regen end of R, moves by a whole number of steps
        t = s.off_p_s_w[1] * s.dt_s / grid.de_j - (grid.offset[k + 1] - grid.offset[k])
        assert abs(t - round(t)) < 1e-6


def test_infeasible_initial_soe(model: ParallelHybrid) -> None:
    demand = demand_series(model.vehicle, load_cycle("nedc"))
    with pytest.raises(DpInfeasibleError, match="soe0"):
        solve_dp(model, demand, 1e-3, soe0=0.3)
    with pytest.raises(DpInfeasibleError, match="soe_ref"):
        solve_dp(model, demand, 1e-3, soe_ref=0.95)


def _idle_cycle(n_steps: int) -> Cycle:
    t = np.arange(n_steps + 1, dtype=float)
    return Cycle("idle", t, np.zeros_like(t), np.zeros_like(t))


def test_unreachable_end_constraint(model: ParallelHybrid) -> None:
    """Three seconds cannot charge 5 % of 2 MJ: a clear error, not inf or a huge number."""
    demand = demand_series(model.vehicle, _idle_cycle(3))
    with pytest.raises(DpInfeasibleError, match="end constraint"):
        solve_dp(model, demand, 1e-3, soe_ref=0.8)


def test_stage_with_no_decision() -> None:
    stages = [
        Stage(1.0, np.array([-1.0, 1.0]), np.array([0.0, 1.0]), None),
        Stage(1.0, None, None, None),
    ]
    grid = make_grid(stages, 0.0, 10.0, 5.0, 5.0, 1.0)
    with pytest.raises(DpInfeasibleError, match="step 1"):
        solve_backward(stages, grid, round(grid.position(0, 5.0)))


def test_demand_beyond_the_drive_train(model: ParallelHybrid) -> None:
    """A slope no engine climbs: neither engine state is feasible at that step."""
    t = np.arange(6, dtype=float)
    cyc = Cycle("wall", t, np.full(6, 25.0), np.full(6, 0.6), np.full(6, 5))
    demand = demand_series(model.vehicle, cyc)
    with pytest.raises(DpInfeasibleError, match="step 0"):
        solve_dp(model, demand, 1e-3)


def test_bad_arguments(model: ParallelHybrid) -> None:
    demand = demand_series(model.vehicle, _idle_cycle(3))
    with pytest.raises(ValueError, match="terminal"):
        solve_dp(model, demand, 1e-3, terminal="below")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="soe_res"):
        solve_dp(model, demand, 0.0)


def test_stage_validation() -> None:
    with pytest.raises(ValueError, match="convex"):
        Stage(1.0, np.array([0.0, 1.0, 2.0]), np.array([0.0, 2.0, 2.5]), None)
    with pytest.raises(ValueError, match="decrease"):
        Stage(1.0, np.array([0.0, 1.0]), np.array([1.0, 0.5]), None)
    with pytest.raises(ValueError, match="interval"):
        Stage(1.0, None, None, (1.0, 0.0))


def test_idle_cycle_uses_the_cheapest_mix(model: ParallelHybrid) -> None:
    """Idling and back to SOE_ref: engine off drains P_L, engine on recharges it."""
    r = hev_em.solve_dp(model.vehicle, _idle_cycle(60), 1e-4, progress=True)
    assert r.soe_end == pytest.approx(0.75, abs=1e-12)
    assert 0.0 < r.fuel_g < 60 * 0.141  # cheaper than idling with the engine on throughout
    assert r.run["engine_on"].sum() < 60
