"""The ``hev-em`` command line (also ``python -m hev_em``).

Subcommands: cycles, simulate, table3, dp, compare, fuelmap, validate, sweep, ... Each prints a
human summary, or one JSON object with ``--json``; ``--out DIR`` writes
result.json, timeseries.csv and plots. A user mistake (bad cycle, vehicle
file, argument) is one line on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from hev_em import __version__
from hev_em.analysis.compare import CompareError, compare_bag
from hev_em.analysis.recording import record_run
from hev_em.analysis.scenarios import SimRow, table3_markdown, table3_rows
from hev_em.analysis.simulate_report import reported_run
from hev_em.cli.common import (
    CliError,
    _emit,
    _finite,
    _fraction,
    _model_and_demand,
    _modes,
    _out_dir,
    _positive_float,
    _record_path,
    _user_errors,
    _vehicle,
    command_parser,
)
from hev_em.cli.mismatch import (
    _controller_model,
    _sensor,
    add_mismatch_options,
)
from hev_em.cli.studies import add_study_commands
from hev_em.cli.sweep import add_sweep_command
from hev_em.cycles import bundled_cycle_names, load_cycle
from hev_em.dp import DpInfeasibleError, solve_dp
from hev_em.model.engine import FuelMap
from hev_em.model.factory import make_topology
from hev_em.model.paper import paper_vehicle
from hev_em.nodes import lifecycle
from hev_em.sim.run import write_text_atomic
from hev_em.strategy.factory import STRATEGIES


# -- subcommands ---------------------------------------------------------------------------------
def cmd_cycles(args: argparse.Namespace) -> int:
    rows = [load_cycle(n).summary() for n in bundled_cycle_names()]
    text = "\n".join(
        f"{r['name']:8s} {r['duration_s']:7.0f} s {r['distance_m'] / 1e3:7.3f} km "
        f"{r['max_speed_kmh']:6.1f} km/h  gears: {'yes' if r['has_gear'] else 'speed rule'}"
        for r in rows
    )
    _emit(args, {"cycles": rows}, text)
    return 0


def cmd_simulate(args: argparse.Namespace) -> int:
    model, demand = _model_and_demand(args)
    controller = _controller_model(args, model)
    if args.soe0 is not None and not (model.battery.soe_min <= args.soe0 <= model.battery.soe_max):
        raise CliError(
            f"--soe0 {args.soe0}: outside the SOE window "
            f"[{model.battery.soe_min}, {model.battery.soe_max}]"
        )
    if args.strategy != "ecms" and args.lambda_gpj is not None:
        raise CliError("--lambda applies to --strategy ecms only")
    sensor = _sensor(args)
    out, record = _out_dir(args), _record_path(args)  # both fine, or nothing is written
    run = reported_run(
        model,
        demand,
        args.strategy,
        lambda_gpj=args.lambda_gpj,
        modes=args.modes,
        soe0=args.soe0,
        controller=controller,
        sensor=sensor,
    )
    summary = run.summary()
    if out is not None:
        from hev_em.analysis.plots import plot_run  # matplotlib: loaded only for a plot

        run.write(out)
        plot_run([run], out / "run.png", run.strategy)
    if record is not None:
        record_run(record, run, demand, model)
    _emit(args, summary, _summary_text(summary))
    return 0


def _summary_text(s: dict[str, Any]) -> str:
    modes = ", ".join(f"{k} {v:.0f} s" for k, v in s["time_per_mode_s"].items() if v)
    return (
        f"{s['strategy']} on {s['cycle']} ({s['vehicle']}): {s['fuel_g']:.2f} g = "
        f"{s['fuel_l_per_100km']:.3f} L/100 km over {s['distance_m'] / 1e3:.3f} km; "
        f"SOE {s['soe_start']:.4f} -> {s['soe_end']:.4f}; corrected {s['fuel_corrected_g']:.2f} g"
        f"\nmodes: {modes}"
        f"\nengine: {s['engine_starts']} starts, shortest on/off {s['engine_on_min_s']}/"
        f"{s['engine_off_min_s']} s, {s.get('engine_min_time_breaks', 0)} minimum times broken"
    )


#: The names of the runs of Table III's Fig. 5, one each in its title and legend.
FIG5_LABELS = {"Sim3": "Sim3 (constant λ)", "Sim4": "Sim4 (PI λ)", "Sim2": "DP (Sim2)"}


def cmd_table3(args: argparse.Namespace) -> int:
    from hev_em.analysis.plots import plot_run  # matplotlib: loaded only by the commands that plot

    model, demand = _model_and_demand(args)
    model = make_topology(paper_vehicle(model.vehicle))  # the paper's free engine starts
    rows = table3_rows(model, demand)
    if not args.no_dp:
        dp_run = _dp_run(model, demand, args.dp_resolution)
        if dp_run is not None:
            rows.insert(1, SimRow("Sim2", "dynamic programming (benchmark)", dp_run, None))
    base_fuel = rows[0].run.fuel_g
    table = [r.as_dict(base_fuel) for r in rows]
    md = table3_markdown(table)
    out = _out_dir(args)
    if out is not None:
        write_text_atomic(out / "table3.md", md)
        write_text_atomic(
            out / "result.json", json.dumps(_finite({"rows": table}), indent=2) + "\n"
        )
        by = {r.name: r.run for r in rows}
        shown = [n for n in ("Sim3", "Sim4", "Sim2") if n in by]
        plot_run(
            [by[n] for n in shown],
            out / "fig5.png",
            ", ".join(FIG5_LABELS[n] for n in shown),
            [FIG5_LABELS[n] for n in shown],
        )
    _emit(args, {"cycle": demand.cycle_name, "rows": table}, md)
    return 0


def _dp_run(model: Any, demand: Any, resolution: float) -> Any:
    result = solve_dp(model, demand, resolution, progress=False, relax=True)
    _warn_violations(result.violations, demand.cycle_name)
    return result.to_run()


def _warn_violations(violations: list[dict[str, Any]], what: str) -> None:
    """One line on stderr when the DP's best run breaks a constraint (the JSON has them all)."""
    if violations:
        text = "; ".join(v["message"] for v in violations)
        print(f"hev-em: warning: DP on {what}: {text}", file=sys.stderr)


