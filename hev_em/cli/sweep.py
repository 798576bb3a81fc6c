"""``hev-em sweep``: simulate over the product of cycles, vehicles, strategies and --set
values, on a local process pool or on Ray; rows as JSON (--json) and sweep.json + sweep.csv
(--out). Every input is checked before any task starts (hev_em.analysis.sweep)."""

from __future__ import annotations

import argparse
import csv
import io
import json
from pathlib import Path
from typing import Any

from hev_em.analysis.sweep import SweepError, parse_set, sweep_tasks
from hev_em.analysis.sweep_engines import run_sweep
from hev_em.cli.common import CliError, _emit, _finite, _out_dir, command_parser
from hev_em.share import default_vehicle_path
from hev_em.sim.run import write_text_atomic
from hev_em.strategy.factory import STRATEGIES

#: Columns of the text table (after the labels), when the run finished.
TEXT_FIELDS = ("fuel_g", "soe_end", "fuel_corrected_g", "wall_s")


def cmd_sweep(args: argparse.Namespace) -> int:
    if args.workers is not None and args.engine != "local":
        raise CliError("--workers applies to --engine local only")
    if args.address is not None and args.engine != "ray":
        raise CliError("--address applies to --engine ray only")
    vehicles = args.vehicle or [str(default_vehicle_path())]
    try:
        sets = [parse_set(text) for text in args.set]
        tasks = sweep_tasks(args.cycle, vehicles, args.strategy or ["ecms-pi"], sets)
        out = _out_dir(args)  # made (or refused) before any task starts
        rows = run_sweep(
            tasks, args.engine, address=args.address, workers=args.workers, progress=True
        )
    except SweepError as exc:
        raise CliError(str(exc)) from None
    if out is not None:
        write_rows(out, rows)
    keys = [k for k, _ in sets]
    _emit(args, {"rows": rows}, rows_text(rows, keys))
    failed = sum(r["error"] is not None for r in rows)
    return 1 if failed else 0


def write_rows(out: Path, rows: list[dict[str, Any]]) -> None:
    """sweep.json (the rows) and sweep.csv (one line a row, nested fields as a.b columns),
    each written whole or not at all."""
    write_text_atomic(out / "sweep.json", json.dumps(_finite({"rows": rows}), indent=2) + "\n")
    flat = [_flatten(_finite(r)) for r in rows]
    columns = list(dict.fromkeys(k for r in flat for k in r))
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    writer.writerows(flat)
    write_text_atomic(out / "sweep.csv", buf.getvalue())


def _flatten(obj: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    flat: dict[str, Any] = {}
    for key, value in obj.items():
        if isinstance(value, dict):
            flat.update(_flatten(value, f"{prefix}{key}."))
        else:
            flat[f"{prefix}{key}"] = "" if value is None else value
    return flat


def rows_text(rows: list[dict[str, Any]], keys: list[str]) -> str:
    """A Markdown table: the labels, each --set key, fuel, SOE end, corrected fuel, wall."""
    head = ["cycle", "vehicle", "strategy", *keys, "fuel [g]", "SOE end", "corrected [g]"]
    lines = ["| " + " | ".join([*head, "wall [s]"]) + " |", "|" + "---|" * (len(head) + 1)]
    for r in rows:
        cells = [r["cycle"], Path(r["vehicle_path"]).name, r["strategy"], *(r[k] for k in keys)]
        if r["error"] is None:
            fuel, soe, corr, wall = (r[k] for k in TEXT_FIELDS)
            cells += [f"{fuel:.2f}", f"{soe:.4f}", f"{corr:.2f}", f"{wall:.3f}"]
        else:
            cells += [f"error: {r['error']}", "", "", ""]
        lines.append("| " + " | ".join(str(c) for c in cells) + " |")
    failed = sum(r["error"] is not None for r in rows)
    lines.append(f"{len(rows)} runs, {failed} failed")
    return "\n".join(lines)


def add_sweep_command(sub: Any) -> None:
    """Register ``hev-em sweep`` on the subcommand parsers ``sub``."""
    helptext = "simulate over the product of cycles, vehicles, strategies and --set values"
    p = command_parser(
        sub,
        "sweep",
        cmd_sweep,
        helptext,
        "write the rows to sweep.json and sweep.csv",
        "print the rows as one JSON object",
    )
    p.add_argument(
        "--cycle",
        action="append",
        required=True,
        help="a bundled cycle name or a cycle CSV/bag path; repeat for more",
    )
    p.add_argument(
        "--vehicle",
        action="append",
        metavar="YAML",
        help="a vehicle file; repeat for more (default: config/p_hev_midsize.yaml)",
    )
    p.add_argument(
        "--strategy",
        action="append",
        choices=STRATEGIES,
        help="repeat for more (default: ecms-pi)",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=V1,V2",
        help="a vehicle-file key and its values, e.g. strategy.k_p_gpj=1e-4,2e-4; "
        "several --set multiply",
    )
    p.add_argument(
        "--engine",
        choices=("local", "ray"),
        default="local",
        help="local: a process pool on all cores (default); ray: a local Ray instance on "
        "127.0.0.1, or the cluster at --address",
    )
    p.add_argument("--address", metavar="ADDR", help="a Ray cluster's head, e.g. 10.0.0.5:6379")
    p.add_argument(
        "--workers",
        type=_positive_int,
        help="processes of --engine local (default: one per core)",
    )


def _positive_int(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: '{text}'") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1: '{text}'")
    return n
