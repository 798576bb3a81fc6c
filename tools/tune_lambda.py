"""Tune the adaptive PI lambda (ecms-api) on the six bundled cycles only, all three cars.

    source env.sh && python tools/tune_lambda.py [--round 4] [--jobs 2] [--out FILE.md]

One set of dimensionless settings for every car (docs/lambda_adaptation.md, (A5)): a grid
over the closed-loop time tau, the integral time t_i and the horizon T_h of the lambda
estimate (the mechanical-energy share s and the stop deceleration are held at physical
values: a scan of them on the P-HEV alone moved J by less than the gains did).
Each set runs the 18 cycle x car pairs; its score is the worst normalised miss

    J = max over runs of max(|SOE(t_e) - SOE_ref| / 0.02, gap_to_DP / 1 %)

(DP as `hev-em validate` computes it, where it ends at SOE_ref; a run leaving the SOE window
scores infinity), ties broken by the mean gap. From round 4 on the gap term is the excess
over ecms-pi's gap on the same cycle and car: both laws pay the vehicles' engine start costs,
which the lambda loop does not decide. The minimax keeps the largest margin to the bands of
issue 12 in-sample, which is what is asked to carry over to drives not seen. The validation
corpus is never read here.
The grade settings (the potential share, height_tau, guard) cannot be tuned on flat cycles:
they are set by argument (docs/lambda_adaptation.md) and are not searched.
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
#: there (`--round 2`).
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
    # Round 3 (bench/results/tune_lambda_round3.md; after the engine start costs entered the
    # vehicles, DP as `hev-em validate`) scanned tau with an at-rest bias that scored worse
    # at every tau; that term is not in the code any more, so the round is not re-runnable.
    # The gap is scored as the excess over ecms-pi's on the same cycle, the part lambda causes.
    # Round 4: the band term (A8) (kappa of round 3 dropped: it scored worse at every tau).
    4: {
        "api_tau_s": (50.0, 100.0),
        "api_band_soe": (0.0, 0.01, 0.015),
        "api_band_tol": (0.1, 0.3),
        "api_ti_s": (0.0,),
        "api_horizon_s": (1800.0,),
        "api_mech_share": (0.35,),
    },
}

#: Rounds whose gap is scored against ecms-pi's on the same run (see ROUNDS[3]).
RELATIVE_GAP_ROUNDS = (4,)


def score(rows: list[bcs.Row], ref_gap: list[float] | None = None) -> tuple[float, float]:
    """(J, mean gap %) of one setting over its runs; with `ref_gap` (ecms-pi's gap on the
    same runs) the gap term is the excess over it."""
    worst, gaps = 0.0, []
    for i, r in enumerate(rows):
        if not r.in_window:
            return math.inf, math.inf
        worst = max(worst, r.end_err / bcs.END_BAND)
        if r.gap_pct is not None:
            gap = r.gap_pct - (ref_gap[i] if ref_gap is not None else 0.0)
            worst = max(worst, gap / bcs.GAP_BAND_PCT)
            gaps.append(gap)
    return worst, sum(gaps) / len(gaps) if gaps else math.nan


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--soe-res", type=float, default=5e-4)
    ap.add_argument("--round", type=int, default=4, choices=sorted(ROUNDS))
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
    ref_jobs: list[Any] = [
        (v, c, "ecms-pi", cache[bcs._key(v, c, args.soe_res)], None)
        for v in bcs.VEHICLES
        for c in cycles
    ]
    with ProcessPoolExecutor(args.jobs) as pool:
        rows = list(pool.map(bcs.run_strategy, jobs, chunksize=6))
        ref_rows = list(pool.map(bcs.run_strategy, ref_jobs))
    ref_gap = None
    if args.round in RELATIVE_GAP_ROUNDS:
        ref_gap = [r.gap_pct if r.gap_pct is not None else 0.0 for r in ref_rows]
    n = len(bcs.VEHICLES) * len(cycles)
    results = []
    for i, s in enumerate(sets):
        rs = rows[i * n : (i + 1) * n]
        j, mean_gap = score(rs, ref_gap)
        worst_end = max(r.end_err for r in rs)
        worst_gap = max((r.gap_pct for r in rs if r.gap_pct is not None), default=math.nan)
        results.append((j, mean_gap, worst_end, worst_gap, s))
    results.sort(key=lambda x: (x[0], x[1]))
    lines = [
        f"# Tuning of ecms-api on the six bundled cycles (in-sample only), round {args.round}\n",
        f"`python tools/tune_lambda.py --round {args.round}`: "
        f"{len(sets)} settings x {n} cycle-car runs, "
        f"DP at soe_res {args.soe_res:g}, {time.perf_counter() - t0:.0f} s wall. "
        "J = worst of |end SOE error| / 0.02 and gap / 1 % (lower is better"
        + ("; gap minus ecms-pi's on the same run" if ref_gap is not None else "")
        + ").\n",
        "| rank | tau s | t_i s | T_h s | e_b | band tol | J | worst end-SOE error | worst gap % | "
        f"mean gap % {'over ecms-pi' if ref_gap is not None else ''} |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for k, (j, mg, we, wg, s) in enumerate(results, 1):
        lines.append(
            f"| {k} | {s['api_tau_s']:g} | {s['api_ti_s']:g} | {s['api_horizon_s']:g} | "
            f"{s.get('api_band_soe', 0.0):g} | "
            f"{s.get('api_band_tol', 0.1):g} | {j:.3f} | {we:.4f} | {wg:.2f} | {mg:.2f} |"
        )
    lines.append("\nPer run of the best setting (end SOE / gap %):\n")
    best = results[0][4]
    k = sets.index(best)
    for r, p in zip(rows[k * n : (k + 1) * n], ref_rows, strict=True):
        gap = "DP not at SOE_ref" if r.gap_pct is None else f"{r.gap_pct:.2f} %"
        pi = ""
        if p.gap_pct is not None:
            pi = f" (ecms-pi: SOE end {p.soe_end:.4f}, gap {p.gap_pct:.2f} %)"
        lines.append(f"- {r.vehicle} {r.drive}: SOE end {r.soe_end:.4f}, gap {gap}{pi}")
    text = "\n".join(lines) + "\n"
    out.write_text(text)
    print("\n".join(lines[:20]))


if __name__ == "__main__":
    main()
