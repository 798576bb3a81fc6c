"""The paper's idealisations of a vehicle, in one place.

Kessels et al. 2008 switch the engine on and off at no cost and with no minimum run or
stop time (its section VII names starts as the next step). The paper study (`hev-em
table3`, README Table III, Sim1-Sim7, `make demo`'s comparison, the bundled
bags/nedc_closed_loop.mcap) runs on this vehicle; everything else uses the vehicle as its
file says (docs/engine_starts.md).
"""

from __future__ import annotations

from hev_em.model.params import VehicleParams


def paper_vehicle(vehicle: VehicleParams) -> VehicleParams:
    """`vehicle` with free engine starts: start_fuel_g, min_on_s and min_off_s all 0."""
    engine = vehicle.engine.model_copy(update={"start_fuel_g": 0.0, "min_on_s": 0.0, "min_off_s": 0.0})
    return vehicle.model_copy(update={"engine": engine})
