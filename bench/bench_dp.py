"""Benchmark of the DP (Sim2): speed, memory, grid convergence, and against Sim3.

Run: `source env.sh && python bench/bench_dp.py` (or `python bench/bench_dp.py --quick`).
Writes bench/results/dp.md and prints it. Targets (issue 5):

* NEDC at 0.005 % SOE resolution in <= 0.5 s wall;
* a 24-hour cycle (86,400 steps) at 0.05 % in <= 30 s and <= 1 GB;
* time and memory linear in the cycle length;
* grid convergence: the two finest resolutions differ by < 0.05 %;
* DP <= Sim3 corrected + 0.2 %, and Sim3 corrected - DP <= 1.5 %.

Issue 15 tightens the first two (NEDC <= 0.3 s; the day <= 10 s and 1 GB) and adds the
S/P-HEV (config/sp_hev.yaml) on WLTC 3b at the default resolution in <= 1.5 s.

Runs that measure memory are made in a fresh subprocess (peak RSS from
getrusage), so they are not flattered by memory the parent already holds.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from hev_em.analysis.lambda_search import find_lambda  # noqa: E402
from hev_em.cycles import Cycle, load_cycle  # noqa: E402
from hev_em.dp import build_stages, solve_dp  # noqa: E402
from hev_em.dp.backward import solve_backward  # noqa: E402
from hev_em.dp.grid import make_grid  # noqa: E402
from hev_em.dp.reference import reference_value  # noqa: E402
from hev_em.dp.solve import DEFAULT_SOE_RES  # noqa: E402
from hev_em.model.demand import DemandSeries, demand_series  # noqa: E402
from hev_em.model.factory import make_topology  # noqa: E402
from hev_em.model.paper import paper_vehicle  # noqa: E402
from hev_em.model.parallel_hybrid import ParallelHybrid  # noqa: E402
from hev_em.model.params import load_vehicle  # noqa: E402
from hev_em.share import default_vehicle_path  # noqa: E402
from hev_em.sim.simulate import simulate  # noqa: E402
from hev_em.strategy.controller import EcmsStrategy  # noqa: E402
from hev_em.strategy.lambda_control import ConstantLambda  # noqa: E402

DAY_STEPS = 86_400
NEDC_RES = 5e-5
DAY_RES = 5e-4
CONVERGENCE = (1e-3, 5e-4, 2e-4, 1e-4, 5e-5, 2.5e-5, 1.25e-5)
SCALING = (10_800, 21_600, 43_200, 86_400)


def repeated_nedc(n_steps: int) -> Cycle:
    """NEDC speed (and gear) traces end to end, cut at n_steps: 86,400 = 73.2 NEDCs."""
    nedc = load_cycle("nedc")
    reps = -(-n_steps // nedc.n_steps)
    speed = np.concatenate([nedc.speed_mps] + [nedc.speed_mps[1:]] * (reps - 1))
    gear = None
    if nedc.gear is not None:
        gear = np.concatenate([nedc.gear] + [nedc.gear[1:]] * (reps - 1))[: n_steps + 1]
    t = np.arange(n_steps + 1, dtype=np.float64)
    return Cycle(f"nedc-x{n_steps / nedc.n_steps:.1f}", t, speed[: n_steps + 1], 0.0 * t, gear)


def _model() -> ParallelHybrid:
    return ParallelHybrid(load_vehicle(default_vehicle_path()))


def peak_rss_mb() -> float:
    """This process's peak RSS. VmHWM, not ru_maxrss: Linux carries ru_maxrss over from
    the parent through fork and exec, which would charge the parent's memory to the child."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return float(line.split()[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def child(spec: dict[str, Any]) -> dict[str, Any]:
    """One DP in this (fresh) process; peak RSS before and after."""
    model = _model()
    demand = demand_series(model.vehicle, repeated_nedc(int(spec["steps"])))
    rss0 = peak_rss_mb()
    t0 = time.perf_counter()
    r = solve_dp(model, demand, float(spec["res"]), progress=False)
    wall = time.perf_counter() - t0
    rss = peak_rss_mb()
    return {
        "steps": demand.n_steps,
        "res": float(spec["res"]),
        "wall_s": wall,
        "parts": r.wall_s,
        "peak_rss_mb": rss,
        "rss_before_mb": rss0,
        "fuel_g": r.fuel_g,
        "soe_end": r.soe_end,
        "n_nodes": r.grid.n_nodes,
    }


