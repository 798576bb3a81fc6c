"""Benchmark of the S/P-HEV (config/sp_hev.yaml): the law per tick and the offline run.

Run: `source env.sh && python bench/bench_sp_hev.py` (a minute or two). Writes
bench/results/sp_hev_speed.md and prints it. Targets (issue 15): the law per tick
<= 10 us median and <= 50 us p99; offline simulate (plant, PI lambda and law, after
the model is built and the cycle loaded) >= 120,000 simulated s per wall s on UDDS and
HWFET. Also: the tick's envelope alone (power_split_envelope.SplitEnvelopes.build), and
the first call of the compiled kernels in a fresh process with an empty and with a
filled numba cache. OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE are dropped for this command
only (the script re-runs itself without them).
"""

from __future__ import annotations

import os
import sys

_BLAS = ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")
if any(k in os.environ for k in _BLAS) and __name__ == "__main__":
    os.execve(
        sys.executable,
        [sys.executable, *sys.argv],
        {k: v for k, v in os.environ.items() if k not in _BLAS},
    )

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from hev_em.cycles import load_cycle  # noqa: E402
from hev_em.model.demand import demand_series  # noqa: E402
from hev_em.model.factory import make_topology  # noqa: E402
from hev_em.model.params import load_vehicle  # noqa: E402
from hev_em.sim.simulate import simulate  # noqa: E402
from hev_em.strategy.controller import EcmsStrategy, pi_lambda_from_config  # noqa: E402
from hev_em.strategy.ecms import EcmsLaw  # noqa: E402

VEHICLE = ROOT / "config" / "sp_hev.yaml"
CYCLES = ("udds", "hwfet")
LAW_TARGET_US = (10.0, 50.0)
SIM_TARGET = 120_000.0

_FIRST_CALL = """
import time
t0 = time.perf_counter()
from hev_em.model.factory import make_topology
from hev_em.model.params import load_vehicle
m = make_topology(load_vehicle({path!r}))
t1 = time.perf_counter()
m.envelopes.build(10.0, 15000.0, 300.0)
m.envelopes.build(10.0, -15000.0, 300.0).point(0.0)
t2 = time.perf_counter()
print(t1 - t0, t2 - t1)
"""


def first_call_s(cache_dir: str) -> tuple[float, float]:
    """(import and build the model, first two envelopes) in a fresh process."""
    env = {k: v for k, v in os.environ.items() if k not in _BLAS}
    env["NUMBA_CACHE_DIR"] = cache_dir
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    code = _FIRST_CALL.format(path=str(VEHICLE))
    out = subprocess.run(
        [sys.executable, "-c", code], check=True, capture_output=True, text=True, env=env
    )
    a, b = out.stdout.split()
    return float(a), float(b)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "sp_hev_speed.md")
    args = ap.parse_args()
    vehicle = load_vehicle(VEHICLE)
    model = make_topology(vehicle)
    lines = [
        "# S/P-HEV speed (config/sp_hev.yaml, ECMS with PI lambda)",
        "",
        f"Machine: {os.cpu_count()} cores, {platform.processor() or platform.machine()}, "
        f"Python {platform.python_version()}, numpy {np.__version__}. Command: "
        "`python bench/bench_sp_hev.py`. Medians of one run; the machine is shared by "
        "several engineers, so figures are noisy: compare figures measured together.",
        "",
        "| cycle | simulated s | median wall s | simulated s per wall s | target | fuel g |",
        "|---|---|---|---|---|---|",
    ]
    result: dict[str, object] = {}
    last = None
    for cyc in CYCLES:
        demand = demand_series(vehicle, load_cycle(cyc))
        sim_s = float(np.sum(demand.dt_s))
        walls = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            run = simulate(model, demand, EcmsStrategy(model, pi_lambda_from_config(model)))
            walls.append(time.perf_counter() - t0)
        wall = statistics.median(walls)
        rate = sim_s / wall
        ok = "meets" if rate >= SIM_TARGET else "MISSES"
        lines.append(
            f"| {cyc} | {sim_s:.0f} | {wall:.3f} | {rate:,.0f} | **{ok}** 120,000 | "
            f"{run.fuel_g:.4f} |"
        )
        result[cyc] = {"wall_s": wall, "rate": rate, "fuel_g": run.fuel_g}
        if cyc == "udds":
            last = (demand, run)
    assert last is not None
    demand, run = last
    steps = demand.steps()
    e_s = np.concatenate([[run.e_s0_j], run["e_s_j"][:-1]]).tolist()
    lam = run["lambda_gpj"].tolist()
    law = EcmsLaw(model)
    clock = time.perf_counter_ns
    ticks: list[float] = []
    builds: list[float] = []
    env = model.envelopes
    for _ in range(args.repeats):
        for d, e, la in zip(steps, e_s, lam, strict=True):
            t0 = clock()
            law.decide(d, e, la)
            ticks.append((clock() - t0) / 1e3)
            t0 = clock()
            env.build(d.omega_d_radps, d.p_d_w, d.p_l_w)
            builds.append((clock() - t0) / 1e3)
    tk, bd = np.array(ticks), np.array(builds)
    med, p99 = float(np.median(tk)), float(np.percentile(tk, 99))
    ok = med <= LAW_TARGET_US[0] and p99 <= LAW_TARGET_US[1]
    with tempfile.TemporaryDirectory() as cache:
        cold = first_call_s(cache)
        warm = first_call_s(cache)
    lines += [
        "",
        f"- law (51)-(61) per tick on UDDS (the PI run's SOE and lambda, {tk.size} ticks, "
        f"each building its envelope as em_node does): median {med:.1f} us, p99 {p99:.1f} us "
        f"(targets <= 10 us and <= 50 us): **{'meets' if ok else 'MISSES'}**",
        f"- of which the tick's envelope (polylines, phi, idle band; SplitEnvelopes.build): "
        f"median {np.median(bd):.1f} us, p99 {np.percentile(bd, 99):.1f} us",
        f"- first call in a fresh process: model built in {cold[0]:.2f} s and the first two "
        f"envelopes in {cold[1]:.2f} s with an empty numba cache (compiling); "
        f"{warm[0]:.2f} s and {warm[1]:.3f} s with the cache filled",
        "",
    ]
    result["law_us"] = {"median": med, "p99": p99}
    result["build_us"] = {"median": float(np.median(bd)), "p99": float(np.percentile(bd, 99))}
    result["first_call_s"] = {"cold": cold, "warm": warm}
    text = "\n".join(lines)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text, encoding="utf-8")
    print(text)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
