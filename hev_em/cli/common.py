"""What every ``hev-em`` subcommand shares: the user-error type, vehicle and cycle loading,
output (--json, --out) and argument types."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from hev_em.bag import BagError
from hev_em.cycles import CycleError, load_cycle
from hev_em.model.demand import demand_series
from hev_em.model.factory import make_topology
from hev_em.model.params import ConfigError, load_vehicle
from hev_em.share import default_vehicle_path
from hev_em.sim.run import json_safe
from hev_em.strategy.modes import ModeSet


class CliError(Exception):
    """A user mistake the command reports in one line."""


def _user_errors() -> tuple[type[BaseException], ...]:
    # OSError: an output path that cannot be made (a file where a directory must be, no
    # permission, ...) is the user's to fix too, and deserves one line, not a traceback.
    return (CliError, CycleError, ConfigError, BagError, OSError)


# -- shared helpers ------------------------------------------------------------------------------
def _vehicle(path: str | None) -> Any:
    return load_vehicle(path if path else default_vehicle_path())


def _model_and_demand(args: argparse.Namespace) -> tuple[Any, Any]:
    vehicle = _vehicle(args.vehicle)
    model = make_topology(vehicle)
    return model, demand_series(vehicle, load_cycle(args.cycle))


def _emit(args: argparse.Namespace, obj: dict[str, Any], text: str) -> None:
    if args.json:
        print(json.dumps(_finite(obj), indent=2))
    else:
        print(text)


def _finite(obj: Any) -> Any:
    """JSON has no NaN: write null instead (hev_em.sim.run.json_safe)."""
    return json_safe(obj)


def _out_dir(args: argparse.Namespace) -> Path | None:
    if not getattr(args, "out", None):
        return None
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise CliError(f"--out {out}: exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    return out


def _record_path(args: argparse.Namespace) -> Path | None:
    """--record's file, checked (and its directory made) before anything is written."""
    if not getattr(args, "record", None):
        return None
    path = Path(args.record)
    if path.is_dir():
        raise CliError(f"--record {path}: is a directory; give the .mcap file to write")
    if path.parent.exists() and not path.parent.is_dir():
        raise CliError(f"--record {path}: {path.parent} is not a directory")
    path.parent.mkdir(parents=True, exist_ok=True)
    return path


def _positive_float(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: '{text}'") from None
    if not math.isfinite(x) or x < 0.0:
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0: '{text}'")
    return x


def _fraction(text: str) -> float:
    x = _positive_float(text)
    if x > 1.0:
        raise argparse.ArgumentTypeError(f"must lie in [0, 1]: '{text}'")
    return x


def _modes(text: str) -> Any:
    try:
        return ModeSet.parse(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def command_parser(
    sub: Any,
    name: str,
    fn: Any,
    helptext: str,
    out_help: str,
    json_help: str = "print one JSON object on stdout",
) -> argparse.ArgumentParser:
    """A subcommand with the --json and --out options every command has."""
    p: argparse.ArgumentParser = sub.add_parser(name, help=helptext, description=helptext)
    p.set_defaults(func=fn)
    p.add_argument("--json", action="store_true", help=json_help)
    p.add_argument("--out", metavar="DIR", help=out_help)
    return p
