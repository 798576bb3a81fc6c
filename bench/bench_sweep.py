"""Benchmark of ``hev-em sweep``: the README's PI-gain sweep (k_p x k_i, 3 x 3, over the six
bundled cycles, default P-HEV: 54 runs) on the local process pool and on a local Ray
instance, each as the whole command a user types (start, checks, runs, writing the rows).

Run: `source env.sh && python bench/bench_sweep.py [--repeats N]` (about 2 minutes at the
default 3). Writes bench/results/sweep.md and prints it. Each sweep is a fresh subprocess
with OPENBLAS_CORETYPE and OPENBLAS_L2_SIZE unset (they slow numpy on this machine's
processors; only this command unsets them). Medians over the repeats, engines interleaved;
the machine is shared, so the figures are noisy.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
CYCLES = ("nedc", "wltc3b", "udds", "ftp75", "hwfet", "us06")
SETS = ("strategy.k_p_gpj=1e-4,2e-4,4e-4", "strategy.k_i_gpjs=5e-8,1e-7,2e-7")
ENGINES = ("local", "ray")


def sweep_argv(engine: str, out: Path) -> list[str]:
    """The README's sweep on ``engine``, rows to ``out``."""
    argv = [sys.executable, "-m", "hev_em", "sweep"]
    for c in CYCLES:
        argv += ["--cycle", c]
    for s in SETS:
        argv += ["--set", s]
    return [*argv, "--engine", engine, "--out", str(out)]


def run_once(engine: str) -> dict[str, Any]:
    """One sweep in a fresh process: its wall time and its rows."""
    env = {
        k: v for k, v in os.environ.items() if k not in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")
    }
    with tempfile.TemporaryDirectory(prefix="bench_sweep_") as tmp:
        out = Path(tmp)
        t0 = time.perf_counter()
        done = subprocess.run(
            sweep_argv(engine, out), env=env, capture_output=True, text=True, timeout=900
        )
        wall = time.perf_counter() - t0
        if done.returncode != 0:
            raise SystemExit(f"bench_sweep: {engine} sweep failed: {done.stderr[-2000:]}")
        rows = json.loads((out / "sweep.json").read_text())["rows"]
    return {"wall_s": wall, "rows": rows}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="sweeps per engine (default 3)")
    args = parser.parse_args(argv)
    runs: dict[str, list[dict[str, Any]]] = {e: [] for e in ENGINES}
    for _ in range(args.repeats):
        for engine in ENGINES:
            runs[engine].append(run_once(engine))
    strip = [{k: v for k, v in r.items() if k != "wall_s"} for r in runs["local"][0]["rows"]]
    same = all(
        [{k: v for k, v in r.items() if k != "wall_s"} for r in run["rows"]] == strip
        for e in ENGINES
        for run in runs[e]
    )
    n_rows = len(strip)
    sim_s = sum(r["duration_s"] for r in runs["local"][0]["rows"])
    lines = [
        "# hev-em sweep: the README's PI-gain sweep, local pool against local Ray",
        "",
        f"`python bench/bench_sweep.py --repeats {args.repeats}`; {platform.node()}, "
        f"{os.cpu_count()} cores (shared with other work: noisy), Python "
        f"{platform.python_version()}. {n_rows} runs ({len(CYCLES)} cycles x 3 k_p x 3 k_i, "
        f"{sim_s:,.0f} simulated s in all); each sweep the whole command in a fresh process.",
        "",
        "| engine | median wall [s] | min..max [s] | simulated s per wall s | "
        "median of the runs' own wall_s [s] |",
        "|---|---|---|---|---|",
    ]
    medians = {}
    for engine in ENGINES:
        walls = [r["wall_s"] for r in runs[engine]]
        medians[engine] = statistics.median(walls)
        own = statistics.median(sum(row["wall_s"] for row in r["rows"]) for r in runs[engine])
        lines.append(
            f"| {engine} | {medians[engine]:.2f} | {min(walls):.2f}..{max(walls):.2f} | "
            f"{sim_s / medians[engine]:,.0f} | {own:.2f} |"
        )
    lines += [
        "",
        f"Ray / local, median wall: {medians['ray'] / medians['local']:.2f}. Every sweep's rows "
        f"equal the first local sweep's but for wall_s: {'yes' if same else 'NO'}.",
        "The runs' own wall_s sum the time inside each run (after the model is built and the "
        "cycle loaded), over both cores; the rest of a sweep is starting Python, the workers "
        "(and Ray), and loading.",
    ]
    text = "\n".join(lines) + "\n"
    out = ROOT / "bench" / "results" / "sweep.md"
    out.write_text(text, encoding="utf-8")
    print(text)
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
