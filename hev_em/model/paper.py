"""The paper's idealisations of a vehicle, in one place.

Kessels et al. 2008 switch the engine on and off at no cost and with no minimum run or
stop time (its section VII names starts as the next step). The paper study (`hev-em
table3`, README Table III, Sim1-Sim7, `make demo`'s comparison, the bundled
bags/nedc_closed_loop.mcap) runs on this vehicle; everything else uses the vehicle as its
file says (docs/engine_starts.md).
"""

from __future__ import annotations

import sys
from pathlib import Path

import yaml

from hev_em.model.params import ConfigError, VehicleParams, load_vehicle


def paper_vehicle(vehicle: VehicleParams) -> VehicleParams:
    """`vehicle` with free engine starts: start_fuel_g, min_on_s and min_off_s all 0."""
    engine = vehicle.engine.model_copy(
        update={"start_fuel_g": 0.0, "min_on_s": 0.0, "min_off_s": 0.0}
    )
    return vehicle.model_copy(update={"engine": engine})


def write_paper_vehicle(src: str | Path, dst: str | Path) -> Path:
    """Write the paper_vehicle of the file `src` as a vehicle file `dst` (for `make demo`,
    whose ROS graph loads its vehicle from a file)."""
    out = Path(dst)
    data = paper_vehicle(load_vehicle(src)).model_dump(mode="json")
    out.parent.mkdir(parents=True, exist_ok=True)
    header = f"# {src} with the paper's free engine starts (hev_em.model.paper)\n"
    out.write_text(header + yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return out


def main(argv: list[str]) -> int:
    """python -m hev_em.model.paper SRC DST."""
    if len(argv) != 2:
        print("usage: python -m hev_em.model.paper SRC.yaml DST.yaml", file=sys.stderr)
        return 2
    try:
        write_paper_vehicle(argv[0], argv[1])
    except ConfigError as exc:
        print(f"hev_em.model.paper: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
