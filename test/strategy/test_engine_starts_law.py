"""The law with engine starts, (E4)-(E6), (E10)-(E13) of docs/engine_starts.md, on single
ticks: it holds inside a minimum time whatever the costs say, charges a start's share to a
switch, averages the advantage of running, keeps a running engine at a cruise the MG cannot
hold (at the stop's battery power), and is the law (61) itself with free starts."""

from __future__ import annotations

import dataclasses

import pytest

from hev_em.cycles import load_cycle
from hev_em.model.demand import demand_series
from hev_em.model.engine_state import EngineState
from hev_em.model.factory import make_topology
from hev_em.model.paper import paper_vehicle
from hev_em.model.params import load_vehicle
from hev_em.share import default_vehicle_path
from hev_em.strategy.ecms import EcmsLaw
from hev_em.strategy.starts import StartAwareLaw, cruise_demand

VEHICLE = load_vehicle(default_vehicle_path())
MODEL = make_topology(VEHICLE)
NEDC = demand_series(VEHICLE, load_cycle("nedc")).steps()
E_S = 0.75 * VEHICLE.battery.e_cap_j
LAM = VEHICLE.strategy.lambda0_gpj


def _law(model: object = MODEL) -> StartAwareLaw:
    st = VEHICLE.strategy
    return StartAwareLaw(EcmsLaw(model), st.start_horizon_s, st.start_share)  # type: ignore[arg-type]


def _both_feasible() -> list:
    law = EcmsLaw(MODEL)
    return [
        d
        for d in NEDC
        if law.engine_off_interval_w(d, E_S) is not None
        and law.engine_on_interval_w(d, E_S) is not None
    ]


def test_holds_inside_the_minimum_times() -> None:
    law = _law()
    just_on = EngineState(True, VEHICLE.engine.min_on_s - 1.0)
    just_off = EngineState(False, VEHICLE.engine.min_off_s - 1.0)
    for d in _both_feasible():
        assert law.decide(d, E_S, LAM, just_on).engine_on
        assert not law.decide(d, E_S, LAM, just_off).engine_on


def test_a_switch_needs_the_other_branch_cheaper_by_its_share() -> None:
    law, plain = _law(), EcmsLaw(MODEL)
    free_on = EngineState(True, 100.0)
    free_off = EngineState(False, 100.0)
    stops = starts = 0
    for d, lam in ((d, lam) for d in _both_feasible() for lam in (LAM, 2.0 * LAM)):
        on = plain.solve_engine_on(d, E_S, lam)
        off = plain.solve_engine_off(d, E_S, lam)
        assert on is not None and off is not None
        stop = not _law().decide(d, E_S, lam, free_on).engine_on  # fresh: (E10) is this g
        start = _law().decide(d, E_S, lam, free_off).engine_on
        g = off.cost_gps - on.cost_gps
        blocked = law.stop_blocked(d, E_S)
        assert stop == (g < -law.penalty_gps(free_on) and not blocked)
        assert start == (g > law.penalty_gps(free_off))
        stops += stop
        starts += start
    assert stops and starts  # both switches happen on NEDC's ticks (a dear lambda starts)


def test_penalties_split_one_start() -> None:
    law = _law()
    e, st = VEHICLE.engine, VEHICLE.strategy
    on_rate = law.penalty_gps(EngineState(False, 100.0)) * max(st.start_horizon_s, e.min_on_s)
    off_rate = law.penalty_gps(EngineState(True, 100.0)) * max(st.start_horizon_s, e.min_off_s)
    assert on_rate + off_rate == pytest.approx(e.start_fuel_g)


def test_free_starts_are_the_law_61() -> None:
    model = make_topology(paper_vehicle(VEHICLE))
    law, plain = _law(model), EcmsLaw(model)
    for d in NEDC[::7]:
        for engine in (EngineState(True, 0.5), EngineState(False, 0.5), None):
            assert law.decide(d, E_S, LAM, engine) == plain.decide(d, E_S, LAM)


def test_the_average_follows_e10_and_is_forgotten_on_reset() -> None:
    law = StartAwareLaw(EcmsLaw(MODEL), 10.0, 0.5, average_s=4.0)
    assert law.average(2.0, 1.0) == 2.0  # the first tick takes g
    assert law.average(-2.0, 1.0) == pytest.approx(2.0 + 0.25 * (-2.0 - 2.0))
    assert law.average(5.0, 8.0) == 5.0  # a step longer than T_g takes g
    law.reset()
    assert law.g_bar_gps is None
    plain = StartAwareLaw(EcmsLaw(MODEL), 10.0, 0.5)  # T_g = 0: the tick's own g
    assert plain.average(1.0, 1.0) == 1.0 and plain.average(-3.0, 1.0) == -3.0


