"""The DP on any drive (docs/shortfall.md): served as the plant serves it, or relaxed."""

from __future__ import annotations

import numpy as np
import pytest

from hev_em.cycles import load_cycle
from hev_em.cycles.cycle import Cycle
from hev_em.dp import DpInfeasibleError, solve_dp
from hev_em.model.demand import demand_series
from hev_em.model.factory import make_topology
from hev_em.model.params import load_vehicle
from hev_em.share import default_vehicle_path
from hev_em.sim.simulate import simulate
from hev_em.strategy.controller import BaselineStrategy


def _model(name: str):  # noqa: ANN202 - a Topology
    return make_topology(load_vehicle(default_vehicle_path().parent / name))


def test_us06_step_beyond_the_p_hev_is_served_as_the_plant_serves_it() -> None:
    """US06 step 185 asks more than engine plus MG: the exact DP refuses, relax answers and
    books the same shortfall as the plant's fallback (the baseline gets it there too)."""
    model = _model("p_hev_midsize.yaml")
    demand = demand_series(model.vehicle, load_cycle("us06"))
    with pytest.raises(DpInfeasibleError, match="step 185"):
        solve_dp(model, demand, 1e-3)
    dp = solve_dp(model, demand, 1e-3, relax=True)
    assert dp.violations == []
    assert dp.relaxed is not None and dp.relaxed["forced_steps"] == 1
    assert abs(dp.soe_end - model.vehicle.strategy.soe_ref) < 1e-3
    base = simulate(model, demand, BaselineStrategy(model))
    short, ref = dp.run.shortfall(), base.shortfall()
    assert short["shortfall_steps"] == ref["shortfall_steps"] == 1
    assert np.flatnonzero(dp.run["p_short_w"])[0] == 185
    assert short["shortfall_energy_j"] == pytest.approx(ref["shortfall_energy_j"], rel=1e-12)
    assert short["shortfall_max_power_w"] > 1e3
    assert 0.0 < short["shortfall_max_speed_mps"] < demand.steps()[185].speed_mps
    assert int(dp.run["fallback"][185]) == 1  # the plant's own fallback, not a DP invention


def test_window_that_cannot_be_kept_is_a_violation_with_step_and_amount() -> None:
    """250 km/h on the S-HEV: generator plus battery cannot hold the SOE above 0.3."""
    model = _model("s_hev.yaml")
    t = np.arange(121, dtype=float)
    v = np.minimum(3.0 * t, 70.0)
    v[-10:] = np.linspace(70.0, 0.0, 10)
    demand = demand_series(model.vehicle, Cycle("flat_out", t, v, np.zeros_like(t)))
    with pytest.raises(DpInfeasibleError):
        solve_dp(model, demand, 2e-3)
    dp = solve_dp(model, demand, 2e-3, relax=True)
    kinds = {x["constraint"]: x for x in dp.violations}
    win = kinds["soe_window"]
    soe = dp.run["soe"]
    k = int(np.argmin(soe))
    assert win["step"] == k
    assert win["amount_soe"] == pytest.approx(0.3 - soe[k], abs=1e-12)
    assert win["amount_soe"] > 0.05 and f"step {k}" in win["message"]
    assert kinds["end"]["amount_soe"] == pytest.approx(dp.soe_end - 0.6, abs=1e-12)
    assert dp.run.shortfall()["shortfall_steps"] > 0
    assert dp.to_run().summary()["violations"] == dp.violations


def test_unreachable_end_ends_at_the_closest_reachable_soe() -> None:
    """Three idle seconds cannot charge to 0.8: the best run charges as far as it can."""
    model = _model("p_hev_midsize.yaml")
    t = np.arange(4, dtype=float)
    demand = demand_series(model.vehicle, Cycle("idle", t, np.zeros(4), np.zeros(4)))
    dp = solve_dp(model, demand, 1e-3, soe_ref=0.8, relax=True)
    (end,) = dp.violations
    assert end["constraint"] == "end" and end["amount_soe"] < 0.0
    assert dp.soe_end > 0.75 + 1e-3  # it did charge, toward the target
    # a node higher would have been unreachable: the exact DP there is infeasible
    with pytest.raises(DpInfeasibleError):
        solve_dp(model, demand, 1e-3, soe_ref=dp.soe_end + 2e-3)


def test_relax_changes_nothing_where_the_problem_is_feasible() -> None:
    model = _model("p_hev_midsize.yaml")
    demand = demand_series(model.vehicle, load_cycle("nedc"))
    a = solve_dp(model, demand, 1e-3)
    b = solve_dp(model, demand, 1e-3, relax=True)
    assert b.fuel_g == a.fuel_g and b.value_g == a.value_g and b.violations == []
    assert np.array_equal(a.run["e_s_j"], b.run["e_s_j"])
