"""Engine starts on every car (docs/engine_starts.md): the paper's free starts give today's
figures bit for bit; with the vehicle files' start fuel and minimum times the plant, the law
and the DP keep them, and the DP stays the benchmark."""

from __future__ import annotations

import functools

import pytest
from topologies.cases import car_demand, car_model, paper_model

from hev_em.dp import DpResult, solve_dp
from hev_em.model.engine_state import StartRules
from hev_em.sim.run import Run
from hev_em.sim.simulate import simulate
from hev_em.strategy.factory import make_strategy

#: NEDC with free starts, as before engine starts were modelled (the invariant figures):
#: ecms-pi on the P-HEV, and the DP (0.005 % grid) on each car, fuel of its forward run.
PAPER_PI_NEDC_G = {"p_hev": 427.9087491104032}
PAPER_DP_NEDC_G = {
    "p_hev": 425.48707237798493,
    "s_hev": 356.66194113545254,
    "sp_hev": 266.3787679510557,
    # The P-HEV beyond the idealisations, as computed before engine starts were modelled.
    "p1_losses": 556.2212962972075,
    "p2_hev": 435.3481079102278,
}


@functools.cache
def _dp(car: str, paper: bool) -> DpResult:
    model = paper_model(car) if paper else car_model(car)
    return solve_dp(model, car_demand(car, "nedc"))


@functools.cache
def _pi(car: str, paper: bool) -> Run:
    model = paper_model(car) if paper else car_model(car)
    return simulate(model, car_demand(car, "nedc"), make_strategy(model, "ecms-pi"))


def test_vehicle_files_have_start_costs(car: str) -> None:
    rules = StartRules.of(car_model(car).vehicle.engine)
    assert rules.start_fuel_g > 0.0 and rules.min_on_s > 0.0 and rules.min_off_s > 0.0
    assert StartRules.of(paper_model(car).vehicle.engine).free


def test_free_starts_give_the_paper_figures_bit_for_bit(car: str) -> None:
    if car in PAPER_PI_NEDC_G:
        assert _pi(car, True).fuel_g == PAPER_PI_NEDC_G[car]
    assert _dp(car, True).fuel_g == PAPER_DP_NEDC_G[car]


def test_free_starts_law_ignores_the_engine_state(car: str) -> None:
    """With free starts the law's commands do not depend on the engine state it is given."""
    model = paper_model(car)
    demand = car_demand(car, "nedc")
    run = _pi(car, True)
    given, unknown = make_strategy(model, "ecms-pi"), make_strategy(model, "ecms-pi")
    rules = StartRules.of(model.vehicle.engine)
    engine, e_s = rules.initial(), run.e_s0_j
    for k, d in enumerate(demand.steps()):
        assert given.step(d, e_s, engine) == unknown.step(d, e_s)
        engine = rules.advance(engine, bool(run["engine_on"][k]), d.dt_s)
        e_s = float(run["e_s_j"][k])


def _assert_keeps_minimum_times(run: Run, rules: StartRules) -> None:
    s = run.summary()
    assert s["engine_on_min_s"] is None or s["engine_on_min_s"] >= rules.min_on_s - 1e-9
    if s["engine_min_time_breaks"] == 0:
        assert s["engine_off_min_s"] is None or s["engine_off_min_s"] >= rules.min_off_s - 1e-9


def test_start_fuel_is_charged_per_start(car: str) -> None:
    """The fuel of a run is its map fuel plus start_fuel_g per start."""
    run = _pi(car, False)
    rules = StartRules.of(car_model(car).vehicle.engine)
    map_fuel = float((run["fuel_rate_gps"] * run.dt_s()).sum())
    starts = run.summary()["engine_starts"]
    assert starts > 0
    assert run.fuel_g == pytest.approx(map_fuel + starts * rules.start_fuel_g, rel=1e-12)


def test_law_keeps_the_minimum_times(car: str) -> None:
    """The law holds inside a minimum time; the plant never has to: a stop is broken only
    where the held engine-off state could not serve the step (counted)."""
    run = _pi(car, False)
    s = run.summary()
    assert s["engine_held_steps"] == 0
    _assert_keeps_minimum_times(run, StartRules.of(car_model(car).vehicle.engine))


@pytest.mark.slow
def test_dp_with_starts_is_the_benchmark(car: str) -> None:
    """The DP keeps every minimum time (no hold, no break), ends at SOE_ref, costs what its
    backward pass said (up to the hull gap of the S/P-HEV), starts fewer times than with free
    starts, and beats the law under the same costs."""
    dp, free = _dp(car, False), _dp(car, True)
    s = dp.run.summary()
    rules = StartRules.of(car_model(car).vehicle.engine)
    assert s["engine_min_time_breaks"] == 0 and s["engine_held_steps"] == 0
    assert s["engine_on_min_s"] >= rules.min_on_s - 1e-9
    assert s["engine_off_min_s"] >= rules.min_off_s - 1e-9
    assert dp.soe_end == pytest.approx(car_model(car).vehicle.strategy.soe_ref, abs=1e-4)
    assert dp.fuel_g == pytest.approx(dp.value_g, rel=5e-3)
    assert s["engine_starts"] <= free.run.summary()["engine_starts"]
    law = _pi(car, False)
    assert dp.run.fuel_corrected_g(law.lambda_mean_gpj) < law.fuel_corrected_g()


@pytest.mark.slow
def test_dp_with_starts_converges_in_soe_resolution(car: str) -> None:
    """0.005 % against 0.0025 %: within 0.05 % (as the free-start DP, test_dp_nedc)."""
    finer = solve_dp(car_model(car), car_demand(car, "nedc"), 2.5e-5)
    assert abs(finer.fuel_g - _dp(car, False).fuel_g) < 5e-4 * finer.fuel_g