def test_an_averaged_law_does_not_start_on_one_tick_of_advantage() -> None:
    """(E11) on (E10): after a long run of ticks where off is far cheaper, one tick where on
    is cheaper by more than the start's share does not start the engine; the tick alone
    (T_g = 0) does."""
    avg = StartAwareLaw(EcmsLaw(MODEL), 10.0, 0.5, average_s=30.0)
    off_state = EngineState(False, 100.0)
    avg.g_bar_gps = -1.0  # a long history of a cheaper engine-off branch
    for d, lam in ((d, lam) for d in _both_feasible() for lam in (LAM, 2.0 * LAM)):
        fresh = _law()
        if fresh.decide(d, E_S, lam, off_state).engine_on:  # the tick alone starts
            assert not avg.decide(d, E_S, lam, off_state).engine_on
            return
    raise AssertionError("no NEDC tick where the tick's own advantage starts the engine")


def test_the_stop_guard_holds_a_cruise_the_mg_cannot_serve_alone() -> None:
    """(E12): at 100 km/h a P-HEV dip in demand (0.5 kW, decelerating) keeps the engine on: its
    5 kW ISG cannot hold the speed; braking, or a speed it can hold, does not block a stop."""
    law = _law()
    fast = max(NEDC, key=lambda d: d.speed_mps)
    assert fast.speed_mps > 25.0
    dip = dataclasses.replace(fast, p_d_w=500.0, accel_mps2=-0.3)
    assert EcmsLaw(MODEL).engine_off_interval_w(dip, E_S) is not None  # the dip alone: EV
    assert EcmsLaw(MODEL).engine_off_interval_w(cruise_demand(law.law, dip), E_S) is None
    assert law.stop_blocked(dip, E_S)
    assert not law.stop_blocked(dataclasses.replace(dip, p_d_w=-500.0), E_S)
    slow = next(d for d in NEDC if 2.0 < d.speed_mps < 5.0 and d.p_d_w >= 0.0)
    assert not law.stop_blocked(slow, E_S)
    assert law.decide(dip, E_S, 1e-9, EngineState(True, 100.0)).engine_on  # off cheaper, kept


def test_a_guarded_engine_runs_at_the_stops_battery_power() -> None:
    """(E13): where (E12) keeps a running engine the costs would stop, P_s is the engine-off
    branch's (59), clipped to the engine-on interval (52), not the on-branch optimum (which
    charges); a stop the guard does not block is the engine-off decision itself."""
    fast = max(NEDC, key=lambda d: d.speed_mps)
    dip = dataclasses.replace(fast, p_d_w=500.0, accel_mps2=-0.3)
    plain = EcmsLaw(MODEL)
    seen = 0
    for lam in (1e-9, 0.5 * LAM, LAM):
        off = plain.solve_engine_off(dip, E_S, lam)
        on = plain.solve_engine_on(dip, E_S, lam)
        lo_hi = plain.engine_on_interval_w(dip, E_S)
        assert off is not None and on is not None and lo_hi is not None
        law = _law()
        if off.cost_gps - on.cost_gps >= -law.penalty_gps(EngineState(True, 100.0)):
            continue  # the costs keep it on: (E13) does not act
        got = law.decide(dip, E_S, lam, EngineState(True, 100.0))
        p_s = min(max(off.p_s_w, lo_hi[0]), lo_hi[1])
        assert got.engine_on and got.p_s_w == p_s and got.p_s_w != on.p_s_w
        assert got.fuel_rate_gps == plain.engine_on_cost(dip, p_s, lam)[1]
        seen += 1
    assert seen


def test_cruise_demand_is_the_road_load_without_inertia() -> None:
    d = next(d for d in NEDC if d.accel_mps2 > 0.5 and d.gear > 0)
    c = cruise_demand(EcmsLaw(MODEL), d)
    ch = VEHICLE.chassis
    assert c.accel_mps2 == 0.0 and c.p_d_w < d.p_d_w
    inertia_w = ch.mass_kg * d.accel_mps2 * d.speed_mps / VEHICLE.transmission.efficiency
    assert d.p_d_w - c.p_d_w == pytest.approx(inertia_w, rel=1e-9)
    assert c.tau_d_nm * c.omega_d_radps == pytest.approx(c.p_d_w, rel=1e-12)
