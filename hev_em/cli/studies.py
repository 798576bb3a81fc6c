"""The studies of ``hev-em``: ``validate`` (a corpus of drives, issue 12) and ``robustness``
(a controller whose model is not the car, docs/model_mismatch.md)."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from hev_em.analysis.robustness import DEFAULT_CYCLES, Study, markdown
from hev_em.analysis.validate import DEFAULT_STRATEGY, ValidateError, validate_command
from hev_em.cli.common import (
    CliError,
    _emit,
    _finite,
    _out_dir,
    _positive_float,
    _vehicle,
    command_parser,
)
from hev_em.sim.run import write_text_atomic


def cmd_validate(args: argparse.Namespace) -> int:
    """Baseline, an online strategy and DP over a corpus (hev_em.analysis.validate); exit 1
    if nothing ran."""
    try:
        val, md = validate_command(
            args.paths, args.vehicle, _out_dir(args), args.jobs, args.dp_resolution, args.strategy
        )
    except ValidateError as exc:
        raise CliError(str(exc)) from None
    _emit(args, val.to_json(), md)
    return 0 if any(r["error"] is None for r in val.rows) else 1


def _add_validate(sub: Any) -> None:
    text = "baseline, an online strategy and DP over a corpus of drives, per vehicle"
    p = command_parser(
        sub, "validate", cmd_validate, text, "write validate.md, result.json, validate.png"
    )
    p.add_argument("paths", nargs="+", metavar="DIR|CSV", help="drives: CSV files, directories")
    p.add_argument("--vehicle", action="append", metavar="YAML", help="repeatable (default: all 3)")
    p.add_argument("--jobs", type=int, default=None, help="worker processes (default: all cores)")
    p.add_argument("--dp-resolution", type=_positive_float, default=5e-4, help="DP SOE step")
    p.add_argument(
        "--strategy",
        default=DEFAULT_STRATEGY,
        metavar="NAME",
        help=f"online strategy (default {DEFAULT_STRATEGY}; ecms-pi: the paper's PI (71))",
    )


def cmd_robustness(args: argparse.Namespace) -> int:
    """The nominal controller on perturbed cars (hev_em.analysis.robustness): the table."""
    vehicle = _vehicle(args.vehicle)
    cycles = args.cycle or list(DEFAULT_CYCLES)
    out = _out_dir(args)
    progress = None if args.json else lambda label: print(f"... {label}", file=sys.stderr)
    rows = Study(vehicle, cycles, dp=not args.no_dp, progress=progress).rows()
    md = markdown(vehicle.name, rows)
    obj = {
        "vehicle": vehicle.name,
        "cycles": cycles,
        "rows": [
            {
                "perturbation": p.label,
                "overrides": p.overrides,
                "soe_sensor": {"bias": p.sensor.bias, "sigma": p.sensor.sigma},
                "cells": [c.as_dict() for c in cells],
            }
            for p, cells in rows
        ],
    }
    if out is not None:
        write_text_atomic(out / "robustness.md", md + "\n")
        write_text_atomic(out / "result.json", json.dumps(_finite(obj), indent=2) + "\n")
    _emit(args, obj, md)
    return 0


def _add_robustness(sub: Any) -> None:
    text = "the nominal controller on perturbed cars: fuel, SOE, clamps against DP"
    p = command_parser(
        sub, "robustness", cmd_robustness, text, "write robustness.md and result.json"
    )
    p.add_argument("--vehicle", metavar="YAML", help="the nominal vehicle (default: the P-HEV)")
    p.add_argument("--cycle", action="append", help="repeatable (default: nedc, wltc3b, ftp75)")
    p.add_argument("--no-dp", action="store_true", help="leave out DP on the true car")


def add_study_commands(sub: Any) -> None:
    """Register validate and robustness on the subparsers ``sub``."""
    _add_validate(sub)
    _add_robustness(sub)
