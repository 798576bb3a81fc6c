"""Benchmark: is the lambda adaptation charge-sustaining on drives it was not tuned on?

    source env.sh && python bench/bench_charge_sustaining.py [--strategies ecms-pi,ecms-api]
        [--soe-res 5e-4] [--jobs 2] [--only-dp]

Out-of-sample: every drive of 10 minutes or more in validation/drives/real and
validation/drives/synthetic, on each of the three vehicles. In-sample: the six bundled
cycles the gains were tuned on (tools/tune_lambda.py). Per run: the end-SOE error
|SOE(t_e) - SOE_ref|, whether SOE stayed inside [soe_min, soe_max], and the gap of the
SOE-corrected fuel (hev_em.sim.run, mean lambda) to DP's fuel ending at SOE_ref. Drives
where DP does not end at SOE_ref are counted and skipped, as `hev-em validate` does.

DP does not depend on the strategy, so its fuel is cached in
bench/results/charge_sustaining_dp.json (keyed by vehicle, drive and soe_res).
Writes bench/results/charge_sustaining.md.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results" / "charge_sustaining.md"
DP_CACHE = ROOT / "bench" / "results" / "charge_sustaining_dp.json"
DRIVES = ROOT / "validation" / "drives"
VEHICLES = {"p_hev": "p_hev_midsize.yaml", "s_hev": "s_hev.yaml", "sp_hev": "sp_hev.yaml"}
BUNDLED = ("nedc", "wltc3b", "udds", "ftp75", "hwfet", "us06")
MIN_DURATION_S = 600.0
END_BAND = 0.02  # |SOE(t_e) - SOE_ref|, issue 12
GAP_BAND_PCT = 1.0  # SOE-corrected fuel over DP's, issue 12


@dataclass
class Row:
    """One strategy on one drive and vehicle."""

    vehicle: str
    drive: str
    strategy: str
    duration_s: float
    soe_end: float
    end_err: float
    soe_lo: float
    soe_hi: float
    in_window: bool
    fuel_corr_g: float
    dp_fuel_g: float | None  # None: DP infeasible
    gap_pct: float | None


def corpus_drives(min_duration_s: float = MIN_DURATION_S) -> list[str]:
    """Paths (relative to validation/drives) of real and synthetic drives long enough."""
    from hev_em.cycles import load_cycle

    out = []
    for sub in ("real", "synthetic"):
        for p in sorted((DRIVES / sub).glob("*.csv")):
            c = load_cycle(str(p))
            if c.time_s[-1] - c.time_s[0] >= min_duration_s:
                out.append(f"{sub}/{p.name}")
    return out


def _cycle(drive: str) -> Any:
    from hev_em.cycles import load_cycle

    return load_cycle(drive if drive in BUNDLED else str(DRIVES / drive))


def _model(vehicle: str) -> Any:
    from hev_em.model.factory import make_topology
    from hev_em.model.params import load_vehicle

    return make_topology(load_vehicle(ROOT / "config" / VEHICLES[vehicle]))


def dp_fuel(job: tuple[str, str, float]) -> tuple[str, str, float, float | None, float]:
    """DP's fuel as `hev-em validate` finds it (relax=True, the same coarsening of the SOE
    grid for long drives); None where DP does not end at SOE_ref (or raises)."""
    from hev_em.analysis.validate import DP_AT_REF_TOL, MAX_NODE_STAGES
    from hev_em.dp import solve_dp
    from hev_em.model.demand import demand_series

    vehicle, drive, soe_res = job
    model = _model(vehicle)
    demand = demand_series(model.vehicle, _cycle(drive))
    bat = model.battery
    res = max(soe_res, (bat.soe_max - bat.soe_min) * (demand.n_steps + 1) / MAX_NODE_STAGES)
    t0 = time.perf_counter()
    fuel: float | None = None
    try:
        dp = solve_dp(model, demand, res, progress=False, relax=True)
        at_ref = abs(dp.soe_end - model.vehicle.strategy.soe_ref) <= DP_AT_REF_TOL
        if at_ref and not dp.violations:
            fuel = dp.fuel_g
    except Exception:  # noqa: BLE001 - a DP that cannot answer is counted as not judged
        fuel = None
    return vehicle, drive, soe_res, fuel, time.perf_counter() - t0


#: Bumped when the DP behind the cache changes (2: relax=True and the vehicles' start costs,
#: as `hev-em validate`), so a stale answer is never read.
DP_CACHE_VERSION = 2


def _key(vehicle: str, drive: str, soe_res: float) -> str:
    return f"v{DP_CACHE_VERSION}|{vehicle}|{drive}|{soe_res:g}"


def load_dp_cache() -> dict[str, float | None]:
    return json.loads(DP_CACHE.read_text()) if DP_CACHE.exists() else {}


def fill_dp_cache(
    jobs: Iterable[tuple[str, str, float]], n_jobs: int, log: Callable[[str], None] = print
) -> dict[str, float | None]:
    """DP of every job not in the cache yet; the cache is rewritten after each answer."""
    cache = load_dp_cache()
    todo = [j for j in jobs if _key(*j) not in cache]
    if todo:
        with ProcessPoolExecutor(n_jobs) as pool:
            for vehicle, drive, res, fuel, wall in pool.map(dp_fuel, todo):
                cache[_key(vehicle, drive, res)] = fuel
                DP_CACHE.write_text(json.dumps(cache, indent=0, sort_keys=True))
                log(f"dp {vehicle} {drive}: {fuel} g in {wall:.1f} s")
    return cache


def run_strategy(
    job: tuple[str, str, str, float | None, dict[str, float] | None],
) -> Row:
    """One closed-loop run; `overrides` replace keys of the vehicle's strategy section."""
    from hev_em.model.demand import demand_series
    from hev_em.sim.simulate import simulate
    from hev_em.strategy.factory import make_strategy

    vehicle, drive, strategy, dp_fuel_g, overrides = job
    model = _model(vehicle)
    if overrides:
        from hev_em.model.factory import make_topology

        v = model.vehicle
        model = make_topology(
            v.model_copy(update={"strategy": v.strategy.model_copy(update=overrides)})
        )
    cycle = _cycle(drive)
    run = simulate(model, demand_series(model.vehicle, cycle), make_strategy(model, strategy))
    bat, st = model.battery, model.vehicle.strategy
    soe = run["soe"]
    soe_end = float(soe[-1])
    lo, hi = float(min(soe.min(), run.summary()["soe_start"])), float(soe.max())
    corr = run.fuel_corrected_g()
    gap = None if dp_fuel_g is None else 100.0 * (corr / dp_fuel_g - 1.0)
    return Row(
        vehicle, drive, strategy, float(cycle.time_s[-1] - cycle.time_s[0]), soe_end,
        abs(soe_end - st.soe_ref), lo, hi, lo >= bat.soe_min - 1e-9 and hi <= bat.soe_max + 1e-9,
        corr, dp_fuel_g, gap,
    )  # fmt: skip


