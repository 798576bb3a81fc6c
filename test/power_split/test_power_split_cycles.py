"""The S/P-HEV over whole cycles: the planetary set at every step, the offline wall time.

Balances, energy books, charge sustaining and the DP benchmark on every car: test/topologies.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from topologies.cases import CYCLES, PROFILES, car_demand, car_model, car_run

from hev_em.model.demand import DemandSeries
from hev_em.model.power_split import PowerSplitHybrid
from hev_em.model.topology import Actuators
from hev_em.sim.plant import Plant, PlantStep
from hev_em.sim.run import Run
from hev_em.sim.simulate import simulate
from hev_em.strategy.factory import make_strategy


@pytest.fixture(scope="module")
def sp_model() -> PowerSplitHybrid:
    m = car_model("sp_hev")
    assert isinstance(m, PowerSplitHybrid)
    return m


@pytest.fixture(scope="module")
def sp_demands() -> dict[str, DemandSeries]:
    return {c: car_demand("sp_hev", c) for c in CYCLES}


@pytest.fixture(scope="module", params=["baseline", "ecms", "ecms-pi"])
def nedc_steps(
    request: pytest.FixtureRequest,
    sp_model: PowerSplitHybrid,
    sp_demands: dict[str, DemandSeries],
) -> tuple[Run, list[PlantStep]]:
    """A NEDC run and, step by step, what the plant applied (with both MG set-points)."""
    lam = PROFILES["sp_hev"].nedc_lambda_gpj if request.param == "ecms" else None
    d = sp_demands["nedc"]
    run = car_run("sp_hev", "nedc", request.param)
    strategy = make_strategy(sp_model, request.param, lam)
    plant = Plant(sp_model)
    steps = []
    for dk in d.steps():
        cmd = strategy.step(dk, plant.e_s_j, plant.engine)  # as the runner calls it
        steps.append(plant.step(dk, cmd.engine_on, cmd.p_em_w, cmd.p_em1_w, cmd.p_em2_w))
    return run, steps


def test_planetary_set_balances_every_step(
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
    assert np.all(r["p_slip_w"] == 0.0)  # no clutch
    # omega_d = 0 implies S = 0 for the law (the baseline idles by definition).
    if r.strategy != "baseline":
        assert np.all(r["engine_on"][d.omega_d_radps == 0.0] == 0)
    # The stepwise replay is the runner's run, bit for bit.
    np.testing.assert_array_equal(r["fuel_rate_gps"], [s.flow.fuel_rate_gps for s in steps])


def test_offline_wall_time(sp_model: PowerSplitHybrid, sp_demands: dict[str, DemandSeries]) -> None:
    d = sp_demands["nedc"]
    fresh = PowerSplitHybrid(sp_model.vehicle)  # no cached engine-on contexts
    t0 = time.perf_counter()
    simulate(fresh, d, make_strategy(fresh, "ecms-pi"))
    assert time.perf_counter() - t0 < 10.0  # ~1 s here: "a few seconds" with headroom
