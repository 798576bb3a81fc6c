"""Benchmark: engine starts (docs/engine_starts.md), the law against DP with and without costs.

    source env.sh && python bench/bench_engine_starts.py

For NEDC, WLTC 3b and FTP-75 on the three vehicle files: ecms-pi and the DP (0.005 % grid),
each with the file's start fuel and minimum times ("on") and with the paper's free starts
("off", hev_em.model.paper). Per run: starts, SOE-corrected fuel (start fuel included; the
law's with its mean lambda, the DP ends at SOE_ref), the shortest whole on/off period and,
for the law, the stops it had to break inside min_off_s. Against the issue's targets (costs
on): law starts <= 1.25 x DP's, every minimum time kept, corrected fuel within 1 % of DP's.
Writes bench/results/engine_starts.md (the README's table).

    source env.sh && python bench/bench_engine_starts.py --drives [car ...]

The out-of-sample check instead (the law was not tuned on these): ten drives of
validation/drives, chosen before looking, costs on, for the cars given (default all three);
prints its table (starts law/DP, ratio, gap, breaks, end SOE - SOE_ref), writes nothing.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from hev_em.cycles import load_cycle
from hev_em.dp import solve_dp
from hev_em.model.demand import demand_series
from hev_em.model.factory import make_topology
from hev_em.model.paper import paper_vehicle
from hev_em.model.params import load_vehicle
from hev_em.sim.simulate import simulate
from hev_em.strategy.factory import make_strategy

ROOT = Path(__file__).resolve().parents[1]
FILES = ("p_hev_midsize", "s_hev", "sp_hev")
CYCLES = ("nedc", "wltc3b", "ftp75")
DRIVES = (
    "real/cmap_4033363_3_20070821_0545.csv",
    "real/cmap_4033363_3_20070822_0714.csv",
    "real/cmap_4107032_1_20070521_0635.csv",
    "real/wmtc.csv",
    "real/nrel13.csv",
    "synthetic/commute_mixed_01.csv",
    "synthetic/hilly_city_01.csv",
    "synthetic/suburban_01.csv",
    "synthetic/urban_flat_01.csv",
    "synthetic/motorway_100.csv",
)


def _period(s: dict[str, Any]) -> str:
    on, off = s["engine_on_min_s"], s["engine_off_min_s"]
    return f"{on or 0:.0f}/{off or 0:.0f}"


def main() -> None:
    head = (
        "| vehicle | cycle | costs | law starts | DP starts | ratio | law corr. [g] | "
        "DP corr. [g] | gap [%] | law min on/off [s] | DP min on/off [s] | law breaks |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|\n"
    )
    lines = []
    for f in FILES:
        v0 = load_vehicle(ROOT / "config" / f"{f}.yaml")
        for c in CYCLES:
            for tag, v in (("on", v0), ("off", paper_vehicle(v0))):
                m = make_topology(v)
                dem = demand_series(v, load_cycle(c))
                law = simulate(m, dem, make_strategy(m, "ecms-pi")).summary()
                dp = solve_dp(m, dem, relax=True, progress=False).summary()
                gap = 100.0 * (law["fuel_corrected_g"] / dp["fuel_corrected_g"] - 1.0)
                ratio = law["engine_starts"] / max(1, dp["engine_starts"])
                line = (
                    f"| {v.name} | {c} | {tag} | {law['engine_starts']} | "
                    f"{dp['engine_starts']} | {ratio:.2f} | {law['fuel_corrected_g']:.2f} | "
                    f"{dp['fuel_corrected_g']:.2f} | {gap:+.2f} | {_period(law)} | "
                    f"{_period(dp)} | {law['engine_min_time_breaks']} |"
                )
                print(line, flush=True)
                lines.append(line)
    out = ROOT / "bench" / "results" / "engine_starts.md"
    out.write_text(
        "# Engine starts: ecms-pi against DP (bench/bench_engine_starts.py)\n\n"
        + head
        + "\n".join(lines)
        + "\n",
        encoding="utf-8",
    )
    print(f"wrote {out}")


def drives(cars: list[str]) -> None:
    """The out-of-sample table: ecms-pi against DP with the file's costs on DRIVES."""
    print("| car | drive | starts law/DP | ratio | gap [%] | breaks | end SOE - ref |")
    print("|---|---|---|---|---|---|---|")
    for f in cars:
        v = load_vehicle(ROOT / "config" / f"{f}.yaml")
        m = make_topology(v)
        for name in DRIVES:
            dem = demand_series(v, load_cycle(ROOT / "validation" / "drives" / name))
            law = simulate(m, dem, make_strategy(m, "ecms-pi")).summary()
            dp = solve_dp(m, dem, relax=True, progress=False).summary()
            gap = 100.0 * (law["fuel_corrected_g"] / dp["fuel_corrected_g"] - 1.0)
            ratio = law["engine_starts"] / max(1, dp["engine_starts"])
            d_soe = law["soe_end"] - v.strategy.soe_ref
            print(
                f"| {f} | {name} | {law['engine_starts']}/{dp['engine_starts']} | "
                f"{ratio:.2f} | {gap:+.2f} | {law['engine_min_time_breaks']} | {d_soe:+.3f} |",
                flush=True,
            )


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--drives", nargs="*", choices=FILES, metavar="CAR",
        help=f"the out-of-sample table for these cars ({', '.join(FILES)}; default all)",
    )  # fmt: skip
    args = ap.parse_args()
    if args.drives is None:
        main()
    else:
        drives(args.drives or list(FILES))
