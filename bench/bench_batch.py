"""Benchmark of the batch path (hev_em.sim.batch): many runs of one drive at once.

    source env.sh && env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE \\
        python bench/bench_batch.py [--vehicle p_hev_midsize.yaml] [--cycle nedc]
        [--runs 256] [--spread 0.3] [--repeats 5]

Two sweeps of `--runs` runs of one drive on one core (the process pins itself to one CPU):
constant lambda (`ecms`) spread +-spread around the vehicle's lambda0, and a grid of PI
(71) gains K_P x K_I (`ecms-pi`, 1/4..4 times the vehicle's). Per sweep: the median over
`--repeats` of the preparation (the drive table, hev_em.sim.batch_table.prepare) and of the
batch itself (which also fills the table's flows as runs choose them), simulated s per wall
s with and without the preparation; and, in the same run, the same runs one by one with
simulate(), each checked equal to its batch run (fuel, end SOE, starts, per-step P_s and
engine state). The first-call cost of the compiled kernels is measured in fresh processes
(an empty numba cache, then the cache it wrote). Target (issue 15): >= 2,000,000 simulated
s per wall s for the 256-lambda NEDC sweep. Writes bench/results/batch.md.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from hev_em.cycles import load_cycle
from hev_em.model.demand import DemandSeries, demand_series
from hev_em.model.factory import make_topology
from hev_em.model.params import load_vehicle
from hev_em.model.topology import Topology
from hev_em.share import share_dir
from hev_em.sim.batch import BatchResult, BatchRun, lambda_sweep, simulate_batch, single_strategy
from hev_em.sim.batch_table import prepare
from hev_em.sim.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results" / "batch.md"
TARGET = 2_000_000.0

FIRST_CALL = """
import time
t0 = time.perf_counter()
from hev_em.cycles import load_cycle
from hev_em.model.demand import demand_series
from hev_em.model.factory import make_topology
from hev_em.model.params import load_vehicle
from hev_em.share import default_vehicle_path
from hev_em.sim.batch import lambda_sweep, simulate_batch
v = load_vehicle(default_vehicle_path())
m = make_topology(v)
d = demand_series(v, load_cycle("nedc"))
t1 = time.perf_counter()
simulate_batch(m, d, lambda_sweep([v.strategy.lambda0_gpj]))
t2 = time.perf_counter()
simulate_batch(m, d, lambda_sweep([v.strategy.lambda0_gpj]))
t3 = time.perf_counter()
print(t2 - t1 - (t3 - t2))
"""


def _first_call_s() -> tuple[float, float]:
    """Extra wall of the first batch in a fresh process: empty cache, then warm cache."""
    out = []
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for _ in range(2):
            got = subprocess.run(
                [sys.executable, "-c", FIRST_CALL], env=env, capture_output=True, text=True
            )
            if got.returncode != 0:
                raise SystemExit(f"bench_batch: first-call probe failed: {got.stderr.strip()}")
            out.append(float(got.stdout.strip().splitlines()[-1]))
    return out[0], out[1]


def _pi_grid(model: Topology, n: int) -> list[BatchRun]:
    """n PI runs on a sqrt(n) x sqrt(n) grid of K_P, K_I factors 1/4..4."""
    side = int(round(n**0.5))
    st = model.vehicle.strategy
    f = np.geomspace(0.25, 4.0, side)
    runs = [BatchRun("ecms-pi", None, st.k_p_gpj * a, st.k_i_gpjs * b) for a in f for b in f]
    return (runs * (n // len(runs) + 1))[:n]


def _equal(
    model: Topology, demand: DemandSeries, run: BatchRun, res: BatchResult, i: int
) -> tuple[bool, float]:
    t0 = time.perf_counter()
    single = simulate(model, demand, single_strategy(model, run))
    wall = time.perf_counter() - t0
    same = (
        res.fuel_g[i] == single.fuel_g
        and res.e_s_end_j[i] == single.e_s_end_j
        and res.engine_starts[i] == single.engine_periods()["engine_starts"]
        and np.array_equal(res.p_s_w[i], single["p_s_w"])
        and np.array_equal(res.engine_on[i], single["engine_on"] != 0.0)
    )
    return bool(same), wall


def _sweep(
    name: str, model: Topology, demand: DemandSeries, runs: list[BatchRun], repeats: int
) -> dict[str, float | str]:
    prep, loop, again, cpu = [], [], [], []
    res = None
    for _ in range(repeats):
        c0, t0 = time.process_time(), time.perf_counter()
        table = prepare(model, demand)
        t1 = time.perf_counter()
        res = simulate_batch(model, demand, runs, table=table)
        t2, c2 = time.perf_counter(), time.process_time()
        simulate_batch(model, demand, runs, table=table)
        t3 = time.perf_counter()
        prep.append(t1 - t0)
        loop.append(t2 - t1)
        again.append(t3 - t2)
        cpu.append(c2 - c0)
    assert res is not None
    checks = [_equal(model, demand, r, res, i) for i, r in enumerate(runs)]
    n_equal = sum(ok for ok, _ in checks)
    singles = sum(w for _, w in checks)
    p, b, a = statistics.median(prep), statistics.median(loop), statistics.median(again)
    sim_s = res.simulated_s
    return {
        "sweep": name,
        "runs": len(runs),
        "sim_s": sim_s,
        "prep_s": p,
        "batch_s": b,
        "again_s": a,
        "with_prep": sim_s / (p + b),
        "cpu": sim_s / statistics.median(cpu),
        "without_prep": sim_s / b,
        "table_reused": sim_s / a,
        "singles_s": singles,
        "speedup": singles / (p + b),
        "equal": f"{n_equal}/{len(runs)}",
        "scalar_share": float(res.scalar_steps.sum()) / (len(runs) * demand.n_steps),
        "fuel_range": f"{res.fuel_g.min():.2f}..{res.fuel_g.max():.2f} g",
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicle", default="p_hev_midsize.yaml")
    ap.add_argument("--cycle", default="nedc")
    ap.add_argument("--runs", type=int, default=256)
    ap.add_argument("--spread", type=float, default=0.3)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    cpu = min(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {cpu})  # one core
    first_cold, first_warm = _first_call_s()
    model = make_topology(load_vehicle(share_dir() / "config" / args.vehicle))
    demand = demand_series(model.vehicle, load_cycle(args.cycle))
    lam0 = model.vehicle.strategy.lambda0_gpj
    simulate_batch(model, demand, lambda_sweep([lam0]))  # the kernels loaded
    lam = lam0 * np.linspace(1.0 - args.spread, 1.0 + args.spread, args.runs)
    rows = [
        _sweep(
            f"lambda x{1 - args.spread:g}..x{1 + args.spread:g}",
            model,
            demand,
            lambda_sweep(lam),
            args.repeats,
        ),
        _sweep(
            "PI gains K_P, K_I x1/4..x4", model, demand, _pi_grid(model, args.runs), args.repeats
        ),
    ]
    lines = [
        f"# Batch path: {args.runs} runs of {args.cycle.upper()} at once "
        f"({model.vehicle.name}, one core)",
        "",
        "| sweep | runs | simulated s | preparation s | batch s | sim s / wall s "
        "(with prep) | per CPU s | without prep | table reused | single runs s | speed-up "
        "| equal | scalar steps | fuel |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['sweep']} | {r['runs']} | {r['sim_s']:,.0f} | {r['prep_s']:.3f} "
            f"| {r['batch_s']:.3f} "
            f"| {r['with_prep']:,.0f} | {r['cpu']:,.0f} | {r['without_prep']:,.0f} "
            f"| {r['table_reused']:,.0f} "
            f"| {r['singles_s']:.2f} | {r['speedup']:.0f}x | {r['equal']} "
            f"| {100 * float(r['scalar_share']):.2f} % | {r['fuel_range']} |"
        )
    met = float(rows[0]["with_prep"]) >= TARGET
    lines += [
        "",
        f"Target (issue 15): >= {TARGET:,.0f} simulated s per wall s for the 256-lambda sweep, "
        f"preparation included: {'met' if met else 'MISSED'} "
        f"({float(rows[0]['with_prep']):,.0f}; without the preparation "
        f"{float(rows[0]['without_prep']):,.0f}).",
        "",
        "- preparation: the drive table (candidates and fuel of every step, "
        "hev_em.sim.batch_table.prepare); batch: simulate_batch on a fresh table, which also "
        "fills the table's realised flows as the runs choose them; table reused: a second "
        "batch on the filled table.",
        "- per CPU s: the same, preparation included, per second of the process's CPU time "
        "(less sensitive to the other jobs on the machine than wall time).",
        "- single runs: the same runs one by one with simulate() in the same process; "
        "equal: batch run and single run agree bit for bit (fuel, end SOE, engine starts, "
        "per-step P_s and engine state).",
        "- scalar steps: the share of (run, step) the scalar code did (the SOE window binds at "
        "a run's own E_s, shared with no other run; a switch inside a minimum time).",
        f"- first call of the compiled kernels in a fresh process: {first_cold:.2f} s with an "
        f"empty numba cache (compilation), {first_warm:.2f} s once the cache is written.",
        "",
        f"Medians of {args.repeats} repeats in one run; the machine is shared, so compare "
        "figures measured together. Command: `source env.sh && env -u OPENBLAS_CORETYPE "
        "-u OPENBLAS_L2_SIZE python bench/bench_batch.py`.",
        "",
    ]
    RESULTS.write_text("\n".join(lines), encoding="utf-8")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
