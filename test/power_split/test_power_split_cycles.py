"""The S/P-HEV over whole cycles: planetary and power balances at every step, energy
books, PI charge sustaining, and the DP as the benchmark of the online law."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from hev_em.analysis.lambda_search import LambdaSearch, find_lambda
from hev_em.cycles import load_cycle
from hev_em.dp import DpResult, solve_dp
from hev_em.model.demand import DemandSeries, demand_series
from hev_em.model.factory import make_topology
from hev_em.model.params import VehicleParams, load_vehicle
from hev_em.model.power_split import PowerSplitHybrid
from hev_em.model.topology import Actuators
from hev_em.sim.plant import Plant, PlantStep
from hev_em.sim.run import Run
from hev_em.sim.simulate import simulate
from hev_em.strategy.factory import make_strategy

CYCLES = ("nedc", "wltc3b", "ftp75")
#: Charge-sustaining band of the PI lambda (71): |SOE(t_e) - SOE_ref| <= 2 % SOE.
CS_BAND = 0.02


@pytest.fixture(scope="module")
def sp_vehicle() -> VehicleParams:
    return load_vehicle(Path(__file__).resolve().parents[2] / "config" / "sp_hev.yaml")


@pytest.fixture(scope="module")
def sp_model(sp_vehicle: VehicleParams) -> PowerSplitHybrid:
    m = make_topology(sp_vehicle)
    assert isinstance(m, PowerSplitHybrid)
    return m


@pytest.fixture(scope="module")
def sp_demands(sp_vehicle: VehicleParams) -> dict[str, DemandSeries]:
    return {c: demand_series(sp_vehicle, load_cycle(c)) for c in CYCLES}


@pytest.fixture
def sim3(
    cycle: str, sp_model: PowerSplitHybrid, sp_demands: dict[str, DemandSeries]
) -> LambdaSearch:
    """Sim3 of this test's cycle (~20-50 s each: one cycle per test keeps within timeouts)."""
    return find_lambda(sp_model, sp_demands[cycle], sp_model.vehicle.strategy.soe_ref)


@pytest.fixture
def dp(cycle: str, sp_model: PowerSplitHybrid, sp_demands: dict[str, DemandSeries]) -> DpResult:
    return solve_dp(sp_model, sp_demands[cycle])


@pytest.fixture(scope="module", params=["baseline", "ecms", "ecms-pi"])
def nedc_steps(
    request: pytest.FixtureRequest,
    sp_model: PowerSplitHybrid,
    sp_demands: dict[str, DemandSeries],
) -> tuple[Run, list[PlantStep]]:
    """A NEDC run and, step by step, what the plant applied (with both MG set-points)."""
    lam = 6.6e-5 if request.param == "ecms" else None
    d = sp_demands["nedc"]
    run = simulate(sp_model, d, make_strategy(sp_model, request.param, lam))
    strategy = make_strategy(sp_model, request.param, lam)
    plant = Plant(sp_model)
    steps = []
    for dk in d.steps():
        cmd = strategy.step(dk, plant.e_s_j)
        steps.append(plant.step(dk, cmd.engine_on, cmd.p_em_w, cmd.p_em1_w, cmd.p_em2_w))
    return run, steps


def test_single_reduction_drives_the_ring(
    sp_vehicle: VehicleParams, sp_demands: dict[str, DemandSeries]
) -> None:
    d = sp_demands["nedc"]  # NEDC's own gear schedule does not apply: eq. (11)
    moving = d.speed_mps > 0.0
    assert np.all(d.gear[moving] == 1) and np.all(d.gear[~moving] == 0)
    ch, tr = sp_vehicle.chassis, sp_vehicle.transmission
    np.testing.assert_allclose(d.omega_d_radps, tr.final_drive / ch.wheel_radius_m * d.speed_mps)
    np.testing.assert_allclose(d.tau_d_nm * d.omega_d_radps, d.p_d_w, rtol=1e-12, atol=1e-9)


