"""Whole-cycle runs of every car: the power balances at every step and the energy books."""

from __future__ import annotations

import numpy as np
import pytest
from topologies.cases import car_demand, car_model, car_run

from hev_em.cycles import load_cycle
from hev_em.model import road_load

#: (strategy, cycle): the three strategies on NEDC, the PI law on the other cycles (the
#: P-HEV's baseline meets FTP-75 beyond its drive train: 2 clamped steps).
RUNS = [
    *((s, "nedc") for s in ("baseline", "ecms", "ecms-pi")),
    *(("ecms-pi", c) for c in ("wltc3b", "ftp75")),
]
RUN_IDS = [f"{s}-{c}" for s, c in RUNS]


@pytest.mark.parametrize(("strategy", "cycle"), RUNS, ids=RUN_IDS)
def test_power_balances_hold_every_step(car: str, strategy: str, cycle: str) -> None:
    r, d, model = car_run(car, cycle, strategy), car_demand(car, cycle), car_model(car)
    scale = 1e-9 * 1e5  # W: 1e-9 of the largest powers involved
    # (14)-(15): P_m = P_d + P_em + P_brake + P_slip (P_em the sum over the MGs).
    resid = r["p_m_w"] - (r["p_d_w"] + r["p_em_w"] + r["p_brake_w"] + r["p_slip_w"])
    assert np.max(np.abs(resid)) < scale
    # (27)-(29): P_e = P_b + P_L (p_e_w the electric power of all MGs).
    assert np.max(np.abs(r["p_e_w"] - (r["p_b_w"] + d.p_l_w))) < scale
    # (24): P_s from P_b; brakes and clutch only dissipate; MGs and battery only lose.
    b = model.battery
    p_s = np.array([b.internal_from_terminal(float(x)) for x in r["p_b_w"]])
    assert np.max(np.abs(p_s - r["p_s_w"])) < scale
    assert np.min(r["p_brake_w"]) > -scale and np.min(r["p_slip_w"]) >= 0.0
    assert np.all(r["p_em_w"] - r["p_e_w"] >= -scale)
    assert np.all(r["p_b_w"] - r["p_s_w"] >= -scale)
    # Engine off means no fuel; the crank only absorbs, the drag of (I1) where it turns.
    off = r["engine_on"] == 0
    assert np.all(r["fuel_rate_gps"][off] == 0.0) and np.all(r["p_m_w"][off] <= 0.0)
    drag = getattr(model, "drag_off_w", lambda _d: 0.0)
    steps = d.steps()
    expected = np.array([-drag(steps[k]) if off[k] else r["p_m_w"][k] for k in range(d.n_steps)])
    assert np.max(np.abs(r["p_m_w"] - expected)) < scale
    # (25): E_s integrates P_s.
    e = r.e_s0_j + np.cumsum(r["p_s_w"] * r.dt_s())
    assert np.max(np.abs(e - r["e_s_j"])) <= 1e-9 * r.e_cap_j
    # The SOE window and the battery limits (40) hold.
    assert np.all(r["soe"] >= b.soe_min - 1e-12) and np.all(r["soe"] <= b.soe_max + 1e-12)
    assert np.all(np.abs(r["p_b_w"]) <= b.p_b_max_w + 1e-6)
    s = r.summary()
    assert s["fallback_steps"] == 0 and s["clamped_steps"] == 0


@pytest.mark.parametrize(("strategy", "cycle"), RUNS, ids=RUN_IDS)
def test_energy_books_close(car: str, strategy: str, cycle: str) -> None:
    r, d, vehicle = car_run(car, cycle, strategy), car_demand(car, cycle), car_model(car).vehicle
    ch, eta_t = vehicle.chassis, vehicle.transmission.efficiency
    dt = r.dt_s()
    # Road-load work at the wheels from its parts, eq. (10): kinetic + aero + rolling.
    cyc = load_cycle(cycle)
    ke = 0.5 * ch.mass_kg * (cyc.speed_mps[-1] ** 2 - cyc.speed_mps[0] ** 2)
    aero = np.sum(0.5 * ch.rho_air_kgpm3 * ch.cd_a_m2 * d.speed_mps**3 * dt)
    roll = np.sum(
        np.where(d.speed_mps > 0, ch.mass_kg * ch.g_mps2 * ch.c_r, 0.0) * d.speed_mps * dt
    )
    force = road_load.tractive_force_n(ch, d.speed_mps, d.accel_mps2, d.grade)
    p_wheel = road_load.drive_power_w(force, d.speed_mps)
    assert np.sum(p_wheel * dt) == pytest.approx(ke + aero + roll, rel=1e-9)
    # The gearbox (I5): P_w (1/eta_t - 1) driving, |P_w| (1 - eta_t) braking, in gear only.
    gear_loss = np.where(d.gear > 0, np.where(p_wheel > 0, 1.0 / eta_t - 1.0, eta_t - 1.0), 0.0)
    road = np.sum(r["p_d_w"] * dt)
    assert road - np.sum(p_wheel * dt) == pytest.approx(
        np.sum(gear_loss * p_wheel * dt), rel=1e-9, abs=1e-6 * abs(road)
    )
    if eta_t < 1.0:
        assert np.sum(gear_loss * p_wheel * dt) > 0.0
    engine = np.sum(r["p_m_w"] * dt)
    brakes, slip = np.sum(r["p_brake_w"] * dt), np.sum(r["p_slip_w"] * dt)
    mg_loss = np.sum((r["p_em_w"] - r["p_e_w"]) * dt)
    bat_loss = np.sum((r["p_b_w"] - r["p_s_w"]) * dt)
    aux = np.sum(d.p_l_w * dt)
    stored = r.e_s_end_j - r.e_s0_j
    # Engine work (net of the drag it absorbs while off, (I4)) = road at the clutch + brakes
    # + slip + MG losses + battery losses + auxiliaries + storage.
    books = road + brakes + slip + mg_loss + bat_loss + aux + stored
    assert engine == pytest.approx(books, rel=1e-9)
