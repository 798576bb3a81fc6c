"""Benchmark: the lockstep ROS closed loop over NEDC (1180 steps), in one process and as
separate processes, against the offline simulate() it must reproduce.

    source env.sh && python bench/bench_closed_loop.py [--runs 5] [--multi]

Writes bench/results/closed_loop.md. "loop" is step 0 to the end of the cycle as the plant
measures it; "total" adds node creation and discovery (and, for processes, interpreter start
and imports). Target: loop at most 5 s in one process.
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results" / "closed_loop.md"
TARGET_S = 5.0


def offline(strategy: str) -> dict[str, float]:
    """simulate() over NEDC: the reference figures and its time."""
    from hev_em.cycles import load_cycle
    from hev_em.model.demand import demand_series
    from hev_em.model.parallel_hybrid import ParallelHybrid
    from hev_em.model.params import load_vehicle
    from hev_em.share import default_vehicle_path
    from hev_em.sim.simulate import simulate
    from hev_em.strategy.factory import make_strategy

    model = ParallelHybrid(load_vehicle(default_vehicle_path()))
    demand = demand_series(model.vehicle, load_cycle("nedc"))
    t0 = time.perf_counter()
    run = simulate(model, demand, make_strategy(model, strategy))
    return {"wall_s": time.perf_counter() - t0, "fuel_g": run.fuel_g, "e_s_end_j": run.e_s_end_j}


def in_process(
    strategy: str, executor: str, domain_id: int, record: str | None = None
) -> dict[str, Any]:
    """One bringup-style run: the nodes in one executor of a fresh context."""
    import rclpy
    import rclpy.context

    from hev_em_sim.bringup import run_closed_loop

    t0 = time.perf_counter()
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        result = run_closed_loop(context, strategy=strategy, executor=executor, record=record)
    finally:
        rclpy.try_shutdown(context=context)
    result["total_s"] = time.perf_counter() - t0
    return result


_DONE = re.compile(r"cycle done: (\d+) steps in ([0-9.]+) s wall, fuel ([0-9.]+) g")


def processes(strategy: str, domain_id: int) -> dict[str, Any]:
    """em_node and plant_sim_node as two processes, found as ros2 run finds them."""
    from ament_index_python.packages import get_package_prefix

    lib = Path(get_package_prefix("hev_em")) / "lib" / "hev_em"
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain_id)}
    t0 = time.perf_counter()
    em = subprocess.Popen(
        [
            str(lib / "em_node"),
            "--ros-args",
            "-p",
            f"strategy:={strategy}",
            "-p",
            "stale_timeout_s:=60.0",
        ],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        plant = subprocess.run(
            [str(lib / "plant_sim_node"), "--ros-args", "-p", "cycle:=nedc"],
            env=env,
            capture_output=True,
            text=True,
            timeout=300,
            check=True,
        )
        total_s = time.perf_counter() - t0
    finally:
        em.send_signal(2)
        em.wait(timeout=30)
    m = _DONE.search(plant.stderr)
    if m is None:
        raise RuntimeError(f"plant_sim_node did not report the end of the cycle:\n{plant.stderr}")
    fallbacks = re.search(r"(\d+) fallbacks", plant.stderr)
    return {
        "steps": int(m.group(1)),
        "loop_wall_s": float(m.group(2)),
        "total_s": total_s,
        "fallbacks": int(fallbacks.group(1)) if fallbacks else -1,
    }


def _median(rows: list[dict[str, Any]], key: str) -> float:
    return statistics.median(r[key] for r in rows)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and write the markdown report."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=5, help="runs per configuration (median)")
    p.add_argument("--strategy", default="ecms-pi")
    p.add_argument("--multi", action="store_true", help="also time MultiThreadedExecutor (slow)")
    p.add_argument("--domain-id", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "42")))
    p.add_argument("--out", type=Path, default=RESULTS)
    args = p.parse_args(argv)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

    ref = offline(args.strategy)
    configs: list[tuple[str, list[dict[str, Any]]]] = []
    single = [in_process(args.strategy, "single", args.domain_id) for _ in range(args.runs)]
    configs.append(("one process, SingleThreadedExecutor (bringup default)", single))
    with tempfile.TemporaryDirectory() as tmp:
        recorded = [
            in_process(args.strategy, "single", args.domain_id, f"{tmp}/run{i}")
            for i in range(args.runs)
        ]
    configs.append(("one process, with mcap_logger_node recording (bringup --record)", recorded))
    if args.multi:
        multi = [in_process(args.strategy, "multi", args.domain_id) for _ in range(args.runs)]
        configs.append(("one process, MultiThreadedExecutor", multi))
    procs = [processes(args.strategy, args.domain_id) for _ in range(args.runs)]
    configs.append(("two processes (em_node, plant_sim_node) over DDS", procs))

    identical = all(
        r["fuel_total_g"] == ref["fuel_g"] and r["e_s_end_j"] == ref["e_s_end_j"] for r in single
    )
    lines = [
        "# Closed-loop benchmark: lockstep NEDC (1180 steps)",
        "",
        f"Strategy `{args.strategy}`, default P-HEV; median of {args.runs} runs. "
        "*loop*: step 0 to the end of the cycle as plant_sim_node measures it; *total*: "
        "with node creation and discovery (processes: also interpreter start and imports).",
        "",
        "| configuration | loop [s] (median) | loop min..max [s] | total [s] (median) | "
        "fallbacks |",
        "|---|---|---|---|---|",
    ]
    for name, rows in configs:
        loops = [r["loop_wall_s"] for r in rows]
        lines.append(
            f"| {name} | {_median(rows, 'loop_wall_s'):.3f} | {min(loops):.3f}..{max(loops):.3f}"
            f" | {_median(rows, 'total_s'):.3f} | {max(r['fallbacks'] for r in rows)} |"
        )
    lines.append(f"| offline `simulate()` (no ROS) | {ref['wall_s']:.3f} | | | |")
    one = _median(single, "loop_wall_s")
    lines += [
        "",
        f"Target: at most {TARGET_S:g} s in one process: "
        f"{'met' if one <= TARGET_S else 'NOT met'} ({one:.3f} s, "
        f"{1e3 * one / 1180:.2f} ms per step).",
        "",
        f"Same result as `simulate()`: fuel {ref['fuel_g']!r} g, E_s end "
        f"{ref['e_s_end_j']!r} J; the in-process runs are "
        f"{'bit-identical' if identical else 'NOT bit-identical'} to it.",
        "",
        "MultiThreadedExecutor (with --multi): now and then a step waits for the plant's "
        "command timeout (1 s) and falls back (2 of 15 runs while this bench was written), "
        "apparently because a ready callback whose mutually exclusive group is busy is passed "
        "over until the next event. Slower and not deterministic: bringup uses the "
        "SingleThreadedExecutor.",
        "",
        f"Machine: {platform.machine()}, {os.cpu_count()} CPUs, Python "
        f"{platform.python_version()}, {os.environ.get('RMW_IMPLEMENTATION', 'default rmw')}, "
        "ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST.",
        "",
    ]
    text = "\n".join(lines)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text, encoding="utf-8")
    print(text)
    return 0 if one <= TARGET_S else 1


if __name__ == "__main__":
    sys.exit(main())