def test_planetary_and_power_balances_hold_every_step(
    nedc_steps: tuple[Run, list[PlantStep]],
    sp_model: PowerSplitHybrid,
    sp_demands: dict[str, DemandSeries],
) -> None:
    run, steps = nedc_steps
    d = sp_demands["nedc"]
    scale = 1e-9 * 1e5  # W: 1e-9 of the largest powers involved
    z = sp_model.z
    for dk, s in zip(d.steps(), steps, strict=True):
        f = s.flow
        assert not s.fallback and not s.clamped, s.reason
        act = Actuators(f.p_em_w, f.p_em1_w, f.p_em2_w)
        g = sp_model.gear_state(dk, f.engine_on, act)
        # (19)-(20): the set neither stores nor loses power; (17), (22)-(23).
        p_set = g.tau_s_nm * g.omega_s_radps + g.tau_c_nm * g.omega_c_radps
        p_set += g.tau_r_nm * g.omega_r_radps
        assert abs(p_set) < scale
        assert abs(g.omega_s_radps + z * g.omega_r_radps - (z + 1.0) * g.omega_c_radps) < 1e-9
        assert g.tau_r_nm == pytest.approx(z * g.tau_s_nm, rel=1e-12, abs=1e-15)
        # Who takes what: MG1 the sun's power, the ring P_split + P_em2 (16), engine P_m.
        assert abs(-g.tau_s_nm * g.omega_s_radps - f.p_em1_w) < scale
        assert abs(-g.tau_r_nm * g.omega_r_radps - (g.p_split_w + f.p_em2_w)) < scale
        assert abs(g.tau_c_nm * g.omega_c_radps - f.p_m_w) < scale
        assert f.p_em_w == f.p_em1_w + f.p_em2_w
    r = run
    # The book of every topology: P_m = P_d + P_em + P_brake (15), no clutch.
    resid = r["p_m_w"] - (r["p_d_w"] + r["p_em_w"] + r["p_brake_w"] + r["p_slip_w"])
    assert np.max(np.abs(resid)) < scale and np.all(r["p_slip_w"] == 0.0)
    assert np.max(np.abs(r["p_e_w"] - (r["p_b_w"] + d.p_l_w))) < scale  # (29)
    b = sp_model.battery
    p_s = np.array([b.internal_from_terminal(float(x)) for x in r["p_b_w"]])
    assert np.max(np.abs(p_s - r["p_s_w"])) < scale  # (24)
    assert np.all(r["p_em_w"] - r["p_e_w"] >= -scale)  # both machines only lose
    assert np.all(r["p_b_w"] - r["p_s_w"] >= -scale)
    assert np.min(r["p_brake_w"]) > -scale
    off = r["engine_on"] == 0
    assert np.all(r["fuel_rate_gps"][off] == 0.0) and np.all(r["p_m_w"][off] == 0.0)
    # omega_d = 0 implies S = 0 for the law (the baseline idles by definition).
    if r.strategy != "baseline":
        assert np.all(r["engine_on"][d.omega_d_radps == 0.0] == 0)
    e = r.e_s0_j + np.cumsum(r["p_s_w"] * r.dt_s())  # (25)
    assert np.max(np.abs(e - r["e_s_j"])) <= 1e-9 * r.e_cap_j
    assert np.all(r["soe"] >= b.soe_min - 1e-12) and np.all(r["soe"] <= b.soe_max + 1e-12)
    assert np.all(np.abs(r["p_b_w"]) <= b.p_b_max_w + 1e-6)
    # The stepwise replay is the runner's run, bit for bit.
    np.testing.assert_array_equal(r["fuel_rate_gps"], [s.flow.fuel_rate_gps for s in steps])


