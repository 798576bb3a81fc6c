"""The S-HEV over whole cycles: its single reduction, its e-line at every step, the DP.

Balances, energy books and charge sustaining on every car: test/topologies.
"""

from __future__ import annotations

import numpy as np
import pytest
from topologies.cases import CYCLES, car_demand, car_model, car_run

from hev_em.analysis.lambda_search import LambdaSearch, find_lambda
from hev_em.dp import solve_dp
from hev_em.model.demand import DemandSeries
from hev_em.model.params import VehicleParams
from hev_em.model.series_hybrid import SeriesHybrid
from hev_em.sim.simulate import simulate
from hev_em.strategy.factory import make_strategy


@pytest.fixture(scope="module")
def s_model() -> SeriesHybrid:
    m = car_model("s_hev")
    assert isinstance(m, SeriesHybrid)
    return m


@pytest.fixture(scope="module")
def s_vehicle(s_model: SeriesHybrid) -> VehicleParams:
    return s_model.vehicle


@pytest.fixture(scope="module")
def s_demands() -> dict[str, DemandSeries]:
    return {c: car_demand("s_hev", c) for c in CYCLES}


@pytest.fixture(scope="module")
def sim3(s_model: SeriesHybrid, s_demands: dict[str, DemandSeries]) -> dict[str, LambdaSearch]:
    soe_ref = s_model.vehicle.strategy.soe_ref
    return {c: find_lambda(s_model, d, soe_ref) for c, d in s_demands.items()}


@pytest.mark.parametrize("strategy", ["baseline", "ecms", "ecms-pi"])
def test_engine_runs_on_the_eline_fit_every_step(strategy: str, s_model: SeriesHybrid) -> None:
    """No clutch; the engine at P_m >= 0 within the generator, burning the e-line fit."""
    r = car_run("s_hev", "nedc", strategy)
    scale = 1e-9 * 1e5  # W: 1e-9 of the largest powers involved
    assert np.all(r["p_slip_w"] == 0.0)
    on = r["engine_on"] == 1
    assert np.all(r["p_m_w"][on] >= -scale)
    assert np.all(r["p_m_w"][on] <= s_model.p_gm_max_w + 1e-6)
    fit = np.array([s_model.fuel_rate_gps(float(p)) for p in r["p_m_w"][on]])
    np.testing.assert_allclose(r["fuel_rate_gps"][on], fit, rtol=1e-12)


@pytest.mark.parametrize("cycle", CYCLES)
def test_dp_is_the_benchmark_of_the_online_law(
    cycle: str,
    s_model: SeriesHybrid,
    s_demands: dict[str, DemandSeries],
    sim3: dict[str, LambdaSearch],
) -> None:
    d = s_demands[cycle]
    dp = solve_dp(s_model, d)
    s3 = sim3[cycle]
    lam = s3.lambda_gpj
    soe_ref = s_model.vehicle.strategy.soe_ref
    assert dp.soe_end == pytest.approx(soe_ref, abs=1e-4)
    assert dp.run.summary()["fallback_steps"] == 0 and dp.run.summary()["clamped_steps"] == 0
    dp_corr = dp.run.fuel_corrected_g(lam)
    s3_corr = s3.run.fuel_corrected_g(lam)
    # DP <= Sim3 (SOE-corrected) + 0.2 %: the law is near-optimal, the DP limited by its grid.
    assert dp_corr <= s3_corr * 1.002
    assert s3_corr <= dp_corr * 1.002  # and the law loses no more than that against DP
    base = simulate(s_model, d, make_strategy(s_model, "baseline")).fuel_g
    assert dp_corr < 0.85 * base
