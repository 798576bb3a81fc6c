"""The S-HEV over whole cycles: power balances, energy books, charge sustaining, DP."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hev_em.analysis.lambda_search import LambdaSearch, find_lambda
from hev_em.cycles import load_cycle
from hev_em.dp import solve_dp
from hev_em.model.demand import DemandSeries, demand_series
from hev_em.model.factory import make_topology
from hev_em.model.params import VehicleParams, load_vehicle
from hev_em.model.series_hybrid import SeriesHybrid
from hev_em.sim.run import Run
from hev_em.sim.simulate import simulate
from hev_em.strategy.factory import make_strategy

CYCLES = ("nedc", "wltc3b", "ftp75")
#: Charge-sustaining band of the PI lambda (71): |SOE(t_e) - SOE_ref| <= 2 % SOE.
CS_BAND = 0.02


@pytest.fixture(scope="module")
def s_vehicle() -> VehicleParams:
    return load_vehicle(Path(__file__).resolve().parents[2] / "config" / "s_hev.yaml")


@pytest.fixture(scope="module")
def s_model(s_vehicle: VehicleParams) -> SeriesHybrid:
    m = make_topology(s_vehicle)
    assert isinstance(m, SeriesHybrid)
    return m


@pytest.fixture(scope="module")
def s_demands(s_vehicle: VehicleParams) -> dict[str, DemandSeries]:
    return {c: demand_series(s_vehicle, load_cycle(c)) for c in CYCLES}


@pytest.fixture(scope="module")
def sim3(s_model: SeriesHybrid, s_demands: dict[str, DemandSeries]) -> dict[str, LambdaSearch]:
    soe_ref = s_model.vehicle.strategy.soe_ref
    return {c: find_lambda(s_model, d, soe_ref) for c, d in s_demands.items()}


@pytest.fixture(scope="module", params=["baseline", "ecms", "ecms-pi"])
def nedc_run(
    request: pytest.FixtureRequest, s_model: SeriesHybrid, s_demands: dict[str, DemandSeries]
) -> Run:
    lam = 7.6e-5 if request.param == "ecms" else None
    return simulate(s_model, s_demands["nedc"], make_strategy(s_model, request.param, lam))


def test_single_reduction_ignores_the_gear_schedule(
    s_vehicle: VehicleParams, s_demands: dict[str, DemandSeries]
) -> None:
    d = s_demands["nedc"]  # NEDC brings its own gear schedule; eq. (11) has no gears
    moving = d.speed_mps > 0.0
    assert np.all(d.gear[moving] == 1) and np.all(d.gear[~moving] == 0)
    ch, tr = s_vehicle.chassis, s_vehicle.transmission
    np.testing.assert_allclose(d.omega_d_radps, tr.final_drive / ch.wheel_radius_m * d.speed_mps)
    np.testing.assert_allclose(d.tau_d_nm * d.omega_d_radps, d.p_d_w, rtol=1e-12, atol=1e-9)


def test_power_balances_hold_every_step(
    nedc_run: Run, s_model: SeriesHybrid, s_demands: dict[str, DemandSeries]
) -> None:
    r, d = nedc_run, s_demands["nedc"]
    scale = 1e-9 * 1e5  # W: 1e-9 of the largest powers involved
    # The P-HEV book for every topology: P_m = P_d + P_em + P_brake (+ P_slip = 0).
    resid = r["p_m_w"] - (r["p_d_w"] + r["p_em_w"] + r["p_brake_w"] + r["p_slip_w"])
    assert np.max(np.abs(resid)) < scale
    assert np.all(r["p_slip_w"] == 0.0)
    # eq. (27): P_e + P_g = P_b + P_L (p_e_w is the electric power of both machines).
    assert np.max(np.abs(r["p_e_w"] - (r["p_b_w"] + d.p_l_w))) < scale
    # eq. (24): P_s from P_b; machines and battery only lose, brakes only dissipate.
    b = s_model.battery
    p_s = np.array([b.internal_from_terminal(float(x)) for x in r["p_b_w"]])
    assert np.max(np.abs(p_s - r["p_s_w"])) < scale
    assert np.all(r["p_em_w"] - r["p_e_w"] >= -scale)
    assert np.all(r["p_b_w"] - r["p_s_w"] >= -scale)
    assert np.min(r["p_brake_w"]) > -scale
    # Engine off: no fuel, no engine power; on: the e-line fit's fuel at P_m >= 0.
    off = r["engine_on"] == 0
    assert np.all(r["fuel_rate_gps"][off] == 0.0) and np.all(r["p_m_w"][off] == 0.0)
    on = ~off
    assert np.all(r["p_m_w"][on] >= -scale)
    assert np.all(r["p_m_w"][on] <= s_model.p_gm_max_w + 1e-6)
    fit = np.array([s_model.fuel_rate_gps(float(p)) for p in r["p_m_w"][on]])
    np.testing.assert_allclose(r["fuel_rate_gps"][on], fit, rtol=1e-12)
    # eq. (25): E_s integrates P_s.
    e = r.e_s0_j + np.cumsum(r["p_s_w"] * r.dt_s())
    assert np.max(np.abs(e - r["e_s_j"])) <= 1e-9 * r.e_cap_j
    # The SOE window and the battery limits (40) hold.
    assert np.all(r["soe"] >= b.soe_min - 1e-12) and np.all(r["soe"] <= b.soe_max + 1e-12)
    assert np.all(np.abs(r["p_b_w"]) <= b.p_b_max_w + 1e-6)
    s = r.summary()
    assert s["fallback_steps"] == 0 and s["clamped_steps"] == 0


def test_energy_books_close(
    nedc_run: Run, s_vehicle: VehicleParams, s_demands: dict[str, DemandSeries]
) -> None:
    r, d = nedc_run, s_demands["nedc"]
    dt = r.dt_s()
    ch = s_vehicle.chassis
    cyc = load_cycle("nedc")
    ke = 0.5 * ch.mass_kg * (cyc.speed_mps[-1] ** 2 - cyc.speed_mps[0] ** 2)
    aero = np.sum(0.5 * ch.rho_air_kgpm3 * ch.cd_a_m2 * d.speed_mps**3 * dt)
    roll = np.sum(
        np.where(d.speed_mps > 0, ch.mass_kg * ch.g_mps2 * ch.c_r, 0.0) * d.speed_mps * dt
    )
    road = np.sum(r["p_d_w"] * dt)
    assert road == pytest.approx(ke + aero + roll, rel=1e-9)
    engine = np.sum(r["p_m_w"] * dt)
    brakes = np.sum(r["p_brake_w"] * dt)
    mg_loss = np.sum((r["p_em_w"] - r["p_e_w"]) * dt)  # generator and traction motor
    bat_loss = np.sum((r["p_b_w"] - r["p_s_w"]) * dt)
    aux = np.sum(d.p_l_w * dt)
    stored = r.e_s_end_j - r.e_s0_j
    # Engine work = road + brakes + machine losses + battery losses + auxiliaries + storage.
    assert engine == pytest.approx(road + brakes + mg_loss + bat_loss + aux + stored, rel=1e-9)


def test_baseline_is_battery_idle_and_in_a_plausible_band(
    s_model: SeriesHybrid, s_demands: dict[str, DemandSeries]
) -> None:
    s = simulate(s_model, s_demands["nedc"], make_strategy(s_model, "baseline")).summary()
    assert s["soe_end"] == pytest.approx(0.6, abs=1e-12) and s["time_per_mode_s"]["BL"] == 1180.0
    assert 4.5 <= s["fuel_l_per_100km"] <= 7.0  # engine always on, no recovery: 1.5 L class


@pytest.mark.parametrize("cycle", CYCLES)
def test_pi_lambda_is_charge_sustaining(
    cycle: str, s_model: SeriesHybrid, s_demands: dict[str, DemandSeries]
) -> None:
    r = simulate(s_model, s_demands[cycle], make_strategy(s_model, "ecms-pi"))
    s = r.summary()
    soe_ref = s_model.vehicle.strategy.soe_ref
    assert abs(s["soe_end"] - soe_ref) <= CS_BAND, s["soe_end"]
    assert np.max(np.abs(r["soe"] - soe_ref)) <= 0.05  # it wanders, but stays near SOE_ref
    assert s["fallback_steps"] == 0 and s["clamped_steps"] == 0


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