def cmd_dp(args: argparse.Namespace) -> int:
    model, demand = _model_and_demand(args)
    if not 0.0 < args.resolution < 0.1:
        raise CliError(f"--resolution {args.resolution}: must lie in (0, 0.1)")
    try:
        result = solve_dp(
            model,
            demand,
            args.resolution,
            progress=not args.json,
            terminal="equal" if args.end == "eq" else "at_least",
            relax=True,
        )
    except DpInfeasibleError as exc:
        raise CliError(str(exc)) from None
    _warn_violations(result.violations, demand.cycle_name)
    run = result.to_run()
    summary = run.summary()
    out = _out_dir(args)
    if out is not None:
        run.write(out)
    _emit(args, summary, _summary_text(summary))
    return 0


def cmd_fuelmap(args: argparse.Namespace) -> int:
    from hev_em.analysis.plots import plot_fuel_map  # matplotlib: loaded only for a plot

    vehicle = _vehicle(args.vehicle)
    out = _out_dir(args) or Path(".")
    fm = FuelMap(vehicle.engine)
    speeds = [w * math.pi / 30 for w in (1000, 2000, 3000, 4000, 5000, 6000)]
    path = plot_fuel_map(fm, speeds, out / "fuel_map.png")
    lines = [fm.line_at(w) for w in speeds]
    obj = {
        "path": str(path),
        "lines": [
            {
                "omega_radps": ln.omega_radps,
                "f1_gps": ln.f1_gps,
                "alpha1_hf": ln.alpha1_gpj * fm.h_f_jpg,
                "alpha2_hf": ln.alpha2_gpj * fm.h_f_jpg,
                "p_m1_w": ln.p_m1_w,
                "p_m2_w": ln.p_m2_w,
                "p_max_w": ln.p_max_w,
            }
            for ln in lines
        ],
    }
    _emit(args, obj, f"wrote {path}")
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    out = _out_dir(args)
    try:
        obj, text = compare_bag(Path(args.bag), vehicle_path=args.vehicle, out_dir=out)
    except CompareError as exc:  # a vehicle the recording refutes, or no DP answer for it
        raise CliError(str(exc)) from None
    if obj["vehicle_note"]:
        print(f"hev-em: note: {obj['vehicle_note']}", file=sys.stderr)
    if obj["truncated"]:
        print(
            f"hev-em: warning: {args.bag} is truncated; compared the {obj['steps']} steps "
            "recovered from its complete chunks",
            file=sys.stderr,
        )
    if out is not None:
        write_text_atomic(out / "result.json", json.dumps(_finite(obj), indent=2) + "\n")
    _emit(args, obj, text)
    return 0


