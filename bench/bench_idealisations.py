"""What the paper's idealisations are worth: the P-HEV with each switch on in turn.

    source env.sh && python bench/bench_idealisations.py

config/p_hev_midsize.yaml on NEDC, WLTC 3b and FTP-75: Sim1 (baseline), Sim4 (PI lambda
(71)) and DP (Sim2, 0.005 % SOE grid, ending at SOE_ref) with the paper's idealisations,
then `engine.drag_when_off`, `transmission.efficiency: 0.97` and both together on the P1
layout, and the P2 layout without and with the gearbox losses (docs/idealisations.md);
then the vehicle file's engine start costs (docs/engine_starts.md) alone and with every
switch of the P1 and the P2 car.
Fuel in g; Sim1 of P2 and Sim4 are SOE-corrected with the run's mean lambda where they do
not end at SOE_ref (Sim1 with Sim4's mean lambda). Savings are
against the same variant's Sim1. The variants without "start costs" have free engine
starts (hev_em.model.paper). Writes bench/results/idealisations.md.
"""

from __future__ import annotations

import copy
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results" / "idealisations.md"
CYCLES = (("nedc", "NEDC"), ("wltc3b", "WLTC 3b"), ("ftp75", "FTP-75"))
ETA_T = 0.97
#: The vehicle file's engine start costs, kept (the other variants have free starts).
STARTS = ("", "start_costs", True)
#: (label, overrides as (section, key, value); "" = top level).
VARIANTS: tuple[tuple[str, tuple[tuple[str, str, object], ...]], ...] = (
    ("P1, the paper's idealisations", ()),
    ("P1 + engine drag while off", (("engine", "drag_when_off", True),)),
    (f"P1 + gearbox efficiency {ETA_T}", (("transmission", "efficiency", ETA_T),)),
    (
        "P1 + both",
        (("engine", "drag_when_off", True), ("transmission", "efficiency", ETA_T)),
    ),
    ("P2", (("", "layout", "p2"),)),
    (
        f"P2 + gearbox efficiency {ETA_T}",
        (("", "layout", "p2"), ("transmission", "efficiency", ETA_T)),
    ),
    ("P1 + start costs", (STARTS,)),
    (
        "P1 + drag, gearbox, start costs",
        (("engine", "drag_when_off", True), ("transmission", "efficiency", ETA_T), STARTS),
    ),
    (
        f"P2 + gearbox efficiency {ETA_T} + start costs",
        (("", "layout", "p2"), ("transmission", "efficiency", ETA_T), STARTS),
    ),
)


def vehicle(overrides: tuple[tuple[str, str, object], ...]):  # type: ignore[no-untyped-def]
    from hev_em.model.paper import paper_vehicle
    from hev_em.model.params import vehicle_from_dict
    from hev_em.share import default_vehicle_path

    data = copy.deepcopy(yaml.safe_load(default_vehicle_path().read_text(encoding="utf-8")))
    for section, key, value in overrides:
        if (section, key, value) != STARTS:
            (data[section] if section else data)[key] = value
    v = vehicle_from_dict(data, "bench")
    return v if STARTS in overrides else paper_vehicle(v)


def main() -> None:
    sys.path.insert(0, str(ROOT))
    import hev_em

    head = (
        "| variant | cycle | Sim1 [g] | Sim4 corr. [g] (end SOE) | DP [g] | Sim4 saves "
        "| DP saves | DP vs paper's DP |"
    )
    lines = [
        "# What the idealisations are worth (P-HEV)",
        "",
        "`python bench/bench_idealisations.py`. Fuel in g; Sim4 SOE-corrected with its mean",
        "lambda; Sim1 of P2 corrected with the same lambda (it cannot keep the battery",
        "idle at rest: the battery feeds P_L); savings against the variant's own Sim1.",
        "",
        head,
        "|---|---|---|---|---|---|---|---|",
    ]
    paper_dp: dict[str, float] = {}
    for label, overrides in VARIANTS:
        v = vehicle(overrides)
        for cyc, cyc_label in CYCLES:
            c = hev_em.load_cycle(cyc)
            base = hev_em.simulate(v, c, strategy="baseline")
            pi = hev_em.simulate(v, c, strategy="ecms-pi")
            dp = hev_em.solve_dp(v, c)
            sim1 = base.fuel_corrected_g(pi.lambda_mean_gpj)
            sim4 = pi.fuel_corrected_g(pi.lambda_mean_gpj)
            paper_dp.setdefault(cyc, dp.fuel_g)
            row = (
                f"| {label} | {cyc_label} | {sim1:.2f} | {sim4:.2f} ({float(pi['soe'][-1]):.3f})"
                f" | {dp.fuel_g:.2f} | {1 - sim4 / sim1:.1%} | {1 - dp.fuel_g / sim1:.1%}"
                f" | {dp.fuel_g / paper_dp[cyc] - 1:+.1%} |"
            )
            lines.append(row)
            print(row, flush=True)
    RESULTS.write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {RESULTS.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
