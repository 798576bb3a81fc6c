"""The law with engine starts, (E4)-(E6), (E10)-(E11) of docs/engine_starts.md, on single
ticks: it holds inside a minimum time whatever the costs say, charges a start's share to a
switch, averages the advantage of running, and is the law (61) itself with free starts."""

from __future__ import annotations

import pytest

from hev_em.cycles import load_cycle
from hev_em.model.demand import demand_series
from hev_em.model.engine_state import EngineState
from hev_em.model.factory import make_topology
from hev_em.model.paper import paper_vehicle
from hev_em.model.params import load_vehicle
from hev_em.share import default_vehicle_path
from hev_em.strategy.ecms import EcmsLaw
from hev_em.strategy.starts import StartAwareLaw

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
        stop = not law.decide(d, E_S, lam, free_on).engine_on
        start = law.decide(d, E_S, lam, free_off).engine_on
        g = off.cost_gps - on.cost_gps
        assert stop == (g < -law.penalty_gps(free_on))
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