# -- the parser --------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``hev-em``."""
    parser = argparse.ArgumentParser(
        prog="hev-em",
        description=(
            "Energy management for hybrid electric vehicles after Kessels et al. 2008: "
            "drive cycles, offline simulation, dynamic-programming benchmark and reports."
        ),
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    def add(
        name: str, fn: Callable[[argparse.Namespace], int], helptext: str, cycle: bool = True
    ) -> argparse.ArgumentParser:
        p = command_parser(sub, name, fn, helptext, "write result.json, timeseries.csv, plots")
        if cycle:
            p.add_argument(
                "--cycle",
                default="nedc",
                help="bundled name (nedc, wltc3b, udds, ftp75, hwfet, us06) or a CSV "
                "path with header time_s,speed_mps[,grade][,gear]",
            )
            p.add_argument(
                "--vehicle",
                metavar="YAML",
                help="vehicle parameters (default: config/p_hev_midsize.yaml)",
            )
        return p

    add("cycles", cmd_cycles, "list the bundled drive cycles", cycle=False)
    p = add("simulate", cmd_simulate, "run a strategy over a cycle (offline)")
    p.add_argument("--strategy", default="ecms-pi", choices=STRATEGIES)
    p.add_argument(
        "--lambda",
        dest="lambda_gpj",
        type=_positive_float,
        metavar="G_PER_J",
        help="constant lambda for --strategy ecms [g/J] (default: lambda0)",
    )
    p.add_argument(
        "--modes",
        type=_modes,
        default=None,
        help="modes the law may use besides BL: 'all' (default), 'none', or a list "
        "such as MA,C (Sim5), MO,R (Sim6), MO,C (Sim7)",
    )
    p.add_argument("--soe0", type=_fraction, default=None, help="initial SOE (default: config)")
    add_mismatch_options(p)
    p.add_argument(
        "--record",
        metavar="MCAP",
        help="also write the run as an MCAP recording with the ROS graph's topics",
    )
    p = add("table3", cmd_table3, "the paper's Table III: Sim1-Sim7 on one cycle")
    p.add_argument("--no-dp", action="store_true", help="leave out Sim2 (DP)")
    p.add_argument(
        "--dp-resolution",
        type=_positive_float,
        default=1e-4,
        help="DP SOE grid step as a fraction (default 1e-4 = 0.01 %%)",
    )
    p = add("dp", cmd_dp, "dynamic programming: the optimal benchmark on a cycle")
    p.add_argument(
        "--resolution",
        type=_positive_float,
        default=5e-5,
        help="SOE grid step as a fraction (default 5e-5 = 0.005 %%)",
    )
    p.add_argument(
        "--end",
        choices=("eq", "ge"),
        default="eq",
        help="end constraint SOE(t_e) = SOE_ref (eq) or >= SOE_ref (ge)",
    )
    p = add("fuelmap", cmd_fuelmap, "plot the fuel map (Fig. 3 style)", cycle=False)
    p.add_argument("--vehicle", metavar="YAML", help="vehicle parameters")
    p = add("compare", cmd_compare, "fuel of a recorded run against DP on its demand", cycle=False)
    p.add_argument("bag", metavar="BAG", help="an MCAP file or rosbag2 directory")
    p.add_argument("--vehicle", metavar="YAML", help="vehicle parameters of the run")
    add_study_commands(sub)
    add_sweep_command(sub)
    lifecycle.add_cli(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``hev-em`` with ``argv`` (default: ``sys.argv[1:]``); return the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return int(args.func(args))
    except _user_errors() as exc:
        # One line, as the nodes print theirs (a vehicle file's errors come one per key).
        text = "; ".join(line.strip() for line in str(exc).splitlines() if line.strip())
        print(f"hev-em: error: {text}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hev-em: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
