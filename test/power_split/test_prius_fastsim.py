"""FASTSim's 2016 Prius as our S/P-HEV (config/prius_2016_fastsim.yaml, docs/idealisations.md):
the map is FASTSim's efficiency curve (F1), and our law lands at 80-100 % of FASTSim's fuel
on UDDS, HWFET and WLTC 3b (the figures FASTSim 3.1 gives, bench/bench_fastsim_prius.py)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from hev_em.cycles import load_cycle
from hev_em.model.demand import demand_series
from hev_em.model.factory import make_topology
from hev_em.model.params import load_vehicle
from hev_em.sim.simulate import simulate
from hev_em.strategy.factory import make_strategy

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "bench"))
import bench_fastsim_prius as bench  # noqa: E402

#: FASTSim 3.1, fc.eff_interp_from_pwr_out of 2016_TOYOTA_Prius_Two.yaml (issue 17).
EFF_GRID = [0.0, 0.005, 0.015, 0.04, 0.06, 0.10, 0.14, 0.20, 0.40, 0.60, 0.80, 1.00]
EFF = [0.08, 0.10, 0.26, 0.33, 0.355, 0.37, 0.38, 0.38, 0.35, 0.34, 0.33, 0.32]


def test_the_map_is_fastsims_efficiency_over_power() -> None:
    v = load_vehicle(bench.VEHICLE)
    m = v.engine_map
    assert m is not None
    w = np.asarray(m.speed_radps)[:, None]
    tau = np.asarray(m.torque_nm)[None, :]
    p = np.minimum(w * tau, 71000.0)
    fuel = np.asarray(m.fuel_gps)
    pos = p > 0.0
    eff = p[pos] / (fuel[pos] * v.engine.h_f_jpg)
    np.testing.assert_allclose(eff, np.interp(p[pos] / 71000.0, EFF_GRID, EFF), atol=2e-3)
    assert np.all(fuel[~pos] == 0.0)  # no idle fuel, as FASTSim's pwr_idle_fuel_watts
    assert (
        max(t * s for t, s in zip(m.torque_max_nm, m.speed_radps, strict=True)) <= 71000.0 * 1.001
    )  # 0.1 N m rounding


@pytest.mark.slow
@pytest.mark.parametrize("cycle", bench.CYCLES)
def test_our_law_lands_within_80_to_100_percent_of_fastsim(cycle: str) -> None:
    v = load_vehicle(bench.VEHICLE)
    model = make_topology(v)
    demand = demand_series(v, load_cycle(cycle))
    run = simulate(model, demand, make_strategy(model, "ecms-pi"))
    s = run.summary()
    assert s["fallback_steps"] == 0 and s["clamped_steps"] == 0 and s["shortfall_steps"] == 0
    corrected_j = run.fuel_corrected_g(run.lambda_mean_gpj) * v.engine.h_f_jpg
    l_per_100km = corrected_j / bench.J_PER_L / (run.distance_m / 1000.0) * 100.0
    ratio = l_per_100km / bench.QUOTED[cycle]
    assert bench.BAND[0] <= ratio <= bench.BAND[1], (l_per_100km, ratio)
    assert abs(float(run["soe"][-1]) - v.strategy.soe_ref) <= 0.07  # the PI stays near
