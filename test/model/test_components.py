"""Each component against a hand calculation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from topologies.cases import car_model, car_run

from hev_em.model import gearbox, road_load
from hev_em.model.battery import Battery
from hev_em.model.engine import FuelMap
from hev_em.model.motor_generator import MotorGenerator
from hev_em.model.params import VehicleParams


def test_road_load_eq10_by_hand(vehicle: VehicleParams) -> None:
    ch = vehicle.chassis
    v, a, grade = 20.0, 0.5, 0.02
    alpha = math.atan(grade)
    by_hand = (
        ch.mass_kg * a
        + 0.5 * ch.rho_air_kgpm3 * ch.cd_a_m2 * v**2
        + ch.mass_kg * ch.g_mps2 * (math.sin(alpha) + ch.c_r * math.cos(alpha))
    )
    # 1450*0.5 + 0.5*1.2*0.66*400 + 1450*9.81*(0.0199960 + 0.011*0.9998000)
    assert by_hand == pytest.approx(725.0 + 158.4 + 1450 * 9.81 * 0.03099378, rel=1e-6)
    f = road_load.tractive_force_n(ch, np.array([v]), np.array([a]), np.array([grade]))
    assert f[0] == pytest.approx(by_hand, rel=1e-12)
    assert road_load.drive_power_w(f, np.array([v]))[0] == pytest.approx(by_hand * v, rel=1e-12)


def test_no_rolling_resistance_at_standstill(vehicle: VehicleParams) -> None:
    f = road_load.tractive_force_n(vehicle.chassis, np.zeros(1), np.zeros(1), np.zeros(1))
    assert f[0] == 0.0


def test_gearbox_eq12(vehicle: VehicleParams) -> None:
    tr, wr = vehicle.transmission, vehicle.chassis.wheel_radius_m
    ratio = gearbox.gear_ratio(tr, np.array([0, 1, 5]))
    assert ratio.tolist() == [0.0, tr.gear_ratios[0], tr.gear_ratios[4]]
    w = gearbox.drivetrain_speed_radps(tr, wr, ratio, np.full(3, 10.0))
    assert w[1] == pytest.approx(tr.final_drive / wr * tr.gear_ratios[0] * 10.0)
    tau = gearbox.drivetrain_torque_nm(tr, wr, ratio, np.full(3, 1000.0))
    assert tau[0] == 0.0
    # Power is conserved through the gearbox: tau_d * omega_d = F_w * v, eq. (13).
    assert tau[1] * w[1] == pytest.approx(1000.0 * 10.0, rel=1e-12)
    with pytest.raises(ValueError, match="gear outside"):
        gearbox.gear_ratio(tr, np.array([6]))


def test_fuel_map_eq33(vehicle: VehicleParams) -> None:
    fm = FuelMap(vehicle.engine)
    line = fm.line_at(209.4)  # a grid speed: the table values exactly
    e = vehicle.engine
    i = e.speed_radps.index(209.4)
    assert line.f1_gps == pytest.approx(e.f1_gps[i])
    assert line.alpha1_gpj == pytest.approx(e.alpha1_hf[i] / e.h_f_jpg)
    assert line.p_m1_w == pytest.approx(-line.f1_gps / line.alpha1_gpj)
    assert line.fuel_rate_gps(line.p_m1_w - 1.0) == 0.0
    assert line.fuel_rate_gps(0.0) == pytest.approx(line.f1_gps)
    p = 10e3
    assert line.fuel_rate_gps(p) == pytest.approx(line.f1_gps + line.alpha1_gpj * p)
    f2 = line.f1_gps + line.alpha1_gpj * line.p_m2_w  # continuity at P_m2
    assert line.fuel_rate_gps(line.p_m2_w + 1e3) == pytest.approx(f2 + line.alpha2_gpj * 1e3)
    # Convex: slopes never decrease.
    ps = np.linspace(line.p_m1_w * 2, line.p_max_w, 2001)
    slopes = np.diff(fm.fuel_rate_gps(ps, 209.4)) / np.diff(ps)
    assert np.all(np.diff(slopes) >= -1e-15)


def test_fuel_map_is_plausible_for_a_2l_engine(vehicle: VehicleParams) -> None:
    fm = FuelMap(vehicle.engine)
    idle = fm.line_at(vehicle.engine.idle_speed_radps)
    idle_l_per_h = idle.f1_gps * 3600 / vehicle.engine.fuel_density_gpl
    assert 0.5 < idle_l_per_h < 1.0  # 2.0 L petrol engines idle at 0.6-0.9 L/h
    alphas = [a for a in vehicle.engine.alpha1_hf]
    assert max(alphas) - min(alphas) > 0.05  # varies a little with speed
    best_bsfc = (
        min(
            fm.line_at(w).fuel_rate_gps(0.7 * fm.line_at(w).p_max_w) / (0.7 * fm.line_at(w).p_max_w)
            for w in vehicle.engine.speed_radps
        )
        * 3.6e6
    )
    assert 230.0 < best_bsfc < 280.0  # g/kWh, cf. ADVISOR FC_SI95 ~245


def test_mg_eq7_and_limits() -> None:
    mg = MotorGenerator(0.8, 0.8, 5000.0)
    assert mg.p_em_min_w == pytest.approx(-4000.0)  # paper, sec. VI
    assert mg.p_em_max_w == pytest.approx(6250.0)
    assert mg.mech_from_elec(1000.0) == pytest.approx(1250.0)  # generator: P_e = 0.8 P_em
    assert mg.mech_from_elec(-1000.0) == pytest.approx(-800.0)  # motor: P_em = 0.8 P_e
    for p in (-3000.0, -1.0, 0.0, 2.0, 6000.0):
        assert mg.elec_from_mech(mg.mech_from_elec(p)) == pytest.approx(p, abs=1e-9)


def test_battery_eq24_to_26() -> None:
    bat = Battery(2e6, math.sqrt(0.85), math.sqrt(0.85), -5000.0, 5000.0, 0.4, 0.9)
    eta = math.sqrt(0.85)
    assert bat.terminal_from_internal(1000.0) == pytest.approx(1000.0 / eta)  # charging costs more
    assert bat.terminal_from_internal(-1000.0) == pytest.approx(-1000.0 * eta)  # delivers less
    # Round trip: store 1 J, get eta_bat back.
    stored = bat.internal_from_terminal(1.0)
    assert -bat.terminal_from_internal(-stored) == pytest.approx(0.85)
    assert bat.soe(1.5e6) == 0.75
    lo, hi = bat.p_s_limits_w(0.9 * 2e6 - 100.0, 1.0)
    assert hi == pytest.approx(100.0)  # SOE window binds before the power limit
    lo, hi = bat.p_s_limits_w(1.5e6, 1.0)
    assert lo == pytest.approx(-5000.0 / eta) and hi == pytest.approx(5000.0 * eta)


def test_outside_the_soe_window_a_step_may_come_back_at_any_rate_w1() -> None:
    """(W1) of docs/shortfall.md: below soe_min no further discharge and any charge the
    terminals allow (not the whole way back in one step, which no drive train may manage);
    above soe_max the mirror; inside, the window over one step as before."""
    bat = Battery(2e6, math.sqrt(0.85), math.sqrt(0.85), -5000.0, 5000.0, 0.4, 0.9)
    eta = math.sqrt(0.85)
    for below in (0.4 * 2e6 - 1.0, 0.3 * 2e6, -1e6):
        assert bat.p_s_limits_w(below, 1.0) == (0.0, pytest.approx(5000.0 * eta))
    for above in (0.9 * 2e6 + 1.0, 2.5e6):
        assert bat.p_s_limits_w(above, 1.0) == (pytest.approx(-5000.0 / eta), 0.0)
    lo, hi = bat.p_s_limits_w(0.4 * 2e6 + 100.0, 1.0)
    assert lo == pytest.approx(-100.0) and hi == pytest.approx(5000.0 * eta)
    assert bat.p_s_limits_w(0.4 * 2e6, 1.0)[0] == 0.0  # on the edge: no discharge


@pytest.mark.parametrize("strategy", ["baseline", "ecms", "ecms-pi"])
def test_mg_stays_within_its_limits_over_nedc(strategy: str) -> None:
    """(39) at every step of the P-HEV's NEDC runs."""
    r, mg = car_run("p_hev", "nedc", strategy), car_model("p_hev").mg
    assert np.all(r["p_em_w"] >= mg.p_em_min_w - 1e-6)
    assert np.all(r["p_em_w"] <= mg.p_em_max_w + 1e-6)
