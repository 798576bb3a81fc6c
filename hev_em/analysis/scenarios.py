"""Named experiments: a strategy by name, and the paper's Sim1-Sim7 (Table III).

Sim1 baseline; Sim2 DP; Sim3 constant lambda found by bisection; Sim4 PI
lambda (71); Sim5 = Sim3 with MA and C only; Sim6 = R energy used for MO
only; Sim7 = MO and C, no R. Each Sim3-style run gets its own lambda so that
it ends at SOE_ref, and every figure is also given SOE-corrected.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from hev_em.analysis.lambda_search import find_lambda
from hev_em.model.demand import DemandSeries
from hev_em.model.topology import Topology
from hev_em.sim.run import Run
from hev_em.sim.simulate import simulate
from hev_em.strategy.controller import BaselineStrategy
from hev_em.strategy.factory import make_strategy
from hev_em.strategy.modes import ModeSet

#: The paper's reported reductions against Sim1 (sec. VI), percent.
PAPER_REDUCTION_PCT: dict[str, float | None] = {
    "Sim1": 0.0,
    "Sim2": None,
    "Sim3": 25.0,
    "Sim4": 25.0,
    "Sim5": 1.4,
    "Sim6": 15.8,
    "Sim7": 17.5,
}

SIM_MODES = {"Sim3": "all", "Sim5": "MA,C", "Sim6": "MO,R", "Sim7": "MO,C"}

#: The cycle the paper's reductions were reported on; on any other, the column is n/a.
PAPER_CYCLE = "nedc"


@dataclass
class SimRow:
    """One row of Table III."""

    name: str
    description: str
    run: Run
    lambda_gpj: float | None  # None: the run has no lambda (baseline, DP); corrected with 0
    residual_soe: float | None = None

    def as_dict(self, base_fuel_g: float) -> dict[str, Any]:
        lam = 0.0 if self.lambda_gpj is None else self.lambda_gpj
        corr = self.run.fuel_corrected_g(lam)
        on_paper_cycle = self.run.cycle.lower() == PAPER_CYCLE
        return {
            "sim": self.name,
            "description": self.description,
            "fuel_g": self.run.fuel_g,
            "fuel_corrected_g": corr,
            "reduction_pct": 100.0 * (1.0 - corr / base_fuel_g),
            "paper_reduction_pct": PAPER_REDUCTION_PCT.get(self.name) if on_paper_cycle else None,
            "soe_end": self.run.e_s_end_j / self.run.e_cap_j,
            "lambda_gpj": self.lambda_gpj,
            "residual_soe": self.residual_soe,
            "engine_starts": self.run.engine_periods()["engine_starts"],
            **self.run.shortfall(),
        }


def table3_rows(model: Topology, demand: DemandSeries) -> list[SimRow]:
    """Sim1 and Sim3-Sim7 on one demand (Sim2, DP, is added by the caller)."""
    soe_ref = model.vehicle.strategy.soe_ref
    base = simulate(model, demand, BaselineStrategy(model))
    rows = [SimRow("Sim1", "baseline BL: engine on, battery idle", base, None)]
    descr = {
        "Sim3": "law (61), constant lambda ending at SOE_ref",
        "Sim5": "Sim3 with MA and C only (no MO, no R)",
        "Sim6": "Sim3, R energy used for MO only (no MA, no C)",
        "Sim7": "Sim3 with MO and C (no R, no MA)",
    }
    for name in ("Sim3", "Sim5", "Sim6", "Sim7"):
        s = find_lambda(model, demand, soe_ref, ModeSet.parse(SIM_MODES[name]))
        rows.append(SimRow(name, descr[name], s.run, s.lambda_gpj, s.residual_soe))
        if name == "Sim3":
            pi = simulate(model, demand, make_strategy(model, "ecms-pi"))
            rows.append(SimRow("Sim4", "law (61), PI lambda (71)", pi, pi.lambda_mean_gpj))
    order = {r: i for i, r in enumerate(("Sim1", "Sim2", "Sim3", "Sim4", "Sim5", "Sim6", "Sim7"))}
    return sorted(rows, key=lambda r: order[r.name])


def table3_markdown(rows: list[dict[str, Any]]) -> str:
    """The Table-III comparison beside the paper's reported savings."""
    head = (
        "| sim | strategy | fuel [g] | SOE end | fuel, SOE-corrected [g] | reduction [%] | "
        "paper [%] | lambda [g/J] | starts |\n|---|---|---|---|---|---|---|---|---|\n"
    )
    lines = []
    for r in rows:
        paper = r["paper_reduction_pct"]
        paper_s = (
            "n/a"
            if paper is None
            else (f"~{paper:.1f}" if r["sim"] in ("Sim3", "Sim4") else f"{paper:.1f}")
        )
        lam = r["lambda_gpj"]
        lam_s = "n/a" if lam is None else f"{lam:.4e}"
        lines.append(
            f"| {r['sim']} | {r['description']} | {r['fuel_g']:.2f} | {r['soe_end']:.4f} | "
            f"{r['fuel_corrected_g']:.2f} | {r['reduction_pct']:.2f} | {paper_s} | {lam_s} | "
            f"{r['engine_starts']} |"
        )
    return head + "\n".join(lines) + "\n"