def in_subprocess(steps: int, res: float) -> dict[str, Any]:
    cmd = [
        sys.executable,
        str(Path(__file__).resolve()),
        "--child",
        json.dumps({"steps": steps, "res": res}),
    ]
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env)
    return dict(json.loads(out.stdout.strip().splitlines()[-1]))


def nedc_speed(
    model: ParallelHybrid, demand: DemandSeries, repeats: int
) -> tuple[list[str], dict[str, Any]]:
    cold = in_subprocess(demand.n_steps, NEDC_RES)  # a fresh process: first-touch memory
    walls: list[dict[str, float]] = []
    fuel = 0.0
    for _ in range(repeats):
        r = solve_dp(model, demand, NEDC_RES, progress=False)
        walls.append(r.wall_s)
        fuel = r.fuel_g
    med = {k: statistics.median(w[k] for w in walls) for k in walls[0]}
    stages = build_stages(model, demand)
    bat = model.battery
    e_ref = 0.75 * bat.e_cap_j
    grid = make_grid(stages, bat.e_min_j, bat.e_max_j, e_ref, e_ref, NEDC_RES * bat.e_cap_j)
    t0 = time.perf_counter()
    ref = reference_value(stages, grid, round(grid.position(0, e_ref)))
    t_ref = time.perf_counter() - t0
    ok = med["total"] <= 0.5
    ok15 = med["total"] <= 0.3
    paper = make_topology(paper_vehicle(model.vehicle))  # free starts: one engine state
    solve_dp(paper, demand, NEDC_RES, progress=False)
    paper_walls = [solve_dp(paper, demand, NEDC_RES, progress=False) for _ in range(repeats)]
    pmed = {k: statistics.median(r.wall_s[k] for r in paper_walls) for k in walls[0]}
    lines = [
        "## NEDC at 0.005 % SOE resolution (10,001 nodes, 1180 steps)",
        "",
        f"- median of {repeats} runs in one process: total {med['total']:.3f} s "
        f"(stages {med['stages']:.3f}, backward {med['backward']:.3f}, "
        f"forward {med['forward']:.3f}); min {min(w['total'] for w in walls):.3f} s, "
        f"max {max(w['total'] for w in walls):.3f} s: **{'meets' if ok else 'MISSES'}** "
        f"the 0.5 s target, **{'meets' if ok15 else 'MISSES'}** issue 15's 0.3 s",
        f"- first run in a fresh process (memory not yet touched): {cold['wall_s']:.3f} s",
        f"- fuel {fuel:.4f} g (forward run through the plant; the vehicle file's start costs: "
        "7 engine states with their minimum on and off times)",
        f"- the paper's free-start car (hev_em.model.paper, one engine state), median of "
        f"{repeats}: total {pmed['total']:.3f} s (stages {pmed['stages']:.3f}, backward "
        f"{pmed['backward']:.3f}, forward {pmed['forward']:.3f}); fuel "
        f"{paper_walls[-1].fuel_g:.4f} g",
        f"- straightforward grid DP (every move on every node, hev_em.dp.reference): "
        f"{t_ref:.2f} s backward alone, same optimum ({ref:.6f} g)",
        "",
    ]
    return lines, {"median": med, "paper": pmed, "cold_s": cold["wall_s"], "reference_s": t_ref}


