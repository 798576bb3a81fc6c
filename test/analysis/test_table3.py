"""The paper's P-HEV study on NEDC: Sim1 and Sim3-Sim7 with the default vehicle."""

from __future__ import annotations

from typing import Any

import pytest

from hev_em.analysis.scenarios import table3_rows
from hev_em.model.demand import DemandSeries
from hev_em.model.factory import make_topology
from hev_em.model.paper import paper_vehicle
from hev_em.model.parallel_hybrid import ParallelHybrid


@pytest.fixture(scope="module")
def table(model: ParallelHybrid, nedc_demand: DemandSeries) -> dict[str, dict[str, Any]]:
    """The study as `hev-em table3` runs it: the paper's free engine starts."""
    rows = table3_rows(make_topology(paper_vehicle(model.vehicle)), nedc_demand)
    base = rows[0].run.fuel_g
    return {r.name: r.as_dict(base) | {"run": r.run} for r in rows}


def test_sim3_saves_18_to_32_percent(table: dict[str, dict[str, Any]]) -> None:
    assert 18.0 <= table["Sim3"]["reduction_pct"] <= 32.0


def test_sim4_is_charge_sustaining_and_close_to_sim3(table: dict[str, dict[str, Any]]) -> None:
    sim3, sim4 = table["Sim3"], table["Sim4"]
    assert abs(sim4["soe_end"] - 0.75) <= 0.02
    assert abs(sim4["fuel_corrected_g"] / sim3["fuel_corrected_g"] - 1.0) <= 0.01


def test_sim3_lambda_search_brackets_the_reference(table: dict[str, dict[str, Any]]) -> None:
    """Bang-bang: the end SOE may jump across 0.75; the correction uses lambda itself."""
    sim3 = table["Sim3"]
    run = sim3["run"]
    corrected = run.fuel_g - sim3["lambda_gpj"] * (run.e_s_end_j - run.e_s0_j)
    assert sim3["fuel_corrected_g"] == pytest.approx(corrected)
    assert sim3["residual_soe"] == pytest.approx(sim3["soe_end"] - 0.75)


def test_mode_exclusion_shows_in_the_runs(table: dict[str, dict[str, Any]]) -> None:
    def t(sim: str, mode: str) -> float:
        s: float = table[sim]["run"].summary()["time_per_mode_s"][mode]
        return s

    assert t("Sim5", "MO") == 0.0 and t("Sim5", "R") == 0.0
    assert t("Sim6", "MA") == 0.0 and t("Sim6", "C") == 0.0 and t("Sim6", "R") > 0.0
    assert t("Sim7", "R") == 0.0 and t("Sim7", "MA") == 0.0 and t("Sim7", "C") > 0.0
    assert t("Sim3", "MO") > 0.0 and t("Sim3", "R") > 0.0
    # MO is where most of the saving comes from (paper, sec. VI).
    assert table["Sim5"]["reduction_pct"] < table["Sim6"]["reduction_pct"]
    assert table["Sim5"]["reduction_pct"] < table["Sim7"]["reduction_pct"]
    assert table["Sim3"]["reduction_pct"] >= max(
        table[s]["reduction_pct"] for s in ("Sim5", "Sim6", "Sim7")
    )


def test_paper_column_and_lambda_are_na_where_they_do_not_apply() -> None:
    """Off NEDC the paper's percentages do not apply; baseline and DP have no lambda."""
    import numpy as np

    from hev_em.analysis.scenarios import SimRow, table3_markdown
    from hev_em.cycles.cycle import Cycle
    from hev_em.model.demand import demand_series
    from hev_em.model.factory import make_topology
    from hev_em.model.params import load_vehicle
    from hev_em.share import default_vehicle_path
    from hev_em.sim.simulate import simulate
    from hev_em.strategy.controller import BaselineStrategy

    model = make_topology(load_vehicle(default_vehicle_path()))
    t = np.arange(31, dtype=float)
    cyc = Cycle("udds", t, np.minimum(t, 10.0), np.zeros_like(t))
    run = simulate(model, demand_series(model.vehicle, cyc), BaselineStrategy(model))
    rows = [SimRow("Sim1", "baseline", run, None), SimRow("Sim3", "law", run, 1e-4)]
    table = [r.as_dict(run.fuel_g) for r in rows]
    assert [r["paper_reduction_pct"] for r in table] == [None, None]
    assert table[0]["lambda_gpj"] is None and table[1]["lambda_gpj"] == 1e-4
    lines = table3_markdown(table).splitlines()[2:]
    # the last column: the run's engine starts (the baseline starts it once)
    assert lines[0].endswith("| n/a | n/a | 1 |") and lines[1].endswith("| n/a | 1.0000e-04 | 1 |")
