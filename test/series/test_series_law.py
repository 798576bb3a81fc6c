"""The exact law (51)-(61) on the S-HEV: dense-grid optimality, convexity, bounds, clamps."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hev_em.model.demand import Demand
from hev_em.model.params import load_vehicle
from hev_em.model.series_hybrid import SeriesHybrid
from hev_em.model.topology import Actuators, PowerFlow
from hev_em.strategy.ecms import EcmsLaw
from hev_em.strategy.modes import Mode, ModeSet

VEHICLE = load_vehicle(Path(__file__).resolve().parents[2] / "config" / "s_hev.yaml")
MODEL = SeriesHybrid(VEHICLE)
LAW = EcmsLaw(MODEL)
GRID_POINTS = 10_001


def make_demand(v: float, force_n: float, p_l_w: float, dt_s: float = 1.0) -> Demand:
    """A demand as demand_series builds it for the single reduction (11)."""
    tr, ch = VEHICLE.transmission, VEHICLE.chassis
    idle = VEHICLE.engine.idle_speed_radps
    if v == 0.0:
        return Demand(0, 0.0, dt_s, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0, p_l_w, idle, False)
    omega_d = tr.final_drive / ch.wheel_radius_m * v
    tau = ch.wheel_radius_m / tr.final_drive * force_n
    return Demand(
        0, 0.0, dt_s, v, 0.0, 0.0, 1, omega_d, tau, force_n * v, p_l_w, max(idle, omega_d), False
    )


@st.composite
def demands(draw: st.DrawFn) -> Demand:
    """Standstill, cruise, hard acceleration (beyond the motor too), braking."""
    v = draw(st.one_of(st.just(0.0), st.floats(0.1, 40.0)))
    force = 0.0 if v == 0.0 else draw(st.floats(-8000.0, 6000.0))
    return make_demand(v, force, draw(st.floats(0.0, 1500.0)))


socs = st.floats(VEHICLE.battery.soe_min, VEHICLE.battery.soe_max)
lambdas = st.floats(0.0, 2.0e-4)


def on_costs(d: Demand, grid: np.ndarray, lam: float) -> np.ndarray:
    return np.array([LAW.engine_on_cost(d, float(p), lam)[0] for p in grid])


@settings(max_examples=200, deadline=None)
@given(d=demands(), soe=socs, lam=lambdas)
def test_engine_on_branch_is_the_grid_minimum(d: Demand, soe: float, lam: float) -> None:
    e_s = soe * MODEL.battery.e_cap_j
    dec = LAW.solve_engine_on(d, e_s, lam)
    interval = LAW.engine_on_interval_w(d, e_s)
    if interval is None:
        assert dec is None
        return
    assert dec is not None
    lo, hi = interval
    assert lo - 1e-9 <= dec.p_s_w <= hi + 1e-9
    grid = np.linspace(lo, hi, GRID_POINTS)
    costs = on_costs(d, grid, lam)
    tol = 1e-9 * max(1.0, abs(dec.cost_gps))
    # The exact optimum is never worse than any grid point ...
    assert dec.cost_gps <= costs.min() + tol
    # ... and the grid misses it by no more than one spacing times the steepest slope.
    h = (hi - lo) / (GRID_POINTS - 1)
    slope = np.max(np.abs(np.diff(costs))) / h if hi > lo else 0.0
    assert costs.min() - dec.cost_gps <= slope * h + tol


@settings(max_examples=200, deadline=None)
@given(d=demands(), soe=socs)
def test_engine_on_fuel_is_convex_and_nondecreasing_in_p_s(d: Demand, soe: float) -> None:
    """The composition (24) -> (27) -> (9) -> e-line fit keeps phi convex (module doc)."""
    interval = LAW.engine_on_interval_w(d, soe * MODEL.battery.e_cap_j)
    if interval is None or interval[1] - interval[0] < 1.0:
        return
    grid = np.linspace(*interval, 2001)
    f = on_costs(d, grid, 0.0)
    scale = 1e-9 * max(1.0, float(np.max(f)))
    assert np.all(np.diff(f) >= -scale)
    assert np.all(np.diff(f, 2) >= -scale)
    # Between kinks phi is affine: midpoints of neighbouring kinks lie on their chord.
    lo, hi = interval
    kinks = MODEL.engine_on_context(d).kinks_w()
    pts = sorted({lo, hi, *(k for k in kinks if lo < k < hi)})
    for a, b in zip(pts, pts[1:], strict=False):
        if b - a < 1e-3:
            continue
        fa, fb, fm = on_costs(d, np.array([a, b, 0.5 * (a + b)]), 0.0)
        assert fm == pytest.approx(0.5 * (fa + fb), rel=1e-9, abs=1e-12)


@settings(max_examples=400, deadline=None)
@given(d=demands(), soe=socs, lam=lambdas)
def test_command_respects_every_bound(d: Demand, soe: float, lam: float) -> None:
    e_s = soe * MODEL.battery.e_cap_j
    dec = LAW.decide(d, e_s, lam)
    if dec.mode == Mode.FALLBACK:  # only when no command is feasible at all
        assert MODEL.engine_on_context(d).limits_w(e_s) is None
        return
    assert dec.actuators is not None
    applied = MODEL.apply(d, e_s, dec.engine_on, dec.actuators)
    assert applied is not None
    flow, clamped, reason = applied
    beyond = MODEL.traction(d)[2]
    assert clamped == beyond, reason  # the law's own command is never clamped
    tol = 1e-6
    bat, mot, gen = MODEL.battery, MODEL.motor, MODEL.generator
    assert flow.p_s_w == pytest.approx(dec.p_s_w, abs=1e-6)
    assert flow.p_em_w == pytest.approx(flow.p_em1_w + flow.p_em2_w, abs=1e-9)
    assert mot.p_em_min_w - tol <= flow.p_em2_w <= mot.p_em_max_w + tol  # (8), traction
    assert -tol <= flow.p_em1_w <= MODEL.p_gm_max_w + tol  # generator never motors
    assert bat.p_b_min_w - tol <= flow.p_b_w <= bat.p_b_max_w + tol  # (40)
    e_next = e_s + flow.p_s_w * d.dt_s
    assert bat.e_min_j - tol <= e_next <= bat.e_max_j + tol  # SOE window
    # (27): P_e + P_g = P_b + P_L, with p_e_w the sum over both machines.
    assert flow.p_e_w == pytest.approx(flow.p_b_w + d.p_l_w, abs=1e-6)
    p_g = gen.elec_from_mech(flow.p_em1_w)
    assert flow.p_e_w == pytest.approx(mot.elec_from_mech(flow.p_em2_w) + p_g, abs=1e-6)
    # The P-HEV book: P_m = P_d + P_em + P_brake; brakes only dissipate unless P_d > motor.
    assert flow.p_m_w == pytest.approx(d.p_d_w + flow.p_em_w + flow.p_brake_w, abs=1e-6)
    if not beyond:
        assert flow.p_brake_w >= -tol
    if d.p_d_w >= 0.0 and not beyond:
        assert flow.p_em2_w == -d.p_d_w  # the traction motor meets the drive train exactly
    if dec.engine_on:
        assert flow.p_m_w == flow.p_em1_w
        assert flow.fuel_rate_gps == pytest.approx(MODEL.fuel_rate_gps(flow.p_m_w), rel=1e-12)
        assert flow.fuel_rate_gps == pytest.approx(dec.fuel_rate_gps, rel=1e-9, abs=1e-12)
    else:
        assert flow.p_em1_w == 0.0 and flow.fuel_rate_gps == 0.0 and flow.p_m_w == 0.0
    # (61): the branch taken is the cheaper one.
    on = LAW.solve_engine_on(d, e_s, lam)
    off = LAW.solve_engine_off(d, e_s, lam)
    if not dec.engine_on:
        assert on is None or off is not None and off.cost_gps < on.cost_gps
    elif off is not None and on is not None:
        assert on.cost_gps <= off.cost_gps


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
    ctx = MODEL.traction(brake)
    tick = MODEL.engine_on_context(brake)
    lo, hi = tick.limits_w(e_s) or (np.nan, np.nan)
    idle_fuel = MODEL.fuel_rate_gps(0.0)
    full_regen = MODEL.p_s_from_q(ctx[1], brake.p_l_w)
    assert tick.fuel_gps(lo) == idle_fuel
    assert tick.fuel_gps(full_regen) == idle_fuel
    assert tick.fuel_gps(0.5 * (full_regen + hi)) > idle_fuel
    act = MODEL.actuators(brake, True, 0.5 * (lo + full_regen))
    assert act.p_em1_w == 0.0 and 0.0 < act.p_em2_w < 18000.0
    # Mode exclusion without C: the running engine charges nothing (it always burns fuel).
    assert tick.zero_fuel_limit_w() == -np.inf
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
    assert MODEL.traction(big)[2]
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


def test_plant_falls_back_to_the_safe_command() -> None:
    from hev_em.sim.plant import Plant

    d = make_demand(20.0, 1000.0, 300.0)
    plant = Plant(MODEL, soe0=VEHICLE.battery.soe_min)
    s = plant.step(d, False, -20000.0, 0.0, -20000.0)  # MO at an empty battery
    assert s.fallback and s.mode == Mode.FALLBACK and s.flow.engine_on
    assert s.flow.p_b_w == pytest.approx(0.0, abs=1e-9) and not s.clamped
    assert s.soe == pytest.approx(VEHICLE.battery.soe_min, abs=1e-12)
    s = plant.step(d, True, 5000.0)  # a P-HEV style command: no machine set-points
    assert not s.fallback and s.clamped and "traction" in s.reason
    assert s.flow.p_em2_w == -20000.0