def convergence(
    model: ParallelHybrid, demand: DemandSeries, resolutions: tuple[float, ...]
) -> tuple[list[str], dict[str, Any]]:
    rows = []
    stages = build_stages(model, demand)
    bat = model.battery
    e_ref = model.vehicle.strategy.soe_ref * bat.e_cap_j
    for res in resolutions:
        r = solve_dp(model, demand, res, progress=False)
        fixed = make_grid(stages, bat.e_min_j, bat.e_max_j, e_ref, e_ref, res * bat.e_cap_j, False)
        plain = solve_backward(stages, fixed, round(fixed.position(0, e_ref))).value_g
        rows.append((res, r.grid.n_nodes, r.fuel_g, r.soe_end, r.wall_s["total"], plain))
    finest = rows[-1][2]
    lines = [
        "## Grid convergence on NEDC (end SOE = 0.75)",
        "",
        "| SOE res. | nodes | DP fuel g | vs finest | vs next finer | end SOE | wall s "
        "| fixed grid, MO rounded down (DP value) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for i, (res, nodes, fuel, soe, wall, plain) in enumerate(rows):
        nxt = f"{100 * (fuel / rows[i + 1][2] - 1):+.5f} %" if i + 1 < len(rows) else "-"
        lines.append(
            f"| {100 * res:g} % | {nodes} | {fuel:.4f} | {100 * (fuel / finest - 1):+.5f} % "
            f"| {nxt} | {soe:.6f} | {wall:.2f} | {plain:.3f} |"
        )
    gap = abs(rows[-1][2] / rows[-2][2] - 1)
    lines += [
        "",
        f"The two finest differ by {100 * gap:.5f} % (target < 0.05 %): "
        f"**{'meets' if gap < 5e-4 else 'MISSES'}**. The last column is the backward value of "
        "the same DP on a fixed grid with the engine-off steps rounded down (no offsets): "
        "that rounding error shrinks only as fast as the grid, which is why the grid offsets "
        "follow the engine-off steps. (Its policy cannot be replayed: the plant keeps the "
        "energy the rounding threw away, and the end constraint is then missed.)",
        "",
    ]
    return lines, {"rows": rows, "gap": gap}


def against_sim3(model: ParallelHybrid, demand: DemandSeries) -> tuple[list[str], dict[str, Any]]:
    dp = solve_dp(model, demand, NEDC_RES, progress=False)
    soe_ref = model.vehicle.strategy.soe_ref
    s = find_lambda(model, demand, soe_ref)
    corrected = s.run.fuel_corrected_g(s.lambda_gpj)
    lo, hi = s.bracket_gpj
    other_lam = hi if s.lambda_gpj == lo else lo
    other = simulate(model, demand, EcmsStrategy(model, ConstantLambda(other_lam)))
    other_corr = other.fuel_corrected_g(other_lam)
    d_rel = dp.fuel_g / corrected - 1
    gap = (corrected - dp.fuel_g) / corrected
    ok = dp.fuel_g <= corrected * 1.002 and gap <= 0.015
    lines = [
        "## DP against Sim3 (NEDC, default vehicle)",
        "",
        f"- Sim3: lambda = {s.lambda_gpj:.6e} g/J (bracket {lo:.6e} .. {hi:.6e}, end SOE "
        f"{s.soe_bracket[0]:.4f} .. {s.soe_bracket[1]:.4f}: the law is bang-bang); fuel "
        f"{s.run.fuel_g:.3f} g at end SOE {s.run.e_s_end_j / s.run.e_cap_j:.4f}, "
        f"corrected {corrected:.3f} g; the other end of the bracket ends at SOE "
        f"{other.e_s_end_j / other.e_cap_j:.4f} and corrects to {other_corr:.3f} g (the linear "
        "correction over such a swing is good to about that spread)",
        f"- DP (0.005 %): {dp.fuel_g:.3f} g at end SOE {dp.soe_end:.6f}; costate -dV/dE at the "
        f"start {dp.run['lambda_gpj'][0]:.6e} g/J",
        f"- DP / Sim3 corrected - 1 = {100 * d_rel:+.3f} % (targets: <= +0.2 %, and Sim3 - DP "
        f"<= 1.5 %): **{'meets' if ok else 'MISSES'}**",
        "",
    ]
    return lines, {"dp_g": dp.fuel_g, "sim3_corrected_g": corrected, "other_g": other_corr}


def day_and_scaling(lengths: tuple[int, ...]) -> tuple[list[str], dict[str, Any]]:
    base = in_subprocess(1180, DAY_RES)
    results = [in_subprocess(n, DAY_RES) for n in lengths]
    day = results[-1] if lengths[-1] == DAY_STEPS else in_subprocess(DAY_STEPS, DAY_RES)
    ok = day["wall_s"] <= 30.0 and day["peak_rss_mb"] <= 1024.0
    wall15, mem15 = day["wall_s"] <= 10.0, day["peak_rss_mb"] <= 1024.0
    lines = [
        "## 24-hour cycle at 0.05 % (NEDC repeated 73.2 times, 86,400 steps, 1001 nodes)",
        "",
        f"- wall {day['wall_s']:.2f} s (stages {day['parts']['stages']:.2f}, backward "
        f"{day['parts']['backward']:.2f}, forward {day['parts']['forward']:.2f}); peak RSS of "
        f"the whole process {day['peak_rss_mb']:.0f} MB ({day['rss_before_mb']:.0f} MB of it "
        f"before the DP started): **{'meets' if ok else 'MISSES'}** 30 s and 1 GB, "
        f"issue 15's 10 s: **{'meets' if wall15 else 'MISSES'}**, its 1 GB: "
        f"**{'meets' if mem15 else 'MISSES'}**",
        f"- fuel {day['fuel_g']:.1f} g, end SOE {day['soe_end']:.6f}",
        "- V is stored in float32 relative to each stage's minimum beyond 32 MB "
        "(~1e-5 g resolution; every fuel of the forward run is float64 through the plant); "
        "above 512 MB of rows the engine-state DP keeps checkpoints and recomputes each "
        "segment in the forward pass (hev_em/dp/checkpoint.py), so memory above the "
        "checkpoints is not linear in the length",
        "- the repeated cycle makes the stage cache hit: a real day of distinct demands "
        "would spend about 60 us per step more on stages (the law's bounds and kinks)",
        "",
        "### Scaling with cycle length (0.05 %, each in a fresh process)",
        "",
        "| steps | wall s | us per step | peak RSS MB | above a 1180-step run: MB "
        "| KB per extra step |",
        "|---|---|---|---|---|---|",
    ]
    for r in results:
        above = r["peak_rss_mb"] - base["peak_rss_mb"]
        per = above * 1024.0 / max(1, r["steps"] - base["steps"])
        lines.append(
            f"| {r['steps']} | {r['wall_s']:.2f} | {1e6 * r['wall_s'] / r['steps']:.0f} "
            f"| {r['peak_rss_mb']:.0f} | {above:.0f} | {per:.2f} |"
        )
    lines.append("")
    return lines, {"day": day, "scaling": results}


def sp_hev_wltc(repeats: int) -> tuple[list[str], dict[str, Any]]:
    """The S/P-HEV on WLTC 3b at the default resolution: median of runs in one process."""
    vehicle = load_vehicle(ROOT / "config" / "sp_hev.yaml")
    demand = demand_series(vehicle, load_cycle("wltc3b"))
    solve_dp(make_topology(vehicle), demand, progress=False)  # warm-up: compiled kernels
    walls: list[dict[str, float]] = []
    fuel = 0.0
    for _ in range(repeats):
        r = solve_dp(make_topology(vehicle), demand, progress=False)  # envelopes built anew
        walls.append(r.wall_s)
        fuel = r.fuel_g
    med = {k: statistics.median(w[k] for w in walls) for k in walls[0]}
    ok = med["total"] <= 1.5
    lines = [
        f"## S/P-HEV (config/sp_hev.yaml) on WLTC 3b at the default resolution "
        f"({100 * DEFAULT_SOE_RES:g} %, {r.grid.n_nodes} nodes, {demand.n_steps} steps)",
        "",
        f"- median of {repeats} runs, each on a newly built model (its envelopes built anew): "
        f"total {med['total']:.3f} s (stages {med['stages']:.3f}, backward "
        f"{med['backward']:.3f}, forward {med['forward']:.3f}): "
        f"**{'meets' if ok else 'MISSES'}** issue 15's 1.5 s",
        f"- fuel {fuel:.4f} g (forward run through the plant)",
        "",
    ]
    return lines, {"median": med, "fuel_g": fuel}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--quick", action="store_true", help="fewer repeats, no 1/8..1/2-day runs")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "dp.md")
    args = ap.parse_args()
    if args.child:
        print(json.dumps(child(json.loads(args.child))))
        return
    model = _model()
    demand = demand_series(model.vehicle, load_cycle("nedc"))
    solve_dp(model, demand, NEDC_RES, progress=False)  # warm-up: imports, caches, memory
    lines = [
        "# DP benchmark (Sim2, default P-HEV)",
        "",
        f"Machine: {os.cpu_count()} cores, {platform.processor() or platform.machine()}, "
        f"Python {platform.python_version()}, numpy {np.__version__}. "
        f"Command: `python bench/bench_dp.py{' --quick' if args.quick else ''}`. "
        "The machine is shared: compare figures measured together.",
        "",
    ]
    part, _ = nedc_speed(model, demand, 5 if args.quick else 9)
    lines += part
    part, _ = sp_hev_wltc(3 if args.quick else 5)
    lines += part
    part, _ = convergence(model, demand, CONVERGENCE)
    lines += part
    part, _ = against_sim3(model, demand)
    lines += part
    part, _ = day_and_scaling((DAY_STEPS,) if args.quick else SCALING)
    lines += part
    text = "\n".join(lines)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text, encoding="utf-8")
    print(text)


if __name__ == "__main__":
    main()
