"""Benchmark of the online law per tick and of the offline closed loop, on every topology.

Run (the OpenBLAS variables unset for this command only):

    source env.sh && env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE \
        python bench/bench_law.py [--against REF] [--repeats N]

Writes bench/results/law.md. Each car is its vehicle file (engine starts as the file says)
under the PI lambda (71). Law per tick: EcmsLaw.decide (51)-(61) on every NEDC tick at the
closed loop's E_s and lambda, each tick a fresh Demand (as em_node receives it), median and
p99. Offline: simulate (plant, lambda and law) on UDDS and HWFET, median wall time over
--repeats runs after one warm-up run, as simulated s per wall s. Where FASTSim 3.1 is installed
(bench_fastsim_prius.fastsim_python) its walk() on its own 2016 Prius runs on the same traces
in the same run, beside ours on config/prius_2016_fastsim.yaml, with the ratio. --against REF
measures the git revision REF too (its hev_em, this file's measurement), alternating with this
tree in the same run, and gives the ratios. Targets (issue 15): law <= 10 us median and <= 50 us
p99; offline >= 120,000 simulated s per wall s; >= 2x FASTSim on its Prius.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results" / "law.md"
CARS = {
    "P-HEV": "p_hev_midsize.yaml",
    "S-HEV": "s_hev.yaml",
    "S/P-HEV": "sp_hev.yaml",
    "Prius (S/P-HEV)": "prius_2016_fastsim.yaml",
}
LAW_CARS = ("P-HEV", "S-HEV", "S/P-HEV")
#: Cars whose offline run takes seconds (the power split's per-tick envelope): a third of the
#: repeats (at least one).
SLOW_CARS = ("S/P-HEV", "Prius (S/P-HEV)")
CYCLES = ("udds", "hwfet")
ROUNDS = 2  # --against: the two trees alternate this many times, samples pooled

#: Run in FASTSim's interpreter: stdin {"repeats": n, "traces": {name: [t, v]}}, stdout
#: {name: [walk() wall times, s]} and the version; each walk on a fresh SimDrive.
FASTSIM_CHILD = r"""
import json, sys, time
import fastsim as fsim
job = json.load(sys.stdin)
out = {"version": fsim.__version__}
for name, (t, v) in job["traces"].items():
    walls = []
    for _ in range(job["repeats"]):
        veh = fsim.Vehicle.from_resource("2016_TOYOTA_Prius_Two.yaml")
        cyc = fsim.Cycle.from_dict({"time_seconds": t, "speed_meters_per_second": v})
        sd = fsim.SimDrive(veh, cyc).to_dict()
        sd["sim_params"]["trace_miss_opts"] = "AllowChecked"
        sd = fsim.SimDrive.from_dict(sd)
        t0 = time.perf_counter()
        sd.walk()
        walls.append(time.perf_counter() - t0)
    iters = sd.to_dict()["veh"]["pt_type"]["HEV"].get("soc_bal_iters")
    out[name] = {"walls": walls, "soc_bal_iters": iters}
