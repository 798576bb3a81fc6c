"""Cross-check: our law on FASTSim 3.1's 2016 Prius against FASTSim itself, side by side.

    source env.sh && python bench/bench_fastsim_prius.py [--fastsim-python PY] [--dp]

Our side: config/prius_2016_fastsim.yaml (built from FASTSim's vehicle file,
docs/idealisations.md) on UDDS, HWFET and WLTC 3b with the PI lambda (71), its fuel
SOE-corrected with its mean lambda, and (--dp) the DP ending at SOE_ref. FASTSim's side:
where fastsim 3.1 is installed in a separate interpreter (--fastsim-python, default
$FASTSIM_PYTHON or /tmp/fastsim-venv/bin/python), that interpreter runs its own
2016_TOYOTA_Prius_Two.yaml, charge-balanced (its sim_params.balance_soc), on the same
speed traces, passed as JSON; this process never imports fastsim. Without it the
figures quoted in issue 17 are shown, marked as quoted. Both sides' litres are
FASTSim's: 33.7 kWh per US gallon. Band: ours within 80-100 % of FASTSim's.
Writes bench/results/fastsim_prius.md.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
VEHICLE = ROOT / "config" / "prius_2016_fastsim.yaml"
RESULTS = ROOT / "bench" / "results" / "fastsim_prius.md"
CYCLES = ("udds", "hwfet", "wltc3b")
#: FASTSim 3.1 on this car, charge-balanced, L/100 km (issue 17).
QUOTED = {"udds": 3.71, "hwfet": 3.35, "wltc3b": 4.09}
J_PER_L = 33.7 * 3.6e6 / 3.785411784  # FASTSim's fuel energy per litre
BAND = (0.80, 1.00)

#: Run in the fastsim interpreter: stdin {name: [time_s, speed_mps]}, stdout the results.
FASTSIM_CHILD = r"""
import json, sys
import fastsim as fsim
out = {"version": fsim.__version__}
for name, (t, v) in json.load(sys.stdin).items():
    veh = fsim.Vehicle.from_resource("2016_TOYOTA_Prius_Two.yaml")
    cyc = fsim.Cycle.from_dict({"time_seconds": t, "speed_meters_per_second": v})
    sd = fsim.SimDrive(veh, cyc).to_dict()
    sd["sim_params"]["trace_miss_opts"] = "AllowChecked"  # a 0.3 kW miss is not an error
    sd = fsim.SimDrive.from_dict(sd)
    sd.walk()
    d = sd.to_dict()["veh"]
    hev = d["pt_type"]["HEV"]
    out[name] = {
        "fuel_j": hev["fc"]["state"]["energy_fuel_joules"],
        "dist_m": d["state"]["dist_meters"],
        "soc_end": hev["res"]["state"]["soc"],
        "soc_bal_iters": hev.get("soc_bal_iters"),
        "trace_met": d["state"]["cyc_met_overall"],
    }
print(json.dumps(out))
"""


def fastsim_python(arg: str | None) -> str | None:
    cand = arg or os.environ.get("FASTSIM_PYTHON") or "/tmp/fastsim-venv/bin/python"
    return cand if Path(cand).is_file() else None


def run_fastsim(py: str, traces: dict[str, tuple[list[float], list[float]]]) -> dict:
    proc = subprocess.run(
        [py, "-c", FASTSIM_CHILD], input=json.dumps(traces), capture_output=True, text=True,
        timeout=1800, check=False,
    )  # fmt: skip
    if proc.returncode != 0:
        raise SystemExit(f"fastsim run failed: {proc.stderr.strip().splitlines()[-1:]}")
    return dict(json.loads(proc.stdout.strip().splitlines()[-1]))


def ours(cycle: str, with_dp: bool) -> dict[str, float]:
    import hev_em

    v = hev_em.load_vehicle(VEHICLE)
    c = hev_em.load_cycle(cycle)
    run = hev_em.simulate(v, c, strategy="ecms-pi")
    km = run.distance_m / 1000.0
    per_l = v.engine.h_f_jpg * v.engine.fuel_density_gpl  # = J_PER_L (the YAML's density)
    corr = run.fuel_corrected_g(run.lambda_mean_gpj) * v.engine.h_f_jpg / J_PER_L
    res = {
        "km": km,
        "pi_l100": run.fuel_g * v.engine.h_f_jpg / J_PER_L / km * 100.0,
        "pi_corr_l100": corr / km * 100.0,
        "soe_end": float(run["soe"][-1]),
        "soe_ref": v.strategy.soe_ref,
        "j_per_l_yaml": per_l,
    }
    if with_dp:
        dp = hev_em.solve_dp(v, c, soe_res=2e-4)
        res["dp_l100"] = dp.fuel_g * v.engine.h_f_jpg / J_PER_L / km * 100.0
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fastsim-python", help="an interpreter with fastsim 3.1 installed")
    ap.add_argument("--dp", action="store_true", help="also the DP (slow on this map)")
    args = ap.parse_args()
    sys.path.insert(0, str(ROOT))
    import hev_em

    traces = {}
    for name in CYCLES:
        c = hev_em.load_cycle(name)
        traces[name] = ([float(x) for x in c.time_s], [float(x) for x in c.speed_mps])
    py = fastsim_python(args.fastsim_python)
    fs = run_fastsim(py, traces) if py else None
    source = f"fastsim {fs['version']} run here" if fs else "quoted in issue 17 (not run here)"
    lines = [
        "# Our law on FASTSim's 2016 Prius against FASTSim 3.1",
        "",
        f"`python bench/bench_fastsim_prius.py{' --dp' if args.dp else ''}`; FASTSim: {source}.",
        "L/100 km in FASTSim's litre (33.7 kWh/gal). Ours: PI lambda (71), SOE-corrected with",
        "its mean lambda (raw figure and end SOE beside it). Band: 80-100 % of FASTSim.",
        "",
        "| cycle | km | FASTSim | ours PI corr. | ours / FASTSim | in band | ours PI raw "
        "| SOE end (ref) |" + (" DP |" if args.dp else ""),
        "|---|---|---|---|---|---|---|---|" + ("---|" if args.dp else ""),
    ]
    for name in CYCLES:
        o = ours(name, args.dp)
        if fs:
            ref = fs[name]["fuel_j"] / J_PER_L / (fs[name]["dist_m"] / 1000.0) * 100.0
        else:
            ref = QUOTED[name]
        ratio = o["pi_corr_l100"] / ref
        ok = BAND[0] <= ratio <= BAND[1]
        row = (
            f"| {name} | {o['km']:.2f} | {ref:.2f} | {o['pi_corr_l100']:.2f} | {ratio:.1%} "
            f"| {'yes' if ok else 'NO'} | {o['pi_l100']:.2f} | {o['soe_end']:.3f} "
            f"({o['soe_ref']:.2f}) |"
        )
        if args.dp:
            row += f" {o['dp_l100']:.2f} |"
        lines.append(row)
        print(row, flush=True)
    if fs:
        lines += ["", "FASTSim's end SOC per cycle (charge-balanced by its own iteration): "
                  + ", ".join(f"{n} {fs[n]['soc_end']:.3f}" for n in CYCLES)
                  + "; speed trace met: "
                  + ", ".join(f"{n} {fs[n]['trace_met']}" for n in CYCLES)]  # fmt: skip
    RESULTS.write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {RESULTS.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
