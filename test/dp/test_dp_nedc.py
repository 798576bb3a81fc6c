"""Sim2 on NEDC with the default vehicle: against Sim3, the true model, the grid, the API."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from hev_em.analysis.lambda_search import find_lambda
from hev_em.cycles import load_cycle
from hev_em.dp import DpResult, build_stages, solve_dp
from hev_em.dp.backward import solve_backward
from hev_em.dp.grid import make_grid
from hev_em.dp.reference import reference_value
from hev_em.model.demand import DemandSeries
from hev_em.model.parallel_hybrid import ParallelHybrid
from hev_em.sim.plant import Plant
from hev_em.strategy.modes import ModeSet


@pytest.fixture(scope="module")
def dp(model: ParallelHybrid, nedc_demand: DemandSeries) -> DpResult:
    """The default Sim2: 0.005 % SOE grid, end SOE = SOE_ref, V kept in float64."""
    return solve_dp(model, nedc_demand, 5e-5, store="float64", keep_backward=True)


def test_against_sim3_corrected(
    model: ParallelHybrid, nedc_demand: DemandSeries, dp: DpResult
) -> None:
    """DP <= Sim3 corrected + 0.2 %, and Sim3 corrected - DP <= 1.5 % (issue 5)."""
    search = find_lambda(model, nedc_demand, model.vehicle.strategy.soe_ref)
    sim3 = search.run.fuel_corrected_g(search.lambda_gpj)
    assert dp.fuel_g <= sim3 * 1.002
    assert sim3 - dp.fuel_g <= 0.015 * sim3


def test_end_soe_is_the_reference(dp: DpResult, model: ParallelHybrid) -> None:
    de_soe = dp.grid.de_j / model.battery.e_cap_j
    assert 0.75 <= dp.soe_end < 0.75 + de_soe
    assert dp.soe_end == pytest.approx(0.75, abs=1e-12)  # NEDC: the last landings are exact


def test_forward_fuel_is_the_true_model(
    dp: DpResult, model: ParallelHybrid, nedc_demand: DemandSeries
) -> None:
    """Fuel and end SOE are those of the policy's commands re-run through a fresh plant."""
    run = dp.run
    plant = Plant(model, 0.75)
    for d, on, p_em in zip(nedc_demand.steps(), run["engine_on"], run["p_em_w"], strict=True):
        s = plant.step(d, bool(on), float(p_em))
        assert not s.fallback and not s.clamped
    assert plant.fuel_total_g == dp.fuel_g
    assert plant.e_s_j == dp.e_s_end_j
    # and the physical run costs what the backward pass promised
    assert dp.fuel_g == pytest.approx(dp.value_g, rel=1e-9)


def test_no_nan_anywhere(dp: DpResult) -> None:
    for name, sig in dp.run.signals.items():
        assert np.all(np.isfinite(sig)), name
    assert dp.backward is not None
    assert not np.any(np.isnan(dp.backward.rows))
    assert math.isfinite(dp.value_g)


def test_soe_stays_in_window(dp: DpResult, model: ParallelHybrid) -> None:
    soe = dp.soe
    assert soe.min() >= model.battery.soe_min - 1e-12
    assert soe.max() <= model.battery.soe_max + 1e-12


def test_grid_converges(model: ParallelHybrid, nedc_demand: DemandSeries, dp: DpResult) -> None:
    """0.005 % against 0.0025 %: less than 0.05 % apart (the bench prints the whole table)."""
    finer = solve_dp(model, nedc_demand, 2.5e-5)
    assert abs(finer.fuel_g - dp.fuel_g) < 5e-4 * dp.fuel_g


def test_at_least_never_costs_more(
    model: ParallelHybrid, nedc_demand: DemandSeries, dp: DpResult
) -> None:
    ge = solve_dp(model, nedc_demand, 1e-4, terminal="at_least")
    eq = solve_dp(model, nedc_demand, 1e-4)
    assert ge.value_g <= eq.value_g + 1e-9
    assert ge.soe_end >= 0.75 - 1e-12


def test_float32_storage_changes_nothing_visible(
    model: ParallelHybrid, nedc_demand: DemandSeries, dp: DpResult
) -> None:
    r32 = solve_dp(model, nedc_demand, 5e-5, store="float32")
    assert r32.value_g == pytest.approx(dp.value_g, rel=1e-12)  # the backward pass is float64
    assert r32.fuel_g == pytest.approx(dp.fuel_g, abs=1e-3)
    assert r32.soe_end == pytest.approx(dp.soe_end, abs=1e-6)


def test_without_engine_off_the_engine_always_runs(
    model: ParallelHybrid, nedc_demand: DemandSeries, dp: DpResult
) -> None:
    r = solve_dp(model, nedc_demand, 1e-3, modes=ModeSet(mo=False))
    assert np.all(r.run["engine_on"] == 1.0)
    assert r.fuel_g > dp.fuel_g


def test_run_and_files(dp: DpResult, tmp_path: Path) -> None:
    """to_run() gives the Run the CLI writes; result.json carries the DP's figures."""
    run = dp.to_run()
    assert run.strategy == "dp"
    s = dp.summary()
    for key in ("fuel_g", "soe_end", "grid", "wall_s", "dp_value_g", "terminal"):
        assert key in s
    assert s["grid"]["n_nodes"] == 10001
    assert s["grid"]["step_j"] == pytest.approx(100.0)
    run.write(tmp_path)
    data = json.loads((tmp_path / "result.json").read_text())
    assert data["fuel_g"] == pytest.approx(dp.fuel_g)
    lines = (tmp_path / "timeseries.csv").read_text().splitlines()
    assert len(lines) == nedc_steps() + 1
    assert "soe" in lines[0].split(",")


def nedc_steps() -> int:
    return load_cycle("nedc").n_steps


@pytest.mark.parametrize(("soe_res", "align"), [(1e-3, True), (2e-4, True), (5e-4, False)])
def test_structure_equals_brute_force(
    model: ParallelHybrid, nedc_demand: DemandSeries, soe_res: float, align: bool
) -> None:
    """Whole NEDC: sliding minima per fuel piece = trying every move on every node."""
    stages = build_stages(model, nedc_demand)
    bat = model.battery
    e_ref = 0.75 * bat.e_cap_j
    grid = make_grid(stages, bat.e_min_j, bat.e_max_j, e_ref, e_ref, soe_res * bat.e_cap_j, align)
    i0 = round(grid.position(0, e_ref))
    fast = solve_backward(stages, grid, i0).value_g
    assert fast == pytest.approx(reference_value(stages, grid, i0), rel=1e-12)
