"""The studies of ``hev-em``: ``validate`` (a corpus of drives, issue 12) and ``robustness``
(a controller whose model is not the car, docs/model_mismatch.md)."""

from __future__ import annotations

import argparse
from typing import Any

from hev_em.cli.common import CliError, _emit, _out_dir, _positive_float


def cmd_validate(args: argparse.Namespace) -> int:
    """Baseline, PI and DP over a corpus (hev_em.analysis.validate); exit 1 if nothing ran."""
    from hev_em.analysis.validate import ValidateError, validate_command

    try:
        val, md = validate_command(
            args.paths, args.vehicle, _out_dir(args), args.jobs, args.dp_resolution
        )
    except ValidateError as exc:
        raise CliError(str(exc)) from None
    _emit(args, val.to_json(), md)
    return 0 if any(r["error"] is None for r in val.rows) else 1


def _add_validate(sub: Any) -> None:
    text = "baseline, PI lambda and DP over a corpus of drives, per vehicle"
    p = sub.add_parser("validate", help=text, description=text)
    p.set_defaults(func=cmd_validate)
    p.add_argument("paths", nargs="+", metavar="DIR|CSV", help="drives: CSV files, directories")
    p.add_argument("--vehicle", action="append", metavar="YAML", help="repeatable (default: all 3)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--out", metavar="DIR", help="write validate.md, result.json, validate.png")
    p.add_argument("--jobs", type=int, default=None, help="worker processes (default: all cores)")
    p.add_argument("--dp-resolution", type=_positive_float, default=5e-4, help="DP SOE step")


def add_study_commands(sub: Any) -> None:
    """Register validate and robustness on the subparsers ``sub``."""
    _add_validate(sub)