print(json.dumps(out))
"""


def measure(repeats: int) -> dict[str, dict[str, list[float]]]:
    """Raw samples of this interpreter's hev_em: law ticks (us) and offline walls (s)."""
    import numpy as np

    from hev_em.cycles import load_cycle
    from hev_em.model.demand import demand_series
    from hev_em.model.factory import make_topology
    from hev_em.model.params import load_vehicle
    from hev_em.sim.simulate import simulate
    from hev_em.strategy.controller import EcmsStrategy, pi_lambda_from_config
    from hev_em.strategy.ecms import EcmsLaw

    out: dict[str, dict[str, list[float]]] = {}
    clock = time.perf_counter_ns
    for car, file in CARS.items():
        vehicle = load_vehicle(ROOT / "config" / file)
        model = make_topology(vehicle)
        res: dict[str, list[float]] = {}
        runs = max(1, repeats // 3) if car in SLOW_CARS else repeats
        for cyc in CYCLES:
            demand = demand_series(vehicle, load_cycle(cyc))
            simulate(model, demand, EcmsStrategy(model, pi_lambda_from_config(model)))  # warm-up
            walls = []
            for _ in range(runs):
                t0 = time.perf_counter()
                simulate(model, demand, EcmsStrategy(model, pi_lambda_from_config(model)))
                walls.append(time.perf_counter() - t0)
            res[cyc] = walls
            res[f"{cyc}_sim_s"] = [float(np.sum(demand.dt_s))]
        if car in LAW_CARS:
            demand = demand_series(vehicle, load_cycle("nedc"))
            run = simulate(model, demand, EcmsStrategy(model, pi_lambda_from_config(model)))
            e_s = np.concatenate([[run.e_s0_j], run["e_s_j"][:-1]]).tolist()
            lam = run["lambda_gpj"].tolist()
            law = EcmsLaw(model)
            ticks = []
            for _ in range(max(1, repeats // 3)):
                for d, e, la in zip(demand.steps(), e_s, lam, strict=True):
                    d = type(d)(*(getattr(d, f) for f in d.__slots__))  # fresh, as from DDS
                    t0 = clock()
                    law.decide(d, e, la)
                    ticks.append((clock() - t0) / 1e3)
            res["law_us"] = ticks
        out[car] = res
    return out


def child_env() -> dict[str, str]:
    """This environment without the OpenBLAS variables (benchmarks only, not tests or CI)."""
    drop = ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")
    return {k: v for k, v in os.environ.items() if k not in drop}


def measure_tree(tree: Path, repeats: int) -> dict[str, dict[str, list[float]]]:
    """measure() in a fresh interpreter that imports hev_em from `tree`."""
    code = (
        f"import sys, json; sys.path.insert(0, {str(tree)!r}); "
        f"sys.path.insert(1, {str(ROOT / 'bench')!r}); import bench_law; "
        f"print(json.dumps(bench_law.measure({repeats})))"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=child_env(), check=False
    )
    if proc.returncode != 0:
        raise SystemExit(f"bench_law: measuring {tree} failed: {proc.stderr.strip()[-400:]}")
    return dict(json.loads(proc.stdout.strip().splitlines()[-1]))


def pooled(runs: list[dict[str, dict[str, list[float]]]]) -> dict[str, dict[str, list[float]]]:
    out: dict[str, dict[str, list[float]]] = {}
    for r in runs:
        for car, res in r.items():
            for key, vals in res.items():
                out.setdefault(car, {}).setdefault(key, []).extend(vals)
    return out


def fastsim(repeats: int) -> dict | None:
    sys.path.insert(0, str(ROOT / "bench"))
    from bench_fastsim_prius import fastsim_python

    import hev_em

    py = fastsim_python(None)
    if py is None:
        return None
    traces = {}
    for name in CYCLES:
        c = hev_em.load_cycle(name)
        traces[name] = ([float(x) for x in c.time_s], [float(x) for x in c.speed_mps])
    job = json.dumps({"repeats": repeats, "traces": traces})
    proc = subprocess.run(
        [py, "-c", FASTSIM_CHILD], input=job, capture_output=True, text=True,
        env=child_env(), timeout=1800, check=False,
    )  # fmt: skip
    if proc.returncode != 0:
        raise SystemExit(f"bench_law: fastsim failed: {proc.stderr.strip()[-400:]}")
    out = dict(json.loads(proc.stdout.strip().splitlines()[-1]))
    for name in CYCLES:
        out[name]["sim_s"] = traces[name][0][-1] - traces[name][0][0]
    return out


def pct(vals: list[float], q: float) -> float:
    s = sorted(vals)
    return s[min(len(s) - 1, int(round(q / 100.0 * (len(s) - 1))))]


def speed(res: dict[str, list[float]], cyc: str) -> float:
    return res[f"{cyc}_sim_s"][0] / statistics.median(res[cyc])


def report(now: dict, ref: dict | None, ref_name: str, fs: dict | None, repeats: int) -> str:
    lines = [
        "# Online law and offline closed loop, every topology",
        "",
        "Command: `source env.sh && env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE python "
        f"bench/bench_law.py{f' --against {ref_name}' if ref else ''} --repeats {repeats}`.",
        "Vehicle files as they are (engine starts included), PI lambda (71). Medians of one run",
        "on a machine shared with other jobs: timings are noisy, compare figures of one run.",
        "",
        "Targets (issue 15): law per tick <= 10 us median and <= 50 us p99; offline simulate",
        ">= 120,000 simulated s per wall s on UDDS and HWFET; >= 2x FASTSim 3.1 on its Prius.",
        "",
        "## Law (51)-(61) per tick (EcmsLaw.decide, NEDC ticks, a fresh Demand each)",
        "",
    ]
    if ref:
        lines += [f"| topology | median us | p99 us | {ref_name} median | {ref_name} p99 | "
                  "speed-up (median) |", "|---|---|---|---|---|---|"]  # fmt: skip
    else:
        lines += ["| topology | median us | p99 us | ticks |", "|---|---|---|---|"]
    for car in LAW_CARS:
        t = now[car]["law_us"]
        row = f"| {car} | {statistics.median(t):.2f} | {pct(t, 99):.2f} |"
        if ref:
            r = ref[car]["law_us"]
            row += (f" {statistics.median(r):.2f} | {pct(r, 99):.2f} | "
                    f"{statistics.median(r) / statistics.median(t):.2f}x |")  # fmt: skip
        else:
            row += f" {len(t)} |"
        lines.append(row)
    lines += ["", "## Offline simulate (plant + lambda + law), simulated s per wall s", ""]
    head = "| car | " + " | ".join(f"{c.upper()}" for c in CYCLES)
    if ref:
        head += " | " + " | ".join(f"{c.upper()} {ref_name}" for c in CYCLES) + " | speed-up |"
        lines += [head, "|---" * (1 + 2 * len(CYCLES) + 1) + "|"]
    else:
        lines += [head + " |", "|---" * (1 + len(CYCLES)) + "|"]
    for car in CARS:
        row = f"| {car} | " + " | ".join(f"{speed(now[car], c):,.0f}" for c in CYCLES)
        if ref:
            row += " | " + " | ".join(f"{speed(ref[car], c):,.0f}" for c in CYCLES)
            ups = [speed(now[car], c) / speed(ref[car], c) for c in CYCLES]
            row += " | " + ", ".join(f"{u:.2f}x" for u in ups)
        lines.append(row + " |")
    lines += [
        "",
        f"Median of {repeats * (ROUNDS if ref else 1)} runs after a warm-up "
        f"({max(1, repeats // 3) * (ROUNDS if ref else 1)} for {', '.join(SLOW_CARS)}; the "
        "first run on a DemandSeries also builds its Demand records).",
        "",
        "## FASTSim 3.1 on its 2016 Prius, same traces, same run",
        "",
    ]
    if fs is None:
        lines.append("FASTSim is not installed here (bench_fastsim_prius.fastsim_python): not run.")
    else:
        lines += ["| cycle | FASTSim walk() sim s / wall s | SOC-balance passes | ours (Prius) | "
                  "ours / FASTSim |", "|---|---|---|---|---|"]  # fmt: skip
        for c in CYCLES:
            f_speed = fs[c]["sim_s"] / statistics.median(fs[c]["walls"])
            ours = speed(now["Prius (S/P-HEV)"], c)
            lines.append(f"| {c.upper()} | {f_speed:,.0f} | {fs[c]['soc_bal_iters']} | "
                         f"{ours:,.0f} | {ours / f_speed:.2f}x |")  # fmt: skip
        lines += ["", f"FASTSim {fs['version']}: walk() as bench_fastsim_prius.py runs it "
                  "(charge-balanced by its own passes), median of "
                  f"{repeats} runs on a fresh SimDrive each."]  # fmt: skip
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", help="also measure this git revision (e.g. main)")
    ap.add_argument("--repeats", type=int, default=9, help="offline runs per cycle and tree")
    args = ap.parse_args()
    if args.repeats < 1:
        print("bench_law: --repeats must be at least 1", file=sys.stderr)
        raise SystemExit(2)
    ref = None
    if args.against:
        with tempfile.TemporaryDirectory() as tmp:
            archive = subprocess.run(
                ["git", "-C", str(ROOT), "archive", args.against], capture_output=True, check=False
            )
            if archive.returncode != 0:
                print(f"bench_law: --against {args.against}: not a git revision", file=sys.stderr)
                raise SystemExit(2)
            subprocess.run(["tar", "-x", "-C", tmp], input=archive.stdout, check=True)
            runs_now, runs_ref = [], []
            for _ in range(ROUNDS):
                runs_ref.append(measure_tree(Path(tmp), args.repeats))
                runs_now.append(measure_tree(ROOT, args.repeats))
        now, ref = pooled(runs_now), pooled(runs_ref)
    else:
        now = measure_tree(ROOT, args.repeats)
    text = report(now, ref, args.against or "", fastsim(args.repeats), args.repeats)
    RESULTS.parent.mkdir(exist_ok=True)
    RESULTS.write_text(text, encoding="utf-8")
    print(text)


if __name__ == "__main__":
    main()