def summarise(rows: list[Row]) -> list[dict[str, Any]]:
    """Per vehicle and strategy: judged drives, share within the bands, worst figures."""
    out = []
    for vehicle in VEHICLES:
        for strategy in sorted({r.strategy for r in rows}):
            rs = [r for r in rows if r.vehicle == vehicle and r.strategy == strategy]
            if not rs:
                continue
            judged = [r for r in rs if r.dp_fuel_g is not None]
            gaps = [r.gap_pct for r in judged if r.gap_pct is not None]
            worst = max(judged, key=lambda r: r.end_err, default=None)
            worst_gap = max(judged, key=lambda r: r.gap_pct or -math.inf, default=None)
            out.append(
                {
                    "vehicle": vehicle,
                    "strategy": strategy,
                    "runs": len(rs),
                    "dp_infeasible": len(rs) - len(judged),
                    "judged": len(judged),
                    "within_end": sum(r.end_err <= END_BAND for r in judged),
                    "in_window": sum(r.in_window for r in judged),
                    "within_gap": sum(g <= GAP_BAND_PCT for g in gaps),
                    "all_pass": sum(
                        r.end_err <= END_BAND and r.in_window and (r.gap_pct or 0) <= GAP_BAND_PCT
                        for r in judged
                    ),
                    "worst_end_err": worst.end_err if worst else math.nan,
                    "worst_end_drive": worst.drive if worst else "",
                    "worst_gap_pct": max(gaps, default=math.nan),
                    "worst_gap_drive": worst_gap.drive if worst_gap else "",
                    "mean_gap_pct": sum(gaps) / len(gaps) if gaps else math.nan,
                }
            )
    return out


