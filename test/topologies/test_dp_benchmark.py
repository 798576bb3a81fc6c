"""DP as the benchmark of the online law on the two-MG cars and the P-HEV's variants beyond
the idealisations over NEDC, WLTC 3b and FTP-75 (the paper P-HEV's, with its grid
convergence, is test/dp/test_dp_nedc.py), in the paper's study: free engine starts
(hev_em.model.paper; with starts: test_engine_starts.py).

The DP ends at SOE_ref without a clamp or fallback; Sim3 (constant lambda ending at SOE_ref)
is within the car's band of the DP either way, SOE-corrected with Sim3's lambda; the DP saves
more than 15 % against the baseline (5 % with the engine's drag while off).
"""

from __future__ import annotations

from dataclasses import dataclass

import pytest
from topologies.cases import CYCLES, car_demand, car_run, paper_model

from hev_em.analysis.lambda_search import find_lambda
from hev_em.dp import solve_dp
from hev_em.sim.simulate import simulate
from hev_em.strategy.factory import make_strategy


@dataclass(frozen=True)
class Band:
    """How close the law and the DP must be, as fractions of the DP's corrected fuel."""

    sim3: float  # |Sim3 / DP - 1|
    #: PI lambda (71) within [-lo, +hi] of the DP, or None when not held to one.
    pi: tuple[float, float] | None
    #: The DP's physical run at most this fraction above its own value (phi's hull gap).
    hull_gap: float | None
    #: The DP saves at least this share against the baseline.
    min_saving: float = 0.15


BANDS = {
    "s_hev": Band(sim3=0.002, pi=None, hull_gap=None),
    # The law is exact on phi's vertices; the DP lands between them and pays the hull gap.
    "sp_hev": Band(sim3=0.005, pi=(0.005, 0.02), hull_gap=0.005),
    # Beyond the idealisations (drag while off, a lossy gearbox; the P2 layout): the law
    # stays exact, so Sim3 meets the DP as on the paper's car (NEDC's P2: bang-bang +0.3 %).
    # With the drag, MO costs the drag too: the DP saves 9.8 % on NEDC (docs/idealisations.md).
    "p1_losses": Band(sim3=0.002, pi=(0.001, 0.005), hull_gap=None, min_saving=0.05),
    "p2_hev": Band(sim3=0.005, pi=(0.001, 0.01), hull_gap=None),
}


@pytest.mark.slow
@pytest.mark.parametrize("cycle", CYCLES)
@pytest.mark.parametrize("car", sorted(BANDS))
def test_dp_is_the_benchmark_of_the_online_law(car: str, cycle: str) -> None:
    model, demand, band = paper_model(car), car_demand(car, cycle), BANDS[car]
    soe_ref = model.vehicle.strategy.soe_ref
    dp = solve_dp(model, demand)
    sim3 = find_lambda(model, demand, soe_ref)
    lam = sim3.lambda_gpj
    assert dp.soe_end == pytest.approx(soe_ref, abs=1e-4)
    summary = dp.run.summary()
    assert summary["fallback_steps"] == 0 and summary["clamped_steps"] == 0
    if band.hull_gap is not None:
        assert dp.fuel_g >= dp.value_g - 1e-6
        assert dp.fuel_g <= dp.value_g * (1.0 + band.hull_gap)
    dp_corr = dp.run.fuel_corrected_g(lam)
    s3_corr = sim3.run.fuel_corrected_g(lam)
    assert abs(s3_corr / dp_corr - 1.0) <= band.sim3
    if band.pi is not None:
        pi = car_run(car, cycle, "ecms-pi", paper=True)
        gap = pi.fuel_corrected_g(pi.lambda_mean_gpj) / dp_corr - 1.0
        assert -band.pi[0] <= gap <= band.pi[1]
    base = simulate(model, demand, make_strategy(model, "baseline")).fuel_g
    assert dp_corr < (1.0 - band.min_saving) * base
