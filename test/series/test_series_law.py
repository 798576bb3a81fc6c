"""The law and the plant on the S-HEV: MO and regeneration, the engine on while braking,
clamps, the safe command and the fallback.

Exactness, convexity and bounds on every car: test/topologies/test_ecms_law.py.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from topologies import cases, probe

from hev_em.model.demand import Demand
from hev_em.model.params import load_vehicle
from hev_em.model.series_hybrid import SeriesHybrid
from hev_em.model.topology import Actuators, PowerFlow
from hev_em.strategy.ecms import EcmsLaw
from hev_em.strategy.modes import Mode, ModeSet

VEHICLE = load_vehicle(Path(__file__).resolve().parents[2] / "config" / "s_hev.yaml")
MODEL = SeriesHybrid(VEHICLE)
LAW = EcmsLaw(MODEL)


def make_demand(v: float, force_n: float, p_l_w: float) -> Demand:
    """A demand as demand_series builds it for the single reduction (11)."""
    return cases.make_demand(VEHICLE, v, force_n, p_l_w)


def test_engine_off_branch_is_mo_and_regeneration() -> None:
    e_s = 0.6 * MODEL.battery.e_cap_j
    cruise = make_demand(15.0, 300.0, 300.0)
    lo, hi = LAW.engine_off_interval_w(cruise, e_s) or (np.nan, np.nan)
    p_b = -4500.0 / MODEL.motor.eta_mm - 300.0  # the motor's electric draw plus P_L
    assert lo == hi == pytest.approx(MODEL.battery.internal_from_terminal(p_b), rel=1e-12)
    brake = make_demand(15.0, -2000.0, 300.0)
    lo, hi = LAW.engine_off_interval_w(brake, e_s) or (np.nan, np.nan)
    regen = 0.6 * 30000.0 * MODEL.motor.eta_gm  # r_b of P_d, at the electric side
    assert lo == pytest.approx(MODEL.battery.internal_from_terminal(-300.0), rel=1e-12)
    assert hi == pytest.approx(MODEL.battery.internal_from_terminal(regen - 300.0), rel=1e-12)
    dec = LAW.decide(brake, e_s, 5e-5)  # below the e-line's charging cost: no C
    assert not dec.engine_on and dec.mode == Mode.R and dec.p_s_w == pytest.approx(hi)
    # MO is infeasible where the battery cannot feed the motor: the engine must run.
    launch = make_demand(20.0, 4000.0, 300.0)  # 80 kW > 50 kW battery
    assert LAW.engine_off_interval_w(launch, e_s) is None
    assert LAW.decide(launch, e_s, 0.0).engine_on


def test_engine_on_while_braking_regenerates_before_the_generator() -> None:
    e_s = 0.6 * MODEL.battery.e_cap_j
    brake = make_demand(15.0, -2000.0, 300.0)
    lo, hi = probe.engine_on_interval(MODEL, brake, e_s) or (np.nan, np.nan)
    idle_fuel = MODEL.fuel_rate_gps(0.0)
    regen = MODEL.motor.elec_from_mech(MODEL.traction_mech_w(brake)[1])  # all MG2 may take
    full_regen = MODEL.p_s_from_q(regen, brake.p_l_w)
    assert probe.engine_on_fuel_gps(MODEL, brake, lo) == idle_fuel
    assert probe.engine_on_fuel_gps(MODEL, brake, full_regen) == idle_fuel
    assert probe.engine_on_fuel_gps(MODEL, brake, 0.5 * (full_regen + hi)) > idle_fuel
    act = MODEL.actuators(brake, True, 0.5 * (lo + full_regen))
    assert act.p_em1_w == 0.0 and 0.0 < act.p_em2_w < 18000.0
    # Mode exclusion without C: the running engine charges nothing (it always burns fuel).
    assert probe.zero_fuel_limit(MODEL, brake) == -np.inf
    no_c = EcmsLaw(MODEL, ModeSet.parse("MA,MO,R"))
    interval = no_c.engine_on_interval_w(brake, e_s)
    assert interval is not None and interval[1] <= 0.0


def applied(d: Demand, e_s: float, on: bool, act: Actuators) -> tuple[PowerFlow, bool, str]:
    res = MODEL.apply(d, e_s, on, act)
    assert res is not None
    return res


def test_apply_clamps_and_flags() -> None:
    e_s = 0.6 * MODEL.battery.e_cap_j
    d = make_demand(20.0, 1000.0, 300.0)  # 20 kW
    # A generator beyond its limit is clamped onto it.
    flow, clamped, reason = applied(d, e_s, True, Actuators(0.0, 1e6, -20000.0))
    assert clamped and "generator" in reason and flow.p_em1_w <= MODEL.p_gm_max_w + 1e-6
    # A traction set-point that does not meet P_d is corrected to -P_d.
    flow, clamped, reason = applied(d, e_s, True, Actuators(0.0, 20000.0, 0.0))
    assert clamped and "traction" in reason and flow.p_em2_w == -20000.0
    # Engine off with the generator asked to run: the generator is held at 0.
    flow, clamped, _ = applied(d, e_s, False, Actuators(-15000.0, 5000.0, -20000.0))
    assert clamped and flow.p_em1_w == 0.0 and flow.fuel_rate_gps == 0.0
    # Engine off at an empty battery: infeasible, the plant will fall back.
    assert MODEL.apply(d, MODEL.battery.e_min_j, False, Actuators(-20000.0, 0.0, -20000.0)) is None
    # The P_s bound (battery power) is met by the least-fuel split of the nearest P_s.
    flow, clamped, reason = applied(d, e_s, True, Actuators(0.0, 0.0, -20000.0))
    assert not clamped and flow.p_s_w < 0.0  # battery feeds it: allowed
    hard = make_demand(30.0, 2500.0, 300.0)  # 75 kW: beyond what the battery gives alone
    flow, clamped, reason = applied(hard, e_s, True, Actuators(-75000.0, 0.0, -75000.0))
    assert clamped and "P_s" in reason
    assert flow.p_b_w == pytest.approx(MODEL.battery.p_b_min_w, abs=1e-6)


def test_safe_command_and_demand_beyond_the_motor() -> None:
    e_s = 0.6 * MODEL.battery.e_cap_j
    d = make_demand(20.0, 1000.0, 300.0)
    act, clamped = MODEL.safe_actuators(d, e_s)
    flow = MODEL.flow_of(d, True, act)
    assert not clamped and flow.p_b_w == pytest.approx(0.0, abs=1e-9)
    assert flow.p_em1_w == pytest.approx((20000.0 / 0.9 + 300.0) / 0.92, rel=1e-12)
    # 100 kW of demand: the traction motor gives 90 kW, the plant clamps and flags.
    big = make_demand(40.0, 2500.0, 300.0)
    assert -big.p_d_w < MODEL.motor.p_em_min_w  # beyond the traction motor
    dec = LAW.decide(big, e_s, 7e-5)
    assert dec.actuators is not None
    res = MODEL.apply(big, e_s, dec.engine_on, dec.actuators)
    assert res is not None
    flow, clamped, reason = res
    assert clamped and "beyond the traction motor" in reason
    assert flow.p_em2_w == pytest.approx(MODEL.motor.p_em_min_w)
    assert flow.p_brake_w == pytest.approx(-10000.0, rel=1e-9)  # the unmet demand, booked
    act, clamped = MODEL.safe_actuators(big, e_s)
    assert clamped  # beyond the motor, and P_b = 0 is out of reach (100 kW > 60 kW generator)
    # Nothing feasible at all: generator at its limit, flagged.
    act, clamped = MODEL.safe_actuators(big, MODEL.battery.e_min_j)
    assert clamped and act.p_em1_w == MODEL.p_gm_max_w


def test_plant_projects_an_infeasible_engine_off_command_and_falls_back_without_one() -> None:
    from hev_em.sim.plant import Plant

    d = make_demand(20.0, 1000.0, 300.0)
    plant = Plant(MODEL, soe0=VEHICLE.battery.soe_min)
    s = plant.step(d, False, -20000.0, 0.0, -20000.0)  # MO at an empty battery
    # Projected onto the engine-on command of the nearest P_s (docs/model_mismatch.md):
    # the battery gives nothing, the engine all of it; a clamp, not a fallback.
    assert not s.fallback and s.clamped and s.flow.engine_on and "engine off" in s.reason
    assert s.flow.p_s_w == pytest.approx(0.0, abs=1e-6)
    assert s.soe == pytest.approx(VEHICLE.battery.soe_min, abs=1e-9)
    missing = Plant(MODEL, soe0=VEHICLE.battery.soe_min).step(d, None, None)
    assert missing.fallback and missing.mode == Mode.FALLBACK and missing.flow.engine_on
    assert missing.flow.p_b_w == pytest.approx(0.0, abs=1e-9) and not missing.clamped
    s = plant.step(d, True, 5000.0)  # a P-HEV style command: no machine set-points
    assert not s.fallback and s.clamped and "traction" in s.reason
    assert s.flow.p_em2_w == -20000.0
