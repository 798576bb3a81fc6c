"""Tune the law's start settings (docs/engine_starts.md (E4)-(E5), (E10)) on the six bundled
cycles.

For every vehicle file and bundled cycle the DP with the file's start costs is solved once;
then ecms-pi runs for each (start_horizon_s, start_share, start_average_s) of the grid.
Printed: per setting and car the worst and mean corrected-fuel gap to DP, the worst ratio of
starts, the broken minimum times and the worst end-SOE distance to SOE_ref, over the six
cycles. Only the bundled cycles are used (the project's tuning rule).

    python tools/tune_starts.py
    python tools/tune_starts.py --soe [car-file ...]

--soe: the choice of T_g (start_average_s) by charge sustaining, no DP: per T_g of
AVERAGES_FINE_S and car (default: the series car, the one that averages), the end SOE minus
SOE_ref of ecms-pi and ecms-api and the law's starts on each bundled cycle; a pair beyond
0.02 is marked '!'. T_g = 1.2 s is the longest of the grid that keeps every pair of the
series car inside 0.02 that was inside it before the average (docs/engine_starts.md).
"""

from __future__ import annotations

import itertools
import sys

from hev_em.cycles import bundled_cycle_names, load_cycle
from hev_em.dp import solve_dp
from hev_em.model.demand import demand_series
from hev_em.model.factory import make_topology
from hev_em.model.params import load_vehicle
from hev_em.sim.simulate import simulate
from hev_em.strategy.factory import make_strategy

FILES = ("config/p_hev_midsize.yaml", "config/s_hev.yaml", "config/sp_hev.yaml")
HORIZONS_S = (4.0, 10.0, 30.0)
SHARES = (0.5, 0.75)
AVERAGES_S = (0.0, 10.0, 30.0, 60.0)
AVERAGES_FINE_S = (0.0, 1.1, 1.2, 1.33, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0)
CS_BAND = 0.02


def soe_sweep(files: list[str]) -> None:
    """End SOE - SOE_ref of ecms-pi and ecms-api per T_g, car and bundled cycle."""
    for f, t_g in itertools.product(files, AVERAGES_FINE_S):
        v = load_vehicle(f)
        st = v.strategy.model_copy(update={"start_average_s": t_g})
        v = v.model_copy(update={"strategy": st})
        m = make_topology(v)
        cells = []
        for c in bundled_cycle_names():
            dem = demand_series(v, load_cycle(c))
            for name in ("ecms-pi", "ecms-api"):
                s = simulate(m, dem, make_strategy(m, name)).summary()
                d_soe = s["soe_end"] - st.soe_ref
                mark = "!" if abs(d_soe) > CS_BAND else ""
                cells.append(f"{c} {name[5:]} {d_soe:+.4f}{mark} ({s['engine_starts']})")
        print(f"{v.name} T_g {t_g:4.2f} s: " + ", ".join(cells), flush=True)


def main() -> None:
    cases = []
    for f in FILES:
        v = load_vehicle(f)
        m = make_topology(v)
        for c in bundled_cycle_names():
            dem = demand_series(v, load_cycle(c))
            dp = solve_dp(m, dem, relax=True, progress=False).summary()
            cases.append((v, c, dem, dp))
            print(f"DP {v.name} {c}: {dp['engine_starts']} starts {dp['fuel_corrected_g']:.2f} g")
    for t_a, share, t_g in itertools.product(HORIZONS_S, SHARES, AVERAGES_S):
        for name in dict.fromkeys(v.name for v, *_ in cases):
            gaps, ratios, breaks, dsoe = [], [], 0, 0.0
            for v, _c, dem, dp in (x for x in cases if x[0].name == name):
                up = {"start_horizon_s": t_a, "start_share": share, "start_average_s": t_g}
                st = v.strategy.model_copy(update=up)
                m = make_topology(v.model_copy(update={"strategy": st}))
                s = simulate(m, dem, make_strategy(m, "ecms-pi")).summary()
                gaps.append(100.0 * (s["fuel_corrected_g"] / dp["fuel_corrected_g"] - 1.0))
                ratios.append(s["engine_starts"] / max(1, dp["engine_starts"]))
                breaks += s["engine_min_time_breaks"]
                dsoe = max(dsoe, abs(s["soe_end"] - v.strategy.soe_ref))
            print(
                f"T_a {t_a:3.0f} s, a {share:.2f}, T_g {t_g:3.0f} s, {name}: worst gap "
                f"{max(gaps):5.2f} %, mean {sum(gaps) / len(gaps):5.2f} %, worst starts ratio "
                f"{max(ratios):4.2f}, breaks {breaks}, worst |end SOE - ref| {dsoe:.3f}",
                flush=True,
            )


if __name__ == "__main__":
    if sys.argv[1:2] == ["--soe"]:
        soe_sweep(sys.argv[2:] or ["config/s_hev.yaml"])
    else:
        main()
