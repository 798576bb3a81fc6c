"""Benchmark of the online law: cost per tick, and the offline NEDC run.

Run: `source env.sh && python bench/bench_law.py`. Writes bench/results/law.md.
Targets (issue 4): <= 30 us median per tick; >= 25,000 simulated s per wall s.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import numpy as np

from hev_em.cycles import load_cycle
from hev_em.model.demand import demand_series
from hev_em.model.parallel_hybrid import ParallelHybrid
from hev_em.model.params import load_vehicle
from hev_em.share import default_vehicle_path
from hev_em.sim.simulate import simulate
from hev_em.strategy.controller import EcmsStrategy, pi_lambda_from_config
from hev_em.strategy.ecms import EcmsLaw

REPEATS = 15


def main() -> None:
    vehicle = load_vehicle(default_vehicle_path())
    model = ParallelHybrid(vehicle)
    demand = demand_series(vehicle, load_cycle("nedc"))
    steps = demand.steps()
    run = simulate(model, demand, EcmsStrategy(model, pi_lambda_from_config(model)))
    e_s = np.concatenate([[run.e_s0_j], run["e_s_j"][:-1]]).tolist()
    lam = run["lambda_gpj"].tolist()
    law = EcmsLaw(model)
    per_tick: list[float] = []
    clock = time.perf_counter_ns
    for _ in range(REPEATS):
        for d, e, la in zip(steps, e_s, lam, strict=True):
            t0 = clock()
            law.decide(d, e, la)
            per_tick.append((clock() - t0) / 1e3)
    ticks = np.array(per_tick)
    walls = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        simulate(model, demand, EcmsStrategy(model, pi_lambda_from_config(model)))
        walls.append(time.perf_counter() - t0)
    wall = statistics.median(walls)
    sim_s = float(np.sum(demand.dt_s))
    lines = [
        "# Online law benchmark (NEDC, default P-HEV, PI lambda)",
        "",
        f"- law (51)-(61) per tick: median {np.median(ticks):.2f} us, "
        f"p99 {np.percentile(ticks, 99):.2f} us, over {ticks.size} ticks (target <= 30 us median)",
        f"- offline closed loop (plant + lambda + law) NEDC {sim_s:.0f} s: median wall "
        f"{wall * 1e3:.1f} ms over {REPEATS} runs = {sim_s / wall:,.0f} simulated s per wall s "
        "(target >= 25,000)",
        "",
        "Command: `source env.sh && python bench/bench_law.py` (medians of one run; the machine",
        "is shared, so compare figures measured together).",
    ]
    text = "\n".join(lines) + "\n"
    out = Path(__file__).parent / "results" / "law.md"
    out.parent.mkdir(exist_ok=True)
    out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
