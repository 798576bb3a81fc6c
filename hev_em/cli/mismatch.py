"""simulate's options for a controller whose model is not the car (docs/model_mismatch.md):
the controller's vehicle file and the battery reading's bias and noise."""

from __future__ import annotations

import argparse
import math
from typing import Any

from hev_em.cli.common import CliError, _vehicle
from hev_em.model.factory import make_topology
from hev_em.sim.sensor import SoeSensor


def _number(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: '{text}'") from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"must be finite: '{text}'")
    return x


def _seed(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: '{text}'") from None


def add_mismatch_options(p: argparse.ArgumentParser) -> None:
    """--controller-vehicle, --soe-bias, --soe-noise, --soe-noise-seed."""
    p.add_argument(
        "--controller-vehicle",
        metavar="YAML",
        help="the controller's model of the car (default: the --vehicle file itself)",
    )
    p.add_argument("--soe-bias", type=_number, default=0.0, help="SOE bias of the BMS reading [-]")
    p.add_argument(
        "--soe-noise", type=_number, default=0.0, help="SOE noise sigma of the reading [-]"
    )
    p.add_argument("--soe-noise-seed", type=_seed, default=0, help="seed of the SOE noise")


def _controller_model(args: argparse.Namespace, car: Any) -> Any:
    """The controller's topology: the car's own, or that of --controller-vehicle."""
    if not args.controller_vehicle:
        return car
    vehicle = _vehicle(args.controller_vehicle)
    if vehicle.topology != car.vehicle.topology:
        raise CliError(
            f"--controller-vehicle {args.controller_vehicle}: a {vehicle.topology} vehicle "
            f"cannot control the {car.vehicle.topology} car {car.vehicle.name}"
        )
    return make_topology(vehicle)


#: The sensor's parameter names (as plant_sim_node has them) and simulate's options.
_OPTIONS = {
    "soe_bias": "--soe-bias",
    "soe_noise_sigma": "--soe-noise",
    "soe_noise_seed": "--soe-noise-seed",
}


def _sensor(args: argparse.Namespace) -> Any:
    try:
        return SoeSensor(args.soe_bias, args.soe_noise, args.soe_noise_seed)
    except ValueError as exc:
        text = str(exc)
        for name, option in _OPTIONS.items():
            text = text.replace(name, option)
        raise CliError(text) from None
