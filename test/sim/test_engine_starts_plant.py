"""The plant owns the engine state: it charges the start fuel and keeps the minimum times
(docs/engine_starts.md), holding and flagging a command that would break them."""

from __future__ import annotations

from hev_em.cycles import load_cycle
from hev_em.model.demand import Demand, demand_series
from hev_em.model.factory import make_topology
from hev_em.model.params import load_vehicle
from hev_em.share import default_vehicle_path
from hev_em.sim.plant import Plant
from hev_em.strategy.ecms import EcmsLaw

VEHICLE = load_vehicle(default_vehicle_path())
MODEL = make_topology(VEHICLE)
NEDC = demand_series(VEHICLE, load_cycle("nedc")).steps()
STANDSTILL = NEDC[0]  # idling: both engine states serve it


def _at(k: int) -> Demand:
    return NEDC[k]


def _cmd(d: Demand, plant: Plant, on: bool) -> tuple[bool, float]:
    act = MODEL.actuators(d, on, 0.0 if on else MODEL.engine_off_limits_w(d, plant.e_s_j)[0])
    return on, act.p_em_w


def test_a_start_costs_start_fuel_once() -> None:
    plant = Plant(MODEL)
    s = plant.step(STANDSTILL, *_cmd(STANDSTILL, plant, True))
    e = VEHICLE.engine
    assert s.engine_starts == 1 and plant.engine.on and plant.engine.for_s == STANDSTILL.dt_s
    assert s.fuel_total_g == s.flow.fuel_rate_gps * STANDSTILL.dt_s + e.start_fuel_g
    s2 = plant.step(STANDSTILL, *_cmd(STANDSTILL, plant, True))
    assert s2.engine_starts == 1
    assert s2.fuel_total_g == s.fuel_total_g + s2.flow.fuel_rate_gps * STANDSTILL.dt_s


def test_a_stop_inside_min_on_is_held_counted_and_flagged() -> None:
    plant = Plant(MODEL)
    plant.step(STANDSTILL, *_cmd(STANDSTILL, plant, True))
    n_held = 0
    while plant.engine.for_s < VEHICLE.engine.min_on_s:
        s = plant.step(STANDSTILL, *_cmd(STANDSTILL, plant, False))
        assert s.engine_held and s.flow.engine_on and "minimum on-time" in s.reason
        n_held += 1
    assert n_held == round(VEHICLE.engine.min_on_s / STANDSTILL.dt_s) - 1
    assert plant.held_steps == n_held
    s = plant.step(STANDSTILL, *_cmd(STANDSTILL, plant, False))  # min_on_s has passed
    assert not s.engine_held and not s.flow.engine_on


def test_a_start_inside_min_off_is_held_unless_engine_off_cannot_serve() -> None:
    plant = Plant(MODEL)
    for _ in range(round(VEHICLE.engine.min_on_s)):
        plant.step(STANDSTILL, *_cmd(STANDSTILL, plant, True))
    plant.step(STANDSTILL, *_cmd(STANDSTILL, plant, False))
    s = plant.step(STANDSTILL, *_cmd(STANDSTILL, plant, True))  # 1 s after the stop
    assert s.engine_held and not s.flow.engine_on and "minimum off-time" in s.reason
    # A demand beyond the MG alone: the engine must start, the minimum is broken, counted.
    law = EcmsLaw(MODEL)
    hard = next(d for d in NEDC if law.engine_off_interval_w(d, plant.e_s_j) is None)
    plant = Plant(MODEL)
    for _ in range(round(VEHICLE.engine.min_on_s)):
        plant.step(STANDSTILL, *_cmd(STANDSTILL, plant, True))
    plant.step(STANDSTILL, *_cmd(STANDSTILL, plant, False))
    act = MODEL.actuators(hard, True, 0.0)
    s = plant.step(hard, True, act.p_em_w)
    assert s.flow.engine_on and not s.engine_held and plant.broken_steps == 1
    assert "minimum time broken" in s.reason


def test_the_fallback_keeps_a_stopped_engine_off_inside_min_off() -> None:
    plant = Plant(MODEL)
    for _ in range(round(VEHICLE.engine.min_on_s)):
        plant.step(STANDSTILL, *_cmd(STANDSTILL, plant, True))
    plant.step(STANDSTILL, *_cmd(STANDSTILL, plant, False))
    s = plant.step(STANDSTILL, None, None)  # no command: the fallback would start it
    assert s.fallback and s.engine_held and not s.flow.engine_on
