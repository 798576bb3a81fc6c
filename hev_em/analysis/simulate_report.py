"""One offline run as ``hev-em simulate --json`` reports it: the run, timed, with the fields
simulate adds to Run.summary() (modes, wall_s, which car, which controller, which reading).

``hev-em simulate`` and every row of ``hev-em sweep`` come from this one function, so a
sweep's row has exactly the fields of the single run.
"""

from __future__ import annotations

import time
from typing import Any

from hev_em.model.demand import DemandSeries
from hev_em.model.identity import VehicleIdentity
from hev_em.model.topology import Topology
from hev_em.sim.run import Run
from hev_em.sim.sensor import SoeSensor
from hev_em.sim.simulate import simulate
from hev_em.strategy.factory import make_strategy
from hev_em.strategy.modes import ModeSet


def reported_run(
    model: Topology,
    demand: DemandSeries,
    strategy: str,
    *,
    lambda_gpj: float | None = None,
    modes: ModeSet | None = None,
    soe0: float | None = None,
    controller: Topology | None = None,
    sensor: SoeSensor | None = None,
) -> Run:
    """Drive ``demand`` with ``strategy`` in ``model``; Run.extra holds simulate's fields.

    ``controller`` is the strategy's model of the car (default: the car), ``sensor`` the SOE
    reading (default: exact). wall_s is the run itself (time.perf_counter around
    sim.simulate), not the building of the model or the loading of the cycle.
    """
    ctrl = model if controller is None else controller
    sensor = SoeSensor() if sensor is None else sensor
    law = make_strategy(ctrl, strategy, lambda_gpj, modes)
    t0 = time.perf_counter()
    run = simulate(model, demand, law, soe0, None, sensor, ctrl.battery.e_cap_j)
    wall_s = time.perf_counter() - t0
    run.extra.update({"modes": modes.label() if modes else "all", "wall_s": wall_s})
    run.extra.update(mismatch_fields(model, ctrl, sensor))
    return run


def mismatch_fields(car: Topology, controller: Topology, sensor: SoeSensor) -> dict[str, Any]:
    """result.json: which vehicle is the car, which the controller's model, and the reading."""
    car_id, ctrl_id = VehicleIdentity.of(car.vehicle), VehicleIdentity.of(controller.vehicle)
    return {
        "car_vehicle": {"name": car_id.name, "sha256": car_id.sha256},
        "controller_vehicle": {
            "name": ctrl_id.name,
            "sha256": ctrl_id.sha256,
            "same_as_car": ctrl_id.sha256 == car_id.sha256,
        },
        "soe_sensor": {"bias": sensor.bias, "sigma": sensor.sigma, "seed": sensor.seed},
    }
