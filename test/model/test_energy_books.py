"""Power balances at every step and the energy books of whole cycles."""

from __future__ import annotations

import numpy as np
import pytest

from hev_em.cycles import load_cycle
from hev_em.model.demand import DemandSeries, demand_series
from hev_em.model.parallel_hybrid import ParallelHybrid
from hev_em.model.params import VehicleParams
from hev_em.sim.run import Run
from hev_em.sim.simulate import simulate
from hev_em.strategy.factory import make_strategy


@pytest.fixture(scope="module", params=["baseline", "ecms", "ecms-pi"])
def nedc_run(
    request: pytest.FixtureRequest, model: ParallelHybrid, nedc_demand: DemandSeries
) -> Run:
    lam = 7.76e-5 if request.param == "ecms" else None
    return simulate(model, nedc_demand, make_strategy(model, request.param, lam))


def test_power_balances_hold_every_step(
    nedc_run: Run, model: ParallelHybrid, nedc_demand: DemandSeries
) -> None:
    r = nedc_run
    scale = 1e-9 * 1e5  # W: 1e-9 of the largest powers involved
    # eq. (14) with brakes and clutch slip: P_m = P_d + P_em + P_brake + P_slip
    resid = r["p_m_w"] - (r["p_d_w"] + r["p_em_w"] + r["p_brake_w"] + r["p_slip_w"])
    assert np.max(np.abs(resid)) < scale
    # eq. (28): P_e = P_b + P_L
    assert np.max(np.abs(r["p_e_w"] - (r["p_b_w"] + nedc_demand.p_l_w))) < scale
    # Brakes and clutch only dissipate; MG and battery only lose.
    assert np.min(r["p_brake_w"]) > -scale and np.min(r["p_slip_w"]) >= 0.0
    assert np.all(r["p_em_w"] - r["p_e_w"] >= -scale)
    assert np.all(r["p_b_w"] - r["p_s_w"] >= -scale)
    # Engine off means no fuel and no engine power.
    off = r["engine_on"] == 0
    assert np.all(r["fuel_rate_gps"][off] == 0.0) and np.all(r["p_m_w"][off] == 0.0)
    # eq. (25): E_s integrates P_s
    e = r.e_s0_j + np.cumsum(r["p_s_w"] * r.dt_s())
    assert np.max(np.abs(e - r["e_s_j"])) <= 1e-9 * r.e_cap_j
    # The SOE window and the bounds (38)-(40) hold.
    b = model.battery
    assert np.all(r["soe"] >= b.soe_min - 1e-12) and np.all(r["soe"] <= b.soe_max + 1e-12)
    assert np.all(np.abs(r["p_b_w"]) <= b.p_b_max_w + 1e-6)
    assert np.all(r["p_em_w"] >= model.mg.p_em_min_w - 1e-6)
    assert np.all(r["p_em_w"] <= model.mg.p_em_max_w + 1e-6)
    assert r.summary()["fallback_steps"] == 0 and r.summary()["clamped_steps"] == 0


def test_energy_books_close(
    nedc_run: Run, vehicle: VehicleParams, nedc_demand: DemandSeries
) -> None:
    r, d = nedc_run, nedc_demand
    dt = r.dt_s()
    ch = vehicle.chassis
    # Road-load work from its parts, eq. (10): kinetic + aero + rolling + climbing.
    cyc = load_cycle("nedc")
    ke = 0.5 * ch.mass_kg * (cyc.speed_mps[-1] ** 2 - cyc.speed_mps[0] ** 2)
    aero = np.sum(0.5 * ch.rho_air_kgpm3 * ch.cd_a_m2 * d.speed_mps**3 * dt)
    roll = np.sum(
        np.where(d.speed_mps > 0, ch.mass_kg * ch.g_mps2 * ch.c_r, 0.0) * d.speed_mps * dt
    )
    road = np.sum(r["p_d_w"] * dt)
    assert road == pytest.approx(ke + aero + roll, rel=1e-9)
    engine = np.sum(r["p_m_w"] * dt)
    brakes, slip = np.sum(r["p_brake_w"] * dt), np.sum(r["p_slip_w"] * dt)
    mg_loss = np.sum((r["p_em_w"] - r["p_e_w"]) * dt)
    bat_loss = np.sum((r["p_b_w"] - r["p_s_w"]) * dt)
    aux = np.sum(d.p_l_w * dt)
    stored = r.e_s_end_j - r.e_s0_j
    # Engine work = road + brakes + slip + MG losses + battery losses + auxiliaries + storage.
    books = road + brakes + slip + mg_loss + bat_loss + aux + stored
    assert engine == pytest.approx(books, rel=1e-9)


def test_demand_of_nedc(nedc_demand: DemandSeries, vehicle: VehicleParams) -> None:
    d = nedc_demand
    assert d.n_steps == 1180
    assert d.distance_m == pytest.approx(11013.2, rel=1e-4)
    still = d.speed_mps == 0.0
    assert np.all(d.gear[still] == 0) and np.all(d.p_d_w[still] == 0.0)
    # Launch in first gear slips below idle; the engine speed never falls below idle.
    assert np.any(d.clutch_slipping)
    assert np.all(d.omega_d_radps[d.clutch_slipping] < vehicle.engine.idle_speed_radps)
    assert np.all(d.omega_ice_radps >= vehicle.engine.idle_speed_radps)
    assert np.all((d.gear > 0) | (d.p_d_w <= 0.0))  # no propulsion in neutral


def test_speed_rule_gears_for_cycles_without_schedule(vehicle: VehicleParams) -> None:
    d = demand_series(vehicle, load_cycle("hwfet"))
    moving = d.speed_mps > 0.5
    assert set(np.unique(d.gear[moving]).tolist()) <= {1, 2, 3, 4, 5}
    assert np.max(d.gear) == 5
    top = d.omega_d_radps[moving]
    assert np.max(top) < 630.0  # never beyond 6000 rpm


def test_baseline_nedc_in_the_band_of_a_2l_car(
    model: ParallelHybrid, nedc_demand: DemandSeries
) -> None:
    s = simulate(model, nedc_demand, make_strategy(model, "baseline")).summary()
    assert 6.0 <= s["fuel_l_per_100km"] <= 9.0
    assert s["soe_end"] == 0.75 and s["time_per_mode_s"]["BL"] == 1180.0
