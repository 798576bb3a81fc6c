"""Tune the law's start settings (docs/engine_starts.md (E4)-(E5)) on the six bundled cycles.

For every vehicle file and bundled cycle the DP with the file's start costs is solved once;
then ecms-pi runs for each (start_horizon_s, start_share) of the grid. Printed: per setting
and car the worst and mean corrected-fuel gap to DP, the worst ratio of starts, the broken
minimum times and the worst end-SOE distance to SOE_ref, over the six cycles. Only the
bundled cycles are used (the project's tuning rule).

    python tools/tune_starts.py
"""

from __future__ import annotations

import itertools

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
    for t_a, share in itertools.product(HORIZONS_S, SHARES):
        for name in dict.fromkeys(v.name for v, *_ in cases):
            gaps, ratios, breaks, dsoe = [], [], 0, 0.0
            for v, _c, dem, dp in (x for x in cases if x[0].name == name):
                up = {"start_horizon_s": t_a, "start_share": share}
                st = v.strategy.model_copy(update=up)
                m = make_topology(v.model_copy(update={"strategy": st}))
                s = simulate(m, dem, make_strategy(m, "ecms-pi")).summary()
                gaps.append(100.0 * (s["fuel_corrected_g"] / dp["fuel_corrected_g"] - 1.0))
                ratios.append(s["engine_starts"] / max(1, dp["engine_starts"]))
                breaks += s["engine_min_time_breaks"]
                dsoe = max(dsoe, abs(s["soe_end"] - v.strategy.soe_ref))
            print(
                f"T_a {t_a:3.0f} s, a {share:.2f}, {name}: worst gap "
                f"{max(gaps):5.2f} %, mean {sum(gaps) / len(gaps):5.2f} %, worst starts ratio "
                f"{max(ratios):4.2f}, breaks {breaks}, worst |end SOE - ref| {dsoe:.3f}",
                flush=True,
            )


if __name__ == "__main__":
    main()