def test_energy_books_close(
    nedc_steps: tuple[Run, list[PlantStep]],
    sp_vehicle: VehicleParams,
    sp_demands: dict[str, DemandSeries],
) -> None:
    r, _ = nedc_steps
    d = sp_demands["nedc"]
    dt = r.dt_s()
    ch = sp_vehicle.chassis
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
    mg_loss = np.sum((r["p_em_w"] - r["p_e_w"]) * dt)  # MG1 and MG2
    bat_loss = np.sum((r["p_b_w"] - r["p_s_w"]) * dt)
    aux = np.sum(d.p_l_w * dt)
    stored = r.e_s_end_j - r.e_s0_j
    # Engine work = road + brakes + machine losses + battery losses + auxiliaries + storage.
    assert engine == pytest.approx(road + brakes + mg_loss + bat_loss + aux + stored, rel=1e-9)


def test_baseline_and_offline_wall_time(
    sp_model: PowerSplitHybrid, sp_demands: dict[str, DemandSeries]
) -> None:
    d = sp_demands["nedc"]
    s = simulate(sp_model, d, make_strategy(sp_model, "baseline")).summary()
    assert s["soe_end"] == pytest.approx(0.6, abs=1e-12) and s["time_per_mode_s"]["BL"] == 1180.0
    assert 3.5 <= s["fuel_l_per_100km"] <= 6.0  # engine always on, e-CVT at P_b = 0
    fresh = PowerSplitHybrid(sp_model.vehicle)  # no cached engine-on contexts
    t0 = time.perf_counter()
    simulate(fresh, d, make_strategy(fresh, "ecms-pi"))
    assert time.perf_counter() - t0 < 10.0  # ~1 s here: "a few seconds" with headroom


@pytest.mark.parametrize("cycle", CYCLES)
def test_pi_lambda_is_charge_sustaining(
    cycle: str, sp_model: PowerSplitHybrid, sp_demands: dict[str, DemandSeries]
) -> None:
    r = simulate(sp_model, sp_demands[cycle], make_strategy(sp_model, "ecms-pi"))
    s = r.summary()
    soe_ref = sp_model.vehicle.strategy.soe_ref
    assert abs(s["soe_end"] - soe_ref) <= CS_BAND, s["soe_end"]
    assert np.max(np.abs(r["soe"] - soe_ref)) <= 0.1  # it wanders, but stays near SOE_ref
    assert s["fallback_steps"] == 0 and s["clamped_steps"] == 0


@pytest.mark.slow
@pytest.mark.parametrize("cycle", CYCLES)
def test_dp_is_the_benchmark_of_the_online_law(
    cycle: str,
    sp_model: PowerSplitHybrid,
    sp_demands: dict[str, DemandSeries],
    sim3: LambdaSearch,
    dp: DpResult,
) -> None:
    d = sp_demands[cycle]
    opt, s3 = dp, sim3
    lam = s3.lambda_gpj
    soe_ref = sp_model.vehicle.strategy.soe_ref
    assert opt.soe_end == pytest.approx(soe_ref, abs=1e-4)
    summ = opt.run.summary()
    assert summ["fallback_steps"] == 0 and summ["clamped_steps"] == 0
    # The DP optimises phi; its policy, replayed through the plant, lands between phi's
    # vertices too and pays the stated hull gap there: physical >= its own value.
    assert opt.fuel_g >= opt.value_g - 1e-6
    assert opt.fuel_g <= opt.value_g * 1.005
    dp_corr = opt.run.fuel_corrected_g(lam)
    s3_corr = s3.run.fuel_corrected_g(lam)
    pi = simulate(sp_model, d, make_strategy(sp_model, "ecms-pi"))
    s4_corr = pi.fuel_corrected_g(pi.lambda_mean_gpj)
    # The law (exact on phi's vertices) is within 0.5 % of the DP either way, the PI
    # law within 2 % above it.
    assert abs(s3_corr / dp_corr - 1.0) <= 0.005
    assert -0.005 <= s4_corr / dp_corr - 1.0 <= 0.02
    base = simulate(sp_model, d, make_strategy(sp_model, "baseline")).fuel_g
    assert dp_corr < 0.85 * base
