"""Tune the adaptive PI lambda (ecms-api) on the six bundled cycles only, all three cars.

    source env.sh && python tools/tune_lambda.py [--jobs 2] [--out bench/results/tune_lambda.md]

One set of dimensionless settings for every car (docs/lambda_adaptation.md, (A5)): a grid
over the closed-loop time tau, the integral time t_i and the horizon T_h of the lambda
estimate (the mechanical-energy share s and the stop deceleration are held at physical
values: a scan of them on the P-HEV alone moved J by less than the gains did).
Each set runs the 18 cycle x car pairs; its score is the worst normalised miss

    J = max over runs of max(|SOE(t_e) - SOE_ref| / 0.02, gap_to_DP / 1 %)

(DP where it is feasible; a run leaving the SOE window scores infinity), ties broken by the
mean gap. The minimax keeps the largest margin to the bands of issue 12 in-sample, which is
what is asked to carry over to drives not seen. The validation corpus is never read here.
The grade settings (height_tau, guard) cannot be tuned on flat cycles: they are set from
physics (docs/lambda_adaptation.md) and are not searched.
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

import bench_charge_sustaining as bcs  # noqa: E402

#: Round 1 (12 settings): tau in (75, 150, 300), t_i in (0, 600), T_h in (300, 900); J fell
#: with tau to 75 s and was lower without the integral and at T_h 900 s. Round 2 refines
#: there (`--round 2`, the default).
ROUNDS: dict[int, dict[str, tuple[float, ...]]] = {
    1: {
        "api_tau_s": (75.0, 150.0, 300.0),
        "api_ti_s": (0.0, 600.0),
        "api_horizon_s": (300.0, 900.0),
        "api_mech_share": (0.35,),
    },
    2: {
        "api_tau_s": (50.0, 75.0, 100.0, 120.0),
        "api_ti_s": (0.0,),
        "api_horizon_s": (900.0, 1800.0),
        "api_mech_share": (0.35,),
    },
}


def score(rows: list[bcs.Row]) -> tuple[float, float]:
    """(J, mean gap %) of one setting over its runs."""
    worst, gaps = 0.0, []
    for r in rows:
        if not r.in_window:
            return math.inf, math.inf
        worst = max(worst, r.end_err / bcs.END_BAND)
        if r.gap_pct is not None:
            worst = max(worst, r.gap_pct / bcs.GAP_BAND_PCT)
            gaps.append(r.gap_pct)
    return worst, sum(gaps) / len(gaps)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--soe-res", type=float, default=5e-4)
    ap.add_argument("--round", type=int, default=2, choices=sorted(ROUNDS))
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    grid = ROUNDS[args.round]
    out = args.out or ROOT / "bench" / "results" / f"tune_lambda_round{args.round}.md"
    t0 = time.perf_counter()
    cycles = list(bcs.BUNDLED)
    cache = bcs.fill_dp_cache(
        [(v, c, args.soe_res) for v in bcs.VEHICLES for c in cycles], args.jobs
    )
    sets = [dict(zip(grid, vals, strict=True)) for vals in itertools.product(*grid.values())]
    jobs: list[Any] = [
        (v, c, "ecms-api", cache[bcs._key(v, c, args.soe_res)], s)
        for s in sets
        for v in bcs.VEHICLES
        for c in cycles
    ]
    with ProcessPoolExecutor(args.jobs) as pool:
        rows = list(pool.map(bcs.run_strategy, jobs, chunksize=6))
    n = len(bcs.VEHICLES) * len(cycles)
    results = []
    for i, s in enumerate(sets):
        rs = rows[i * n : (i + 1) * n]
        j, mean_gap = score(rs)
        worst_end = max(r.end_err for r in rs)
        worst_gap = max((r.gap_pct for r in rs if r.gap_pct is not None), default=math.nan)
        results.append((j, mean_gap, worst_end, worst_gap, s))
    results.sort(key=lambda x: (x[0], x[1]))
    lines = [
        f"# Tuning of ecms-api on the six bundled cycles (in-sample only), round {args.round}\n",
        f"`python tools/tune_lambda.py --round {args.round}`: "
        f"{len(sets)} settings x {n} cycle-car runs, "
        f"DP at soe_res {args.soe_res:g}, {time.perf_counter() - t0:.0f} s wall. "
        "J = worst of |end SOE error| / 0.02 and gap / 1 % (lower is better).\n",
        "| rank | tau s | t_i s | T_h s | J | worst end-SOE error | worst gap % | mean gap % |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for k, (j, mg, we, wg, s) in enumerate(results, 1):
        lines.append(
            f"| {k} | {s['api_tau_s']:g} | {s['api_ti_s']:g} | {s['api_horizon_s']:g} | "
            f"{j:.3f} | {we:.4f} | {wg:.2f} | {mg:.2f} |"
        )
    lines.append("\nPer run of the best setting (end SOE / gap %):\n")
    best = results[0][4]
    k = sets.index(best)
    for r in rows[k * n : (k + 1) * n]:
        gap = "DP infeasible" if r.gap_pct is None else f"{r.gap_pct:.2f} %"
        lines.append(f"- {r.vehicle} {r.drive}: SOE end {r.soe_end:.4f}, gap {gap}")
    text = "\n".join(lines) + "\n"
    out.write_text(text)
    print("\n".join(lines[:20]))


if __name__ == "__main__":
    main()