def summary_table(summ: list[dict[str, Any]]) -> str:
    lines = [
        "| vehicle | strategy | drives judged (DP infeasible) | end within 0.02 | SOE in window | "
        "gap <= 1 % | all three | worst end-SOE error (drive) | worst gap % (drive) | mean gap % |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in summ:
        lines.append(
            f"| {s['vehicle']} | {s['strategy']} | {s['judged']} ({s['dp_infeasible']}) | "
            f"{s['within_end']}/{s['judged']} | {s['in_window']}/{s['judged']} | "
            f"{s['within_gap']}/{s['judged']} | {s['all_pass']}/{s['judged']} | "
            f"{s['worst_end_err']:.4f} ({s['worst_end_drive']}) | "
            f"{s['worst_gap_pct']:.2f} ({s['worst_gap_drive']}) | {s['mean_gap_pct']:.2f} |"
        )
    return "\n".join(lines)


def failures_table(rows: list[Row]) -> str:
    bad = [
        r
        for r in rows
        if r.dp_fuel_g is not None
        and (r.end_err > END_BAND or not r.in_window or (r.gap_pct or 0) > GAP_BAND_PCT)
    ]
    if not bad:
        return "none"
    lines = [
        "| vehicle | strategy | drive | duration h | SOE end | SOE min..max | gap % |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in sorted(bad, key=lambda r: (r.strategy, r.vehicle, r.drive)):
        lines.append(
            f"| {r.vehicle} | {r.strategy} | {r.drive} | {r.duration_s / 3600:.2f} | "
            f"{r.soe_end:.4f} | {r.soe_lo:.3f}..{r.soe_hi:.3f} | {r.gap_pct:.2f} |"
        )
    return "\n".join(lines)


def evaluate(
    drives: list[str],
    strategies: list[str],
    soe_res: float,
    n_jobs: int,
    overrides: dict[str, dict[str, float]] | None = None,
    log: Callable[[str], None] = print,
    vehicles: Iterable[str] = VEHICLES,
) -> list[Row]:
    """DP (cached) and every strategy on every drive and vehicle."""
    vehicles = list(vehicles)
    cache = fill_dp_cache([(v, d, soe_res) for v in vehicles for d in drives], n_jobs, log)
    jobs = [
        (v, d, s, cache[_key(v, d, soe_res)], (overrides or {}).get(v))
        for s in strategies
        for v in vehicles
        for d in drives
    ]
    # Longest first, so the pool does not end on one long drive.
    jobs.sort(key=lambda j: -_cycle(j[1]).time_s[-1])
    with ProcessPoolExecutor(n_jobs) as pool:
        return list(pool.map(run_strategy, jobs))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--strategies", default="ecms-pi,ecms-api")
    ap.add_argument("--soe-res", type=float, default=5e-4)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--only-dp", action="store_true", help="fill the DP cache and stop")
    ap.add_argument("--json", type=Path, help="also write every row here")
    ap.add_argument("--vehicles", default=",".join(VEHICLES), help="subset, comma-separated")
    ap.add_argument(
        "--max-duration-s", type=float, default=math.inf, help="leave out longer drives"
    )
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args()
    strategies = args.strategies.split(",")
    t0 = time.perf_counter()
    drives = [d for d in corpus_drives() if _cycle(d).time_s[-1] <= args.max_duration_s]
    vehicles = args.vehicles.split(",")
    if args.only_dp:
        fill_dp_cache(
            [(v, d, args.soe_res) for v in VEHICLES for d in list(BUNDLED) + drives], args.jobs
        )
        return
    ins = evaluate(list(BUNDLED), strategies, args.soe_res, args.jobs, vehicles=vehicles)
    oos = evaluate(drives, strategies, args.soe_res, args.jobs, vehicles=vehicles)
    wall = time.perf_counter() - t0
    if args.json:
        args.json.write_text(json.dumps([asdict(r) for r in ins + oos], indent=1))
    text = (
        "# Charge sustaining: in-sample (tuning cycles) and out-of-sample (validation corpus)\n\n"
        f"`python bench/bench_charge_sustaining.py --vehicles {args.vehicles}` "
        f"(max duration {args.max_duration_s:g} s; strategies {', '.join(strategies)}; "
        f"DP at soe_res {args.soe_res:g}; {wall:.0f} s "
        f"wall with {args.jobs} processes). Bands of issue 12: end SOE within {END_BAND} of "
        f"SOE_ref, SOE in the window throughout, SOE-corrected fuel within {GAP_BAND_PCT:g} % "
        "of DP's. A drive where DP finds no run ending at SOE_ref is counted, not judged.\n\n"
        "## In-sample: the six bundled cycles (the only data the gains were tuned on)\n\n"
        f"{summary_table(summarise(ins))}\n\nMisses:\n\n{failures_table(ins)}\n\n"
        f"## Out-of-sample: {len(drives)} corpus drives of 10 minutes or more "
        "(validation/drives/real, synthetic)\n\n"
        f"{summary_table(summarise(oos))}\n\nMisses:\n\n{failures_table(oos)}\n"
    )
    args.out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
